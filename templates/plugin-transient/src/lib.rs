//! `my-rk4`: the classical fourth-order Runge-Kutta method with a fixed step, as a
//! dynamic imita plugin (the template of docs/plugins.md).
//!
//! The step is the output interval `dt` divided into `k` equal substeps, `k` chosen so
//! that `omega_max h <= 0.5` for the linear part's fastest frequency (a Gershgorin bound
//! on $A^{-1} C$). Fixed order 4, no event location: nonlinear laws are followed through
//! `Dynamics::acceleration` (their breakpoints are not located), and models with
//! impacts are refused in `supports`, as a method must refuse what it cannot do right.

use imita_core::transient::{Recorder, Samples, TransientProblem, TransientSolution};
use imita_core::{Accuracy, AnalysisError, Context, Features, Solver, Unsupported};
use nalgebra::DVector;

/// The method.
pub struct Rk4;

/// Substeps per output interval for `omega_max h <= 0.5`.
fn substeps(p: &TransientProblem) -> usize {
    let d = &p.dynamics;
    let k = &d.mass_inv * &d.system.stiffness;
    let w2 = (0..k.nrows()).map(|i| k.row(i).iter().map(|x| x.abs()).sum::<f64>()).fold(0.0, f64::max);
    let h_max = 0.5 / w2.sqrt().max(1e-300);
    ((p.settings.dt / h_max).ceil() as usize).clamp(1, 1_000_000)
}

impl Solver<TransientProblem> for Rk4 {
    fn name(&self) -> &'static str {
        "my-rk4"
    }

    fn supports(&self, p: &TransientProblem) -> Result<(), Unsupported> {
        if !p.dynamics.impacts.is_empty() {
            return Err(Unsupported("impacts need event location: use stitching, rk45 or newmark".into()));
        }
        Ok(())
    }

    fn accuracy(&self) -> Accuracy {
        Accuracy::FixedOrder(4)
    }

    /// RK4's phase error on an oscillator is about $(\omega h)^5 / 120$ per step, so
    /// $\omega t_{end} (\omega h)^4 / 120$ over the run at the fastest frequency: auto
    /// chooses this method only where that meets the tolerance asked.
    fn meets(&self, p: &TransientProblem) -> Result<(), Unsupported> {
        let w = p.dynamics.frequency_bound();
        let h = p.settings.dt / substeps(p) as f64;
        let e = w * p.settings.t_end * (w * h).powi(4) / 120.0;
        if e <= p.settings.tolerance {
            Ok(())
        } else {
            Err(Unsupported(format!(
                "fixed order 4 at a step of {h:.2e}: estimated error {e:.1e} above the tolerance {:.0e}",
                p.settings.tolerance
            )))
        }
    }

    fn solve(&self, p: &TransientProblem, _ctx: &Context<'_>) -> Result<TransientSolution, AnalysisError> {
        self.supports(p).map_err(|r| AnalysisError::Unsupported { method: self.name().into(), reason: r.0 })?;
        let d = &p.dynamics;
        let samples = Samples::of(&p.settings);
        let mut sol = Recorder::new(p, self.name())?;
        let (mut q, mut v) = (d.q0.clone(), d.v0.clone());
        sol.push(0.0, q.clone(), v.clone());
        let k = substeps(p);
        let f = |t: f64, q: &DVector<f64>, v: &DVector<f64>| (v.clone(), d.acceleration(t, q, v));
        for s in 1..samples.len() {
            let (t0, t1) = (samples.at(s - 1), samples.at(s));
            let h = (t1 - t0) / k as f64;
            for j in 0..k {
                let t = t0 + j as f64 * h;
                let (k1q, k1v) = f(t, &q, &v);
                let (k2q, k2v) = f(t + h / 2.0, &(&q + &k1q * (h / 2.0)), &(&v + &k1v * (h / 2.0)));
                let (k3q, k3v) = f(t + h / 2.0, &(&q + &k2q * (h / 2.0)), &(&v + &k2v * (h / 2.0)));
                let (k4q, k4v) = f(t + h, &(&q + &k3q * h), &(&v + &k3v * h));
                q += (k1q + k2q * 2.0 + k3q * 2.0 + k4q) * (h / 6.0);
                v += (k1v + k2v * 2.0 + k3v * 2.0 + k4v) * (h / 6.0);
            }
            if !(q.iter().chain(v.iter()).all(|x| x.is_finite())) {
                return Err(AnalysisError::NoConvergence { what: format!("my-rk4: the state diverged by t = {t1}") });
            }
            sol.push(t1, q.clone(), v.clone());
        }
        Ok(sol.finish())
    }
}

/// The prior the selector uses before any timing is recorded: **seconds per output
/// sample** for a transient method (the registry multiplies by the samples), here four
/// force evaluations of about n^2 operations per substep.
fn cost(f: &Features) -> f64 {
    let n = f.n as f64;
    1e-6 + 4.0 * 16.0 * 2e-9 * n * n
}

fn make() -> Box<dyn Solver<TransientProblem>> {
    Box::new(Rk4)
}

// the origin must be this package's name: the loader takes only the methods registered under it
imita_registry::submit! { imita_registry::Entry { name: "my-rk4", version: env!("CARGO_PKG_VERSION"),
origin: env!("CARGO_PKG_NAME"), description: "fixed-step classical Runge-Kutta (plugin template)",
handles: "models without impacts", prior_cost: cost, factory: imita_registry::Factory::Transient(make) } }

imita_registry::export_plugin!();
