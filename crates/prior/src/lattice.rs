//! The 2.5D walkable lattice the gas diffuses on: one square grid of cells per level and one per
//! stairs, all aligned to the same origin. A cell is a node when its centre is walkable in its
//! region; each node knows its east, north, west and south neighbour. Walls cut the link between
//! two cells unless the cut lies in a door; a stairs is linked to its `from_level` across its
//! bottom edge and to its `to_level` across its top edge (the paper's entrance and exit).

use floorplan::validate::{distance_to_segment, point_in_ring, segment_intersection};
use floorplan::{FeatureKind, FloorPlan, Point2};

/// No neighbour in that direction.
pub const NONE: u32 = u32::MAX;
/// Directions of the four neighbour slots: east, north, west, south.
pub const DIRS: [(i32, i32); 4] = [(1, 0), (0, 1), (-1, 0), (0, -1)];

/// What a region of the lattice is.
#[derive(Clone, Debug, PartialEq)]
pub enum Region {
    /// A level of the plan (index into `plan.levels`).
    Level { index: usize, level: i32, elevation: f64 },
    /// A stairs feature (index into `plan.features`), between two level regions.
    Stairs { feature: usize, from: usize, to: usize },
}

/// One walkable cell.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Node {
    pub region: u16,
    pub i: u32,
    pub j: u32,
}

/// The lattice: cells of side `cell` whose (0, 0) corner is `origin`.
pub struct Lattice {
    pub cell: f64,
    pub origin: Point2,
    pub nx: usize,
    pub ny: usize,
    pub regions: Vec<Region>,
    pub nodes: Vec<Node>,
    /// East, north, west, south neighbour of each node, or [`NONE`].
    pub neighbours: Vec<[u32; 4]>,
    /// Per region, the node of each cell (`j * nx + i`), or [`NONE`].
    grid: Vec<Vec<u32>>,
}

/// The segments of one level that stop gas, and the doors that let it through.
struct LevelWalls {
    walls: Vec<[Point2; 2]>,
    doors: Vec<[Point2; 2]>,
}

impl Lattice {
    /// Rasterise the plan. `door_tolerance`: a wall cut this close to a door line is an opening.
    pub fn build(plan: &FloorPlan, cell: f64, door_tolerance: f64) -> Lattice {
        let (origin, nx, ny) = frame(plan, cell);
        let mut lat = Lattice {
            cell,
            origin,
            nx,
            ny,
            regions: Vec::new(),
            nodes: Vec::new(),
            neighbours: Vec::new(),
            grid: Vec::new(),
        };
        let walls: Vec<LevelWalls> = plan.levels.iter().map(|l| level_walls(plan, l.level)).collect();
        // Levels first, so that region index = level index.
        for (index, l) in plan.levels.iter().enumerate() {
            let walkable = level_walkable(plan, l.level);
            lat.add_region(
                Region::Level {
                    index,
                    level: l.level,
                    elevation: l.elevation,
                },
                &walkable,
                &walls[index],
                door_tolerance,
            );
        }
        for (feature, f) in plan.features.iter().enumerate() {
            let FeatureKind::Stairs {
                polygon,
                from_level,
                to_level,
                ..
            } = &f.kind
            else {
                continue;
            };
            let (Some(from), Some(to)) = (level_index(plan, *from_level), level_index(plan, *to_level)) else {
                continue;
            };
            let inside = |p: Point2| point_in_ring(p, polygon);
            lat.add_region(
                Region::Stairs { feature, from, to },
                &inside,
                &walls[from],
                door_tolerance,
            );
        }
        lat.link_stairs(plan);
        lat
    }

    /// Centre of cell (i, j), metres.
    pub fn cell_center(&self, i: u32, j: u32) -> Point2 {
        [
            self.origin[0] + (f64::from(i) + 0.5) * self.cell,
            self.origin[1] + (f64::from(j) + 0.5) * self.cell,
        ]
    }

    /// Centre of a node, metres.
    pub fn node_center(&self, n: u32) -> Point2 {
        let node = self.nodes[n as usize];
        self.cell_center(node.i, node.j)
    }

    /// The node of `region` whose cell holds point p, if that cell is walkable there.
    pub fn node_at(&self, region: usize, p: Point2) -> Option<u32> {
        let i = ((p[0] - self.origin[0]) / self.cell).floor();
        let j = ((p[1] - self.origin[1]) / self.cell).floor();
        if i < 0.0 || j < 0.0 || i >= self.nx as f64 || j >= self.ny as f64 {
            return None;
        }
        let n = self.grid[region][j as usize * self.nx + i as usize];
        (n != NONE).then_some(n)
    }

