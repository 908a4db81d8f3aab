//! Self-organising selection of a link model from a bank (Disint).
//!
//! The measured link force is modelled as $F(z, z') = \sum_{k \in S} c_k \varphi_k(z, z')$
//! with $S$ a subset of the bank. Every candidate subset is judged by an
//! **external criterion**: its coefficients are fitted on all realizations but
//! one and its error is measured on the one left out,
//!
//! $$C(S) = \max_u \frac{\lVert F_u - \Phi_{u,S}\, c_S^{(-u)} \rVert}{\lVert F_u \rVert},$$
//!
//! the worst realization's relative error (a single realization is cut into
//! segments). The model grows term by term (the candidate that lowers $C$ the
//! most) while $C$ falls by more than `min_gain`, then drops terms whose
//! removal costs less than half of it; switch points of the chosen terms are
//! refined off the grid (golden section); and the final coefficients minimise
//! the **worst** realization's error (iteratively reweighted least squares),
//! so that the model fits every realization, not their average.
//!
//! Least squares are solved on normal equations of columns scaled to unit
//! rms, by a symmetric eigendecomposition with small eigenvalues dropped
//! (collinear members of a bank do not break the fit).

use imita_core::Basis;
use nalgebra::{DMatrix, DVector, SymmetricEigen};

/// One measured realization: deformation, its rate and the link force, sample by sample.
#[derive(Debug, Clone)]
pub struct Realization {
    /// Its name (the file).
    pub name: String,
    /// Deformation `z`.
    pub z: Vec<f64>,
    /// Rate `z'`.
    pub v: Vec<f64>,
    /// Link force.
    pub f: Vec<f64>,
}

/// Settings of the selection.
#[derive(Debug, Clone, Copy)]
pub struct SelectParams {
    /// A term is kept if it lowers the criterion by more than this fraction (default 0.05).
    pub min_gain: f64,
    /// At most this many terms (default 8).
    pub max_terms: usize,
    /// A single realization is cut into this many segments for the external criterion (default 3).
    pub segments: usize,
    /// Refine switch points off the grid (default true).
    pub refine: bool,
}

impl Default for SelectParams {
    fn default() -> Self {
        SelectParams { min_gain: 0.05, max_terms: 8, segments: 3, refine: true }
    }
}

/// A chosen term.
#[derive(Debug)]
pub struct Term {
    /// The elementary function.
    pub basis: Box<dyn Basis>,
    /// Its coefficient.
    pub coefficient: f64,
    /// The coefficient's standard error (least squares, independent residuals assumed).
    pub std_error: f64,
}

/// The error of a model on one realization.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fit {
    /// rms of measured minus modelled force.
    pub rms_error: f64,
    /// `rms_error` over the rms of the measured force.
    pub relative_error: f64,
}

/// One step of the growth.
#[derive(Debug, Clone)]
pub struct Step {
    /// `+ name` or `- name`.
    pub change: String,
    /// The external criterion after it.
    pub criterion: f64,
}

/// An identified model.
#[derive(Debug)]
pub struct Identified {
    /// The terms, in the order chosen.
    pub terms: Vec<Term>,
    /// The fit on each realization.
    pub fits: Vec<Fit>,
    /// The growth, step by step.
    pub path: Vec<Step>,
}

impl Identified {
    /// The modelled force.
    pub fn force(&self, z: f64, v: f64) -> f64 {
        self.terms.iter().map(|t| t.coefficient * t.basis.eval(z, v)).sum()
    }

    /// The fit on a realization.
    pub fn fit(&self, r: &Realization) -> Fit {
        fit_of(r, |z, v| self.force(z, v))
    }
}

/// The fit of any model on a realization.
pub fn fit_of(r: &Realization, model: impl Fn(f64, f64) -> f64) -> Fit {
    let n = r.f.len().max(1) as f64;
    let (mut se, mut ff) = (0.0, 0.0);
    for i in 0..r.f.len() {
        let e = r.f[i] - model(r.z[i], r.v[i]);
        se += e * e;
        ff += r.f[i] * r.f[i];
    }
    let rms = (se / n).sqrt();
    Fit { rms_error: rms, relative_error: if ff > 0.0 { (se / ff).sqrt() } else { f64::NAN } }
}

