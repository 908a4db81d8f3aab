//! Teaching the method selector: a planned experiment over the features, and
//! its evaluation on held-out problems.
//!
//! [`Engine::train`] walks a Sobol (LP-tau) design over log ranges of the
//! features of each kind, builds a synthetic problem at every design point
//! (seeded random chains: non-classically damped with correlation-type
//! excitations for `random`; proportionally damped for `eigen`, where both
//! eigen methods apply; forced with piecewise-linear links for `transient`;
//! random well-conditioned matrices for the seven `linalg` operations), times
//! every applicable method (the median of several repeats) and stores the
//! records. The kinds take turns, so a budget that runs out leaves none empty.
//!
//! [`Engine::evaluate`] builds problems at sizes the design did not contain,
//! asks the selector for its choice, then measures every applicable method
//! and reports how often the choice was within 1.25x of the fastest and the
//! mean regret $t_{chosen} / t_{fastest} - 1$.

use std::collections::{BTreeMap, BTreeSet};
use std::time::Instant;

use imita_core::eigen::EigenProblem;
use imita_core::random::RandomProblem;
use imita_core::sobol::Sobol;
use imita_core::transient::TransientProblem;
use imita_core::{AnalysisError, Context, Features};
use imita_registry::selector::LINALG_OPS;
use imita_registry::store::Record;
use imita_registry::Buildable;
use nalgebra::DMatrix;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::{Engine, TransientSettings};

/// The kinds of method the selector is trained on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize)]
pub enum TrainKind {
    /// Dense linear algebra backends, per operation.
    Linalg,
    /// Eigen solvers.
    Eigen,
    /// Stationary random response methods.
    Random,
    /// Transient integration methods.
    Transient,
}

impl TrainKind {
    /// Every kind.
    pub const ALL: [TrainKind; 4] = [TrainKind::Linalg, TrainKind::Eigen, TrainKind::Random, TrainKind::Transient];

    /// Its name on the command line.
    pub fn as_str(self) -> &'static str {
        match self {
            TrainKind::Linalg => "linalg",
            TrainKind::Eigen => "eigen",
            TrainKind::Random => "random",
            TrainKind::Transient => "transient",
        }
    }

    /// Parse a name.
    pub fn parse(s: &str) -> Option<TrainKind> {
        Self::ALL.into_iter().find(|k| k.as_str() == s)
    }
}

/// Settings of training and evaluation.
#[derive(Debug, Clone)]
pub struct TrainOptions {
    /// The kinds to measure.
    pub kinds: Vec<TrainKind>,
    /// Wall-clock budget (s); the design point under way is finished.
    pub budget: f64,
    /// Seed of the synthetic problems.
    pub seed: u64,
    /// A method predicted to need longer than this for one run (s) is not run.
    pub max_run: f64,
    /// Repeats are added until their total reaches this (s), between 3 and 15.
    pub min_total: f64,
}

impl Default for TrainOptions {
    fn default() -> Self {
        TrainOptions { kinds: TrainKind::ALL.to_vec(), budget: 120.0, seed: 1, max_run: 3.0, min_total: 0.03 }
    }
}

/// Where training has got to (for a progress display).
#[derive(Debug, Clone)]
pub struct Progress {
    /// Seconds spent.
    pub elapsed: f64,
    /// Design points done.
    pub points: usize,
    /// Records measured.
    pub records: usize,
    /// The point just done, e.g. `random n=12 n_h=3`.
    pub last: String,
}

/// One held-out case of an evaluation.
#[derive(Debug, Clone, Serialize)]
pub struct EvalCase {
    /// The kind (`random`, `linalg.eigen`, ...).
    pub kind: String,
    /// Its features.
    pub features: Features,
    /// The selector's choice.
    pub chosen: String,
    /// The method measured fastest.
    pub fastest: String,
    /// `t_chosen / t_fastest - 1`.
    pub regret: f64,
}

/// Summary of one kind's cases.
#[derive(Debug, Clone, Default, Serialize)]
pub struct KindScore {
    /// Cases.
    pub cases: usize,
    /// Fraction chosen within 1.25x of the fastest.
    pub within_1_25: f64,
    /// Mean regret.
    pub mean_regret: f64,
}

