//! Constrained-ZUPT-FGO `imuMeasLeft.csv`: `time_index` at 60 Hz, acc in m/s^2, gyro in rad/s,
//! and the authors' own zero-velocity flag (ignored: we detect stance ourselves).

use super::ReadError;
use super::fields::{data_lines, header_cells, number};
use super::timeline::{Row, assemble};
use crate::sample::Recording;

/// The data set's sample rate: `time_index` counts samples.
pub const RATE_HZ: f64 = 60.0;

const COLUMNS: [&str; 7] = ["time_index", "acc_x", "acc_y", "acc_z", "gyro_x", "gyro_y", "gyro_z"];

/// Parses the whole file; an eighth column (`is_zero_vel`) is allowed and ignored.
pub fn parse(text: &str) -> Result<Recording, ReadError> {
    let mut lines = data_lines(text);
    let (line, header) = lines.next().ok_or(ReadError::Empty)?;
    let width = check_header(line, header)?;
    let mut rows = Vec::new();
    for (line, row) in lines {
        let cells: Vec<&str> = row.split(',').collect();
        if cells.len() != width {
            return Err(ReadError::Columns {
                line,
                expected: width,
                found: cells.len(),
            });
        }
        let mut v = [0.0; 7];
        for (i, name) in COLUMNS.iter().enumerate() {
            v[i] = number(line, cells[i], name)?;
        }
        rows.push(Row {
            line,
            t: v[0] / RATE_HZ,
            acc: [v[1], v[2], v[3]],
            gyro: [v[4], v[5], v[6]],
        });
    }
    assemble(rows)
}

/// Returns the row width (7, or 8 with `is_zero_vel`).
fn check_header(line: usize, header: &str) -> Result<usize, ReadError> {
    let cells = header_cells(header);
    let ok = cells.len() >= 7
        && cells.len() <= 8
        && cells.iter().zip(COLUMNS).all(|(c, e)| c == e)
        && (cells.len() == 7 || cells[7] == "is_zero_vel");
    if !ok {
        return Err(ReadError::Header {
            line,
            message: format!("expected `{},is_zero_vel`, found `{header}`", COLUMNS.join(",")),
        });
    }
    Ok(cells.len())
}
