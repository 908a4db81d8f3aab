//! `monte-carlo`: statistical simulation. Each realization draws every random
//! source as a polyharmonic series of `terms` harmonics with random phases and
//! a random frequency inside each bin of the source's band (each harmonic
//! carrying its bin's exact variance: the ensemble is unbiased for any density),
//! integrates the motion in time with the transient methods (`rk45`; `stitching`
//! for piecewise-linear laws with at most 16 harmonics; impacts with their
//! restitution), and time-averages the mean $\bar q$ and the covariance
//! $\overline{(q - \bar q)(q - \bar q)^T}$ (and of $\dot q$) after the start-up. The
//! ensemble mean over the realizations is the estimate; Student's t gives its 95%
//! confidence interval. Nonlinear links of any kind, impacts included.
//!
//! Time scales come from the model's whole range of tangent stiffness, not only its
//! slope at zero: every nonlinear law takes its largest tangent over its breakpoints
//! and over the deformations a first realization reaches (a clearance's stops, an
//! impact's layer), and the stiffest of these systems sets the step and the band up
//! to which white noise is realized (8 times its highest natural frequency). Each
//! realization lasts 200 / mu (mu the slowest decay of that system, at least the
//! damping's own rate), of which the first tenth is discarded; a horizon beyond
//! 1e8 steps is an error naming the decay, not an endless run.
//!
//! With `confidence_percent` set, realizations go on (at least `samples`) until the 95%
//! interval of every variance is within that percentage of it, up to 64 times `samples`
//! (an error says how far it got). The response is checked for stationarity: the
//! variances of the first and the second half of the kept windows must agree within
//! their combined interval, else the run reports that the motion did not settle.
//!
//! Correlation functions are lagged time averages about the mean, at the nearest
//! multiple of the sampling step.

use imita_core::dynamics::{Dynamics, Sampled};
use imita_core::random::{RandomProblem, RandomSolution};
use imita_core::transient::{TransientProblem, TransientSettings};
use imita_core::{AnalysisError, Context, Solver, Unsupported};
use nalgebra::{DMatrix, DVector};
use rand::{Rng, SeedableRng};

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
        if p.terms == 0 || p.terms > imita_core::transient::MAX_TERMS {
            return Err(AnalysisError::Numerical(format!(
                "monte-carlo: terms must be between 1 and {}, found {}",
                imita_core::transient::MAX_TERMS,
                p.terms
            )));
        }
        // the model with only its random excitations, realized here
        let mut model = p.model.clone();
        model.excitations.retain(|e| e.law.is_random());
        model.initial = Default::default();
        let terms = crate::link_terms(p);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(p.seed ^ 0x6d6f_6e74_6563_6172);
        // time scales from the stiffest tangents over the breakpoints; refined once by
        // the deformations the first realization reaches
        let mut reach: Vec<f64> = vec![0.0; terms.len()];
        let mut scales = Scales::of(p, &terms, &reach, ctx)?;
        let mut pilot = true;
        let mut runs: Vec<Realization> = Vec::new();
        let min_runs = p.samples.max(2);
        let max_runs = if p.confidence_percent.is_some() { 64 * min_runs } else { min_runs };
        loop {
            if let Some(pr) = &p.progress {
                (pr.0)(progress(&runs, min_runs, max_runs, p.confidence_percent));
            }
            if let Some(t) = p.tau.iter().find(|&&t| !(t <= 0.5 * (scales.t_end - scales.skip))) {
                return Err(AnalysisError::Numerical(format!(
                    "monte-carlo: the lag {t:e} s exceeds half the kept window of {:.6e} s of each realization",
                    scales.t_end - scales.skip
                )));
            }
            let r = realize(p, &model, &scales, &terms, &mut rng, ctx)?;
            if pilot {
                pilot = false;
                // the deformations reached: do the tangents there make the system stiffer?
                reach.clone_from(&r.reach);
                let refined = Scales::of(p, &terms, &reach, ctx)?;
                if refined.top > 1.25 * scales.top || refined.t_end > 1.25 * scales.t_end {
                    scales = refined;
                    continue;
                }
            }
            runs.push(r);
            if runs.len() < min_runs {
                continue;
            }
            let est = Estimate::of(&runs, n);
            let done = match p.confidence_percent {
                None => true,
                Some(c) => (0..n).all(|i| est.half[(i, i)] <= c / 100.0 * est.cov[(i, i)].abs()),
            };
            if done || runs.len() >= max_runs {
                if !done {
                    let worst = (0..n)
                        .map(|i| est.half[(i, i)] / est.cov[(i, i)].abs().max(f64::MIN_POSITIVE))
                        .fold(0.0, f64::max);
                    return Err(AnalysisError::NoConvergence {
                        what: format!(
                            "monte-carlo: after {} realizations of {:.4e} s the 95% interval is +-{:.2}% of a variance, \
                             wider than the +-{}% asked; ask a wider --confidence-percent or more --samples",
                            runs.len(),
                            scales.t_end,
                            100.0 * worst,
                            p.confidence_percent.unwrap_or(0.0)
                        ),
                    });
                }
                est.settled(&runs, n)?;
                // each realization's lagged covariance, moved to the ensemble mean
                let correlation = (0..p.tau.len())
                    .map(|k| {
                        runs.iter().fold(DMatrix::zeros(n, n), |a, r| {
                            let d = &r.mean - &est.mean;
                            a + &r.lagged[k] + &d * d.transpose()
                        }) / runs.len() as f64
                    })
                    .collect();
                let zero = est.mean.amax() <= 1e-3 * est.cov.diagonal().map(|x| x.max(0.0).sqrt()).max();
                return Ok(RandomSolution {
                    method: self.name().into(),
                    residual: None,
                    dispersion: est.cov,
                    mean: (!zero).then_some(est.mean),
                    mean_confidence: Some(est.mean_half),
                    velocity_dispersion: Some(est.vel),
                    iterations: runs.len(),
                    confidence: Some(est.half),
                    correlation,
                });
            }
        }
    }
}

