//! The synthetic office building, modelled on the paper's (DLR Oberpfaffenhofen): six levels
//! (-1 basement to 4), 3.0 m floor to floor, one 70 m east-west corridor per level with rooms on
//! both sides, two dog-leg staircases (one at each corridor end, with a half landing where the
//! walker turns), a lobby with the entrance on the ground floor and an outdoor start area south of it.
//!
//! Frame: x east along the corridor, y north, metres; the building occupies [0, 70] x [0, 16].
//! Feature ids are stable (`L1-S03-door`, `stairs-W-0`, `0M1`) so that walks can be routed through
//! the plan's own doors and stairs.

use floorplan::{Feature, FeatureKind, FloorPlan, GeoReference, Level, Point2};

/// Floor-to-floor height, metres (FootSLAM's default floor height: six prism layers of 0.5 m).
pub const FLOOR_HEIGHT: f64 = 3.0;
/// Levels of the building, basement to top floor.
pub const LEVELS: std::ops::RangeInclusive<i32> = -1..=4;
/// Building extent, metres.
pub const LENGTH: f64 = 70.0;
pub const DEPTH: f64 = 16.0;
/// The corridor runs between these two walls.
pub const CORRIDOR_SOUTH: f64 = 7.0;
pub const CORRIDOR_NORTH: f64 = 9.0;
/// South rooms are this wide; north rooms (between the stairwells) are `NORTH_ROOM` wide.
const SOUTH_ROOM: f64 = 5.0;
const NORTH_ROOM: f64 = 5.8;
const SOUTH_ROOMS: usize = 14;
const NORTH_ROOMS: usize = 10;
/// The stairwells occupy the north side of each corridor end.
const WELL_WIDTH: f64 = 6.0;
/// Flights run north from `FLIGHT_FOOT` to `FLIGHT_HEAD`; the half landing lies beyond.
pub const FLIGHT_FOOT: f64 = 10.5;
pub const FLIGHT_HEAD: f64 = 14.0;
const LANDING_END: f64 = 15.8;

/// The office building, with all its features.
pub fn office() -> FloorPlan {
    let mut features = Vec::new();
    for level in LEVELS {
        features.extend(level_features(level));
    }
    features.extend(outdoor_gtps());
    FloorPlan {
        name: "Lantern synthetic office (after DLR Oberpfaffenhofen)".into(),
        georef: Some(GeoReference {
            lat: 48.0845,
            lon: 11.2810,
            height: 600.0,
            rotation_deg: 0.0,
        }),
        levels: LEVELS.map(level_record).collect(),
        features,
    }
}

fn level_record(level: i32) -> Level {
    let name = match level {
        -1 => "Basement".to_string(),
        0 => "Ground floor".to_string(),
        n => format!("Level {n}"),
    };
    Level {
        level,
        name,
        elevation: FLOOR_HEIGHT * level as f64,
        height: FLOOR_HEIGHT,
    }
}

/// Everything on one level: outline, walls and doors, rooms, stairs, GTPs.
fn level_features(level: i32) -> Vec<Feature> {
    let mut f = Features { level, out: Vec::new() };
    let outline = rect(0.0, 0.0, LENGTH, DEPTH);
    f.push(None, FeatureKind::Outline { polygon: outline });
    exterior(&mut f);
    corridor_walls(&mut f);
    partitions(&mut f);
    rooms(&mut f);
    stairwells(&mut f);
    gtps(&mut f);
    f.out
}

/// Collects the features of one level.
struct Features {
    level: i32,
    out: Vec<Feature>,
}

impl Features {
    fn push(&mut self, id: Option<String>, kind: FeatureKind) {
        self.out.push(Feature {
            id,
            level: self.level,
            kind,
        });
    }

    fn wall(&mut self, a: Point2, b: Point2, material: &str) {
        let material = Some(material.to_string());
        self.push(
            None,
            FeatureKind::Wall {
                line: vec![a, b],
                material,
            },
        );
    }

    fn door(&mut self, id: String, a: Point2, b: Point2) {
        self.push(Some(id), FeatureKind::Door { line: vec![a, b] });
    }

    fn room(&mut self, id: String, polygon: Vec<Point2>, name: &str, closed: bool) {
        self.push(
            Some(id),
            FeatureKind::Room {
                polygon,
                name: Some(name.into()),
                closed,
            },
        );
    }

