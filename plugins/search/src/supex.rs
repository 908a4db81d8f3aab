//! `supex`: bounded derivative-free local search, the Nelder-Mead simplex in
//! the unit cube with every trial point projected onto the box.
//!
//! Coefficients: reflection $\alpha = 1$, expansion $\gamma = 2$, contraction
//! $\rho = 1/2$, shrink $\sigma = 1/2$. It stops when the simplex is smaller
//! than `xtol` (unit max-norm) and its values differ by at most
//! `ftol (1 + |f_best|)`, then restarts once from the best vertex with a
//! fresh simplex (Nelder-Mead can stall on a degenerate simplex) and ends
//! when a restart no longer improves. Undefined values (NaN) are worse than
//! any value. Used standalone (from a seeded random point) and by Globex to polish
//! each extreme.

use imita_core::{AnalysisError, Bounds, Extreme, Regions, SearchState, Searcher};
use serde::{Deserialize, Serialize};

use crate::space::{from_json, key, to_json, Space};

/// Settings of the simplex search.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SupexParams {
    /// Initial simplex edge (unit cube).
    pub step: f64,
    /// Simplex size at convergence (unit cube).
    pub xtol: f64,
    /// Relative spread of values at convergence.
    pub ftol: f64,
    /// Restarts after the first convergence (each with a simplex of a tenth of the last edge).
    pub restarts: usize,
}

impl crate::space::Settings for SupexParams {
    fn check(&self) -> Result<(), String> {
        use crate::space::in_range;
        in_range("step", self.step, 0.0, true, 1.0)?;
        in_range("xtol", self.xtol, 0.0, true, 1.0)?;
        in_range("ftol", self.ftol, 0.0, false, 1.0)?;
        in_range("restarts", self.restarts as f64, 0.0, false, 10_000.0)
    }
}

impl Default for SupexParams {
    fn default() -> Self {
        SupexParams { step: 0.25, xtol: 1e-8, ftol: 1e-12, restarts: 3 }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
enum Step {
    /// Waiting for the vertices of a new simplex.
    Init,
    /// Waiting for the reflected point.
    Reflect,
    /// Waiting for the expanded point (the reflected one and its value kept).
    Expand,
    /// Waiting for the contracted point.
    Contract,
    /// Waiting for the shrunk vertices.
    Shrink,
    /// Finished.
    Done,
}

/// The running simplex (unit cube).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Simplex {
    params: SupexParams,
    /// Vertices and values.
    v: Vec<(Vec<f64>, f64)>,
    step: Step,
    /// The reflected point and its value, while expanding or contracting.
    r: Option<(Vec<f64>, f64)>,
    centroid: Vec<f64>,
    /// The edge of the current simplex (for restarts).
    edge: f64,
    restarts_left: usize,
    /// Best value at the last restart.
    best_at_restart: f64,
    /// Points asked and not yet told.
    pending: Vec<Vec<f64>>,
}

fn clamp01(x: Vec<f64>) -> Vec<f64> {
    x.into_iter().map(|v| v.clamp(0.0, 1.0)).collect()
}

impl Simplex {
    /// A simplex around unit point `x0` whose value `f0` is known (or NaN if not).
    pub fn new(x0: Vec<f64>, f0: f64, params: SupexParams) -> Simplex {
        let mut s = Simplex {
            params,
            v: vec![],
            step: Step::Init,
            r: None,
            centroid: vec![],
            edge: params.step,
            restarts_left: params.restarts,
            best_at_restart: f64::INFINITY,
            pending: vec![],
        };
        s.begin(x0, f0);
        s
    }

    fn begin(&mut self, x0: Vec<f64>, f0: f64) {
        let m = x0.len();
        let mut pts = Vec::with_capacity(m + 1);
        for i in 0..m {
            let mut x = x0.clone();
            // step inward if the edge would leave the box
            x[i] = if x0[i] + self.edge <= 1.0 { x0[i] + self.edge } else { x0[i] - self.edge };
            pts.push(clamp01(x));
        }
        if f0.is_nan() {
            pts.insert(0, x0);
            self.v.clear();
        } else {
            self.v = vec![(x0, f0)];
        }
        self.pending = pts;
        self.step = Step::Init;
    }

