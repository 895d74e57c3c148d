//! One IMU sample in SI units, a recording of them, and the warnings a reader may raise.

use std::fmt;

/// One inertial sample in the sensor (body) frame: specific force in m/s^2, angular rate in rad/s.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImuSample {
    /// Seconds since the first sample of the recording.
    pub t: f64,
    pub acc: [f64; 3],
    pub gyro: [f64; 3],
}

/// Samples in strictly increasing time, with what the reader had to repair on the way.
#[derive(Clone, Debug, Default)]
pub struct Recording {
    pub samples: Vec<ImuSample>,
    pub warnings: Vec<Warning>,
}

impl Recording {
    /// Median sample interval in seconds (robust to the gaps and jitter of real logs).
    pub fn median_dt(&self) -> f64 {
        let mut dts: Vec<f64> = self.samples.windows(2).map(|w| w[1].t - w[0].t).collect();
        if dts.is_empty() {
            return 0.0;
        }
        let mid = dts.len() / 2;
        *dts.select_nth_unstable_by(mid, f64::total_cmp).1
    }

    /// Duration from the first to the last sample, in seconds.
    pub fn duration(&self) -> f64 {
        match (self.samples.first(), self.samples.last()) {
            (Some(a), Some(b)) => b.t - a.t,
            _ => 0.0,
        }
    }
}

/// Something the reader or the navigator repaired or doubts, but that does not stop the run.
#[derive(Clone, Debug, PartialEq)]
pub enum Warning {
    /// Rows repeating an earlier timestamp were dropped (real loggers repeat rows).
    DuplicateTimestamps { count: usize, first_line: usize },
    /// Rows with a NaN or infinite value were dropped.
    NonFiniteSamples { count: usize, first_line: usize },
    /// Time jumped by much more than the sample interval (`count` times, the longest before
    /// `line`); the filter integrates across each gap with its true length.
    Gaps {
        count: usize,
        longest_seconds: f64,
        line: usize,
    },
    /// No stance phase for a long stretch: the position drifts without bound meanwhile.
    NoStance { from_t: f64, seconds: f64 },
    /// Samples before the first rest phase were skipped (the attitude is levelled there).
    SkippedBeforeRest { seconds: f64 },
}

impl fmt::Display for Warning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Warning::DuplicateTimestamps { count, first_line } => write!(
                f,
                "dropped {count} rows repeating an earlier timestamp (first at line {first_line})"
            ),
            Warning::NonFiniteSamples { count, first_line } => write!(
                f,
                "dropped {count} rows with NaN or infinite values (first at line {first_line})"
            ),
            Warning::Gaps {
                count,
                longest_seconds,
                line,
            } => write!(
                f,
                "{count} time gaps over 4 sample intervals, the longest {longest_seconds:.3} s before line {line}"
            ),
            Warning::NoStance { from_t, seconds } => write!(
                f,
                "no stance phase for {seconds:.1} s from t = {from_t:.1} s: the sensor never rests, position drifts freely"
            ),
            Warning::SkippedBeforeRest { seconds } => write!(
                f,
                "skipped the first {seconds:.2} s: navigation starts at the first rest phase"
            ),
        }
    }
}
