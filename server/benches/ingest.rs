//! Durable ingest on SQLite and PostgreSQL side by side (`common/ingest.rs` says what is
//! measured); the same bench as `cargo bench -p lantern --bench ingest`.
//!
//! cargo bench -p lantern-server --bench ingest

#[path = "common/ingest.rs"]
mod ingest;
#[path = "../tests/postgres/mod.rs"]
mod postgres;

criterion::criterion_group!(benches, ingest::ingest);
criterion::criterion_main!(benches);