/// The fraction done: realizations against the fixed count, or the interval's progress.
fn progress(runs: &[Realization], min_runs: usize, max_runs: usize, confidence: Option<f64>) -> f64 {
    match confidence {
        None => runs.len() as f64 / min_runs as f64,
        Some(_) => (runs.len() as f64 / max_runs as f64).max(runs.len() as f64 / (4 * min_runs) as f64).min(0.99),
    }
}

/// The step, the horizon, the start-up and the band of the realizations.
struct Scales {
    top: f64,
    t_end: f64,
    skip: f64,
    dt: f64,
}

impl Scales {
    /// From the stiffest tangent of each law over its breakpoints and over `reach`.
    fn of(p: &RandomProblem, terms: &[crate::Term], reach: &[f64], ctx: &Context<'_>) -> Result<Scales, AnalysisError> {
        let slopes: Vec<f64> = terms.iter().zip(reach).map(|(t, z)| t.stiffest(*z)).collect();
        let sys = crate::system_with(p, terms, &slopes);
        let eig = sys.state_eigen(ctx.linalg)?;
        let top = eig.values.iter().map(|l| l.norm()).fold(0.0, f64::max);
        let mut mu = eig.values.iter().map(|l| -l.re).fold(f64::INFINITY, f64::min);
        // a clearance leaves rigid motion inside it: the damping's own rate governs there
        let damping_rate = crate::damping_rate(&sys);
        if !(mu > 1e-9 * top) {
            mu = damping_rate;
        }
        if !(mu > 0.0 && mu.is_finite()) {
            return Err(AnalysisError::Numerical(
                "monte-carlo: no damping acts on some motion of the model, which then never settles".into(),
            ));
        }
        let t_end = 200.0 / mu;
        let dt = (2.0 * std::f64::consts::PI / top.max(1e-12) / 20.0).min(t_end / 1000.0);
        if t_end / dt > 1e8 {
            return Err(AnalysisError::Numerical(format!(
                "monte-carlo: the slowest decay, {mu:.3e} 1/s, beside the highest frequency {top:.3e} rad/s asks \
                 for {:.1e} steps per realization (above 1e8)",
                t_end / dt
            )));
        }
        Ok(Scales { top, t_end, skip: 0.1 * t_end, dt })
    }
}

/// The spacing of sampled white noise times the highest natural frequency: its density
/// $S_0\,\mathrm{sinc}^4(\omega h/2)$ is then within $(0.077)^2/6 = 0.1\%$ of flat up to there.
const NOISE_STEP: f64 = 0.077;

/// A white excitation on a body with its own source: realized by samples, not harmonics.
fn sampled_white(e: &imita_core::model::ExcitationDef) -> bool {
    let flat = match (e.law.spectral_density(0.5), e.law.spectral_density(2.0e3)) {
        (Some(a), Some(b)) => a == b && a > 0.0,
        _ => false,
    };
    e.law.is_random()
        && e.law.band().is_none()
        && flat
        && e.source.is_none()
        && matches!(e.target, imita_core::model::Target::Body { .. })
}

