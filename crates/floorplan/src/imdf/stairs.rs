//! IMDF stairs: a `stairs` unit over the overlapping `stairs` unit one ordinal up is a flight,
//! stepped on at the lower unit's opening and off at the upper unit's.

use super::ImdfError;
use crate::validate::{distance_to_polyline, point_in_ring};
use crate::{Feature, FeatureKind, FloorPlan, Point2};

/// An opening whose ends lie this close to a stairs unit's boundary belongs to it, metres.
const OPENING_TOLERANCE: f64 = 0.3;

/// A stairs unit: its level and ring.
pub(super) struct StairsUnit {
    pub id: String,
    pub level: i32,
    pub ring: Vec<Point2>,
}

/// Pair each stairs unit with the stairs unit above it into a flight; a stairs unit with none
/// above and none below leads nowhere.
pub(super) fn link_stairs(
    stairs: &[StairsUnit],
    doors: &[(i32, Vec<Point2>)],
    plan: &mut FloorPlan,
) -> Result<(), ImdfError> {
    let err = |s: &StairsUnit, problem: String| ImdfError::Feature {
        file: "unit.geojson".into(),
        id: s.id.clone(),
        problem,
    };
    let overlaps = |a: &StairsUnit, b: &StairsUnit| {
        point_in_ring(centroid(&a.ring), &b.ring) || point_in_ring(centroid(&b.ring), &a.ring)
    };
    let opening = |s: &StairsUnit| {
        doors
            .iter()
            .find(|(l, d)| {
                *l == s.level
                    && [d[0], d[d.len() - 1]]
                        .iter()
                        .all(|p| distance_to_polyline(*p, &s.ring) <= OPENING_TOLERANCE)
            })
            .map(|(_, d)| [d[0], d[d.len() - 1]])
    };
    for s in stairs {
        let above = stairs.iter().find(|t| t.level == s.level + 1 && overlaps(s, t));
        let below = stairs.iter().any(|t| t.level == s.level - 1 && overlaps(s, t));
        let Some(above) = above else {
            if below {
                continue; // the top of a flight from below
            }
            return Err(err(
                s,
                format!(
                    "stairs unit on level {} leads nowhere: no stairs unit above or below it",
                    s.level
                ),
            ));
        };
        let bottom_edge =
            opening(s).ok_or_else(|| err(s, format!("stairs unit on level {} has no opening to step on", s.level)))?;
        let top_edge = opening(above).ok_or_else(|| {
            err(
                above,
                format!("stairs unit on level {} has no opening to step off", above.level),
            )
        })?;
        plan.features.push(Feature {
            id: Some(s.id.clone()),
            level: s.level,
            kind: FeatureKind::Stairs {
                polygon: s.ring.clone(),
                from_level: s.level,
                to_level: above.level,
                bottom_edge,
                top_edge,
            },
        });
    }
    Ok(())
}

fn centroid(ring: &[Point2]) -> Point2 {
    let n = ring.len().saturating_sub(1).max(1);
    let s = ring[..n].iter().fold([0.0, 0.0], |a, p| [a[0] + p[0], a[1] + p[1]]);
    [s[0] / n as f64, s[1] / n as f64]
}
