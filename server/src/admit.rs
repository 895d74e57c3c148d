//! Which messages of a post the responder's filter fuses, and why the others are not.
//!
//! The rules are the engine's own (`footslam::validate::check_against`) applied at ingest, before
//! the reply, so the unit learns what was fused: each message is checked against the last one
//! accepted for its responder (seq after it, time not backwards, no jump faster than a person),
//! and a seq further ahead than `limits.seq_jump` is refused, so a unit whose counter reset or
//! was corrupted cannot freeze its responder. Every message that is not a duplicate is stored;
//! those not fused carry the reason (`messages.skipped`), so a restart replays exactly what was
//! fused, in the same order.
//!
//! A long catch-up batch is fused as at most `trackers.catch_up` steps: the messages in between
//! are accepted and stored but merged into the step that ends at the next fused one (a NavShoe
//! position is cumulative, so a longer step loses only the shape of the path between its ends).

use std::collections::{HashMap, HashSet};

use footslam::{InputError, NavShoeMessage};
use serde::{Deserialize, Serialize};

/// The bounds the rules apply.
#[derive(Clone, Copy, Debug)]
pub struct Rules {
    /// Largest seq step from the last accepted message.
    pub seq_jump: u64,
    /// Most messages of one post handed to the filter; 0: no bound.
    pub catch_up: usize,
    /// Largest |x|, |y|, |z| of a message, metres (a unit's frame starts at its power-on spot).
    pub extent_m: f64,
}

impl Rules {
    /// The bounds of the configuration (`limits.*`, `trackers.catch_up`).
    pub fn of(config: &crate::config::Config) -> Rules {
        Rules {
            seq_jump: config.limits.seq_jump,
            catch_up: config.trackers.catch_up,
            extent_m: config.limits.message_extent_m,
        }
    }
}

/// Why a stored message is not fused: the `messages.skipped` column and the reply's `reason`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum Skip {
    /// A coordinate farther from the unit's origin than `limits.message_extent_m`.
    OutOfRange,
    /// The seq is not after the last accepted one (it came late, or the counter went back).
    Late,
    /// The seq is more than `limits.seq_jump` ahead of the last accepted one.
    SeqJump,
    /// `t` is before the last accepted message's.
    TimeBackwards,
    /// The position moved faster than a person can (`footslam::validate::MAX_SPEED`).
    Jump,
    /// The seq is stored already with other content: the unit's counter started again.
    SeqReused,
    /// Accepted, merged into the next fused step of a long catch-up batch.
    CatchUp,
}

impl Skip {
    pub fn code(self) -> &'static str {
        match self {
            Skip::OutOfRange => "out_of_range",
            Skip::Late => "late",
            Skip::SeqJump => "seq_jump",
            Skip::TimeBackwards => "time_backwards",
            Skip::Jump => "jump",
            Skip::SeqReused => "seq_reused",
            Skip::CatchUp => "catch_up",
        }
    }
}

/// A message the filter will not fuse, as the reply lists it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct Rejected {
    pub seq: u64,
    pub reason: Skip,
    pub message: String,
}

/// What becomes of one post.
#[derive(Debug, Default)]
pub struct Admission {
    /// To store: each message with `None` (fused) or why it is not.
    pub store: Vec<(NavShoeMessage, Option<Skip>)>,
    /// Messages already stored with the same content (a retry after a lost acknowledgement).
    pub duplicates: usize,
    pub rejected: Vec<Rejected>,
    /// The last accepted message after this post.
    pub last: Option<NavShoeMessage>,
}

impl Admission {
    /// The messages for the filter, in seq order.
    pub fn fused(&self) -> impl Iterator<Item = &NavShoeMessage> {
        self.store.iter().filter(|(_, s)| s.is_none()).map(|(m, _)| m)
    }

    /// Messages accepted: fused, or merged into a fused step.
    pub fn accepted(&self) -> usize {
        self.store
            .iter()
            .filter(|(_, s)| matches!(s, None | Some(Skip::CatchUp)))
            .count()
    }

