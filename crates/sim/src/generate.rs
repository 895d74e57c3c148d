//! A seeded parametric building generator: buildings unlike the office, in the same plan format.
//!
//! A building is one or more wings (a corridor along the wing with a band of rooms on each side,
//! like the office) joined at square halls: a bar, an L, a U or a ring round a courtyard. Floors
//! have their own heights (a tall ground floor), the ground floor has an entrance hall with pillars
//! and a reception desk, an atrium may open above it, upper floors may be open-plan, and every
//! floor draws its own rooms, so floors differ. Stairwells (dog-leg, straight or spiral) stand at
//! the same place on every level; a basement is optional. Rooms have names, GTPs are spread over
//! corridors, halls and open floors.
//!
//! The generator knows its own geometry, so it builds the walking graph (`nav`) while it draws the
//! plan; `walk` turns a seed into a walk on it. The paper's office (`building::office`) stays
//! as it is, the fixed member of the family with its own walks.

mod draw;
pub mod frame;
pub mod nav;
mod stairs;
pub mod walk;

use floorplan::{FloorPlan, GeoReference, Level};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use serde::{Deserialize, Serialize};

use draw::Draw;
use frame::{Frame, Rect};
use nav::Graph;

/// The footprint of the building.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Shape {
    /// One wing.
    Bar,
    /// Two wings at right angles, joined by a hall.
    L,
    /// Three wings round three sides, joined by two halls.
    U,
    /// Four wings round an open courtyard, joined by four halls.
    Courtyard,
}

/// How a stairwell's stairs go up one floor.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum StairKind {
    /// Two flights with a half landing where the walker turns round (as in the office).
    DogLeg,
    /// One straight flight per floor, alternating direction from floor to floor.
    Straight,
    /// A spiral: one full turn round a centre column per floor.
    Spiral,
}

/// Uniform ranges (lo, hi) and probabilities the generator draws a building from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Settings {
    pub seed: u64,
    /// A fixed footprint, or None to draw one.
    pub shape: Option<Shape>,
    /// Floors above the ground floor.
    pub upper_floors: (u32, u32),
    /// Probability of a basement.
    pub basement: f64,
    /// Floor-to-floor heights, metres.
    pub ground_height: (f64, f64),
    pub upper_height: (f64, f64),
    pub basement_height: (f64, f64),
    /// Length of a wing between its ends or halls, metres.
    pub wing_length: (f64, f64),
    /// Depth of the band of rooms on each side of the corridor, metres.
    pub band_depth: (f64, f64),
    pub corridor_width: (f64, f64),
    pub room_width: (f64, f64),
    /// Length of the ground floor's entrance hall along its wing, metres.
    pub hall_length: (f64, f64),
    /// Probability that an atrium opens above the entrance hall (one or two floors).
    pub atrium: f64,
    /// Probability that a wing of an upper floor is open-plan.
    pub open_plan: f64,
    /// Relative weights of dog-leg, straight and spiral stairs.
    pub stairs: [f64; 3],
    /// Probability that a room is closed (storage, technical): never entered, no prior inside.
    pub closed_rooms: f64,
    /// Spacing of the pillars in halls and open-plan floors, metres.
    pub pillar_spacing: (f64, f64),
}

impl Settings {
    /// The family used for tuning the filter.
    pub fn tuning(seed: u64) -> Settings {
        Settings {
            seed,
            shape: None,
            upper_floors: (2, 4),
            basement: 0.5,
            ground_height: (4.2, 4.8),
            upper_height: (3.2, 3.8),
            basement_height: (3.0, 3.4),
            wing_length: (36.0, 60.0),
            band_depth: (6.5, 7.5),
            corridor_width: (1.8, 2.4),
            room_width: (3.5, 6.5),
            hall_length: (12.0, 20.0),
            atrium: 0.4,
            open_plan: 0.3,
            stairs: [1.0, 1.0, 1.0],
            closed_rooms: 0.15,
            pillar_spacing: (6.0, 8.0),
        }
    }

    /// The family the suite reports on: other seeds and other ranges than [`Settings::tuning`]
    /// (taller ground floors, more open-plan floors and atria, wider halls, more spirals).
    pub fn test(seed: u64) -> Settings {
        Settings {
            upper_floors: (1, 4),
            basement: 0.6,
            ground_height: (4.0, 5.0),
            upper_height: (3.1, 3.9),
            basement_height: (2.9, 3.6),
            wing_length: (32.0, 64.0),
            band_depth: (6.2, 7.8),
            corridor_width: (1.8, 2.6),
            room_width: (3.2, 7.0),
            hall_length: (14.0, 24.0),
            atrium: 0.5,
            open_plan: 0.4,
            stairs: [1.0, 0.8, 1.2],
            closed_rooms: 0.2,
            pillar_spacing: (5.5, 8.5),
            ..Settings::tuning(seed)
        }
    }
}

/// A room that walks may go into and round: its door, then the corners of its tour.
#[derive(Clone, Debug, PartialEq)]
pub struct RoomTour {
    pub id: String,
    pub level: i32,
    pub door: usize,
    pub tour: Vec<usize>,
}

