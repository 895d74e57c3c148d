//! Every reader on files it writes itself, the real room scan, and bad input of every kind.

use pointcloud::{
    Error, ExtentWarning, Format, Point, PointSource, ReadOptions, UpAxis, check_extents, open, scan_bounds,
};
use std::io::Write;
use std::path::{Path, PathBuf};

fn real_scan() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/pointclouds/dardavesis_430_db.ply")
}

fn read_all(path: &Path, opts: &ReadOptions) -> pointcloud::Result<(Vec<Point>, Vec<String>)> {
    let mut cloud = open(path, opts)?;
    let mut all = Vec::new();
    let mut chunk = Vec::new();
    while cloud.next_chunk(&mut chunk)? {
        all.extend_from_slice(&chunk);
    }
    Ok((all, cloud.warnings()))
}

fn write(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

/// Three points of a 10 m x 6 m x 3 m box, with colour.
fn sample() -> Vec<Point> {
    vec![
        Point {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            rgb: Some([255, 0, 10]),
        },
        Point {
            x: 10.0,
            y: 6.0,
            z: 3.0,
            rgb: Some([1, 2, 3]),
        },
        Point {
            x: 5.5,
            y: -1.25,
            z: 1.5,
            rgb: Some([100, 200, 50]),
        },
    ]
}

#[test]
fn real_room_scan_reads_whole_with_colour_and_room_extents() {
    let opts = ReadOptions {
        chunk_size: 10_000,
        ..ReadOptions::default()
    };
    let (pts, warnings) = read_all(&real_scan(), &opts).unwrap();
    assert_eq!(pts.len(), 52_586);
    assert!(warnings.is_empty(), "{warnings:?}");
    assert_eq!(pts[0].rgb, Some([164, 157, 132]));
    assert!((pts[0].x + 0.6164508).abs() < 1e-6 && (pts[0].z - 3.204616).abs() < 1e-6);
    let mut cloud = open(real_scan(), &opts).unwrap();
    assert_eq!(cloud.header().point_count, Some(52_586));
    assert!(cloud.header().has_color);
    let (b, n) = scan_bounds(&mut cloud).unwrap();
    assert_eq!(n, 52_586);
    let [sx, sy, sz] = b.size();
    assert!(
        (sx - 10.49).abs() < 0.01 && (sy - 13.37).abs() < 0.01 && (sz - 3.24).abs() < 0.01,
        "{sx} {sy} {sz}"
    );
    assert!(check_extents(&b).is_empty(), "z is up in this scan");
}

fn ply_binary(little: bool, with_face_first: bool) -> Vec<u8> {
    let enc = if little {
        "binary_little_endian"
    } else {
        "binary_big_endian"
    };
    let mut h = format!("ply\nformat {enc} 1.0\ncomment test\n");
    if with_face_first {
        h += "element face 1\nproperty list uchar int vertex_indices\n";
    }
    h += "element vertex 3\nproperty double x\nproperty double y\nproperty float z\nproperty float nx\nproperty uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n";
    let mut b = h.into_bytes();
    if with_face_first {
        b.push(3);
        for i in 0..3i32 {
            b.extend(if little { i.to_le_bytes() } else { i.to_be_bytes() });
        }
    }
    for p in sample() {
        let d = |v: f64| if little { v.to_le_bytes() } else { v.to_be_bytes() };
        let f = |v: f32| if little { v.to_le_bytes() } else { v.to_be_bytes() };
        b.extend(d(p.x));
        b.extend(d(p.y));
        b.extend(f(p.z as f32));
        b.extend(f(0.5));
        b.extend(p.rgb.unwrap());
    }
    b
}

#[test]
fn binary_ply_both_endians_with_an_element_before_the_vertices() {
    let dir = tempfile::tempdir().unwrap();
    for (little, face) in [(true, false), (false, false), (true, true), (false, true)] {
        let path = write(dir.path(), "b.ply", &ply_binary(little, face));
        let (pts, w) = read_all(&path, &ReadOptions::default()).unwrap();
        assert_eq!(pts, sample(), "little {little} face {face}");
        assert!(w.is_empty());
    }
}

#[test]
fn binary_ply_truncated_names_file_and_counts() {
    let dir = tempfile::tempdir().unwrap();
    let mut b = ply_binary(true, false);
    b.truncate(b.len() - 10);
    let path = write(dir.path(), "cut.ply", &b);
    let err = read_all(&path, &ReadOptions::default()).unwrap_err();
    assert!(
        matches!(
            err,
            Error::Truncated {
                declared: 3,
                read: 2,
                ..
            }
        ),
        "{err}"
    );
    assert!(err.to_string().contains("cut.ply"));
}

#[test]
fn ascii_ply_header_that_lies_about_the_vertex_count() {
    let dir = tempfile::tempdir().unwrap();
    let body = "1 2 3\n4 5 6\n7 8 9\n";
    let head = |n: u32| {
        format!(
            "ply\nformat ascii 1.0\nelement vertex {n}\nproperty float x\nproperty float y\nproperty float z\nend_header\n"
        )
    };
    // Declares more than it holds: an error naming the counts.
    let path = write(dir.path(), "more.ply", (head(5) + body).as_bytes());
    let err = read_all(&path, &ReadOptions::default()).unwrap_err();
    assert!(
        matches!(
            err,
            Error::Truncated {
                declared: 5,
                read: 3,
                ..
            }
        ),
        "{err}"
    );
    assert!(err.to_string().contains("more.ply") && err.to_string().contains("declares 5"));
    // Declares fewer: the declared ones are read, with a warning that data goes on.
    let path = write(dir.path(), "fewer.ply", (head(2) + body).as_bytes());
    let (pts, w) = read_all(&path, &ReadOptions::default()).unwrap();
    assert_eq!(pts.len(), 2);
    assert_eq!(w.len(), 1);
    assert!(
        w[0].contains("fewer.ply") && w[0].contains("vertex count may be wrong"),
        "{w:?}"
    );
}

#[test]
fn corrupt_ply_errors_name_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let head =
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
    let path = write(
        dir.path(),
        "bad.ply",
        format!("{head}1 2 3\n4 five 6\n7 8 9\n").as_bytes(),
    );
    let err = read_all(&path, &ReadOptions::default()).unwrap_err().to_string();
    assert!(
        err.contains("bad.ply") && err.contains("line 9") && err.contains("\"five\""),
        "{err}"
    );
    let path = write(dir.path(), "short.ply", format!("{head}1 2 3\n4 5\n").as_bytes());
    let err = read_all(&path, &ReadOptions::default()).unwrap_err().to_string();
    assert!(err.contains("line 9") && err.contains("property z"), "{err}");
    for (name, text, expect) in [
        ("notply.ply", "plx\n", "not a PLY"),
        (
            "nofmt.ply",
            "ply\nelement vertex 1\nproperty float x\nend_header\n",
            "no format",
        ),
        (
            "noz.ply",
            "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nend_header\n1 2\n",
            "no scalar z",
        ),
        (
            "count.ply",
            "ply\nformat ascii 1.0\nelement vertex -4\nend_header\n",
            "not a whole number",
        ),
        (
            "open.ply",
            "ply\nformat ascii 1.0\nelement vertex 1\n",
            "before end_header",
        ),
        (
            "type.ply",
            "ply\nformat ascii 1.0\nelement vertex 1\nproperty float128 x\nend_header\n",
            "unknown property type",
        ),
    ] {
        let path = write(dir.path(), name, text.as_bytes());
        let err = read_all(&path, &ReadOptions::default()).unwrap_err().to_string();
        assert!(err.contains(name) && err.contains(expect), "{name}: {err}");
    }
    let err = read_all(&dir.path().join("missing.ply"), &ReadOptions::default())
        .unwrap_err()
        .to_string();
    assert!(err.contains("missing.ply"));
    let err = read_all(&write(dir.path(), "x.obj", b""), &ReadOptions::default())
        .unwrap_err()
        .to_string();
    assert!(err.contains("x.obj") && err.contains("unknown point-cloud format"));
}

