//! Checks on one incoming message before it is fused: every rejection names its field.
//!
//! Behaviour (docs/footslam.md, "Bad input"): a NaN or infinite field, a heading outside
//! [-pi, pi] (beyond the sender's rounding), a jump faster than [`MAX_SPEED`], an out-of-order
//! `seq` and a `t` that goes backwards are rejected; a repeated `seq` is reported as a duplicate and ignored. A rejected message leaves
//! the filter unchanged: the next message is compared with the last fused one.

use navshoe_message::FieldError;

use crate::filter::InputError;
use crate::message::NavShoeMessage;

/// Fastest plausible displacement of a walking or running responder, metres per second. A jump of
/// more than `MAX_SPEED * clamp(dt, 1 s, MAX_JUMP_SECONDS)` is rejected.
pub const MAX_SPEED: f64 = 10.0;

/// However long a gap, a unit is not believed to have moved further than in this many seconds at
/// [`MAX_SPEED`] (36 km: no building is larger), so positions stay where the grid can number them.
pub const MAX_JUMP_SECONDS: f64 = 3600.0;

/// Field checks that need no history: the message's own (`navshoe_message::check_fields`), the
/// same the server applies at its door.
pub fn check_fields(m: &NavShoeMessage) -> Result<(), InputError> {
    navshoe_message::check_fields(m).map_err(|e| match e {
        FieldError::NonFinite { field } => InputError::NonFinite { field },
        FieldError::HeadingOutOfRange { value } => InputError::HeadingOutOfRange { value },
    })
}

/// Checks against the last fused message.
pub fn check_against(last: &NavShoeMessage, m: &NavShoeMessage) -> Result<(), InputError> {
    if m.seq == last.seq {
        return Err(InputError::Duplicate { seq: m.seq });
    }
    if m.seq < last.seq {
        return Err(InputError::OutOfOrder {
            seq: m.seq,
            last: last.seq,
        });
    }
    if m.t < last.t {
        return Err(InputError::TimeBackwards { t: m.t, last: last.t });
    }
    let seconds = m.t - last.t;
    let metres = ((m.x - last.x).powi(2) + (m.y - last.y).powi(2) + (m.z - last.z).powi(2)).sqrt();
    if metres > MAX_SPEED * seconds.clamp(1.0, MAX_JUMP_SECONDS) {
        return Err(InputError::Jump { metres, seconds });
    }
    Ok(())
}
