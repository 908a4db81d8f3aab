//! `monte-carlo`: statistical simulation. Each realization draws every random
//! source as a polyharmonic series of `terms` harmonics with random phases and
//! a random frequency inside each bin of the source's band (each harmonic
//! carrying its bin's exact variance: the ensemble is unbiased for any density),
//! integrates the motion in time with the transient methods (`rk45`; `stitching`
//! for piecewise-linear laws with at most 16 harmonics), and time-averages $q q^T$ and
//! $\dot q \dot q^T$ after the start-up. The ensemble mean over `samples`
//! realizations is the estimate; Student's t gives its 95% confidence interval.
//! Nonlinear links of any kind, impacts included.
//!
//! Correlation functions are lagged time averages at the nearest multiple of
//! the sampling step. White noise, which has no finite band, is realized up to 8 times the
//! largest natural frequency of the linear part. Each realization lasts
//! 200 / mu_min (mu_min the slowest decay of the linear part), of which the
//! first 10 / mu_min are discarded.

use imita_core::dynamics::Dynamics;
use imita_core::random::{RandomProblem, RandomSolution};
use imita_core::transient::{TransientProblem, TransientSettings};
use imita_core::{AnalysisError, Context, Solver, Unsupported};
use nalgebra::DMatrix;
use rand::SeedableRng;

/// Monte Carlo simulation.
#[derive(Debug, Clone, Copy, Default)]
pub struct MonteCarlo;

/// Student's t quantile 0.975 for `dof` degrees of freedom.
fn t975(dof: usize) -> f64 {
    const T: [f64; 30] = [
        12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160, 2.145, 2.131,
        2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056, 2.052, 2.048, 2.045, 2.042,
    ];
    if dof == 0 {
        f64::INFINITY
    } else if dof <= 30 {
        T[dof - 1]
    } else {
        1.96 + 2.4 / dof as f64
    }
}

