#![no_main]
//! Fuzz the streaming PLY reader (header, ascii and binary bodies, lying counts).

#[path = "common.rs"]
mod common;

libfuzzer_sys::fuzz_target!(|data: &[u8]| common::read_all(data, pointcloud::Format::Ply, "ply"));
