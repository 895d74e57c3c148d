//! The evaluation suite's pure parts: which buildings, walks and sensors a suite set holds, the
//! start-heading error of each run, the right-floor count of a run's fixes, and the table of one
//! condition (with or without the plan prior) over all runs.
//!
//! Two sets, apart on purpose: `tuning` (generator family `Settings::tuning`, building seeds
//! from 1) is for tuning the filter; `test` (family `Settings::test`, other ranges, building
//! seeds from 10,001) is what the suite reports.

use footslam::Levels;
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use serde::{Deserialize, Serialize};

use crate::evaluate::Accuracy;
use crate::generate::Settings;
use crate::generate::walk::{Start, WalkSettings};
use crate::sensor::SensorModel;
use crate::walks::TrueWalk;

/// Which buildings a suite runs on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SuiteSet {
    Tuning,
    Test,
}

/// The largest start-heading error a run is given, degrees.
pub const MAX_START_ERROR_DEG: f64 = 20.0;
/// A run whose real-time mean error exceeds this diverged, metres.
pub const DIVERGED_MEAN: f64 = 2.0;

impl SuiteSet {
    fn base(self) -> u64 {
        match self {
            SuiteSet::Tuning => 0,
            SuiteSet::Test => 10_000,
        }
    }

    /// Building `i` of the set: its generator settings and its walk's settings.
    pub fn building(self, i: usize, minutes: f64) -> (Settings, WalkSettings) {
        let seed = self.base() + 1 + i as u64;
        let settings = match self {
            SuiteSet::Tuning => Settings::tuning(seed),
            SuiteSet::Test => Settings::test(seed),
        };
        let walk = WalkSettings {
            minutes,
            ..WalkSettings::suite(seed + 500)
        };
        (settings, walk)
    }

    /// The six sensors of building `i`, as in the paper's tables: five `mtw` units and one
    /// `mti600`, each with height errors. Each building has its own units.
    pub fn sensors(self, i: usize) -> Vec<(String, SensorModel)> {
        let base = self.base() + 10 * i as u64;
        let mut out: Vec<(String, SensorModel)> = (1..=5)
            .map(|k| (format!("{k} (mtw)"), SensorModel::mtw(base + k).with_height_errors()))
            .collect();
        out.push(("6 (mti600)".into(), SensorModel::mti600(base + 6).with_height_errors()));
        out
    }
}

/// The start-heading error of one run (radians): uniform within +-20 degrees, drawn from the
/// building, sensor and filter seed.
pub fn start_heading_error(building_seed: u64, sensor: usize, filter_seed: u64) -> f64 {
    let mut rng =
        StdRng::seed_from_u64(building_seed.wrapping_mul(1_000_003) ^ (sensor as u64) << 20 ^ filter_seed << 40);
    rng.random_range(-MAX_START_ERROR_DEG..MAX_START_ERROR_DEG).to_radians()
}

/// How many of the fixes (time, reported level) name the floor the walker is on, out of how many.
/// On a floor (within the distance the filter snaps heights to it, [`Levels::floor_near`]) that
/// floor is the one right answer. On a flight or a half landing the walker is between two floors,
/// and either of them is right: the nearest-floor rule there only asks which side of half-way a
/// height is, which a few centimetres decide.
pub fn right_floor(walk: &TrueWalk, levels: &Levels, fixes: &[(f64, i32)]) -> (usize, usize) {
    let right = fixes
        .iter()
        .filter(|(t, level)| walk.sample_at(*t).is_some_and(|s| is_right_floor(levels, s.z, *level)))
        .count();
    (right, fixes.len())
}

/// Whether `level` is a right floor for a walker whose feet are at height `z` (see [`right_floor`]).
pub fn is_right_floor(levels: &Levels, z: f64, level: i32) -> bool {
    if let Some(floor) = levels.floor_near(z) {
        return level == floor;
    }
    let nearest = levels.level_of(z);
    let other = if z >= levels.elevation(nearest) {
        nearest.saturating_add(1)
    } else {
        nearest.saturating_sub(1)
    };
    level == nearest || level == other
}

/// One filter run of the suite.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Run {
    pub building: u64,
    pub sensor: String,
    pub filter_seed: u64,
    pub condition: String,
    pub start_error_deg: f64,
    pub realtime: Option<Accuracy>,
    pub non_realtime: Option<Accuracy>,
    pub right_floor: usize,
    pub fixes: usize,
}

impl Run {
    pub fn diverged(&self) -> bool {
        self.realtime.is_none_or(|a| a.mean > DIVERGED_MEAN)
    }
}

/// One sensor's row: means over its runs (and the worst run's max).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SuiteRow {
    pub sensor: String,
    pub runs: usize,
    pub rt_mean: f64,
    pub rt_max: f64,
    pub rt_worst: f64,
    pub nrt_mean: f64,
    pub nrt_max: f64,
    pub nrt_worst: f64,
    pub right_floor_pct: f64,
    pub diverged: usize,
    /// Runs whose non-real-time mean is at most their real-time mean.
    pub nrt_not_worse: usize,
}