#[test]
fn nan_coordinates_are_skipped_and_counted() {
    let dir = tempfile::tempdir().unwrap();
    let text = "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\nend_header\n1 2 3\nnan 5 6\n7 inf 9\n1 1 1\n";
    let path = write(dir.path(), "nan.ply", text.as_bytes());
    let (pts, w) = read_all(&path, &ReadOptions::default()).unwrap();
    assert_eq!(pts.len(), 2);
    assert!(
        w.iter()
            .any(|w| w.contains("nan.ply") && w.contains("skipped 2 points")),
        "{w:?}"
    );
}

#[test]
fn millimetres_and_wrong_up_axis_are_warned_and_fixed_by_options() {
    let dir = tempfile::tempdir().unwrap();
    // A 12 m x 8 m x 3 m room written in millimetres with y up.
    let text = "x,y,z\n0,0,0\n12000,3000,8000\n6000,1500,4000\n";
    let path = write(dir.path(), "mm.xyz", text.as_bytes());
    let mut cloud = open(&path, &ReadOptions::default()).unwrap();
    let (b, _) = scan_bounds(&mut cloud).unwrap();
    let w = check_extents(&b);
    assert!(matches!(w[0], ExtentWarning::LooksLikeMillimetres { .. }), "{w:?}");
    assert!(w[0].to_string().contains("millimetres"));
    let opts = ReadOptions {
        scale: ReadOptions::scale_of_unit("mm").unwrap(),
        up: UpAxis::Y,
        ..ReadOptions::default()
    };
    let (pts, _) = read_all(&path, &opts).unwrap();
    assert_eq!((pts[1].x, pts[1].y, pts[1].z), (12.0, -8.0, 3.0));
    // A tall narrow cloud: the up axis looks wrong.
    let path = write(dir.path(), "tall.xyz", b"0 0 0\n3 2 12\n");
    let mut cloud = open(&path, &ReadOptions::default()).unwrap();
    let (b, _) = scan_bounds(&mut cloud).unwrap();
    assert!(matches!(
        check_extents(&b)[..],
        [ExtentWarning::UpAxisLooksWrong { .. }]
    ));
}

