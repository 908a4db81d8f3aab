//! # imita-random
//!
//! Stationary random response methods, registered as methods of kind
//! `random`; all compute the dispersion $D_{qq}$ of the generalized
//! coordinates (see `imita_core::random`) and must agree:
//!
//! - [`lyapunov::Lyapunov`] (`lyapunov`): shaping filters and the Lyapunov
//!   equation by Bartels-Stewart; correlation-type and white excitations, no delays.
//! - [`modal::Modal`] (`modal`): the same Lyapunov equation on the real eigenvector
//!   basis of the augmented system; about half of Bartels-Stewart's work, refusing
//!   (so that `lyapunov` takes over) where that basis is ill-conditioned.
//! - [`sign::Sign`] (`sign`): the same Lyapunov equation by the scaled Newton iteration
//!   for the matrix sign function: inverses and products only (level 3), no eigenvector
//!   basis, so it holds where `modal` refuses.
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
pub mod modal;
pub mod montecarlo;
pub mod sign;
pub mod spectral;
pub mod statlin;

use imita_core::assemble::LinearSystem;
use imita_core::random::RandomProblem;
use imita_core::{Features, Link, Solver};
use imita_registry::{submit, Entry, Factory};
use nalgebra::DVector;

/// A nonlinear law acting on one link deformation (or its rate) `z = row^T q`.
pub(crate) struct Term {
    pub(crate) row: DVector<f64>,
    pub(crate) law: std::sync::Arc<dyn Link>,
    pub(crate) axis: usize,
    pub(crate) link: usize,
    pub(crate) on_rate: bool,
}

impl Term {
    /// The largest tangent of the law over its breakpoints' neighbourhoods and over
    /// `|z| <= reach`: what makes the model stiffest (a stop, an impact layer).
    pub(crate) fn stiffest(&self, reach: f64) -> f64 {
        let law = self.law.as_ref();
        let mut k = law.slope_at_zero();
        for b in law.breakpoints() {
            let h = 1e-9 * b.abs().max(1e-12);
            k = k.max(law.slope(b - h)).max(law.slope(b + h));
        }
        for i in 0..=16 {
            let z = reach * (i as f64 / 8.0 - 1.0);
            k = k.max(law.slope(z));
        }
        k
    }
}

/// Every nonlinear law of the model's links, with the row that maps coordinates to its deformation.
pub(crate) fn link_terms(p: &RandomProblem) -> Vec<Term> {
    let n = p.system.n();
    let mut terms = Vec::new();
    for (li, l) in p.model.links.iter().enumerate() {
        for (law, on_rate) in [(&l.characteristic, false), (&l.damping_characteristic, true)] {
            if let Some(law) = law {
                let mut row = DVector::zeros(n);
                for &(a, c, v) in &p.system.elements[li].jacobian {
                    if a == law.axis {
                        row[c] += v;
                    }
                }
                terms.push(Term { row, law: law.law.clone(), axis: law.axis, link: li, on_rate });
            }
        }
    }
    terms
}

/// The linear system with slopes `slopes` in place of each law's slope at zero.
pub(crate) fn system_with(p: &RandomProblem, terms: &[Term], slopes: &[f64]) -> LinearSystem {
    let mut sys = p.system.clone();
    for (t, k) in terms.iter().zip(slopes) {
        let dk = k - t.law.slope_at_zero();
        let target = if t.on_rate { &mut sys.damping } else { &mut sys.stiffness };
        *target += &t.row * t.row.transpose() * dk;
        let el = &mut sys.elements[t.link];
        if t.on_rate {
            el.damping[t.axis] += dk;
        } else {
            el.stiffness[t.axis] += dk;
        }
    }
    sys
}

/// The slowest decay rate of the damping alone: the smallest eigenvalue of `B x = r A x`
/// (what governs motion that no spring holds, inside a clearance).
pub(crate) fn damping_rate(sys: &LinearSystem) -> f64 {
    let Some(l) = sys.mass.clone().cholesky() else { return 0.0 };
    let linv = l.l().try_inverse().unwrap_or_else(|| sys.mass.clone() * 0.0);
    let s = &linv * &sys.damping * linv.transpose();
    let s = (&s + s.transpose()) * 0.5;
    s.symmetric_eigenvalues().iter().copied().fold(f64::INFINITY, f64::min)
}