/// The result of [`Engine::evaluate`].
#[derive(Debug, Clone, Serialize)]
pub struct Evaluation {
    /// Cases.
    pub cases: usize,
    /// Fraction chosen within 1.25x of the fastest.
    pub within_1_25: f64,
    /// Mean regret.
    pub mean_regret: f64,
    /// Per kind.
    pub by_kind: BTreeMap<String, KindScore>,
    /// Every case.
    pub detail: Vec<EvalCase>,
}

fn log_range(u: f64, lo: f64, hi: f64) -> usize {
    (lo.ln() + u * (hi.ln() - lo.ln())).exp().round() as usize
}

/// The sizes the training design uses: $\mathrm{round}(2^{k/2})$, so 1, 2, 3, 4, 6, 8, 11, 16, 23, 32, 45, ...
/// Evaluation uses only sizes between them.
pub fn is_level(n: usize) -> bool {
    (0..40).any(|k| (2f64.powf(k as f64 / 2.0)).round() as usize == n)
}

/// The design level nearest to `n` in log scale.
fn nearest_level(n: usize) -> usize {
    let k = (2.0 * (n.max(1) as f64).log2()).round();
    (2f64.powf(k / 2.0)).round() as usize
}

/// The features of design point `u` (in the unit cube) of a kind.
fn design(kind: TrainKind, u: &[f64]) -> Features {
    match kind {
        TrainKind::Linalg => Features { n: log_range(u[0], 2.0, 300.0), ..Features::default() },
        TrainKind::Eigen => Features { n: log_range(u[0], 1.0, 120.0), ..Features::default() },
        TrainKind::Random => Features {
            n: log_range(u[0], 1.0, 100.0),
            n_h: log_range(u[1], 1.0, 8.0),
            n_p: log_range(u[2], 1.0, 8.0),
            n_nonlinear: 0,
        },
        TrainKind::Transient => {
            let n = log_range(u[0], 1.0, 12.0);
            Features {
                n,
                n_h: log_range(u[1], 1.0, 3.0),
                n_p: log_range(u[2], 1.0, 4.0),
                n_nonlinear: ((n + 1) as f64 * u[3]).floor().min(n as f64) as usize,
            }
        }
    }
}

const DESIGN_DIM: usize = 4;

/// A seeded chain model of `f.n` bodies for `kind` (see the module docs).
pub fn synthetic_model(kind: TrainKind, f: &Features, seed: u64) -> String {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let n = f.n.max(1);
    let mut s = format!("[model]\nname = \"synthetic {} {seed}\"\nstructure = \"chain\"\n", kind.as_str());
    for i in 0..n {
        s += &format!("[[bodies]]\nname = \"b{i}\"\nmass = {}\n", rng.random_range(0.5..5.0));
    }
    for i in 0..n {
        let other = if i == 0 { "ground".to_string() } else { format!("b{}", i - 1) };
        let k = 10f64.powf(rng.random_range(2.5..3.5));
        let c = match kind {
            TrainKind::Eigen => 1e-3 * k,
            _ => rng.random_range(0.02..0.2) * k.sqrt(),
        };
        s += &format!("[[links]]\nname = \"k{i}\"\nbodies = [\"b{i}\", \"{other}\"]\nstiffness = {k}\ndamping = {c}\n");
        if kind == TrainKind::Transient && i < f.n_nonlinear {
            let side = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
            s += &format!(
                "characteristic = {{ kind = \"piecewise\", switch = {}, stiffness = [0.0, {}] }}\n",
                side * rng.random_range(0.002..0.01),
                rng.random_range(1.0..3.0) * k
            );
        }
    }
    for h in 0..f.n_h.max(1) {
        let body = rng.random_range(0..n);
        match kind {
            TrainKind::Transient => {
                s += &format!(
                    "[[excitations]]\nname = \"x{h}\"\nkind = \"polyharmonic\"\nbody = \"b{body}\"\n\
                     harmonics = [{{ amplitude = {}, frequency = {} }}]\n",
                    rng.random_range(5.0..20.0),
                    rng.random_range(5.0..40.0)
                );
            }
            _ => {
                s += &format!(
                    "[[excitations]]\nname = \"x{h}\"\nkind = \"random\"\nbody = \"b{body}\"\n\
                     correlation = {{ variance = {}, alpha = {}, beta = {} }}\n",
                    rng.random_range(0.5..10.0),
                    rng.random_range(0.5..5.0),
                    rng.random_range(0.0..30.0)
                );
            }
        }
    }
    for p in 0..f.n_p {
        s += &format!("[[outputs]]\nname = \"y{p}\"\nkind = \"displacement\"\nbody = \"b{}\"\n", p % n);
    }
    s
}

