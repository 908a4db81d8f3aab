//! # imita-random
//!
//! Stationary random response methods, registered as methods of kind
//! `random`; all compute the dispersion $D_{qq}$ of the generalized
//! coordinates (see `imita_core::random`) and must agree:
//!
//! - [`lyapunov::Lyapunov`] (`lyapunov`): shaping filters and the Lyapunov
//!   equation by Bartels-Stewart; correlation-type and white excitations, no delays.
//! - [`spectral::Spectral`] (`spectral`): adaptive quadrature of the response
//!   spectral density; any density, delays.
//! - [`correlation::Correlation`] (`correlation`): the seed's time-domain
//!   correlation method; correlation-type and white excitations, no delays.
//! - [`statlin::Statlin`] (`statlin`): statistical linearization of nonlinear
//!   links, iterated on the linear methods.
//! - [`montecarlo::MonteCarlo`] (`monte-carlo`): realizations integrated in
//!   time, time and ensemble averages with a 95% confidence interval; any law.
//!
//! The linear methods refuse models with nonlinear links (they would
//! linearize them at zero silently).

pub mod correlation;
pub mod lyapunov;
pub mod montecarlo;
pub mod spectral;
pub mod statlin;

use imita_core::random::RandomProblem;
use imita_core::{Features, Solver};
use imita_registry::{submit, Entry, Factory};

fn make_lyapunov() -> Box<dyn Solver<RandomProblem>> {
    Box::new(lyapunov::Lyapunov)
}
fn make_correlation() -> Box<dyn Solver<RandomProblem>> {
    Box::new(correlation::Correlation)
}
fn make_statlin() -> Box<dyn Solver<RandomProblem>> {
    Box::new(statlin::Statlin)
}
fn make_monte_carlo() -> Box<dyn Solver<RandomProblem>> {
    Box::new(montecarlo::MonteCarlo)
}
fn make_spectral() -> Box<dyn Solver<RandomProblem>> {
    Box::new(spectral::Spectral)
}

/// Prior (seconds), fitted to `cargo bench --bench random`: one Schur form of
/// order m = 2n + 2 n_h and the block solve.
pub fn lyapunov_cost(f: &Features) -> f64 {
    let m = (2 * f.n + 2 * f.n_h) as f64;
    1.5e-5 + 7e-9 * m * m * m
}
/// Prior (seconds): an eigenproblem of order 2n, 2n complex solves of order n,
/// and the V_P / V_M solves of order 2n per source.
pub fn correlation_cost(f: &Features) -> f64 {
    let (n, h) = (f.n as f64, f.n_h as f64);
    1e-5 + 1e-8 * (2.0 * n).powi(3) + 7e-10 * 2.0 * n * n.powi(3) + 2e-9 * h * (2.0 * n).powi(3)
}
/// Prior (seconds): some ten linear steps (it applies only where the linear methods do not).
pub fn statlin_cost(f: &Features) -> f64 {
    10.0 * lyapunov_cost(f)
}
/// Prior (seconds): realizations of long transient runs; chosen automatically only where nothing else applies.
pub fn monte_carlo_cost(f: &Features) -> f64 {
    1e3 * (1.0 + f.n as f64)
}
/// Prior (seconds): some thousands of complex solves of order n.
pub fn spectral_cost(f: &Features) -> f64 {
    let n = f.n as f64;
    2e-4 + 5e-6 * n * n * n * (1.0 + 0.1 * f.n_h as f64)
}

submit! { Entry { name: "lyapunov", version: env!("CARGO_PKG_VERSION"), origin: env!("CARGO_PKG_NAME"),
description: "shaping filters + Lyapunov equation (Bartels-Stewart on the real Schur form)",
handles: "correlation-type and white excitations, bonded without delay", prior_cost: lyapunov_cost, factory: Factory::Random(make_lyapunov) } }
submit! { Entry { name: "correlation", version: env!("CARGO_PKG_VERSION"), origin: env!("CARGO_PKG_NAME"),
description: "the original time-domain correlation method (two correlation equations, stitched at tau = 0)",
handles: "correlation-type and white excitations, bonded without delay", prior_cost: correlation_cost, factory: Factory::Random(make_correlation) } }
submit! { Entry { name: "statlin", version: env!("CARGO_PKG_VERSION"), origin: env!("CARGO_PKG_NAME"),
description: "statistical (Gaussian) linearization of the nonlinear links, iterated",
handles: "nonlinear elastic and dissipative laws (not impacts)", prior_cost: statlin_cost, factory: Factory::Random(make_statlin) } }
submit! { Entry { name: "monte-carlo", version: env!("CARGO_PKG_VERSION"), origin: env!("CARGO_PKG_NAME"),
description: "seeded realizations integrated in time; time and ensemble averages, 95% confidence interval",
handles: "any law (impacts included), any density, delays", prior_cost: monte_carlo_cost, factory: Factory::Random(make_monte_carlo) } }
submit! { Entry { name: "spectral", version: env!("CARGO_PKG_VERSION"), origin: env!("CARGO_PKG_NAME"),
description: "adaptive Gauss-Kronrod integration of H S H* over frequency",
handles: "any spectral density (road profiles included), delays", prior_cost: spectral_cost, factory: Factory::Random(make_spectral) } }

/// Referenced by the binary so the linker keeps this crate's registrations.
pub fn linked() {}
