//! A streaming PLY reader (ascii, binary little- and big-endian): only the `vertex` element is
//! read, in chunks; other elements before it are skipped, those after it are not read at all.
//! Our own rather than `ply-rs-bw`, because that crate parses a whole element into memory.

use crate::error::{Error, Result};
use crate::ply_header::{Element, Encoding, PlyHeader, Property, Scalar, read_header};
use crate::point::Point;
use crate::source::{FileInfo, RawReader};
use std::fs::File;
use std::io::{self, BufRead, BufReader, Read};
use std::path::{Path, PathBuf};

/// Which vertex properties hold the coordinates and the colour.
struct Roles {
    xyz: [usize; 3],
    rgb: Option<[usize; 3]>,
}

pub(crate) struct PlyReader {
    path: PathBuf,
    r: BufReader<File>,
    enc: Encoding,
    props: Vec<Property>,
    roles: Roles,
    declared: u64,
    read: u64,
    /// Ascii: number of the line last read (for error messages).
    line: u64,
    /// Binary without lists: bytes per vertex and byte offset of each property.
    fixed: Option<(usize, Vec<usize>)>,
    buf: Vec<u8>,
    text: String,
    vals: Vec<f64>,
    warnings: Vec<String>,
    finished: bool,
}

pub(crate) fn open(path: &Path) -> Result<(Box<dyn RawReader>, FileInfo)> {
    let file = File::open(path).map_err(|e| Error::io(path, e))?;
    let mut r = BufReader::with_capacity(1 << 20, file);
    let header: PlyHeader = read_header(path, &mut r)?;
    let Some(vi) = header.elements.iter().position(|e| e.name == "vertex") else {
        return Err(Error::header(path, "no vertex element"));
    };
    let mut line = header.lines;
    for el in &header.elements[..vi] {
        skip_element(path, &mut r, header.encoding, el, &mut line)?;
    }
    let vertex = &header.elements[vi];
    let roles = find_roles(path, &vertex.props)?;
    let fixed = fixed_layout(&vertex.props);
    let info = FileInfo {
        point_count: Some(vertex.count),
        bounds: None,
        has_color: roles.rgb.is_some(),
    };
    let reader = PlyReader {
        path: path.to_path_buf(),
        r,
        enc: header.encoding,
        props: vertex.props.clone(),
        roles,
        declared: vertex.count,
        read: 0,
        line,
        fixed,
        buf: Vec::new(),
        text: String::new(),
        vals: vec![0.0; vertex.props.len()],
        warnings: Vec::new(),
        finished: false,
    };
    Ok((Box::new(reader), info))
}

/// x, y, z must be scalar properties; colour is red/green/blue (or r/g/b, diffuse_red...).
fn find_roles(path: &Path, props: &[Property]) -> Result<Roles> {
    let find = |names: &[&str]| {
        props
            .iter()
            .position(|p| matches!(p, Property::Scalar { .. }) && names.contains(&p.name()))
    };
    let mut xyz = [0; 3];
    for (i, axis) in ["x", "y", "z"].iter().enumerate() {
        xyz[i] = find(&[axis])
            .ok_or_else(|| Error::header(path, format!("vertex element has no scalar {axis} property")))?;
    }
    let rgb = match (
        find(&["red", "r", "diffuse_red"]),
        find(&["green", "g", "diffuse_green"]),
        find(&["blue", "b", "diffuse_blue"]),
    ) {
        (Some(r), Some(g), Some(b)) => Some([r, g, b]),
        _ => None,
    };
    Ok(Roles { xyz, rgb })
}

/// Byte offsets of each property when no property is a list.
fn fixed_layout(props: &[Property]) -> Option<(usize, Vec<usize>)> {
    let mut offsets = Vec::with_capacity(props.len());
    let mut len = 0;
    for p in props {
        let Property::Scalar { ty, .. } = p else { return None };
        offsets.push(len);
        len += ty.size();
    }
    Some((len, offsets))
}

/// Skips an element that comes before the vertices (rare, but legal).
fn skip_element(path: &Path, r: &mut BufReader<File>, enc: Encoding, el: &Element, line: &mut u64) -> Result<()> {
    let short = || {
        Error::format(
            path,
            format!("element {} ends before its {} declared records", el.name, el.count),
        )
    };
    for _ in 0..el.count {
        if enc == Encoding::Ascii {
            let mut skipped = Vec::new();
            if r.read_until(b'\n', &mut skipped).map_err(|e| Error::io(path, e))? == 0 {
                return Err(short());
            }
            *line += 1;
            continue;
        }
        for p in &el.props {
            let n = match p {
                Property::Scalar { ty, .. } => ty.size() as u64,
                Property::List { count, item, .. } => {
                    let mut b = [0u8; 8];
                    r.read_exact(&mut b[..count.size()]).map_err(|_| short())?;
                    count.decode(&b, enc).max(0.0) as u64 * item.size() as u64
                }
            };
            if io::copy(&mut r.by_ref().take(n), &mut io::sink()).map_err(|e| Error::io(path, e))? < n {
                return Err(short());
            }
        }
    }
    Ok(())
}

/// A colour channel of any PLY type to 8 bits.
fn channel(v: f64, ty: Scalar) -> u8 {
    let v = match ty {
        Scalar::U16 => v / 257.0,
        Scalar::F32 | Scalar::F64 if v <= 1.0 => v * 255.0,
        _ => v,
    };
    v.round().clamp(0.0, 255.0) as u8
}

