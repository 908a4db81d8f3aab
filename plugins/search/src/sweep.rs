//! Coordinate sweeps: a global line search along every axis through a point.
//!
//! A polished extreme $x^*$ of a multi-extremal function is often the global
//! one but for a few coordinates (on Rastrigin's function one coordinate sits
//! at $\pm 1$, on Schwefel's at $-302.5$ instead of $420.97$). Whether that is
//! so is a one-dimensional question per axis: a [`Sweep`] puts $L$ stratified
//! points (a seeded jitter in each of $L$ equal cells of $[0, 1]$) on every line
//! $x^* + t\,e_i$, outside the half-width $r_p$ of $x^*$'s own penalty box,
//! so $mL$ points in one batch. On each line every sampled local minimum (a
//! point no worse than its neighbours; a bound stands in for a missing
//! neighbour) is refined by safeguarded parabolic interpolation
//! through their bracket $a < b < c$, $f_b \le f_a, f_c$,
//! $$u = b - \frac12 \frac{(b-a)^2 (f_b - f_c) - (b-c)^2 (f_b - f_a)}{(b-a)(f_b - f_c) - (b-c)(f_b - f_a)},$$
//! falling back to a golden-section step into the longer side when $u$ leaves
//! $(a, c)$ or nearly repeats $b$; one point per bracket and round, so every
//! round is a batch too. After each round the worse half of a line's brackets
//! drops out, down to the best $B$ (a sample's value says little of its basin's
//! depth: it may sit on the basin's wall). The lines' best points that beat $f(x^*)$ are the
//! candidates, best first: each differs from $x^*$ in one coordinate.
//!
//! The cost is about $m (L + 2 L/3 + B R)$ evaluations for $B$ brackets and
//! $R$ rounds when a line holds $L/3$ sampled minima.
//! On a separable function the line minima are the coordinates' global
//! minima; elsewhere the sweep is a cheap test of a polished point's
//! neighbourhood along the axes, which finds nothing better as often as not.

use serde::{Deserialize, Serialize};

use crate::space::{key, Stream};

/// A bracket of a line minimum: `a < b < c` with `f(b) <= f(a), f(c)`; an
/// end not yet evaluated (a bound, or an edge of the origin's basin) stands
/// in with `+inf`; a bound is probed first.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct Bracket {
    a: (f64, f64),
    b: (f64, f64),
    c: (f64, f64),
    /// Whether `a` and `c` are ends not yet evaluated.
    open: [bool; 2],
}

impl Bracket {
    /// The next point, or `None` once the bracket is narrower than `tol`.
    fn propose(&self, tol: f64) -> Option<f64> {
        let ((a, fa), (b, fb), (c, fc)) = (self.a, self.b, self.c);
        if c - a < tol {
            return None;
        }
        // a minimum at a bound is common (a stiffness at its least): try the bound itself
        if self.open[0] {
            return Some(a);
        }
        if self.open[1] {
            return Some(c);
        }
        let golden = if c - b > b - a { b + 0.381_966 * (c - b) } else { b - 0.381_966 * (b - a) };
        if !(fa.is_finite() && fc.is_finite()) {
            return Some(golden);
        }
        let p = (b - a).powi(2) * (fb - fc) - (b - c).powi(2) * (fb - fa);
        let q = (b - a) * (fb - fc) - (b - c) * (fb - fa);
        let u = b - 0.5 * p / q;
        let margin = 0.01 * (c - a);
        if u.is_finite() && u > a + margin && u < c - margin && (u - b).abs() > margin {
            Some(u)
        } else {
            Some(golden)
        }
    }

    /// Take the value at `u` (inside the bracket or at an open end).
    fn tell(&mut self, u: f64, fu: f64) {
        for (k, end) in [self.a.0, self.c.0].into_iter().enumerate() {
            if self.open[k] && u == end {
                self.open[k] = false;
                if fu < self.b.1 {
                    // falling towards the bound: the minimum is at it or between it and the old middle
                    let old = self.b;
                    self.b = (u, fu);
                    if k == 0 {
                        (self.a, self.c) = ((u, fu), old);
                    } else {
                        (self.a, self.c) = (old, (u, fu));
                    }
                } else if k == 0 {
                    self.a = (u, fu);
                } else {
                    self.c = (u, fu);
                }
                return;
            }
        }
        if fu < self.b.1 {
            if u < self.b.0 {
                self.c = self.b;
            } else {
                self.a = self.b;
            }
            self.b = (u, fu);
        } else if u < self.b.0 {
            self.a = (u, fu);
        } else {
            self.c = (u, fu);
        }
    }
}

/// Settings of a sweep.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SweepParams {
    /// Points per axis L.
    pub points: usize,
    /// Line minima refined per axis B.
    pub brackets: usize,
    /// Refinement rounds R.
    pub rounds: usize,
    /// Half-width around the origin left unsampled (its own basin).
    pub exclude: f64,
}

