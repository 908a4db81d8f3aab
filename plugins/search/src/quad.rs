//! Quadratic-model trust-region polishing in the unit cube: the local method
//! Globex can use instead of the sequential simplex. Every iteration asks a
//! batch of points (parallel), so idle cores are not wasted while an extreme
//! is polished.
//!
//! Around the incumbent $x$ with trust radius $r$, a full quadratic
//! $$q(s) = c + g^\top s + \tfrac12 s^\top H s, \qquad y = x + r s,$$
//! is fitted by least squares to the evaluated points with
//! $\lVert s \rVert_\infty \le 2$ (at most $6p$ of them, spread over the
//! distances from $x$), provided there are at least $p = (m+1)(m+2)/2$ and
//! they are well poised; otherwise a batch of design points $x \pm r e_i$,
//! $x + r(e_i + e_j)$ is asked first. The model is minimized over
//! $\lVert s \rVert_\infty \le 1$ within the box (projected gradient from the
//! centre and from the clipped Newton point); the batch holds the model's
//! minimizer and its half step. A batch that improves the incumbent moves it
//! (the radius doubles when the step was long and the model predicted well,
//! halves when it predicted badly); one that does not halves the radius.
//! It converges when the radius falls below `xtol`, or when the model
//! predicts a gain below `ftol (1 + |f|)` and has proved itself (its last
//! step gained 0.5 to 1.5 times the prediction, or it was fitted to a fresh
//! design); it then restarts once at a tenth of the first radius with a
//! fresh model, if the start gained anything.
//!
//! [`Quad::rough`] says when the function is not for a quadratic model (three
//! steps in a row gained less than a tenth of the prediction, none ever half
//! of it): Globex then hands the polishing over to the simplex.

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use crate::space::{dist, key};

/// The running quadratic-model search (unit cube).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Quad {
    x: Vec<f64>,
    f: f64,
    radius: f64,
    xtol: f64,
    ftol: f64,
    /// Evaluated points near the incumbent.
    pts: Vec<(Vec<f64>, f64)>,
    pending: Vec<Vec<f64>>,
    /// Predicted decrease of the last model step (NaN after a design batch).
    predicted: f64,
    /// Whether the last model step reached the trust region's boundary.
    long_step: bool,
    /// Whether the last model step's decrease matched the prediction (ratio 0.5 .. 1.5).
    trusted: bool,
    /// Design batches asked in a row (the fit still failing shrinks the radius).
    designs: usize,
    /// Model steps in a row whose gain fell short of a tenth of the prediction.
    misses: usize,
    /// Whether some model step gained at least half its prediction.
    proven: bool,
    /// Restarts left (a fresh model at a tenth of the first radius once converged).
    restarts: usize,
    /// The first radius.
    radius0: f64,
    /// Value at the last (re)start.
    f_start: f64,
    done: bool,
}

/// The fitted model in scaled coordinates `s = (y - x) / r`.
struct Model {
    g: Vec<f64>,
    h: Vec<Vec<f64>>,
}

impl Model {
    fn value(&self, s: &[f64]) -> f64 {
        let m = s.len();
        let mut v = 0.0;
        for i in 0..m {
            v += self.g[i] * s[i];
            for j in 0..m {
                v += 0.5 * s[i] * self.h[i][j] * s[j];
            }
        }
        v
    }

    fn gradient(&self, s: &[f64]) -> Vec<f64> {
        (0..s.len()).map(|i| self.g[i] + (0..s.len()).map(|j| self.h[i][j] * s[j]).sum::<f64>()).collect()
    }

