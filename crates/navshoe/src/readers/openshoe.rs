//! OpenShoe data set: no header, six columns acc x/y/z [m/s^2] then gyro x/y/z [rad/s], 820 Hz.

use super::ReadError;
use super::fields::{data_lines, numbers};
use super::timeline::{Row, assemble};
use crate::sample::Recording;

/// The OpenShoe unit's sample rate; the file has no time column.
pub const RATE_HZ: f64 = 820.0;

const COLUMNS: [&str; 6] = ["acc_x", "acc_y", "acc_z", "gyro_x", "gyro_y", "gyro_z"];

/// Parses the whole file; sample `i` is at `i / 820` s (counted before dropping bad rows).
pub fn parse(text: &str) -> Result<Recording, ReadError> {
    let mut rows = Vec::new();
    for (index, (line, row)) in data_lines(text).enumerate() {
        // A first row whose first cell is not a number is a header this layout does not have.
        let first = row.split(',').next().unwrap_or("").trim();
        if index == 0 && first.parse::<f64>().is_err() {
            return Err(ReadError::Header {
                line,
                message: "the OpenShoe layout has no header: use `--format generic` for a file with one".into(),
            });
        }
        let [ax, ay, az, gx, gy, gz] = numbers(line, row, &COLUMNS)?;
        rows.push(Row {
            line,
            t: index as f64 / RATE_HZ,
            acc: [ax, ay, az],
            gyro: [gx, gy, gz],
        });
    }
    assemble(rows)
}
