//! The command groups of the `imita` binary, one file each; `main.rs` only parses the
//! command line and dispatches here. Each module calls the library (`imita::Engine` and
//! its modules) and prints; the library itself prints nothing.
//!
//! - [`analysis`]: `check`, `eigen`, `simulate`, `plot-link`, `compare-transient`, `random`, `methods`.
//! - [`task`]: `optimize`, `resume`, `runs`, `show`, `export`, `db`.
//! - [`search`]: `search`, `bench-search`.
//! - [`selector`]: `train`, `selector explain|stats|evaluate|reset`.
//! - [`identify`]: `identify`, `bench-identify`.
//! - [`mpi`]: the same commands across MPI ranks (feature `mpi`).
//! - [`plot`]: the SVG plots; [`progress`]: progress bars and lines, the signal handler.

pub mod analysis;
pub mod identify;
#[cfg(feature = "mpi")]
pub mod mpi;
pub mod plot;
pub mod progress;
pub mod search;
pub mod selector;
pub mod task;
