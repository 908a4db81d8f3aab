//! `statlin`: statistical linearization of the nonlinear links (seed 001, eqs.
//! 2-24), with a mean term. Each law $F$ acting on a link deformation (or its rate)
//! $z = r^T q$, Gaussian with mean $\mu_z$ and variance $\sigma_z^2$, is replaced by
//! $$ F(z) \approx F_0 + k (z - \mu_z), \quad F_0 = E[F(z)], \quad
//! k = \frac{E[F(z)(z - \mu_z)]}{\sigma_z^2} = E[F'(z)], $$
//! the fit of least mean square error (the scalar case of
//! $C = D_{hz} (\Pi^{-1})^T D_{qq}^{-1}$). The fluctuation about the mean is the response of
//! the linear system with the slopes $k$; the mean $\bar q$ solves the static balance
//! $E[R(q)] = 0$ of the restoring forces (Newton steps, whose Jacobian is the same
//! equivalent stiffness, since $\partial F_0 / \partial \mu_z = k$). A symmetric law
//! about a zero mean keeps $\bar q = 0$; a one-sided stop or a preloaded spring moves it.
//!
//! Piecewise-linear laws take both expectations in closed form segment by segment,
//! with the normal distribution $\Phi$ and density $\varphi$: on a segment
//! $F = \alpha + \beta z$ over $u = (z - \mu)/\sigma \in [u_a, u_b]$,
//! $E[F\,1] = (\alpha + \beta\mu) I_0 + \beta\sigma I_1$ and
//! $E[F (z-\mu) 1] = \sigma((\alpha + \beta\mu) I_1 + \beta\sigma I_2)$ with
//! $I_0 = \Phi(u_b) - \Phi(u_a)$, $I_1 = \varphi(u_a) - \varphi(u_b)$,
//! $I_2 = I_0 + u_a\varphi(u_a) - u_b\varphi(u_b)$. Polynomial laws about a zero mean use
//! Isserlis' theorem; other laws are integrated over the Gaussian density, panel by
//! panel between their breakpoints (Gauss-Legendre).
//!
//! The iteration starts from the slope at zero where that gives a stationary system,
//! else from the secant slope over the scale of the law's breakpoints (a clearance's
//! slope at zero is 0), and relaxes: each slope moves a fraction of the way to its new
//! value (geometrically, for positive slopes), the fraction halved whenever the
//! residual changes sign or a linear step is not stationary. It stops when every
//! slope and mean force is within `tolerance_percent` of its fixed point and no
//! dispersion changes by more than that.
//!
//! Each linear step is solved by the method the registry predicts fastest
//! (outside an engine: `lyapunov` where it applies, else `spectral`).

use imita_core::random::{RandomProblem, RandomSolution};
use imita_core::{AnalysisError, Context, Link, Solver, Unsupported};
use nalgebra::{DMatrix, DVector};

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

fn phi(u: f64) -> f64 {
    if u.is_infinite() {
        0.0
    } else {
        (-0.5 * u * u).exp() / (2.0 * std::f64::consts::PI).sqrt()
    }
}

/// The standard normal distribution, accurate in both tails (through `erfc`).
pub fn normal_cdf(u: f64) -> f64 {
    0.5 * libm::erfc(-u / std::f64::consts::SQRT_2)
}

/// `(E[F(z)], E[F(z) (z - mu)] / sigma^2)` for `z ~ N(mu, sigma^2)`: the mean force and
/// the equivalent slope of statistical linearization.
pub fn gaussian_moments(law: &dyn Link, mu: f64, sigma: f64) -> (f64, f64) {
    if !(sigma > 0.0) {
        return (law.force(mu), law.slope(mu));
    }
    if law.is_piecewise_linear() {
        return piecewise_moments(law, mu, sigma);
    }
    if mu == 0.0 {
        if let Some(k) = law.gaussian_slope(sigma) {
            return (quadrature(law, mu, sigma, |f, _| f), k);
        }
    }
    let f0 = quadrature(law, mu, sigma, |f, _| f);
    let k = quadrature(law, mu, sigma, |f, d| f * d) / (sigma * sigma);
    (f0, k)
}

