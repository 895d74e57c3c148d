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
    let header = 8 + 2 + 2 + 24 + 32 + 4 + 2 * 20 + 4 + f.name.len() + 8;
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
    let mut v3 = bytes.clone();
    v3[8] = 3;
    let e = read_prior(&v3).unwrap_err().to_string();
    assert!(e.contains("version 3 is not supported"), "{e}");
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

/// The same file as version 1 wrote it: 12 bytes a level (number, elevation), no heights.
fn as_version_1(f: &PriorFile) -> Vec<u8> {
    let v2 = write_prior(f);
    let levels_at = 8 + 2 + 2 + 24 + 32 + 4;
    let mut out = v2[..levels_at].to_vec();
    out[8..10].copy_from_slice(&1u16.to_le_bytes());
    for l in &f.levels {
        out.extend_from_slice(&l.level.to_le_bytes());
        out.extend_from_slice(&l.elevation.to_le_bytes());
    }
    out.extend_from_slice(&v2[levels_at + 20 * f.levels.len()..v2.len() - 4]);
    let crc = crc32fast::hash(&out);
    out.extend_from_slice(&crc.to_le_bytes());
    out
}

#[test]
fn version_2_keeps_each_level_s_height_and_version_1_files_are_still_read() {
    let mut f = file();
    f.levels[0].height = 4.5;
    f.levels[1].elevation = 4.5;
    f.levels[1].height = 3.2;
    let back = read_prior(&write_prior(&f)).unwrap();
    assert_eq!(back.levels, f.levels);
    let levels = prior::levels_of(&back).unwrap();
    assert_eq!(levels.level_of(4.4), 1);
    assert_eq!(levels.level_of(2.2), 0);

    // Version 1 had no heights: each level reaches the next floor, the top one is as high as the
    // one below it.
    let old = read_prior(&as_version_1(&f)).unwrap();
    assert_eq!(old.map, f.map);
    let heights: Vec<(i32, f64, f64)> = old.levels.iter().map(|l| (l.level, l.elevation, l.height)).collect();
    assert_eq!(heights, vec![(0, 0.0, 4.5), (1, 4.5, 4.5)]);
    assert_eq!(prior::levels_of(&old).unwrap().level_of(4.4), 1);
    // A damaged version-1 file is refused like a version-2 one.
    let mut bytes = as_version_1(&f);
    bytes[80] ^= 1;
    assert!(
        read_prior(&bytes)
            .unwrap_err()
            .to_string()
            .contains("checksum mismatch")
    );
}