    /// A wall along y from x0 to x1, interrupted by doors (gaps bridged by door lines) and
    /// with glass between the given x ranges.
    fn east_west_wall(&mut self, y: f64, x0: f64, x1: f64, doors: &[(f64, f64, String)], glass: &[(f64, f64)]) {
        // Cut points: wall ends, door jambs, glass boundaries.
        let mut cuts = vec![x0, x1];
        cuts.extend(doors.iter().flat_map(|d| [d.0, d.1]));
        cuts.extend(glass.iter().flat_map(|g| [g.0, g.1]));
        cuts.sort_by(f64::total_cmp);
        cuts.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
        for w in cuts.windows(2) {
            let mid = 0.5 * (w[0] + w[1]);
            if let Some(d) = doors.iter().find(|d| d.0 < mid && mid < d.1) {
                self.door(d.2.clone(), [w[0], y], [w[1], y]);
                continue;
            }
            let material = if glass.iter().any(|g| g.0 < mid && mid < g.1) {
                "glass"
            } else {
                "concrete"
            };
            self.wall([w[0], y], [w[1], y], material);
        }
    }
}

/// A closed axis-aligned ring, counter-clockwise.
pub fn rect(x0: f64, y0: f64, x1: f64, y1: f64) -> Vec<Point2> {
    vec![[x0, y0], [x1, y0], [x1, y1], [x0, y1], [x0, y0]]
}

/// The x range of the ground-floor lobby (two south rooms merged) and of its openings.
const LOBBY: (f64, f64) = (30.0, 40.0);
const ENTRANCE: (f64, f64) = (34.2, 35.8);
const LOBBY_OPENING: (f64, f64) = (34.0, 36.0);
/// The glass-walled meeting room on the upper floors: north room 5.
const MEETING_ROOM: usize = 5;

fn exterior(f: &mut Features) {
    let entrance = if f.level == 0 {
        vec![(ENTRANCE.0, ENTRANCE.1, "L0-entrance".to_string())]
    } else {
        vec![]
    };
    f.east_west_wall(0.0, 0.0, LENGTH, &entrance, &[]);
    f.east_west_wall(DEPTH, 0.0, LENGTH, &[], &[]);
    f.wall([0.0, 0.0], [0.0, DEPTH], "concrete");
    f.wall([LENGTH, 0.0], [LENGTH, DEPTH], "concrete");
}

fn south_door(i: usize) -> (f64, f64) {
    let x0 = SOUTH_ROOM * i as f64;
    (x0 + 3.5, x0 + 4.5)
}

fn north_x0(j: usize) -> f64 {
    WELL_WIDTH + NORTH_ROOM * j as f64
}

fn north_door(j: usize) -> (f64, f64) {
    let x0 = north_x0(j);
    (x0 + 0.6, x0 + 1.6)
}

/// Is south room `i` part of the ground-floor lobby?
fn in_lobby(level: i32, i: usize) -> bool {
    let x0 = SOUTH_ROOM * i as f64;
    level == 0 && x0 >= LOBBY.0 && x0 < LOBBY.1
}

/// The two corridor walls with the doors of every room and stairwell.
fn corridor_walls(f: &mut Features) {
    let level = f.level;
    let mut south = Vec::new();
    for i in (0..SOUTH_ROOMS).filter(|&i| !in_lobby(level, i)) {
        let (a, b) = south_door(i);
        south.push((a, b, format!("L{level}-S{i:02}-door")));
    }
    let mut glass = Vec::new();
    if level == 0 {
        south.push((LOBBY_OPENING.0, LOBBY_OPENING.1, "L0-lobby-door".into()));
        glass.push(LOBBY);
    }
    f.east_west_wall(CORRIDOR_SOUTH, 0.0, LENGTH, &south, &glass);

    let mut north = vec![
        (2.4, 3.6, format!("L{level}-W-door")),
        (66.4, 67.6, format!("L{level}-E-door")),
    ];
    for j in 0..NORTH_ROOMS {
        let (a, b) = north_door(j);
        north.push((a, b, format!("L{level}-N{j:02}-door")));
    }
    let glass = if level >= 1 {
        vec![(north_x0(MEETING_ROOM), north_x0(MEETING_ROOM + 1))]
    } else {
        vec![]
    };
    f.east_west_wall(CORRIDOR_NORTH, 0.0, LENGTH, &north, &glass);
}