    /// The best vertex.
    pub fn best(&self) -> Option<(&[f64], f64)> {
        self.v.iter().min_by(|a, b| key(a.1).total_cmp(&key(b.1))).map(|(x, f)| (x.as_slice(), *f))
    }

    /// Whether it has finished.
    pub fn done(&self) -> bool {
        self.step == Step::Done
    }

    fn sort(&mut self) {
        self.v.sort_by(|a, b| key(a.1).total_cmp(&key(b.1)));
    }

    fn converged(&self) -> bool {
        let (b, fb) = (&self.v[0].0, self.v[0].1);
        let size = self.v.iter().map(|(x, _)| crate::space::dist(x, b)).fold(0.0, f64::max);
        let spread = key(self.v.last().map(|x| x.1).unwrap_or(fb)) - key(fb);
        size <= self.params.xtol || (spread <= self.params.ftol * (1.0 + fb.abs()) && size <= 1e3 * self.params.xtol)
    }

    /// The next points to evaluate (unit cube); empty when done.
    pub fn ask(&mut self) -> Vec<Vec<f64>> {
        if self.step == Step::Done {
            return vec![];
        }
        if self.pending.is_empty() {
            self.next();
        }
        self.pending.clone()
    }

    /// Plan the next move after all pending values are known.
    fn next(&mut self) {
        self.sort();
        if self.converged() {
            let fb = self.v[0].1;
            if self.restarts_left > 0 && key(fb) < key(self.best_at_restart) - self.params.ftol * (1.0 + fb.abs()) {
                self.restarts_left -= 1;
                self.best_at_restart = fb;
                self.edge = (self.edge * 0.1).max(10.0 * self.params.xtol);
                let (x0, f0) = self.v[0].clone();
                self.begin(x0, f0);
                return;
            }
            self.step = Step::Done;
            return;
        }
        let m = self.v.len() - 1;
        let mut c = vec![0.0; self.v[0].0.len()];
        for (x, _) in &self.v[..m] {
            for (ci, xi) in c.iter_mut().zip(x) {
                *ci += xi / m as f64;
            }
        }
        let worst = &self.v[m].0;
        let r: Vec<f64> = c.iter().zip(worst).map(|(c, w)| c + (c - w)).collect();
        self.centroid = c;
        self.pending = vec![clamp01(r)];
        self.step = Step::Reflect;
    }

