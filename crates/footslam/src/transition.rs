//! The map weight of one transition: the Dirichlet-multinomial predictive probability of leaving a
//! prism through a face, given the particle's own counts and the prior pseudo-counts, compared
//! with the uninformed probability 1/8.
//!
//! Two choices against the shrinking-map trap (docs/footslam.md): a crossing is counted on the
//! physical face shared by both prisms (so walking back is as likely as walking on), and the
//! particle's own entry into the prism it now leaves is not counted as evidence for the exit.

use std::hash::Hasher;
use std::sync::Arc;

use crate::counts::FaceCounts;
use crate::hexgrid::{Face, PrismId};
use crate::prior_map::PriorMap;

/// A negative prior counter (a `not_allowed` area) cannot push a pseudo-count below this share of
/// `alpha0`: the face stays possible, only very unlikely.
const MIN_ALPHA_SHARE: f64 = 1e-3;

/// The pseudo-counts of one prism's faces, and their sum (what the predictive probability
/// divides by).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PrismAlpha {
    pub faces: [f64; Face::COUNT],
    pub sum: f64,
}

impl PrismAlpha {
    pub fn new(faces: [f64; Face::COUNT]) -> Self {
        PrismAlpha {
            faces,
            sum: faces.iter().sum(),
        }
    }
}

/// Pseudo-counts alpha(H, e) = alpha0' + PMWF * C(H, e) for every prism, read from the shared
/// prior map (not a copy per filter: a hundred responders in one building would hold a hundred).
/// alpha0' is `prior_alpha0` on a prism the prior has counters for and `alpha0` elsewhere: the
/// uninformed share is what a face the prior gives nothing to (a floor away from stairs, a side
/// the plan's gas never reaches) still gets, so on a known plan it is small.
#[derive(Clone)]
pub struct PriorAlpha {
    pmwf: f64,
    /// The uninformed pseudo-count on a prism the prior knows.
    known_alpha0: f64,
    prior: Option<Arc<PriorMap>>,
    /// A prism without a prior: alpha0 on every face.
    uniform: PrismAlpha,
}

impl PriorAlpha {
    pub fn new(prior: Option<Arc<PriorMap>>, alpha0: f64, known_alpha0: f64, pmwf: f64) -> Self {
        PriorAlpha {
            pmwf,
            known_alpha0,
            prior,
            uniform: PrismAlpha::new([alpha0; Face::COUNT]),
        }
    }

    /// The prior map the pseudo-counts come from.
    pub fn prior(&self) -> Option<&PriorMap> {
        self.prior.as_deref()
    }

    /// alpha(H, e) for the 8 faces of `id`.
    pub fn alpha(&self, id: PrismId) -> PrismAlpha {
        match self.prior.as_ref().and_then(|p| p.counters.get(&id)) {
            None => self.uniform,
            Some(c) => {
                let alpha0 = self.known_alpha0;
                PrismAlpha::new(std::array::from_fn(|e| {
                    (alpha0 + self.pmwf * c[e] as f64).max(alpha0 * MIN_ALPHA_SHARE)
                }))
            }
        }
    }
}

/// Multiplicative weight factor for leaving a prism with `counts` through `face`, having entered
/// it through `entered_by` (whose count the particle itself added).
pub fn transition_factor(counts: &FaceCounts, entered_by: Option<Face>, alpha: &PrismAlpha, face: Face) -> f64 {
    // Integer sums: exact, and cheaper than converting eight counters.
    let mut total: u32 = counts.iter().map(|&n| u32::from(n)).sum();
    let mut here = u32::from(counts[face.index()]);
    if let Some(entry) = entered_by
        && counts[entry.index()] > 0
    {
        total -= 1;
        if entry == face {
            here -= 1;
        }
    }
    let p = (f64::from(here) + alpha.faces[face.index()]) / (f64::from(total) + alpha.sum);
    // 1/8 is what a prism that nobody knows anything about predicts.
    p * Face::COUNT as f64
}

/// A cheap hash for prism ids (multiply-xorshift); the keys are not adversarial.
#[derive(Default)]
pub struct PrismHasher(u64);