/// A global line search along every axis through `origin` (unit cube).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Sweep {
    origin: Vec<f64>,
    f0: f64,
    params: SweepParams,
    /// Each axis's sampled positions and values.
    lines: Vec<Vec<(f64, f64)>>,
    /// Each axis's brackets under refinement.
    brackets: Vec<Vec<Bracket>>,
    /// Refinement rounds done; `None` before the samples are told.
    round: Option<usize>,
    /// What the last ask asked: axis, bracket (`None` for a sample) and position.
    asked: Vec<(usize, Option<usize>, f64)>,
    /// The jittered sample positions, per axis.
    positions: Vec<Vec<f64>>,
}

impl Sweep {
    /// A sweep through `origin` (value `f0`), its jitter drawn from `rng`.
    pub fn new(origin: Vec<f64>, f0: f64, params: SweepParams, rng: &mut Stream) -> Sweep {
        let l = params.points.max(1);
        let positions = origin
            .iter()
            .map(|&o| {
                (0..l)
                    .map(|j| (j as f64 + rng.uniform()) / l as f64)
                    .filter(|t| (t - o).abs() > params.exclude)
                    .collect()
            })
            .collect();
        let m = origin.len();
        Sweep {
            origin,
            f0: key(f0),
            params,
            lines: vec![vec![]; m],
            brackets: vec![vec![]; m],
            round: None,
            asked: vec![],
            positions,
        }
    }

    fn at(&self, axis: usize, t: f64) -> Vec<f64> {
        let mut x = self.origin.clone();
        x[axis] = t;
        x
    }

    /// The next batch (empty when the sweep is over).
    pub fn ask(&mut self) -> Vec<Vec<f64>> {
        self.asked.clear();
        match self.round {
            None => {
                for (i, ts) in self.positions.iter().enumerate() {
                    self.asked.extend(ts.iter().map(|&t| (i, None, t)));
                }
            }
            Some(r) if r < self.params.rounds => {
                for (i, bs) in self.brackets.iter().enumerate() {
                    for (j, b) in bs.iter().enumerate() {
                        if let Some(u) = b.propose(1e-6) {
                            self.asked.push((i, Some(j), u));
                        }
                    }
                }
            }
            Some(_) => {}
        }
        self.asked.iter().map(|&(i, _, t)| self.at(i, t)).collect()
    }

    /// The values of the last batch (in its order).
    pub fn tell(&mut self, values: &[f64]) {
        let asked = std::mem::take(&mut self.asked);
        for (&(i, j, t), &f) in asked.iter().zip(values) {
            let f = key(f);
            self.lines[i].push((t, f));
            if let Some(j) = j {
                self.brackets[i][j].tell(t, f);
            }
        }
        self.round = Some(match self.round {
            None => {
                self.bracket();
                0
            }
            Some(r) if asked.is_empty() => self.params.rounds.max(r),
            Some(r) => r + 1,
        });
        // successive halving: every line minimum gets a refinement, then the
        // worse half of each line's brackets drops out each round, down to B
        for bs in &mut self.brackets {
            bs.sort_by(|x, y| x.b.1.total_cmp(&y.b.1));
            let keep = (bs.len() / 2).max(self.params.brackets);
            if asked.iter().any(|&(_, j, _)| j.is_some()) {
                bs.truncate(keep);
            }
        }
    }

    /// The sampled local minima of each line, best first.
    fn bracket(&mut self) {
        for i in 0..self.lines.len() {
            // the origin's own basin is left out: its edges bound the lines beside it
            // (the origin's low value would hide a deeper basin next to it)
            let mut line = self.lines[i].clone();
            line.retain(|p| p.1.is_finite());
            let o = self.origin[i];
            line.extend([
                ((o - self.params.exclude).max(0.0), f64::INFINITY),
                ((o + self.params.exclude).min(1.0), f64::INFINITY),
            ]);
            line.sort_by(|a, b| a.0.total_cmp(&b.0));
            let n = line.len();
            let mut found: Vec<Bracket> = (0..n)
                .filter(|&k| line[k].1.is_finite())
                .filter_map(|k| {
                    let a = if k == 0 { (0.0, f64::INFINITY) } else { line[k - 1] };
                    let c = if k + 1 == n { (1.0, f64::INFINITY) } else { line[k + 1] };
                    // a bound next to a sample (the basin's edges never are: no sample lies between them)
                    let open = [a.1 == f64::INFINITY && a.0 == 0.0, c.1 == f64::INFINITY && c.0 == 1.0];
                    let bracket = Bracket { a, b: line[k], c, open };
                    (line[k].1 <= a.1 && line[k].1 <= c.1 && a.0 < line[k].0 && line[k].0 < c.0).then_some(bracket)
                })
                .collect();
            found.sort_by(|x, y| x.b.1.total_cmp(&y.b.1));
            self.brackets[i] = found;
        }
    }

