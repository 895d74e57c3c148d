//! x-io Gait-Tracking CSV: `Time (s)`, gyroscope X/Y/Z in deg/s, accelerometer X/Y/Z in g.

use super::ReadError;
use super::fields::{data_lines, header_cells, numbers};
use super::timeline::{Row, assemble};
use crate::sample::Recording;
use crate::units::{DEG, STANDARD_GRAVITY};

const COLUMNS: [&str; 7] = [
    "Time (s)",
    "Gyroscope X (deg/s)",
    "Gyroscope Y (deg/s)",
    "Gyroscope Z (deg/s)",
    "Accelerometer X (g)",
    "Accelerometer Y (g)",
    "Accelerometer Z (g)",
];

/// Parses the whole file; the header must name the seven columns in x-io's order.
pub fn parse(text: &str) -> Result<Recording, ReadError> {
    let mut lines = data_lines(text);
    let (line, header) = lines.next().ok_or(ReadError::Empty)?;
    check_header(line, header)?;
    let mut rows = Vec::new();
    for (line, row) in lines {
        let [t, gx, gy, gz, ax, ay, az] = numbers(line, row, &COLUMNS)?;
        rows.push(Row {
            line,
            t,
            acc: [ax, ay, az].map(|a| a * STANDARD_GRAVITY),
            gyro: [gx, gy, gz].map(|g| g * DEG),
        });
    }
    assemble(rows)
}

fn check_header(line: usize, header: &str) -> Result<(), ReadError> {
    let cells = header_cells(header);
    let expected: Vec<String> = COLUMNS.iter().map(|c| c.to_lowercase()).collect();
    if cells != expected {
        return Err(ReadError::Header {
            line,
            message: format!("expected the x-io columns `{}`, found `{header}`", COLUMNS.join(",")),
        });
    }
    Ok(())
}
