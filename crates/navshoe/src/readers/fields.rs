//! Splitting one CSV row into numbers, with the line number and column name in every error.

use super::ReadError;

/// The data lines of a text: (1-based line number, trimmed line), skipping blanks and `#` comments.
pub fn data_lines(text: &str) -> impl Iterator<Item = (usize, &str)> {
    text.lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'))
}

/// Parses exactly `N` comma-separated numbers (more columns are an error: the layout is fixed).
pub fn numbers<const N: usize>(line: usize, row: &str, names: &[&str; N]) -> Result<[f64; N], ReadError> {
    let mut out = [0.0; N];
    let mut found = 0;
    for (i, cell) in row.split(',').enumerate() {
        if i < N {
            out[i] = number(line, cell, names[i])?;
        }
        found = i + 1;
    }
    if found != N {
        return Err(ReadError::Columns {
            line,
            expected: N,
            found,
        });
    }
    Ok(out)
}

/// Parses one cell; `nan` and `inf` parse (the timeline drops such rows with a warning).
pub fn number(line: usize, cell: &str, column: &str) -> Result<f64, ReadError> {
    let cell = cell.trim();
    cell.parse::<f64>().map_err(|_| ReadError::Number {
        line,
        column: column.to_string(),
        text: cell.to_string(),
    })
}

/// The header cells of a row, trimmed and lower-cased, for matching column names.
pub fn header_cells(row: &str) -> Vec<String> {
    row.split(',').map(|c| c.trim().to_lowercase()).collect()
}
