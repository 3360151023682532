#![no_main]
//! Any bytes as a DEM snapshot (sphere list CSV): rows or an error, never a panic.
mod common;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let p = common::file("snapshot.csv", data);
    let _ = rockvox_io::sphere_list::read_csv(&p);
});
