//! An evolution strategy with covariance matrix adaptation (CMA-ES, Hansen and
//! Ostermeier; the $(\mu/\mu_w, \lambda)$ form of Hansen's tutorial, arXiv:1604.00772),
//! in the unit cube, asked and told like the other local methods.
//!
//! Each generation samples $\lambda$ points $x_k = m + \sigma B D z_k$,
//! $z_k \sim N(0, I)$, $C = B D^2 B^T$; a point outside the cube is moved onto
//! it and its step $y_k = (x_k - m)/\sigma$ recomputed from the moved point. The
//! $\mu = \lfloor\lambda/2\rfloor$ best set the new mean by the weights
//! $w_i \propto \ln(\mu + \tfrac12) - \ln i$, the evolution paths
//! $$p_\sigma \leftarrow (1 - c_\sigma) p_\sigma + \sqrt{c_\sigma (2 - c_\sigma) \mu_{eff}}\, C^{-1/2} y_w,
//! \qquad p_c \leftarrow (1 - c_c) p_c + h_\sigma \sqrt{c_c (2 - c_c) \mu_{eff}}\, y_w,$$
//! the covariance
//! $C \leftarrow (1 - c_1 - c_\mu) C + c_1 (p_c p_c^T + \delta(h_\sigma) C) + c_\mu \sum_i w_i y_{i:\lambda} y_{i:\lambda}^T$
//! and the step $\sigma \leftarrow \sigma \exp\left(\frac{c_\sigma}{d_\sigma}\left(\frac{\|p_\sigma\|}{E\|N(0,I)\|} - 1\right)\right)$.
//!
//! Its metric is learned from the points, so it works in the function's own
//! directions (a rotated valley, a rotated field of ripples), and a large
//! population averages ripples away: what globex's restarts use it for
//! ([`crate::globex`], step 9). It stops when the steps fall below `xtol`, the
//! best values of the last $10 + \lceil 30 m / \lambda \rceil$ generations
//! and the current ones spread less than `ftol` $(1 + |f|)$, the median of the
//! best values stagnates, the covariance's condition passes $10^{14}$, or after
//! $100 + 150 (m + 3)^2 / \sqrt{\lambda}$ generations.

use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

use crate::space::{key, Stream};

/// The default population of an evolution strategy in `m` dimensions: $4 + \lfloor 3 \ln m \rfloor$.
pub fn default_population(m: usize) -> usize {
    4 + (3.0 * (m.max(1) as f64).ln()).floor() as usize
}

/// The strategy's constants for a dimension and population.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct Constants {
    lambda: usize,
    weights: Vec<f64>,
    mu_eff: f64,
    c_sigma: f64,
    d_sigma: f64,
    c_c: f64,
    c_1: f64,
    c_mu: f64,
    chi_n: f64,
}

impl Constants {
    fn new(n: usize, lambda: usize) -> Constants {
        let nf = n as f64;
        let mu = (lambda / 2).max(1);
        let raw: Vec<f64> = (1..=mu).map(|i| (mu as f64 + 0.5).ln() - (i as f64).ln()).collect();
        let sum: f64 = raw.iter().sum();
        let weights: Vec<f64> = raw.iter().map(|w| w / sum).collect();
        let mu_eff = 1.0 / weights.iter().map(|w| w * w).sum::<f64>();
        let c_sigma = (mu_eff + 2.0) / (nf + mu_eff + 5.0);
        let d_sigma = 1.0 + 2.0 * (((mu_eff - 1.0) / (nf + 1.0)).sqrt() - 1.0).max(0.0) + c_sigma;
        let c_c = (4.0 + mu_eff / nf) / (nf + 4.0 + 2.0 * mu_eff / nf);
        let c_1 = 2.0 / ((nf + 1.3).powi(2) + mu_eff);
        let c_mu = (1.0 - c_1).min(2.0 * (mu_eff - 2.0 + 1.0 / mu_eff) / ((nf + 2.0).powi(2) + mu_eff));
        let chi_n = nf.sqrt() * (1.0 - 1.0 / (4.0 * nf) + 1.0 / (21.0 * nf * nf));
        Constants { lambda, weights, mu_eff, c_sigma, d_sigma, c_c, c_1, c_mu, chi_n }
    }
}

/// The running strategy (unit cube).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Cma {
    k: Constants,
    mean: Vec<f64>,
    sigma: f64,
    /// The covariance (row-major, m x m), its eigenvectors B (columns) and the square
    /// roots D of its eigenvalues.
    c: Vec<f64>,
    b: Vec<f64>,
    d: Vec<f64>,
    p_sigma: Vec<f64>,
    p_c: Vec<f64>,
    generation: usize,
    xtol: f64,
    ftol: f64,
    rng: Stream,
    /// The generation asked and not yet told.
    pending: Vec<Vec<f64>>,
    best: Option<(Vec<f64>, f64)>,
    /// The best value of each generation.
    history: Vec<f64>,
    done: bool,
    /// The covariance lost its definiteness: the strategy cannot go on.
    #[serde(default)]
    broken: bool,
    /// The worst value of the last generation.
    #[serde(default)]
    last_worst: f64,
}