    /// Whether the sweep is over.
    pub fn done(&self) -> bool {
        self.round.is_some_and(|r| r >= self.params.rounds)
    }

    /// The lines' best points that beat the origin, best first: `(point, value)`.
    pub fn candidates(&self) -> Vec<(Vec<f64>, f64)> {
        let mut out: Vec<(Vec<f64>, f64)> = self
            .lines
            .iter()
            .enumerate()
            .filter_map(|(i, line)| {
                line.iter().copied().min_by(|a, b| a.1.total_cmp(&b.1)).map(|(t, f)| (self.at(i, t), f))
            })
            .filter(|(_, f)| *f < self.f0)
            .collect();
        out.sort_by(|a, b| a.1.total_cmp(&b.1));
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(f: impl Fn(&[f64]) -> f64, origin: Vec<f64>, params: SweepParams, seed: u64) -> (Sweep, usize) {
        let mut rng = Stream::new(seed);
        let f0 = f(&origin);
        let mut s = Sweep::new(origin, f0, params, &mut rng);
        let mut evals = 0;
        while !s.done() {
            let pts = s.ask();
            evals += pts.len();
            let vals: Vec<f64> = pts.iter().map(|p| f(p)).collect();
            s.tell(&vals);
        }
        (s, evals)
    }

    const P: SweepParams = SweepParams { points: 24, brackets: 4, rounds: 6, exclude: 0.07 };

    #[test]
    fn sweep_moves_the_one_wrong_coordinate_of_a_separable_function_to_its_global_minimum() {
        // Rastrigin on [-5.12, 5.12]^3 in unit coordinates, polished at a local minimum x2 = 1
        let user = |u: f64| -5.12 + 10.24 * u;
        let unit = |x: f64| (x + 5.12) / 10.24;
        let f = |u: &[f64]| {
            u.iter().map(|&v| user(v)).map(|x| x * x - 10.0 * (2.0 * std::f64::consts::PI * x).cos() + 10.0).sum()
        };
        for seed in 0..20 {
            let (s, evals) = run(f, vec![unit(0.0), unit(0.995), unit(0.0)], P, seed);
            let c = s.candidates();
            assert!(!c.is_empty(), "seed {seed}: no candidate");
            let (x, fx) = &c[0];
            assert!(fx < &1e-3, "seed {seed}: best line point {fx} at {:?}", x);
            assert!((user(x[1])).abs() < 1e-2);
            assert!(evals <= 3 * (24 + 16 + 4 * 6), "seed {seed}: {evals} evaluations");
        }
    }

    #[test]
    fn sweep_of_a_global_minimum_offers_nothing() {
        let f = |u: &[f64]| u.iter().map(|v| (v - 0.3).powi(2)).sum();
        let (s, _) = run(f, vec![0.3, 0.3], P, 1);
        assert!(s.candidates().is_empty());
    }

    #[test]
    fn sweep_refines_a_minimum_at_the_bound() {
        let f = |u: &[f64]| -u[0] + (u[1] - 0.5).powi(2);
        let (s, _) = run(f, vec![0.2, 0.5], P, 3);
        let c = s.candidates();
        assert!(c[0].0[0] > 1.0 - 1e-3, "{:?}", c[0]);
    }

    #[test]
    fn sweep_of_an_extreme_at_a_bound_never_asks_the_extreme_again() {
        // the origin's basin reaches the bound: the bound beyond it is no sample's neighbour
        let f = |u: &[f64]| -u[0] - u[1] + 0.1 * (8.0 * u[1]).sin();
        for origin in [vec![1.0, 0.0], vec![0.0, 1.0], vec![1.0, 1.0], vec![0.03, 0.97]] {
            let mut rng = Stream::new(5);
            let mut s = Sweep::new(origin.clone(), f(&origin), P, &mut rng);
            while !s.done() {
                let pts = s.ask();
                if pts.is_empty() {
                    break;
                }
                assert!(pts.iter().all(|p| p != &origin), "asked the origin {origin:?} again");
                let vals: Vec<f64> = pts.iter().map(|p| f(p)).collect();
                s.tell(&vals);
            }
        }
    }

    #[test]
    fn sweep_survives_undefined_values() {
        let f = |u: &[f64]| if u[0] > 0.5 { f64::NAN } else { (u[0] - 0.25).powi(2) + u[1] };
        let (s, _) = run(f, vec![0.9, 0.0], P, 2);
        let c = s.candidates();
        assert!((c[0].0[0] - 0.25).abs() < 1e-3, "{:?}", c[0]);
    }
}