/// Sums of one unit (realization or segment) over the columns of a bank.
struct Unit {
    g: DMatrix<f64>,
    b: DVector<f64>,
    ff: f64,
}

/// Normal-equation sums per unit for `cols` (scaled by `scale`).
fn units(bank: &[&dyn Basis], scale: &[f64], parts: &[(&Realization, std::ops::Range<usize>)]) -> Vec<Unit> {
    let p = bank.len();
    parts
        .iter()
        .map(|(r, range)| {
            let mut g = DMatrix::zeros(p, p);
            let mut b = DVector::zeros(p);
            let mut ff = 0.0;
            let mut phi = vec![0.0; p];
            for i in range.clone() {
                for (k, t) in bank.iter().enumerate() {
                    phi[k] = t.eval(r.z[i], r.v[i]) * scale[k];
                }
                for a in 0..p {
                    b[a] += phi[a] * r.f[i];
                    for c in a..p {
                        g[(a, c)] += phi[a] * phi[c];
                    }
                }
                ff += r.f[i] * r.f[i];
            }
            for a in 0..p {
                for c in 0..a {
                    g[(a, c)] = g[(c, a)];
                }
            }
            Unit { g, b, ff }
        })
        .collect()
}

/// Solve the symmetric system, dropping eigenvalues below 1e-10 of the largest.
fn solve_sym(a: DMatrix<f64>, y: &DVector<f64>) -> (DVector<f64>, DMatrix<f64>) {
    let n = a.nrows();
    if n == 0 {
        return (DVector::zeros(0), DMatrix::zeros(0, 0));
    }
    let e = SymmetricEigen::new(a);
    let top = e.eigenvalues.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let mut inv = DMatrix::zeros(n, n);
    for k in 0..n {
        let l = e.eigenvalues[k];
        if l > 1e-10 * top {
            let q = e.eigenvectors.column(k);
            inv += (q * q.transpose()) / l;
        }
    }
    (&inv * y, inv)
}

fn sub(u: &Unit, s: &[usize]) -> (DMatrix<f64>, DVector<f64>) {
    let g = DMatrix::from_fn(s.len(), s.len(), |a, c| u.g[(s[a], s[c])]);
    let b = DVector::from_fn(s.len(), |a, _| u.b[s[a]]);
    (g, b)
}

/// Coefficients for subset `s` fitted on units `on` with weights `w`.
fn fit_subset(us: &[Unit], s: &[usize], on: &[usize], w: &[f64]) -> DVector<f64> {
    let k = s.len();
    let mut a = DMatrix::zeros(k, k);
    let mut y = DVector::zeros(k);
    for &u in on {
        let (g, b) = sub(&us[u], s);
        a += g * w[u];
        y += b * w[u];
    }
    solve_sym(a, &y).0
}

/// Relative error of coefficients `c` (subset `s`) on unit `u`.
fn rel_err(u: &Unit, s: &[usize], c: &DVector<f64>) -> f64 {
    if u.ff <= 0.0 {
        return 0.0;
    }
    let (g, b) = sub(u, s);
    let rss = u.ff - 2.0 * c.dot(&b) + c.dot(&(&g * c));
    (rss.max(0.0) / u.ff).sqrt()
}

/// The fold units: the realizations, or a single one cut into segments.
fn parts(data: &[Realization], segments: usize) -> Vec<(&Realization, std::ops::Range<usize>)> {
    if data.len() >= 2 {
        return data.iter().map(|r| (r, 0..r.f.len())).collect();
    }
    let r = &data[0];
    let n = r.f.len();
    let k = segments.max(2);
    (0..k).map(|i| (r, i * n / k..(i + 1) * n / k)).collect()
}

