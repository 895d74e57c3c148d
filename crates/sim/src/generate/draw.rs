//! Drawing a generated building level by level: outlines, walls with their doors, rooms,
//! stairwells, pillars, desks and atrium voids as plan features, and at the same time the walking
//! graph's nodes and areas (see `nav`).

use floorplan::{Feature, FeatureKind, Level, Point2};
use rand::RngExt;
use rand::rngs::StdRng;

use super::frame::{Frame, Rect};
use super::nav::{Area, Graph};
use super::stairs;
use super::{Hub, RoomTour, Section, Settings, Well, Wing, draw_range};
use crate::route::Gait;

/// What a stretch of a wing is on one level.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Segment {
    /// A corridor with a band of rooms on each side.
    Rooms,
    /// One open space across the wing.
    Open {
        name: &'static str,
        pillars: bool,
        desk: bool,
        void: bool,
    },
}

/// The nodes of one stairwell on one level.
struct WellLevel {
    level: i32,
    z: f64,
    nodes: Vec<usize>,
}

pub(crate) struct Draw {
    rng: StdRng,
    settings: Settings,
    section: Section,
    wings: Vec<Wing>,
    hubs: Vec<Hub>,
    pub wells: Vec<Well>,
    hall: (f64, f64),
    atrium_floors: i32,
    pub features: Vec<Feature>,
    pub graph: Graph,
    pub gtps: Vec<(String, usize)>,
    pub rooms: Vec<RoomTour>,
    well_levels: Vec<Vec<WellLevel>>,
    /// The ground floor's entrance hall area.
    hall_area: Option<usize>,
    level: i32,
    z: f64,
    gtp_count: usize,
}

