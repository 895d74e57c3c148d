//! The prior map file: versioned, little-endian, checksummed (docs/formats.md, "Prior map file").
//!
//! ```text
//! magic "LNTPRIOR" | version u16 | flags u16 (bit 0 grid, bit 1 geo-reference)
//! grid: radius, layer_height, z_origin f64 | georef: lat, lon, height, rotation_deg f64
//! levels u32, then per level: number i32, elevation f64, height f64 | name: length u32, UTF-8
//! prisms u64, then per prism (sorted by layer, r, q): q, r, layer i32, 8 counters f32
//! CRC-32 (IEEE) u32 of everything before it
//! ```
//!
//! Version 1 had no level heights (12 bytes a level); it is still read, each height taken from the
//! levels around it ([`heights_from_elevations`]).

use floorplan::GeoReference;
use footslam::{HexGrid, Level, PriorMap, PrismId};

use crate::PriorError;

pub const MAGIC: &[u8; 8] = b"LNTPRIOR";
pub const VERSION: u16 = 2;
/// The first version, without level heights: still read.
pub const VERSION_WITHOUT_HEIGHTS: u16 = 1;
const PRISM_BYTES: usize = 12 + 32;
/// The height a version-1 file's only level is read with, metres.
pub const DEFAULT_LEVEL_HEIGHT: f64 = 3.0;

/// A prior with what the server and the pictures need around it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PriorFile {
    /// Building name.
    pub name: String,
    pub georef: Option<GeoReference>,
    /// Each level of the plan: number, floor elevation and height (metres), in plan order.
    pub levels: Vec<Level>,
    pub map: PriorMap,
}

impl PriorFile {
    /// A prior file for a map built from `plan`.
    pub fn for_plan(plan: &floorplan::FloorPlan, map: PriorMap) -> PriorFile {
        PriorFile {
            name: plan.name.clone(),
            georef: plan.georef.clone(),
            levels: plan
                .levels
                .iter()
                .map(|l| Level {
                    level: l.level,
                    elevation: l.elevation,
                    height: l.height,
                })
                .collect(),
            map,
        }
    }
}

