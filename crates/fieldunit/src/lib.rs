//! The field unit's link to the operations-centre server: NavShoe messages are stored and
//! forwarded, so a dropped radio link delays them but loses none.
//!
//! Layout, one file per concept:
//! - [`backlog`]: the messages not yet acknowledged, in `seq` order, bounded.
//! - [`backoff`]: when to try again after a failure (exponential, capped).
//! - [`uploader`]: posts the backlog to `POST /api/v1/incidents/{incident}/responders/{responder}/messages`
//!   (one message as an object, several as one array), with a bearer token.
//!
//! Time is passed in (`Instant`), never read inside the decision logic, so the retry schedule is
//! testable; only [`uploader::Uploader::drain`] sleeps.

pub mod backlog;
pub mod backoff;
pub mod uploader;

pub use backlog::Backlog;
pub use backoff::Backoff;
pub use uploader::{Endpoint, Rejection, Stats, UploadError, Uploader};