/// A seeded problem of one kind.
enum Case {
    Linalg(Vec<(String, DMatrix<f64>, DMatrix<f64>)>),
    Eigen(EigenProblem),
    Random(RandomProblem),
    Transient(TransientProblem),
}

/// Time `f`: the median of 3 to 15 runs, added until they total `min_total`;
/// one run if the first takes longer than `max_run`.
fn median_time(o: &TrainOptions, mut f: impl FnMut() -> Result<(), AnalysisError>) -> Result<f64, AnalysisError> {
    let mut once = || -> Result<f64, AnalysisError> {
        let t = Instant::now();
        f()?;
        Ok(t.elapsed().as_secs_f64())
    };
    let first = once()?;
    if first > o.max_run {
        return Ok(first);
    }
    let mut times = vec![first];
    while times.len() < 3 || (times.iter().sum::<f64>() < o.min_total && times.len() < 15) {
        times.push(once()?);
    }
    times.sort_by(f64::total_cmp);
    Ok(times[times.len() / 2])
}

/// A measurement of one method on one case.
struct Measured {
    kind: String,
    method: String,
    features: Features,
    seconds: f64,
    work: f64,
}

impl Engine {
    fn case(&self, kind: TrainKind, f: &Features, seed: u64) -> Result<Case, AnalysisError> {
        if kind == TrainKind::Linalg {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let n = f.n;
            let g = DMatrix::from_fn(n, n, |_, _| rng.random_range(-1.0..1.0));
            let spd = &g * g.transpose() + DMatrix::identity(n, n) * n as f64;
            let spd_congruence = spd.clone();
            let general = &g + DMatrix::identity(n, n) * (2.0 * n as f64).sqrt();
            let b = DMatrix::from_fn(n, n, |_, _| rng.random_range(-1.0..1.0));

            return Ok(Case::Linalg(vec![
                (LINALG_OPS[0].into(), general.clone(), b.clone()),
                (LINALG_OPS[1].into(), spd.clone(), b),
                (LINALG_OPS[2].into(), general.clone(), DMatrix::zeros(0, 0)),
                (LINALG_OPS[3].into(), spd, DMatrix::zeros(0, 0)),
                (LINALG_OPS[4].into(), general.clone(), DMatrix::zeros(0, 0)),
                (LINALG_OPS[5].into(), general.clone(), DMatrix::zeros(0, 0)),
                (LINALG_OPS[6].into(), general, spd_congruence),
            ]));
        }
        let text = synthetic_model(kind, f, seed);
        let model = self.parse_model("<synthetic>", &text).map_err(|e| AnalysisError::Numerical(e.to_string()))?;
        let system = imita_core::assemble::assemble(&model)?;
        Ok(match kind {
            TrainKind::Eigen => Case::Eigen(EigenProblem { system, features: model.features(), shapes: false }),
            TrainKind::Random => Case::Random(RandomProblem::new(&model, system, 1e-10)?),
            _ => {
                let settings = TransientSettings { t_end: 1.0, dt: 2e-3, ..TransientSettings::default() };
                Case::Transient(self.transient_problem(&model, settings)?)
            }
        })
    }

    /// Measure every applicable method of a problem's kind (those predicted
    /// slower than `max_run`, or with an infinite prior, are left out).
    /// `eligible`: only the methods automatic choice may take (those that can meet the
    /// tolerance asked), for judging the choice; training times every applicable one.
    fn measure_all<P: Buildable>(&self, p: &P, o: &TrainOptions, eligible: bool) -> Vec<Measured> {
        let linalg = match self.registry.linalg_auto() {
            Ok(l) => l,
            Err(_) => return vec![],
        };
        let mut out = Vec::new();
        let cands = if eligible { self.registry.candidates(p) } else { self.registry.applicable(p) };
        for c in cands {
            if !c.trained {
                continue;
            }
            let Ok(pred) = c.prediction else { continue };
            if !(pred.seconds * p.work() <= o.max_run) {
                continue;
            }
            let Ok(solver) = self.registry.choose(Some(&c.name), p) else { continue };
            let ctx = Context { linalg: linalg.as_ref(), inner: Some(&self.registry) };
            if let Ok(seconds) = median_time(o, || solver.solve(p, &ctx).map(|_| ())) {
                out.push(Measured {
                    kind: P::KIND.as_str().into(),
                    method: c.name,
                    features: p.features(),
                    seconds,
                    work: p.work(),
                });
            }
        }
        out
    }