impl Cma {
    /// A strategy from mean `x0` with step `sigma` and population `lambda` (0: the
    /// default), stopping at steps below `xtol` or a value spread below `ftol`; its
    /// random choices come from `seed`.
    pub fn new(x0: Vec<f64>, sigma: f64, lambda: usize, xtol: f64, ftol: f64, seed: u64) -> Cma {
        let n = x0.len();
        let lambda = if lambda == 0 { default_population(n) } else { lambda.max(2) };
        let mut eye = vec![0.0; n * n];
        for i in 0..n {
            eye[i * n + i] = 1.0;
        }
        Cma {
            k: Constants::new(n, lambda),
            best: None,
            mean: x0,
            sigma,
            c: eye.clone(),
            b: eye,
            d: vec![1.0; n],
            p_sigma: vec![0.0; n],
            p_c: vec![0.0; n],
            generation: 0,
            xtol,
            ftol,
            rng: Stream::new(seed),
            pending: vec![],
            history: vec![],
            done: n == 0,
            broken: false,
            last_worst: f64::NAN,
        }
    }

    /// The best point evaluated.
    pub fn best(&self) -> Option<(&[f64], f64)> {
        self.best.as_ref().map(|(x, f)| (x.as_slice(), *f))
    }

    /// The largest standard deviation of the sampling distribution along an axis.
    fn spread(&self) -> f64 {
        let n = self.mean.len();
        self.sigma * (0..n).map(|i| self.c[i * n + i].sqrt()).fold(0.0, f64::max)
    }

    fn normal(&mut self) -> f64 {
        // Box-Muller from two uniforms of the seeded stream
        let u1 = 1.0 - self.rng.uniform();
        let u2 = self.rng.uniform();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }

    /// One point of the sampling distribution, moved onto the cube.
    fn sample(&mut self) -> Vec<f64> {
        let n = self.mean.len();
        let z: Vec<f64> = (0..n).map(|_| self.normal()).collect();
        (0..n)
            .map(|i| {
                let y: f64 = (0..n).map(|j| self.b[i * n + j] * self.d[j] * z[j]).sum();
                (self.mean[i] + self.sigma * y).clamp(0.0, 1.0)
            })
            .collect()
    }

    /// The next generation (unit cube); empty once stopped.
    pub fn ask(&mut self) -> Vec<Vec<f64>> {
        if self.done {
            return vec![];
        }
        if self.pending.is_empty() {
            let mut pts = Vec::with_capacity(self.k.lambda);
            while pts.len() < self.k.lambda {
                // a point moved onto a corner the generation already holds is drawn again
                // (a few times), so that no point is asked twice
                let mut x = self.sample();
                for _ in 0..10 {
                    if !pts.contains(&x) {
                        break;
                    }
                    x = self.sample();
                }
                pts.push(x);
            }
            self.pending = pts;
        }
        self.pending.clone()
    }

    /// Learn the values of the generation last asked (in order; a generation cut short
    /// is dropped, and asked again).
    pub fn tell(&mut self, points: &[Vec<f64>], values: &[f64]) {
        for (x, &f) in points.iter().zip(values) {
            if f.is_finite() && self.best.as_ref().is_none_or(|b| f < b.1) {
                self.best = Some((x.clone(), f));
            }
        }
        if points.len() < self.k.lambda || values.len() < points.len() {
            return;
        }
        self.pending.clear();
        self.update(points, values);
    }