    /// Learn the values of the points last asked (in order).
    pub fn tell(&mut self, points: &[Vec<f64>], values: &[f64]) {
        let got: Vec<(Vec<f64>, f64)> = points.iter().cloned().zip(values.iter().copied()).collect();
        self.pending.clear();
        if got.is_empty() {
            return;
        }
        let m = self.v.len().saturating_sub(1);
        match self.step {
            Step::Init => {
                self.v.extend(got);
            }
            Step::Shrink => {
                self.v.truncate(1);
                self.v.extend(got);
            }
            Step::Reflect => {
                let (r, fr) = got[0].clone();
                let (f0, fsw, fw) = (key(self.v[0].1), key(self.v[m - 1].1), key(self.v[m].1));
                if key(fr) < f0 {
                    let e: Vec<f64> = self.centroid.iter().zip(&r).map(|(c, r)| c + 2.0 * (r - c)).collect();
                    self.r = Some((r, fr));
                    self.pending = vec![clamp01(e)];
                    self.step = Step::Expand;
                } else if key(fr) < fsw {
                    self.v[m] = (r, fr);
                } else {
                    let toward = if key(fr) < fw { &r } else { &self.v[m].0 };
                    let k: Vec<f64> = self.centroid.iter().zip(toward).map(|(c, t)| c + 0.5 * (t - c)).collect();
                    self.r = Some((r, fr));
                    self.pending = vec![clamp01(k)];
                    self.step = Step::Contract;
                }
            }
            Step::Expand => {
                let (e, fe) = got[0].clone();
                let (r, fr) = self.r.take().expect("reflected point kept");
                self.v[m] = if key(fe) < key(fr) { (e, fe) } else { (r, fr) };
            }
            Step::Contract => {
                let (k, fk) = got[0].clone();
                let (_, fr) = self.r.take().expect("reflected point kept");
                if key(fk) < key(fr).min(key(self.v[m].1)) {
                    self.v[m] = (k, fk);
                } else {
                    let best = self.v[0].0.clone();
                    self.pending = self.v[1..]
                        .iter()
                        .map(|(x, _)| clamp01(x.iter().zip(&best).map(|(x, b)| b + 0.5 * (x - b)).collect()))
                        .collect();
                    self.step = Step::Shrink;
                    return;
                }
            }
            Step::Done => {}
        }
        if self.pending.is_empty() && self.step != Step::Done {
            self.step = Step::Reflect; // planned at the next ask
        }
    }
}

/// A standalone Supex search: the simplex with its restarts, then the check of its
/// best point by probes ([`Probe`]).
#[derive(Debug, Clone, Serialize, Deserialize)]
struct SupexState {
    space: Space,
    simplex: Simplex,
    /// The check under way or made (after the simplex has converged).
    #[serde(default)]
    probe: Option<Probe>,
    /// The simplex size at convergence: the probes' final step.
    #[serde(default = "default_xtol")]
    xtol: f64,
}

fn default_xtol() -> f64 {
    SupexParams::default().xtol
}

impl SearchState for SupexState {
    fn ask(&mut self) -> Vec<Vec<f64>> {
        if self.probe.is_none() {
            let pts = self.simplex.ask();
            if !pts.is_empty() {
                return pts.iter().map(|u| self.space.user(u)).collect();
            }
            match self.simplex.best() {
                Some((x, f)) if f.is_finite() => {
                    self.probe = Some(Probe::new(x.to_vec(), f, self.xtol, 20.max(self.space.dim())));
                }
                _ => return vec![],
            }
        }
        let pts = self.probe.as_mut().map(Probe::ask).unwrap_or_default();
        pts.iter().map(|u| self.space.user(u)).collect()
    }
    fn tell(&mut self, points: &[Vec<f64>], values: &[f64]) {
        let units: Vec<Vec<f64>> = points.iter().map(|x| self.space.unit(x)).collect();
        match &mut self.probe {
            Some(p) => p.tell(&units, values),
            None => self.simplex.tell(&units, values),
        }
    }
    fn extremes(&self) -> Vec<Extreme> {
        match (&self.probe, self.simplex.best()) {
            (Some(p), _) => {
                let (x, f) = p.best();
                let x = self.space.user(x);
                match p.outcome() {
                    Some(Ok(())) => vec![Extreme::converged(x, f)],
                    Some(Err(why)) => vec![Extreme::unconverged(x, f, why)],
                    None => vec![Extreme::unconverged(x, f, "the search stopped before the check by probes ended")],
                }
            }
            (None, Some((x, f))) if f.is_finite() => {
                vec![Extreme::unconverged(self.space.user(x), f, "the search stopped before the simplex converged")]
            }
            _ => vec![],
        }
    }
    fn regions(&self) -> Regions {
        Regions::default()
    }
    fn checkpoint(&self) -> Result<String, AnalysisError> {
        to_json(self)
    }
}

/// The registered Supex searcher.
#[derive(Debug, Clone, Copy, Default)]
pub struct Supex {
    /// Its settings.
    pub params: SupexParams,
}

impl Searcher for Supex {
    fn name(&self) -> &'static str {
        "supex"
    }
    fn start(&self, bounds: &Bounds, _extremes: usize, seed: u64) -> Result<Box<dyn SearchState>, AnalysisError> {
        let space = Space::new(bounds)?;
        // a seeded start: the box centre would favour functions centred on their minimum
        let mut rng = crate::space::Stream::new(seed);
        let x0 = (0..space.dim()).map(|_| rng.uniform()).collect();
        Ok(Box::new(SupexState {
            space,
            simplex: Simplex::new(x0, f64::NAN, self.params),
            probe: None,
            xtol: self.params.xtol,
        }))
    }
    /// Start from the best point of the history.
    fn start_from(
        &self,
        bounds: &Bounds,
        extremes: usize,
        seed: u64,
        history: &[(Vec<f64>, f64)],
    ) -> Result<Box<dyn SearchState>, AnalysisError> {
        let Some((x, f)) = history.iter().filter(|(_, f)| f.is_finite()).min_by(|a, b| a.1.total_cmp(&b.1)) else {
            return self.start(bounds, extremes, seed);
        };
        let space = Space::new(bounds)?;
        let x0 = space.unit(x);
        Ok(Box::new(SupexState {
            space,
            simplex: Simplex::new(x0, *f, self.params),
            probe: None,
            xtol: self.params.xtol,
        }))
    }
    fn resume(&self, checkpoint: &str) -> Result<Box<dyn SearchState>, AnalysisError> {
        Ok(Box::new(from_json::<SupexState>(checkpoint)?))
    }
    fn set(&mut self, key: &str, value: f64) -> Result<(), String> {
        crate::space::set_field(&mut self.params, key, value)
    }
}

