//! Accuracy evaluation (owned by the engine): errors of fused positions at the ground-truth points,
//! per-run mean and max, the paper's table (Tables 2 and 3) and a picture per walk and level.
//!
//! The error at a GTP is the 3-D Euclidean distance between the GTP and the fused position at the
//! visit time, linearly interpolated between the two fused points around it.

use floorplan::{FeatureKind, FloorPlan, Point2};
use footslam::NavShoeMessage;
use picture::{Bounds, Canvas, Color, PictureError, colormap};
use serde::{Deserialize, Serialize};

use crate::render::to_building;
use crate::walks::{GtpVisit, TrueWalk};

/// A fused position at time `t` (a real-time estimate or a point of the non-real-time path).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Fix {
    pub t: f64,
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

/// The error at one GTP visit.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GtpError {
    pub name: String,
    pub t: f64,
    pub error: f64,
}

/// Mean and max error of one run, metres.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Accuracy {
    pub mean: f64,
    pub max: f64,
}

/// The fused position at time `t`, interpolated; None when `fixes` is empty.
pub fn position_at(fixes: &[Fix], t: f64) -> Option<[f64; 3]> {
    let after = fixes.partition_point(|f| f.t < t);
    let pick = |f: &Fix| [f.x, f.y, f.z];
    match (after.checked_sub(1).map(|i| &fixes[i]), fixes.get(after)) {
        (Some(a), Some(b)) if b.t > a.t => {
            let s = (t - a.t) / (b.t - a.t);
            Some([a.x + s * (b.x - a.x), a.y + s * (b.y - a.y), a.z + s * (b.z - a.z)])
        }
        (_, Some(b)) => Some(pick(b)),
        (Some(a), None) => Some(pick(a)),
        (None, None) => None,
    }
}

/// The error at every GTP visit (visits outside the fixes' time span use the nearest end).
pub fn errors_at_gtps(visits: &[GtpVisit], fixes: &[Fix]) -> Vec<GtpError> {
    visits
        .iter()
        .filter_map(|v| {
            let p = position_at(fixes, v.t)?;
            let error = ((p[0] - v.x).powi(2) + (p[1] - v.y).powi(2) + (p[2] - v.z).powi(2)).sqrt();
            Some(GtpError {
                name: v.name.clone(),
                t: v.t,
                error,
            })
        })
        .collect()
}

/// Mean and max of the errors (None for no errors).
pub fn accuracy(errors: &[GtpError]) -> Option<Accuracy> {
    if errors.is_empty() {
        return None;
    }
    let mean = errors.iter().map(|e| e.error).sum::<f64>() / errors.len() as f64;
    let max = errors.iter().map(|e| e.error).fold(0.0, f64::max);
    Some(Accuracy { mean, max })
}

/// One row of the table: a sensor and its accuracy per column.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Row {
    pub sensor: String,
    pub cells: Vec<Option<Accuracy>>,
}

/// Convergence of one sensor and column over several filter seeds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Convergence {
    pub sensor: String,
    pub column: String,
    pub seeds: usize,
    pub converged: usize,
    /// Mean error of each seed's non-real-time path.
    pub mean_errors: Vec<f64>,
}

fn first_seed() -> u64 {
    1
}

/// A table's particle count: a fixed number, or "adaptive" for 0 (the count follows the cloud,
/// `footslam::adaptive`).
pub fn particles_label(particles: usize) -> String {
    match particles {
        0 => "adaptive".to_string(),
        n => n.to_string(),
    }
}

/// The paper's table for one walk.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Table {
    pub walk: String,
    pub minutes: f64,
    pub distance_m: f64,
    pub particles: usize,
    /// The filter seed of the table's runs (`lantern eval --table-seed`); tables written before it
    /// existed were all seed 1.
    #[serde(default = "first_seed")]
    pub table_seed: u64,
    pub columns: Vec<String>,
    pub rows: Vec<Row>,
    /// Mean over the rows of each column's mean and max (the paper's "mean of 6 sensors").
    pub mean: Vec<Option<Accuracy>>,
    pub convergence: Vec<Convergence>,
}

impl Table {
    pub fn new(walk: &TrueWalk, particles: usize, columns: Vec<String>, rows: Vec<Row>) -> Table {
        let mean = (0..columns.len())
            .map(|c| {
                let cells: Vec<Accuracy> = rows.iter().filter_map(|r| r.cells.get(c).copied().flatten()).collect();
                (!cells.is_empty()).then(|| Accuracy {
                    mean: cells.iter().map(|a| a.mean).sum::<f64>() / cells.len() as f64,
                    max: cells.iter().map(|a| a.max).sum::<f64>() / cells.len() as f64,
                })
            })
            .collect();
        Table {
            walk: walk.name.clone(),
            minutes: walk.duration() / 60.0,
            distance_m: walk.distance(),
            particles,
            table_seed: 1,
            columns,
            rows,
            mean,
            convergence: Vec::new(),
        }
    }

