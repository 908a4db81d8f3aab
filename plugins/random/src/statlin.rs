//! `statlin`: statistical linearization of the nonlinear links (seed 001, eqs.
//! 2-24). Each law $F$ acting on a link deformation (or its rate) $z = r^T q$ is
//! replaced by the slope that minimizes the mean square error for a Gaussian
//! $z$: $k = E[F(z) z] / \sigma_z^2$ (the scalar case of $C = D_{hz} (\Pi^{-1})^T D_{qq}^{-1}$),
//! with $\sigma_z^2 = r^T D_{qq} r$ from the current linear solution. Polynomial
//! laws give the expectation in closed form (Isserlis' theorem); the others are
//! integrated over the Gaussian density, panel by panel between their
//! breakpoints (Gauss-Legendre). The iteration stops when no dispersion of the
//! coordinates changes by more than `tolerance_percent`.
//!
//! Each linear step is solved by the method the registry predicts fastest
//! (outside an engine: `lyapunov` where it applies, else `spectral`).

use imita_core::random::{RandomProblem, RandomSolution};
use imita_core::{AnalysisError, Context, Link, Solver, Unsupported};
use nalgebra::DVector;

use crate::lyapunov::Lyapunov;
use crate::spectral::Spectral;

/// Statistical linearization.
#[derive(Debug, Clone, Copy, Default)]
pub struct Statlin;

const GL_X: [f64; 8] = [
    -0.960289856497536,
    -0.796666477413627,
    -0.525532409916329,
    -0.183434642495650,
    0.183434642495650,
    0.525532409916329,
    0.796666477413627,
    0.960289856497536,
];
const GL_W: [f64; 8] = [
    0.101228536290376,
    0.222381034453374,
    0.313706645877887,
    0.362683783378362,
    0.362683783378362,
    0.313706645877887,
    0.222381034453374,
    0.101228536290376,
];

/// `E[F(z) z] / sigma^2` for `z ~ N(0, sigma^2)`.
pub fn gaussian_slope(law: &dyn Link, sigma: f64) -> f64 {
    if let Some(k) = law.gaussian_slope(sigma) {
        return k;
    }
    if sigma <= 0.0 {
        return law.slope(0.0);
    }
    let (lo, hi) = (-12.0 * sigma, 12.0 * sigma);
    let mut cuts: Vec<f64> = (0..=96).map(|i| lo + (hi - lo) * i as f64 / 96.0).collect();
    cuts.extend(law.breakpoints().into_iter().filter(|b| *b > lo && *b < hi));
    cuts.sort_by(f64::total_cmp);
    let norm = 1.0 / (sigma * (2.0 * std::f64::consts::PI).sqrt());
    let mut sum = 0.0;
    for p in cuts.windows(2) {
        let (c, h) = (0.5 * (p[0] + p[1]), 0.5 * (p[1] - p[0]));
        for (x, w) in GL_X.iter().zip(GL_W) {
            let z = c + h * x;
            sum += w * h * law.force(z) * z * norm * (-0.5 * z * z / (sigma * sigma)).exp();
        }
    }
    sum / (sigma * sigma)
}

struct Term {
    row: DVector<f64>,
    law: std::sync::Arc<dyn Link>,
    axis: usize,
    link: usize,
    on_rate: bool,
}

impl Solver<RandomProblem> for Statlin {
    fn name(&self) -> &'static str {
        "statlin"
    }

    fn supports(&self, p: &RandomProblem) -> Result<(), Unsupported> {
        if !p.model.links.iter().any(|l| l.is_nonlinear()) {
            return Err(Unsupported("the model has no nonlinear link: a linear method solves it directly".into()));
        }
        for l in &p.model.links {
            for law in [&l.characteristic, &l.damping_characteristic].into_iter().flatten() {
                if law.law.impact().is_some() {
                    return Err(Unsupported(format!(
                        "link {}: impacts are not linearizable (use monte-carlo)",
                        l.name
                    )));
                }
            }
        }
        let mut lin = p.clone();
        lin.linearized = true;
        Lyapunov.supports(&lin).or_else(|_| Spectral.supports(&lin))
    }

    fn accuracy(&self) -> imita_core::Accuracy {
        imita_core::Accuracy::Approximate
    }

    fn solve(&self, p: &RandomProblem, ctx: &Context<'_>) -> Result<RandomSolution, AnalysisError> {
        self.supports(p).map_err(|r| AnalysisError::Unsupported { method: self.name().into(), reason: r.0 })?;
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
        let mut lin = p.clone();
        lin.linearized = true;
        let fallback: &dyn Solver<RandomProblem> = if Lyapunov.supports(&lin).is_ok() { &Lyapunov } else { &Spectral };
        let mut slopes: Vec<f64> = terms.iter().map(|t| t.law.slope_at_zero()).collect();
        let mut history: Vec<f64> = Vec::new();
        let mut previous: Option<DVector<f64>> = None;
        for iteration in 1..=200 {
            // the system with the current equivalent slopes (the assembled one holds the slopes at zero)
            let mut sys = p.system.clone();
            for (t, k) in terms.iter().zip(&slopes) {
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
            lin.system = sys;
            let sol = match ctx.inner {
                Some(choose) => choose.random(&lin, self.name(), ctx)?,
                None => fallback.solve(&lin, ctx)?,
            };
            let diag = sol.dispersion.diagonal();
            history.push(diag.max());
            if let Some(prev) = &previous {
                let change = diag
                    .iter()
                    .zip(prev.iter())
                    .map(|(a, b)| ((a - b) / a.abs().max(f64::MIN_POSITIVE)).abs())
                    .fold(0.0, f64::max);
                if change * 100.0 <= p.tolerance_percent {
                    return Ok(RandomSolution { method: self.name().into(), iterations: iteration, ..sol });
                }
            }
            for (t, k) in terms.iter().zip(slopes.iter_mut()) {
                let d = if t.on_rate {
                    sol.velocity_dispersion.as_ref().unwrap_or(&sol.dispersion)
                } else {
                    &sol.dispersion
                };
                let var = (t.row.transpose() * d * &t.row)[0].max(0.0);
                *k = gaussian_slope(t.law.as_ref(), var.sqrt());
            }
            previous = Some(diag.into_owned());
        }
        Err(AnalysisError::NoConvergence {
            what: format!(
                "statistical linearization after 200 iterations; largest dispersion by iteration: {}",
                history.iter().map(|x| format!("{x:.6e}")).collect::<Vec<_>>().join(", ")
            ),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug)]
    struct NoClosedForm(f64);
    impl Link for NoClosedForm {
        fn kind(&self) -> &str {
            "cubic-numeric"
        }
        fn force(&self, z: f64) -> f64 {
            z + self.0 * z * z * z
        }
        fn slope(&self, z: f64) -> f64 {
            1.0 + 3.0 * self.0 * z * z
        }
        fn breakpoints(&self) -> Vec<f64> {
            vec![]
        }
        fn is_piecewise_linear(&self) -> bool {
            false
        }
    }

    #[test]
    fn numeric_gaussian_expectation_matches_isserlis() {
        for sigma in [1e-3, 0.3, 2.0] {
            let k = gaussian_slope(&NoClosedForm(5.0), sigma);
            let exact = 1.0 + 15.0 * sigma * sigma;
            assert!((k - exact).abs() < 1e-12 * exact, "{k} vs {exact}");
        }
    }
}
