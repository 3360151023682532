//! The `rockvox` command line: a thin layer over the library. Every command reports errors as one
//! line on stderr with a non-zero exit, and `--json` prints its numbers as JSON on stdout.

mod cli;

fn main() -> std::process::ExitCode {
    match cli::main() {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("rockvox: error: {e:#}");
            std::process::ExitCode::from(1)
        }
    }
}
