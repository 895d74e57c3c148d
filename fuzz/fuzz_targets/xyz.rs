#![no_main]
//! Fuzz the XYZ / PTS text reader.

#[path = "common.rs"]
mod common;

libfuzzer_sys::fuzz_target!(|data: &[u8]| common::read_all(data, pointcloud::Format::Xyz, "xyz"));
