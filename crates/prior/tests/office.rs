//! The simulated 6-level office (`sim::building::office`): the prior the known-plan column uses.

use footslam::PriorMap;
use prior::{PriorConfig, PriorFile, build_from_plan, read_prior, write_prior};

/// Built once for all tests of this file.
fn office() -> &'static (floorplan::FloorPlan, PriorMap) {
    static OFFICE: std::sync::OnceLock<(floorplan::FloorPlan, PriorMap)> = std::sync::OnceLock::new();
    OFFICE.get_or_init(|| {
        let plan = sim::building::office();
        let map = build_from_plan(&plan, &PriorConfig::default(), &mut |_| {}).expect("office prior");
        (plan, map)
    })
}

#[test]
fn the_office_prior_covers_every_level_corridor_rooms_and_stairs() {
    let (plan, map) = office();
    let g = map.grid.unwrap();
    // Every level's floor layer: 70 m x 16 m less walls, closed rooms and stairwells.
    for level in &plan.levels {
        let layer = g.layer_of(level.elevation);
        assert_eq!(layer, 6 * level.level, "six 0.5 m layers per 3 m floor");
        let n = map.counters.keys().filter(|id| id.layer == layer).count();
        assert!((600..1800).contains(&n), "level {}: {n} floor prisms", level.level);
        // The corridor favours walking along it (2 m from the nearest door).
        let c = map.counters[&g.prism_of([21.5, 8.0, level.elevation])];
        assert!(
            c[0] + c[3] > c[1] + c[2] + c[4] + c[5],
            "level {} corridor {c:?}",
            level.level
        );
        // A closed technical room (north room 9) has no prior; an office does.
        assert!(!map.counters.contains_key(&g.prism_of([61.1, 12.5, level.elevation])));
        assert!(map.counters.contains_key(&g.prism_of([20.0, 12.5, level.elevation])));
        // The lift shaft repels.
        let lift = map.counters[&g.prism_of([30.4, 14.8, level.elevation])];
        assert!(lift[..6].iter().all(|&x| x < 0.0), "lift {lift:?}");
    }
    // The west stairs from level 0 to 1 (x 0.3..5.7, y 10.5..15.8) fill every layer from floor to
    // floor with stairs prisms (top and bottom counters set).
    let layers: std::collections::BTreeSet<i32> = map
        .counters
        .iter()
        .filter(|(id, c)| {
            let p = g.centre_xy(**id);
            c[6] > 0.0 && (0.3..5.7).contains(&p[0]) && (10.5..15.8).contains(&p[1]) && (0..=6).contains(&id.layer)
        })
        .map(|(id, _)| id.layer)
        .collect();
    assert_eq!(layers, (0..=6).collect(), "{layers:?}");
}

#[test]
fn the_office_prior_file_is_small_and_reads_back() {
    let (plan, map) = office();
    let file = PriorFile::for_plan(plan, map.clone());
    let bytes = write_prior(&file);
    assert!(bytes.len() < 20_000_000, "{} bytes", bytes.len());
    assert_eq!(read_prior(&bytes).unwrap(), file);
}
