//! Entity paths and timeline names of Lantern recordings (documented in docs/formats.md, "Rerun").
//! Tests and the picture read recordings back by these names.

/// Timeline: the message sequence number.
pub const SEQ: &str = "seq";
/// Timeline: seconds since the unit started (the message's `t`), as a duration.
pub const T: &str = "t";
/// Timeline of incident recordings: the server's receive time.
pub const RECEIVED: &str = "received";

pub const PARTICLES: &str = "filter/particles";
pub const ESTIMATE: &str = "filter/estimate";
pub const DISC95: &str = "filter/estimate/disc95";
pub const NAVSHOE: &str = "filter/navshoe";
pub const REALTIME_PATH: &str = "filter/realtime_path";
pub const NAVSHOE_PATH: &str = "filter/navshoe_path";
pub const PATH: &str = "filter/path";
pub const EVENTS: &str = "filter/events";

pub const ESS: &str = "plots/ess";
pub const OFFSET_SPREAD: &str = "plots/heading_offset_spread_deg";
pub const RADIUS95: &str = "plots/radius95";
pub const GTP_ERROR: &str = "plots/gtp_error";

pub const TRUE_PATH: &str = "truth/path";
pub const TRUE_GTPS: &str = "truth/gtps";

/// Learned counts of the best particle on level `n`.
pub fn learned(level: i32) -> String {
    format!("filter/learned/level_{level}")
}

/// Prior counters on level `n`.
pub fn prior(level: i32) -> String {
    format!("prior/level_{level}")
}

/// Floor-plan geometry on level `n`: `what` is walls, doors, stairs or gtps.
pub fn plan(level: i32, what: &str) -> String {
    format!("plan/level_{level}/{what}")
}

/// One responder of an incident: `what` is fused, disc95, navshoe, track, navshoe_path, events.
pub fn responder(id: &str, what: &str) -> String {
    format!("responders/{}/{what}", escape(id))
}

/// One responder's 95 % radius plot.
pub fn responder_radius95(id: &str) -> String {
    format!("plots/{}/radius95", escape(id))
}

/// Incident-wide events (responders registered).
pub const INCIDENT_EVENTS: &str = "incident/events";

/// A responder id as one entity-path part: characters rerun treats as separators are replaced.
fn escape(id: &str) -> String {
    id.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect()
}
