// Shared by the file-reader targets: the readers open paths, so each input is written to a file
// in this process's own folder under /dev/shm (memory, not disk) and read back from there. The
// memory guard is set to 256 MiB, below libFuzzer's 2 GiB allocation limit, so a header that
// claims more must be refused by the guard; an allocation past it is a finding.

use std::path::PathBuf;

pub fn dir() -> PathBuf {
    let d = PathBuf::from(format!("/dev/shm/rockvox-fuzz-{}", std::process::id()));
    if !d.is_dir() {
        std::fs::create_dir_all(&d).unwrap();
        std::env::set_var("ROCKVOX_MEMORY_LIMIT", (256u64 << 20).to_string());
    }
    d
}

pub fn file(name: &str, bytes: &[u8]) -> PathBuf {
    let p = dir().join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}
