//! The PLY header: encoding, elements and their properties (paulbourke.net/dataformats/ply).

use crate::error::{Error, Result};
use std::io::{BufRead, Read};
use std::path::Path;

/// Longest header line we accept; a real one is a few dozen bytes.
const MAX_LINE: u64 = 4096;
/// Most header lines we accept before calling the file corrupt.
const MAX_LINES: u64 = 10_000;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Encoding {
    Ascii,
    BinaryLe,
    BinaryBe,
}

/// A scalar type of a property.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn parse(name: &str) -> Option<Scalar> {
        Some(match name {
            "char" | "int8" => Scalar::I8,
            "uchar" | "uint8" => Scalar::U8,
            "short" | "int16" => Scalar::I16,
            "ushort" | "uint16" => Scalar::U16,
            "int" | "int32" => Scalar::I32,
            "uint" | "uint32" => Scalar::U32,
            "float" | "float32" => Scalar::F32,
            "double" | "float64" => Scalar::F64,
            _ => return None,
        })
    }

    pub fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }

    /// Decodes one value from exactly `size()` bytes.
    pub fn decode(self, b: &[u8], enc: Encoding) -> f64 {
        macro_rules! num {
            ($t:ty, $n:expr) => {{
                let a: [u8; $n] = b[..$n].try_into().expect("slice of the scalar's size");
                (if enc == Encoding::BinaryBe {
                    <$t>::from_be_bytes(a)
                } else {
                    <$t>::from_le_bytes(a)
                }) as f64
            }};
        }
        match self {
            Scalar::I8 => b[0] as i8 as f64,
            Scalar::U8 => b[0] as f64,
            Scalar::I16 => num!(i16, 2),
            Scalar::U16 => num!(u16, 2),
            Scalar::I32 => num!(i32, 4),
            Scalar::U32 => num!(u32, 4),
            Scalar::F32 => num!(f32, 4),
            Scalar::F64 => num!(f64, 8),
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub enum Property {
    Scalar { name: String, ty: Scalar },
    List { name: String, count: Scalar, item: Scalar },
}

impl Property {
    pub fn name(&self) -> &str {
        match self {
            Property::Scalar { name, .. } | Property::List { name, .. } => name,
        }
    }
}

#[derive(Clone, Debug)]
pub struct Element {
    pub name: String,
    pub count: u64,
    pub props: Vec<Property>,
}

#[derive(Clone, Debug)]
pub struct PlyHeader {
    pub encoding: Encoding,
    pub elements: Vec<Element>,
    /// Lines in the header, `end_header` included (ascii data starts on the next line).
    pub lines: u64,
}

/// Reads the header up to and including `end_header`.
pub fn read_header(path: &Path, r: &mut impl BufRead) -> Result<PlyHeader> {
    let mut encoding = None;
    let mut elements: Vec<Element> = Vec::new();
    let mut buf = Vec::new();
    for n in 1..=MAX_LINES {
        buf.clear();
        let got = Read::take(&mut *r, MAX_LINE)
            .read_until(b'\n', &mut buf)
            .map_err(|e| Error::io(path, e))?;
        if got == 0 {
            return Err(Error::header(path, format!("ends at line {n} before end_header")));
        }
        let line = std::str::from_utf8(&buf).map_err(|_| Error::header(path, format!("line {n} is not text")))?;
        let words: Vec<&str> = line.split_ascii_whitespace().collect();
        let bad = |what: &str| Error::header(path, format!("line {n}: {what}: {:?}", line.trim_end()));
        if n == 1 {
            if words != ["ply"] {
                return Err(bad("not a PLY file (first line must be \"ply\")"));
            }
            continue;
        }
        match words.as_slice() {
            ["format", enc, _version] => {
                encoding = Some(match *enc {
                    "ascii" => Encoding::Ascii,
                    "binary_little_endian" => Encoding::BinaryLe,
                    "binary_big_endian" => Encoding::BinaryBe,
                    _ => return Err(bad("unknown format")),
                })
            }
            ["comment", ..] | ["obj_info", ..] | [] => {}
            ["element", name, count] => {
                let count = count
                    .parse::<u64>()
                    .map_err(|_| bad("element count is not a whole number"))?;
                elements.push(Element {
                    name: name.to_string(),
                    count,
                    props: Vec::new(),
                });
            }
            ["property", "list", count, item, name] => {
                let el = elements.last_mut().ok_or_else(|| bad("property before any element"))?;
                let (Some(count), Some(item)) = (Scalar::parse(count), Scalar::parse(item)) else {
                    return Err(bad("unknown list types"));
                };
                el.props.push(Property::List {
                    name: name.to_string(),
                    count,
                    item,
                });
            }
            ["property", ty, name] => {
                let el = elements.last_mut().ok_or_else(|| bad("property before any element"))?;
                let ty = Scalar::parse(ty).ok_or_else(|| bad("unknown property type"))?;
                el.props.push(Property::Scalar {
                    name: name.to_string(),
                    ty,
                });
            }
            ["end_header"] => {
                let encoding = encoding.ok_or_else(|| Error::header(path, "no format line"))?;
                return Ok(PlyHeader {
                    encoding,
                    elements,
                    lines: n,
                });
            }
            _ => return Err(bad("unexpected header line")),
        }
    }
    Err(Error::header(
        path,
        format!("no end_header in the first {MAX_LINES} lines"),
    ))
}
