//! Shared by the fuzz targets: write the input to a file of this process and read it whole.
//! The readers must return Ok or an Err for any bytes, never panic, and never allocate by a
//! count the file declares.

use pointcloud::{Format, PointSource, ReadOptions};

pub fn read_all(data: &[u8], format: Format, ext: &str) {
    let path = std::env::temp_dir().join(format!("lantern-fuzz-{}.{ext}", std::process::id()));
    if std::fs::write(&path, data).is_err() {
        return;
    }
    let opts = ReadOptions { format: Some(format), chunk_size: 1024, ..ReadOptions::default() };
    if let Ok(mut cloud) = pointcloud::open(&path, &opts) {
        let mut chunk = Vec::new();
        while let Ok(true) = cloud.next_chunk(&mut chunk) {
            assert!(chunk.len() <= 1024);
            assert!(chunk.iter().all(|p| p.is_finite()));
        }
    }
}