fn make_lyapunov() -> Box<dyn Solver<RandomProblem>> {
    Box::new(lyapunov::Lyapunov)
}
fn make_modal() -> Box<dyn Solver<RandomProblem>> {
    Box::new(modal::Modal)
}
fn make_sign() -> Box<dyn Solver<RandomProblem>> {
    Box::new(sign::Sign)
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

// The exact linear methods' priors are fitted together (non-negative least squares on the
// relative error, within 15% at every point) to `imita random --method M` on the chains of
// `scripts/random_pick_bench.py` (two correlation-type forces, m = 44 to 1004, best of 3 to 9
// processes on two cores, less the 2.4-3 ms every run spends outside the method), so that their
// ratios, which decide the automatic choice before any record exists, are this machine's:
// at that fit `modal` was the fastest from about m = 100, `correlation` only on the smallest (where
// every method takes the same 2-3 ms process). `lyapunov`'s is refitted whenever its cost
// moves (faer's Schur form, then the recursive triangular solve; docs/dense-speed.md): to its
// time over `modal`'s, best of 7 interleaved processes at m = 44 to 504 and of 3 at 704 and
// 1004, which is 0.88-1.0 below m = 250 (the Schur form is most of both there: the two are
// level within this host's noise), 1.11-1.17 at 324-504 and 1.28-1.31 at 704-1004 (the fit
// is within 7% of each).

/// The state order m = 2n + 2 n_h of the augmented system (bodies and shaping filters) and
/// the fitted $a\,m + b\,m^2 + c\,m^3$ in it.
fn state_order_cost(f: &Features, a: f64, b: f64, c: f64) -> f64 {
    let m = (2 * f.n + 2 * f.n_h) as f64;
    a * m + b * m * m + c * m * m * m
}

/// Prior (seconds): one real Schur form of order m = 2n + 2 n_h and the block solve
/// (1.4 s at m = 1004).
pub fn lyapunov_cost(f: &Features) -> f64 {
    state_order_cost(f, 4.7e-5, 4.6e-7, 9.2e-10)
}
/// Prior (seconds): one eigendecomposition with vectors of order m = 2n + 2 n_h on the
/// sparse basis of a chain, one LU and two products; the $m^2$ term dominates up to
/// m = 1000 (1.1 s there).
pub fn modal_cost(f: &Features) -> f64 {
    state_order_cost(f, 4.4e-5, 6.0e-7, 4.0e-10)
}
/// Prior (seconds): some twenty Newton steps of order m = 2n + 2 n_h, each an inverse
/// and two products (1.2 s at m = 604).
pub fn sign_cost(f: &Features) -> f64 {
    state_order_cost(f, 5.5e-5, 2.9e-7, 5.1e-9)
}
/// Prior (seconds): an eigenproblem of order 2n, 2n complex solves of order n,
/// and the V_P / V_M solves of order 2n per source (fitted with the three above: 0.39 s at
/// n = 120 with two sources).
pub fn correlation_cost(f: &Features) -> f64 {
    let (n, h) = (f.n as f64, f.n_h as f64);
    1.07e-4 * n + 5.4e-9 * (2.0 * n).powi(3) + 5.8e-10 * 2.0 * n * n.powi(3) + 2.7e-9 * h * (2.0 * n).powi(3)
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
submit! { Entry { name: "modal", version: env!("CARGO_PKG_VERSION"), origin: env!("CARGO_PKG_NAME"),
description: "shaping filters + Lyapunov equation on the real eigenvector basis (refuses an ill-conditioned one)",
handles: "correlation-type and white excitations, bonded without delay", prior_cost: modal_cost, factory: Factory::Random(make_modal) } }
submit! { Entry { name: "sign", version: env!("CARGO_PKG_VERSION"), origin: env!("CARGO_PKG_NAME"),
description: "shaping filters + Lyapunov equation by the Newton iteration for the matrix sign function (inverses and products)",
handles: "correlation-type and white excitations, bonded without delay", prior_cost: sign_cost, factory: Factory::Random(make_sign) } }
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