    /// Nodes of region `r`, in cell order.
    pub fn region_nodes(&self, r: usize) -> impl Iterator<Item = u32> + '_ {
        self.grid[r].iter().copied().filter(|&n| n != NONE)
    }

    /// Add the walkable cells of one region and link them where no wall cuts the link.
    fn add_region(
        &mut self,
        region: Region,
        walkable: &dyn Fn(Point2) -> bool,
        walls: &LevelWalls,
        door_tolerance: f64,
    ) {
        let r = self.regions.len() as u16;
        let mut grid = vec![NONE; self.nx * self.ny];
        for j in 0..self.ny as u32 {
            for i in 0..self.nx as u32 {
                if walkable(self.cell_center(i, j)) {
                    grid[j as usize * self.nx + i as usize] = self.nodes.len() as u32;
                    self.nodes.push(Node { region: r, i, j });
                    self.neighbours.push([NONE; 4]);
                }
            }
        }
        let cut = self.wall_cuts(walls, door_tolerance);
        for j in 0..self.ny {
            for i in 0..self.nx {
                let a = grid[j * self.nx + i];
                if a == NONE {
                    continue;
                }
                // East (slot 0) and north (slot 1); the reverse slots follow.
                for (slot, (di, dj)) in [(0usize, (1usize, 0usize)), (1, (0, 1))] {
                    let (ni, nj) = (i + di, j + dj);
                    if ni >= self.nx || nj >= self.ny || cut[slot][j * self.nx + i] {
                        continue;
                    }
                    let b = grid[nj * self.nx + ni];
                    if b != NONE {
                        self.neighbours[a as usize][slot] = b;
                        self.neighbours[b as usize][slot + 2] = a;
                    }
                }
            }
        }
        self.regions.push(region);
        self.grid.push(grid);
    }

    /// Which east and north links of every cell a wall cuts (outside doors).
    fn wall_cuts(&self, walls: &LevelWalls, door_tolerance: f64) -> [Vec<bool>; 2] {
        let mut cut = [vec![false; self.nx * self.ny], vec![false; self.nx * self.ny]];
        for w in &walls.walls {
            let lo = |k: usize| ((w[0][k].min(w[1][k]) - self.origin[k]) / self.cell).floor() as i64 - 1;
            let hi = |k: usize| ((w[0][k].max(w[1][k]) - self.origin[k]) / self.cell).floor() as i64 + 1;
            for j in lo(1).max(0)..=hi(1).min(self.ny as i64 - 1) {
                for i in lo(0).max(0)..=hi(0).min(self.nx as i64 - 1) {
                    let c = self.cell_center(i as u32, j as u32);
                    for (slot, next) in [[c[0] + self.cell, c[1]], [c[0], c[1] + self.cell]]
                        .into_iter()
                        .enumerate()
                    {
                        let Some(p) = segment_intersection(c, next, w[0], w[1]) else {
                            continue;
                        };
                        let in_door = walls
                            .doors
                            .iter()
                            .any(|d| distance_to_segment(p, d[0], d[1]) <= door_tolerance);
                        if !in_door {
                            cut[slot][j as usize * self.nx + i as usize] = true;
                        }
                    }
                }
            }
        }
        cut
    }

    /// Link each stairs cell to the level cell across its bottom edge (from_level) or top edge
    /// (to_level), both ways.
    fn link_stairs(&mut self, plan: &FloorPlan) {
        for r in 0..self.regions.len() {
            let Region::Stairs { feature, from, to } = self.regions[r] else {
                continue;
            };
            let FeatureKind::Stairs {
                bottom_edge, top_edge, ..
            } = &plan.features[feature].kind
            else {
                continue;
            };
            let ends = [
                (from, extend(*bottom_edge, self.cell / 2.0)),
                (to, extend(*top_edge, self.cell / 2.0)),
            ];
            let stairs: Vec<u32> = self.region_nodes(r).collect();
            for s in stairs {
                let Node { i, j, .. } = self.nodes[s as usize];
                for (slot, (di, dj)) in DIRS.iter().enumerate() {
                    if self.neighbours[s as usize][slot] != NONE {
                        continue;
                    }
                    let (ni, nj) = (i as i64 + *di as i64, j as i64 + *dj as i64);
                    if ni < 0 || nj < 0 || ni >= self.nx as i64 || nj >= self.ny as i64 {
                        continue;
                    }
                    let (a, b) = (self.cell_center(i, j), self.cell_center(ni as u32, nj as u32));
                    for (level, edge) in ends {
                        let l = self.grid[level][nj as usize * self.nx + ni as usize];
                        let opposite = (slot + 2) % 4;
                        if l != NONE
                            && self.neighbours[l as usize][opposite] == NONE
                            && segment_intersection(a, b, edge[0], edge[1]).is_some()
                        {
                            self.neighbours[s as usize][slot] = l;
                            self.neighbours[l as usize][opposite] = s;
                            break;
                        }
                    }
                }
            }
        }
    }

    /// How many links stairs region `r` has to the level region `level`.
    pub fn links_between(&self, r: usize, level: usize) -> usize {
        self.region_nodes(r)
            .map(|s| {
                self.neighbours[s as usize]
                    .iter()
                    .filter(|&&n| n != NONE && self.nodes[n as usize].region as usize == level)
                    .count()
            })
            .sum()
    }
}