/// `E[F(z) z] / sigma^2` for `z ~ N(0, sigma^2)`.
pub fn gaussian_slope(law: &dyn Link, sigma: f64) -> f64 {
    gaussian_moments(law, 0.0, sigma).1
}

/// Exact expectations of a piecewise-linear law, segment by segment.
fn piecewise_moments(law: &dyn Link, mu: f64, sigma: f64) -> (f64, f64) {
    let bps = law.breakpoints();
    let mut edges = vec![f64::NEG_INFINITY];
    edges.extend(bps.iter().copied());
    edges.push(f64::INFINITY);
    let (mut f0, mut fz) = (0.0, 0.0);
    for w in edges.windows(2) {
        let (a, b) = (w[0], w[1]);
        // a point inside the segment, where force and slope describe it
        let inside = match (a.is_finite(), b.is_finite()) {
            (true, true) => 0.5 * (a + b),
            (true, false) => a + 1.0 + a.abs(),
            (false, true) => b - 1.0 - b.abs(),
            (false, false) => 0.0,
        };
        let beta = law.slope(inside);
        let alpha = law.force(inside) - beta * inside;
        let (ua, ub) = ((a - mu) / sigma, (b - mu) / sigma);
        let i0 = normal_cdf(ub) - normal_cdf(ua);
        let i1 = phi(ua) - phi(ub);
        let ua_phi = if ua.is_finite() { ua * phi(ua) } else { 0.0 };
        let ub_phi = if ub.is_finite() { ub * phi(ub) } else { 0.0 };
        let i2 = i0 + ua_phi - ub_phi;
        let level = alpha + beta * mu;
        f0 += level * i0 + beta * sigma * i1;
        fz += sigma * (level * i1 + beta * sigma * i2);
    }
    (f0, fz / (sigma * sigma))
}

/// `E[g(F(z), z - mu)]` over `N(mu, sigma^2)` by Gauss-Legendre panels split at the breakpoints.
fn quadrature(law: &dyn Link, mu: f64, sigma: f64, g: impl Fn(f64, f64) -> f64) -> f64 {
    let (lo, hi) = (mu - 12.0 * sigma, mu + 12.0 * sigma);
    let mut cuts: Vec<f64> = (0..=96).map(|i| lo + (hi - lo) * i as f64 / 96.0).collect();
    cuts.extend(law.breakpoints().into_iter().filter(|b| *b > lo && *b < hi));
    cuts.sort_by(f64::total_cmp);
    let norm = 1.0 / (sigma * (2.0 * std::f64::consts::PI).sqrt());
    let mut sum = 0.0;
    for p in cuts.windows(2) {
        let (c, h) = (0.5 * (p[0] + p[1]), 0.5 * (p[1] - p[0]));
        for (x, w) in GL_X.iter().zip(GL_W) {
            let z = c + h * x;
            let d = z - mu;
            sum += w * h * g(law.force(z), d) * norm * (-0.5 * d * d / (sigma * sigma)).exp();
        }
    }
    sum
}

impl crate::Term {
    /// The slope to start from: the slope at zero, or else the secant over the scale of
    /// the breakpoints (a clearance has no slope at zero), or else the largest tangent.
    fn start(&self) -> f64 {
        let law = self.law.as_ref();
        let k0 = law.slope_at_zero();
        if k0 > 0.0 {
            return k0;
        }
        let bps = law.breakpoints();
        let scale = 2.0 * bps.iter().fold(0.0_f64, |m, b| m.max(b.abs()));
        let scale = if scale > 0.0 { scale } else { 1.0 };
        let secant = 0.5 * ((law.force(scale) - law.force(0.0)) / scale + (law.force(0.0) - law.force(-scale)) / scale);
        if secant > 0.0 {
            return secant;
        }
        bps.iter().flat_map(|b| [law.slope(b - 1e-9 * scale), law.slope(*b)]).fold(k0, f64::max)
    }
}