    fn update(&mut self, points: &[Vec<f64>], values: &[f64]) {
        let n = self.mean.len();
        let k = self.k.clone();
        let mut order: Vec<usize> = (0..points.len()).collect();
        order.sort_by(|&a, &b| key(values[a]).total_cmp(&key(values[b])));
        let steps: Vec<Vec<f64>> = order
            .iter()
            .take(k.weights.len())
            .map(|&i| (0..n).map(|j| (points[i][j] - self.mean[j]) / self.sigma).collect())
            .collect();
        let y_w: Vec<f64> = (0..n).map(|j| steps.iter().zip(&k.weights).map(|(y, w)| w * y[j]).sum()).collect();
        for j in 0..n {
            self.mean[j] = (self.mean[j] + self.sigma * y_w[j]).clamp(0.0, 1.0);
        }
        // C^{-1/2} y_w = B D^{-1} B^T y_w
        let bt_y: Vec<f64> =
            (0..n).map(|j| (0..n).map(|i| self.b[i * n + j] * y_w[i]).sum::<f64>() / self.d[j]).collect();
        let inv_sqrt_y: Vec<f64> = (0..n).map(|i| (0..n).map(|j| self.b[i * n + j] * bt_y[j]).sum()).collect();
        let cs = (k.c_sigma * (2.0 - k.c_sigma) * k.mu_eff).sqrt();
        for j in 0..n {
            self.p_sigma[j] = (1.0 - k.c_sigma) * self.p_sigma[j] + cs * inv_sqrt_y[j];
        }
        self.generation += 1;
        let ps_norm = self.p_sigma.iter().map(|v| v * v).sum::<f64>().sqrt();
        let decay = 1.0 - (1.0 - k.c_sigma).powi(2 * self.generation as i32);
        let h_sigma = ps_norm / decay.max(1e-300).sqrt() < (1.4 + 2.0 / (n as f64 + 1.0)) * k.chi_n;
        let cc = (k.c_c * (2.0 - k.c_c) * k.mu_eff).sqrt();
        for j in 0..n {
            self.p_c[j] = (1.0 - k.c_c) * self.p_c[j] + if h_sigma { cc * y_w[j] } else { 0.0 };
        }
        let delta = if h_sigma { 0.0 } else { k.c_c * (2.0 - k.c_c) };
        for r in 0..n {
            for s in 0..=r {
                let rank_mu: f64 = steps.iter().zip(&k.weights).map(|(y, w)| w * y[r] * y[s]).sum();
                let v = (1.0 - k.c_1 - k.c_mu) * self.c[r * n + s]
                    + k.c_1 * (self.p_c[r] * self.p_c[s] + delta * self.c[r * n + s])
                    + k.c_mu * rank_mu;
                self.c[r * n + s] = v;
                self.c[s * n + r] = v;
            }
        }
        self.sigma *= ((k.c_sigma / k.d_sigma) * (ps_norm / k.chi_n - 1.0)).min(1.0).exp();
        self.sigma = self.sigma.min(1.0);
        let fmin = order.first().map(|&i| values[i]).unwrap_or(f64::NAN);
        let fmax = order.last().map(|&i| values[i]).unwrap_or(f64::NAN);
        self.history.push(fmin);
        self.last_worst = fmax;
        self.decompose();
        self.done = self.stop(fmax);
    }

    /// Tighten the stopping tolerances to `xtol` and `ftol` (never looser than they are):
    /// a strategy that stopped by its step or its value spread goes on, one stopped by
    /// stagnation, conditioning or a broken covariance does not. Whether it runs.
    pub fn tighten(&mut self, xtol: f64, ftol: f64) -> bool {
        self.xtol = self.xtol.min(xtol);
        self.ftol = self.ftol.min(ftol);
        if self.done && !self.broken && self.generation > 0 {
            self.done = false;
            self.done = self.stop(self.last_worst);
        }
        !self.done
    }

    /// B and D from C (symmetric eigendecomposition); a covariance that lost its
    /// definiteness to rounding stops the strategy.
    fn decompose(&mut self) {
        let n = self.mean.len();
        let c = DMatrix::from_row_slice(n, n, &self.c);
        let e = c.symmetric_eigen();
        let lo = e.eigenvalues.iter().copied().fold(f64::INFINITY, f64::min);
        if !(lo > 0.0) || !e.eigenvalues.iter().all(|v| v.is_finite()) {
            self.done = true;
            self.broken = true;
            return;
        }
        for i in 0..n {
            self.d[i] = e.eigenvalues[i].sqrt();
            for j in 0..n {
                self.b[i * n + j] = e.eigenvectors[(i, j)];
            }
        }
    }

    fn stop(&self, fmax: f64) -> bool {
        if self.done {
            return true;
        }
        let n = self.mean.len();
        let nf = n as f64;
        let lambda = self.k.lambda as f64;
        let g = self.generation;
        // the steps: every coordinate's standard deviation and the path below xtol
        let pc_max = self.p_c.iter().map(|v| v.abs()).fold(0.0, f64::max);
        if self.spread() < self.xtol && self.sigma * pc_max < self.xtol {
            return true;
        }
        // the values: the recent generations' best and the current spread
        let window = 10 + (30.0 * nf / lambda).ceil() as usize;
        if self.history.len() >= window {
            let recent = &self.history[self.history.len() - window..];
            let hi = recent.iter().copied().map(key).fold(f64::NEG_INFINITY, f64::max).max(key(fmax));
            let lo = recent.iter().copied().map(key).fold(f64::INFINITY, f64::min);
            if hi - lo <= self.ftol * (1.0 + lo.abs()) {
                return true;
            }
        }
        // stagnation: the median of the last 20 generations' best no better than 20 before
        let span = (120.0 + 30.0 * nf / lambda) as usize;
        if g > span && self.history.len() >= 40 {
            let h = &self.history;
            let median = |s: &[f64]| {
                let mut v: Vec<f64> = s.iter().copied().map(key).collect();
                v.sort_by(f64::total_cmp);
                v[v.len() / 2]
            };
            let recent = median(&h[h.len() - 20..]);
            let before = median(&h[h.len() - 40..h.len() - 20]);
            if recent >= before {
                return true;
            }
        }
        let (dmin, dmax) = self.d.iter().fold((f64::INFINITY, 0.0f64), |(a, b), &v| (a.min(v), b.max(v)));
        if dmax * dmax > 1e14 * dmin * dmin {
            return true;
        }
        g as f64 >= 100.0 + 150.0 * (nf + 3.0).powi(2) / lambda.sqrt()
    }
}

