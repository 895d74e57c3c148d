//! One waypoint, inspected: its gas field (the paper's Figure 5) and its angular PDF (Figure 6),
//! for pictures and for checking the pipeline by eye.

use floorplan::FloorPlan;

use crate::angular::{contour_distances, side_weights};
use crate::diffusion::{Scratch, Spread, diffuse};
use crate::lattice::{Lattice, Region, level_index};
use crate::{PriorConfig, PriorError};

/// The gas of one waypoint and what the pipeline made of it.
#[derive(Clone, Debug, PartialEq)]
pub struct WaypointView {
    pub level: i32,
    pub center: [f64; 2],
    /// Lattice cell side, metres.
    pub cell: f64,
    /// (cell centre, level number of the cell's region or of the stairs' lower level,
    /// on stairs, concentration) of every cell the gas reached.
    pub gas: Vec<([f64; 2], i32, bool, f64)>,
    /// The contour line's concentration.
    pub threshold: f64,
    /// Contour distance per direction, direction k at (k + 0.5) * 360 / n degrees.
    pub distances: Vec<f64>,
    /// The six side weights (sum 1).
    pub sides: [f64; 6],
}

/// Diffuse from the point `center` on `level` and extract its angular PDF.
pub fn waypoint(plan: &FloorPlan, cfg: &PriorConfig, level: i32, center: [f64; 2]) -> Result<WaypointView, PriorError> {
    cfg.check()?;
    let lattice = Lattice::build(plan, cfg.cell, cfg.door_tolerance);
    let Some(region) = level_index(plan, level) else {
        return Err(PriorError::Config(format!("level {level} is not a level of the plan")));
    };
    let Some(node) = lattice.node_at(region, center) else {
        return Err(PriorError::Config(format!(
            "({:.2}, {:.2}) is not walkable on level {level}",
            center[0], center[1]
        )));
    };
    let spread = Spread {
        sigma: cfg.spread,
        window: cfg.window(),
    };
    let mut scratch = Scratch::new(&lattice);
    let gas = diffuse(&lattice, node, spread, &mut scratch);
    let distances = contour_distances(
        &lattice,
        &gas,
        &scratch,
        center,
        cfg.threshold(),
        spread.window,
        cfg.directions,
    );
    let cells = gas
        .nodes
        .iter()
        .zip(&gas.concentration)
        .map(|(&n, &c)| {
            let (lvl, stairs) = match lattice.regions[lattice.nodes[n as usize].region as usize] {
                Region::Level { level, .. } => (level, false),
                Region::Stairs { from, .. } => (plan.levels[from].level, true),
            };
            (lattice.node_center(n), lvl, stairs, c)
        })
        .collect();
    Ok(WaypointView {
        level,
        center,
        cell: cfg.cell,
        gas: cells,
        threshold: cfg.threshold(),
        sides: side_weights(&distances, cfg.pdf_exponent),
        distances,
    })
}