/// The cell frame covering every feature, with a margin of two cells.
fn frame(plan: &FloorPlan, cell: f64) -> (Point2, usize, usize) {
    let (mut lo, mut hi) = ([f64::MAX; 2], [f64::MIN; 2]);
    for f in &plan.features {
        for p in feature_points(&f.kind) {
            for k in 0..2 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
    }
    if lo[0] > hi[0] {
        return ([0.0, 0.0], 0, 0);
    }
    let origin = [lo[0] - 2.0 * cell, lo[1] - 2.0 * cell];
    let n = |k: usize| ((hi[k] - origin[k]) / cell).ceil() as usize + 2;
    (origin, n(0), n(1))
}

fn feature_points(kind: &FeatureKind) -> Vec<Point2> {
    match kind {
        FeatureKind::Wall { line, .. } | FeatureKind::Door { line } => line.clone(),
        FeatureKind::Stairs { polygon, .. }
        | FeatureKind::Room { polygon, .. }
        | FeatureKind::Outline { polygon }
        | FeatureKind::NotAllowed { polygon } => polygon.clone(),
        FeatureKind::Gtp { .. } => Vec::new(),
    }
}

pub fn level_index(plan: &FloorPlan, level: i32) -> Option<usize> {
    plan.levels.iter().position(|l| l.level == level)
}

/// Walls and doors of one level as segments.
fn level_walls(plan: &FloorPlan, level: i32) -> LevelWalls {
    let mut lw = LevelWalls {
        walls: Vec::new(),
        doors: Vec::new(),
    };
    for f in plan.features.iter().filter(|f| f.level == level) {
        match &f.kind {
            FeatureKind::Wall { line, .. } => lw.walls.extend(line.windows(2).map(|s| [s[0], s[1]])),
            FeatureKind::Door { line } => lw.doors.extend(line.windows(2).map(|s| [s[0], s[1]])),
            _ => {}
        }
    }
    lw
}

/// The walkable test of a level: inside an outline (or, without outlines, an open room); not in
/// a closed room, a `not_allowed` area, or the footprint of stairs that start or end here.
fn level_walkable(plan: &FloorPlan, level: i32) -> impl Fn(Point2) -> bool + '_ {
    let on_level = move |f: &&floorplan::Feature| f.level == level;
    let outlines: Vec<&Vec<Point2>> = plan
        .features
        .iter()
        .filter(on_level)
        .filter_map(|f| match &f.kind {
            FeatureKind::Outline { polygon } => Some(polygon),
            _ => None,
        })
        .collect();
    let open_rooms: Vec<&Vec<Point2>> = plan
        .features
        .iter()
        .filter(on_level)
        .filter_map(|f| match &f.kind {
            FeatureKind::Room {
                polygon, closed: false, ..
            } => Some(polygon),
            _ => None,
        })
        .collect();
    let excluded: Vec<&Vec<Point2>> = plan
        .features
        .iter()
        .filter_map(|f| match &f.kind {
            FeatureKind::Room {
                polygon, closed: true, ..
            }
            | FeatureKind::NotAllowed { polygon }
                if f.level == level =>
            {
                Some(polygon)
            }
            FeatureKind::Stairs {
                polygon,
                from_level,
                to_level,
                ..
            } if *from_level == level || *to_level == level => Some(polygon),
            _ => None,
        })
        .collect();
    let areas = if outlines.is_empty() { open_rooms } else { outlines };
    move |p| areas.iter().any(|a| point_in_ring(p, a)) && !excluded.iter().any(|a| point_in_ring(p, a))
}

/// A segment lengthened by `by` at both ends (so that cells whose link grazes its end still count).
fn extend(e: [Point2; 2], by: f64) -> [Point2; 2] {
    let d = [e[1][0] - e[0][0], e[1][1] - e[0][1]];
    let len = d[0].hypot(d[1]).max(1e-12);
    let u = [d[0] / len * by, d[1] / len * by];
    [[e[0][0] - u[0], e[0][1] - u[1]], [e[1][0] + u[0], e[1][1] + u[1]]]
}
