//! # imita-transient
//!
//! Transient methods, registered as methods of kind `transient`; all compute
//! the same time history of $A \ddot q + B \dot q + C q = f(t) - \sum J^T (F(a) - s a)$
//! with impacts (see `imita_core::dynamics`):
//!
//! - [`stitching::Stitching`] (`stitching`): exact solutions of each linear
//!   region stitched at switching instants found on the analytic solution;
//!   piecewise-linear laws only; the fastest where it applies.
//! - [`rk45::Rk45`] (`rk45`): adaptive Dormand-Prince 5(4) with dense output
//!   and event location; any law.
//! - [`newmark::Newmark`] (`newmark`): average-acceleration Newmark with the
//!   fixed step `dt`; the structural-dynamics baseline.
//!
//! Shared machinery (switching functions, Brent's method, the impact law)
//! lives in [`events`].

pub mod events;
pub mod newmark;
pub mod rk45;
pub mod stitching;

use imita_core::transient::TransientProblem;
use imita_core::{Features, Solver};
use imita_registry::{submit, Entry, Factory};

fn make_stitching() -> Box<dyn Solver<TransientProblem>> {
    Box::new(stitching::Stitching)
}
fn make_rk45() -> Box<dyn Solver<TransientProblem>> {
    Box::new(rk45::Rk45)
}
fn make_newmark() -> Box<dyn Solver<TransientProblem>> {
    Box::new(newmark::Newmark)
}

/// Prior cost of `stitching`, seconds per output sample (`benches/transient.rs`).
pub fn stitching_cost(f: &Features) -> f64 {
    let n = f.n as f64;
    1e-6 * (1.0 + 0.02 * n * n)
}
/// Prior cost of `rk45`, seconds per output sample.
pub fn rk45_cost(f: &Features) -> f64 {
    let n = f.n as f64;
    1e-6 * (20.0 + 0.3 * n * n)
}
/// Prior cost of `newmark`, seconds per output sample (one step per sample: a few Newton
/// iterations, each an LU of order n). Automatic choice takes it only where its error
/// estimate meets the tolerance ([`newmark::Newmark`]'s `meets`), which at the default 1e-8 needs a
/// fine step.
pub fn newmark_cost(f: &Features) -> f64 {
    let n = f.n as f64;
    1e-6 * (5.0 + 0.05 * n * n * n)
}

submit! { Entry { name: "stitching", version: env!("CARGO_PKG_VERSION"), origin: env!("CARGO_PKG_NAME"),
description: "exact solutions of each linear region stitched at the switches",
handles: "piecewise-linear laws, impacts, polyharmonic and realized random excitations",
prior_cost: stitching_cost, factory: Factory::Transient(make_stitching) } }
submit! { Entry { name: "rk45", version: env!("CARGO_PKG_VERSION"), origin: env!("CARGO_PKG_NAME"),
description: "adaptive Dormand-Prince 5(4), dense output, event location",
handles: "any law, impacts", prior_cost: rk45_cost, factory: Factory::Transient(make_rk45) } }
submit! { Entry { name: "newmark", version: env!("CARGO_PKG_VERSION"), origin: env!("CARGO_PKG_NAME"),
description: "average-acceleration Newmark, fixed step dt, Newton iterations",
handles: "any law, impacts (located by interpolation); no breakpoint location",
prior_cost: newmark_cost, factory: Factory::Transient(make_newmark) } }

/// Referenced by the binary so the linker keeps this crate's registrations.
pub fn linked() {}
