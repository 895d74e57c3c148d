//! How many particles the cloud needs: KLD-sampling (Fox, "Adapting the sample size in particle
//! filters through KLD-sampling", 2003) over the filter's own hexagonal prisms and heading bins.
//!
//! Fox's bound: if a distribution's support falls into `k` bins, then `n` samples drawn from it
//! keep the Kullback-Leibler divergence between their histogram and the true one below `epsilon`
//! with probability `1 - delta` when
//!
//! ```text
//! n >= (k - 1) / (2 epsilon) * (1 - 2 / (9 (k - 1)) + sqrt(2 / (9 (k - 1))) z_{1-delta})^3
//! ```
//!
//! (the Wilson-Hilferty form of the chi-square quantile). A converged cloud in a corridor
//! fills a few prisms and one or two heading bins and needs hundreds of particles; a cloud metres
//! wide after an open hall, or split between two corridors, fills hundreds of bins and needs
//! tens of thousands. A bin is a prism of the filter's grid (where the particle's counts go) times
//! one of `kld_heading_bins` heading-offset sectors: a particle's position and its heading offset
//! are what the next crossings depend on; its step-scale and gyro errors are left out (they
//! spread slowly and show up in the position).
//!
//! Fox counts bins while drawing one sample after another and stops when the bound is met. The
//! start cloud is drawn that way ([`Sequential`]). At a resampling the filter draws the next
//! generation systematically (low variance, all pointers at once, so the size must be known
//! first): [`KldBound::size_for`] takes instead the number of bins that `n` draws from the
//! weighted cloud occupy in expectation, `sum_b 1 - (1 - W_b)^n` over the bins' weights `W_b`,
//! and finds the smallest `n` that meets the bound for it. That is Fox's stopping rule with `k`
//! replaced by its mean, and needs no random numbers (the same seed gives the same sizes).

use std::collections::HashSet;
use std::f64::consts::{PI, TAU};

use crate::config::FilterConfig;
use crate::hexgrid::PrismId;
use crate::particle::Particle;

/// The KLD bound and the floor and ceiling of an adaptive particle count.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KldBound {
    /// Bound on the Kullback-Leibler divergence between the sampled and the true distribution.
    pub epsilon: f64,
    /// The standard normal quantile of `1 - delta`.
    pub z: f64,
    /// Heading-offset sectors of a full turn.
    pub heading_bins: u32,
    pub min: usize,
    pub max: usize,
}

impl KldBound {
    /// The bound a configuration asks for, or None for a fixed count. Values out of range fall
    /// back to the defaults (see [`FilterConfig::problems`] to report them instead).
    pub fn of(config: &FilterConfig) -> Option<KldBound> {
        if config.particles > 0 {
            return None;
        }
        let defaults = FilterConfig::default();
        let epsilon = if config.kld_epsilon.is_finite() && config.kld_epsilon > 0.0 {
            config.kld_epsilon
        } else {
            defaults.kld_epsilon
        };
        let delta = if config.kld_delta > 0.0 && config.kld_delta < 1.0 {
            config.kld_delta
        } else {
            defaults.kld_delta
        };
        let min = config.particles_min.max(1);
        Some(KldBound {
            epsilon,
            z: standard_normal_quantile(1.0 - delta),
            heading_bins: config.kld_heading_bins.clamp(1, MAX_HEADING_BINS),
            min,
            max: config.particles_max.max(min),
        })
    }

    /// Fox's bound for `k` occupied bins (a real number: `k` may be an expected count), before
    /// the floor and the ceiling.
    pub fn particles_for_bins(&self, k: f64) -> f64 {
        if k <= 1.0 {
            return 1.0;
        }
        let a = 2.0 / (9.0 * (k - 1.0));
        (k - 1.0) / (2.0 * self.epsilon) * (1.0 - a + a.sqrt() * self.z).powi(3)
    }

    /// The floor and the ceiling applied to [`Self::particles_for_bins`].
    fn clamped(&self, k: f64) -> usize {
        let n = self.particles_for_bins(k).ceil();
        if n >= self.max as f64 {
            self.max
        } else {
            (n as usize).max(self.min)
        }
    }

    /// The bin of a particle: its prism and its heading-offset sector, packed into one key
    /// (21 bits each for the hexagon's axial coordinates, 16 for the layer: distinct within a
    /// thousand kilometres and a few kilometres of height).
    pub fn bin(&self, prism: PrismId, offset: f64) -> u64 {
        let turn = (offset + PI).rem_euclid(TAU) / TAU;
        let sector = ((turn * self.heading_bins as f64) as u64).min(self.heading_bins as u64 - 1);
        let q = (prism.q as u64) & 0x1F_FFFF;
        let r = (prism.r as u64) & 0x1F_FFFF;
        let layer = (prism.layer as u64) & 0xFFFF;
        (q << 43) | (r << 22) | (layer << 6) | sector
    }

