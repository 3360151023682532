#![no_main]
//! Any bytes as a .npy file: read_volume must return a volume or an error, never panic, hang
//! or allocate past the memory guard.
mod common;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let p = common::file("input.npy", data);
    let _ = rockvox_io::read_volume(&p, &rockvox_io::ReadOptions::default());
});