/// Walls between neighbouring rooms, the stairwells' side walls and the lift shaft.
fn partitions(f: &mut Features) {
    for i in 1..SOUTH_ROOMS {
        let x = SOUTH_ROOM * i as f64;
        if !(in_lobby(f.level, i) && in_lobby(f.level, i - 1)) {
            f.wall([x, 0.0], [x, CORRIDOR_SOUTH], "concrete");
        }
    }
    for j in 0..=NORTH_ROOMS {
        let x = north_x0(j);
        f.wall([x, CORRIDOR_NORTH], [x, DEPTH], "concrete");
    }
    // The lift shaft in the corner of north room 4: walled off and not allowed.
    let (x0, x1, y0) = (north_x0(4), north_x0(4) + 2.5, 13.5);
    f.wall([x0, y0], [x1, y0], "concrete");
    f.wall([x1, y0], [x1, DEPTH], "concrete");
    f.push(
        Some(format!("L{}-lift", f.level)),
        FeatureKind::NotAllowed {
            polygon: rect(x0, y0, x1, DEPTH),
        },
    );
}

/// Is this room locked (never entered, no prior inside)?
fn closed_room(level: i32, side: char, i: usize) -> bool {
    match (level, side) {
        (-1, 'S') => i != 6,
        (_, 'S') => i == SOUTH_ROOMS - 1,
        (_, 'N') => i == NORTH_ROOMS - 1,
        _ => false,
    }
}

fn rooms(f: &mut Features) {
    let level = f.level;
    f.room(
        format!("L{level}-corridor"),
        rect(0.0, CORRIDOR_SOUTH, LENGTH, CORRIDOR_NORTH),
        "Corridor",
        false,
    );
    if level == 0 {
        f.room(
            "L0-lobby".into(),
            rect(LOBBY.0, 0.0, LOBBY.1, CORRIDOR_SOUTH),
            "Lobby",
            false,
        );
    }
    for i in (0..SOUTH_ROOMS).filter(|&i| !in_lobby(level, i)) {
        let x0 = SOUTH_ROOM * i as f64;
        let closed = closed_room(level, 'S', i);
        let name = if closed { "Storage" } else { "Office" };
        f.room(
            format!("L{level}-S{i:02}"),
            rect(x0, 0.0, x0 + SOUTH_ROOM, CORRIDOR_SOUTH),
            name,
            closed,
        );
    }
    for j in 0..NORTH_ROOMS {
        let x0 = north_x0(j);
        let closed = closed_room(level, 'N', j);
        let name = match (closed, level >= 1 && j == MEETING_ROOM) {
            (true, _) => "Technical room",
            (false, true) => "Meeting room (glass)",
            _ => "Office",
        };
        f.room(
            format!("L{level}-N{j:02}"),
            rect(x0, CORRIDOR_NORTH, x0 + NORTH_ROOM, DEPTH),
            name,
            closed,
        );
    }
}

/// The x of a stairwell's west wall: `W` at the west end, `E` at the east end.
pub fn well_x0(well: char) -> f64 {
    if well == 'W' { 0.0 } else { LENGTH - WELL_WIDTH }
}

/// Stairwell rooms, the wall between the two flights and the stairs up to the next level.
fn stairwells(f: &mut Features) {
    let level = f.level;
    for well in ['W', 'E'] {
        let x0 = well_x0(well);
        let mid = x0 + WELL_WIDTH / 2.0;
        f.room(
            format!("L{level}-stairwell-{well}"),
            rect(x0, CORRIDOR_NORTH, x0 + WELL_WIDTH, DEPTH),
            "Stairwell",
            false,
        );
        f.wall([mid, FLIGHT_FOOT], [mid, FLIGHT_HEAD], "concrete");
        if level < *LEVELS.end() {
            // Up the west half to the half landing, back down the east half: a dog-leg.
            let polygon = rect(x0 + 0.3, FLIGHT_FOOT, x0 + WELL_WIDTH - 0.3, LANDING_END);
            let bottom_edge = [[x0 + 0.3, FLIGHT_FOOT], [mid - 0.1, FLIGHT_FOOT]];
            let top_edge = [[mid + 0.1, FLIGHT_FOOT], [x0 + WELL_WIDTH - 0.3, FLIGHT_FOOT]];
            let kind = FeatureKind::Stairs {
                polygon,
                from_level: level,
                to_level: level + 1,
                bottom_edge,
                top_edge,
            };
            f.push(Some(format!("stairs-{well}-{level}")), kind);
        }
    }
}

