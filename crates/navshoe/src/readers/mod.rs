//! Readers: text of a recording -> [`Recording`] in SI units. One file per source layout.
//!
//! Every reader is pure (`&str` in, samples out) and reports bad input as a [`ReadError`] naming
//! the line. Shared steps: [`fields`] splits and parses a row, [`timeline`] repairs the time axis
//! (duplicates, gaps, NaN rows), and [`crate::units`] checks the units against the rest phase.

pub mod fields;
pub mod generic;
pub mod openshoe;
pub mod timeline;
pub mod xio;
pub mod zupt_fgo;

use crate::sample::Recording;
use std::fmt;
use std::str::FromStr;

/// The layouts `lantern navshoe --format` accepts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// x-io Gait-Tracking: `Time (s)`, gyroscope in deg/s, accelerometer in g.
    Xio,
    /// Constrained-ZUPT-FGO `imuMeasLeft.csv`: `time_index` at 60 Hz, m/s^2 and rad/s.
    ZuptFgo,
    /// OpenShoe data set: no header, acc m/s^2 then gyro rad/s, 820 Hz.
    OpenShoe,
    /// Lantern's own layout: a header naming columns and units (docs/formats.md, "Raw IMU CSV").
    Generic,
}

impl Format {
    pub const NAMES: [&'static str; 4] = ["xio", "zupt_fgo", "openshoe", "generic"];
}

impl FromStr for Format {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "xio" => Ok(Format::Xio),
            "zupt_fgo" => Ok(Format::ZuptFgo),
            "openshoe" => Ok(Format::OpenShoe),
            "generic" => Ok(Format::Generic),
            other => Err(format!(
                "unknown IMU format `{other}`: expected one of {}",
                Format::NAMES.join(", ")
            )),
        }
    }
}

impl fmt::Display for Format {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let name = match self {
            Format::Xio => "xio",
            Format::ZuptFgo => "zupt_fgo",
            Format::OpenShoe => "openshoe",
            Format::Generic => "generic",
        };
        f.write_str(name)
    }
}

/// Why a recording could not be read.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ReadError {
    #[error("the file is empty: no samples")]
    Empty,
    #[error("line {line}: header: {message}")]
    Header { line: usize, message: String },
    #[error("line {line}: expected {expected} columns, found {found}")]
    Columns { line: usize, expected: usize, found: usize },
    #[error("line {line}: column `{column}`: `{text}` is not a number")]
    Number { line: usize, column: String, text: String },
    #[error("line {line}: time goes backwards ({t} s after {previous} s)")]
    TimeBackwards { line: usize, t: f64, previous: f64 },
    #[error("{count} of {total} rows hold NaN or infinite values (first at line {first_line}): not a usable recording")]
    MostlyNonFinite {
        count: usize,
        total: usize,
        first_line: usize,
    },
    #[error("{0}")]
    Units(#[from] crate::units::UnitError),
}

/// Reads a whole recording of the given layout and checks its units against its rest phase.
pub fn read(format: Format, text: &str) -> Result<Recording, ReadError> {
    let recording = match format {
        Format::Xio => xio::parse(text)?,
        Format::ZuptFgo => zupt_fgo::parse(text)?,
        Format::OpenShoe => openshoe::parse(text)?,
        Format::Generic => generic::parse(text)?,
    };
    crate::units::check(&recording)?;
    Ok(recording)
}
