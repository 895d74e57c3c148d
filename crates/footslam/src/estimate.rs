//! The real-time estimate from the particle cloud: weighted mean position, circular mean heading,
//! and the radius of a circle that holds 95 % of the weight (of the cloud, or of one of its
//! modes: [`crate::modes`]).

use crate::particle::Particle;

/// Weighted mean (x, y, z).
pub fn weighted_centre(particles: &[Particle]) -> [f64; 3] {
    let mut m = [0.0; 3];
    for p in particles {
        for (mi, pi) in m.iter_mut().zip(p.pos) {
            *mi += p.weight * pi;
        }
    }
    m
}

/// The weighted sum of the particles' heading offsets as unit vectors. Every particle's building
/// heading is the same NavShoe heading turned by its offset, so their circular mean is that
/// heading turned by the angle of this sum: the filter adds each particle while it moves it (the
/// sine and cosine of its offset are at hand there) instead of taking both again per particle.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct OffsetSum {
    sin: f64,
    cos: f64,
}

impl OffsetSum {
    /// The sum over `particles`, computed from scratch.
    pub fn of(particles: &[Particle]) -> OffsetSum {
        let mut sum = OffsetSum::default();
        for p in particles {
            sum.add(p.weight, p.offset.sin_cos());
        }
        sum
    }

    /// Adds an offset given as (sine, cosine) with `weight` (any positive scale: only the angle counts).
    pub fn add(&mut self, weight: f64, (sin, cos): (f64, f64)) {
        self.sin += weight * sin;
        self.cos += weight * cos;
    }

    /// The mean offset, radians.
    pub fn angle(&self) -> f64 {
        self.sin.atan2(self.cos)
    }
}

/// Horizontal radius around `centre` holding `share` of the (normalised) weight: exact, in linear
/// time (a histogram finds the bin, only that bin is sorted). Squared distances order the particles
/// as the distances do, without a root per particle; only the answer gets one.
pub fn weighted_radius(particles: &[Particle], centre: [f64; 3], share: f64, scratch: &mut Vec<Ring>) -> f64 {
    radius_of_members(particles, centre, share, scratch, |_| true)
}

/// [`weighted_radius`] of the particles for which `member` holds, `share` of their own weight
/// (the radius of one mode of the cloud).
pub fn radius_of_members(
    particles: &[Particle],
    centre: [f64; 3],
    share: f64,
    scratch: &mut Vec<Ring>,
    member: impl Fn(&Particle) -> bool,
) -> f64 {
    let offset = |p: &Particle| (p.pos[0] - centre[0], p.pos[1] - centre[1]);
    scratch.clear();
    scratch.extend(particles.iter().enumerate().filter(|(_, p)| member(p)).map(|(i, p)| {
        let (dx, dy) = offset(p);
        Ring {
            d2: dx * dx + dy * dy,
            weight: p.weight,
            particle: i as u32,
        }
    }));
    let max = scratch.iter().map(|r| r.d2).fold(0.0, f64::max);
    if max == 0.0 {
        return 0.0;
    }
    const BINS: usize = 1024;
    // Bins of equal area (squared distance), not equal radius: as exact, since the bin is sorted.
    // Any monotone binning gives the same answer; a product is cheaper than a quotient.
    let per_bin = BINS as f64 / max;
    let bin_of = |d2: f64| ((d2 * per_bin) as usize).min(BINS - 1);
    let mut mass = [0.0f64; BINS];
    for r in scratch.iter() {
        mass[bin_of(r.d2)] += r.weight;
    }
    let total: f64 = mass.iter().sum();
    let target = share * total;
    let (mut below, mut bin) = (0.0, BINS - 1);
    for (i, m) in mass.iter().enumerate() {
        if below + m >= target {
            bin = i;
            break;
        }
        below += m;
    }
    // Within the bin: sort and walk to the target.
    scratch.retain(|r| bin_of(r.d2) == bin);
    scratch.sort_unstable_by(|a, b| a.d2.total_cmp(&b.d2));
    let radius_of = |r: &Ring| {
        let (dx, dy) = offset(&particles[r.particle as usize]);
        dx.hypot(dy)
    };
    for r in scratch.iter() {
        below += r.weight;
        if below >= target {
            return radius_of(r);
        }
    }
    scratch.last().map_or(max.sqrt(), radius_of)
}

