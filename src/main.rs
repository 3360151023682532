//! The `rockvox` command line: a thin layer over the library. Every command reports errors as one
//! line on stderr with a non-zero exit, and `--json` prints its numbers as JSON on stdout.

mod cli;

fn main() -> std::process::ExitCode {
    match cli::main() {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            // One line, whatever the underlying messages contain.
            let msg = format!("{e:#}").split_whitespace().collect::<Vec<_>>().join(" ");
            eprintln!("rockvox: error: {msg}");
            std::process::ExitCode::from(1)
        }
    }
}
