//! XYZ / PTS text: one point a line, values separated by spaces, tabs, commas or semicolons.
//! Columns: `x y z`, `x y z intensity`, `x y z r g b` or `x y z intensity r g b` (PTS).
//! Lines starting with `#` or `//` are comments; a first line that is not numeric (column
//! names) and a PTS count line (a single whole number) are skipped.

use crate::error::{Error, Result};
use crate::point::Point;
use crate::source::{FileInfo, RawReader};
use std::fs::File;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};

pub(crate) struct XyzReader {
    path: PathBuf,
    r: BufReader<File>,
    line: u64,
    text: String,
    done: bool,
}

pub(crate) fn open(path: &Path) -> Result<(Box<dyn RawReader>, FileInfo)> {
    let file = File::open(path).map_err(|e| Error::io(path, e))?;
    let reader = XyzReader {
        path: path.to_path_buf(),
        r: BufReader::with_capacity(1 << 20, file),
        line: 0,
        text: String::new(),
        done: false,
    };
    Ok((
        Box::new(reader),
        FileInfo {
            point_count: None,
            bounds: None,
            has_color: false,
        },
    ))
}

fn is_separator(c: char) -> bool {
    c.is_ascii_whitespace() || c == ',' || c == ';'
}

impl XyzReader {
    /// Parses the current line; `None` for lines that carry no point.
    fn parse(&self) -> Result<Option<Point>> {
        let t = self.text.trim();
        if t.is_empty() || t.starts_with('#') || t.starts_with("//") {
            return Ok(None);
        }
        let mut vals = [0f64; 7];
        let mut n = 0;
        for w in t.split(is_separator).filter(|w| !w.is_empty()) {
            let Ok(v) = w.parse::<f64>() else {
                // A first line of column names is a header, not an error.
                if self.line == 1 {
                    return Ok(None);
                }
                return Err(Error::line(&self.path, self.line, format!("{w:?} is not a number")));
            };
            if n == vals.len() {
                return Err(Error::line(&self.path, self.line, "more than 7 values"));
            }
            vals[n] = v;
            n += 1;
        }
        let rgb = |i: usize| Some([vals[i], vals[i + 1], vals[i + 2]].map(|c| c.round().clamp(0.0, 255.0) as u8));
        let (x, y, z) = (vals[0], vals[1], vals[2]);
        match n {
            1 if self.line == 1 => Ok(None),
            3 | 4 => Ok(Some(Point { x, y, z, rgb: None })),
            6 => Ok(Some(Point { x, y, z, rgb: rgb(3) })),
            7 => Ok(Some(Point { x, y, z, rgb: rgb(4) })),
            _ => Err(Error::line(
                &self.path,
                self.line,
                format!("{n} values; expected 3, 4, 6 or 7"),
            )),
        }
    }
}

impl RawReader for XyzReader {
    fn read(&mut self, out: &mut Vec<Point>, max: usize) -> Result<usize> {
        let start = out.len();
        while !self.done && out.len() - start < max {
            self.text.clear();
            if self.r.read_line(&mut self.text).map_err(|e| Error::io(&self.path, e))? == 0 {
                self.done = true;
                break;
            }
            self.line += 1;
            if let Some(p) = self.parse()? {
                out.push(p);
            }
        }
        Ok(out.len() - start)
    }
}
