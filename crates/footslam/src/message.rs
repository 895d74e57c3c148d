//! The once-per-second NavShoe message the filter consumes. It is defined in `navshoe-message`,
//! beside its field checks, so the unit and its uplink share it without depending on the filter.

pub use navshoe_message::{NavShoeMessage, Stairs};
