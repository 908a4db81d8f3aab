//! imita's integration tests, one binary: each module is one file of `tests/`, named after
//! what it guards (`tests/results_db.rs` is `results_db::...`). One binary instead of one per
//! file: the test crate compiles and links once instead of twenty-five times, and libtest runs
//! the slow files' tests beside each other. Run one file's tests with
//! `cargo test --release --test integration -- results_db::`.

mod common;

mod cli;
mod cli_random;
mod cli_transient;
mod crumbling;
mod eigen_edges;
mod eigen_properties;
mod eigen_reference;
mod examples;
mod identify;
mod mpi;
mod objective;
mod optimize;
mod parser_robustness;
mod plugins;
mod random_nonlinear;
mod random_reference;
mod results_db;
mod search;
mod sections;
mod selector;
mod transient_edges;
mod transient_excitations;
mod transient_properties;
mod transient_reference;
mod tutorial;
