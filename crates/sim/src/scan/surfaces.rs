//! The surfaces a scan of a plan samples: which rooms were scanned, their furniture, the wall
//! pieces seen from them, floors, ceilings and stairs.

use super::*;

/// A room of one level, and whether the scanner went in.
struct Space {
    id: String,
    ring: Vec<Point2>,
    scanned: bool,
}

/// A furniture box standing on the floor of a room.
struct Box3 {
    lo: Point2,
    hi: Point2,
    height: f64,
    color: [u8; 3],
    /// The side against a wall (not scanned): 0 west, 1 east, 2 south, 3 north.
    back: Option<usize>,
}

/// Corridors, halls, lobbies and stairwells are always scanned: the scanner walks through them.
fn circulation(name: &str) -> bool {
    let n = name.to_lowercase();
    ["corridor", "lobby", "hall", "stair"].iter().any(|k| n.contains(k))
}

pub(super) fn of_plan(plan: &FloorPlan, cfg: &ScanConfig, rng: &mut StdRng) -> (Vec<Surface>, Vec<String>) {
    let mut out = Vec::new();
    let mut scanned_ids = Vec::new();
    for level in &plan.levels {
        let (floor, ceiling) = (level.elevation, level.elevation + level.height - SLAB);
        let spaces = spaces(plan, level.level, cfg, rng);
        scanned_ids.extend(spaces.iter().filter(|s| s.scanned).map(|s| s.id.clone()));
        let boxes: Vec<(usize, Box3)> = if cfg.clutter {
            furniture(&spaces, rng)
        } else {
            Vec::new()
        };
        let stairs_here = stairs_polygons(plan, level.level);
        let stairs_below = stairs_polygons(plan, level.level - 1);
        let not_allowed: Vec<Vec<Point2>> = plan
            .features_on(level.level)
            .filter_map(|f| match &f.kind {
                FeatureKind::NotAllowed { polygon } => Some(polygon.clone()),
                _ => None,
            })
            .collect();
        walls(plan, level.level, (floor, ceiling), &spaces, &boxes, &mut out);
        for (i, space) in spaces.iter().enumerate().filter(|(_, s)| s.scanned) {
            // No floor under furniture, over stairwells' flights or in shafts; no ceiling where flights go up.
            let within = |h: &Vec<Point2>| inside(&space.ring, centroid(h));
            let mut holes: Vec<Vec<Point2>> = boxes
                .iter()
                .filter(|b| b.0 == i)
                .map(|b| rect(b.1.lo, b.1.hi))
                .collect();
            holes.extend(not_allowed.iter().filter(|h| within(h)).cloned());
            let mut ceiling_holes = holes.clone();
            ceiling_holes.retain(|h| not_allowed.contains(h));
            for h in stairs_here.iter().chain(&stairs_below).filter(|h| within(h)) {
                if !holes.contains(h) {
                    holes.push(h.clone());
                }
            }
            ceiling_holes.extend(stairs_here.iter().filter(|h| within(h)).cloned());
            out.push(Surface::Horizontal {
                ring: space.ring.clone(),
                holes,
                z: floor,
                color: FLOOR,
            });
            out.push(Surface::Horizontal {
                ring: space.ring.clone(),
                holes: ceiling_holes,
                z: ceiling,
                color: CEILING,
            });
        }
        for (_, b) in &boxes {
            box_faces(b, floor, &mut out);
        }
        if let Some(next) = plan.levels.iter().find(|l| l.level == level.level + 1) {
            for f in plan.features_on(level.level) {
                if let FeatureKind::Stairs {
                    polygon,
                    bottom_edge,
                    top_edge,
                    ..
                } = &f.kind
                {
                    stairs(polygon, bottom_edge, top_edge, floor, next.elevation, &mut out);
                }
            }
        }
    }
    (out, scanned_ids)
}

fn centroid(ring: &[Point2]) -> Point2 {
    let (lo, hi) = bbox(ring);
    [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])]
}

