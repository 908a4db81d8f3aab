//! Nothing to build: `syn` is a build dependency only so that the host's `syn`, which the
//! proc macros are compiled against, has the features pyo3's macros enable (see Cargo.toml).
fn main() {}