/// One particle's squared distance from the centre and its weight (scratch of [`weighted_radius`]).
#[derive(Clone, Copy, Debug)]
pub struct Ring {
    d2: f64,
    weight: f64,
    particle: u32,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::counts::MapStore;
    use crate::hexgrid::PrismId;

    fn particle_at(x: f64, y: f64, weight: f64, store: &mut MapStore) -> Particle {
        Particle {
            pos: [x, y, 0.0],
            offset: 0.0,
            scale: 0.0,
            gyro_scale: 0.0,
            prism: PrismId { q: 0, r: 0, layer: 0 },
            entered_by: None,
            weight,
            log_likelihood: 0.0,
            counts: store.new_map(),
            history: Default::default(),
            floor: Default::default(),
        }
    }

    #[test]
    fn the_radius_is_where_the_weight_sorted_by_distance_reaches_the_share() {
        let mut store = MapStore::new();
        let mut x = 0x9E37_79B9_7F4A_7C15u64;
        let mut uniform = move || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut scratch = Vec::new();
        for cloud in 0..50 {
            let n = 10 + cloud * 40;
            let spread = 0.1 + cloud as f64;
            let mut particles: Vec<Particle> = (0..n)
                .map(|_| {
                    let (x, y, w) = (spread * (uniform() - 0.5), spread * (uniform() - 0.5), uniform());
                    particle_at(x, y, w, &mut store)
                })
                .collect();
            let total: f64 = particles.iter().map(|p| p.weight).sum();
            for p in particles.iter_mut() {
                p.weight /= total;
            }
            let centre = [0.01, -0.02, 0.0];
            let radius = weighted_radius(&particles, centre, 0.95, &mut scratch);
            // The slow way: every particle sorted by its distance, weights summed in that order.
            let mut by_distance: Vec<(f64, f64)> = particles
                .iter()
                .map(|p| ((p.pos[0] - centre[0]).hypot(p.pos[1] - centre[1]), p.weight))
                .collect();
            by_distance.sort_by(|a, b| a.0.total_cmp(&b.0));
            let at = by_distance
                .iter()
                .position(|d| d.0 == radius)
                .expect("the radius is a particle's distance");
            let before: f64 = by_distance[..at].iter().map(|d| d.1).sum();
            assert!(
                before < 0.95 + 1e-12,
                "cloud {cloud}: {before} of the weight lies inside {radius}"
            );
            assert!(
                before + by_distance[at].1 >= 0.95 - 1e-12,
                "cloud {cloud}: too little weight within {radius}"
            );
        }
        let one = [particle_at(3.0, 4.0, 1.0, &mut store)];
        assert_eq!(weighted_radius(&one, [0.0; 3], 0.95, &mut scratch), 5.0);
        assert_eq!(weighted_radius(&one, [3.0, 4.0, 0.0], 0.95, &mut scratch), 0.0);
    }

    #[test]
    fn the_mean_offset_is_circular_and_weighted() {
        let mut store = MapStore::new();
        let with_offset = |offset: f64, weight: f64, store: &mut MapStore| Particle {
            offset,
            ..particle_at(0.0, 0.0, weight, store)
        };
        // Across the seam at +-pi the mean is pi, not the arithmetic 0.
        let seam = [with_offset(3.1, 0.5, &mut store), with_offset(-3.1, 0.5, &mut store)];
        let angle = OffsetSum::of(&seam).angle();
        assert!((angle.abs() - std::f64::consts::PI).abs() < 1e-12, "{angle}");
        // Three quarters of the weight at 0.9 rad and a quarter at 0.1: atan2 of the weighted sum.
        let pair = [with_offset(0.9, 0.75, &mut store), with_offset(0.1, 0.25, &mut store)];
        let expected = (0.75 * 0.9f64.sin() + 0.25 * 0.1f64.sin()).atan2(0.75 * 0.9f64.cos() + 0.25 * 0.1f64.cos());
        assert!((OffsetSum::of(&pair).angle() - expected).abs() < 1e-15);
        assert!(expected > 0.6 && expected < 0.75, "{expected}");
        // Summed one by one with unnormalised weights (as the filter does), the angle is the same.
        let mut sum = OffsetSum::default();
        sum.add(3.0, 0.9f64.sin_cos());
        sum.add(1.0, 0.1f64.sin_cos());
        assert!((sum.angle() - expected).abs() < 1e-15);
    }
}