#[test]
fn xyz_columns_comments_and_colour() {
    let dir = tempfile::tempdir().unwrap();
    let text = "X Y Z R G B\n# comment\n1.5 2 3 10 20 30\n\n4;5;6;7;8;9\n";
    let path = write(dir.path(), "c.xyz", text.as_bytes());
    let (pts, _) = read_all(&path, &ReadOptions::default()).unwrap();
    assert_eq!(
        pts,
        vec![
            Point {
                x: 1.5,
                y: 2.0,
                z: 3.0,
                rgb: Some([10, 20, 30])
            },
            Point {
                x: 4.0,
                y: 5.0,
                z: 6.0,
                rgb: Some([7, 8, 9])
            }
        ]
    );
    let path = write(dir.path(), "pts.pts", b"2\n1 2 3 -40 1 2 3\n4 5 6 -40 4 5 6\n");
    let (pts, _) = read_all(&path, &ReadOptions::default()).unwrap();
    assert_eq!(pts[1].rgb, Some([4, 5, 6]));
    let path = write(dir.path(), "bad.xyz", b"1 2 3\n1 2\n");
    let err = read_all(&path, &ReadOptions::default()).unwrap_err().to_string();
    assert!(
        err.contains("bad.xyz") && err.contains("line 2") && err.contains("2 values"),
        "{err}"
    );
}

fn write_las(path: &Path) {
    let mut builder = las::Builder::from((1, 2));
    builder.point_format = las::point::Format::new(2).unwrap();
    let mut w = las::Writer::from_path(path, builder.into_header().unwrap()).unwrap();
    for p in sample() {
        let [r, g, b] = p.rgb.unwrap().map(|v| v as u16 * 256);
        w.write_point(las::Point {
            x: p.x,
            y: p.y,
            z: p.z,
            color: Some(las::Color::new(r, g, b)),
            ..Default::default()
        })
        .unwrap();
    }
    w.close().unwrap();
}

