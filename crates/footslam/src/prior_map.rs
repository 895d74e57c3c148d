//! Prior counters per prism: what a floor plan, a scan or an earlier walk says about which faces
//! are crossed. The filter turns them into Dirichlet pseudo-counts `alpha0 + PMWF * C(H, e)`.

use std::collections::HashMap;
use std::hash::BuildHasherDefault;

use serde::{Deserialize, Serialize};

use crate::hexgrid::{HexGrid, PrismId};
use crate::transition::PrismHasher;

/// A hash map keyed by prism, with a cheap hash (the filter looks a prism up at every crossing).
/// Make one with `PrismMap::default()` or `collect()`.
pub type PrismMap<V> = HashMap<PrismId, V, BuildHasherDefault<PrismHasher>>;

/// Counters C(H, e) on the 8 faces of each prism that has a prior. Prisms absent from `counters`
/// have no prior. A negative counter repels (used for `not_allowed` areas). The filters of one
/// building share one prior (`Arc<PriorMap>`) and read it in place.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PriorMap {
    pub grid: Option<HexGrid>,
    pub counters: PrismMap<[f32; 8]>,
}