/// A generated building: its plan and what walks need.
#[derive(Clone, Debug)]
pub struct Building {
    pub settings: Settings,
    pub shape: Shape,
    pub plan: FloorPlan,
    pub graph: Graph,
    /// The outdoor start (GTP `S1`).
    pub start: usize,
    /// Every GTP and its node.
    pub gtps: Vec<(String, usize)>,
    pub rooms: Vec<RoomTour>,
    pub stairs: Vec<StairKind>,
}

impl Building {
    /// The node of the GTP named `name`.
    pub fn gtp_node(&self, name: &str) -> Option<usize> {
        self.gtps.iter().find(|g| g.0 == name).map(|g| g.1)
    }

    /// One line about the building (shape, floors, stairs, halls).
    pub fn summary(&self) -> String {
        let heights: Vec<String> = self.plan.levels.iter().map(|l| format!("{:.2}", l.height)).collect();
        let stairs: Vec<String> = self.stairs.iter().map(|s| format!("{s:?}")).collect();
        format!(
            "{:?}, levels {}..{} (floor heights {} m), stairs {}",
            self.shape,
            self.plan.levels.first().map_or(0, |l| l.level),
            self.plan.levels.last().map_or(0, |l| l.level),
            heights.join("/"),
            stairs.join(", ")
        )
    }
}

/// Draw `(lo, hi)` uniformly (lo when the range is empty).
pub(crate) fn draw_range(rng: &mut StdRng, r: (f64, f64)) -> f64 {
    if r.1 > r.0 { rng.random_range(r.0..r.1) } else { r.0 }
}

/// A wing: its frame (x along, y across) and length, and whether each end opens into a hall.
#[derive(Clone, Debug)]
pub(crate) struct Wing {
    pub frame: Frame,
    pub len: f64,
    pub joined: [bool; 2],
}

/// A square hall where wings meet; `exterior[k]` for the south, east, north and west side.
#[derive(Clone, Debug)]
pub(crate) struct Hub {
    pub rect: Rect,
    pub exterior: [bool; 4],
}

/// A stairwell at wing `wing`, from `x0` along it, in the band on side `side` (+1 the band at
/// larger y, -1 the other), `width` along the wing.
#[derive(Clone, Debug)]
pub(crate) struct Well {
    pub wing: usize,
    pub x0: f64,
    pub side: f64,
    pub width: f64,
    pub kind: StairKind,
}

/// Cross-section of every wing: band, corridor, band.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Section {
    pub band: f64,
    pub corridor: f64,
}

impl Section {
    pub fn depth(&self) -> f64 {
        2.0 * self.band + self.corridor
    }
    /// The corridor centre line's y.
    pub fn centre(&self) -> f64 {
        self.band + 0.5 * self.corridor
    }
}

/// The footprint: wings and halls for a shape, wings `a` and `b` long, section depth `d`.
fn footprint(shape: Shape, a: f64, b: f64, d: f64) -> (Vec<Wing>, Vec<Hub>) {
    let east = [1.0, 0.0];
    let north = [0.0, 1.0];
    let hub = |x0: f64, y0: f64, exterior: [bool; 4]| Hub {
        rect: Rect::spanning([x0, y0], [x0 + d, y0 + d]),
        exterior,
    };
    match shape {
        Shape::Bar => (
            vec![Wing {
                frame: Frame::along([0.0, 0.0], east),
                len: a,
                joined: [false, false],
            }],
            vec![],
        ),
        Shape::L => (
            vec![
                Wing {
                    frame: Frame::along([0.0, 0.0], east),
                    len: a,
                    joined: [false, true],
                },
                Wing {
                    frame: Frame::along([a + d, d], north),
                    len: b,
                    joined: [true, false],
                },
            ],
            vec![hub(a, 0.0, [true, true, false, false])],
        ),
        Shape::U | Shape::Courtyard => {
            let ring = shape == Shape::Courtyard;
            let mut wings = vec![
                Wing {
                    frame: Frame::along([0.0, 0.0], east),
                    len: a,
                    joined: [true, true],
                },
                Wing {
                    frame: Frame::along([a + d, d], north),
                    len: b,
                    joined: [true, ring],
                },
                Wing {
                    frame: Frame::along([0.0, d], north),
                    len: b,
                    joined: [true, ring],
                },
            ];
            let mut hubs = vec![
                hub(-d, 0.0, [true, false, false, true]),
                hub(a, 0.0, [true, true, false, false]),
            ];
            if ring {
                wings.push(Wing {
                    frame: Frame::along([0.0, d + b], east),
                    len: a,
                    joined: [true, true],
                });
                hubs.push(hub(a, d + b, [false, true, true, false]));
                hubs.push(hub(-d, d + b, [false, false, true, true]));
            }
            (wings, hubs)
        }
    }
}