    /// The least of the model over `lo <= s <= hi` (projected gradient from two starts).
    fn minimize(&self, lo: &[f64], hi: &[f64]) -> Vec<f64> {
        let m = lo.len();
        let clip = |s: Vec<f64>| -> Vec<f64> { s.iter().enumerate().map(|(i, v)| v.clamp(lo[i], hi[i])).collect() };
        let frob = self.h.iter().flatten().map(|v| v * v).sum::<f64>().sqrt().max(1e-12);
        let mut starts = vec![vec![0.0; m]];
        let hm = DMatrix::from_fn(m, m, |i, j| self.h[i][j]);
        if let Some(newton) = hm.lu().solve(&DVector::from_vec(self.g.clone())) {
            if newton.iter().all(|v| v.is_finite()) {
                starts.push(clip(newton.iter().map(|v| -v).collect()));
            }
        }
        let mut best: Option<(Vec<f64>, f64)> = None;
        for s0 in starts {
            let mut s = s0;
            // a plain gradient step 1/L (L >= the spectral norm); steepest descent when H ~ 0
            let step = 1.0 / frob.max(self.g.iter().map(|v| v.abs()).fold(0.0, f64::max));
            for _ in 0..200 {
                let gr = self.gradient(&s);
                let next = clip(s.iter().zip(&gr).map(|(v, d)| v - step * d).collect());
                let moved = next.iter().zip(&s).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
                s = next;
                if moved < 1e-10 {
                    break;
                }
            }
            let v = self.value(&s);
            if best.as_ref().is_none_or(|b| v < b.1) {
                best = Some((s, v));
            }
        }
        best.map(|b| b.0).unwrap_or_else(|| vec![0.0; m])
    }
}

/// Least-squares quadratic through `points` in the scaled coordinates
/// `s = (y - x) / r` (values relative to `f_ref`); None when there are fewer
/// than `(m+1)(m+2)/2` or they are badly poised.
fn fit(points: &[&(Vec<f64>, f64)], x: &[f64], r: f64, f_ref: f64) -> Option<Model> {
    let m = x.len();
    let p = terms(m);
    if points.len() < p {
        return None;
    }
    let row = |s: &[f64]| -> Vec<f64> {
        let mut row = Vec::with_capacity(p);
        row.push(1.0);
        row.extend_from_slice(s);
        for i in 0..m {
            for j in i..m {
                row.push(if i == j { 0.5 * s[i] * s[i] } else { s[i] * s[j] });
            }
        }
        row
    };
    let rows: Vec<Vec<f64>> =
        points.iter().map(|(y, _)| row(&y.iter().zip(x).map(|(a, b)| (a - b) / r).collect::<Vec<_>>())).collect();
    let a = DMatrix::from_fn(rows.len(), p, |i, j| rows[i][j]);
    let b = DVector::from_iterator(points.len(), points.iter().map(|(_, f)| f - f_ref));
    let svd = a.svd(true, true);
    let (smax, smin) = svd.singular_values.iter().fold((0.0f64, f64::INFINITY), |(hi, lo), &v| (hi.max(v), lo.min(v)));
    if !(smin > 1e-6 * smax) {
        return None;
    }
    let c = svd.solve(&b, 0.0).ok()?;
    if c.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let g = c.as_slice()[1..=m].to_vec();
    let mut h = vec![vec![0.0; m]; m];
    let mut k = 1 + m;
    for i in 0..m {
        for j in i..m {
            h[i][j] = c[k];
            h[j][i] = c[k];
            k += 1;
        }
    }
    Some(Model { g, h })
}

/// The least of a quadratic fitted by least squares to `points` over the
/// whole unit cube (a response surface of a planned experiment); None when
/// the points cannot carry a quadratic (too few, badly poised).
pub fn surface_minimizer(points: &[(Vec<f64>, f64)]) -> Option<Vec<f64>> {
    let m = points.first()?.0.len();
    let chosen = thin(points.iter().filter(|(_, f)| f.is_finite()).collect(), 6 * terms(m));
    let centre = vec![0.5; m];
    let model = fit(&chosen, &centre, 0.5, 0.0)?;
    let s = model.minimize(&vec![-1.0; m], &vec![1.0; m]);
    Some(s.iter().map(|v| (0.5 + 0.5 * v).clamp(0.0, 1.0)).collect())
}

/// At most `cap` of `points`, every k-th in their order (all when there are few).
fn thin(points: Vec<&(Vec<f64>, f64)>, cap: usize) -> Vec<&(Vec<f64>, f64)> {
    let n = points.len();
    if n <= cap {
        return points;
    }
    (0..cap).map(|i| points[i * n / cap]).collect()
}

