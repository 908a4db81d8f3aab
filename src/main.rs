//! The `imita` command line: a thin binary over [`imita::cli::run`].
//! Exit status: 0 success, 1 failed analysis, 2 bad input.

fn main() -> std::process::ExitCode {
    imita::cli::run(std::env::args_os())
}