    pub fn merged(&self) -> usize {
        self.store.iter().filter(|(_, s)| *s == Some(Skip::CatchUp)).count()
    }

    /// Every new message of the post jumped too far ahead: the post is refused (409), not stored.
    pub fn only_seq_jumps(&self) -> bool {
        !self.store.is_empty() && self.store.iter().all(|(_, s)| *s == Some(Skip::SeqJump))
    }
}

fn same_content(a: &NavShoeMessage, b: &NavShoeMessage) -> bool {
    a.t == b.t && a.x == b.x && a.y == b.y && a.z == b.z && a.heading == b.heading && a.stairs == b.stairs
}

/// Decides the fate of every message of a post. `last` is the last accepted message of the
/// responder, `stored` the messages of this post's seqs that are stored already.
pub fn admit(
    last: Option<&NavShoeMessage>,
    mut post: Vec<NavShoeMessage>,
    stored: &HashMap<u64, NavShoeMessage>,
    rules: Rules,
) -> Admission {
    post.sort_by_key(|m| m.seq);
    let mut out = Admission {
        last: last.cloned(),
        ..Admission::default()
    };
    let mut seen = HashSet::new();
    for m in post {
        if !seen.insert(m.seq) {
            out.duplicates += 1;
            continue;
        }
        if let Some(before) = stored.get(&m.seq) {
            if same_content(before, &m) {
                out.duplicates += 1;
            } else {
                out.rejected.push(Rejected {
                    seq: m.seq,
                    reason: Skip::SeqReused,
                    message: format!(
                        "seq {} is stored already with other content: a unit whose counter started again must \
                         continue after the last accepted seq, or be registered again as a new responder \
                         (POST /api/v1/incidents/{{incident}}/responders)",
                        m.seq
                    ),
                });
            }
            continue;
        }
        match check(out.last.as_ref(), &m, rules) {
            Ok(()) => {
                out.last = Some(m.clone());
                out.store.push((m, None));
            }
            Err((reason, message)) => {
                out.rejected.push(Rejected {
                    seq: m.seq,
                    reason,
                    message,
                });
                out.store.push((m, Some(reason)));
            }
        }
    }
    merge_catch_up(&mut out.store, last, rules.catch_up);
    out
}

/// One message against the last accepted one.
fn check(last: Option<&NavShoeMessage>, m: &NavShoeMessage, rules: Rules) -> Result<(), (Skip, String)> {
    for (field, value) in [("x", m.x), ("y", m.y), ("z", m.z)] {
        if value.abs() > rules.extent_m {
            return Err((
                Skip::OutOfRange,
                format!(
                    "field `{field}` = {value} is farther than {} m (limits.message_extent_m) from the unit's origin",
                    rules.extent_m
                ),
            ));
        }
    }
    let Some(last) = last else { return Ok(()) };
    if m.seq <= last.seq {
        return Err((
            Skip::Late,
            format!(
                "seq {} is not after the last accepted seq {}: stored, not fused",
                m.seq, last.seq
            ),
        ));
    }
    if m.seq - last.seq > rules.seq_jump {
        return Err((
            Skip::SeqJump,
            format!(
                "seq {} is more than {} (limits.seq_jump) ahead of the last accepted seq {}: continue from seq {}, \
                 or have an operator register the unit again as a new responder \
                 (POST /api/v1/incidents/{{incident}}/responders)",
                m.seq,
                rules.seq_jump,
                last.seq,
                last.seq + 1
            ),
        ));
    }
    match footslam::validate::check_against(last, m) {
        Ok(()) => Ok(()),
        Err(e @ InputError::TimeBackwards { .. }) => Err((Skip::TimeBackwards, e.to_string())),
        Err(e) => Err((Skip::Jump, e.to_string())),
    }
}