/// The table of one condition.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SuiteTable {
    pub condition: String,
    pub set: SuiteSet,
    pub buildings: usize,
    pub particles: usize,
    pub minutes: f64,
    /// Where the walks began (the start pose given to the filter is there).
    #[serde(default)]
    pub start: Start,
    pub rows: Vec<SuiteRow>,
    pub all: SuiteRow,
    /// The runs grouped by the size of their start heading error: how much of the error is the
    /// start's, which no filter can see before a wall shows it.
    #[serde(default)]
    pub by_start_error: Vec<StartBand>,
}

/// The runs whose start heading error is within one band.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StartBand {
    /// The band of |start heading error|, degrees: [from, to).
    pub from_deg: f64,
    pub to_deg: f64,
    pub runs: usize,
    pub rt_mean: f64,
    /// Mean over the band's runs of each run's real-time max.
    pub rt_max: f64,
    pub diverged: usize,
}

/// The bands of start heading error the tables break runs down by, degrees.
const START_BANDS_DEG: [f64; 5] = [0.0, 5.0, 10.0, 15.0, MAX_START_ERROR_DEG];

fn start_bands(runs: &[&Run]) -> Vec<StartBand> {
    START_BANDS_DEG
        .windows(2)
        .map(|w| {
            let within: Vec<&Run> = runs
                .iter()
                .copied()
                .filter(|r| {
                    (w[0]..w[1]).contains(&r.start_error_deg.abs())
                        || (w[1] == MAX_START_ERROR_DEG && r.start_error_deg.abs() == w[1])
                })
                .collect();
            let r = row("", &within);
            StartBand {
                from_deg: w[0],
                to_deg: w[1],
                runs: within.len(),
                rt_mean: r.rt_mean,
                rt_max: r.rt_max,
                diverged: r.diverged,
            }
        })
        .collect()
}

fn row(sensor: &str, runs: &[&Run]) -> SuiteRow {
    let rt: Vec<Accuracy> = runs.iter().filter_map(|r| r.realtime).collect();
    let nrt: Vec<Accuracy> = runs.iter().filter_map(|r| r.non_realtime).collect();
    let mean = |v: &[Accuracy], f: fn(&Accuracy) -> f64| v.iter().map(f).sum::<f64>() / v.len().max(1) as f64;
    let worst = |v: &[Accuracy]| v.iter().map(|a| a.max).fold(0.0, f64::max);
    let (right, fixes) = runs.iter().fold((0, 0), |a, r| (a.0 + r.right_floor, a.1 + r.fixes));
    SuiteRow {
        sensor: sensor.into(),
        runs: runs.len(),
        rt_mean: mean(&rt, |a| a.mean),
        rt_max: mean(&rt, |a| a.max),
        rt_worst: worst(&rt),
        nrt_mean: mean(&nrt, |a| a.mean),
        nrt_max: mean(&nrt, |a| a.max),
        nrt_worst: worst(&nrt),
        right_floor_pct: 100.0 * right as f64 / fixes.max(1) as f64,
        diverged: runs.iter().filter(|r| r.diverged()).count(),
        nrt_not_worse: runs
            .iter()
            .filter(|r| matches!((r.realtime, r.non_realtime), (Some(a), Some(b)) if b.mean <= a.mean))
            .count(),
    }
}

impl SuiteTable {
    /// The table of `condition` over `runs` (of that condition), one row per sensor in the order
    /// the sensors first appear.
    pub fn new(
        condition: &str,
        set: SuiteSet,
        buildings: usize,
        particles: usize,
        minutes: f64,
        runs: &[Run],
    ) -> SuiteTable {
        let mine: Vec<&Run> = runs.iter().filter(|r| r.condition == condition).collect();
        let mut sensors: Vec<&str> = Vec::new();
        for r in &mine {
            if !sensors.contains(&r.sensor.as_str()) {
                sensors.push(&r.sensor);
            }
        }
        let rows = sensors
            .iter()
            .map(|s| {
                let of: Vec<&Run> = mine.iter().copied().filter(|r| r.sensor == *s).collect();
                row(s, &of)
            })
            .collect();
        SuiteTable {
            condition: condition.into(),
            set,
            buildings,
            particles,
            minutes,
            start: Start::default(),
            rows,
            all: row("**all runs**", &mine),
            by_start_error: start_bands(&mine),
        }
    }

    /// The same table, for walks that began at `start`.
    pub fn started(self, start: Start) -> SuiteTable {
        SuiteTable { start, ..self }
    }