#[test]
fn las_and_laz_round_trip_and_truncation() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["a.las", "a.laz"] {
        let path = dir.path().join(name);
        write_las(&path);
        let (pts, _) = read_all(
            &path,
            &ReadOptions {
                chunk_size: 2,
                ..ReadOptions::default()
            },
        )
        .unwrap();
        assert_eq!(pts.len(), 3, "{name}");
        for (a, b) in pts.iter().zip(sample()) {
            assert!((a.x - b.x).abs() < 0.002 && (a.y - b.y).abs() < 0.002 && (a.z - b.z).abs() < 0.002);
            assert_eq!(a.rgb, b.rgb, "{name}");
        }
        let cloud = open(&path, &ReadOptions::default()).unwrap();
        assert_eq!(cloud.header().point_count, Some(3));
        assert_eq!(cloud.header().bounds.unwrap().size()[0], 10.0);
        // Cut into the point records: an error naming the file, never a panic.
        let bytes = std::fs::read(&path).unwrap();
        let cut = write(dir.path(), &format!("cut-{name}"), &bytes[..bytes.len() - 8]);
        let err = read_all(&cut, &ReadOptions::default()).unwrap_err().to_string();
        assert!(err.contains("cut-"), "{err}");
        let junk = write(dir.path(), &format!("junk-{name}"), b"LASF not really");
        assert!(
            read_all(&junk, &ReadOptions::default())
                .unwrap_err()
                .to_string()
                .contains("junk-")
        );
    }
}

#[test]
fn e57_round_trip_and_corrupt_file() {
    use e57::{Record, RecordValue};
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("a.e57");
    {
        let mut w = e57::E57Writer::from_file(&path, "file-guid").unwrap();
        let proto = vec![
            Record::CARTESIAN_X_F64,
            Record::CARTESIAN_Y_F64,
            Record::CARTESIAN_Z_F64,
            Record::COLOR_RED_U8,
            Record::COLOR_GREEN_U8,
            Record::COLOR_BLUE_U8,
        ];
        let mut pc = w.add_pointcloud("scan-guid", proto).unwrap();
        for p in sample() {
            let [r, g, b] = p.rgb.unwrap().map(|v| RecordValue::Integer(v as i64));
            pc.add_point(vec![
                RecordValue::Double(p.x),
                RecordValue::Double(p.y),
                RecordValue::Double(p.z),
                r,
                g,
                b,
            ])
            .unwrap();
        }
        pc.finalize().unwrap();
        w.finalize().unwrap();
    }
    let (pts, _) = read_all(
        &path,
        &ReadOptions {
            format: Some(Format::E57),
            ..ReadOptions::default()
        },
    )
    .unwrap();
    assert_eq!(pts, sample());
    let bytes = std::fs::read(&path).unwrap();
    let cut = write(dir.path(), "cut.e57", &bytes[..bytes.len() / 2]);
    assert!(
        read_all(&cut, &ReadOptions::default())
            .unwrap_err()
            .to_string()
            .contains("cut.e57")
    );
}

#[test]
fn chunks_never_exceed_the_chunk_size() {
    let dir = tempfile::tempdir().unwrap();
    let mut f = std::fs::File::create(dir.path().join("many.xyz")).unwrap();
    for i in 0..2500 {
        writeln!(f, "{i} 0 0").unwrap();
    }
    drop(f);
    let mut cloud = open(
        dir.path().join("many.xyz"),
        &ReadOptions {
            chunk_size: 1000,
            ..ReadOptions::default()
        },
    )
    .unwrap();
    let mut sizes = Vec::new();
    let mut chunk = Vec::new();
    while cloud.next_chunk(&mut chunk).unwrap() {
        sizes.push(chunk.len());
    }
    assert_eq!(sizes, vec![1000, 1000, 500]);
    cloud.rewind().unwrap();
    assert!(cloud.next_chunk(&mut chunk).unwrap());
    assert_eq!(chunk[0].x, 0.0);
}
