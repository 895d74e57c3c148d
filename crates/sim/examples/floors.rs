//! The right floor of the vertical model over the suite's buildings, fast: every particle has the
//! same heights (the vertical model decides a level from the NavShoe's heights alone, with a prior
//! or without), so a filter of 20 particles without a prior reports the levels the suite's runs do.
//! Prints each run's wrong fixes, the first of each stretch with its heights, and the total.
//!
//! `cargo run --release -p sim --example floors -- [BUILDINGS] [test|tuning]`

use footslam::{FilterConfig, FootSlam, Level, Levels, StartPose};
use sim::suite::{SuiteSet, is_right_floor};

fn main() {
    let mut args = std::env::args().skip(1);
    let buildings: usize = args.next().map_or(6, |s| s.parse().expect("BUILDINGS: a count"));
    let set = match args.next().as_deref() {
        None | Some("test") => SuiteSet::Test,
        Some("tuning") => SuiteSet::Tuning,
        Some(other) => panic!("{other}: expected test or tuning"),
    };
    let (mut wrong_all, mut fixes_all) = (0, 0);
    for i in 0..buildings {
        let (settings, walk_settings) = set.building(i, 10.0);
        let building = sim::generate::generate(&settings);
        let walk = sim::generate::walk::walk(&building, &walk_settings);
        let levels = Levels::new(
            building
                .plan
                .levels
                .iter()
                .map(|l| Level {
                    level: l.level,
                    elevation: l.elevation,
                    height: l.height,
                })
                .collect(),
        )
        .expect("a generated building's levels are valid");
        println!("building {}: {}", settings.seed, building.summary());
        for (name, model) in set.sensors(i) {
            let config = FilterConfig {
                particles: 20,
                ..FilterConfig::default()
            };
            let s = &walk.start;
            let start = StartPose {
                x: s.x,
                y: s.y,
                z: s.z,
                heading: s.heading,
                level: s.level,
                sigma_xy: 0.0,
                sigma_heading: 0.0,
            };
            let mut slam = FootSlam::new(config, start, None).with_levels(levels.clone());
            let (mut wrong, mut fixes, mut in_stretch) = (0, 0, false);
            for m in &model.messages(&walk) {
                let Ok(e) = slam.update(m) else { continue };
                let Some(truth) = walk.sample_at(e.t) else { continue };
                fixes += 1;
                let right = is_right_floor(&levels, truth.z, e.level);
                if !right && !in_stretch {
                    println!(
                        "  sensor {name}, t {:.0} s: level {} reported, true height {:.2} m, estimate {:.2} m, NavShoe {:.2} m",
                        e.t, e.level, truth.z, e.z, m.z
                    );
                }
                wrong += usize::from(!right);
                in_stretch = !right;
            }
            println!("  sensor {name}: {wrong} of {fixes} fixes on a wrong floor");
            wrong_all += wrong;
            fixes_all += fixes;
        }
    }
    println!(
        "all: {wrong_all} of {fixes_all} fixes on a wrong floor ({:.3} % right)",
        100.0 * (1.0 - wrong_all as f64 / fixes_all.max(1) as f64)
    );
}