    /// The table as Markdown: one mean/max pair of columns per prior kind.
    pub fn to_markdown(&self) -> String {
        // The default seed is left unsaid, so that tables of seed 1 read as they always have.
        let seed = match self.table_seed {
            1 => String::new(),
            s => format!(", filter seed {s}"),
        };
        let mut s = format!(
            "### {} walk ({:.1} min, {:.2} km, {} particles{seed}): error at the GTPs, metres\n\n| sensor |",
            self.walk,
            self.minutes,
            self.distance_m / 1000.0,
            particles_label(self.particles)
        );
        for c in &self.columns {
            s += &format!(" {c} mean | {c} max |");
        }
        s += "\n|---|";
        s += &"---:|---:|".repeat(self.columns.len());
        s += "\n";
        let cell =
            |a: &Option<Accuracy>| a.map_or(" - | - |".to_string(), |a| format!(" {:.2} | {:.2} |", a.mean, a.max));
        for r in &self.rows {
            s += &format!("| {} |", r.sensor);
            r.cells.iter().for_each(|c| s += &cell(c));
            s += "\n";
        }
        s += "| **mean** |";
        self.mean.iter().for_each(|c| s += &cell(c));
        s += "\n";
        if !self.convergence.is_empty() {
            s += "\nConvergence (non-real-time path, see docs/footslam.md for the rule):\n\n";
            for c in &self.convergence {
                let mean = c.mean_errors.iter().sum::<f64>() / c.mean_errors.len().max(1) as f64;
                s += &format!(
                    "- {} / {}: {} of {} seeds converged (mean error over seeds {:.2} m)\n",
                    c.sensor, c.column, c.converged, c.seeds, mean
                );
            }
        }
        s
    }
}

const PX_PER_M: f64 = 14.0;

/// One level of a walk: the plan's walls, the true path (black), the drifted NavShoe input aligned
/// at the start (grey) and the fused non-real-time path (blue), each only where it is on `level`.
pub fn fused_png(
    plan: &FloorPlan,
    walk: &TrueWalk,
    level: i32,
    messages: &[NavShoeMessage],
    fused: &[(f64, f64, i32)],
    title: &str,
) -> Result<Vec<u8>, PictureError> {
    let truth: Vec<(Point2, bool)> = walk.samples.iter().map(|s| ([s.x, s.y], s.level == level)).collect();
    let floor = plan.elevation(level).unwrap_or(0.0);
    let height = plan.level(level).map_or(3.0, |l| l.height);
    let drifted: Vec<(Point2, bool)> = messages
        .iter()
        .map(|m| {
            let z = walk.start.z + m.z;
            (
                to_building(&walk.start, m),
                z >= floor - 0.3 && z < floor + height - 0.3,
            )
        })
        .collect();
    let fused: Vec<(Point2, bool)> = fused.iter().map(|&(x, y, l)| ([x, y], l == level)).collect();
    let on_level = |p: &[(Point2, bool)]| p.iter().filter(|p| p.1).map(|p| p.0).collect::<Vec<_>>();
    let mut frame = on_level(&truth);
    frame.extend(on_level(&fused));
    if frame.is_empty() {
        frame.extend(truth.iter().map(|p| p.0));
    }
    let bounds = Bounds::around(frame.iter(), 8.0);
    let w = (bounds.width() * PX_PER_M).clamp(300.0, 2400.0) as u32;
    let h = (bounds.height() * PX_PER_M).clamp(300.0, 2400.0) as u32 + 20;
    let mut c = Canvas::new(w, h, bounds)?;
    c.fill(Color::WHITE);
    for f in plan.features_on(level) {
        match &f.kind {
            FeatureKind::Outline { polygon } => c.polygon(polygon, Color::rgb(245, 245, 240)),
            FeatureKind::Wall { line, .. } => c.polyline(line, Color::rgb(120, 120, 120), 1.5),
            _ => {}
        }
    }
    for (points, color, width) in [
        (&drifted, Color::rgb(170, 170, 170), 1.0),
        (&truth, Color::BLACK, 2.0),
        (&fused, colormap::categorical(0), 1.5),
    ] {
        for run in runs(points) {
            c.polyline(&run, color, width);
        }
    }
    for f in plan.features_on(level) {
        if let FeatureKind::Gtp { name, point } = &f.kind {
            c.dot(*point, 3.0, Color::RED);
            c.label(*point, name, Color::RED);
        }
    }
    c.title(&format!(
        "{title} - level {level}: truth black, NavShoe grey, fused blue"
    ));
    c.scale_bar();
    c.png()
}

