//! Building frame -> WGS-84, and Cursor on Target position reports for TAK clients
//! (`shared/reference/cot-position-report.md`; `docs/formats.md`, "Server API").

use floorplan::GeoReference;

use crate::position::Fix;

/// WGS-84 ellipsoid.
const A: f64 = 6_378_137.0;
const E2: f64 = 6.694_379_990_14e-3;
/// Radius of the 95 % circle of a circular 2-D Gaussian, in sigmas: sqrt(-2 ln 0.05).
const R95_PER_SIGMA: f64 = 2.447_746_830_680_816;

/// Latitude, longitude (degrees) and ellipsoidal height (metres) of a building-frame point,
/// on the local tangent plane at the frame origin (metres-accurate over a building).
pub fn to_wgs84(g: &GeoReference, x: f64, y: f64, z: f64) -> (f64, f64, f64) {
    let rot = g.rotation_deg.to_radians();
    let east = x * rot.cos() - y * rot.sin();
    let north = x * rot.sin() + y * rot.cos();
    let phi = g.lat.to_radians();
    let w = 1.0 - E2 * phi.sin().powi(2);
    let meridian = A * (1.0 - E2) / w.powf(1.5);
    let normal = A / w.sqrt();
    let lat = g.lat + (north / meridian).to_degrees();
    let lon = g.lon + (east / (normal * phi.cos())).to_degrees();
    (lat, lon, g.height + z)
}

/// Course over ground, degrees clockwise from true north, of a building-frame heading
/// (radians counter-clockwise from the building x axis).
pub fn course_deg(g: &GeoReference, heading: f64) -> f64 {
    (90.0 - (heading.to_degrees() + g.rotation_deg)).rem_euclid(360.0)
}

/// One responder's position as a CoT event.
pub struct Report<'a> {
    pub incident: i64,
    pub responder: &'a str,
    pub callsign: &'a str,
    pub team: &'a str,
    /// The position (its `t` and `converged` are not reported).
    pub fix: &'a Fix,
    /// Unix ms of the fix.
    pub at: i64,
    /// The floor elevation of the fix's level in the building (its own levels), metres; without a
    /// building the fix's own height is reported.
    pub floor: Option<f64>,
}

pub(crate) fn iso(ms: i64) -> String {
    chrono::DateTime::from_timestamp_millis(ms)
        .unwrap_or_default()
        .to_rfc3339_opts(chrono::SecondsFormat::Millis, true)
}

pub(crate) fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
        .replace('\'', "&apos;")
}

/// The `<event>` element (no XML declaration), valid for `stale_s` seconds.
pub fn event(g: &GeoReference, r: &Report, stale_s: f64) -> String {
    let f = r.fix;
    // A responder stands on the floor of their level: hae is that floor's, from the building.
    let (lat, lon, hae) = to_wgs84(g, f.x, f.y, r.floor.unwrap_or(f.z));
    let ce = f.radius95 / R95_PER_SIGMA;
    let time = iso(r.at);
    let stale = iso(r.at + (stale_s * 1000.0) as i64);
    let uid = escape(&format!("lantern-incident{}-{}", r.incident, r.responder));
    let group = if r.team.is_empty() { "Cyan" } else { r.team };
    format!(
        concat!(
            r#"<event version="2.0" uid="{uid}" type="a-f-G-U-C" how="m-f" time="{time}" start="{time}" stale="{stale}">"#,
            r#"<point lat="{lat:.7}" lon="{lon:.7}" hae="{hae:.2}" ce="{ce:.2}" le="9999999.0"/>"#,
            r#"<detail><contact callsign="{callsign}"/><__group name="{group}" role="Team Member"/>"#,
            r#"<track course="{course:.1}" speed="0.0"/>"#,
            r#"<lantern incident="{incident}" responder="{responder}" level="{level}" x="{x:.2}" y="{y:.2}" z="{z:.2}" radius95="{r95:.2}"/>"#,
            r#"</detail></event>"#
        ),
        uid = uid,
        time = time,
        stale = stale,
        lat = lat,
        lon = lon,
        hae = hae,
        ce = ce,
        callsign = escape(r.callsign),
        group = escape(group),
        course = course_deg(g, f.heading),
        incident = r.incident,
        responder = escape(r.responder),
        level = f.level,
        x = f.x,
        y = f.y,
        z = f.z,
        r95 = f.radius95,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn origin() -> GeoReference {
        GeoReference {
            lat: 48.0833,
            lon: 11.2789,
            height: 600.0,
            rotation_deg: 0.0,
        }
    }

    #[test]
    fn a_hundred_metres_north_is_about_0_0009_degrees() {
        let (lat, lon, hae) = to_wgs84(&origin(), 0.0, 100.0, 3.0);
        // One degree of latitude is 111.2 km at 48 degrees north.
        assert!((lat - 48.0833 - 100.0 / 111_200.0).abs() < 2e-6, "lat {lat}");
        assert!((lon - 11.2789).abs() < 1e-12);
        assert!((hae - 603.0).abs() < 1e-9);
    }

    #[test]
    fn rotation_turns_building_x_to_north() {
        let g = GeoReference {
            rotation_deg: 90.0,
            ..origin()
        };
        let (lat, lon, _) = to_wgs84(&g, 100.0, 0.0, 0.0);
        assert!(lat > 48.0833 + 0.0008 && (lon - 11.2789).abs() < 1e-9);
        assert!((course_deg(&g, 0.0) - 0.0).abs() < 1e-9);
        assert!((course_deg(&origin(), 0.0) - 90.0).abs() < 1e-9);
    }

    #[test]
    fn event_escapes_and_carries_the_error_circle() {
        let r = Report {
            incident: 7,
            responder: "r3",
            callsign: "Engine 7 / <Miller>",
            team: "",
            fix: &Fix {
                t: 0.0,
                x: 0.0,
                y: 0.0,
                z: 0.0,
                level: 0,
                heading: 0.0,
                radius95: 2.447746830680816,
                converged: true,
            },
            at: 1_797_156_000_000,
            floor: None,
        };
        let xml = event(&origin(), &r, 30.0);
        assert!(xml.contains(r#"uid="lantern-incident7-r3""#), "{xml}");
        assert!(xml.contains(r#"callsign="Engine 7 / &lt;Miller&gt;""#), "{xml}");
        assert!(xml.contains(r#"ce="1.00""#), "{xml}");
        assert!(xml.contains(r#"time="2026-12-13T10:00:00.000Z""#), "{xml}");
        assert!(xml.contains(r#"stale="2026-12-13T10:00:30.000Z""#), "{xml}");
    }
}