impl crate::space::AskTell for Simplex {
    fn ask(&mut self) -> Vec<Vec<f64>> {
        Simplex::ask(self)
    }
    fn tell(&mut self, points: &[Vec<f64>], values: &[f64]) {
        Simplex::tell(self, points, values)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::space::drive as run;

    #[test]
    fn finds_the_minimum_of_a_rotated_quadratic_to_high_accuracy() {
        let f = |x: &[f64]| {
            let (a, b) = (x[0] - 0.3, x[1] - 0.7);
            (a + 0.5 * b).powi(2) + 10.0 * (b - 0.2 * a).powi(2) + 1.0
        };
        let mut s = Simplex::new(vec![0.5, 0.5], f64::NAN, SupexParams::default());
        let evals = run(&mut s, f, 5000);
        let (x, v) = s.best().unwrap();
        assert!(s.done(), "not finished in {evals}");
        assert!((x[0] - 0.3).abs() < 1e-6 && (x[1] - 0.7).abs() < 1e-6, "{x:?}");
        assert!((v - 1.0).abs() < 1e-12);
    }

    #[test]
    fn a_minimum_on_the_boundary_is_reached_and_undefined_values_are_avoided() {
        // minimum outside the box at (-1, 0.5): the box optimum is (0, 0.5); NaN for x1 > 0.9
        let f = |x: &[f64]| if x[0] > 0.9 { f64::NAN } else { (x[0] + 1.0).powi(2) + (x[1] - 0.5).powi(2) };
        let mut s = Simplex::new(vec![0.8, 0.2], f64::NAN, SupexParams::default());
        run(&mut s, f, 5000);
        let (x, _) = s.best().unwrap();
        assert!(x[0].abs() < 1e-6 && (x[1] - 0.5).abs() < 1e-5, "{x:?}");
    }

    #[test]
    fn rosenbrock_in_four_dimensions() {
        let f = |u: &[f64]| {
            let x: Vec<f64> = u.iter().map(|v| 4.0 * v - 2.0).collect();
            (0..3).map(|i| 100.0 * (x[i + 1] - x[i] * x[i]).powi(2) + (1.0 - x[i]).powi(2)).sum::<f64>()
        };
        let mut s = Simplex::new(vec![0.3; 4], f64::NAN, SupexParams::default());
        run(&mut s, f, 20000);
        let (_, v) = s.best().unwrap();
        assert!(v < 1e-8, "{v}");
    }
}

/// The `2m` points `x +- h e_i` of the unit cube, those clamped back onto `x` left out.
fn poll(x: &[f64], h: f64) -> Vec<Vec<f64>> {
    let mut pts = Vec::with_capacity(2 * x.len());
    for i in 0..x.len() {
        for s in [1.0, -1.0] {
            let mut y = x.to_vec();
            y[i] = (y[i] + s * h).clamp(0.0, 1.0);
            if y[i] != x[i] {
                pts.push(y);
            }
        }
    }
    pts
}

/// A compass (coordinate pattern) search in the unit cube: each step polls the
/// `2m` points `x +- h e_i` at once (one parallel series), moves to the best
/// if it improves, else halves `h`; it stops when `h < xtol`. Slower than a
/// simplex per evaluation, but every series is `2m` independent points.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Compass {
    x: Vec<f64>,
    f: f64,
    h: f64,
    xtol: f64,
    pending: Vec<Vec<f64>>,
    evaluated_start: bool,
}

