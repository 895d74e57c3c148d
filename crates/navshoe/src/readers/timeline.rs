//! Repairs the time axis of a parsed recording: drops repeated timestamps and NaN rows, flags gaps.

use super::ReadError;
use crate::sample::{ImuSample, Recording, Warning};

/// One parsed row before repair: where it came from and its values in SI units.
#[derive(Clone, Copy, Debug)]
pub struct Row {
    pub line: usize,
    pub t: f64,
    pub acc: [f64; 3],
    pub gyro: [f64; 3],
}

/// A gap is reported when an interval exceeds this many median intervals.
const GAP_FACTOR: f64 = 4.0;

/// Orders the rows into a [`Recording`] whose time starts at zero and strictly increases.
pub fn assemble(rows: Vec<Row>) -> Result<Recording, ReadError> {
    let total = rows.len();
    if total == 0 {
        return Err(ReadError::Empty);
    }
    let mut warnings = Vec::new();
    // Rows with a NaN anywhere carry no usable sample; many of them mean a broken logger.
    let (finite, non_finite): (Vec<Row>, Vec<Row>) = rows.into_iter().partition(is_finite);
    if let Some(first) = non_finite.first() {
        if non_finite.len() * 2 > total {
            return Err(ReadError::MostlyNonFinite {
                count: non_finite.len(),
                total,
                first_line: first.line,
            });
        }
        warnings.push(Warning::NonFiniteSamples {
            count: non_finite.len(),
            first_line: first.line,
        });
    }
    let numbered = drop_repeats(&finite, &mut warnings)?;
    if numbered.is_empty() {
        return Err(ReadError::Empty);
    }
    flag_gaps(&numbered, &mut warnings);
    let samples = numbered.into_iter().map(|(_, s)| s).collect();
    Ok(Recording { samples, warnings })
}

fn is_finite(row: &Row) -> bool {
    row.t.is_finite() && row.acc.iter().chain(&row.gyro).all(|v| v.is_finite())
}

/// Keeps the first of rows sharing a timestamp; time running backwards is an error.
fn drop_repeats(rows: &[Row], warnings: &mut Vec<Warning>) -> Result<Vec<(usize, ImuSample)>, ReadError> {
    let t0 = rows.first().map_or(0.0, |r| r.t);
    let mut samples = Vec::with_capacity(rows.len());
    let mut repeats = 0;
    let mut first_repeat = 0;
    let mut previous = f64::NEG_INFINITY;
    for row in rows {
        if row.t < previous {
            return Err(ReadError::TimeBackwards {
                line: row.line,
                t: row.t,
                previous,
            });
        }
        if row.t == previous {
            if repeats == 0 {
                first_repeat = row.line;
            }
            repeats += 1;
            continue;
        }
        previous = row.t;
        let sample = ImuSample {
            t: row.t - t0,
            acc: row.acc,
            gyro: row.gyro,
        };
        samples.push((row.line, sample));
    }
    if repeats > 0 {
        warnings.push(Warning::DuplicateTimestamps {
            count: repeats,
            first_line: first_repeat,
        });
    }
    Ok(samples)
}

/// Reports intervals much longer than usual, once: the count and the longest (the filter
/// integrates across them regardless, with the true interval).
fn flag_gaps(samples: &[(usize, ImuSample)], warnings: &mut Vec<Warning>) {
    let mut dts: Vec<f64> = samples.windows(2).map(|w| w[1].1.t - w[0].1.t).collect();
    if dts.is_empty() {
        return;
    }
    let mid = dts.len() / 2;
    let limit = GAP_FACTOR * *dts.select_nth_unstable_by(mid, f64::total_cmp).1;
    let mut count = 0;
    let mut longest = (0, 0.0);
    for w in samples.windows(2) {
        let dt = w[1].1.t - w[0].1.t;
        if dt > limit {
            count += 1;
            if dt > longest.1 {
                longest = (w[1].0, dt);
            }
        }
    }
    if count > 0 {
        warnings.push(Warning::Gaps {
            count,
            longest_seconds: longest.1,
            line: longest.0,
        });
    }
}
