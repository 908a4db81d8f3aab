//! Nothing: this crate only aligns dependency features between the builds of the engine
//! that share one target directory (the tests, the static plugin template, the Python
//! package), so that each finds the others' compiled crates. See its `Cargo.toml`.
