//! The `imita` command line: a thin binary over [`imita::cli::run`].
//! Exit status: 0 success, 1 failed analysis, 2 bad input.

/// Large matrices on transparent huge pages: see [`imita::alloc`].
#[global_allocator]
static ALLOCATOR: imita::alloc::HugePages = imita::alloc::HugePages;

fn main() -> std::process::ExitCode {
    imita::cli::run(std::env::args_os())
}