    pub fn to_markdown(&self) -> String {
        let set = match self.set {
            SuiteSet::Tuning => "tuning set",
            SuiteSet::Test => "test set",
        };
        let start = match self.start {
            Start::Door => "started at the entrance door",
            Start::Outdoor => "started outdoors 8-16 m before the door",
        };
        let mut s = format!(
            "### Suite, {}: {} generated buildings ({set}), walks of about {:.0} min {start}, {} particles, start heading off by up to {MAX_START_ERROR_DEG:.0} deg\n\n",
            self.condition,
            self.buildings,
            self.minutes,
            crate::evaluate::particles_label(self.particles)
        );
        s += "| sensor | runs | RT mean | RT max | RT worst max | non-RT mean | non-RT max | non-RT worst max | right floor % | diverged runs | non-RT <= RT |\n";
        s += "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
        for r in self.rows.iter().chain([&self.all]) {
            s += &format!(
                "| {} | {} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {} | {} of {} |\n",
                r.sensor,
                r.runs,
                r.rt_mean,
                r.rt_max,
                r.rt_worst,
                r.nrt_mean,
                r.nrt_max,
                r.nrt_worst,
                r.right_floor_pct,
                r.diverged,
                r.nrt_not_worse,
                r.runs
            );
        }
        s += "\nBy start heading error:\n\n| start error | runs | RT mean | RT max | diverged runs |\n|---|---:|---:|---:|---:|\n";
        for b in self.by_start_error.iter().filter(|b| b.runs > 0) {
            s += &format!(
                "| {:.0}-{:.0} deg | {} | {:.2} | {:.2} | {} |\n",
                b.from_deg, b.to_deg, b.runs, b.rt_mean, b.rt_max, b.diverged
            );
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(sensor: &str, rt: f64, nrt: f64, right: usize) -> Run {
        Run {
            building: 1,
            sensor: sensor.into(),
            filter_seed: 1,
            condition: "known plan".into(),
            start_error_deg: 5.0,
            realtime: Some(Accuracy {
                mean: rt,
                max: 2.0 * rt,
            }),
            non_realtime: Some(Accuracy {
                mean: nrt,
                max: 2.0 * nrt,
            }),
            right_floor: right,
            fixes: 100,
        }
    }

    #[test]
    fn the_table_counts_diverged_runs_right_floors_and_smoother_wins() {
        let runs = vec![run("a", 0.2, 0.1, 100), run("a", 3.0, 3.5, 90), run("b", 0.4, 0.3, 99)];
        let t = SuiteTable::new("known plan", SuiteSet::Test, 1, 100, 10.0, &runs);
        assert_eq!(t.rows.len(), 2);
        assert_eq!((t.rows[0].diverged, t.rows[0].nrt_not_worse), (1, 1));
        assert!((t.rows[0].right_floor_pct - 95.0).abs() < 1e-9);
        assert!((t.rows[0].rt_worst - 6.0).abs() < 1e-9);
        assert!((t.all.rt_mean - 3.6 / 3.0).abs() < 1e-9);
        assert_eq!(t.all.diverged, 1);
        assert!(t.to_markdown().contains("| a | 2 | 1.60 |"));
        // Every run started 5 degrees off: one band holds them all.
        let bands: Vec<usize> = t.by_start_error.iter().map(|b| b.runs).collect();
        assert_eq!(bands, vec![0, 3, 0, 0]);
        assert!(t.to_markdown().contains("| 5-10 deg | 3 | 1.20 |"));
    }

    #[test]
    fn start_errors_are_seeded_and_within_twenty_degrees() {
        let e: Vec<f64> = (0..200)
            .map(|k| start_heading_error(10_001, k % 6, k as u64 / 6))
            .collect();
        assert!(e.iter().all(|x| x.abs() <= 20f64.to_radians()));
        assert!(
            e.iter().any(|x| x.abs() > 15f64.to_radians()),
            "errors reach beyond 15 degrees"
        );
        assert_eq!(start_heading_error(10_001, 2, 3), start_heading_error(10_001, 2, 3));
        assert_ne!(start_heading_error(10_001, 2, 3), start_heading_error(10_001, 2, 4));
    }

    #[test]
    fn the_two_sets_do_not_share_buildings_or_sensors() {
        let (a, _) = SuiteSet::Tuning.building(0, 10.0);
        let (b, _) = SuiteSet::Test.building(0, 10.0);
        assert_ne!(a.seed, b.seed);
        assert_ne!(a.ground_height, b.ground_height);
        let seeds = |s: SuiteSet| s.sensors(0).iter().map(|x| x.1.seed).collect::<Vec<_>>();
        assert!(
            seeds(SuiteSet::Tuning)
                .iter()
                .all(|s| !seeds(SuiteSet::Test).contains(s))
        );
    }

    #[test]
    fn between_floors_either_floor_is_right_on_a_floor_only_that_one() {
        let levels = Levels::new(vec![
            footslam::Level {
                level: 0,
                elevation: 0.0,
                height: 4.5,
            },
            footslam::Level {
                level: 1,
                elevation: 4.5,
                height: 3.2,
            },
        ])
        .expect("valid levels");
        // On the floors (a few centimetres of height error included).
        assert!(is_right_floor(&levels, 0.05, 0) && !is_right_floor(&levels, 0.05, 1));
        assert!(is_right_floor(&levels, 4.4, 1) && !is_right_floor(&levels, 4.4, 0));
        // A half landing at 2.3 m, just above half-way: level 0 or 1, never 2.
        for level in [0, 1] {
            assert!(is_right_floor(&levels, 2.3, level), "level {level}");
        }
        assert!(!is_right_floor(&levels, 2.3, 2) && !is_right_floor(&levels, 2.3, -1));
    }
}
