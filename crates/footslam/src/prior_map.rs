//! Prior counters per prism: what a floor plan, a scan or an earlier walk says about which faces
//! are crossed. The filter turns them into Dirichlet pseudo-counts `alpha0 + PMWF * C(H, e)`.

use std::collections::HashMap;

use serde::{Deserialize, Serialize};

use crate::hexgrid::{HexGrid, PrismId};

/// Counters C(H, e) on the 8 faces of each prism that has a prior. Prisms absent from `counters`
/// have no prior. A negative counter repels (used for `not_allowed` areas).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PriorMap {
    pub grid: Option<HexGrid>,
    pub counters: HashMap<PrismId, [f32; 8]>,
}
