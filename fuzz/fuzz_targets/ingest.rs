#![no_main]
//! Fuzz the ingest path: each input is a field unit's misbehaviour posted to the real server
//! and its trackers in this process (`ingest_harness.rs` says what is checked).

#[path = "ingest_harness.rs"]
mod ingest_harness;

use std::sync::{Mutex, OnceLock};

use ingest_harness::Ingest;

static INGEST: OnceLock<Mutex<Ingest>> = OnceLock::new();

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let ingest = INGEST.get_or_init(|| Mutex::new(Ingest::start(1_000)));
    ingest.lock().expect("one input at a time").run(data);
});
