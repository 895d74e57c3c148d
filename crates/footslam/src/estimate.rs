//! The real-time estimate from the particle cloud: weighted mean position, circular mean heading,
//! and the radius of the circle around the mean that holds 95 % of the weight.

use crate::particle::Particle;

/// Weighted mean (x, y, z) and circular mean heading, headings given by `heading_of`.
pub fn weighted_mean(particles: &[Particle], heading_of: impl Fn(&Particle) -> f64) -> ([f64; 3], f64) {
    let (mut m, mut s, mut c) = ([0.0; 3], 0.0, 0.0);
    for p in particles {
        for (mi, pi) in m.iter_mut().zip(p.pos) {
            *mi += p.weight * pi;
        }
        let (sin, cos) = heading_of(p).sin_cos();
        s += p.weight * sin;
        c += p.weight * cos;
    }
    (m, s.atan2(c))
}

/// Horizontal radius around `centre` holding `share` of the (normalised) weight: exact, in linear
/// time (a histogram finds the bin, only that bin is sorted).
pub fn weighted_radius(particles: &[Particle], centre: [f64; 3], share: f64, scratch: &mut Vec<(f64, f64)>) -> f64 {
    scratch.clear();
    scratch.extend(
        particles
            .iter()
            .map(|p| ((p.pos[0] - centre[0]).hypot(p.pos[1] - centre[1]), p.weight)),
    );
    let max = scratch.iter().map(|d| d.0).fold(0.0, f64::max);
    if max == 0.0 {
        return 0.0;
    }
    const BINS: usize = 1024;
    let bin_of = |d: f64| ((d / max * BINS as f64) as usize).min(BINS - 1);
    let mut mass = [0.0f64; BINS];
    for &(d, w) in scratch.iter() {
        mass[bin_of(d)] += w;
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
    scratch.retain(|&(d, _)| bin_of(d) == bin);
    scratch.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
    for &(d, w) in scratch.iter() {
        below += w;
        if below >= target {
            return d;
        }
    }
    scratch.last().map_or(max, |d| d.0)
}