/// Consecutive stretches of points that are on the level.
fn runs(points: &[(Point2, bool)]) -> Vec<Vec<Point2>> {
    let mut out: Vec<Vec<Point2>> = Vec::new();
    let mut current = Vec::new();
    for &(p, on) in points {
        if on {
            current.push(p);
        } else if !current.is_empty() {
            out.push(std::mem::take(&mut current));
        }
    }
    if !current.is_empty() {
        out.push(current);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn visit(t: f64, x: f64) -> GtpVisit {
        GtpVisit {
            t,
            name: format!("G{t}"),
            x,
            y: 0.0,
            z: 0.0,
        }
    }

    #[test]
    fn errors_interpolate_between_fixes_and_summarise() {
        let fixes: Vec<Fix> = (0..10)
            .map(|i| Fix {
                t: i as f64,
                x: i as f64,
                y: 1.0,
                z: 0.0,
            })
            .collect();
        let errors = errors_at_gtps(&[visit(2.5, 2.5), visit(4.0, 1.0), visit(20.0, 9.0)], &fixes);
        let e: Vec<f64> = errors.iter().map(|e| e.error).collect();
        assert!((e[0] - 1.0).abs() < 1e-12);
        assert!((e[1] - 10f64.sqrt()).abs() < 1e-12);
        assert!((e[2] - 1.0).abs() < 1e-12, "after the last fix: the last fix");
        let a = accuracy(&errors).unwrap();
        assert!((a.max - 10f64.sqrt()).abs() < 1e-12);
        assert!((a.mean - (2.0 + 10f64.sqrt()) / 3.0).abs() < 1e-12);
        assert_eq!(accuracy(&[]), None);
        assert_eq!(position_at(&[], 1.0), None);
    }
}

#[cfg(test)]
mod accuracy_tests {
    //! FootSLAM on the simulated office, within CI time: the short walk with fewer particles.
    use super::*;
    use crate::building::office;
    use crate::sensor::SensorModel;
    use crate::walks::{long_walk, short_walk};
    use footslam::{FilterConfig, FootSlam};

    /// (real-time, non-real-time) accuracy of one run.
    fn run(walk: &TrueWalk, messages: &[NavShoeMessage], config: FilterConfig) -> (Accuracy, Accuracy) {
        let mut slam = FootSlam::new(config, walk.start.exact(), None);
        let realtime: Vec<Fix> = messages
            .iter()
            .filter_map(|m| slam.update(m).ok())
            .map(|e| Fix {
                t: e.t,
                x: e.x,
                y: e.y,
                z: e.z,
            })
            .collect();
        let path: Vec<Fix> = slam
            .path()
            .iter()
            .map(|p| Fix {
                t: p.t,
                x: p.x,
                y: p.y,
                z: p.z,
            })
            .collect();
        let rt = accuracy(&errors_at_gtps(&walk.gtp_visits, &realtime)).expect("the walk has GTPs");
        let nrt = accuracy(&errors_at_gtps(&walk.gtp_visits, &path)).expect("the walk has GTPs");
        (rt, nrt)
    }

    fn no_prior_mtw(particles: usize, seed: u64) -> FilterConfig {
        FilterConfig {
            particles,
            seed,
            sigma_heading: 0.6,
            sigma_scale: 0.0,
            ..FilterConfig::default()
        }
    }

    #[test]
    fn footslam_beats_dead_reckoning_on_the_short_walk_and_a_blind_filter_does_not() {
        let plan = office();
        let walk = short_walk(&plan).unwrap();
        let messages = SensorModel::mtw(1).messages(&walk);
        let (_, fused) = run(&walk, &messages, no_prior_mtw(1000, 1));
        let blind = FilterConfig {
            alpha0: 1e9,
            ..no_prior_mtw(1000, 1)
        };
        let (_, unweighted) = run(&walk, &messages, blind);
        eprintln!("short walk, mtw 1, 1000 particles: fused {fused:?}, without map weighting {unweighted:?}");
        assert!(fused.mean < 2.0, "fused mean error {:.2} m", fused.mean);
        assert!(
            unweighted.mean > 1.5 * fused.mean,
            "{:.2} vs {:.2}",
            unweighted.mean,
            fused.mean
        );
    }

    /// Tuning aid, not run in CI: `PARTICLES=2000 cargo test -p sim --release tuning -- --ignored --nocapture`.
    #[test]
    #[ignore]
    fn tuning_table() {
        let particles: usize = std::env::var("PARTICLES")
            .ok()
            .and_then(|p| p.parse().ok())
            .unwrap_or(2000);
        let plan = office();
        for walk in [short_walk(&plan).unwrap(), long_walk(&plan).unwrap()] {
            let mut sums = [0.0; 4];
            for seed in 1..=6u64 {
                let (sensor, heading) = if seed < 6 {
                    (SensorModel::mtw(seed), 0.6)
                } else {
                    (SensorModel::mti600(seed), 0.3)
                };
                let messages = sensor.messages(&walk);
                let config = FilterConfig {
                    sigma_heading: heading,
                    ..no_prior_mtw(particles, 1)
                };
                let (rt, nrt) = run(&walk, &messages, config);
                eprintln!(
                    "{} sensor {seed}: RT {:.2}/{:.2} non-RT {:.2}/{:.2}",
                    walk.name, rt.mean, rt.max, nrt.mean, nrt.max
                );
                for (s, v) in sums.iter_mut().zip([rt.mean, rt.max, nrt.mean, nrt.max]) {
                    *s += v / 6.0;
                }
            }
            eprintln!(
                "{} MEAN: RT {:.2}/{:.2} non-RT {:.2}/{:.2}",
                walk.name, sums[0], sums[1], sums[2], sums[3]
            );
        }
    }
}