fn scales(bank: &[&dyn Basis], data: &[Realization]) -> Vec<f64> {
    bank.iter()
        .map(|t| {
            let (mut s, mut n) = (0.0f64, 0.0f64);
            for r in data {
                for i in 0..r.f.len() {
                    let x = t.eval(r.z[i], r.v[i]);
                    s += x * x;
                    n += 1.0;
                }
            }
            let rms = (s / n.max(1.0)).sqrt();
            if rms > 0.0 && rms.is_finite() {
                1.0 / rms
            } else {
                0.0
            }
        })
        .collect()
}

fn check(data: &[Realization]) -> Result<(), String> {
    if data.is_empty() {
        return Err("no realization".into());
    }
    for r in data {
        if r.z.len() != r.f.len() || r.v.len() != r.f.len() {
            return Err(format!("{}: z, z' and force differ in length", r.name));
        }
        if r.f.len() < 20 {
            return Err(format!("{}: {} samples; at least 20 are needed", r.name, r.f.len()));
        }
        if r.z.iter().chain(&r.v).chain(&r.f).any(|x| !x.is_finite()) {
            return Err(format!("{}: a sample is not a finite number", r.name));
        }
    }
    Ok(())
}

/// Coefficients with standard errors: with `minimax`, those minimising the worst
/// realization's relative error (iteratively reweighted); else plain least squares.
fn final_fit(terms: &[Box<dyn Basis>], data: &[Realization], minimax: bool) -> (Vec<f64>, Vec<f64>) {
    let bank: Vec<&dyn Basis> = terms.iter().map(|t| t.as_ref()).collect();
    let scale = scales(&bank, data);
    let whole: Vec<(&Realization, std::ops::Range<usize>)> = data.iter().map(|r| (r, 0..r.f.len())).collect();
    let us = units(&bank, &scale, &whole);
    let s: Vec<usize> = (0..bank.len()).collect();
    let on: Vec<usize> = (0..us.len()).collect();
    let mut w: Vec<f64> =
        if minimax { us.iter().map(|u| 1.0 / u.ff.max(f64::MIN_POSITIVE)).collect() } else { vec![1.0; us.len()] };
    let mut best: Option<(f64, DVector<f64>)> = None;
    for _ in 0..if minimax { 40 } else { 1 } {
        let c = fit_subset(&us, &s, &on, &w);
        let errs: Vec<f64> = us.iter().map(|u| rel_err(u, &s, &c)).collect();
        let worst = errs.iter().fold(0.0f64, |m, e| m.max(*e));
        if best.as_ref().is_none_or(|(b, _)| worst < *b) {
            best = Some((worst, c));
        }
        let mean = errs.iter().sum::<f64>() / errs.len() as f64;
        if mean <= 0.0 {
            break;
        }
        for (wi, e) in w.iter_mut().zip(&errs) {
            *wi *= (e / mean).powi(2);
        }
    }
    let c = best.map(|b| b.1).unwrap_or_else(|| DVector::zeros(s.len()));
    // standard errors from the unweighted normal equations
    let mut a = DMatrix::zeros(s.len(), s.len());
    let mut y = DVector::zeros(s.len());
    let mut rss = 0.0;
    let mut n = 0usize;
    for u in &us {
        a += &u.g;
        y += &u.b;
    }
    let (_, inv) = solve_sym(a, &y);
    for r in data {
        n += r.f.len();
        for i in 0..r.f.len() {
            let m: f64 = (0..s.len()).map(|k| c[k] * scale[k] * bank[k].eval(r.z[i], r.v[i])).sum();
            rss += (r.f[i] - m).powi(2);
        }
    }
    let sigma2 = rss / (n.saturating_sub(s.len()).max(1)) as f64;
    let coef: Vec<f64> = (0..s.len()).map(|k| c[k] * scale[k]).collect();
    let se: Vec<f64> = (0..s.len()).map(|k| (sigma2 * inv[(k, k)]).max(0.0).sqrt() * scale[k]).collect();
    (coef, se)
}

