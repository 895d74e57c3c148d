//! Walks on a generated building (seeded): from the start (at the entrance door, or outdoors
//! before it) through the entrance, to every level by the stairs, then a mix of what responders do: visit GTPs, go into rooms and round them,
//! cross open halls and open-plan floors from side to side, go back the way they came, stop and
//! turn on the spot. The walk ends once its planned duration is reached and every level has been
//! visited (so a tall building's walk may last longer than planned).

use rand::rngs::StdRng;
use rand::seq::SliceRandom;
use rand::{RngExt, SeedableRng};

use super::Building;
use crate::route::{Gait, Leg, P3};
use crate::walks::{TrueWalk, sample};

/// What a generated walk is like.
#[derive(Clone, Debug, PartialEq)]
pub struct WalkSettings {
    pub seed: u64,
    /// Planned duration, minutes (the walk ends at the first stop after it).
    pub minutes: f64,
    /// Seconds standing at each GTP (uniform range).
    pub gtp_stop: (f64, f64),
    /// Where the walker stands when the unit is started.
    pub start: Start,
}

/// Where a walk begins. A unit indoors is started where its wearer can be placed on the plan,
/// which without GNSS is the entrance door (`A1`, 1.5 m before it); the outdoor start (`S1`, 8-16 m
/// out) is the paper's, where GNSS gave the start. From `S1` a start heading error grows for the
/// whole approach before any wall can show it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Start {
    #[default]
    Door,
    Outdoor,
}

impl WalkSettings {
    /// The suite's walks: about ten minutes.
    pub fn suite(seed: u64) -> WalkSettings {
        WalkSettings {
            seed,
            minutes: 10.0,
            gtp_stop: (8.0, 20.0),
            start: Start::Door,
        }
    }
}

/// The legs of a walk being planned, with its planned time so far.
struct Plan<'a> {
    building: &'a Building,
    rng: StdRng,
    legs: Vec<Leg>,
    at: usize,
    secs: f64,
}

impl Plan<'_> {
    fn speed(&mut self, gait: Gait) -> f64 {
        let (lo, hi) = match gait {
            Gait::Corridor => (1.1, 1.6),
            Gait::Door => (0.8, 1.0),
            Gait::Stairs => (0.5, 0.6),
            Gait::Room => (0.6, 0.8),
        };
        self.rng.random_range(lo..hi)
    }

    fn move_to(&mut self, from: P3, to: P3, gait: Gait) {
        let len = (to[0] - from[0]).hypot(to[1] - from[1]);
        if len < 1e-6 && (to[2] - from[2]).abs() < 1e-6 {
            return;
        }
        let speed = self.speed(gait);
        self.secs += len / speed;
        self.legs.push(Leg::Move {
            to,
            speed,
            wander: gait == Gait::Corridor,
        });
    }

    /// Walk the shortest way to `node`.
    fn go(&mut self, node: usize) {
        let graph = &self.building.graph;
        let Some(path) = graph.path(self.at, node) else { return };
        let steps: Vec<(P3, Vec<P3>, Gait, P3)> = path
            .iter()
            .map(|(from, e)| (graph.nodes[*from].at, e.via.clone(), e.gait, graph.nodes[e.to].at))
            .collect();
        for (from, via, gait, to) in steps {
            let mut p = from;
            for q in via.into_iter().chain([to]) {
                self.move_to(p, q, gait);
                p = q;
            }
        }
        self.at = node;
    }

    fn stop(&mut self, range: (f64, f64), gtp: Option<String>) {
        let secs = self.rng.random_range(range.0..range.1);
        self.secs += secs;
        self.legs.push(Leg::Stop { secs, gtp });
    }

    fn visit_gtp(&mut self, name: &str, node: usize, stop: (f64, f64)) {
        self.go(node);
        self.stop(stop, Some(name.into()));
    }

    /// Stand, turn round on the spot (90 to 360 degrees either way), stand again.
    fn turn_on_the_spot(&mut self) {
        self.stop((1.0, 4.0), None);
        let a = self.rng.random_range(90f64..360.0).to_radians();
        let radians = if self.rng.random_bool(0.6) { a } else { -a };
        self.secs += radians.abs() / (120f64.to_radians());
        self.legs.push(Leg::Turn { radians });
        self.stop((1.0, 3.0), None);
    }
}

