//! How far a message stream drifts from the truth: the figures `docs/simulator.md` reports.
//!
//! The messages are mapped back into the building frame through the known start pose (the same
//! transform `lantern track --start` applies) and compared with the true pose at the same time.

use crate::sensor::wrap;
use crate::walks::TrueWalk;
use footslam::NavShoeMessage;
use serde::Serialize;

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Drift {
    /// True horizontal distance walked, metres, and duration, minutes.
    pub distance_m: f64,
    pub minutes: f64,
    /// Horizontal position error at the last message, metres, and as % of the distance.
    pub final_error_m: f64,
    pub final_error_pct: f64,
    /// Largest horizontal error over the walk, metres.
    pub max_error_m: f64,
    /// Heading error at the last message, degrees, and its mean rate, degrees per minute.
    pub final_heading_deg: f64,
    pub heading_deg_per_min: f64,
    /// Largest z error, metres.
    pub max_z_error_m: f64,
}

/// Compare messages with the walk they were made from.
pub fn measure(walk: &TrueWalk, messages: &[NavShoeMessage]) -> Drift {
    let st = &walk.start;
    let mut sample = walk.samples.iter().peekable();
    let (mut max_error_m, mut max_z_error_m) = (0.0f64, 0.0f64);
    let (mut final_error_m, mut final_heading) = (0.0, 0.0);
    for m in messages {
        // The true pose at the message's time (samples are at 10 Hz, messages on whole seconds).
        while sample.peek().is_some_and(|p| p.t + 1e-6 < m.t) {
            sample.next();
        }
        let Some(truth) = sample.peek() else { break };
        let [x, y] = st.to_building(m.x, m.y);
        final_error_m = (x - truth.x).hypot(y - truth.y);
        final_heading = wrap(m.heading + st.heading - truth.heading);
        max_error_m = max_error_m.max(final_error_m);
        max_z_error_m = max_z_error_m.max((st.z + m.z - truth.z).abs());
    }
    let (distance_m, minutes) = (walk.distance(), walk.duration() / 60.0);
    Drift {
        distance_m,
        minutes,
        final_error_m,
        final_error_pct: 100.0 * final_error_m / distance_m.max(1e-9),
        max_error_m,
        final_heading_deg: final_heading.to_degrees(),
        heading_deg_per_min: final_heading.to_degrees().abs() / minutes.max(1e-9),
        max_z_error_m,
    }
}

/// The drift of each unit on each walk as a Markdown table (what `lantern sim drift` prints).
pub fn markdown_table(walks: &[&TrueWalk], units: &[crate::sensor::SensorModel]) -> String {
    let mut out = String::from(
        "| walk | sensor | seed | bias deg/min | gyro scale % | step scale % | end error m | % of distance | max error m | heading deg | deg/min | deg/min without gyro scale |\n\
         |---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for walk in walks {
        for m in units {
            let d = measure(walk, &m.messages(walk));
            let mut no_scale = m.clone();
            no_scale.gyro_scale = 0.0;
            let bias_only = measure(walk, &no_scale.messages(walk));
            out.push_str(&format!(
                "| {} | {:?} | {} | {:+.2} | {:+.2} | {:+.2} | {:.1} | {:.2} | {:.1} | {:+.1} | {:.2} | {:.2} |\n",
                walk.name,
                m.grade,
                m.seed,
                m.bias_deg_per_min,
                100.0 * m.gyro_scale,
                100.0 * m.step_scale,
                d.final_error_m,
                d.final_error_pct,
                d.max_error_m,
                d.final_heading_deg,
                d.heading_deg_per_min,
                bias_only.heading_deg_per_min,
            ));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::building::office;
    use crate::sensor::SensorModel;
    use crate::walks::short_walk;

    #[test]
    fn a_perfect_unit_has_no_drift_and_the_table_has_a_row_per_unit() {
        let walk = short_walk(&office()).unwrap();
        let mut perfect = SensorModel::mtw(1);
        (perfect.bias_deg_per_min, perfect.bias_walk, perfect.heading_walk) = (0.0, 0.0, 0.0);
        (
            perfect.gyro_scale,
            perfect.step_scale,
            perfect.step_noise,
            perfect.stairs_z_noise,
        ) = (0.0, 0.0, 0.0, 0.0);
        let d = measure(&walk, &perfect.messages(&walk));
        assert!(
            d.max_error_m < 1e-6 && d.final_heading_deg.abs() < 1e-6 && d.max_z_error_m < 1e-9,
            "{d:?}"
        );
        assert!((d.distance_m - walk.distance()).abs() < 1e-9);
        let table = markdown_table(&[&walk], &[SensorModel::mtw(1), SensorModel::mti600(6)]);
        assert_eq!(table.lines().count(), 2 + 2);
        assert!(table.contains("| short | Mti600 | 6 |"), "{table}");
    }

    /// `cargo test -p sim drift_table -- --ignored --nocapture` prints the figures of docs/simulator.md.
    #[test]
    #[ignore]
    fn drift_table() {
        let plan = office();
        let (short, long) = (short_walk(&plan).unwrap(), crate::walks::long_walk(&plan).unwrap());
        let units: Vec<SensorModel> = (1..=5).map(SensorModel::mtw).chain([SensorModel::mti600(6)]).collect();
        println!("{}", markdown_table(&[&short, &long], &units));
    }
}