impl Solver<RandomProblem> for MonteCarlo {
    fn name(&self) -> &'static str {
        "monte-carlo"
    }

    fn supports(&self, p: &RandomProblem) -> Result<(), Unsupported> {
        if p.linearized {
            return Err(Unsupported("it integrates the model's own laws, not a linearization of them".into()));
        }
        if p.samples < 2 {
            return Err(Unsupported("needs at least 2 realizations for a confidence interval".into()));
        }
        for i in &p.inputs {
            if i.law.spectral_density(1.0).is_none() {
                return Err(Unsupported(format!(
                    "excitation {}: law `{}` has no spectral density",
                    i.name,
                    i.law.kind()
                )));
            }
        }
        Ok(())
    }

    fn accuracy(&self) -> imita_core::Accuracy {
        imita_core::Accuracy::Statistical
    }

    fn solve(&self, p: &RandomProblem, ctx: &Context<'_>) -> Result<RandomSolution, AnalysisError> {
        self.supports(p).map_err(|r| AnalysisError::Unsupported { method: self.name().into(), reason: r.0 })?;
        let n = p.system.n();
        // time scales of the linear part
        let eig = p.system.state_eigen(ctx.linalg)?;
        let mu_min = eig.values.iter().map(|l| -l.re).fold(f64::INFINITY, f64::min);
        let top = eig.values.iter().map(|l| l.norm()).fold(0.0, f64::max);
        if !(mu_min > 0.0) {
            return Err(AnalysisError::Numerical(
                "monte-carlo: the linear part has an undamped or unstable mode".into(),
            ));
        }
        let t_end = 200.0 / mu_min;
        let skip = 10.0 / mu_min;
        let dt = (2.0 * std::f64::consts::PI / top.max(1e-12) / 20.0).min(t_end / 1000.0);
        let settings = TransientSettings {
            t_end,
            dt,
            tolerance: 1e-7,
            seed: p.seed,
            terms: p.terms,
            skip,
            max_events: 100_000_000,
            ..TransientSettings::default()
        };
        // the model with only its random excitations, realized here
        let mut model = p.model.clone();
        model.excitations.retain(|e| e.law.is_random());
        model.initial = Default::default();
        let stitch = imita_transient::stitching::Stitching;
        let rk = imita_transient::rk45::Rk45;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(p.seed ^ 0x6d6f_6e74_6563_6172);
        let mut sums_q = Vec::new();
        let mut sums_v = Vec::new();
        if p.terms == 0 || p.terms > imita_core::transient::MAX_TERMS {
            return Err(AnalysisError::Numerical(format!(
                "monte-carlo: terms must be between 1 and {}, found {}",
                imita_core::transient::MAX_TERMS,
                p.terms
            )));
        }
        if let Some(t) = p.tau.iter().find(|&&t| !(t <= 0.5 * (t_end - skip))) {
            return Err(AnalysisError::Numerical(format!(
                "monte-carlo: the lag {t:e} s exceeds half the kept window of {:.6e} s of each realization",
                t_end - skip
            )));
        }
        let lags: Vec<usize> = p.tau.iter().map(|t| (t / dt).round() as usize).collect();
        let mut sums_k: Vec<DMatrix<f64>> = vec![DMatrix::zeros(n, n); p.tau.len()];
        for done in 0..p.samples {
            if let Some(pr) = &p.progress {
                (pr.0)(done as f64 / p.samples as f64);
            }
            let dynamics = Dynamics::new_with(&model, p.system.clone(), &mut |law: &dyn imita_core::Excitation| {
                let band = law.band().unwrap_or((0.0, 8.0 * top));
                Ok(imita_core::dynamics::realize_in_band(law, band, p.terms, true, &mut rng))
            })?;
            let tp = TransientProblem::new(model.clone(), dynamics, settings);
            // stitching carries every harmonic as two states: with many harmonics rk45 is the faster
            let sol = if p.terms <= 16 && stitch.supports(&tp).is_ok() {
                stitch.solve(&tp, ctx)?
            } else {
                rk.solve(&tp, ctx)?
            };
            let (mut sq, mut sv) = (DMatrix::<f64>::zeros(n, n), DMatrix::<f64>::zeros(n, n));
            let mut count = 0.0;
            for k in 0..sol.t.len() {
                if sol.t[k] < skip {
                    continue;
                }
                sq += &sol.q[k] * sol.q[k].transpose();
                sv += &sol.v[k] * sol.v[k].transpose();
                count += 1.0;
            }
            sums_q.push(sq / count);
            sums_v.push(sv / count);
            let first = sol.t.iter().position(|&t| t >= skip).unwrap_or(0);
            for (k, &lag) in lags.iter().enumerate() {
                let (mut acc, mut cnt) = (DMatrix::<f64>::zeros(n, n), 0.0);
                for i in first..sol.t.len().saturating_sub(lag) {
                    acc += &sol.q[i + lag] * sol.q[i].transpose();
                    cnt += 1.0;
                }
                if cnt > 0.0 {
                    sums_k[k] += acc / (cnt * p.samples as f64);
                }
            }
        }
        let correlation = sums_k;
        let r = p.samples as f64;
        let mean = |xs: &[DMatrix<f64>]| xs.iter().fold(DMatrix::zeros(n, n), |a, x| a + x) / r;
        let (mq, mv) = (mean(&sums_q), mean(&sums_v));
        let mut half = DMatrix::zeros(n, n);
        for i in 0..n {
            for j in 0..n {
                let var: f64 = sums_q.iter().map(|x| (x[(i, j)] - mq[(i, j)]).powi(2)).sum::<f64>() / (r - 1.0);
                half[(i, j)] = t975(p.samples - 1) * (var / r).sqrt();
            }
        }
        Ok(RandomSolution {
            method: self.name().into(),
            dispersion: mq,
            velocity_dispersion: Some(mv),
            iterations: p.samples,
            confidence: Some(half),
            correlation,
        })
    }
}