    fn measure_case(&self, case: &Case, o: &TrainOptions, eligible: bool) -> Vec<Measured> {
        match case {
            Case::Eigen(p) => self.measure_all(p, o, eligible),
            Case::Random(p) => self.measure_all(p, o, eligible),
            Case::Transient(p) => self.measure_all(p, o, eligible),
            Case::Linalg(ops) => {
                let mut out = Vec::new();
                for (m, l) in self.registry.linalg_backends() {
                    for (op, a, b) in ops {
                        let run = || -> Result<(), AnalysisError> {
                            match op.as_str() {
                                "linalg.solve" => l.solve(a, b).map(|_| ()),
                                "linalg.solve-spd" => l.solve_spd(a, b).map(|_| ()),
                                "linalg.eigen" => l.eigen(a).map(|_| ()),
                                "linalg.schur" => l.schur(a).map(|_| ()),
                                "linalg.inverse" => l.inverse(a).map(|_| ()),
                                "linalg.congruence" => l.congruence(a, b).map(|_| ()),
                                _ => l.eigen_symmetric(a).map(|_| ()),
                            }
                        };
                        if let Ok(seconds) = median_time(o, run) {
                            let features = Features { n: a.nrows(), ..Features::default() };
                            out.push(Measured {
                                kind: op.clone(),
                                method: m.name.clone(),
                                features,
                                seconds,
                                work: 1.0,
                            });
                        }
                    }
                }
                out
            }
        }
    }

    /// Run the planned experiment for `o.budget` seconds and store its records;
    /// returns how many were stored. `progress` is called after every design point.
    pub fn train(&self, o: &TrainOptions, progress: &mut dyn FnMut(&Progress)) -> Result<usize, AnalysisError> {
        let start = Instant::now();
        let mut sobol: Vec<Sobol> = o.kinds.iter().map(|_| Sobol::new(DESIGN_DIM).expect("dimension 4")).collect();
        let mut stored = 0;
        let mut points = 0;
        'outer: loop {
            for (i, &kind) in o.kinds.iter().enumerate() {
                if start.elapsed().as_secs_f64() >= o.budget {
                    break 'outer;
                }
                let u = sobol[i].next_point();
                let mut f = design(kind, &u);
                f.n = nearest_level(f.n);
                f.n_nonlinear = f.n_nonlinear.min(f.n);
                let seed = o.seed.wrapping_mul(1_000_003).wrapping_add(points as u64);
                let case = self.case(kind, &f, seed)?;
                let measured = self.measure_case(&case, o, false);
                let records: Vec<Record> = measured
                    .iter()
                    .map(|m| Record::now(&m.kind, &m.method, m.features, m.seconds, m.work, "train"))
                    .collect();
                self.record(&records);
                stored += records.len();
                points += 1;
                progress(&Progress {
                    elapsed: start.elapsed().as_secs_f64(),
                    points,
                    records: stored,
                    last: format!("{} n={} n_h={} n_p={} n_nl={}", kind.as_str(), f.n, f.n_h, f.n_p, f.n_nonlinear),
                });
            }
        }
        Ok(stored)
    }

    /// Evaluate the selector on `cases` held-out problems per kind, at sizes
    /// the training design does not use (see [`is_level`]), within `o.budget` seconds.
    pub fn evaluate(&self, o: &TrainOptions, cases: usize) -> Result<Evaluation, AnalysisError> {
        let start = Instant::now();
        let mut rng = ChaCha8Rng::seed_from_u64(o.seed ^ 0x5eed_e7a1);
        let mut detail = Vec::new();
        'outer: for k in 0..cases {
            for &kind in &o.kinds {
                if start.elapsed().as_secs_f64() >= o.budget {
                    break 'outer;
                }
                let f = loop {
                    let u: Vec<f64> = (0..DESIGN_DIM).map(|_| rng.random::<f64>()).collect();
                    let f = design(kind, &u);
                    if !is_level(f.n) {
                        break f;
                    }
                };
                let case = self.case(kind, &f, 0xe7a1_0000 + k as u64)?;
                detail.extend(self.judge(&case, o));
            }
        }
        Ok(summarize(detail))
    }

    fn judge(&self, case: &Case, o: &TrainOptions) -> Vec<EvalCase> {
        let chosen: Vec<(String, String, Features)> = match case {
            Case::Eigen(p) => self.choice_of(p),
            Case::Random(p) => self.choice_of(p),
            Case::Transient(p) => self.choice_of(p),
            Case::Linalg(ops) => {
                let sel = self.registry.selector().selected(self.registry.linalg_backends());
                ops.iter()
                    .map(|(op, a, _)| {
                        (
                            op.clone(),
                            sel.choice(op, a.nrows()).name().to_string(),
                            Features { n: a.nrows(), ..Default::default() },
                        )
                    })
                    .collect()
            }
        };
        let measured = self.measure_case(case, o, true);
        let mut out = Vec::new();
        for (kind, pick, features) in chosen {
            let times: Vec<&Measured> = measured.iter().filter(|m| m.kind == kind).collect();
            let Some(best) = times.iter().min_by(|a, b| a.seconds.total_cmp(&b.seconds)) else { continue };
            let Some(got) = times.iter().find(|m| m.method == pick) else { continue };
            out.push(EvalCase {
                kind,
                features,
                chosen: pick,
                fastest: best.method.clone(),
                regret: got.seconds / best.seconds - 1.0,
            });
        }
        out
    }

    fn choice_of<P: Buildable>(&self, p: &P) -> Vec<(String, String, Features)> {
        match self.registry.candidates(p).into_iter().find(|c| c.prediction.is_ok()) {
            Some(c) => vec![(P::KIND.as_str().to_string(), c.name, p.features())],
            None => vec![],
        }
    }
}

