//! The ingest fuzz target's harness (`fuzz/fuzz_targets/ingest_harness.rs`) run from `cargo
//! test`, so CI fuzzes the ingest path for a bounded number of inputs on the stable toolchain:
//! the seed corpus (`fuzz/corpus/ingest/`), then seeded mutations of it (bytes flipped, spliced,
//! cut, repeated) and seeded random inputs. Each input reads as a field unit's misbehaviour
//! posted to the real server and trackers; the harness asserts that no reply is a 5xx, every
//! error is problem details, every acknowledged message is stored, no tracker stalls and no
//! filter update takes over a second.
//!
//! `LANTERN_INGEST_FUZZ_INPUTS` sets the number of inputs (default 120); a failing input is
//! printed as hex, to add to the corpus and replay with `cargo fuzz run ingest`.

#[path = "../../fuzz/fuzz_targets/ingest_harness.rs"]
mod ingest_harness;

use std::time::Instant;

use rand::{RngExt, SeedableRng};

/// The seed corpus, in file-name order.
fn corpus() -> Vec<Vec<u8>> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../fuzz/corpus/ingest");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .filter_map(|e| e.ok().map(|e| e.path()))
        .collect();
    files.sort();
    files.iter().map(|f| std::fs::read(f).expect("corpus file")).collect()
}

/// One mutation of a corpus input, as libFuzzer's own: flip, insert, delete, splice, repeat.
fn mutate(rng: &mut rand::rngs::StdRng, corpus: &[Vec<u8>]) -> Vec<u8> {
    let mut data = corpus[rng.random_range(0..corpus.len())].clone();
    for _ in 0..rng.random_range(1..6) {
        let at = rng.random_range(0..=data.len());
        match rng.random_range(0..5) {
            0 if at < data.len() => data[at] ^= 1 << rng.random_range(0..8),
            1 => data.insert(at, rng.random()),
            2 if at < data.len() => {
                data.remove(at);
            }
            3 => {
                let other = &corpus[rng.random_range(0..corpus.len())];
                let from = rng.random_range(0..other.len());
                data.splice(at..at, other[from..].iter().copied().take(16));
            }
            _ if at < data.len() => {
                let piece: Vec<u8> = data[at..].iter().copied().take(8).collect();
                data.splice(at..at, piece);
            }
            _ => data.push(rng.random()),
        }
    }
    data.truncate(256);
    data
}

#[test]
fn the_ingest_path_survives_seeded_fuzzed_input() {
    let inputs: usize = std::env::var("LANTERN_INGEST_FUZZ_INPUTS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(120);
    let corpus = corpus();
    assert!(corpus.len() >= 8, "the seed corpus is fuzz/corpus/ingest/");
    let mut rng = rand::rngs::StdRng::seed_from_u64(19);
    let mut all: Vec<Vec<u8>> = corpus.clone();
    while all.len() < inputs {
        let data = if rng.random_range(0..4) == 0 {
            (0..rng.random_range(1..96)).map(|_| rng.random()).collect()
        } else {
            mutate(&mut rng, &corpus)
        };
        all.push(data);
    }
    all.truncate(inputs.max(corpus.len()));
    let started = Instant::now();
    let mut ingest = ingest_harness::Ingest::start(1_000);
    for data in &all {
        let hex: String = data.iter().map(|b| format!("{b:02x}")).collect();
        let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| ingest.run(data)));
        if let Err(panic) = outcome {
            eprintln!("the failing input, hex: {hex}");
            std::panic::resume_unwind(panic);
        }
    }
    eprintln!(
        "{} inputs, {} posts, {} messages acknowledged, replies by status {:?}, in {:.1} s",
        ingest.inputs,
        ingest.posts,
        ingest.acknowledged,
        ingest.statuses,
        started.elapsed().as_secs_f64()
    );
    assert_eq!(ingest.inputs, all.len());
    // The inputs reach past the door: most posts are taken, and the door refuses some.
    assert!(
        ingest.statuses.get(&200).is_some_and(|&n| n * 2 > ingest.posts),
        "{:?}",
        ingest.statuses
    );
    assert!(ingest.statuses.keys().any(|&s| s >= 400), "{:?}", ingest.statuses);
    assert!(
        ingest.acknowledged > 10 * ingest.inputs,
        "{} acknowledged",
        ingest.acknowledged
    );
}