/// Leaves at most `catch_up` of the accepted messages fused, evenly spread and always the last;
/// a message is merged only if the fused step across it still passes the engine's checks.
fn merge_catch_up(store: &mut [(NavShoeMessage, Option<Skip>)], last: Option<&NavShoeMessage>, catch_up: usize) {
    let accepted: Vec<usize> = (0..store.len()).filter(|&i| store[i].1.is_none()).collect();
    let n = accepted.len();
    if catch_up == 0 || n <= catch_up {
        return;
    }
    let every = n.div_ceil(catch_up);
    let mut kept = last.cloned();
    for (k, &i) in accepted.iter().enumerate() {
        let chosen = (k + 1) % every == 0 || k + 1 == n;
        let mergeable = !chosen
            && kept.as_ref().is_some_and(|from| {
                let next = &store[accepted[k + 1]].0;
                footslam::validate::check_against(from, next).is_ok()
            });
        if mergeable {
            store[i].1 = Some(Skip::CatchUp);
        } else {
            kept = Some(store[i].0.clone());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use footslam::Stairs;

    fn m(seq: u64, t: f64, x: f64) -> NavShoeMessage {
        NavShoeMessage {
            seq,
            t,
            x,
            y: 0.0,
            z: 0.0,
            heading: 0.0,
            stairs: Stairs::None,
        }
    }

    const RULES: Rules = Rules {
        seq_jump: 1000,
        catch_up: 0,
        extent_m: 100_000.0,
    };

    fn reasons(a: &Admission) -> Vec<(u64, Skip)> {
        a.rejected.iter().map(|r| (r.seq, r.reason)).collect()
    }

    #[test]
    fn the_issues_rejections_are_named_and_stored() {
        let last = m(5, 5.0, 5.0);
        let post = vec![
            m(6, 6.0, 6.0),
            m(7, 5.5, 6.0),      // t backwards
            m(8, 7.0, 17.0),     // 11 m in 1 s
            m(3, 3.0, 3.0),      // out of order
            m(9, 8.0, 1e300),    // 1e300 m away
            m(10_000, 9.0, 6.5), // far ahead
            m(10, 9.0, 7.0),
        ];
        let a = admit(Some(&last), post, &HashMap::new(), RULES);
        assert_eq!(
            reasons(&a),
            vec![
                (3, Skip::Late),
                (7, Skip::TimeBackwards),
                (8, Skip::Jump),
                (9, Skip::OutOfRange),
                (10_000, Skip::SeqJump)
            ]
        );
        assert_eq!(a.fused().map(|m| m.seq).collect::<Vec<_>>(), vec![6, 10]);
        assert_eq!(a.store.len(), 7, "rejected ones are stored for the record");
        assert_eq!(a.last.as_ref().map(|m| m.seq), Some(10));
        assert!(!a.only_seq_jumps());
    }

    #[test]
    fn a_seq_far_ahead_never_becomes_the_last_and_alone_is_refused() {
        let last = m(5, 5.0, 5.0);
        let a = admit(
            Some(&last),
            vec![m(1_000_000_000_000, 6.0, 5.0)],
            &HashMap::new(),
            RULES,
        );
        assert!(a.only_seq_jumps());
        assert_eq!(a.last.as_ref().map(|m| m.seq), Some(5));
        let next = admit(a.last.as_ref(), vec![m(6, 6.0, 5.5)], &HashMap::new(), RULES);
        assert_eq!(next.fused().count(), 1);
    }

    #[test]
    fn duplicates_are_told_from_a_counter_that_started_again() {
        let stored: HashMap<u64, NavShoeMessage> = [(1, m(1, 1.0, 1.0)), (2, m(2, 2.0, 2.0))].into();
        let last = m(2, 2.0, 2.0);
        let post = vec![m(1, 1.0, 1.0), m(2, 100.0, 0.0), m(3, 3.0, 3.0), m(3, 3.0, 3.0)];
        let a = admit(Some(&last), post, &stored, RULES);
        assert_eq!(a.duplicates, 2, "seq 1 resent, seq 3 twice in the post");
        assert_eq!(reasons(&a), vec![(2, Skip::SeqReused)]);
        assert_eq!(a.store.len(), 1, "a reused seq cannot be stored twice");
    }

    #[test]
    fn a_first_message_far_away_is_refused_so_it_cannot_anchor_the_filter() {
        let a = admit(None, vec![m(0, 0.0, 1e300), m(1, 1.0, 0.0)], &HashMap::new(), RULES);
        assert_eq!(reasons(&a), vec![(0, Skip::OutOfRange)]);
        assert_eq!(a.fused().map(|m| m.seq).collect::<Vec<_>>(), vec![1]);
    }

    #[test]
    fn the_whole_seq_range_is_admitted_in_order() {
        let a = admit(
            None,
            vec![m(u64::MAX, 1.0, 0.0), m(u64::MAX - 1, 0.5, 0.0)],
            &HashMap::new(),
            RULES,
        );
        assert_eq!(
            a.fused().map(|m| m.seq).collect::<Vec<_>>(),
            vec![u64::MAX - 1, u64::MAX]
        );
    }

    #[test]
    fn a_long_catch_up_is_fused_in_at_most_the_bound_of_steps() {
        let post: Vec<_> = (0..10_000).map(|i| m(i, i as f64, i as f64)).collect();
        let rules = Rules { catch_up: 600, ..RULES };
        let a = admit(None, post, &HashMap::new(), rules);
        let fused: Vec<u64> = a.fused().map(|m| m.seq).collect();
        assert!(fused.len() <= 600, "{}", fused.len());
        assert_eq!(fused.last(), Some(&9_999), "the newest position is always fused");
        assert_eq!(a.accepted(), 10_000);
        assert_eq!(a.merged(), 10_000 - fused.len());
        // Every fused step passes the engine's own checks.
        for pair in fused.windows(2) {
            let (from, to) = (
                m(pair[0], pair[0] as f64, pair[0] as f64),
                m(pair[1], pair[1] as f64, pair[1] as f64),
            );
            assert!(footslam::validate::check_against(&from, &to).is_ok());
        }
    }

    /// A unit behaving randomly: walking, radio gaps, duplicate bursts, counter resets, seq
    /// jumps, clock steps back, position jumps, posts out of order; told what was refused, it
    /// goes on from the last accepted seq, as the reply's message says.
    struct Unit {
        rng: rand::rngs::StdRng,
        seq: u64,
        t: f64,
        x: f64,
        sent: Vec<NavShoeMessage>,
    }

    impl Unit {
        fn new(seed: u64) -> Unit {
            use rand::SeedableRng;
            Unit {
                rng: rand::rngs::StdRng::seed_from_u64(seed),
                seq: 0,
                t: 0.0,
                x: 0.0,
                sent: Vec::new(),
            }
        }

        fn post(&mut self) -> Vec<NavShoeMessage> {
            use rand::RngExt;
            let rng = &mut self.rng;
            let mut post = Vec::new();
            for _ in 0..rng.random_range(1..20) {
                match rng.random_range(0..100) {
                    0..3 => self.seq = 0,                                       // the counter reset
                    3..5 => self.seq += rng.random_range(2_000..1_000_000_000), // a corrupted counter
                    5..10 => self.seq += rng.random_range(2..50),               // a radio gap
                    10..13 => self.t -= rng.random_range(0.5..5.0),             // the clock stepped back
                    13..16 => self.x += rng.random_range(20.0..500.0),          // a position jump
                    _ => {}
                }
                self.seq += 1;
                self.t += rng.random_range(0.2..3.0);
                self.x += rng.random_range(0.0..1.5);
                let message = m(self.seq, self.t, self.x);
                self.sent.push(message.clone());
                post.push(message);
            }
            if rng.random_bool(0.2) {
                // A burst of duplicates of what was sent before.
                for _ in 0..rng.random_range(1..10) {
                    post.push(self.sent[rng.random_range(0..self.sent.len())].clone());
                }
            }
            if rng.random_bool(0.3) {
                post.reverse();
            }
            post
        }

        fn told(&mut self, a: &Admission) {
            let counter = a
                .rejected
                .iter()
                .any(|r| matches!(r.reason, Skip::SeqJump | Skip::SeqReused | Skip::Late));
            if let (true, Some(last)) = (counter, &a.last) {
                self.seq = last.seq;
            }
        }
    }

    #[test]
    fn random_message_sequences_never_stall_a_filter_and_replay_to_the_same_positions() {
        let rules = Rules {
            seq_jump: 1000,
            catch_up: 8,
            extent_m: 100_000.0,
        };
        let config = footslam::FilterConfig {
            particles: 16,
            ..footslam::FilterConfig::default()
        };
        let start = footslam::StartPose {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            heading: 0.0,
            level: 0,
            sigma_xy: 0.0,
            sigma_heading: 0.0,
        };
        for seed in 0..20 {
            let mut stored: HashMap<u64, NavShoeMessage> = HashMap::new();
            let mut last: Option<NavShoeMessage> = None;
            let mut live = footslam::FootSlam::new(config.clone(), start.clone(), None);
            let (mut fused, mut estimates) = (Vec::new(), Vec::new());
            let mut unit = Unit::new(seed);
            for _ in 0..60 {
                let post = unit.post();
                let known: HashMap<u64, NavShoeMessage> = post
                    .iter()
                    .filter_map(|m| stored.get(&m.seq).map(|s| (m.seq, s.clone())))
                    .collect();
                let a = admit(last.as_ref(), post, &known, rules);
                unit.told(&a);
                for (m, _) in &a.store {
                    assert!(
                        stored.insert(m.seq, m.clone()).is_none(),
                        "seed {seed}: seq {} stored twice",
                        m.seq
                    );
                }
                for m in a.fused() {
                    // Every admitted message is one the filter takes: a tracker never stalls.
                    let e = live
                        .update(m)
                        .unwrap_or_else(|e| panic!("seed {seed}: seq {}: {e}", m.seq));
                    estimates.push((e.x, e.y, e.heading));
                    fused.push(m.clone());
                }
                if let Some(l) = &a.last {
                    assert!(
                        last.as_ref().is_none_or(|p| l.seq >= p.seq),
                        "seed {seed}: last went back"
                    );
                }
                last = a.last;
            }
            assert!(fused.len() > 50, "seed {seed}: only {} fused", fused.len());
            // The restart replays what was fused, in seq order: the same order as live.
            let mut replayed: Vec<NavShoeMessage> = fused.clone();
            replayed.sort_by_key(|m| m.seq);
            assert_eq!(replayed, fused, "seed {seed}: live order is seq order");
            let mut again = footslam::FootSlam::new(config.clone(), start.clone(), None);
            let positions: Vec<_> = replayed
                .iter()
                .map(|m| again.update(m).map(|e| (e.x, e.y, e.heading)).unwrap())
                .collect();
            assert_eq!(positions, estimates, "seed {seed}: replay differs");
        }
    }

    #[test]
    fn a_merge_that_would_make_a_jump_is_not_made() {
        // 10 m every 0.01 s: each step is allowed (10 m/s over at least 1 s), two together are not.
        let post: Vec<_> = (0..100).map(|i| m(i, i as f64 * 0.01, i as f64 * 10.0)).collect();
        let rules = Rules { catch_up: 10, ..RULES };
        let a = admit(None, post, &HashMap::new(), rules);
        let fused: Vec<&NavShoeMessage> = a.fused().collect();
        for pair in fused.windows(2) {
            assert!(footslam::validate::check_against(pair[0], pair[1]).is_ok());
        }
        assert_eq!(fused.len(), 100, "nothing could be merged");
    }
}