    /// The size of the next generation drawn from `particles` (normalised weights): the smallest
    /// `n` between the floor and the ceiling whose expected occupied bins meet the bound.
    /// `scratch` keeps its allocation between calls.
    pub fn size_for(&self, particles: &[Particle], scratch: &mut Vec<(u64, f64)>) -> usize {
        scratch.clear();
        scratch.extend(particles.iter().map(|p| (self.bin(p.prism, p.offset), p.weight)));
        scratch.sort_unstable_by_key(|&(bin, _)| bin);
        // One entry per bin: ln(1 - W_b), so that (1 - W_b)^n = exp(n ln(1 - W_b)).
        let mut bins = 0;
        for i in 0..scratch.len() {
            if bins > 0 && scratch[bins - 1].0 == scratch[i].0 {
                scratch[bins - 1].1 += scratch[i].1;
            } else {
                scratch[bins] = scratch[i];
                bins += 1;
            }
        }
        scratch.truncate(bins);
        for bin in scratch.iter_mut() {
            bin.1 = (-bin.1.clamp(0.0, 1.0)).ln_1p();
        }
        let expected_bins = |n: usize| scratch.iter().map(|&(_, l)| 1.0 - (n as f64 * l).exp()).sum::<f64>();
        let meets = |n: usize| self.clamped(expected_bins(n)) <= n;
        if meets(self.min) {
            return self.min;
        }
        if !meets(self.max) {
            return self.max;
        }
        // The expected bins are concave in n and the bound is concave in them (close to linear),
        // so n minus the bound is convex: negative at the floor, it turns non-negative once and
        // stays so. Bisection finds where.
        let (mut fails, mut holds) = (self.min, self.max);
        while holds - fails > 1 {
            let mid = fails + (holds - fails) / 2;
            if meets(mid) {
                holds = mid;
            } else {
                fails = mid;
            }
        }
        holds
    }
}

/// More heading sectors than this would be finer than the heading noise of one message.
const MAX_HEADING_BINS: u32 = 360;

/// Fox's sequential rule for drawing a cloud from scratch (the start): count the bins of the
/// particles drawn so far, and stop once their number meets the bound.
pub struct Sequential {
    bound: KldBound,
    bins: HashSet<u64>,
    drawn: usize,
}

impl Sequential {
    pub fn new(bound: KldBound) -> Sequential {
        Sequential {
            bound,
            bins: HashSet::new(),
            drawn: 0,
        }
    }

    /// Counts one drawn particle.
    pub fn add(&mut self, prism: PrismId, offset: f64) {
        self.bins.insert(self.bound.bin(prism, offset));
        self.drawn += 1;
    }

    /// Whether the particles drawn so far are enough.
    pub fn enough(&self) -> bool {
        self.drawn >= self.bound.max || self.drawn >= self.bound.clamped(self.bins.len() as f64)
    }
}

