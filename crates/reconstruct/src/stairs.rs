//! Stairs: polygons given by the operator, between two levels that the cloud has. (Stepped
//! surfaces found in the cloud itself are not detected yet: see docs/reconstruction.md.)

use crate::operator::OperatorInput;
use floorplan::{Feature, FeatureKind};

/// The operator's stairs as plan features; stairs naming a level the cloud lacks are warned.
pub fn operator_stairs(operator: &OperatorInput, levels: &[i32], warnings: &mut Vec<String>) -> Vec<Feature> {
    let mut out = Vec::new();
    for (k, s) in operator.stairs.iter().enumerate() {
        if !levels.contains(&s.from_level) || !levels.contains(&s.to_level) {
            warnings.push(format!(
                "operator stairs {k}: levels {} -> {} are not both in the cloud (found {levels:?})",
                s.from_level, s.to_level
            ));
            continue;
        }
        let mut polygon = s.polygon.clone();
        // Polygons are closed rings in the plan format.
        if polygon.first() != polygon.last() {
            polygon.push(polygon[0]);
        }
        let kind = FeatureKind::Stairs {
            polygon,
            from_level: s.from_level,
            to_level: s.to_level,
            bottom_edge: s.bottom_edge,
            top_edge: s.top_edge,
        };
        out.push(Feature {
            id: Some(format!("stairs-{k}")),
            level: s.from_level,
            kind,
        });
    }
    out
}