impl crate::space::AskTell for Cma {
    fn ask(&mut self) -> Vec<Vec<f64>> {
        Cma::ask(self)
    }
    fn tell(&mut self, points: &[Vec<f64>], values: &[f64]) {
        Cma::tell(self, points, values)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::space::drive as run;
    use nalgebra::DVector;

    /// A rotated ellipsoid of condition 1e6 centred off the middle of the cube: the
    /// strategy learns its axes and reaches 1e-10 in value.
    #[test]
    fn a_rotated_ill_conditioned_ellipsoid_is_solved_to_1e_minus_10() {
        let n = 6;
        // a seeded orthogonal matrix (Gram-Schmidt of a seeded random one)
        let mut s = Stream::new(7);
        let a = DMatrix::from_fn(n, n, |_, _| s.uniform() - 0.5);
        let q = a.qr().q();
        let centre: Vec<f64> = (0..n).map(|i| 0.3 + 0.05 * i as f64).collect();
        let f = |x: &[f64]| {
            let d = DVector::from_fn(n, |i, _| x[i] - centre[i]);
            let y = &q * d;
            (0..n).map(|i| 1e6f64.powf(i as f64 / (n - 1) as f64) * y[i] * y[i]).sum::<f64>()
        };
        let mut cma = Cma::new(vec![0.5; n], 0.2, 0, 1e-12, 1e-14, 3);
        let evals = run(&mut cma, f, 40_000);
        let (_, fb) = cma.best().unwrap();
        assert!(fb < 1e-10, "best {fb} after {evals} evaluations");
    }

    /// The same seed gives the same run; a different one a different run.
    #[test]
    fn runs_are_reproducible_by_seed() {
        let f = |x: &[f64]| x.iter().map(|v| (v - 0.7).powi(2)).sum::<f64>();
        let go = |seed| {
            let mut c = Cma::new(vec![0.2; 3], 0.3, 0, 1e-9, 1e-14, seed);
            run(&mut c, f, 3000);
            c.best().map(|(x, f)| (x.to_vec(), f)).unwrap()
        };
        assert_eq!(go(1), go(1));
        assert_ne!(go(1), go(2));
    }

    /// A cusp, f = |x - c|_2 (minimum 0 at c): stopped at a step of 1e-4, the strategy is
    /// near c only to about that step; tightened, it goes on and reaches 1e-8 of the minimum.
    #[test]
    fn a_strategy_stopped_by_its_step_goes_on_when_tightened() {
        let c0 = [0.31, 0.64, 0.47];
        let f = |x: &[f64]| x.iter().zip(&c0).map(|(a, b)| (a - b).powi(2)).sum::<f64>().sqrt();
        let mut c = Cma::new(vec![0.8; 3], 0.3, 0, 1e-4, 1e-14, 3);
        run(&mut c, f, 100_000);
        let loose = c.best().unwrap().1;
        assert!(c.ask().is_empty() && loose > 1e-7, "stopped at {loose:e}");
        assert!(c.tighten(1e-11, 1e-14), "stopped by its step, it goes on");
        run(&mut c, f, 100_000);
        let tight = c.best().unwrap().1;
        assert!(tight < 1e-8, "tightened: {tight:e} (loose {loose:e})");
        assert!(!c.tighten(1e-3, 1e-3), "a looser tolerance does not restart it");
    }

    /// Every point asked lies in the cube, even from a mean on its corner with a large step.
    #[test]
    fn points_stay_in_the_unit_cube() {
        let mut c = Cma::new(vec![1.0, 0.0], 0.9, 12, 1e-9, 1e-14, 5);
        for _ in 0..30 {
            let pts = c.ask();
            assert!(pts.iter().flatten().all(|v| (0.0..=1.0).contains(v)));
            let vals: Vec<f64> = pts.iter().map(|x| x[0] - x[1]).collect();
            c.tell(&pts, &vals);
        }
    }
}