fn terms(m: usize) -> usize {
    (m + 1) * (m + 2) / 2
}

impl Quad {
    /// A search from unit point `x0` of value `f0` (NaN if unknown) with trust
    /// radius `radius`; `history` may hold points already evaluated nearby.
    pub fn new(x0: Vec<f64>, f0: f64, radius: f64, xtol: f64, ftol: f64, history: Vec<(Vec<f64>, f64)>) -> Quad {
        let mut pts: Vec<(Vec<f64>, f64)> = history.into_iter().filter(|(_, f)| f.is_finite()).collect();
        if f0.is_finite() {
            pts.push((x0.clone(), f0));
        }
        let mut q = Quad {
            x: x0,
            f: f0,
            radius: radius.max(xtol),
            xtol,
            ftol,
            pts,
            pending: vec![],
            predicted: f64::NAN,
            long_step: false,
            trusted: false,
            designs: 0,
            misses: 0,
            proven: false,
            restarts: 1,
            radius0: radius.max(xtol),
            f_start: f0,
            done: false,
        };
        if f0.is_nan() {
            q.pending = vec![q.x.clone()];
        }
        q
    }

    /// The best point so far.
    pub fn best(&self) -> Option<(&[f64], f64)> {
        Some((self.x.as_slice(), self.f))
    }

    /// Whether the function looks rough to the model: three steps in a row
    /// gained less than a tenth of their prediction, and no step ever gained
    /// half of it (a smooth function's model proves itself within a few steps).
    pub fn rough(&self) -> bool {
        self.misses >= 3 && !self.proven
    }

    /// The points the model is fitted to: within twice the radius, at most `6 p` spread over the distances.
    fn near(&self) -> Vec<&(Vec<f64>, f64)> {
        let mut near: Vec<(f64, &(Vec<f64>, f64))> =
            self.pts.iter().map(|p| (dist(&p.0, &self.x), p)).filter(|(d, _)| *d <= 2.0 * self.radius).collect();
        near.sort_by(|a, b| a.0.total_cmp(&b.0));
        // ordered by distance, so the thinning keeps the region's spread (its far points carry the trend)
        thin(near.into_iter().map(|(_, p)| p).collect(), 6 * terms(self.x.len()))
    }

    /// Fit the quadratic to the points near the incumbent; None when too few or badly poised.
    fn fit(&self) -> Option<Model> {
        fit(&self.near(), &self.x, self.radius, self.f)
    }

    /// The interpolation design around the incumbent: `x +- r e_i`, `x + r (e_i + e_j)`.
    fn design(&self) -> Vec<Vec<f64>> {
        let m = self.x.len();
        let r = self.radius;
        let at = |d: &[(usize, f64)]| -> Vec<f64> {
            let mut y = self.x.clone();
            for &(i, s) in d {
                // where the box ends, half the step inward (distinct from the -s point,
                // and every design point stays within 2r of any other)
                let v = y[i] + s * r;
                y[i] = if (0.0..=1.0).contains(&v) { v } else { (y[i] - 0.5 * s * r).clamp(0.0, 1.0) };
            }
            y
        };
        let mut out = Vec::new();
        for i in 0..m {
            out.push(at(&[(i, 1.0)]));
            out.push(at(&[(i, -1.0)]));
        }
        for i in 0..m {
            for j in i + 1..m {
                out.push(at(&[(i, 1.0), (j, 1.0)]));
            }
        }
        out
    }

    /// Converged: restart once with a fresh model if this start gained anything, else stop.
    fn finish(&mut self) -> Vec<Vec<f64>> {
        let gained = key(self.f_start) - key(self.f) > self.ftol * (1.0 + self.f.abs()) || self.f_start.is_nan();
        if self.restarts > 0 && gained {
            self.restarts -= 1;
            self.radius = 0.1 * self.radius0;
            self.f_start = self.f;
            self.trusted = false;
            self.designs = 0;
            let x = self.x.clone();
            let keep = 2.0 * self.radius;
            self.pts.retain(|(y, _)| dist(y, &x) <= keep);
            return self.ask();
        }
        self.done = true;
        vec![]
    }

