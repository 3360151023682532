#![no_main]
//! A MetaImage header and its data file: the input up to its first NUL byte is the header
//! (input.mhd), the rest the data (data.raw, which a header may name). read_volume must return
//! a volume or an error, never panic, hang or allocate past the memory guard.
mod common;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let cut = data.iter().position(|&b| b == 0).unwrap_or(data.len());
    common::file("data.raw", data.get(cut + 1..).unwrap_or(&[]));
    let p = common::file("input.mhd", &data[..cut]);
    let _ = rockvox_io::read_volume(&p, &rockvox_io::ReadOptions::default());
});
