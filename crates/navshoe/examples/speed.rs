//! Development aid: run the navigator N times over OpenShoe (time it with `time` for CPU seconds).
use navshoe::{Config, Format, navigate, read};
fn main() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../../shared/data/imu/openshoe/OpenShoeDataSet.txt"
    );
    let rec = read(Format::OpenShoe, &std::fs::read_to_string(path).unwrap()).unwrap();
    let n: usize = std::env::args().nth(1).map_or(20, |a| a.parse().unwrap());
    let mut total = 0;
    for _ in 0..n {
        total += navigate(&rec, &Config::default()).unwrap().path.len();
    }
    println!("{total} samples navigated");
}
