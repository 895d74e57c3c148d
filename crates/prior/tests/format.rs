//! The prior file: round trip, determinism, and damaged files refused with a reason.

mod common;

use prior::{PriorConfig, PriorFile, build_from_plan, read_prior, write_prior};

fn file() -> PriorFile {
    let plan = common::two_levels_with_stairs();
    let map = build_from_plan(&plan, &PriorConfig::default(), &mut |_| {}).unwrap();
    let mut f = PriorFile::for_plan(&plan, map);
    f.georef = Some(floorplan::GeoReference {
        lat: 48.084,
        lon: 11.279,
        height: 600.0,
        rotation_deg: 12.5,
    });
    f
}

#[test]
fn round_trip_keeps_everything_and_the_size_is_44_bytes_a_prism() {
    let f = file();
    let bytes = write_prior(&f);
    let header = 8 + 2 + 2 + 24 + 32 + 4 + 2 * 12 + 4 + f.name.len() + 8;
    assert_eq!(bytes.len(), header + 44 * f.map.counters.len() + 4);
    assert!(f.map.counters.len() > 100);
    let back = read_prior(&bytes).unwrap();
    assert_eq!(back, f);
    assert_eq!(write_prior(&back), bytes, "same prior, same bytes");
}

#[test]
fn damaged_files_are_refused_with_a_reason() {
    let bytes = write_prior(&file());
    let e = read_prior(b"PK\x03\x04 not a prior").unwrap_err().to_string();
    assert!(e.contains("not a Lantern prior file"), "{e}");
    let mut v2 = bytes.clone();
    v2[8] = 2;
    let e = read_prior(&v2).unwrap_err().to_string();
    assert!(e.contains("version 2 is not supported"), "{e}");
    let e = read_prior(&bytes[..bytes.len() - 100]).unwrap_err().to_string();
    assert!(e.contains("checksum mismatch"), "{e}");
    let mut flipped = bytes.clone();
    flipped[200] ^= 1;
    assert!(
        read_prior(&flipped)
            .unwrap_err()
            .to_string()
            .contains("checksum mismatch")
    );
    assert!(read_prior(&[]).is_err());
    assert!(read_prior(&bytes[..12]).is_err());
}