/// The candidate pool: every term's (scaled) column on every unit, and the
/// units' normal-equation sums, growing as refined terms join.
struct Pool<'a> {
    terms: Vec<Box<dyn Basis>>,
    scale: Vec<f64>,
    parts: Vec<(&'a Realization, std::ops::Range<usize>)>,
    /// `cols[u][j]`: term j's scaled values on unit u.
    cols: Vec<Vec<Vec<f64>>>,
    /// `gram[u][j][k]`.
    gram: Vec<Vec<Vec<f64>>>,
    /// `rhs[u][j]`.
    rhs: Vec<Vec<f64>>,
    ff: Vec<f64>,
}

impl<'a> Pool<'a> {
    fn new(parts: Vec<(&'a Realization, std::ops::Range<usize>)>) -> Pool<'a> {
        let ff = parts.iter().map(|(r, g)| r.f[g.clone()].iter().map(|f| f * f).sum()).collect();
        let n = parts.len();
        Pool {
            terms: vec![],
            scale: vec![],
            parts,
            cols: vec![vec![]; n],
            gram: vec![vec![]; n],
            rhs: vec![vec![]; n],
            ff,
        }
    }

    fn column(&self, t: &dyn Basis, scale: f64, u: usize) -> Vec<f64> {
        let (r, g) = &self.parts[u];
        g.clone().map(|i| t.eval(r.z[i], r.v[i]) * scale).collect()
    }

    /// Add a term with the given scale; returns its index.
    fn push(&mut self, t: Box<dyn Basis>, scale: f64) -> usize {
        let j = self.terms.len();
        for u in 0..self.parts.len() {
            let c = self.column(t.as_ref(), scale, u);
            let (r, g) = &self.parts[u];
            let rhs: f64 = c.iter().zip(&r.f[g.clone()]).map(|(a, f)| a * f).sum();
            let mut row: Vec<f64> = self.cols[u].iter().map(|o| dot(o, &c)).collect();
            row.push(dot(&c, &c));
            for (k, g) in self.gram[u].iter_mut().enumerate() {
                g.push(row[k]);
            }
            self.gram[u].push(row);
            self.rhs[u].push(rhs);
            self.cols[u].push(c);
        }
        self.terms.push(t);
        self.scale.push(scale);
        j
    }

    /// Per-unit sums of subset `s`.
    fn sums(&self, s: &[usize]) -> Vec<(DMatrix<f64>, DVector<f64>, f64)> {
        (0..self.parts.len())
            .map(|u| {
                let g = DMatrix::from_fn(s.len(), s.len(), |a, c| self.gram[u][s[a]][s[c]]);
                let b = DVector::from_fn(s.len(), |a, _| self.rhs[u][s[a]]);
                (g, b, self.ff[u])
            })
            .collect()
    }

    /// Per-unit sums of subset `s` with member `k` replaced by the column of `t`.
    fn sums_with(&self, s: &[usize], k: usize, t: &dyn Basis) -> Vec<(DMatrix<f64>, DVector<f64>, f64)> {
        let scale = self.scale[s[k]];
        let mut out = self.sums(s);
        for (u, (g, b, _)) in out.iter_mut().enumerate() {
            let c = self.column(t, scale, u);
            let (r, range) = &self.parts[u];
            b[k] = c.iter().zip(&r.f[range.clone()]).map(|(a, f)| a * f).sum();
            for (a, &j) in s.iter().enumerate() {
                let d = if a == k { dot(&c, &c) } else { dot(&self.cols[u][j], &c) };
                g[(a, k)] = d;
                g[(k, a)] = d;
            }
        }
        out
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// A judge of a subset from its per-unit sums.
type Judge = fn(&[(DMatrix<f64>, DVector<f64>, f64)]) -> f64;

/// The in-sample error: the sum over units of squared relative errors, all units fitted together.
fn in_sample(sums: &[(DMatrix<f64>, DVector<f64>, f64)]) -> f64 {
    let k = sums.first().map(|s| s.1.len()).unwrap_or(0);
    let mut a = DMatrix::zeros(k, k);
    let mut y = DVector::zeros(k);
    for (g, b, ff) in sums {
        let w = 1.0 / ff.max(f64::MIN_POSITIVE);
        a += g * w;
        y += b * w;
    }
    let c = solve_sym(a, &y).0;
    sums.iter()
        .filter(|(_, _, ff)| *ff > 0.0)
        .map(|(g, b, ff)| (ff - 2.0 * c.dot(b) + c.dot(&(g * &c))).max(0.0) / ff)
        .sum()
}

/// The external criterion of per-unit sums: the worst unit's relative error when left out.
fn external(sums: &[(DMatrix<f64>, DVector<f64>, f64)]) -> f64 {
    let k = sums.first().map(|s| s.1.len()).unwrap_or(0);
    let mut worst: f64 = 0.0;
    for out in 0..sums.len() {
        let mut a = DMatrix::zeros(k, k);
        let mut y = DVector::zeros(k);
        for (u, (g, b, ff)) in sums.iter().enumerate() {
            if u != out {
                let w = 1.0 / ff.max(f64::MIN_POSITIVE);
                a += g * w;
                y += b * w;
            }
        }
        let c = solve_sym(a, &y).0;
        let (g, b, ff) = &sums[out];
        if *ff > 0.0 {
            let rss = ff - 2.0 * c.dot(b) + c.dot(&(g * &c));
            worst = worst.max((rss.max(0.0) / ff).sqrt());
        }
    }
    worst
}

/// Refine the switch of member `k` of `s` by golden section over `[lo, hi]` on
/// the external criterion; the refined term joins the pool. Returns the new criterion.
fn refine(pool: &mut Pool<'_>, s: &mut [usize], k: usize, lo: f64, hi: f64, judge: Judge) -> f64 {
    let base = pool.terms[s[k]].as_ref();
    let current = judge(&pool.sums(s));
    let eval = |x: f64| -> f64 {
        match base.with_switch(x) {
            Some(t) => judge(&pool.sums_with(s, k, t.as_ref())),
            None => f64::INFINITY,
        }
    };
    let phi = 0.5 * (5f64.sqrt() - 1.0);
    let (mut a, mut b) = (lo, hi);
    let mut x1 = b - phi * (b - a);
    let mut x2 = a + phi * (b - a);
    let (mut f1, mut f2) = (eval(x1), eval(x2));
    for _ in 0..30 {
        if f1 <= f2 {
            b = x2;
            x2 = x1;
            f2 = f1;
            x1 = b - phi * (b - a);
            f1 = eval(x1);
        } else {
            a = x1;
            x1 = x2;
            f1 = f2;
            x2 = a + phi * (b - a);
            f2 = eval(x2);
        }
    }
    let (x, f) = if f1 <= f2 { (x1, f1) } else { (x2, f2) };
    if f < current {
        if let Some(t) = base.with_switch(x) {
            let scale = pool.scale[s[k]];
            s[k] = pool.push(t, scale);
            return f;
        }
    }
    current
}

/// Relative errors below this are rounding (normal equations square the condition), not fit:
/// no change of the model is judged on them.
const FLOOR: f64 = 1e-6;

/// Identify a model from `bank` on `data`: a beam of the `BEAM` best subsets
/// grows one term per layer (the GMDH's freedom of choice), the switch points
/// of the best subsets are refined off the grid, and growth stops when the
/// best subset's external criterion falls by less than `min_gain`.
pub fn identify(bank: Vec<Box<dyn Basis>>, data: &[Realization], p: &SelectParams) -> Result<Identified, String> {
    const BEAM: usize = 8;
    const REFINED: usize = 3;
    check(data)?;
    if bank.is_empty() {
        return Err("the bank is empty".into());
    }
    let refs: Vec<&dyn Basis> = bank.iter().map(|t| t.as_ref()).collect();
    let scale = scales(&refs, data);
    let mut pool = Pool::new(parts(data, p.segments));
    let mut usable = Vec::new();
    for (t, sc) in bank.into_iter().zip(scale) {
        if sc > 0.0 {
            usable.push(pool.push(t, sc));
        }
    }
    if usable.is_empty() {
        return Err("every member of the bank is zero on the data".into());
    }
    let z_max = data.iter().flat_map(|r| r.z.iter()).fold(0.0f64, |m, z| m.max(z.abs()));
    let step = 0.1 * z_max;
    let mut beam: Vec<(f64, Vec<usize>)> = vec![(1.0, vec![])];
    let mut best: (f64, Vec<usize>) = (1.0, vec![]);
    let mut path = Vec::new();
    let mut seen = std::collections::HashSet::new();
    for _layer in 0..p.max_terms {
        let mut next: Vec<(f64, Vec<usize>)> = Vec::new();
        for (_, s) in &beam {
            for &j in usable.iter().filter(|j| !s.contains(j)) {
                let mut t = s.clone();
                t.push(j);
                let mut key = t.clone();
                key.sort_unstable();
                if seen.insert(key) {
                    next.push((external(&pool.sums(&t)), t));
                }
            }
        }
        if next.is_empty() {
            break;
        }
        next.sort_by(|a, b| a.0.total_cmp(&b.0));
        next.truncate(BEAM);
        if p.refine {
            for (c, s) in next.iter_mut().take(REFINED) {
                for k in 0..s.len() {
                    if let Some(sw) = pool.terms[s[k]].switch() {
                        *c = refine(&mut pool, s, k, sw - step, sw + step, external);
                    }
                }
            }
            next.sort_by(|a, b| a.0.total_cmp(&b.0));
        }
        let top = next[0].clone();
        let names: Vec<String> = top.1.iter().map(|&j| pool.terms[j].name()).collect();
        path.push(Step { change: format!("{{{}}}", names.join(", ")), criterion: top.0 });
        if top.0 < best.0 * (1.0 - p.min_gain) - FLOOR {
            best = top;
            beam = next;
        } else {
            break;
        }
    }
    // parsimony: a switched member that a plain one replaces at no real cost is replaced
    // (a saturation beyond the data is z; k0 z + k dz(s) is also k0 sat(s) + (k0 + k) dz(s))
    let plain: Vec<usize> = usable.iter().copied().filter(|&j| pool.terms[j].switch().is_none()).collect();
    loop {
        let mut swap: Option<(f64, usize, usize)> = None;
        for k in 0..best.1.len() {
            if pool.terms[best.1[k]].switch().is_none() {
                continue;
            }
            for &j in plain.iter().filter(|j| !best.1.contains(j)) {
                let mut t = best.1.clone();
                t[k] = j;
                let c = external(&pool.sums(&t));
                if c <= best.0 * (1.0 + 0.1 * p.min_gain) + FLOOR && swap.is_none_or(|(b, _, _)| c < b) {
                    swap = Some((c, k, j));
                }
            }
        }
        match swap {
            Some((c, k, j)) => {
                path.push(Step {
                    change: format!("{} -> {}", pool.terms[best.1[k]].name(), pool.terms[j].name()),
                    criterion: c,
                });
                best.1[k] = j;
                best.0 = c;
            }
            None => break,
        }
    }
    // drop members that cost (almost) nothing: a redundant member of an exact fit
    loop {
        let mut drop: Option<(f64, usize)> = None;
        for k in 0..best.1.len() {
            let mut t = best.1.clone();
            t.remove(k);
            let c = external(&pool.sums(&t));
            if c <= best.0 * (1.0 + 0.5 * p.min_gain) + FLOOR && drop.is_none_or(|(b, _)| c < b) {
                drop = Some((c, k));
            }
        }
        match drop {
            Some((c, k)) if best.1.len() > 1 => {
                path.push(Step { change: format!("- {}", pool.terms[best.1[k]].name()), criterion: c });
                best.1.remove(k);
                best.0 = c;
            }
            _ => break,
        }
    }
    // the switches again, now that the other members are final: least squares in the switch
    if p.refine {
        for _ in 0..2 {
            for k in 0..best.1.len() {
                if let Some(sw) = pool.terms[best.1[k]].switch() {
                    refine(&mut pool, &mut best.1, k, sw - 0.5 * step, sw + 0.5 * step, in_sample);
                }
            }
        }
    }
    // take the chosen terms out of the pool, which is not needed any more
    let mut terms_of_pool = std::mem::take(&mut pool.terms);
    let chosen: Vec<Box<dyn Basis>> =
        best.1.iter().map(|&j| std::mem::replace(&mut terms_of_pool[j], Box::new(Zero))).collect();
    let (coef, se) = final_fit(&chosen, data, true);
    let terms: Vec<Term> = chosen
        .into_iter()
        .zip(coef.iter().zip(&se))
        .map(|(basis, (c, e))| Term { basis, coefficient: *c, std_error: *e })
        .collect();
    let mut out = Identified { terms, fits: vec![], path };
    out.fits = data.iter().map(|r| out.fit(r)).collect();
    Ok(out)
}

/// Plain least squares on the whole bank (the comparison the README reports).
pub fn least_squares(bank: Vec<Box<dyn Basis>>, data: &[Realization]) -> Result<Identified, String> {
    check(data)?;
    let (coef, se) = final_fit(&bank, data, false);
    let terms: Vec<Term> = bank
        .into_iter()
        .zip(coef.iter().zip(&se))
        .map(|(basis, (c, e))| Term { basis, coefficient: *c, std_error: *e })
        .collect();
    let mut out = Identified { terms, fits: vec![], path: vec![] };
    out.fits = data.iter().map(|r| out.fit(r)).collect();
    Ok(out)
}

#[derive(Debug)]
struct Zero;
impl Basis for Zero {
    fn name(&self) -> String {
        "0".into()
    }
    fn eval(&self, _z: f64, _v: f64) -> f64 {
        0.0
    }
    fn reads(&self) -> imita_core::Reads {
        imita_core::Reads::Deformation
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use imita_core::BasisFamily;

    pub(crate) fn multisine(a: f64, name: &str, f: impl Fn(f64, f64) -> f64) -> Realization {
        let t: Vec<f64> = (0..400).map(|i| i as f64 * 0.01).collect();
        let z: Vec<f64> = t.iter().map(|t| a * (1.3 * t).sin() + 0.3 * a * (3.1 * t).cos()).collect();
        let v: Vec<f64> = t.iter().map(|t| a * 1.3 * (1.3 * t).cos() - 0.93 * a * (3.1 * t).sin()).collect();
        let f = z.iter().zip(&v).map(|(z, v)| f(*z, *v)).collect();
        Realization { name: name.into(), z, v, f }
    }

    #[test]
    fn noise_free_cubic_spring_with_viscous_damping() {
        let f = |z: f64, v: f64| 2.0 * z + 5.0 * z * z * z + 0.4 * v;
        let data = [multisine(1.0, "a", f), multisine(0.6, "b", f), multisine(0.8, "c", f)];
        let m = identify(crate::bank::Powers.members(1.0, 1.0), &data, &SelectParams::default()).unwrap();
        for s in &m.path {
            println!("{} {:.3e}", s.change, s.criterion);
        }
        let mut names: Vec<String> = m.terms.iter().map(|t| t.basis.name()).collect();
        names.sort();
        assert_eq!(names, ["z", "z'", "z^3"]);
        for t in &m.terms {
            let want = match t.basis.name().as_str() {
                "z" => 2.0,
                "z^3" => 5.0,
                _ => 0.4,
            };
            assert!((t.coefficient - want).abs() < 1e-9, "{} {}", t.basis.name(), t.coefficient);
        }
    }
}
