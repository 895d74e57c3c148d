//! `lantern eval --suite N --suite-trace FILE`: where the suite's error comes from. One CSV row per
//! fifth real-time fix (and every fix at a GTP visit) of every run: the run (building, sensor,
//! condition, start heading error), the minute of the walk, the kind of area the walker is in
//! (open: a hall, an atrium or an open-plan floor; corridor; room; other), the horizontal error of
//! the reported estimate, of the weighted mean of the whole cloud and of the cloud's densest
//! place (a mean shift of 1 m from its heaviest cell), of the non-real-time path, and the cloud's
//! radius, modes and size. The tables say how large the error is; this says where it is.

use std::io::Write;

use floorplan::{FeatureKind, FloorPlan};
use footslam::{Estimate, FootSlam, PathPoint};
use sim::walks::TrueWalk;

/// Every this many real-time fixes one row (and every fix at a GTP visit).
const EVERY: usize = 5;
/// Radius of the mean shift's kernel, metres (about a corridor's width).
const KERNEL: f64 = 1.0;

/// One traced fix (the non-real-time error is filled in when the run has ended).
#[derive(Clone, Debug)]
pub struct Row {
    t: f64,
    truth: [f64; 2],
    area: &'static str,
    gtp: bool,
    rt: f64,
    mean: f64,
    peak: f64,
    nrt: f64,
    radius95: f64,
    modes: u32,
    mode_weight: f64,
    particles: usize,
}

/// The kind of area at (x, y) on `level`: the name of the plan's room there, coarsened.
fn area_at(plan: &FloorPlan, level: i32, x: f64, y: f64) -> &'static str {
    for f in plan.features_on(level) {
        if let FeatureKind::Room { polygon, name, .. } = &f.kind
            && contains(polygon, x, y)
        {
            return match name.as_deref() {
                Some("Entrance hall" | "Hall" | "Open-plan office" | "Atrium gallery") => "open",
                Some("Corridor") => "corridor",
                _ => "room",
            };
        }
    }
    "other"
}

fn contains(ring: &[[f64; 2]], x: f64, y: f64) -> bool {
    let mut inside = false;
    for w in ring.windows(2) {
        let ([x0, y0], [x1, y1]) = (w[0], w[1]);
        if (y0 > y) != (y1 > y) && x < x0 + (y - y0) / (y1 - y0) * (x1 - x0) {
            inside = !inside;
        }
    }
    inside
}

/// The densest place of the cloud: from the heaviest 0.5 m cell, the weighted mean of the
/// particles within [`KERNEL`] of the point, a few times.
fn densest(particles: &[footslam::ParticleView]) -> [f64; 2] {
    let mut cells: std::collections::HashMap<(i64, i64), f64> = Default::default();
    for p in particles {
        *cells
            .entry(((p.x / 0.5).floor() as i64, (p.y / 0.5).floor() as i64))
            .or_default() += p.weight;
    }
    let Some((&(i, j), _)) = cells.iter().max_by(|a, b| a.1.total_cmp(b.1).then(a.0.cmp(b.0))) else {
        return [0.0, 0.0];
    };
    let mut at = [(i as f64 + 0.5) * 0.5, (j as f64 + 0.5) * 0.5];
    for _ in 0..6 {
        let (mut w, mut sx, mut sy) = (0.0, 0.0, 0.0);
        for p in particles {
            if (p.x - at[0]).hypot(p.y - at[1]) <= KERNEL {
                (w, sx, sy) = (w + p.weight, sx + p.weight * p.x, sy + p.weight * p.y);
            }
        }
        if w <= 0.0 {
            break;
        }
        at = [sx / w, sy / w];
    }
    at
}

/// Collects the rows of one run.
pub struct Tracer<'a> {
    plan: &'a FloorPlan,
    walk: &'a TrueWalk,
    gtp_times: Vec<f64>,
    fixes: usize,
    pub rows: Vec<Row>,
}

impl<'a> Tracer<'a> {
    pub fn new(plan: &'a FloorPlan, walk: &'a TrueWalk) -> Tracer<'a> {
        Tracer {
            plan,
            walk,
            gtp_times: walk.gtp_visits.iter().map(|v| v.t).collect(),
            fixes: 0,
            rows: Vec::new(),
        }
    }

    /// Traces the fix `e` just made by `slam`, if it is one of the traced ones.
    pub fn fix(&mut self, slam: &FootSlam, e: &Estimate, dt: f64) {
        self.fixes += 1;
        let gtp = self.gtp_times.iter().any(|&t| (t - e.t).abs() <= 0.5 * dt);
        if !gtp && !self.fixes.is_multiple_of(EVERY) {
            return;
        }
        let Some(s) = self.walk.sample_at(e.t) else { return };
        let particles = slam.particles();
        let (mut mx, mut my) = (0.0, 0.0);
        for p in &particles {
            (mx, my) = (mx + p.weight * p.x, my + p.weight * p.y);
        }
        let peak = densest(&particles);
        let err = |x: f64, y: f64| (x - s.x).hypot(y - s.y);
        self.rows.push(Row {
            t: e.t,
            truth: [s.x, s.y],
            area: area_at(self.plan, s.level, s.x, s.y),
            gtp,
            rt: err(e.x, e.y),
            mean: err(mx, my),
            peak: err(peak[0], peak[1]),
            nrt: f64::NAN,
            radius95: e.radius95,
            modes: e.modes,
            mode_weight: e.mode_weight,
            particles: particles.len(),
        });
    }

    /// Fills in the non-real-time error of every row from the run's final path.
    pub fn finish(&mut self, path: &[PathPoint]) {
        for r in &mut self.rows {
            let k = path.partition_point(|p| p.t < r.t).min(path.len().saturating_sub(1));
            if let Some(p) = path.get(k) {
                r.nrt = (p.x - r.truth[0]).hypot(p.y - r.truth[1]);
            }
        }
    }
}

/// The CSV header and one line per row of a run.
pub fn write(out: &mut impl Write, header: bool, run: (&sim::suite::Run, &[Row])) -> std::io::Result<()> {
    if header {
        writeln!(
            out,
            "building,sensor,condition,start_error_deg,t,minute,area,gtp,rt,mean,peak,nrt,radius95,modes,mode_weight,particles"
        )?;
    }
    let (run, rows) = run;
    for r in rows {
        writeln!(
            out,
            "{},{},{},{:.1},{:.1},{},{},{},{:.3},{:.3},{:.3},{:.3},{:.2},{},{:.3},{}",
            run.building,
            run.sensor,
            run.condition,
            run.start_error_deg,
            r.t,
            (r.t / 60.0) as u32,
            r.area,
            u8::from(r.gtp),
            r.rt,
            r.mean,
            r.peak,
            r.nrt,
            r.radius95,
            r.modes,
            r.mode_weight,
            r.particles
        )?;
    }
    Ok(())
}
