//! Where a building's cloud sits in the building frame. Each cloud has its own rigid transform
//! (file coordinates, in metres with z up, into the cloud's frame) and may have its own
//! geo-reference; a cloud whose geo-reference differs from the building's is carried through
//! WGS84: its frame's east-north-up axes into WGS84's earth-centred frame and back out into the
//! building's, with `map_3d` (the geodesy crate the stereo crate uses for its WGS84 poses).
//!
//! Both steps are rigid, so the whole placement is one rotation and one translation, found by
//! sending the cloud frame's origin and axes through `map_3d` once; the points then cost one
//! matrix product each.

use floorplan::GeoReference;

/// `p -> r p + t`, with `r` a rotation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rigid {
    pub r: [[f64; 3]; 3],
    pub t: [f64; 3],
}

impl Rigid {
    pub const IDENTITY: Rigid = Rigid {
        r: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        t: [0.0; 3],
    };

    pub fn apply(&self, p: [f64; 3]) -> [f64; 3] {
        std::array::from_fn(|i| self.r[i][0] * p[0] + self.r[i][1] * p[1] + self.r[i][2] * p[2] + self.t[i])
    }

    /// `self` after `first`: `p -> self(first(p))`.
    pub fn after(&self, first: &Rigid) -> Rigid {
        let r = std::array::from_fn(|i| std::array::from_fn(|j| (0..3).map(|k| self.r[i][k] * first.r[k][j]).sum()));
        Rigid {
            r,
            t: self.apply(first.t),
        }
    }

    pub fn is_identity(&self) -> bool {
        *self == Rigid::IDENTITY
    }

    /// The three rows `[r_i0, r_i1, r_i2, t_i]`, as stored and listed.
    pub fn rows(&self) -> [[f64; 4]; 3] {
        std::array::from_fn(|i| [self.r[i][0], self.r[i][1], self.r[i][2], self.t[i]])
    }

    /// From three rows `[R | t]`; `R` must be a rotation (orthonormal within 1e-4, determinant
    /// +1): a scale or a mirror here would be a mistake in the numbers, not a placement.
    pub fn from_rows(rows: &[[f64; 4]; 3]) -> Result<Rigid, String> {
        if rows.iter().flatten().any(|v| !v.is_finite()) {
            return Err("every number must be finite".into());
        }
        let r: [[f64; 3]; 3] = std::array::from_fn(|i| [rows[i][0], rows[i][1], rows[i][2]]);
        for i in 0..3 {
            for j in 0..3 {
                let dot: f64 = (0..3).map(|k| r[i][k] * r[j][k]).sum();
                let want = if i == j { 1.0 } else { 0.0 };
                if (dot - want).abs() > 1e-4 {
                    return Err(format!(
                        "the 3x3 part is not a rotation: rows {} and {} have dot product {dot:.6}, expected {want}",
                        i + 1,
                        j + 1
                    ));
                }
            }
        }
        let det = r[0][0] * (r[1][1] * r[2][2] - r[1][2] * r[2][1]) - r[0][1] * (r[1][0] * r[2][2] - r[1][2] * r[2][0])
            + r[0][2] * (r[1][0] * r[2][1] - r[1][1] * r[2][0]);
        if det < 0.0 {
            return Err("the 3x3 part is a mirror (determinant -1), not a rotation".into());
        }
        Ok(Rigid {
            r,
            t: std::array::from_fn(|i| rows[i][3]),
        })
    }

    /// The query form: 12 numbers, comma-separated, the rows `[R | t]` one after the other.
    pub fn parse(text: &str) -> Result<Rigid, String> {
        let numbers = numbers(text)?;
        if numbers.len() != 12 {
            return Err(format!(
                "expected 12 numbers (3 rows of rotation and translation), got {}",
                numbers.len()
            ));
        }
        let rows = std::array::from_fn(|i| std::array::from_fn(|j| numbers[4 * i + j]));
        Rigid::from_rows(&rows)
    }
}

fn numbers(text: &str) -> Result<Vec<f64>, String> {
    text.split(',')
        .enumerate()
        .map(|(i, s)| {
            s.trim()
                .parse::<f64>()
                .map_err(|_| format!("number {} (`{}`) is not a number", i + 1, s.trim()))
        })
        .collect()
}