/// The standard normal quantile (inverse distribution function) of `p` in (0, 1): Acklam's
/// rational approximation, relative error below 1.2e-9.
pub fn standard_normal_quantile(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969683028665376e1,
        2.209460984245205e2,
        -2.759285104469687e2,
        1.383_577_518_672_69e2,
        -3.066479806614716e1,
        2.506628277459239,
    ];
    const B: [f64; 5] = [
        -5.447609879822406e1,
        1.615858368580409e2,
        -1.556989798598866e2,
        6.680131188771972e1,
        -1.328068155288572e1,
    ];
    const C: [f64; 6] = [
        -7.784894002430293e-3,
        -3.223964580411365e-1,
        -2.400758277161838,
        -2.549732539343734,
        4.374664141464968,
        2.938163982698783,
    ];
    const D: [f64; 4] = [
        7.784695709041462e-3,
        3.224671290700398e-1,
        2.445134137142996,
        3.754408661907416,
    ];
    let p = p.clamp(1e-300, 1.0 - 1e-16);
    let tail = |q: f64| {
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    };
    if p < 0.02425 {
        tail((-2.0 * p.ln()).sqrt())
    } else if p > 1.0 - 0.02425 {
        -tail((-2.0 * (1.0 - p).ln()).sqrt())
    } else {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::counts::MapStore;
    use crate::vertical::Floor;

    fn bound(min: usize, max: usize) -> KldBound {
        KldBound {
            epsilon: 0.05,
            z: standard_normal_quantile(0.99),
            heading_bins: 12,
            min,
            max,
        }
    }

    fn particle(store: &mut MapStore, q: i32, offset: f64, weight: f64) -> Particle {
        Particle {
            pos: [0.0; 3],
            offset,
            scale: 0.0,
            gyro_scale: 0.0,
            prism: PrismId { q, r: 0, layer: 0 },
            entered_by: None,
            weight,
            log_likelihood: 0.0,
            counts: store.new_map(),
            history: Default::default(),
            floor: Floor::default(),
        }
    }

    #[test]
    fn the_normal_quantile_matches_the_table() {
        for (p, z) in [
            (0.5, 0.0),
            (0.9, 1.281_551_6),
            (0.99, 2.326_347_9),
            (0.999, 3.090_232_3),
            (0.01, -2.326_347_9),
        ] {
            assert!(
                (standard_normal_quantile(p) - z).abs() < 1e-6,
                "{p}: {}",
                standard_normal_quantile(p)
            );
        }
    }

    #[test]
    fn fox_bound_for_known_bin_counts() {
        let b = bound(1, usize::MAX);
        // (k - 1) / (2 eps) * (1 - 2/(9(k-1)) + sqrt(2/(9(k-1))) z)^3, worked by hand.
        assert!(
            (b.particles_for_bins(10.0) - 217.4).abs() < 0.5,
            "{}",
            b.particles_for_bins(10.0)
        );
        assert!(
            (b.particles_for_bins(100.0) - 1344.0).abs() < 5.0,
            "{}",
            b.particles_for_bins(100.0)
        );
        assert!(
            (b.particles_for_bins(1000.0) - 11_063.0).abs() < 20.0,
            "{}",
            b.particles_for_bins(1000.0)
        );
        assert_eq!(b.particles_for_bins(1.0), 1.0);
    }

    #[test]
    fn a_narrow_cloud_gets_the_floor_a_wide_one_more_and_the_ceiling_holds() {
        let mut store = MapStore::new();
        let b = bound(500, 20_000);
        let mut scratch = Vec::new();
        // 1,000 particles in 3 prisms, one heading: the floor.
        let narrow: Vec<_> = (0..1000).map(|i| particle(&mut store, i % 3, 0.0, 1e-3)).collect();
        assert_eq!(b.size_for(&narrow, &mut scratch), 500);
        // 2,000 particles in 400 bins of equal weight: n draws fill 400 (1 - e^(-n/400)) of them.
        let wide: Vec<_> = (0..2000)
            .map(|i| particle(&mut store, i % 100, (i / 100 % 4) as f64 * 0.6, 5e-4))
            .collect();
        let n = b.size_for(&wide, &mut scratch);
        let k = 400.0 * (1.0 - (-(n as f64) / 400.0).exp());
        assert!(b.particles_for_bins(k) <= n as f64 + 1.0, "{n} particles for {k} bins");
        let k_less = 400.0 * (1.0 - (-((n - 1) as f64) / 400.0).exp());
        assert!(b.particles_for_bins(k_less) > (n - 1) as f64, "{n} is not the smallest");
        assert!((4000..6000).contains(&n), "{n}");
        // The same cloud under a low ceiling gets the ceiling.
        assert_eq!(bound(500, 3000).size_for(&wide, &mut scratch), 3000);
    }

    #[test]
    fn the_heaviest_bins_decide_not_the_number_of_stragglers() {
        let mut store = MapStore::new();
        let b = bound(100, 50_000);
        let mut scratch = Vec::new();
        // Nearly all weight in one bin, 999 stragglers of negligible weight each in its own bin.
        let mut cloud = vec![particle(&mut store, 0, 0.0, 1.0 - 999e-9)];
        cloud.extend((1..1000).map(|q| particle(&mut store, q, 0.0, 1e-9)));
        assert_eq!(b.size_for(&cloud, &mut scratch), 100);
    }

    #[test]
    fn heading_sectors_wrap_and_prisms_stay_apart() {
        let b = bound(1, 10);
        let p = PrismId { q: -3, r: 7, layer: -2 };
        assert_eq!(b.bin(p, PI - 1e-9), b.bin(p, PI - 1e-9 + TAU));
        assert_ne!(b.bin(p, 0.0), b.bin(p, PI / 2.0));
        assert_ne!(b.bin(p, 0.0), b.bin(PrismId { layer: -1, ..p }, 0.0));
        assert_ne!(b.bin(p, 0.0), b.bin(PrismId { q: 3, ..p }, 0.0));
    }

    #[test]
    fn the_sequential_rule_stops_at_the_bound() {
        let b = bound(50, 100_000);
        let mut s = Sequential::new(b);
        let mut n = 0;
        // Every particle in one of 20 bins, cycling: 20 bins need 20 drawn, the bound far more.
        while !s.enough() {
            s.add(
                PrismId {
                    q: n % 20,
                    r: 0,
                    layer: 0,
                },
                0.0,
            );
            n += 1;
        }
        assert_eq!(n, b.particles_for_bins(20.0).ceil() as i32);
    }
}
