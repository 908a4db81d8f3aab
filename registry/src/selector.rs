//! The learned method selector: a cost model per method fitted to this
//! machine's timing records, with the method's built-in prior where records
//! are lacking.
//!
//! For a method of kind $k$ the model predicts the time per unit of work as
//!
//! $$\ln \frac{t}{w} = \beta_0 + \beta_1 \ln n + \beta_2 (\ln n)^2 + \beta_3 \ln(1 + n_h)
//!   + \beta_4 \ln(1 + n_p) + \beta_5 \ln(1 + n_{nl})$$
//!
//! fitted by ridge-regularized least squares on centred features (the
//! intercept is not penalized) to the records of this machine's fingerprint.
//! Outside the recorded range of a feature the model is held at the range's
//! edge, except in $n$, where it continues along the tangent at the edge, so a
//! method measured up to $n = 200$ keeps its growth rate beyond it. A method
//! with fewer than [`MIN_RECORDS`] records, or whose prior is infinite (a
//! method never chosen automatically, such as fixed-step `newmark`), uses its
//! prior.
//!
//! [`Selected`] applies the same models per operation to dense linear algebra:
//! each `solve`, `solve_spd`, `eigen` and `eigen_symmetric` call goes to the
//! backend predicted fastest at the matrix's order.

use std::collections::HashMap;

use imita_core::linalg::Eigen;
use imita_core::{AnalysisError, DenseLinalg, Features};
use nalgebra::{DMatrix, DVector};

use crate::store::Record;
use crate::Registered;

/// Fewer records than this and a method uses its prior.
pub const MIN_RECORDS: usize = 8;
const P: usize = 5;

/// Where a prediction comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CostSource {
    /// Fitted to this many records.
    Fitted(usize),
    /// The method's built-in prior.
    Prior,
}

/// A predicted time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prediction {
    /// Seconds per unit of work.
    pub seconds: f64,
    /// Fitted or prior.
    pub source: CostSource,
}

#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
struct Fit {
    mean: [f64; P],
    beta: [f64; P],
    intercept: f64,
    lo: [f64; P],
    hi: [f64; P],
    records: usize,
}

fn phi(f: &Features) -> [f64; P] {
    let ln = |x: usize| (1.0 + x as f64).ln();
    let n = (f.n.max(1) as f64).ln();
    [n, n * n, ln(f.n_h), ln(f.n_p), ln(f.n_nonlinear)]
}

impl Fit {
    fn new(rows: &[([f64; P], f64)]) -> Fit {
        let m = rows.len() as f64;
        let mut mean = [0.0; P];
        let mut lo = [f64::INFINITY; P];
        let mut hi = [f64::NEG_INFINITY; P];
        for (x, _) in rows {
            for j in 0..P {
                mean[j] += x[j] / m;
                lo[j] = lo[j].min(x[j]);
                hi[j] = hi[j].max(x[j]);
            }
        }
        let ybar = rows.iter().map(|r| r.1).sum::<f64>() / m;
        let mut a = DMatrix::<f64>::zeros(P, P);
        let mut b = DVector::<f64>::zeros(P);
        for (x, y) in rows {
            for i in 0..P {
                let xi = x[i] - mean[i];
                b[i] += xi * (y - ybar);
                for j in 0..P {
                    a[(i, j)] += xi * (x[j] - mean[j]);
                }
            }
        }
        let ridge = 1e-6 * (a.trace() / P as f64).max(1e-12) + 1e-9;
        for i in 0..P {
            a[(i, i)] += ridge;
        }
        let beta = a.cholesky().map(|c| c.solve(&b)).unwrap_or_else(|| DVector::zeros(P));
        let mut bb = [0.0; P];
        bb.copy_from_slice(beta.as_slice());
        Fit { mean, beta: bb, intercept: ybar, lo, hi, records: rows.len() }
    }

    fn ln_cost(&self, f: &Features) -> f64 {
        let x = phi(f);
        let mut c = [0.0; P];
        for j in 0..P {
            c[j] = x[j].clamp(self.lo[j], self.hi[j]);
        }
        // in ln n: the quadratic at the clamped point, then its tangent
        c[1] = c[0] * c[0];
        let slope = self.beta[0] + 2.0 * self.beta[1] * c[0];
        let mut y = self.intercept + slope * (x[0] - c[0]);
        for j in 0..P {
            y += self.beta[j] * (c[j] - self.mean[j]);
        }
        y
    }
}

