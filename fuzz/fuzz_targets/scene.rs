#![no_main]
//! Any text as a scene file: a scene or an error, never a panic.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = rockvox::scene::Scene::parse(text, "fuzz.toml");
    }
});