fn stairs_polygons(plan: &FloorPlan, level: i32) -> Vec<Vec<Point2>> {
    plan.features_on(level)
        .filter_map(|f| match &f.kind {
            FeatureKind::Stairs { polygon, .. } => Some(polygon.clone()),
            _ => None,
        })
        .collect()
}

/// The rooms of a level; open offices are scanned with probability `room_coverage`.
fn spaces(plan: &FloorPlan, level: i32, cfg: &ScanConfig, rng: &mut StdRng) -> Vec<Space> {
    plan.features_on(level)
        .filter_map(|f| match &f.kind {
            FeatureKind::Room { polygon, name, closed } => {
                let always = name.as_deref().is_some_and(circulation);
                let scanned = !closed && (always || rng.random_bool(cfg.room_coverage.clamp(0.0, 1.0)));
                let id = f.id.clone().unwrap_or_else(|| format!("L{level}-room"));
                Some(Space {
                    id,
                    ring: polygon.clone(),
                    scanned,
                })
            }
            _ => None,
        })
        .collect()
}

/// The smallest scanned space containing `p`, by index.
fn space_at(spaces: &[Space], p: Point2) -> Option<usize> {
    let mut best: Option<(usize, f64)> = None;
    for (i, s) in spaces.iter().enumerate() {
        if s.scanned && inside(&s.ring, p) {
            let a = ring_area(&s.ring);
            if best.is_none_or(|b| a < b.1) {
                best = Some((i, a));
            }
        }
    }
    best.map(|b| b.0)
}

/// A desk in the middle and a cupboard against the west wall of every scanned office.
fn furniture(spaces: &[Space], rng: &mut StdRng) -> Vec<(usize, Box3)> {
    let mut out = Vec::new();
    for (i, s) in spaces.iter().enumerate() {
        let (lo, hi) = bbox(&s.ring);
        let (w, d) = (hi[0] - lo[0], hi[1] - lo[1]);
        let is_office = s.scanned && !(circulation(&s.id) || w > 12.0 || d > 12.0 || w < 3.0 || d < 3.0);
        if !is_office {
            continue;
        }
        let c = [
            lo[0] + w * rng.random_range(0.4..0.6),
            lo[1] + d * rng.random_range(0.4..0.6),
        ];
        let desk = Box3 {
            lo: [c[0] - 0.8, c[1] - 0.4],
            hi: [c[0] + 0.8, c[1] + 0.4],
            height: 0.75,
            color: WOOD,
            back: None,
        };
        let y = rng.random_range(lo[1] + 0.8..hi[1] - 1.8);
        let cupboard = Box3 {
            lo: [lo[0] + 0.02, y],
            hi: [lo[0] + 0.47, y + 1.0],
            height: 2.0,
            color: CUPBOARD,
            back: Some(0),
        };
        out.push((i, desk));
        out.push((i, cupboard));
    }
    out
}

/// Top and the four sides of a box, less the side against a wall.
fn box_faces(b: &Box3, floor: f64, out: &mut Vec<Surface>) {
    let (lo, hi, z1) = (b.lo, b.hi, floor + b.height);
    let sides = [
        ([lo[0], lo[1]], [lo[0], hi[1]]),
        ([hi[0], lo[1]], [hi[0], hi[1]]),
        (lo, [hi[0], lo[1]]),
        ([lo[0], hi[1]], hi),
    ];
    for (k, (a, c)) in sides.into_iter().enumerate() {
        if b.back != Some(k) {
            out.push(Surface::Vertical {
                a,
                b: c,
                z0: floor,
                z1,
                color: b.color,
            });
        }
    }
    out.push(Surface::Horizontal {
        ring: rect(lo, hi),
        holes: vec![],
        z: z1,
        color: b.color,
    });
}

