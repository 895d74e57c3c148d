//! Streams the simulator's scan of the office building (N points, generated as they are read,
//! never held) through the reconstruction, for the peak-memory figure in docs/benchmarks.md:
//! `/usr/bin/time -v cargo run --release -p reconstruct --example office_stream -- 50000000`.

use pointcloud::{Format, Header, Point, PointSource};
use reconstruct::{Config, OperatorInput, reconstruct};
use sim::scan::{Scan, ScanConfig};
use std::sync::mpsc::{Receiver, sync_channel};

/// The scan as a point source: a thread generates chunks into a channel of depth two.
struct ScanSource {
    header: Header,
    points: u64,
    rx: Receiver<Vec<Point>>,
}

fn start(points: u64) -> Receiver<Vec<Point>> {
    let (tx, rx) = sync_channel(2);
    std::thread::spawn(move || {
        let plan = sim::building::office();
        let scan = Scan::new(
            &plan,
            ScanConfig {
                points,
                ..ScanConfig::default()
            },
        );
        let mut chunk = Vec::with_capacity(65_536);
        for p in scan.points() {
            chunk.push(Point::from(p));
            if chunk.len() == 65_536 && tx.send(std::mem::take(&mut chunk)).is_err() {
                return;
            }
        }
        let _ = tx.send(chunk);
    });
    rx
}

impl PointSource for ScanSource {
    fn header(&self) -> &Header {
        &self.header
    }
    fn next_chunk(&mut self, out: &mut Vec<Point>) -> pointcloud::Result<bool> {
        out.clear();
        if let Ok(chunk) = self.rx.recv() {
            *out = chunk;
        }
        Ok(!out.is_empty())
    }
    fn rewind(&mut self) -> pointcloud::Result<()> {
        self.rx = start(self.points);
        Ok(())
    }
}

fn main() {
    let points: u64 = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(10_000_000);
    let header = Header {
        path: "office-scan".into(),
        format: Format::Ply,
        point_count: Some(points),
        bounds: None,
        has_color: true,
    };
    let mut src = ScanSource {
        header,
        points,
        rx: start(points),
    };
    let t = std::time::Instant::now();
    let cfg = Config {
        first_level: -1,
        ..Config::default()
    };
    let rec = reconstruct(&mut src, &cfg, &OperatorInput::default(), &mut |_, _| {}).expect("reconstruction");
    let walls: usize = rec.levels.iter().map(|l| l.walls.len()).sum();
    let doors: usize = rec.levels.iter().map(|l| l.doors.len()).sum();
    println!(
        "{} points, {} levels, {walls} walls, {doors} doors in {:.1} s",
        rec.points,
        rec.levels.len(),
        t.elapsed().as_secs_f64()
    );
}
