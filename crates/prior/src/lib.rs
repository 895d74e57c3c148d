//! Floor plans -> diffusion -> angular PDFs -> hexagonal-prism prior counters (pure: no I/O).
//!
//! The entry points that `lantern eval` and the server call:
//! `build_from_plan(&plan, &PriorConfig::default(), &mut |fraction| ..) -> Result<PriorMap, PriorError>`
//! and `combine(&[(&prior, weight), ...]) -> PriorMap`.
//!
//! Layout, in pipeline order (docs/prior.md tells the whole story):
//! - [`lattice`]: the plan rasterised into a 2.5D lattice of walkable cells (levels and stairs),
//!   links cut by walls, kept through doors, stairs linked to their levels at entrance and exit;
//! - [`waypoints`]: one waypoint per hexagon centre, on floors and on stairs (with its height);
//! - [`diffusion`]: the gas of one waypoint, on a bounded window of the lattice;
//! - [`angular`]: the angular PDF from the distance to the gas contour, and its six side weights;
//! - [`build`]: the pipeline, in parallel over waypoints, and the prism counters;
//! - [`combine`]: plan prior plus learned maps, weighted;
//! - [`format`]: the versioned binary prior file;
//! - [`levels`]: the plan's and the prior file's levels as the filter's `footslam::Levels`;
//! - [`render`]: PNG pictures (the paper's Figures 5, 6 and 8).
//!
//! Counter scale: a prism's eight counters sum to [`PriorConfig::counter_total`] (100): a known
//! plan at PMWF 0.1 adds 10 pseudo-counts per prism. A scan prior is weighted 0.1 too, not the
//! paper's 0.01: at 0.01 its one pseudo-count per prism is outweighed by the uninformed Dirichlet
//! prior and the scan column was worse than no prior (config/filter.toml, docs/footslam.md).

pub mod angular;
pub mod build;
pub mod combine;
pub mod diffusion;
pub mod format;
pub mod inspect;
pub mod lattice;
pub mod levels;
pub mod render;
pub mod waypoints;

pub use build::build_from_plan;
pub use combine::{combine, try_combine};
pub use format::{PriorFile, read_prior, write_prior};
pub use levels::{levels_of, plan_levels};

use footslam::HexGrid;

/// Parameters of the prior build. Defaults: FootSLAM's 0.5 m hexagons, six 0.5 m layers per 3 m
/// floor, gas spreading 1.5 m (standard deviation) on 0.25 m cells.
#[derive(Clone, Debug, PartialEq)]
pub struct PriorConfig {
    /// Hexagon circumradius, metres.
    pub hexagon_radius: f64,
    /// Prism layer height, metres.
    pub layer_height: f64,
    /// Bottom of layer 0, metres: -layer_height / 2 centres the floor at elevation 0 in layer 0.
    pub z_origin: f64,
    /// Side of a lattice cell, metres (walls are resolved to this).
    pub cell: f64,
    /// Standard deviation of the free-space gas cloud, metres.
    pub spread: f64,
    /// The contour line: the concentration of free-space gas at `contour` standard deviations.
    pub contour: f64,
    /// Directions of the angular PDF (a multiple of 6).
    pub directions: usize,
    /// The PDF along a direction is proportional to the contour distance to this power: 2 makes it
    /// the area of walkable space the gas reaches in that direction's sector, 1 the distance.
    pub pdf_exponent: f64,
    /// What a prism's eight counters sum to.
    pub counter_total: f64,
    /// Share of a stairs prism's counters on its top and bottom faces.
    pub stairs_vertical_share: f64,
    /// Hexagons whose centre is closer than this to a wall get no prior, metres.
    pub wall_clearance: f64,
    /// A wall crossed this close to a door line is open there, metres.
    pub door_tolerance: f64,
    /// Magnitude of the negative counters in and around `not_allowed` areas.
    pub repel: f64,
    /// Worker threads; 0 = all cores.
    pub threads: usize,
}

impl Default for PriorConfig {
    fn default() -> Self {
        PriorConfig {
            hexagon_radius: 0.5,
            layer_height: 0.5,
            z_origin: -0.25,
            cell: 0.25,
            spread: 1.5,
            contour: 1.5,
            directions: 72,
            pdf_exponent: 2.0,
            counter_total: 100.0,
            stairs_vertical_share: 0.5,
            wall_clearance: 0.2,
            door_tolerance: 0.15,
            repel: 100.0 / 6.0,
            threads: 0,
        }
    }
}

impl PriorConfig {
    /// The prism grid the prior is built on.
    pub fn grid(&self) -> HexGrid {
        HexGrid::new(self.hexagon_radius, self.layer_height, self.z_origin)
    }

    /// The window of each waypoint's diffusion: three spread lengths.
    pub fn window(&self) -> f64 {
        3.0 * self.spread
    }

    /// Concentration (fraction of the mass per cell) of the contour line: free-space Gaussian gas
    /// at `contour` standard deviations from its source.
    pub fn threshold(&self) -> f64 {
        let peak = self.cell * self.cell / (std::f64::consts::TAU * self.spread * self.spread);
        peak * (-self.contour * self.contour / 2.0).exp()
    }

    pub fn threads(&self) -> usize {
        match self.threads {
            0 => std::thread::available_parallelism().map_or(1, |n| n.get()),
            n => n,
        }
    }

    /// Reject parameters the pipeline cannot work with, naming the field.
    pub fn check(&self) -> Result<(), PriorError> {
        let positive = [
            ("hexagon_radius", self.hexagon_radius),
            ("layer_height", self.layer_height),
            ("cell", self.cell),
            ("spread", self.spread),
            ("contour", self.contour),
            ("counter_total", self.counter_total),
            ("pdf_exponent", self.pdf_exponent),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(PriorError::Config(format!("{name} must be a positive number, is {v}")));
            }
        }
        if self.cell > self.hexagon_radius {
            return Err(PriorError::Config(format!(
                "cell {} m is coarser than the hexagons ({} m)",
                self.cell, self.hexagon_radius
            )));
        }
        if self.directions < 6 || !self.directions.is_multiple_of(6) {
            return Err(PriorError::Config(format!(
                "directions must be a positive multiple of 6, is {}",
                self.directions
            )));
        }
        if !(0.0..1.0).contains(&self.stairs_vertical_share) {
            return Err(PriorError::Config(format!(
                "stairs_vertical_share must be in [0, 1), is {}",
                self.stairs_vertical_share
            )));
        }
        Ok(())
    }
}

/// Why a prior could not be built or read.
#[derive(Debug, thiserror::Error)]
pub enum PriorError {
    #[error(transparent)]
    InvalidPlan(#[from] floorplan::validate::InvalidPlan),
    #[error("the plan has no walkable area: no level has a walkable cell")]
    NoWalkableArea,
    #[error("{stairs} on level {level} leads nowhere: {reason}")]
    StairsLeadNowhere { stairs: String, level: i32, reason: String },
    #[error("prior configuration: {0}")]
    Config(String),
    #[error("prior file: {0}")]
    Format(String),
}
