//! Lantern's generic IMU CSV: a header names each column and its unit, e.g.
//! `t [s],ax [m/s^2],ay [m/s^2],az [m/s^2],gx [rad/s],gy [rad/s],gz [rad/s]`.
//!
//! Columns may come in any order; unknown columns are ignored. Units: time `s`, `ms` or `us`;
//! acceleration `m/s^2` or `g`; angular rate `rad/s` or `deg/s`. See docs/formats.md.

use super::ReadError;
use super::fields::{data_lines, number};
use super::timeline::{Row, assemble};
use crate::sample::Recording;
use crate::units::{DEG, STANDARD_GRAVITY};

/// The seven quantities the layout needs, in the order of [`Row`]'s values.
const NAMES: [&str; 7] = ["t", "ax", "ay", "az", "gx", "gy", "gz"];

/// Where each quantity sits in a row and the factor to SI.
struct Layout {
    index: [usize; 7],
    scale: [f64; 7],
    width: usize,
}

/// Parses the whole file: the first non-comment line is the header.
pub fn parse(text: &str) -> Result<Recording, ReadError> {
    let mut lines = data_lines(text);
    let (line, header) = lines.next().ok_or(ReadError::Empty)?;
    let layout = parse_header(line, header)?;
    let mut rows = Vec::new();
    for (line, row) in lines {
        let cells: Vec<&str> = row.split(',').collect();
        if cells.len() != layout.width {
            return Err(ReadError::Columns {
                line,
                expected: layout.width,
                found: cells.len(),
            });
        }
        let mut v = [0.0; 7];
        for (q, value) in v.iter_mut().enumerate() {
            *value = number(line, cells[layout.index[q]], NAMES[q])? * layout.scale[q];
        }
        rows.push(Row {
            line,
            t: v[0],
            acc: [v[1], v[2], v[3]],
            gyro: [v[4], v[5], v[6]],
        });
    }
    assemble(rows)
}

fn parse_header(line: usize, header: &str) -> Result<Layout, ReadError> {
    let error = |message: String| ReadError::Header { line, message };
    let mut index = [usize::MAX; 7];
    let mut scale = [1.0; 7];
    let cells: Vec<&str> = header.split(',').collect();
    for (i, cell) in cells.iter().enumerate() {
        let (name, unit) = split_name_unit(cell);
        let Some(q) = NAMES.iter().position(|n| *n == name) else {
            continue; // unknown columns are allowed and ignored
        };
        if index[q] != usize::MAX {
            return Err(error(format!("column `{name}` appears twice")));
        }
        index[q] = i;
        scale[q] = unit_scale(q, &unit).ok_or_else(|| {
            error(format!(
                "column `{name}`: unit `[{unit}]` is not one of {}",
                allowed_units(q)
            ))
        })?;
    }
    if let Some(q) = index.iter().position(|&i| i == usize::MAX) {
        return Err(error(format!(
            "missing column `{} [{}]` (the header must name t, ax, ay, az, gx, gy, gz with units)",
            NAMES[q],
            allowed_units(q)
        )));
    }
    Ok(Layout {
        index,
        scale,
        width: cells.len(),
    })
}

/// `"ax [m/s^2]"` -> `("ax", "m/s^2")`; a missing unit gives `""` (rejected by the caller).
fn split_name_unit(cell: &str) -> (String, String) {
    let cell = cell.trim();
    match (cell.find('['), cell.rfind(']')) {
        (Some(a), Some(b)) if b > a => (cell[..a].trim().to_lowercase(), cell[a + 1..b].trim().to_lowercase()),
        _ => (cell.to_lowercase(), String::new()),
    }
}

/// The factor from the declared unit of quantity `q` to SI.
fn unit_scale(q: usize, unit: &str) -> Option<f64> {
    match (q, unit) {
        (0, "s") => Some(1.0),
        (0, "ms") => Some(1e-3),
        (0, "us") => Some(1e-6),
        (1..=3, "m/s^2") => Some(1.0),
        (1..=3, "g") => Some(STANDARD_GRAVITY),
        (4..=6, "rad/s") => Some(1.0),
        (4..=6, "deg/s") => Some(DEG),
        _ => None,
    }
}

fn allowed_units(q: usize) -> &'static str {
    match q {
        0 => "s, ms, us",
        1..=3 => "m/s^2, g",
        _ => "rad/s, deg/s",
    }
}