/// Cost models of every recorded `(kind, method)`; empty means priors only.
/// Serializable, so that [`crate::journal`] can keep the fitted models and a run need not refit.
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
#[serde(from = "FitRows", into = "FitRows")]
pub struct Selector {
    fits: HashMap<(String, String), Fit>,
}

/// The serialized form of a [`Selector`]: `(kind, method, model)` rows in order.
#[derive(serde::Serialize, serde::Deserialize)]
struct FitRows(Vec<(String, String, Fit)>);

impl From<FitRows> for Selector {
    fn from(rows: FitRows) -> Selector {
        Selector { fits: rows.0.into_iter().map(|(k, m, f)| ((k, m), f)).collect() }
    }
}

impl From<Selector> for FitRows {
    fn from(s: Selector) -> FitRows {
        let mut rows: Vec<_> = s.fits.into_iter().map(|((k, m), f)| (k, m, f)).collect();
        rows.sort_by(|a, b| (&a.0, &a.1).cmp(&(&b.0, &b.1)));
        FitRows(rows)
    }
}

impl Selector {
    /// Fit to the records measured on `machine` (others are ignored).
    pub fn fit(records: &[Record], machine: &str) -> Selector {
        let mut groups: HashMap<(String, String), Vec<([f64; P], f64)>> = HashMap::new();
        for r in records.iter().filter(|r| r.machine == machine) {
            if !(r.seconds > 0.0 && r.seconds.is_finite() && r.work > 0.0) {
                continue;
            }
            groups
                .entry((r.kind.clone(), r.method.clone()))
                .or_default()
                .push((phi(&r.features), (r.seconds / r.work).ln()));
        }
        let fits = groups
            .into_iter()
            .filter(|(_, rows)| rows.len() >= MIN_RECORDS)
            .map(|(k, rows)| (k, Fit::new(&rows)))
            .collect();
        Selector { fits }
    }

    /// How many `(kind, method)` pairs have a fitted model.
    pub fn fitted(&self) -> usize {
        self.fits.len()
    }

    /// The predicted time per unit of work of method `m` (kind `kind`) on a problem with `f`.
    pub fn predict(&self, kind: &str, m: &Registered, f: &Features) -> Prediction {
        self.predict_with(kind, &m.name, &*m.prior_cost, f)
    }

    fn predict_with(&self, kind: &str, name: &str, prior: &dyn Fn(&Features) -> f64, f: &Features) -> Prediction {
        let p = prior(f);
        if !p.is_finite() {
            return Prediction { seconds: f64::INFINITY, source: CostSource::Prior };
        }
        match self.fits.get(&(kind.to_string(), name.to_string())) {
            Some(fit) => Prediction { seconds: fit.ln_cost(f).exp(), source: CostSource::Fitted(fit.records) },
            None => Prediction { seconds: p, source: CostSource::Prior },
        }
    }

    /// Dense linear algebra dispatching each operation by these models.
    pub fn selected(&self, backends: Vec<(Registered, Box<dyn DenseLinalg>)>) -> Selected {
        Selected { selector: self.clone(), backends }
    }
}

/// The linear algebra operations timed and chosen separately.
pub const LINALG_OPS: [&str; 7] = [
    "linalg.solve",
    "linalg.solve-spd",
    "linalg.eigen",
    "linalg.eigen-symmetric",
    "linalg.schur",
    "linalg.inverse",
    "linalg.congruence",
];

/// Whether backend `b` has operation `op` (one of [`LINALG_OPS`]): every backend has all
/// but the fifth; the real Schur form is optional, probed on a 1x1 matrix.
pub fn backend_has(b: &dyn DenseLinalg, op: &str) -> bool {
    op != LINALG_OPS[4] || !matches!(b.schur(&DMatrix::identity(1, 1)), Err(AnalysisError::Unsupported { .. }))
}