/// The GTP name for a level: `-1M1`, `0C2`, ...
pub fn gtp_name(level: i32, spot: &str) -> String {
    format!("{level}{spot}")
}

/// Corridor ends (C1 west, C2 east) and the two middle points (M1 at the lobby, M2 east of it).
fn gtps(f: &mut Features) {
    let y = 0.5 * (CORRIDOR_SOUTH + CORRIDOR_NORTH);
    for (spot, x) in [("C1", 1.2), ("M1", 31.0), ("M2", 39.0), ("C2", LENGTH - 1.2)] {
        let name = gtp_name(f.level, spot);
        f.push(Some(name.clone()), FeatureKind::Gtp { name, point: [x, y] });
    }
}

/// The outdoor start S1 and the points A2 (on the way) and A1 (at the entrance), ground level.
fn outdoor_gtps() -> Vec<Feature> {
    let door_x = 0.5 * (ENTRANCE.0 + ENTRANCE.1);
    [("S1", [20.0, -18.0]), ("A2", [door_x, -10.0]), ("A1", [door_x, -1.5])]
        .into_iter()
        .map(|(name, point)| Feature {
            id: Some(name.into()),
            level: 0,
            kind: FeatureKind::Gtp {
                name: name.into(),
                point,
            },
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn six_levels_three_metres_apart() {
        let plan = office();
        let z: Vec<f64> = plan.levels.iter().map(|l| l.elevation).collect();
        assert_eq!(z, vec![-3.0, 0.0, 3.0, 6.0, 9.0, 12.0]);
        assert_eq!(plan.level_at_z(7.5), Some(2));
        assert_eq!(plan.level_at_z(-3.0), Some(-1));
    }

    #[test]
    fn the_papers_gtps_exist_on_their_levels() {
        let plan = office();
        for name in [
            "S1", "A1", "A2", "0M1", "0M2", "0C1", "0C2", "-1M1", "1C1", "2M1", "4C1", "3M1",
        ] {
            assert!(plan.gtp(name).is_some(), "{name}");
        }
        assert_eq!(plan.gtp("-1M1").unwrap().0, -1);
        let (c1, c2) = (plan.gtp("2C1").unwrap().1, plan.gtp("2C2").unwrap().1);
        assert!((c2[0] - c1[0] - 67.6).abs() < 1e-9, "corridor GTPs 67.6 m apart");
    }

    #[test]
    fn glass_closed_rooms_stairs_and_doors() {
        let plan = office();
        let glass = plan
            .features
            .iter()
            .filter(|f| matches!(&f.kind, FeatureKind::Wall { material: Some(m), .. } if m == "glass"))
            .count();
        assert_eq!(
            glass,
            2 + 4 * 2,
            "lobby front (2 pieces) on level 0, meeting room (2 pieces) on 1..4"
        );
        let closed = plan
            .features
            .iter()
            .filter(|f| matches!(f.kind, FeatureKind::Room { closed: true, .. }))
            .count();
        assert_eq!(closed, 13 + 1 + 5 * 2);
        let stairs = plan
            .features
            .iter()
            .filter(|f| matches!(f.kind, FeatureKind::Stairs { .. }))
            .count();
        assert_eq!(stairs, 2 * 5);
        // 14 south + 10 north + 2 stairwells per level, minus two lobby rooms plus lobby + entrance.
        let doors = plan
            .features
            .iter()
            .filter(|f| matches!(f.kind, FeatureKind::Door { .. }))
            .count();
        assert_eq!(doors, 6 * 26);
        assert!(plan.feature("stairs-E-3").is_some() && plan.feature("stairs-E-4").is_none());
    }

    #[test]
    fn office_round_trips_through_lantern_geojson() {
        let plan = office();
        let text = plan.to_geojson_string();
        assert!(FloorPlan::from_geojson_str(&text).unwrap() == plan, "exact round trip");
        assert!(text.len() > 100_000, "{} bytes", text.len());
    }
}
