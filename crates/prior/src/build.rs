//! The pipeline of the paper's section 2.4, step by step: validate, rasterise, one gas diffusion
//! and one angular PDF per waypoint (in parallel), then the hexagonal-prism counters.

use std::sync::atomic::{AtomicUsize, Ordering};

use floorplan::FloorPlan;
use footslam::{HexGrid, PriorMap, PrismId};

use crate::angular::{contour_distances, side_weights};
use crate::diffusion::{Scratch, Spread, diffuse};
use crate::lattice::{Lattice, Region};
use crate::waypoints::{Place, Waypoint, collect};
use crate::{PriorConfig, PriorError};

/// Build the prior of a plan; `progress` gets the fraction done, from 0 to 1.
pub fn build_from_plan(
    plan: &FloorPlan,
    cfg: &PriorConfig,
    progress: &mut dyn FnMut(f64),
) -> Result<PriorMap, PriorError> {
    cfg.check()?;
    floorplan::validate::check(plan)?;
    progress(0.0);
    let lattice = Lattice::build(plan, cfg.cell, cfg.door_tolerance);
    check_walkable(&lattice)?;
    check_stairs(plan, &lattice)?;
    let grid = cfg.grid();
    let (waypoints, repel) = collect(plan, &grid, &lattice, cfg.wall_clearance);
    let weights = angular_pdfs(&lattice, &waypoints, cfg, progress);
    let mut map = PriorMap {
        grid: Some(grid),
        counters: Default::default(),
    };
    fill_prisms(&mut map, &grid, &waypoints, &weights, cfg);
    for r in repel {
        map.counters.insert(
            PrismId {
                q: r.q,
                r: r.r,
                layer: r.layer,
            },
            repelling(cfg),
        );
    }
    push_away_from_repelling(&mut map, cfg);
    progress(1.0);
    Ok(map)
}

/// A plan whose levels have no walkable cell cannot have a prior.
fn check_walkable(lattice: &Lattice) -> Result<(), PriorError> {
    let level_nodes = lattice
        .nodes
        .iter()
        .filter(|n| matches!(lattice.regions[n.region as usize], Region::Level { .. }))
        .count();
    if level_nodes == 0 {
        Err(PriorError::NoWalkableArea)
    } else {
        Ok(())
    }
}

/// Every stairs must reach walkable cells of both its levels.
fn check_stairs(plan: &FloorPlan, lattice: &Lattice) -> Result<(), PriorError> {
    for (r, region) in lattice.regions.iter().enumerate() {
        let Region::Stairs { feature, from, to } = *region else {
            continue;
        };
        let f = &plan.features[feature];
        let name = floorplan::validate::feature_name(feature, f);
        if lattice.region_nodes(r).next().is_none() {
            return Err(PriorError::StairsLeadNowhere {
                stairs: name,
                level: f.level,
                reason: "its polygon holds no cell of the lattice".into(),
            });
        }
        for (end, level) in [("bottom edge", from), ("top edge", to)] {
            if lattice.links_between(r, level) == 0 {
                let l = plan.levels[level].level;
                return Err(PriorError::StairsLeadNowhere {
                    stairs: name,
                    level: f.level,
                    reason: format!("its {end} touches no walkable area of level {l}"),
                });
            }
        }
    }
    Ok(())
}

/// The six side weights of every waypoint, on all cores; the result does not depend on the
/// thread count (each waypoint is computed alone).
fn angular_pdfs(
    lattice: &Lattice,
    waypoints: &[Waypoint],
    cfg: &PriorConfig,
    progress: &mut dyn FnMut(f64),
) -> Vec<[f64; 6]> {
    let spread = Spread {
        sigma: cfg.spread,
        window: cfg.window(),
    };
    let threshold = cfg.threshold();
    let threads = cfg.threads().min(waypoints.len().max(1));
    let done = AtomicUsize::new(0);
    let chunk = waypoints.len().div_ceil(threads).max(1);
    let mut out = vec![[0.0; 6]; waypoints.len()];
    std::thread::scope(|s| {
        let workers: Vec<_> = out
            .chunks_mut(chunk)
            .zip(waypoints.chunks(chunk))
            .map(|(out, wps)| {
                let done = &done;
                s.spawn(move || {
                    let mut scratch = Scratch::new(lattice);
                    for (o, w) in out.iter_mut().zip(wps) {
                        let gas = diffuse(lattice, w.node, spread, &mut scratch);
                        let d = contour_distances(
                            lattice,
                            &gas,
                            &scratch,
                            w.center,
                            threshold,
                            spread.window,
                            cfg.directions,
                        );
                        *o = side_weights(&d, cfg.pdf_exponent);
                        gas.release(&mut scratch);
                        done.fetch_add(1, Ordering::Relaxed);
                    }
                })
            })
            .collect();
        // The caller's progress callback runs here, on this thread only.
        while workers.iter().any(|w| !w.is_finished()) {
            progress(0.98 * done.load(Ordering::Relaxed) as f64 / waypoints.len().max(1) as f64);
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
    });
    out
}

/// Counters from side weights: a floor prism's sides share `counter_total`; a stairs prism's sides
/// share `1 - stairs_vertical_share` of it and its top and bottom the rest, over every layer the
/// stairs surface passes through within the hexagon.
fn fill_prisms(map: &mut PriorMap, grid: &HexGrid, waypoints: &[Waypoint], weights: &[[f64; 6]], cfg: &PriorConfig) {
    for (w, sides) in waypoints.iter().zip(weights) {
        let (layers, vertical) = match w.place {
            Place::Floor { layer } => (layer..=layer, 0.0),
            Place::Stairs {
                from_elevation,
                to_elevation,
                rise,
                slope,
            } => {
                let z = from_elevation + rise * (to_elevation - from_elevation);
                let half = slope * grid.radius;
                (
                    grid.layer_of(z - half)..=grid.layer_of(z + half),
                    cfg.stairs_vertical_share,
                )
            }
        };
        let total = cfg.counter_total;
        let mut c = [0f32; 8];
        for k in 0..6 {
            c[k] = (total * (1.0 - vertical) * sides[k]) as f32;
        }
        c[6] = (total * vertical / 2.0) as f32;
        c[7] = c[6];
        for layer in layers {
            let id = PrismId { q: w.q, r: w.r, layer };
            // Where two waypoints claim one prism (stacked flights), keep the stronger counter.
            let e = map.counters.entry(id).or_insert([0.0; 8]);
            for k in 0..8 {
                e[k] = e[k].max(c[k]);
            }
        }
    }
}

/// Counters of a prism inside a `not_allowed` area: every side repels.
fn repelling(cfg: &PriorConfig) -> [f32; 8] {
    let r = -cfg.repel as f32;
    [r, r, r, r, r, r, 0.0, 0.0]
}

/// Sides of walkable prisms that lead into a repelling prism repel too.
fn push_away_from_repelling(map: &mut PriorMap, cfg: &PriorConfig) {
    let Some(grid) = map.grid else { return };
    let repel = -cfg.repel as f32;
    let bad: Vec<PrismId> = map
        .counters
        .iter()
        .filter(|(_, c)| c[..6].iter().all(|&x| x < 0.0))
        .map(|(id, _)| *id)
        .collect();
    for id in bad {
        for k in 0..6u8 {
            let n = grid.neighbour(id, footslam::Face(k));
            if let Some(c) = map.counters.get_mut(&n) {
                // The neighbour's face pointing back at `id` is the opposite side.
                let back = ((k + 3) % 6) as usize;
                if c[..6].iter().any(|&x| x > 0.0) {
                    c[back] = repel;
                }
            }
        }
    }
}