/// The query form of a geo-reference: `lat,lon,height,rotation_deg` (WGS84 degrees, ellipsoidal
/// metres, the frame's x axis from east counter-clockwise in degrees).
pub fn parse_georef(text: &str) -> Result<GeoReference, String> {
    let n = numbers(text)?;
    let [lat, lon, height, rotation_deg] = n[..] else {
        return Err(format!(
            "expected 4 numbers lat,lon,height,rotation_deg, got {}",
            n.len()
        ));
    };
    if !(-90.0..=90.0).contains(&lat) || !(-180.0..=180.0).contains(&lon) {
        return Err(format!("latitude {lat} or longitude {lon} out of range"));
    }
    if !height.is_finite() || !rotation_deg.is_finite() || height.abs() > 100_000.0 {
        return Err(format!("height {height} or rotation {rotation_deg} out of range"));
    }
    Ok(GeoReference {
        lat,
        lon,
        height,
        rotation_deg,
    })
}

/// Whether two geo-references put their frames in the same place (within a millimetre and a
/// micro-degree of rotation): then no trip through WGS84 is needed.
pub fn same_place(a: &GeoReference, b: &GeoReference) -> bool {
    let d = through_wgs84(a, b);
    d.t.iter().all(|v| v.abs() < 1e-3) && (d.r[0][0] - 1.0).abs() < 1e-12 && d.r[0][1].abs() < 1e-6
}

/// The rotation from east-north-up axes into a frame whose x axis is `rotation_deg` from east.
fn enu_to_frame(g: &GeoReference) -> [[f64; 3]; 3] {
    let (s, c) = g.rotation_deg.to_radians().sin_cos();
    [[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]]
}

/// A point of `g`'s frame in east-north-up axes at its origin: the transpose of the rotation.
fn frame_to_enu(p: [f64; 3], g: &GeoReference) -> [f64; 3] {
    let r = enu_to_frame(g);
    std::array::from_fn(|i| r[0][i] * p[0] + r[1][i] * p[1] + r[2][i] * p[2])
}

/// A point of `from`'s frame in `to`'s frame, through WGS84's earth-centred frame.
fn point_through_wgs84(p: [f64; 3], from: &GeoReference, to: &GeoReference) -> [f64; 3] {
    let [e, n, u] = frame_to_enu(p, from);
    let (lat, lon, h) = origin(from);
    let (x, y, z) = map_3d::enu2ecef(e, n, u, lat, lon, h, map_3d::Ellipsoid::WGS84);
    let (lat, lon, h) = origin(to);
    let (e, n, u) = map_3d::ecef2enu(x, y, z, lat, lon, h, map_3d::Ellipsoid::WGS84);
    enu_to_point([e, n, u], to)
}

/// A point in east-north-up axes at `g`'s origin, in `g`'s frame.
fn enu_to_point(enu: [f64; 3], g: &GeoReference) -> [f64; 3] {
    let r = enu_to_frame(g);
    std::array::from_fn(|i| r[i][0] * enu[0] + r[i][1] * enu[1] + r[i][2] * enu[2])
}

/// `g`'s origin as map_3d takes it: latitude and longitude in radians, height in metres.
fn origin(g: &GeoReference) -> (f64, f64, f64) {
    (g.lat.to_radians(), g.lon.to_radians(), g.height)
}

/// The rigid map from `from`'s frame to `to`'s: the images of the origin and of points 1 km
/// along each axis (the map is affine, so they give it exactly; the rotation is then made
/// orthonormal against rounding).
pub fn through_wgs84(from: &GeoReference, to: &GeoReference) -> Rigid {
    const L: f64 = 1000.0;
    let o = point_through_wgs84([0.0; 3], from, to);
    let axis = |k: usize| {
        let mut p = [0.0; 3];
        p[k] = L;
        let q = point_through_wgs84(p, from, to);
        [(q[0] - o[0]) / L, (q[1] - o[1]) / L, (q[2] - o[2]) / L]
    };
    // Columns of the rotation, Gram-Schmidt.
    let norm = |v: [f64; 3]| {
        let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        [v[0] / n, v[1] / n, v[2] / n]
    };
    let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let c0 = norm(axis(0));
    let a1 = axis(1);
    let d = dot(a1, c0);
    let c1 = norm([a1[0] - d * c0[0], a1[1] - d * c0[1], a1[2] - d * c0[2]]);
    let c2 = [
        c0[1] * c1[2] - c0[2] * c1[1],
        c0[2] * c1[0] - c0[0] * c1[2],
        c0[0] * c1[1] - c0[1] * c1[0],
    ];
    Rigid {
        r: std::array::from_fn(|i| [c0[i], c1[i], c2[i]]),
        t: o,
    }
}

