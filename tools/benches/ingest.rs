//! Durable ingest of the `lantern serve` service on SQLite and PostgreSQL side by side, both
//! backends in one run (`server/benches/common/ingest.rs` says what is measured).
//!
//! cargo bench -p lantern --bench ingest

#[path = "../../server/benches/common/ingest.rs"]
mod ingest;
#[path = "../../server/tests/postgres/mod.rs"]
mod postgres;

criterion::criterion_group!(benches, ingest::ingest);
criterion::criterion_main!(benches);