/// A standard normal number (Box-Muller).
fn standard_normal(rng: &mut rand_chacha::ChaCha8Rng) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>();
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

/// One realization's kept window: its time averages and its samples.
struct Realization {
    mean: DVector<f64>,
    cov: DMatrix<f64>,
    vel: DMatrix<f64>,
    /// Variances of the first and the second half of the window.
    halves: (DVector<f64>, DVector<f64>),
    /// The largest |r^T q| (or |r^T v|) each nonlinear law saw.
    reach: Vec<f64>,
    /// The lagged covariances about its own mean, at the problem's lags.
    lagged: Vec<DMatrix<f64>>,
}

/// The lagged covariance `E[(q(t + lag) - m)(q(t) - m)^T]` of the samples `q`.
fn lagged(q: &[DVector<f64>], lag: usize, mean: &DVector<f64>) -> DMatrix<f64> {
    let n = mean.len();
    let (mut acc, mut cnt) = (DMatrix::<f64>::zeros(n, n), 0.0);
    for i in 0..q.len().saturating_sub(lag) {
        acc += (&q[i + lag] - mean) * (&q[i] - mean).transpose();
        cnt += 1.0;
    }
    if cnt > 0.0 {
        acc / cnt
    } else {
        acc
    }
}

fn realize(
    p: &RandomProblem,
    model: &imita_core::model::Model,
    sc: &Scales,
    terms: &[crate::Term],
    rng: &mut rand_chacha::ChaCha8Rng,
    ctx: &Context<'_>,
) -> Result<Realization, AnalysisError> {
    let n = p.system.n();
    let settings = TransientSettings {
        t_end: sc.t_end,
        dt: sc.dt,
        tolerance: 1e-7,
        seed: p.seed,
        terms: p.terms,
        skip: sc.skip,
        max_events: 100_000_000,
        ..TransientSettings::default()
    };
    let top = sc.top;
    let mut dynamics = Dynamics::new_with(model, p.system.clone(), &mut |law: &dyn imita_core::Excitation| {
        let band = law.band().unwrap_or((0.0, 8.0 * top));
        Ok(imita_core::dynamics::realize_in_band(law, band, p.terms, true, rng))
    })?;
    // white noise on a body: independent Gaussian samples, interpolated. A mixing process,
    // where a sum of harmonics would put a few discrete lines into a lightly damped
    // resonance (for a nonlinear model that biases the response, not only its spread).
    let h = NOISE_STEP / top.max(1e-12);
    for e in model.excitations.iter().filter(|e| sampled_white(e)) {
        let Some(f) = dynamics.forcings.iter_mut().find(|f| f.name == e.name) else { continue };
        let s0 = e.law.spectral_density(1.0).unwrap_or(0.0);
        let sd = (2.0 * std::f64::consts::PI * s0 / h).sqrt() * e.scale;
        let count = (sc.t_end / h).ceil() as usize + 3;
        let values: Vec<f64> = (0..count).map(|_| sd * standard_normal(rng)).collect();
        f.harmonics.clear();
        f.sampled = Some(Sampled { start: e.delay - h, step: h, values: std::sync::Arc::new(values) });
    }
    let sampled = dynamics.forcings.iter().any(|f| f.sampled.is_some());
    // sampled noise: newmark steps on the samples' grid (its period error (w h)^2 / 12 is
    // 5e-4 at the top frequency); rk45 would shorten its steps at every kink of the signal
    let settings = if sampled { TransientSettings { dt: h, ..settings } } else { settings };
    let tp = TransientProblem::new(model.clone(), dynamics, settings);
    // stitching carries every harmonic as two states: with many harmonics rk45 is the faster
    let stitch = imita_transient::stitching::Stitching;
    let sol = if sampled {
        // a contact that chatters to rest and holds needs rk45's sticking contacts
        match imita_transient::newmark::Newmark.solve(&tp, ctx) {
            Err(AnalysisError::Unsupported { .. }) => imita_transient::rk45::Rk45.solve(&tp, ctx)?,
            other => other?,
        }
    } else if p.terms <= 16 && stitch.supports(&tp).is_ok() {
        stitch.solve(&tp, ctx)?
    } else {
        imita_transient::rk45::Rk45.solve(&tp, ctx)?
    };
    let first = sol.t.iter().position(|&t| t >= sc.skip).unwrap_or(0);
    let q: Vec<DVector<f64>> = sol.q[first..].to_vec();
    let v: Vec<DVector<f64>> = sol.v[first..].to_vec();
    if q.len() < 4 {
        return Err(AnalysisError::Numerical("monte-carlo: a realization kept fewer than 4 samples".into()));
    }
    let avg = |xs: &[DVector<f64>]| xs.iter().fold(DVector::zeros(n), |a, x| a + x) / xs.len() as f64;
    let cov_about = |xs: &[DVector<f64>], m: &DVector<f64>| {
        xs.iter().fold(DMatrix::zeros(n, n), |a, x| a + (x - m) * (x - m).transpose()) / xs.len() as f64
    };
    let mean = avg(&q);
    let cov = cov_about(&q, &mean);
    let vel = cov_about(&v, &avg(&v));
    let h = q.len() / 2;
    let var_of = |xs: &[DVector<f64>]| {
        let m = avg(xs);
        DVector::from_iterator(
            n,
            (0..n).map(|i| xs.iter().map(|x| (x[i] - m[i]).powi(2)).sum::<f64>() / xs.len() as f64),
        )
    };
    let halves = (var_of(&q[..h]), var_of(&q[h..]));
    let reach = terms
        .iter()
        .map(|t| (if t.on_rate { &v } else { &q }).iter().map(|x| t.row.dot(x).abs()).fold(0.0, f64::max))
        .collect();
    let lagged = p.tau.iter().map(|t| lagged(&q, (t / sc.dt).round() as usize, &mean)).collect();
    Ok(Realization { mean, cov, vel, halves, reach, lagged })
}