/// A cloud's placement in the building frame: its own transform, then, if its geo-reference
/// differs from the building's, the trip through WGS84. A cloud with a geo-reference in a
/// building without one cannot be placed.
pub fn to_building(
    own: &Rigid,
    cloud: Option<&GeoReference>,
    building: Option<&GeoReference>,
) -> Result<Rigid, String> {
    match (cloud, building) {
        (None, _) => Ok(*own),
        (Some(c), Some(b)) if same_place(c, b) => Ok(*own),
        (Some(c), Some(b)) => Ok(through_wgs84(c, b).after(own)),
        (Some(_), None) => Err(
            "the cloud has a geo-reference but the building has none: give the cloud none (its transform then places \
             it in the building frame), or give the building one"
                .into(),
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn office() -> GeoReference {
        GeoReference {
            lat: 48.0801,
            lon: 11.2810,
            height: 590.0,
            rotation_deg: 12.0,
        }
    }

    /// A frame 180 m east and 140 m north of the office's, 3 m higher, turned by 37 degrees.
    fn survey() -> GeoReference {
        GeoReference {
            lat: 48.0801 + 140.0 / 111_200.0,
            lon: 11.2810 + 180.0 / 74_400.0,
            height: 593.0,
            rotation_deg: -25.0,
        }
    }

    /// The building-frame point in another frame, point by point through latitude and longitude
    /// (map_3d's geodetic conversions: a path independent of the rigid fit under test).
    fn via_geodetic(p: [f64; 3], from: &GeoReference, to: &GeoReference) -> [f64; 3] {
        let [e, n, u] = frame_to_enu(p, from);
        let (lat0, lon0, h0) = origin(from);
        let (lat, lon, h) = map_3d::enu2geodetic(e, n, u, lat0, lon0, h0, map_3d::Ellipsoid::WGS84);
        let (lat0, lon0, h0) = origin(to);
        let (e, n, u) = map_3d::geodetic2enu(lat, lon, h, lat0, lon0, h0, map_3d::Ellipsoid::WGS84);
        enu_to_point([e, n, u], to)
    }

    #[test]
    fn a_frame_elsewhere_maps_back_within_a_millimetre() {
        let (b, s) = (office(), survey());
        let place = to_building(&Rigid::IDENTITY, Some(&s), Some(&b)).unwrap();
        // The survey's frame is 228 m away: the map moves points by about that.
        assert!((place.t[0].hypot(place.t[1]) - 228.0).abs() < 5.0, "{:?}", place.t);
        for p in [
            [0.0, 0.0, 0.0],
            [40.0, -12.0, 3.0],
            [-60.0, 80.0, 25.0],
            [5.0, 5.0, -4.0],
        ] {
            let in_survey = via_geodetic(p, &b, &s);
            let back = place.apply(in_survey);
            let err = (0..3).map(|i| (back[i] - p[i]).powi(2)).sum::<f64>().sqrt();
            assert!(err < 1e-3, "{p:?} -> {in_survey:?} -> {back:?}: {err} m");
        }
    }

    #[test]
    fn the_same_geo_reference_needs_no_trip() {
        let own = Rigid::parse("0,-1,0,2, 1,0,0,3, 0,0,1,0.5").unwrap();
        assert_eq!(to_building(&own, Some(&office()), Some(&office())).unwrap(), own);
        assert_eq!(to_building(&own, None, Some(&office())).unwrap(), own);
        assert!(to_building(&own, Some(&office()), None).is_err());
        assert_eq!(own.apply([1.0, 0.0, 0.0]), [2.0, 4.0, 0.5]);
    }

    #[test]
    fn a_transform_that_is_not_a_rotation_is_refused_naming_why() {
        assert!(
            Rigid::parse("2,0,0,0, 0,1,0,0, 0,0,1,0")
                .unwrap_err()
                .contains("not a rotation")
        );
        assert!(
            Rigid::parse("-1,0,0,0, 0,1,0,0, 0,0,1,0")
                .unwrap_err()
                .contains("mirror")
        );
        assert!(Rigid::parse("1,0,0").unwrap_err().contains("12 numbers"));
        assert!(
            Rigid::parse("1,0,0,0, 0,1,x,0, 0,0,1,0")
                .unwrap_err()
                .contains("number 7")
        );
        assert!(parse_georef("48.1,11.2,590").unwrap_err().contains("4 numbers"));
        assert!(parse_georef("98,11.2,590,0").is_err());
        assert_eq!(parse_georef("48.1, 11.2, 590, 15").unwrap().rotation_deg, 15.0);
    }

    #[test]
    fn composing_applies_the_first_then_the_second() {
        let a = Rigid::parse("0,-1,0,1, 1,0,0,0, 0,0,1,0").unwrap();
        let b = Rigid::parse("1,0,0,10, 0,1,0,20, 0,0,1,30").unwrap();
        let p = [1.0, 2.0, 3.0];
        assert_eq!(b.after(&a).apply(p), b.apply(a.apply(p)));
    }
}