    /// The next points to evaluate (unit cube); empty when done.
    pub fn ask(&mut self) -> Vec<Vec<f64>> {
        if self.done {
            return vec![];
        }
        if !self.pending.is_empty() {
            return self.pending.clone();
        }
        if self.radius < self.xtol {
            return self.finish();
        }
        let m = self.x.len();
        match self.fit() {
            None => {
                if self.designs >= 2 {
                    self.designs = 0;
                    self.radius *= 0.5;
                    return self.ask();
                }
                self.designs += 1;
                self.predicted = f64::NAN;
                self.pending = self.design();
            }
            Some(model) => {
                let lo: Vec<f64> = (0..m).map(|i| (-self.x[i] / self.radius).max(-1.0)).collect();
                let hi: Vec<f64> = (0..m).map(|i| ((1.0 - self.x[i]) / self.radius).min(1.0)).collect();
                let s = model.minimize(&lo, &hi);
                let predicted = -model.value(&s);
                let tiny = self.ftol * (1.0 + self.f.abs());
                let len = s.iter().map(|v| v.abs()).fold(0.0, f64::max);
                if predicted <= tiny || len < 1e-12 {
                    // the model sees nothing to gain: stop if it has proved itself, else look closer
                    // (a model fitted right after a design batch has proved itself too)
                    if self.trusted || self.designs > 0 || self.radius <= 1e3 * self.xtol {
                        return self.finish();
                    }
                    self.radius *= 0.5;
                    return self.ask();
                }
                self.designs = 0;
                self.predicted = predicted;
                self.long_step = len > 0.9;
                let y = |t: f64| -> Vec<f64> {
                    (0..m).map(|i| (self.x[i] + t * self.radius * s[i]).clamp(0.0, 1.0)).collect()
                };
                self.pending = vec![y(1.0), y(0.5)];
            }
        }
        self.pending.clone()
    }