/// The ensemble estimate and its 95% interval.
struct Estimate {
    mean: DVector<f64>,
    cov: DMatrix<f64>,
    vel: DMatrix<f64>,
    half: DMatrix<f64>,
    /// Half-width of the 95% interval of each mean.
    mean_half: DVector<f64>,
}

impl Estimate {
    fn of(runs: &[Realization], n: usize) -> Estimate {
        let r = runs.len() as f64;
        let mean = runs.iter().fold(DVector::zeros(n), |a, x| a + &x.mean) / r;
        // each realization's covariance about the ensemble mean
        let about: Vec<DMatrix<f64>> =
            runs.iter().map(|x| &x.cov + (&x.mean - &mean) * (&x.mean - &mean).transpose()).collect();
        let cov = about.iter().fold(DMatrix::zeros(n, n), |a, x| a + x) / r;
        let vel = runs.iter().fold(DMatrix::zeros(n, n), |a, x| a + &x.vel) / r;
        let mut half = DMatrix::zeros(n, n);
        for i in 0..n {
            for j in 0..n {
                let var: f64 = about.iter().map(|x| (x[(i, j)] - cov[(i, j)]).powi(2)).sum::<f64>() / (r - 1.0);
                half[(i, j)] = t975(runs.len() - 1) * (var / r).sqrt();
            }
        }
        let mean_half = DVector::from_iterator(
            n,
            (0..n).map(|i| {
                let var: f64 = runs.iter().map(|x| (x.mean[i] - mean[i]).powi(2)).sum::<f64>() / (r - 1.0);
                t975(runs.len() - 1) * (var / r).sqrt()
            }),
        );
        Estimate { mean, cov, vel, half, mean_half }
    }

    /// The two halves of the kept windows agree within their combined interval (with a
    /// margin of 1.5, so that a settled response passes at well beyond 95%).
    fn settled(&self, runs: &[Realization], n: usize) -> Result<(), AnalysisError> {
        let r = runs.len() as f64;
        for i in 0..n {
            let a: Vec<f64> = runs.iter().map(|x| x.halves.0[i]).collect();
            let b: Vec<f64> = runs.iter().map(|x| x.halves.1[i]).collect();
            let m = |xs: &[f64]| xs.iter().sum::<f64>() / r;
            let s2 = |xs: &[f64], m: f64| xs.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (r - 1.0);
            let (ma, mb) = (m(&a), m(&b));
            let band = 1.5 * t975(runs.len() - 1) * ((s2(&a, ma) + s2(&b, mb)) / r).sqrt();
            if (ma - mb).abs() > band {
                return Err(AnalysisError::Numerical(format!(
                    "monte-carlo: the response did not settle: coordinate {} has variance {ma:.4e} in the first half \
                     of the kept windows and {mb:.4e} in the second (their 95% band is +-{band:.2e})",
                    i + 1
                )));
            }
        }
        Ok(())
    }
}