fn score<'a>(cases: impl Iterator<Item = &'a EvalCase>) -> KindScore {
    let regrets: Vec<f64> = cases.map(|c| c.regret).collect();
    let n = regrets.len();
    if n == 0 {
        return KindScore::default();
    }
    KindScore {
        cases: n,
        within_1_25: regrets.iter().filter(|r| **r <= 0.25).count() as f64 / n as f64,
        mean_regret: regrets.iter().sum::<f64>() / n as f64,
    }
}

fn summarize(detail: Vec<EvalCase>) -> Evaluation {
    let kinds: BTreeSet<String> = detail.iter().map(|c| c.kind.clone()).collect();
    let by_kind = kinds.into_iter().map(|k| (k.clone(), score(detail.iter().filter(|c| c.kind == k)))).collect();
    let all = score(detail.iter());
    Evaluation { cases: all.cases, within_1_25: all.within_1_25, mean_regret: all.mean_regret, by_kind, detail }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn synthetic_models_of_every_kind_parse_and_have_the_asked_features() {
        let e = Engine::new().unwrap();
        for kind in [TrainKind::Eigen, TrainKind::Random, TrainKind::Transient] {
            for u in [[0.0, 0.0, 0.0, 0.0], [0.5, 0.3, 0.9, 0.7], [0.999, 0.999, 0.999, 0.999]] {
                let f = design(kind, &u);
                let m = e.parse_model("synthetic", &synthetic_model(kind, &f, 4)).unwrap();
                let got = m.features();
                assert_eq!((got.n, got.n_h, got.n_p), (f.n, f.n_h.max(1), f.n_p), "{kind:?} {u:?}");
                assert_eq!(got.n_nonlinear, if kind == TrainKind::Transient { f.n_nonlinear } else { 0 });
            }
        }
    }

    #[test]
    fn design_levels_are_half_octaves() {
        let levels: Vec<usize> = (1..=64).filter(|&n| is_level(n)).collect();
        assert_eq!(levels, vec![1, 2, 3, 4, 6, 8, 11, 16, 23, 32, 45, 64]);
        assert_eq!(nearest_level(20), 23);
        assert_eq!(nearest_level(13), 11);
    }

    #[test]
    fn the_design_spans_the_stated_ranges() {
        let f0 = design(TrainKind::Random, &[0.0; 4]);
        let f1 = design(TrainKind::Random, &[1.0; 4]);
        assert_eq!((f0.n, f0.n_h, f0.n_p), (1, 1, 1));
        assert_eq!((f1.n, f1.n_h, f1.n_p), (100, 8, 8));
    }
}