/// A walk on the building: deterministic for its settings.
pub fn walk(building: &Building, settings: &WalkSettings) -> TrueWalk {
    let door = building.gtp_node("A1");
    let (first, first_gtp) = match (settings.start, door) {
        (Start::Door, Some(a1)) => (a1, "A1"),
        _ => (building.start, "S1"),
    };
    let mut plan = Plan {
        building,
        rng: StdRng::seed_from_u64(settings.seed ^ 0x3A1C_0FF5),
        legs: Vec::new(),
        at: first,
        secs: 0.0,
    };
    let start = building.graph.nodes[first].at;
    let stop = settings.gtp_stop;
    plan.stop((20.0, 30.0), Some(first_gtp.into()));
    if let (Start::Outdoor, Some(a1)) = (settings.start, door) {
        plan.visit_gtp("A1", a1, stop);
    }
    let reachable = building.graph.reachable(building.start);
    let gtps: Vec<(String, usize, i32)> = building
        .gtps
        .iter()
        .filter(|(n, node)| n != "S1" && n != "A1" && reachable[*node])
        .map(|(n, node)| (n.clone(), *node, building.graph.nodes[*node].level))
        .collect();
    // Every level once, in a random order after the ground floor.
    let mut levels: Vec<i32> = building
        .plan
        .levels
        .iter()
        .map(|l| l.level)
        .filter(|&l| l != 0)
        .collect();
    levels.shuffle(&mut plan.rng);
    levels.insert(0, 0);
    let mut previous = plan.at;
    for level in levels {
        let here: Vec<&(String, usize, i32)> = gtps.iter().filter(|g| g.2 == level).collect();
        if here.is_empty() {
            continue;
        }
        // The nearest GTP of the level (so that tall buildings fit in the walk's time).
        let cost = |n: usize| {
            building
                .graph
                .path(plan.at, n)
                .map_or(f64::INFINITY, |p| p.iter().map(|(_, e)| e.length).sum::<f64>())
        };
        let g = here
            .iter()
            .min_by(|a, b| cost(a.1).total_cmp(&cost(b.1)))
            .map(|g| (*g).clone())
            .expect("a GTP on the level");
        previous = plan.at;
        plan.visit_gtp(&g.0, g.1, stop);
    }
    let open: Vec<usize> = (0..building.graph.areas.len())
        .filter(|&a| building.graph.areas[a].open && building.graph.areas[a].nodes.iter().any(|&n| reachable[n]))
        .collect();
    let rooms: Vec<usize> = (0..building.rooms.len())
        .filter(|&r| reachable[building.rooms[r].door])
        .collect();
    while plan.secs < 60.0 * settings.minutes {
        let level = building.graph.nodes[plan.at].level;
        let r = plan.rng.random_range(0.0..1.0);
        let before = plan.at;
        if r < 0.3 && !gtps.is_empty() {
            let g = gtps[plan.rng.random_range(0..gtps.len())].clone();
            plan.visit_gtp(&g.0, g.1, stop);
        } else if r < 0.5 && !rooms.is_empty() {
            // A room, usually on this level: in, once round, out again.
            let near: Vec<usize> = rooms
                .iter()
                .copied()
                .filter(|&k| building.rooms[k].level == level)
                .collect();
            let pool = if !near.is_empty() && plan.rng.random_bool(0.8) {
                &near
            } else {
                &rooms
            };
            let room = building.rooms[pool[plan.rng.random_range(0..pool.len())]].clone();
            plan.go(room.door);
            for &n in room.tour.iter().chain(room.tour.first()) {
                plan.go(n);
            }
            plan.go(room.door);
        } else if r < 0.7 && !open.is_empty() {
            // Across an open area: to one side, then to the farthest point from there.
            let near: Vec<usize> = open
                .iter()
                .copied()
                .filter(|&a| building.graph.areas[a].level == level)
                .collect();
            let pool = if !near.is_empty() && plan.rng.random_bool(0.7) {
                &near
            } else {
                &open
            };
            let area = &building.graph.areas[pool[plan.rng.random_range(0..pool.len())]];
            let nodes: Vec<usize> = area.nodes.iter().copied().filter(|&n| reachable[n]).collect();
            let a = nodes[plan.rng.random_range(0..nodes.len())];
            let pa = building.graph.nodes[a].at;
            let far = nodes
                .iter()
                .copied()
                .max_by(|&x, &y| {
                    let d = |n: usize| {
                        let p = building.graph.nodes[n].at;
                        (p[0] - pa[0]).hypot(p[1] - pa[1])
                    };
                    d(x).total_cmp(&d(y))
                })
                .unwrap_or(a);
            plan.go(a);
            plan.go(far);
        } else if r < 0.85 {
            // Back the way we came.
            plan.go(previous);
        } else {
            plan.turn_on_the_spot();
        }
        if plan.at != before {
            previous = before;
        }
    }
    let legs = std::mem::take(&mut plan.legs);
    sample(
        &format!("generated-{}", settings.seed),
        &building.plan,
        start,
        &legs,
        settings.seed,
    )
}