/// Wall pieces (and the lintels over doors) seen from a scanned space; glass is not seen.
fn walls(
    plan: &FloorPlan,
    level: i32,
    (floor, ceiling): (f64, f64),
    spaces: &[Space],
    boxes: &[(usize, Box3)],
    out: &mut Vec<Surface>,
) {
    for f in plan.features_on(level) {
        let (line, z0) = match &f.kind {
            FeatureKind::Wall { material: Some(m), .. } if m == "glass" => continue,
            FeatureKind::Wall { line, .. } => (line, floor),
            FeatureKind::Door { line } => (line, floor + DOOR_HEIGHT),
            _ => continue,
        };
        for seg in line.windows(2) {
            let (a, b) = (seg[0], seg[1]);
            let len = (b[0] - a[0]).hypot(b[1] - a[1]);
            let n = (len / PIECE).ceil().max(1.0) as usize;
            let normal = [-(b[1] - a[1]) / len, (b[0] - a[0]) / len];
            for k in 0..n {
                let (t0, t1) = (k as f64 / n as f64, (k + 1) as f64 / n as f64);
                let p = |t: f64| [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])];
                let m = p(0.5 * (t0 + t1));
                // The lowest z seen from either side: a cupboard hides the wall up to its height.
                let seen_from = |side: f64| -> Option<f64> {
                    let q = [m[0] + side * 0.15 * normal[0], m[1] + side * 0.15 * normal[1]];
                    let i = space_at(spaces, q)?;
                    let hidden = boxes
                        .iter()
                        .filter(|(j, b)| *j == i && b.back.is_some())
                        .find(|(_, b)| {
                            let r = [m[0] + side * 0.1 * normal[0], m[1] + side * 0.1 * normal[1]];
                            (b.lo[0]..=b.hi[0]).contains(&r[0]) && (b.lo[1]..=b.hi[1]).contains(&r[1])
                        });
                    Some(hidden.map_or(z0, |(_, b)| z0.max(floor + b.height)))
                };
                let low = match (seen_from(1.0), seen_from(-1.0)) {
                    (Some(x), Some(y)) => x.min(y),
                    (Some(x), None) | (None, Some(x)) => x,
                    (None, None) => continue,
                };
                if low < ceiling {
                    out.push(Surface::Vertical {
                        a: p(t0),
                        b: p(t1),
                        z0: low,
                        z1: ceiling,
                        color: WALL,
                    });
                }
            }
        }
    }
}

/// A dog-leg stair: up the flight above the bottom edge to the half landing, back up the
/// flight above the top edge; treads and risers of `STEPS` steps each.
fn stairs(polygon: &[Point2], bottom: &[Point2; 2], top: &[Point2; 2], z0: f64, z1: f64, out: &mut Vec<Surface>) {
    let (_, hi) = bbox(polygon);
    let half = 0.5 * (z0 + z1);
    let rise = (half - z0) / STEPS as f64;
    let run = (FLIGHT_HEAD - FLIGHT_FOOT) / STEPS as f64;
    let xs = |e: &[Point2; 2]| (e[0][0].min(e[1][0]), e[0][0].max(e[1][0]));
    let (b, t) = (xs(bottom), xs(top));
    // One step across `x`: its riser at `y` up to `z`, then its tread `tread` at `z`.
    let mut step = |x: (f64, f64), y: f64, z: f64, tread: Vec<Point2>| {
        out.push(Surface::Vertical {
            a: [x.0, y],
            b: [x.1, y],
            z0: z - rise,
            z1: z,
            color: STAIR,
        });
        out.push(Surface::Horizontal {
            ring: tread,
            holes: vec![],
            z,
            color: STAIR,
        });
    };
    for k in 0..STEPS {
        let kf = k as f64;
        // First flight: rising northwards from the foot.
        let (y, z) = (FLIGHT_FOOT + kf * run, z0 + (kf + 1.0) * rise);
        step(b, y, z, rect([b.0, y], [b.1, y + run]));
        // Second flight: rising southwards from the half landing.
        let (y, z) = (FLIGHT_HEAD - kf * run, half + (kf + 1.0) * rise);
        step(t, y, z, rect([t.0, y - run], [t.1, y]));
    }
    let landing = rect([b.0.min(t.0), FLIGHT_HEAD], [b.1.max(t.1), hi[1]]);
    out.push(Surface::Horizontal {
        ring: landing,
        holes: vec![],
        z: half,
        color: STAIR,
    });
}