impl Draw {
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        rng: StdRng,
        settings: &Settings,
        section: Section,
        wings: Vec<Wing>,
        hubs: Vec<Hub>,
        wells: Vec<Well>,
        hall: (f64, f64),
        atrium_floors: i32,
    ) -> Draw {
        let n = wells.len();
        Draw {
            rng,
            settings: settings.clone(),
            section,
            wings,
            hubs,
            wells,
            hall,
            atrium_floors,
            features: Vec::new(),
            graph: Graph::default(),
            gtps: Vec::new(),
            rooms: Vec::new(),
            well_levels: (0..n).map(|_| Vec::new()).collect(),
            hall_area: None,
            level: 0,
            z: 0.0,
            gtp_count: 0,
        }
    }

    pub fn gtp_node(&self, name: &str) -> Option<usize> {
        self.gtps.iter().find(|g| g.0 == name).map(|g| g.1)
    }

    fn push(&mut self, id: Option<String>, kind: FeatureKind) {
        self.features.push(Feature {
            id,
            level: self.level,
            kind,
        });
    }

    fn wall(&mut self, line: Vec<Point2>, material: &str) {
        let material = Some(material.to_string());
        self.push(None, FeatureKind::Wall { line, material });
    }

    fn room(&mut self, id: String, r: Rect, name: &str, closed: bool) {
        self.push(
            Some(id),
            FeatureKind::Room {
                polygon: r.ring(),
                name: Some(name.into()),
                closed,
            },
        );
    }

    /// A GTP at `node` (named after the level and a running number).
    fn gtp(&mut self, node: usize) {
        self.gtp_count += 1;
        let name = format!("{}G{}", self.level, self.gtp_count);
        let at = self.graph.nodes[node].at;
        self.push(
            Some(name.clone()),
            FeatureKind::Gtp {
                name: name.clone(),
                point: [at[0], at[1]],
            },
        );
        self.gtps.push((name, node));
    }

    /// A wall along the line y = `y` of `frame` from x0 to x1, with doors (gaps bridged by door
    /// lines) and gaps left for what draws its own wall there (`skips`).
    fn cut_wall(
        &mut self,
        frame: &Frame,
        y: f64,
        x0: f64,
        x1: f64,
        doors: &[(f64, f64, String)],
        skips: &[(f64, f64)],
    ) {
        let mut cuts = vec![x0, x1];
        cuts.extend(doors.iter().flat_map(|d| [d.0, d.1]));
        cuts.extend(skips.iter().flat_map(|s| [s.0.clamp(x0, x1), s.1.clamp(x0, x1)]));
        cuts.sort_by(f64::total_cmp);
        cuts.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
        for w in cuts.windows(2) {
            let mid = 0.5 * (w[0] + w[1]);
            if skips.iter().any(|s| s.0 < mid && mid < s.1) {
                continue;
            }
            let (a, b) = (frame.at([w[0], y]), frame.at([w[1], y]));
            if let Some(d) = doors.iter().find(|d| d.0 < mid && mid < d.1) {
                self.push(Some(d.2.clone()), FeatureKind::Door { line: vec![a, b] });
            } else {
                self.wall(vec![a, b], "concrete");
            }
        }
    }

    /// A square pillar (or a desk): walled round and not allowed.
    fn block(&mut self, r: Rect, id: String) -> Rect {
        self.wall(r.ring(), "concrete");
        self.push(Some(id), FeatureKind::NotAllowed { polygon: r.ring() });
        r
    }

    /// The band frame of a wing's side: x along the wing, y away from the corridor wall.
    fn band_frame(&self, wing: usize, side: f64) -> Frame {
        let s = self.section;
        let y = if side > 0.0 { s.band + s.corridor } else { s.band };
        self.wings[wing].frame.band(0.0, y, side)
    }

    fn segments(&mut self, wing: usize, level: i32) -> Vec<(f64, f64, Segment)> {
        let len = self.wings[wing].len;
        let open_plan = level >= 1 && self.rng.random_bool(self.settings.open_plan.clamp(0.0, 1.0));
        let (h0, h1) = self.hall;
        let atrium = wing == 0 && level >= 1 && level <= self.atrium_floors;
        if wing == 0 && level == 0 {
            let hall = Segment::Open {
                name: "Entrance hall",
                pillars: true,
                desk: true,
                void: false,
            };
            return vec![(0.0, h0, Segment::Rooms), (h0, h1, hall), (h1, len, Segment::Rooms)];
        }
        if open_plan {
            let open = Segment::Open {
                name: "Open-plan office",
                pillars: true,
                desk: false,
                void: atrium,
            };
            return vec![(0.0, len, open)];
        }
        if atrium {
            let gallery = Segment::Open {
                name: "Atrium gallery",
                pillars: false,
                desk: false,
                void: true,
            };
            return vec![(0.0, h0, Segment::Rooms), (h0, h1, gallery), (h1, len, Segment::Rooms)];
        }
        vec![(0.0, len, Segment::Rooms)]
    }

    /// Everything on one level.
    pub fn level(&mut self, l: &Level) {
        self.level = l.level;
        self.z = l.elevation;
        self.gtp_count = 0;
        let d = self.section.depth();
        for w in 0..self.wings.len() {
            let r = self.wings[w].frame.rect(0.0, 0.0, self.wings[w].len, d);
            self.push(None, FeatureKind::Outline { polygon: r.ring() });
        }
        for h in 0..self.hubs.len() {
            let r = self.hubs[h].rect;
            self.push(None, FeatureKind::Outline { polygon: r.ring() });
        }
        let hub_areas: Vec<usize> = (0..self.hubs.len()).map(|h| self.hub(h)).collect();
        for w in 0..self.wings.len() {
            self.wing(w, &hub_areas);
        }
    }

    /// A hall where wings meet: walls on its outside sides, a pillar in the middle.
    fn hub(&mut self, h: usize) -> usize {
        let Hub { rect, exterior } = self.hubs[h].clone();
        let level = self.level;
        self.room(format!("L{level}-H{h}"), rect, "Hall", false);
        let (a, b) = (rect.min, rect.max);
        let sides = [
            ([a[0], a[1]], [b[0], a[1]]),
            ([b[0], a[1]], [b[0], b[1]]),
            ([b[0], b[1]], [a[0], b[1]]),
            ([a[0], b[1]], [a[0], a[1]]),
        ];
        for (k, (p, q)) in sides.into_iter().enumerate() {
            if exterior[k] {
                self.wall(vec![p, q], "concrete");
            }
        }
        let c = rect.centre();
        let pillar = self.block(
            Rect::spanning([c[0] - 0.3, c[1] - 0.3], [c[0] + 0.3, c[1] + 0.3]),
            format!("L{level}-H{h}-pillar"),
        );
        let area = self.graph.area(Area {
            level,
            rect,
            obstacles: vec![pillar],
            nodes: Vec::new(),
            gait: Gait::Corridor,
            open: true,
        });
        let q = 0.25 * (b[0] - a[0]);
        let mut first = None;
        for (dx, dy) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
            let n = self.graph.node_in(area, [c[0] + dx * q, c[1] + dy * q], self.z);
            first.get_or_insert(n);
        }
        if let Some(n) = first {
            self.gtp(n);
        }
        area
    }

    fn wing(&mut self, w: usize, hub_areas: &[usize]) {
        let level = self.level;
        let s = self.section;
        let d = s.depth();
        let yc = s.centre();
        let wing = self.wings[w].clone();
        let f = wing.frame;
        let len = wing.len;
        // The long outside walls; the entrance is in the south wall of the ground floor's hall.
        let entrance = if w == 0 && level == 0 {
            let m = 0.5 * (self.hall.0 + self.hall.1);
            vec![(m - 0.9, m + 0.9, "L0-entrance".to_string())]
        } else {
            vec![]
        };
        self.cut_wall(&f, 0.0, 0.0, len, &entrance, &[]);
        self.cut_wall(&f, d, 0.0, len, &[], &[]);
        for (end, x) in [(0, 0.0), (1, len)] {
            if wing.joined[end] {
                self.wall(vec![f.at([x, 0.0]), f.at([x, s.band])], "concrete");
                self.wall(vec![f.at([x, s.band + s.corridor]), f.at([x, d])], "concrete");
            } else {
                self.wall(vec![f.at([x, 0.0]), f.at([x, d])], "concrete");
            }
        }
        let segments = self.segments(w, level);
        let wells: Vec<usize> = (0..self.wells.len()).filter(|&k| self.wells[k].wing == w).collect();
        let mut areas = Vec::new();
        for (i, &(x0, x1, seg)) in segments.iter().enumerate() {
            let area = match seg {
                Segment::Rooms => self.rooms_segment(w, i, x0, x1, &wells),
                Segment::Open { .. } => self.open_segment(w, i, x0, x1, seg, &wells),
            };
            areas.push(area);
        }
        // Between stretches: the band walls, the corridor left open, one node in the opening.
        for i in 1..segments.len() {
            let x = segments[i].0;
            self.wall(vec![f.at([x, 0.0]), f.at([x, s.band])], "concrete");
            self.wall(vec![f.at([x, s.band + s.corridor]), f.at([x, d])], "concrete");
            let n = self.graph.node_in(areas[i - 1], f.at([x, yc]), self.z);
            self.graph.areas[areas[i]].nodes.push(n);
        }
        // Into the halls at joined ends.
        for (end, x) in [(0, 0.0), (1, len)] {
            if !wing.joined[end] {
                continue;
            }
            let p = f.at([x, yc]);
            let area = if end == 0 { areas[0] } else { areas[areas.len() - 1] };
            let n = self.graph.node_in(area, p, self.z);
            if let Some(h) = (0..self.hubs.len()).find(|&h| self.hubs[h].rect.inflated(1e-6).contains(p)) {
                self.graph.areas[hub_areas[h]].nodes.push(n);
            }
        }
        // Stairwells, their doors opening onto the stretch they stand in.
        for k in wells {
            let mid = self.wells[k].x0 + 0.5 * self.wells[k].width;
            let i = segments.iter().position(|sg| sg.0 <= mid && mid < sg.1).unwrap_or(0);
            self.well(k, areas[i]);
        }
        if w == 0 && level == 0 {
            self.hall_area = segments
                .iter()
                .position(|sg| matches!(sg.2, Segment::Open { .. }))
                .map(|i| areas[i]);
        }
    }

    /// The wells of wing `w` on side `side` overlapping [x0, x1].
    fn well_spans(&self, wells: &[usize], side: f64, x0: f64, x1: f64) -> Vec<(f64, f64)> {
        let mut spans: Vec<(f64, f64)> = wells
            .iter()
            .map(|&k| &self.wells[k])
            .filter(|wl| wl.side == side && wl.x0 < x1 && wl.x0 + wl.width > x0)
            .map(|wl| (wl.x0, wl.x0 + wl.width))
            .collect();
        spans.sort_by(|a, b| a.0.total_cmp(&b.0));
        spans
    }

    /// A corridor with rooms on both sides; returns the corridor's area.
    fn rooms_segment(&mut self, w: usize, i: usize, x0: f64, x1: f64, wells: &[usize]) -> usize {
        let level = self.level;
        let s = self.section;
        let f = self.wings[w].frame;
        let corridor = f.rect(x0, s.band, x1, s.band + s.corridor);
        self.room(format!("L{level}-W{w}-C{i}"), corridor, "Corridor", false);
        let area = self.graph.area(Area {
            level,
            rect: corridor,
            obstacles: vec![],
            nodes: Vec::new(),
            gait: Gait::Corridor,
            open: false,
        });
        let mid = self.graph.node_in(area, f.at([0.5 * (x0 + x1), s.centre()]), self.z);
        self.gtp(mid);
        for side in [1.0, -1.0] {
            let band = self.band_frame(w, side);
            let spans = self.well_spans(wells, side, x0, x1);
            // The free stretches between stairwells, cut into rooms.
            let mut free = Vec::new();
            let mut at = x0;
            for &(a, b) in &spans {
                if a > at {
                    free.push((at, a));
                }
                at = at.max(b);
            }
            if x1 > at {
                free.push((at, x1));
            }
            let mut doors = Vec::new();
            let tag = if side > 0.0 { 'N' } else { 'S' };
            let mut count = 0;
            for (f0, f1) in free {
                let mut cur = f0;
                while f1 - cur > 1e-6 {
                    let want = draw_range(&mut self.rng, self.settings.room_width);
                    let wdt = if f1 - cur - want < self.settings.room_width.0 {
                        f1 - cur
                    } else {
                        want
                    };
                    if cur > f0 + 1e-6 {
                        self.wall(vec![band.at([cur, 0.0]), band.at([cur, s.band])], "concrete");
                    }
                    let id = format!("L{level}-W{w}{tag}{count:02}");
                    count += 1;
                    if let Some(door) = self.band_room(&band, &id, cur, cur + wdt, area) {
                        doors.push(door);
                    }
                    cur += wdt;
                }
            }
            self.cut_wall(&band, 0.0, x0, x1, &doors, &spans);
        }
        area
    }

    /// One room of a band, [x0, x1] along it; returns its door on the corridor wall, if any.
    fn band_room(&mut self, band: &Frame, id: &str, x0: f64, x1: f64, corridor: usize) -> Option<(f64, f64, String)> {
        let s = self.section;
        let r = band.rect(x0, 0.0, x1, s.band);
        let width = x1 - x0;
        if width < 2.5 {
            self.room(id.into(), r, "Technical room", true);
            return None;
        }
        let p_closed = if self.level < 0 {
            0.6
        } else {
            self.settings.closed_rooms
        };
        let closed = self.rng.random_bool(p_closed.clamp(0.0, 1.0));
        let name = if closed {
            if self.level < 0 { "Storage" } else { "Technical room" }
        } else if self.level < 0 {
            "Workshop"
        } else {
            ["Office", "Office", "Office", "Meeting room", "Kitchen", "Copy room"][self.rng.random_range(0..6)]
        };
        self.room(id.into(), r, name, closed);
        let dx = x0 + self.rng.random_range(0.3..width - 1.3);
        let door = (dx, dx + 1.0, format!("{id}-door"));
        if !closed {
            let c = dx + 0.5;
            let level = self.level;
            let outside = self.graph.node_in(corridor, band.at([c, -0.5]), self.z);
            let area = self.graph.area(Area {
                level,
                rect: r,
                obstacles: vec![],
                nodes: Vec::new(),
                gait: Gait::Room,
                open: false,
            });
            let inside = self.graph.node_in(area, band.at([c, 0.6]), self.z);
            self.graph.join(outside, inside, vec![], Gait::Door);
            let (a, b, y0, y1) = (x0 + 0.8, x1 - 0.8, 0.8, s.band - 0.8);
            let tour = [[a, y0], [b, y0], [b, y1], [a, y1]]
                .into_iter()
                .map(|p| self.graph.node_in(area, band.at(p), self.z))
                .collect();
            self.rooms.push(RoomTour {
                id: id.into(),
                level,
                door: inside,
                tour,
            });
        }
        Some(door)
    }

    /// One open space across the wing (a hall, an open-plan floor, an atrium gallery).
    fn open_segment(&mut self, w: usize, i: usize, x0: f64, x1: f64, seg: Segment, wells: &[usize]) -> usize {
        let Segment::Open {
            name,
            pillars,
            desk,
            void,
        } = seg
        else {
            unreachable!("an open segment")
        };
        let level = self.level;
        let s = self.section;
        let d = s.depth();
        let f = self.wings[w].frame;
        let rect = f.rect(x0, 0.0, x1, d);
        self.room(format!("L{level}-W{w}-O{i}"), rect, name, false);
        let mut obstacles: Vec<Rect> = Vec::new();
        for side in [1.0, -1.0] {
            let band = self.band_frame(w, side);
            for (a, b) in self.well_spans(wells, side, x0, x1) {
                obstacles.push(band.rect(a, 0.0, b, s.band));
            }
        }
        if void {
            let (h0, h1) = self.hall;
            let r = f.rect(h0 + 2.2, 2.2, h1 - 2.2, d - 2.2);
            self.push(
                Some(format!("L{level}-atrium-void")),
                FeatureKind::NotAllowed { polygon: r.ring() },
            );
            self.push(
                None,
                FeatureKind::Wall {
                    line: r.ring(),
                    material: Some("glass".into()),
                },
            );
            obstacles.push(r);
        }
        let spacing = draw_range(&mut self.rng, self.settings.pillar_spacing);
        if pillars {
            let mut x = x0 + 0.5 * spacing;
            let mut k = 0;
            while x < x1 - 1.0 {
                for y in [0.5 * s.band, d - 0.5 * s.band] {
                    let r = f.rect(x - 0.25, y - 0.25, x + 0.25, y + 0.25);
                    if obstacles.iter().any(|o| o.inflated(0.5).contains(r.centre())) {
                        continue;
                    }
                    k += 1;
                    obstacles.push(self.block(r, format!("L{level}-W{w}-pillar{k}")));
                }
                x += spacing;
            }
        }
        if desk {
            let r = f.rect(x0 + 2.0, 2.5, x0 + 5.0, 3.3);
            obstacles.push(self.block(r, format!("L{level}-reception-desk")));
        }
        let area = self.graph.area(Area {
            level,
            rect,
            obstacles: obstacles.clone(),
            nodes: Vec::new(),
            gait: Gait::Corridor,
            open: true,
        });
        // Standing points across the space, between the pillar rows and columns.
        let mut xs = vec![x0 + 1.0, x1 - 1.0];
        let mut x = x0 + spacing;
        while x < x1 - 1.5 {
            xs.push(x);
            x += spacing;
        }
        let ys = [1.2, 0.5 * s.band, s.centre(), d - 0.5 * s.band, d - 1.2];
        let mut nodes = Vec::new();
        for &x in &xs {
            for &y in &ys {
                let p = f.at([x, y]);
                if obstacles.iter().any(|o| o.inflated(0.5).contains(p)) {
                    continue;
                }
                nodes.push(self.graph.node_in(area, p, self.z));
            }
        }
        if !nodes.is_empty() {
            let n = nodes[self.rng.random_range(0..nodes.len())];
            self.gtp(n);
        }
        area
    }

    /// Stairwell `k` on this level: its box, door, landing nodes; the door opens onto `area`.
    fn well(&mut self, k: usize, area: usize) {
        let level = self.level;
        let s = self.section;
        let wl = self.wells[k].clone();
        let frame = self.band_frame(wl.wing, wl.side).band(wl.x0, 0.0, 1.0);
        let land = stairs::landing(wl.kind, wl.width, s.band);
        let r = frame.rect(0.0, 0.0, wl.width, s.band);
        self.room(format!("L{level}-stairwell-{k}"), r, "Stairwell", false);
        for x in [0.0, wl.width] {
            self.wall(vec![frame.at([x, 0.0]), frame.at([x, s.band])], "concrete");
        }
        let door = (land.door.0, land.door.1, format!("L{level}-stairwell-{k}-door"));
        self.cut_wall(&frame, 0.0, 0.0, wl.width, &[door], &[]);
        for line in &land.walls {
            let line = line.iter().map(|p| frame.at(*p)).collect();
            self.wall(line, "concrete");
        }
        let nodes: Vec<usize> = land
            .nodes
            .iter()
            .map(|p| self.graph.node(with_z(frame.at(*p), self.z), level))
            .collect();
        for &(a, b) in &land.links {
            self.graph.join(nodes[a], nodes[b], vec![], Gait::Door);
        }
        let c = 0.5 * (land.door.0 + land.door.1);
        let outside = self.graph.node_in(area, frame.at([c, -0.5]), self.z);
        self.graph.join(outside, nodes[0], vec![], Gait::Door);
        self.well_levels[k].push(WellLevel {
            level,
            z: self.z,
            nodes,
        });
    }

    /// The stairs of every well between consecutive levels, and their flights in the graph.
    pub fn stairs(&mut self, levels: &[Level]) {
        let s = self.section;
        for k in 0..self.wells.len() {
            let wl = self.wells[k].clone();
            let frame = self.band_frame(wl.wing, wl.side).band(wl.x0, 0.0, 1.0);
            for i in 1..levels.len() {
                let (lo, hi) = (&self.well_levels[k][i - 1], &self.well_levels[k][i]);
                let (from_level, to_level, z0, z1) = (lo.level, hi.level, lo.z, hi.z);
                let (polygon, bottom, top) = stairs::footprint(wl.kind, wl.width, s.band, i - 1);
                let (a, b, via) = stairs::flight(wl.kind, wl.width, s.band, i - 1);
                let (from, to) = (lo.nodes[a], hi.nodes[b]);
                let at = |p: Point2| frame.at(p);
                let kind = FeatureKind::Stairs {
                    polygon: polygon.into_iter().map(at).collect(),
                    from_level,
                    to_level,
                    bottom_edge: [at(bottom[0]), at(bottom[1])],
                    top_edge: [at(top[0]), at(top[1])],
                };
                self.features.push(Feature {
                    id: Some(format!("stairs-{k}-{from_level}")),
                    level: from_level,
                    kind,
                });
                let via = via
                    .into_iter()
                    .map(|p| with_z(at([p[0], p[1]]), z0 + p[2] * (z1 - z0)))
                    .collect();
                self.graph.join(from, to, via, Gait::Stairs);
            }
        }
    }

    /// The entrance door of the ground floor's hall and the outdoor points S1 and A1 before it.
    pub fn entrance(&mut self) {
        self.level = 0;
        self.z = 0.0;
        let m = 0.5 * (self.hall.0 + self.hall.1);
        let inside_area = self.hall_area.expect("the ground floor has its hall");
        let inside = self.graph.node_in(inside_area, [m, 0.6], 0.0);
        let outside = self.graph.node([m, -0.6, 0.0], 0);
        let a1 = self.graph.node([m, -1.5, 0.0], 0);
        let sx = m + self.rng.random_range(-8.0..8.0);
        let sy = -self.rng.random_range(8.0..14.0);
        let s1 = self.graph.node([sx, sy, 0.0], 0);
        self.graph.join(inside, outside, vec![], Gait::Door);
        self.graph.join(outside, a1, vec![], Gait::Door);
        self.graph.join(a1, s1, vec![], Gait::Corridor);
        for (name, n) in [("S1", s1), ("A1", a1)] {
            let at = self.graph.nodes[n].at;
            self.push(
                Some(name.into()),
                FeatureKind::Gtp {
                    name: name.into(),
                    point: [at[0], at[1]],
                },
            );
            self.gtps.push((name.into(), n));
        }
    }
}

fn with_z(p: Point2, z: f64) -> [f64; 3] {
    [p[0], p[1], z]
}
