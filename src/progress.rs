//! Progress display for long steps: a spinner on stderr that appears only when stderr is a
//! terminal and the step has lasted about 2 s, so pipes, logs and CI stay clean.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::time::Duration;

/// Run `f`, showing `msg` with a spinner if it takes long on a terminal.
pub fn step<T>(msg: &str, f: impl FnOnce() -> T) -> T {
    if !std::io::stderr().is_terminal() {
        return f();
    }
    let pb = ProgressBar::with_draw_target(None, ProgressDrawTarget::hidden());
    pb.set_style(ProgressStyle::with_template("{spinner} {msg} ({elapsed})").unwrap());
    pb.set_message(msg.to_string());
    let shown = pb.clone();
    let done = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let d2 = done.clone();
    let t = std::thread::spawn(move || {
        let start = std::time::Instant::now();
        while !d2.load(std::sync::atomic::Ordering::Relaxed) {
            if start.elapsed() > Duration::from_secs(2) && shown.is_hidden() {
                shown.set_draw_target(ProgressDrawTarget::stderr());
                shown.enable_steady_tick(Duration::from_millis(120));
            }
            std::thread::sleep(Duration::from_millis(50));
        }
    });
    let out = f();
    done.store(true, std::sync::atomic::Ordering::Relaxed);
    let _ = t.join();
    pb.finish_and_clear();
    out
}