/// Dense linear algebra that sends each call to the backend predicted fastest
/// for that operation at that order.
pub struct Selected {
    selector: Selector,
    backends: Vec<(Registered, Box<dyn DenseLinalg>)>,
}

impl Selected {
    /// The backends for operation `op` (one of [`LINALG_OPS`]) at order `n`, the one
    /// predicted fastest first.
    pub fn ranked(&self, op: &str, n: usize) -> Vec<&dyn DenseLinalg> {
        let f = Features { n, ..Features::default() };
        let mut order: Vec<(f64, &dyn DenseLinalg)> =
            self.backends.iter().map(|(m, b)| (self.selector.predict(op, m, &f).seconds, b.as_ref())).collect();
        order.sort_by(|a, b| a.0.total_cmp(&b.0));
        order.into_iter().map(|(_, b)| b).collect()
    }

    /// The backend chosen for operation `op` (one of [`LINALG_OPS`]) at order `n`: the
    /// one predicted fastest among those that have it ([`backend_has`]).
    pub fn choice(&self, op: &str, n: usize) -> &dyn DenseLinalg {
        let ranked = self.ranked(op, n);
        let first = *ranked.first().expect("at least one backend");
        ranked.into_iter().find(|b| backend_has(*b, op)).unwrap_or(first)
    }
}