impl Compass {
    /// A search from unit point `x0` whose value `f0` is known (or NaN), with first step `h`.
    pub fn new(x0: Vec<f64>, f0: f64, h: f64, xtol: f64) -> Compass {
        Compass { x: x0, f: f0, h: h.max(xtol), xtol, pending: vec![], evaluated_start: !f0.is_nan() }
    }

    /// The best point so far.
    pub fn best(&self) -> Option<(&[f64], f64)> {
        Some((self.x.as_slice(), self.f))
    }

    /// The next points (unit cube); empty when done.
    pub fn ask(&mut self) -> Vec<Vec<f64>> {
        if !self.evaluated_start {
            self.pending = vec![self.x.clone()];
            return self.pending.clone();
        }
        if self.h < self.xtol {
            return vec![];
        }
        let pts = poll(&self.x, self.h);
        if pts.is_empty() {
            self.h = 0.0;
        }
        self.pending = pts.clone();
        pts
    }

    /// Learn the values of the points last asked.
    pub fn tell(&mut self, points: &[Vec<f64>], values: &[f64]) {
        if !self.evaluated_start {
            self.evaluated_start = true;
            if let Some(v) = values.first() {
                self.f = *v;
            }
            self.pending.clear();
            return;
        }
        let best = points.iter().zip(values).min_by(|a, b| key(*a.1).total_cmp(&key(*b.1)));
        match best {
            Some((y, fy)) if key(*fy) < key(self.f) => {
                self.x = y.clone();
                self.f = *fy;
            }
            _ => self.h *= 0.5,
        }
        // a partial series (the budget ran out) still counts as a poll
        self.pending.clear();
    }
}

/// The check that a polished point is a local minimum: polls of the `2m` points
/// `x +- h e_i` (one parallel series each; a probe beyond a bound is left out, so a
/// minimum on a bound is judged by the directions into the box), starting at the final
/// step `xtol`. A probe that descends becomes the centre and the step doubles (up to
/// 1/8 of the box); a poll with no descent halves it; the point is a converged minimum
/// when a poll at `h <= xtol` finds no descent. After `max_polls` polls it is not, and
/// [`Probe::outcome`] says so with the step and the descent that remained.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Probe {
    x: Vec<f64>,
    f: f64,
    h: f64,
    xtol: f64,
    polls: usize,
    max_polls: usize,
    /// `Some(converged)` once decided.
    done: Option<bool>,
    /// The largest descent of the last poll that found one (relative to `1 + |f|`).
    last_descent: f64,
    /// Points in the poll last asked.
    #[serde(default)]
    asked: usize,
}

impl Probe {
    /// A check of unit point `x` of value `f` (finite), at final step `xtol`.
    pub fn new(x: Vec<f64>, f: f64, xtol: f64, max_polls: usize) -> Probe {
        Probe { x, f, h: xtol, xtol, polls: 0, max_polls: max_polls.max(1), done: None, last_descent: 0.0, asked: 0 }
    }

    /// The point (moved by descent) and its value.
    pub fn best(&self) -> (&[f64], f64) {
        (&self.x, self.f)
    }

    /// `None` while polling; then `Ok(())` for a converged minimum, or why it is not one.
    pub fn outcome(&self) -> Option<Result<(), String>> {
        self.done.map(|ok| {
            if ok {
                Ok(())
            } else {
                Err(format!(
                    "not a converged minimum: {} polls of the 2m probes around it still descended \
                     (by {:.1e} of 1 + |f| at step {:.1e} of the box)",
                    self.polls, self.last_descent, self.h
                ))
            }
        })
    }

    /// The next poll (unit cube); empty once decided.
    pub fn ask(&mut self) -> Vec<Vec<f64>> {
        if self.done.is_some() {
            return vec![];
        }
        let pts = poll(&self.x, self.h);
        if pts.is_empty() {
            // a point with no room around it (a degenerate box) cannot descend
            self.done = Some(true);
        }
        self.asked = pts.len();
        pts
    }