    /// Learn the values of the points last asked (in order).
    pub fn tell(&mut self, points: &[Vec<f64>], values: &[f64]) {
        self.pending.clear();
        let got: Vec<(Vec<f64>, f64)> = points.iter().cloned().zip(values.iter().copied()).collect();
        if self.f.is_nan() {
            if let Some((y, v)) = got.first() {
                self.x = y.clone();
                self.f = *v;
            }
        }
        let before = self.f;
        for (y, v) in &got {
            if key(*v) < key(self.f) {
                self.x = y.clone();
                self.f = *v;
            }
        }
        self.pts.extend(got.into_iter().filter(|(_, v)| v.is_finite()));
        if self.predicted.is_nan() {
            return; // a design batch: fit next
        }
        let actual = key(before) - key(self.f);
        let ratio = actual / self.predicted;
        self.trusted = (0.5..=1.5).contains(&ratio);
        self.misses = if ratio < 0.1 { self.misses + 1 } else { 0 };
        self.proven |= ratio >= 0.5;
        if actual > 0.0 {
            if ratio > 0.75 && self.long_step {
                self.radius = (2.0 * self.radius).min(0.5);
            } else if ratio < 0.1 {
                self.radius *= 0.5;
            }
        } else {
            self.radius *= 0.5;
        }
        // forget points far outside the region of interest
        let keep = 8.0 * self.radius;
        let x = self.x.clone();
        self.pts.retain(|(y, _)| dist(y, &x) <= keep);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(f: &dyn Fn(&[f64]) -> f64, x0: Vec<f64>, radius: f64) -> (Vec<f64>, f64, usize, usize) {
        let mut q = Quad::new(x0, f64::NAN, radius, 1e-9, 1e-12, vec![]);
        let (mut evals, mut batches) = (0, 0);
        loop {
            assert!(!q.rough(), "a smooth function judged rough");
            let pts = q.ask();
            if pts.is_empty() {
                break;
            }
            let vals: Vec<f64> = pts.iter().map(|p| f(p)).collect();
            evals += pts.len();
            batches += 1;
            q.tell(&pts, &vals);
            assert!(evals < 5000, "no convergence");
        }
        let (x, v) = q.best().unwrap();
        (x.to_vec(), v, evals, batches)
    }

    #[test]
    fn a_quadratic_is_minimized_in_a_few_batches() {
        let f = |x: &[f64]| {
            (x[0] - 0.3).powi(2)
                + 2.0 * (x[1] - 0.6).powi(2)
                + (x[2] - 0.45).powi(2)
                + 0.5 * (x[0] - 0.3) * (x[1] - 0.6)
        };
        let (x, v, evals, batches) = run(&f, vec![0.5, 0.5, 0.5], 0.1);
        assert!((x[0] - 0.3).abs() < 1e-6 && (x[1] - 0.6).abs() < 1e-6 && (x[2] - 0.45).abs() < 1e-6, "{x:?}");
        assert!(v < 1e-12, "{v}");
        assert!(evals < 60 && batches < 15, "{evals} evaluations in {batches} batches");
    }

    #[test]
    fn the_box_holds_the_minimizer_of_a_quadratic_centred_outside() {
        let f = |x: &[f64]| (x[0] - 1.3).powi(2) + (x[1] - 0.4).powi(2);
        let (x, _, _, _) = run(&f, vec![0.7, 0.5], 0.1);
        assert!((x[0] - 1.0).abs() < 1e-12 && (x[1] - 0.4).abs() < 1e-6, "{x:?}");
    }

    #[test]
    fn rosenbrocks_valley_is_followed_to_its_end() {
        // the valley scaled into the unit cube: u in [0, 1]^2 -> x = 4u - 2
        let f = |u: &[f64]| {
            let (a, b) = (4.0 * u[0] - 2.0, 4.0 * u[1] - 2.0);
            100.0 * (b - a * a).powi(2) + (1.0 - a).powi(2)
        };
        let (x, v, evals, _) = run(&f, vec![0.3, 0.6], 0.05);
        assert!(v < 1e-10 && (x[0] - 0.75).abs() < 1e-5 && (x[1] - 0.75).abs() < 1e-5, "{x:?} {v} after {evals}");
    }

    #[test]
    fn a_discontinuous_function_is_judged_rough_and_a_smooth_one_is_not() {
        // a staircase with seeded jumps: no quadratic predicts it at any scale
        let f = |x: &[f64]| {
            let cell: u64 =
                x.iter().map(|v| (v * 1e4).floor() as u64).fold(17, |h, c| h.wrapping_mul(31).wrapping_add(c));
            let jump = (cell.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 40) as f64 / (1u64 << 24) as f64;
            x.iter().map(|v| (v - 0.4).powi(2)).sum::<f64>() + 0.5 * jump
        };
        let mut q = Quad::new(vec![0.6, 0.6, 0.6], f64::NAN, 0.1, 1e-9, 1e-12, vec![]);
        let mut evals = 0;
        while !q.rough() {
            let pts = q.ask();
            assert!(!pts.is_empty() && evals < 500, "never judged rough ({evals} evaluations)");
            let vals: Vec<f64> = pts.iter().map(|p| f(p)).collect();
            evals += pts.len();
            q.tell(&pts, &vals);
        }
    }

    #[test]
    fn the_response_surface_sees_a_bowl_through_its_ripples() {
        // a bowl centred at (0.3, 0.7, 0.55) under ripples of a tenth of its depth, on seeded uniform points
        let c = [0.3, 0.7, 0.55];
        let f = |x: &[f64]| {
            x.iter().zip(&c).map(|(v, c)| (v - c).powi(2) + 0.02 * (1.0 - (40.0 * (v - c)).cos())).sum::<f64>()
        };
        let mut rng = crate::space::Stream::new(7);
        let pts: Vec<(Vec<f64>, f64)> = (0..120)
            .map(|_| {
                let x: Vec<f64> = (0..3).map(|_| rng.uniform()).collect();
                let v = f(&x);
                (x, v)
            })
            .collect();
        let u = surface_minimizer(&pts).unwrap();
        for (ui, ci) in u.iter().zip(&c) {
            assert!((ui - ci).abs() < 0.05, "{u:?}");
        }
        // too few points for a quadratic in 3 dimensions (10 terms)
        assert!(surface_minimizer(&pts[..9]).is_none());
    }
}