impl DenseLinalg for Selected {
    fn name(&self) -> &'static str {
        "auto"
    }
    fn solve(&self, a: &DMatrix<f64>, b: &DMatrix<f64>) -> Result<DMatrix<f64>, AnalysisError> {
        self.choice(LINALG_OPS[0], a.nrows()).solve(a, b)
    }
    fn solve_spd(&self, a: &DMatrix<f64>, b: &DMatrix<f64>) -> Result<DMatrix<f64>, AnalysisError> {
        self.choice(LINALG_OPS[1], a.nrows()).solve_spd(a, b)
    }
    fn eigen(&self, a: &DMatrix<f64>) -> Result<Eigen, AnalysisError> {
        self.choice(LINALG_OPS[2], a.nrows()).eigen(a)
    }
    fn eigenvalues(&self, a: &DMatrix<f64>) -> Result<Vec<imita_core::C64>, AnalysisError> {
        self.choice(LINALG_OPS[2], a.nrows()).eigenvalues(a)
    }
    /// The Schur form from the backend predicted fastest for it among those that have one.
    fn schur(&self, a: &DMatrix<f64>) -> Result<(DMatrix<f64>, DMatrix<f64>), AnalysisError> {
        self.choice(LINALG_OPS[4], a.nrows()).schur(a)
    }
    fn eigen_symmetric(&self, a: &DMatrix<f64>) -> Result<(Vec<f64>, DMatrix<f64>), AnalysisError> {
        self.choice(LINALG_OPS[3], a.nrows()).eigen_symmetric(a)
    }
    fn inverse(&self, a: &DMatrix<f64>) -> Result<DMatrix<f64>, AnalysisError> {
        self.choice(LINALG_OPS[5], a.nrows()).inverse(a)
    }
    fn congruence(&self, a: &DMatrix<f64>, q: &DMatrix<f64>) -> Result<DMatrix<f64>, AnalysisError> {
        self.choice(LINALG_OPS[6], a.ncols()).congruence(a, q)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn rec(method: &str, n: usize, nh: usize, seconds: f64, machine: &str) -> Record {
        let mut r =
            Record::now("random", method, Features { n, n_h: nh, n_p: 2, n_nonlinear: 0 }, seconds, 1.0, "train");
        r.machine = machine.into();
        r
    }

    #[test]
    fn a_power_law_is_recovered_and_extrapolated_along_its_slope() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let records: Vec<Record> = (0..40)
            .map(|_| {
                let n = rng.random_range(2..100);
                let nh = rng.random_range(1..8);
                let t = 1e-6 * (n as f64).powi(3) * (1.0 + nh as f64).powf(0.5);
                rec("m", n, nh, t, "here")
            })
            .collect();
        let s = Selector::fit(&records, "here");
        let f = |n, nh| Features { n, n_h: nh, n_p: 2, n_nonlinear: 0 };
        let want = |n: usize, nh: usize| 1e-6 * (n as f64).powi(3) * (1.0 + nh as f64).powf(0.5);
        let fit = &s.fits[&("random".to_string(), "m".to_string())];
        for (n, nh) in [(10, 3), (50, 1), (400, 2)] {
            let got = fit.ln_cost(&f(n, nh)).exp();
            assert!((got / want(n, nh) - 1.0).abs() < 0.02, "n={n}: {got} vs {}", want(n, nh));
        }
    }

    /// A fake backend: `schur` answers its tag in `T[0, 0]`, or is missing.
    struct Fake(&'static str, Option<f64>);

    impl DenseLinalg for Fake {
        fn name(&self) -> &'static str {
            self.0
        }
        fn solve(&self, _: &DMatrix<f64>, b: &DMatrix<f64>) -> Result<DMatrix<f64>, AnalysisError> {
            Ok(b.clone())
        }
        fn solve_spd(&self, _: &DMatrix<f64>, b: &DMatrix<f64>) -> Result<DMatrix<f64>, AnalysisError> {
            Ok(b.clone())
        }
        fn eigen(&self, _: &DMatrix<f64>) -> Result<Eigen, AnalysisError> {
            Ok(Eigen { values: vec![], vectors: DMatrix::zeros(0, 0) })
        }
        fn schur(&self, a: &DMatrix<f64>) -> Result<(DMatrix<f64>, DMatrix<f64>), AnalysisError> {
            match self.1 {
                Some(tag) => Ok((DMatrix::identity(a.nrows(), a.nrows()), DMatrix::from_element(1, 1, tag))),
                None => Err(AnalysisError::Unsupported { method: self.0.into(), reason: "no real Schur form".into() }),
            }
        }
        fn eigen_symmetric(&self, _: &DMatrix<f64>) -> Result<(Vec<f64>, DMatrix<f64>), AnalysisError> {
            Ok((vec![], DMatrix::zeros(0, 0)))
        }
    }

    fn fake(name: &'static str, seconds: f64, tag: Option<f64>) -> (Registered, Box<dyn DenseLinalg>) {
        fn never() -> Box<dyn DenseLinalg> {
            unreachable!("not built in this test")
        }
        let m = Registered {
            name: name.into(),
            kind: imita_core::MethodKind::Linalg,
            version: "0".into(),
            origin: crate::Origin::Builtin("test"),
            description: String::new(),
            handles: String::new(),
            prior_cost: std::sync::Arc::new(move |_: &Features| seconds),
            make: crate::Factory::Linalg(never).into(),
        };
        (m, Box::new(Fake(name, tag)))
    }

    #[test]
    fn schur_goes_to_the_fastest_backend_that_has_one() {
        // the fastest backend has no Schur form; of the two that have one the later
        // listed is predicted faster (the eigen choice's fallback took the first listed)
        let backends = vec![fake("quick", 1.0, None), fake("slow", 3.0, Some(3.0)), fake("fast", 2.0, Some(2.0))];
        let sel = Selector::default().selected(backends);
        let (_, t) = sel.schur(&DMatrix::identity(4, 4)).unwrap();
        assert_eq!(t[(0, 0)], 2.0);
        assert_eq!(sel.choice(LINALG_OPS[2], 4).name(), "quick");
        assert_eq!(sel.choice(LINALG_OPS[4], 4).name(), "fast");
        assert!(
            !backend_has(&Fake("quick", None), LINALG_OPS[4]) && backend_has(&Fake("fast", Some(2.0)), LINALG_OPS[4])
        );
        // none has one: the backends' own refusal
        let none = Selector::default().selected(vec![fake("quick", 1.0, None)]);
        assert!(matches!(none.schur(&DMatrix::identity(2, 2)), Err(AnalysisError::Unsupported { .. })));
    }

    #[test]
    fn records_of_another_machine_are_not_used() {
        let records: Vec<Record> = (1..20).map(|n| rec("m", n, 1, 1.0, "elsewhere")).collect();
        assert_eq!(Selector::fit(&records, "here").fitted(), 0);
        assert_eq!(Selector::fit(&records, "elsewhere").fitted(), 1);
    }
}