    /// The values of the poll last asked. A prefix (the budget cut it short) decides
    /// nothing: the probes it lacks could descend; the poll is asked again.
    pub fn tell(&mut self, points: &[Vec<f64>], values: &[f64]) {
        if points.len() < self.asked || self.done.is_some() {
            return;
        }
        self.polls += 1;
        let best = points.iter().zip(values).filter(|(_, v)| v.is_finite()).min_by(|a, b| a.1.total_cmp(b.1));
        match best {
            Some((y, &fy)) if fy < self.f => {
                self.last_descent = (self.f - fy) / (1.0 + self.f.abs());
                self.x = y.clone();
                self.f = fy;
                self.h = (2.0 * self.h).min(0.125);
            }
            _ if self.h <= self.xtol => self.done = Some(true),
            _ => self.h = (0.5 * self.h).max(self.xtol),
        }
        if self.done.is_none() && self.polls >= self.max_polls {
            self.done = Some(false);
        }
    }
}

#[cfg(test)]
mod compass_tests {
    use super::*;

    #[test]
    fn compass_search_converges_on_a_bounded_quadratic_with_parallel_polls() {
        let f = |x: &[f64]| (x[0] - 0.3).powi(2) + 2.0 * (x[1] - 0.8).powi(2) + (x[2] - 1.2).powi(2);
        let mut c = Compass::new(vec![0.5, 0.5, 0.5], f64::NAN, 0.25, 1e-9);
        let mut evals = 0;
        loop {
            let pts = c.ask();
            if pts.is_empty() {
                break;
            }
            assert!(pts.len() == 1 || pts.len() >= 4, "a poll is a parallel series");
            let vals: Vec<f64> = pts.iter().map(|p| f(p)).collect();
            evals += pts.len();
            c.tell(&pts, &vals);
            assert!(evals < 5000);
        }
        let (x, _) = c.best().unwrap();
        // the third coordinate is held at the bound 1
        assert!((x[0] - 0.3).abs() < 1e-8 && (x[1] - 0.8).abs() < 1e-8 && (x[2] - 1.0).abs() < 1e-12, "{x:?}");
    }
}

#[cfg(test)]
mod probe_tests {
    use super::*;

    fn run(p: &mut Probe, f: impl Fn(&[f64]) -> f64) {
        loop {
            let pts = p.ask();
            if pts.is_empty() {
                break;
            }
            let v: Vec<f64> = pts.iter().map(|x| f(x)).collect();
            p.tell(&pts, &v);
        }
    }

    #[test]
    fn a_probe_passes_a_minimum_in_one_poll_and_fails_a_slope_point() {
        let bowl = |u: &[f64]| (u[0] - 0.3).powi(2) + 3.0 * (u[1] - 0.6).powi(2);
        let mut p = Probe::new(vec![0.3, 0.6], 0.0, 1e-6, 3);
        run(&mut p, bowl);
        assert_eq!(p.outcome(), Some(Ok(())));
        assert_eq!(p.polls, 1);
        // a point on the slope descends at every poll: not a minimum within 3 polls
        let mut p = Probe::new(vec![0.5, 0.6], bowl(&[0.5, 0.6]), 1e-6, 3);
        run(&mut p, bowl);
        assert!(p.outcome().is_some_and(|o| o.is_err_and(|e| e.contains("still descended"))), "{:?}", p.outcome());
    }

    #[test]
    fn a_poll_cut_short_by_the_budget_decides_nothing() {
        let bowl = |u: &[f64]| (u[0] - 0.3).powi(2) + 3.0 * (u[1] - 0.6).powi(2);
        let mut p = Probe::new(vec![0.3, 0.6], 0.0, 1e-6, 3);
        let pts = p.ask();
        let v: Vec<f64> = pts[..2].iter().map(|x| bowl(x)).collect();
        p.tell(&pts[..2], &v);
        assert_eq!(p.outcome(), None);
        assert_eq!(p.ask(), pts);
    }

    #[test]
    fn a_minimum_on_a_bound_is_judged_by_the_directions_into_the_box() {
        let slope = |u: &[f64]| u[0] + (u[1] - 0.5).powi(2);
        let mut p = Probe::new(vec![0.0, 0.5], 0.0, 1e-6, 3);
        run(&mut p, slope);
        assert_eq!(p.outcome(), Some(Ok(())));
    }
}