impl PlyReader {
    fn point(&self) -> Point {
        let [x, y, z] = self.roles.xyz.map(|i| self.vals[i]);
        let rgb = self.roles.rgb.map(|idx| {
            idx.map(|i| match self.props[i] {
                Property::Scalar { ty, .. } => channel(self.vals[i], ty),
                Property::List { .. } => 0,
            })
        });
        Point { x, y, z, rgb }
    }

    fn truncated(&self) -> Error {
        Error::Truncated {
            path: self.path.clone(),
            declared: self.declared,
            read: self.read,
        }
    }

    /// One ascii vertex line into `vals`.
    fn read_ascii(&mut self) -> Result<()> {
        loop {
            self.text.clear();
            if self.r.read_line(&mut self.text).map_err(|e| Error::io(&self.path, e))? == 0 {
                return Err(self.truncated());
            }
            self.line += 1;
            if !self.text.trim().is_empty() {
                break;
            }
        }
        let mut words = self.text.split_ascii_whitespace();
        let (path, line) = (&self.path, self.line);
        let mut next = |name: &str| -> Result<f64> {
            let w = words
                .next()
                .ok_or_else(|| Error::line(path, line, format!("too few values: property {name} is missing")))?;
            w.parse::<f64>()
                .map_err(|_| Error::line(path, line, format!("{w:?} is not a number (property {name})")))
        };
        for (i, p) in self.props.iter().enumerate() {
            match p {
                Property::Scalar { name, .. } => self.vals[i] = next(name)?,
                Property::List { name, .. } => {
                    let n = next(name)?;
                    for _ in 0..(n.max(0.0) as u64) {
                        next(name)?;
                    }
                }
            }
        }
        Ok(())
    }

    /// One binary vertex with list properties into `vals`.
    fn read_binary_record(&mut self) -> Result<()> {
        let mut b = [0u8; 8];
        for i in 0..self.props.len() {
            match self.props[i].clone() {
                Property::Scalar { ty, .. } => {
                    self.r.read_exact(&mut b[..ty.size()]).map_err(|_| self.truncated())?;
                    self.vals[i] = ty.decode(&b, self.enc);
                }
                Property::List { count, item, .. } => {
                    self.r
                        .read_exact(&mut b[..count.size()])
                        .map_err(|_| self.truncated())?;
                    let n = count.decode(&b, self.enc).max(0.0) as u64 * item.size() as u64;
                    let got = io::copy(&mut self.r.by_ref().take(n), &mut io::sink())
                        .map_err(|e| Error::io(&self.path, e))?;
                    if got < n {
                        return Err(self.truncated());
                    }
                }
            }
        }
        Ok(())
    }

    /// Binary vertices without lists, `n` at a time in one read.
    fn read_fixed(&mut self, out: &mut Vec<Point>, n: usize, len: usize, offsets: &[usize]) -> Result<()> {
        self.buf.resize(n * len, 0);
        let mut got = 0;
        while got < self.buf.len() {
            match self.r.read(&mut self.buf[got..]) {
                Ok(0) => break,
                Ok(k) => got += k,
                Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                Err(e) => return Err(Error::io(&self.path, e)),
            }
        }
        for rec in 0..got / len {
            let bytes = &self.buf[rec * len..(rec + 1) * len];
            for (i, p) in self.props.iter().enumerate() {
                if let Property::Scalar { ty, .. } = p {
                    self.vals[i] = ty.decode(&bytes[offsets[i]..], self.enc);
                }
            }
            out.push(self.point());
            self.read += 1;
        }
        if got < n * len {
            return Err(self.truncated());
        }
        Ok(())
    }

    /// After the last declared vertex: warn when data goes on (the count may be a lie).
    fn finish(&mut self) -> Result<()> {
        self.finished = true;
        let more = if self.enc == Encoding::Ascii {
            let mut rest = String::new();
            let mut found = false;
            while !found
                && self
                    .r
                    .by_ref()
                    .take(1 << 16)
                    .read_line(&mut rest)
                    .map_err(|e| Error::io(&self.path, e))?
                    > 0
            {
                found = !rest.trim().is_empty();
                rest.clear();
            }
            found
        } else {
            !self.r.fill_buf().map_err(|e| Error::io(&self.path, e))?.is_empty()
        };
        if more {
            self.warnings.push(format!(
                "{}: data continues after the {} vertices the header declares; the header's vertex count may be wrong",
                self.path.display(),
                self.declared
            ));
        }
        Ok(())
    }
}

impl RawReader for PlyReader {
    fn read(&mut self, out: &mut Vec<Point>, max: usize) -> Result<usize> {
        if self.finished {
            return Ok(0);
        }
        let n = (self.declared - self.read).min(max as u64) as usize;
        if n == 0 {
            self.finish()?;
            return Ok(0);
        }
        let start = out.len();
        match (self.enc, self.fixed.take()) {
            (Encoding::Ascii, fixed) => {
                self.fixed = fixed;
                for _ in 0..n {
                    self.read_ascii()?;
                    out.push(self.point());
                    self.read += 1;
                }
            }
            (_, Some((len, offsets))) => {
                let result = self.read_fixed(out, n, len, &offsets);
                self.fixed = Some((len, offsets));
                result?;
            }
            (_, None) => {
                for _ in 0..n {
                    self.read_binary_record()?;
                    out.push(self.point());
                    self.read += 1;
                }
            }
        }
        Ok(out.len() - start)
    }

    fn warnings(&self) -> Vec<String> {
        self.warnings.clone()
    }
}