/// Encode a prior file.
pub fn write_prior(file: &PriorFile) -> Vec<u8> {
    let mut out = Vec::with_capacity(128 + file.map.counters.len() * PRISM_BYTES);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&VERSION.to_le_bytes());
    let flags = u16::from(file.map.grid.is_some()) | (u16::from(file.georef.is_some()) << 1);
    out.extend_from_slice(&flags.to_le_bytes());
    let g = file.map.grid.unwrap_or(HexGrid::new(0.0, 0.0, 0.0));
    for v in [g.radius, g.layer_height, g.z_origin] {
        out.extend_from_slice(&v.to_le_bytes());
    }
    let geo = file.georef.clone().unwrap_or(GeoReference {
        lat: 0.0,
        lon: 0.0,
        height: 0.0,
        rotation_deg: 0.0,
    });
    for v in [geo.lat, geo.lon, geo.height, geo.rotation_deg] {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out.extend_from_slice(&(file.levels.len() as u32).to_le_bytes());
    for l in &file.levels {
        out.extend_from_slice(&l.level.to_le_bytes());
        out.extend_from_slice(&l.elevation.to_le_bytes());
        out.extend_from_slice(&l.height.to_le_bytes());
    }
    out.extend_from_slice(&(file.name.len() as u32).to_le_bytes());
    out.extend_from_slice(file.name.as_bytes());
    // Sorted prisms: the same prior always gives the same bytes.
    let mut prisms: Vec<(&PrismId, &[f32; 8])> = file.map.counters.iter().collect();
    prisms.sort_by_key(|(id, _)| (id.layer, id.r, id.q));
    out.extend_from_slice(&(prisms.len() as u64).to_le_bytes());
    for (id, c) in prisms {
        for v in [id.q, id.r, id.layer] {
            out.extend_from_slice(&v.to_le_bytes());
        }
        for v in c {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
    let crc = crc32fast::hash(&out);
    out.extend_from_slice(&crc.to_le_bytes());
    out
}

/// Decode a prior file, naming what is wrong and at which byte.
pub fn read_prior(bytes: &[u8]) -> Result<PriorFile, PriorError> {
    let bad = |m: String| PriorError::Format(m);
    if bytes.len() < MAGIC.len() || &bytes[..MAGIC.len()] != MAGIC {
        return Err(bad("not a Lantern prior file (magic \"LNTPRIOR\" missing)".into()));
    }
    let mut r = Reader { bytes, at: MAGIC.len() };
    let version = u16::from_le_bytes(r.take()?);
    if version != VERSION && version != VERSION_WITHOUT_HEIGHTS {
        return Err(bad(format!(
            "version {version} is not supported (this build reads versions {VERSION_WITHOUT_HEIGHTS} and {VERSION})"
        )));
    }
    if bytes.len() < 4 {
        return Err(bad("truncated".into()));
    }
    let (body, tail) = bytes.split_at(bytes.len() - 4);
    let stored = u32::from_le_bytes([tail[0], tail[1], tail[2], tail[3]]);
    if crc32fast::hash(body) != stored {
        return Err(bad(format!(
            "checksum mismatch over {} bytes: the file is damaged or truncated",
            body.len()
        )));
    }
    let mut r = Reader { bytes: body, at: r.at };
    let flags = u16::from_le_bytes(r.take()?);
    let [radius, layer_height, z_origin] = [r.f64()?, r.f64()?, r.f64()?];
    let [lat, lon, height, rotation_deg] = [r.f64()?, r.f64()?, r.f64()?, r.f64()?];
    let grid = (flags & 1 != 0).then_some(HexGrid::new(radius, layer_height, z_origin));
    if let Some(g) = grid
        && !(g.radius > 0.0 && g.layer_height > 0.0)
    {
        return Err(bad(format!(
            "grid radius {} m and layer height {} m must be positive",
            g.radius, g.layer_height
        )));
    }
    let georef = (flags & 2 != 0).then_some(GeoReference {
        lat,
        lon,
        height,
        rotation_deg,
    });
    let n_levels = u32::from_le_bytes(r.take()?) as usize;
    let with_heights = version != VERSION_WITHOUT_HEIGHTS;
    let level_bytes = if with_heights { 20 } else { 12 };
    r.need(n_levels.saturating_mul(level_bytes), "level table")?;
    let mut levels = (0..n_levels)
        .map(|_| {
            Ok(Level {
                level: i32::from_le_bytes(r.take()?),
                elevation: r.f64()?,
                height: if with_heights { r.f64()? } else { f64::NAN },
            })
        })
        .collect::<Result<Vec<_>, PriorError>>()?;
    if !with_heights {
        heights_from_elevations(&mut levels);
    }
    let name_len = u32::from_le_bytes(r.take()?) as usize;
    r.need(name_len, "building name")?;
    let name = String::from_utf8(r.bytes[r.at..r.at + name_len].to_vec())
        .map_err(|_| bad(format!("building name at byte {} is not UTF-8", r.at)))?;
    r.at += name_len;
    let n = u64::from_le_bytes(r.take()?) as usize;
    r.need(n.saturating_mul(PRISM_BYTES), "prism table")?;
    let mut map = PriorMap {
        grid,
        counters: Default::default(),
    };
    map.counters.reserve(n);
    for _ in 0..n {
        let id = PrismId {
            q: i32::from_le_bytes(r.take()?),
            r: i32::from_le_bytes(r.take()?),
            layer: i32::from_le_bytes(r.take()?),
        };
        let mut c = [0f32; 8];
        for v in &mut c {
            *v = f32::from_le_bytes(r.take()?);
        }
        if map.counters.insert(id, c).is_some() {
            return Err(bad(format!("prism ({}, {}, {}) appears twice", id.q, id.r, id.layer)));
        }
    }
    if r.at != body.len() {
        return Err(bad(format!(
            "{} unexpected bytes after the prism table",
            body.len() - r.at
        )));
    }
    Ok(PriorFile {
        name,
        georef,
        levels,
        map,
    })
}

/// Heights for levels known by their elevations only (version-1 files): each level reaches the
/// next level's floor, the top one is as high as the one below it, a single level
/// [`DEFAULT_LEVEL_HEIGHT`].
pub fn heights_from_elevations(levels: &mut [Level]) {
    let mut order: Vec<usize> = (0..levels.len()).collect();
    order.sort_by(|&a, &b| levels[a].elevation.total_cmp(&levels[b].elevation));
    for k in 0..order.len() {
        let here = levels[order[k]].elevation;
        let height = match (order.get(k + 1), k.checked_sub(1).map(|j| order[j])) {
            (Some(&above), _) => levels[above].elevation - here,
            (None, Some(below)) => here - levels[below].elevation,
            (None, None) => DEFAULT_LEVEL_HEIGHT,
        };
        levels[order[k]].height = height;
    }
}

struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl Reader<'_> {
    fn need(&self, n: usize, what: &str) -> Result<(), PriorError> {
        if self.bytes.len().saturating_sub(self.at) < n {
            return Err(PriorError::Format(format!(
                "truncated at byte {} reading the {what} ({n} bytes needed)",
                self.at
            )));
        }
        Ok(())
    }

    fn take<const N: usize>(&mut self) -> Result<[u8; N], PriorError> {
        self.need(N, "header")?;
        let mut a = [0u8; N];
        a.copy_from_slice(&self.bytes[self.at..self.at + N]);
        self.at += N;
        Ok(a)
    }

    fn f64(&mut self) -> Result<f64, PriorError> {
        Ok(f64::from_le_bytes(self.take()?))
    }
}
