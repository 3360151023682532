#![no_main]
//! Any bytes as a .tif file: read_volume must return a volume or an error, never panic, hang
//! or allocate past the memory guard.
mod common;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let p = common::file("input.tif", data);
    let _ = rockvox_io::read_volume(&p, &rockvox_io::ReadOptions::default());
});
