//! The bad-input corpus (`tests/fixtures/bad/`, written by its `make_bad.py`): each case is a
//! folder of inputs and a `case.txt` holding the rockvox arguments and a piece of the expected
//! error. Run in a copy of the folder, every case must fail with exit code 1 and that error on
//! one line of stderr, and leave the folder as it found it: no output, partial file, staging
//! folder or lock.

use std::path::Path;
use std::process::Command;

fn listing(dir: &Path) -> Vec<String> {
    let mut v = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            v.push(p.strip_prefix(dir).unwrap().display().to_string());
            if p.is_dir() {
                stack.push(p);
            }
        }
    }
    v.sort();
    v
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let p = e.unwrap().path();
        let t = to.join(p.file_name().unwrap());
        if p.is_dir() {
            copy_dir(&p, &t);
        } else {
            std::fs::copy(&p, &t).unwrap();
        }
    }
}

#[test]
fn every_bad_input_fails_in_one_line_and_leaves_nothing() {
    let corpus = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/bad");
    let mut cases: Vec<_> = std::fs::read_dir(&corpus).unwrap().map(|e| e.unwrap().path()).filter(|p| p.is_dir()).collect();
    cases.sort();
    assert!(cases.len() >= 13, "the corpus has {} cases", cases.len());
    let mut failures = Vec::new();
    for case in &cases {
        let name = case.file_name().unwrap().to_string_lossy().into_owned();
        let spec = std::fs::read_to_string(case.join("case.txt")).unwrap();
        let mut lines = spec.lines();
        let args: Vec<&str> = lines.next().unwrap().split_whitespace().collect();
        let expect = lines.next().unwrap().trim();
        let d = tempfile::tempdir().unwrap();
        copy_dir(case, d.path());
        let before = listing(d.path());
        let o = Command::new(env!("CARGO_BIN_EXE_rockvox")).current_dir(d.path()).args(&args).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        let after = listing(d.path());
        if o.status.code() != Some(1) {
            failures.push(format!("{name}: exit {:?}, not 1: {err}", o.status.code()));
        } else if err.trim_end().lines().count() != 1 {
            failures.push(format!("{name}: not one line: {err}"));
        } else if !err.contains(expect) {
            failures.push(format!("{name}: '{expect}' not in: {err}"));
        } else if before != after {
            failures.push(format!("{name}: left {:?}", after.iter().filter(|f| !before.contains(f)).collect::<Vec<_>>()));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