/// Where the iteration is: slopes, mean forces, the mean, the last linear solution.
struct Iterate {
    slopes: Vec<f64>,
    mean: DVector<f64>,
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
                        "link {}: an impact has no smooth equivalent slope (use monte-carlo)",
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
        let terms = crate::link_terms(p);
        let mut lin = p.clone();
        lin.linearized = true;
        let fallback: &dyn Solver<RandomProblem> = if Lyapunov.supports(&lin).is_ok() { &Lyapunov } else { &Spectral };
        let system_with = |slopes: &[f64]| crate::system_with(p, &terms, slopes);
        let mut solve_linear = |slopes: &[f64]| -> Result<(DMatrix<f64>, RandomSolution), AnalysisError> {
            let sys = system_with(slopes);
            let stiffness = sys.stiffness.clone();
            // a linearized system with an undamped, free or unstable mode has no stationary
            // response: say so, rather than let a linear method fail on it
            let eig = sys.state_eigen(ctx.linalg)?;
            if let Some(l) = eig.values.iter().find(|l| !(-l.re > 1e-12 * l.norm()) || l.norm() == 0.0) {
                return Err(AnalysisError::Numerical(format!(
                    "the linearized system has a mode lambda = {:.4e} {:+.4e} i with no decay: no stationary response",
                    l.re, l.im
                )));
            }
            lin.system = sys;
            let sol = match ctx.inner {
                Some(choose) => choose.random(&lin, self.name(), ctx)?,
                None => fallback.solve(&lin, ctx)?,
            };
            if !sol.dispersion.iter().all(|x| x.is_finite()) {
                return Err(AnalysisError::Numerical("a linearized step has no finite dispersion".into()));
            }
            Ok((stiffness, sol))
        };
        // the start: slopes at zero, else secants over the breakpoints' scale
        let mut it = Iterate { slopes: terms.iter().map(|t| t.law.slope_at_zero()).collect(), mean: DVector::zeros(n) };
        let mut current = solve_linear(&it.slopes);
        if current.is_err() {
            it.slopes = terms.iter().map(crate::Term::start).collect();
            current = solve_linear(&it.slopes);
        }
        let (mut stiffness, mut sol) = current.map_err(|e| {
            AnalysisError::Numerical(format!("statlin: the linearized system at the start is not stationary: {e}"))
        })?;
        let mut alpha = 1.0_f64;
        let mut last_residual: Vec<f64> = vec![0.0; terms.len()];
        let mut history: Vec<f64> = vec![sol.dispersion.diagonal().max()];
        let tol = p.tolerance_percent / 100.0;
        for iteration in 1..=400 {
            // each law's Gaussian moments at the current mean and dispersion
            let vel = sol.velocity_dispersion.clone().unwrap_or_else(|| sol.dispersion.clone());
            let mut targets = Vec::with_capacity(terms.len());
            let mut forces = DVector::zeros(n);
            for (t, k) in terms.iter().zip(&it.slopes) {
                let d = if t.on_rate { &vel } else { &sol.dispersion };
                let sigma = (t.row.transpose() * d * &t.row)[0].max(0.0).sqrt();
                let mu = if t.on_rate { 0.0 } else { t.row.dot(&it.mean) };
                let (f0, kt) = gaussian_moments(t.law.as_ref(), mu, sigma);
                targets.push(kt);
                // the mean restoring force beyond the part the linear system carries
                let carried = if t.on_rate { 0.0 } else { k * mu };
                forces += &t.row * (f0 - carried);
            }
            // the mean balance: stiffness * mean + forces = 0 (a Newton step with the equivalent stiffness)
            let residual_mean = &stiffness * &it.mean + &forces;
            let step = stiffness.clone().lu().solve(&residual_mean).unwrap_or_else(|| DVector::zeros(n));
            let scale = sol.dispersion.diagonal().map(|x| x.max(0.0).sqrt());
            let mean_off =
                step.iter().zip(scale.iter()).map(|(s, d)| s.abs() / d.max(f64::MIN_POSITIVE)).fold(0.0, f64::max);
            let residual: Vec<f64> = targets
                .iter()
                .zip(&it.slopes)
                .map(|(kt, k)| if *kt > 0.0 && *k > 0.0 { (kt / k).ln() } else { (kt - k) / k.abs().max(1e-300) })
                .collect();
            let worst = residual.iter().fold(0.0_f64, |m, r| m.max(r.abs()));
            if worst <= tol && mean_off <= tol && iteration > 1 {
                // a mean at the rounding level of the fluctuation is a zero mean
                let spread = sol.dispersion.diagonal().map(|x| x.max(0.0).sqrt()).max();
                let mean = (it.mean.amax() > 1e-9 * spread).then(|| it.mean.clone());
                return Ok(RandomSolution { method: self.name().into(), iterations: iteration, mean, ..sol });
            }
            // a sign change of any residual: the step overshot, take smaller ones
            if residual.iter().zip(&last_residual).any(|(a, b)| a * b < 0.0) {
                alpha = (alpha * 0.5).max(1.0 / 1024.0);
            }
            last_residual = residual.clone();
            let previous = Iterate { slopes: it.slopes.clone(), mean: it.mean.clone() };
            loop {
                for ((k, kt), k_prev) in it.slopes.iter_mut().zip(&targets).zip(&previous.slopes) {
                    *k = if *kt > 0.0 && *k_prev > 0.0 {
                        k_prev * (kt / k_prev).powf(alpha)
                    } else {
                        k_prev + alpha * (kt - k_prev)
                    };
                }
                it.mean = &previous.mean - &step * alpha;
                match solve_linear(&it.slopes) {
                    Ok((k, s)) => {
                        stiffness = k;
                        sol = s;
                        break;
                    }
                    Err(e) if alpha > 1.0 / 1024.0 => {
                        let _ = e;
                        alpha *= 0.5;
                    }
                    Err(e) => return Err(e),
                }
            }
            history.push(sol.dispersion.diagonal().max());
        }
        let k = history.len();
        Err(AnalysisError::NoConvergence {
            what: format!(
                "statistical linearization after 400 iterations (tolerance {}%): the largest dispersion went {:.6e} -> {:.6e}",
                p.tolerance_percent,
                history[k.saturating_sub(2)],
                history[k - 1]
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

    /// One switch at `s`: slope `a` below it, `b` above it (continuous).
    #[derive(Debug)]
    struct Kink(f64, f64, f64);
    impl Link for Kink {
        fn kind(&self) -> &str {
            "kink"
        }
        fn force(&self, z: f64) -> f64 {
            if z < self.0 {
                self.1 * z
            } else {
                self.1 * self.0 + self.2 * (z - self.0)
            }
        }
        fn slope(&self, z: f64) -> f64 {
            if z < self.0 {
                self.1
            } else {
                self.2
            }
        }
        fn breakpoints(&self) -> Vec<f64> {
            vec![self.0]
        }
        fn is_piecewise_linear(&self) -> bool {
            true
        }
    }

    #[test]
    fn closed_form_piecewise_moments_match_quadrature_about_any_mean() {
        let law = Kink(0.05, 10.0, 400.0);
        for (mu, sigma) in [(0.0, 0.01), (-0.04, 0.03), (0.2, 0.1), (0.05, 1e-3)] {
            let (f0, k) = piecewise_moments(&law, mu, sigma);
            let f0_q = quadrature(&law, mu, sigma, |f, _| f);
            let k_q = quadrature(&law, mu, sigma, |f, d| f * d) / (sigma * sigma);
            assert!((f0 - f0_q).abs() <= 1e-9 * f0_q.abs().max(1e-6), "mean force at {mu}, {sigma}: {f0} vs {f0_q}");
            assert!((k - k_q).abs() <= 1e-9 * k_q.abs(), "slope at {mu}, {sigma}: {k} vs {k_q}");
            // Stein's lemma: the equivalent slope is the mean tangent, 10 P(z < s) + 400 P(z > s)
            let below = normal_cdf((0.05 - mu) / sigma);
            assert!((k - (10.0 * below + 400.0 * (1.0 - below))).abs() <= 1e-12 * k, "{k}");
        }
    }
}