/// Generate the building of these settings.
pub fn generate(settings: &Settings) -> Building {
    let mut rng = StdRng::seed_from_u64(settings.seed ^ 0xB111_D1E5);
    let shape = settings.shape.unwrap_or_else(|| match rng.random_range(0..4) {
        0 => Shape::Bar,
        1 => Shape::L,
        2 => Shape::U,
        _ => Shape::Courtyard,
    });
    // Levels: heights floor to floor, a basement below the ground floor when drawn.
    let upper = rng.random_range(settings.upper_floors.0..=settings.upper_floors.1.max(settings.upper_floors.0));
    let basement = rng.random_bool(settings.basement.clamp(0.0, 1.0));
    let mut heights: Vec<(i32, f64)> = Vec::new();
    if basement {
        heights.push((-1, draw_range(&mut rng, settings.basement_height)));
    }
    heights.push((0, draw_range(&mut rng, settings.ground_height)));
    for n in 1..=upper as i32 {
        heights.push((n, draw_range(&mut rng, settings.upper_height)));
    }
    let below: f64 = heights.iter().filter(|h| h.0 < 0).map(|h| h.1).sum();
    let mut z = -below;
    let levels: Vec<Level> = heights
        .iter()
        .map(|&(level, height)| {
            let l = Level {
                level,
                name: level_name(level),
                elevation: z,
                height,
            };
            z += height;
            l
        })
        .collect();

    let section = Section {
        band: draw_range(&mut rng, settings.band_depth),
        corridor: draw_range(&mut rng, settings.corridor_width),
    };
    let d = section.depth();
    let a = draw_range(&mut rng, settings.wing_length);
    let b = draw_range(&mut rng, settings.wing_length);
    let (wings, hubs) = footprint(shape, a, b, d);

    // Stairwells: one near each far end of the building, the same on every level.
    let max_rise = levels.iter().map(|l| l.height).fold(0.0, f64::max);
    let mut kind = || {
        let w = settings.stairs;
        let total: f64 = w.iter().sum::<f64>().max(1e-9);
        let r = rng.random_range(0.0..total);
        if r < w[0] {
            StairKind::DogLeg
        } else if r < w[0] + w[1] {
            StairKind::Straight
        } else {
            StairKind::Spiral
        }
    };
    let (k0, k1) = (kind(), kind());
    let width = |k: StairKind| stairs::well_width(k, max_rise);
    let last = wings.len() - 1;
    let ring = shape == Shape::U || shape == Shape::Courtyard;
    let mut wells = vec![Well {
        wing: if ring { 2 } else { 0 },
        x0: if ring { b - width(k0) } else { 0.0 },
        side: 1.0,
        width: width(k0),
        kind: k0,
    }];
    let far_wing = match shape {
        Shape::Bar => 0,
        Shape::Courtyard => 3,
        _ => 1,
    };
    let far_len = wings[far_wing].len;
    let (x0, side) = match shape {
        Shape::Courtyard => (0.5 * far_len - 0.5 * width(k1), -1.0),
        _ => (far_len - width(k1), 1.0),
    };
    wells.push(Well {
        wing: far_wing.min(last),
        x0,
        side,
        width: width(k1),
        kind: k1,
    });

    // The entrance hall: the middle of wing 0, at least 3 m clear of its stairwells and ends.
    let (mut lo, mut hi): (f64, f64) = (3.0, a - 3.0);
    for w in wells.iter().filter(|w| w.wing == 0) {
        if w.x0 < 0.5 * a {
            lo = lo.max(w.x0 + w.width + 3.0);
        } else {
            hi = hi.min(w.x0 - 3.0);
        }
    }
    let hall_len = draw_range(&mut rng, settings.hall_length).min(hi - lo);
    let hall_x0 = 0.5 * (lo + hi - hall_len);
    let hall = (hall_x0, hall_x0 + hall_len);
    let atrium_floors = if rng.random_bool(settings.atrium.clamp(0.0, 1.0)) {
        rng.random_range(1..=2).min(upper as i32)
    } else {
        0
    };

    let mut plan = FloorPlan {
        name: format!("Lantern generated building {} ({shape:?})", settings.seed),
        georef: Some(GeoReference {
            lat: 48.0845,
            lon: 11.2810,
            height: 600.0,
            rotation_deg: 0.0,
        }),
        levels: levels.clone(),
        features: Vec::new(),
    };
    let mut draw = Draw::new(rng, settings, section, wings, hubs, wells, hall, atrium_floors);
    for l in &levels {
        draw.level(l);
    }
    draw.stairs(&levels);
    draw.entrance();
    draw.graph.connect_areas();
    let stair_kinds = draw.wells.iter().map(|w| w.kind).collect();
    let start = draw.gtp_node("S1").expect("the entrance draws S1");
    plan.features = draw.features;
    Building {
        settings: settings.clone(),
        shape,
        plan,
        graph: draw.graph,
        start,
        gtps: draw.gtps,
        rooms: draw.rooms,
        stairs: stair_kinds,
    }
}

fn level_name(level: i32) -> String {
    match level {
        -1 => "Basement".into(),
        0 => "Ground floor".into(),
        n => format!("Level {n}"),
    }
}

#[cfg(test)]
mod tests;