impl Hasher for PrismHasher {
    fn finish(&self) -> u64 {
        let h = self.0.wrapping_mul(0x9E37_79B9_7F4A_7C15);
        h ^ (h >> 29)
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0.rotate_left(8) ^ b as u64).wrapping_mul(0x100_0000_01B3);
        }
    }
    fn write_i32(&mut self, v: i32) {
        self.0 = (self.0.rotate_left(21) ^ v as u32 as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unknown_prism_is_neutral_and_revisits_are_rewarded() {
        let alpha = PrismAlpha::new([0.5; 8]);
        // Fresh prism, entered through face 3 (counted): leaving through 0 is neutral.
        let mut counts = [0u8; 8];
        counts[3] = 1;
        let f = transition_factor(&counts, Some(Face(3)), &alpha, Face(0));
        assert!((f - 1.0).abs() < 1e-12);
        // A corridor walked once: faces 3 and 0 counted. Coming back in through 0 and leaving
        // through 3 is twice as likely as the uninformed guess.
        counts[0] = 2;
        let back = transition_factor(&counts, Some(Face(0)), &alpha, Face(3));
        assert!((back - 8.0 * 1.5 / 6.0).abs() < 1e-12, "{back}");
        let into_wall = transition_factor(&counts, Some(Face(0)), &alpha, Face(1));
        assert!(into_wall < 1.0);
    }

    #[test]
    fn prior_counters_scale_with_pmwf_and_negative_ones_stay_positive() {
        let mut prior = PriorMap::default();
        let id = PrismId { q: 1, r: 2, layer: 0 };
        prior.counters.insert(id, [10.0, 0.0, 0.0, 10.0, 0.0, 0.0, -1e6, 0.0]);
        let a = PriorAlpha::new(Some(Arc::new(prior)), 0.5, 0.5, 0.1);
        let alpha = a.alpha(id);
        assert!((alpha.faces[0] - 1.5).abs() < 1e-12);
        assert!((alpha.faces[1] - 0.5).abs() < 1e-12);
        assert!(alpha.faces[6] > 0.0 && alpha.faces[6] < 0.01);
        assert!((alpha.sum - alpha.faces.iter().sum::<f64>()).abs() < 1e-12);
        assert_eq!(a.alpha(PrismId { q: 0, r: 0, layer: 0 }), PrismAlpha::new([0.5; 8]));
        assert!(transition_factor(&[0; 8], None, &alpha, Face(0)) > 1.0);
    }

    #[test]
    fn a_known_prism_gives_what_the_prior_excludes_little_and_an_unknown_one_stays_neutral() {
        let mut prior = PriorMap::default();
        let hall = PrismId { q: 0, r: 0, layer: 0 };
        // A floor hexagon in a hall half a metre from a wall: the angular PDF leaves the wall's two
        // sides 3.5 % each, the top and bottom nothing.
        prior
            .counters
            .insert(hall, [23.0, 23.0, 23.0, 23.0, 3.5, 3.5, 0.0, 0.0]);
        let weak = PriorAlpha::new(Some(Arc::new(prior.clone())), 0.5, 0.5, 0.1);
        let known = PriorAlpha::new(Some(Arc::new(prior)), 0.5, 0.01, 0.1);
        let cross = |a: &PriorAlpha, face| transition_factor(&[0; 8], None, &a.alpha(hall), Face(face));
        // Through the floor: 0.29 with the uninformed share at alpha0, under 0.01 at 0.01.
        assert!(
            cross(&weak, 6) > 0.25 && cross(&known, 6) < 0.01,
            "{} {}",
            cross(&weak, 6),
            cross(&known, 6)
        );
        // Towards the wall: 0.49 -> 0.29; into the open: 1.61 -> 1.85.
        assert!(cross(&weak, 4) > 0.45 && cross(&known, 4) < 0.3);
        assert!(cross(&known, 0) > cross(&weak, 0) + 0.2);
        // A prism without a prior is unchanged.
        let elsewhere = PrismId { q: 5, r: 5, layer: 0 };
        assert_eq!(known.alpha(elsewhere), PrismAlpha::new([0.5; 8]));
    }
}
