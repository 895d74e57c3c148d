//! What a floor plan may be before the server builds its prior: the prior build's lattice
//! covers the plan's bounding box on every level, so its memory and time grow with the box's
//! area times the levels (a 100 km x 100 km outline asked for 640 GB and aborted the process).
//! Every bound is checked on the parsed plan, before anything is allocated for it.

use floorplan::{FeatureKind, FloorPlan};

use crate::config::Limits;
use crate::error::{ApiError, ApiResult};

/// The plan's bounding box over every feature of every level: (min x, min y, max x, max y).
fn bounds(plan: &FloorPlan) -> Option<[f64; 4]> {
    let mut b = [f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY];
    for [x, y] in plan.features.iter().flat_map(|f| points(&f.kind)) {
        b = [b[0].min(x), b[1].min(y), b[2].max(x), b[3].max(y)];
    }
    (b[0] <= b[2]).then_some(b)
}

fn points(kind: &FeatureKind) -> Vec<[f64; 2]> {
    match kind {
        FeatureKind::Wall { line, .. } | FeatureKind::Door { line } => line.clone(),
        FeatureKind::Stairs {
            polygon,
            bottom_edge,
            top_edge,
            ..
        } => polygon.iter().chain(bottom_edge).chain(top_edge).copied().collect(),
        FeatureKind::Room { polygon, .. } | FeatureKind::Outline { polygon } | FeatureKind::NotAllowed { polygon } => {
            polygon.clone()
        }
        FeatureKind::Gtp { point, .. } => vec![*point],
    }
}

fn vertices(kind: &FeatureKind) -> usize {
    match kind {
        FeatureKind::Wall { line, .. } | FeatureKind::Door { line } => line.len(),
        FeatureKind::Stairs { polygon, .. } => polygon.len() + 4,
        FeatureKind::Room { polygon, .. } | FeatureKind::Outline { polygon } | FeatureKind::NotAllowed { polygon } => {
            polygon.len()
        }
        FeatureKind::Gtp { .. } => 1,
    }
}

/// 413 for too many parts, 422 for a building too large, each naming the limit.
pub fn check(plan: &FloorPlan, limits: &Limits) -> ApiResult<()> {
    let too_many = |what: &str, n: usize, limit: usize, key: &str| {
        ApiError::too_large(format!(
            "floor plan: {n} {what}, over the limit of {limit} (limits.{key})"
        ))
    };
    if plan.levels.len() > limits.plan_levels {
        return Err(too_many("levels", plan.levels.len(), limits.plan_levels, "plan_levels"));
    }
    if plan.features.len() > limits.plan_features {
        return Err(too_many(
            "features",
            plan.features.len(),
            limits.plan_features,
            "plan_features",
        ));
    }
    let n: usize = plan.features.iter().map(|f| vertices(&f.kind)).sum();
    if n > limits.plan_vertices {
        return Err(too_many("vertices", n, limits.plan_vertices, "plan_vertices"));
    }
    let Some([x0, y0, x1, y1]) = bounds(plan) else {
        return Ok(());
    };
    let (w, h) = (x1 - x0, y1 - y0);
    if !(w.is_finite() && h.is_finite()) || w.max(h) > limits.plan_extent_m {
        return Err(ApiError::unprocessable(format!(
            "floor plan: {w:.0} m x {h:.0} m, over the limit of {} m a side (limits.plan_extent_m)",
            limits.plan_extent_m
        )));
    }
    let area = w * h * plan.levels.len().max(1) as f64;
    if area > limits.plan_area_m2 {
        return Err(ApiError::unprocessable(format!(
            "floor plan: {w:.0} m x {h:.0} m on {} levels is {area:.0} m2, over the limit of {} m2 \
             (limits.plan_area_m2)",
            plan.levels.len(),
            limits.plan_area_m2
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use floorplan::{Feature, Level};

    fn square(side: f64, levels: i32) -> FloorPlan {
        FloorPlan {
            name: "square".into(),
            georef: None,
            levels: (0..levels)
                .map(|l| Level {
                    level: l,
                    name: format!("L{l}"),
                    elevation: 3.0 * f64::from(l),
                    height: 3.0,
                })
                .collect(),
            features: vec![Feature {
                id: None,
                level: 0,
                kind: FeatureKind::Outline {
                    polygon: vec![[0.0, 0.0], [side, 0.0], [side, side], [0.0, side], [0.0, 0.0]],
                },
            }],
        }
    }

    #[test]
    fn the_outline_that_aborted_the_server_is_refused_naming_the_limit() {
        let limits = Limits::default();
        let e = check(&square(100_000.0, 1), &limits).unwrap_err();
        assert_eq!(e.status.as_u16(), 422);
        assert!(e.message.contains("limits.plan_extent_m"), "{}", e.message);
        // Within a side but too much floor over many levels.
        let e = check(&square(900.0, 10), &limits).unwrap_err();
        assert!(e.message.contains("limits.plan_area_m2"), "{}", e.message);
        check(&square(100.0, 10), &limits).unwrap();
    }

    #[test]
    fn counts_over_their_limits_are_413() {
        let limits = Limits {
            plan_vertices: 4,
            ..Limits::default()
        };
        let e = check(&square(10.0, 1), &limits).unwrap_err();
        assert_eq!(e.status.as_u16(), 413);
        assert!(
            e.message.contains("5 vertices") && e.message.contains("limits.plan_vertices"),
            "{}",
            e.message
        );
    }
}
