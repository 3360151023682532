#![no_main]
//! Any bytes as a .h5 file: read_volume must return a volume or an error, never panic, hang
//! or allocate past the memory guard.
mod common;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let p = common::file("input.h5", data);
    let _ = rockvox_io::read_volume(&p, &rockvox_io::ReadOptions::default());
});
