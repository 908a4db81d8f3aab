//! The dialog's re-binding (seed 001, section 4): binding intervals enter only
//! $F_3$, so every stored point of a run is re-scored under new intervals from
//! its stored state variables, without a simulation, and the best list follows.
//!
//! [`StoredPoints`] holds a run's points as stored (state values in the run's
//! name order, no map per point); [`rescore`] gives every point's parts of F
//! under a set of intervals (100 000 points in a few milliseconds: `cargo bench
//! --bench rescore`); [`Engine::rebound`] gives the report `imita resume RUN
//! --binding ... --max-evals 0` would print, without storing anything (the
//! dashboard's preview while a handle moves). `resume` itself starts its
//! searcher from [`history`] of the same parts, so the two cannot drift apart.

use std::collections::{BTreeMap, HashMap};

use imita_core::Extreme;
use imita_registry::{RawPoint, RunMeta};

use super::objective::{Parts, Scorer};
use super::run::{Best, RunReport, Stored, TaskError};
use super::spec::Task;
use crate::Engine;

/// A run's stored points as stored.
pub struct StoredPoints {
    /// The state variables' names, in the order of each point's values.
    pub names: Vec<String>,
    /// The points, in sequence order.
    pub raw: Vec<RawPoint>,
    index: HashMap<String, usize>,
}

impl StoredPoints {
    /// Wrap the result of [`imita_registry::Results::points_raw`].
    pub fn new(names: Vec<String>, raw: Vec<RawPoint>) -> StoredPoints {
        let index = names.iter().enumerate().map(|(k, n)| (n.clone(), k)).collect();
        StoredPoints { names, raw, index }
    }

    /// Read a run's points from the results database.
    pub fn load(engine: &Engine, id: &str) -> Result<StoredPoints, TaskError> {
        let (names, raw) = engine.results_db()?.points_raw(id)?;
        Ok(StoredPoints::new(names, raw))
    }

    /// How many.
    pub fn len(&self) -> usize {
        self.raw.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.raw.is_empty()
    }

    /// The value of state variable `name` at point `i` (NaN where absent).
    pub fn get(&self, i: usize, name: &str) -> f64 {
        self.index.get(name).and_then(|&k| self.raw[i].state.get(k).copied()).unwrap_or(f64::NAN)
    }

    /// Point `i`'s state variables by name (none for a failed point), as `show` prints them.
    pub fn state_map(&self, i: usize) -> BTreeMap<String, f64> {
        let r = &self.raw[i];
        if r.failure.is_some() {
            return BTreeMap::new();
        }
        self.names.iter().cloned().zip(r.state.iter().copied()).collect()
    }

    /// Add points stored since (a live run's new series).
    pub fn extend(&mut self, names: Vec<String>, raw: Vec<RawPoint>) {
        if names.len() > self.names.len() {
            *self = StoredPoints::new(names, std::mem::take(&mut self.raw));
        }
        self.raw.extend(raw);
    }
}

/// The parts of F of every stored point under `bindings` (name -> interval, overriding the task's).
pub fn rescore(
    task: &Task,
    scorer: &Scorer,
    points: &StoredPoints,
    bindings: &BTreeMap<String, [f64; 2]>,
) -> Vec<Parts> {
    use rayon::prelude::*;
    // the names F reads, resolved to the run's value order once
    let at: Vec<Option<usize>> = scorer.reads(task).iter().map(|n| points.index.get(n).copied()).collect();
    points
        .raw
        .par_iter()
        .with_min_len(4096)
        .map(|r| {
            if r.failure.is_some() {
                scorer.score_reads(task, None, bindings)
            } else {
                let get = |i: usize| at[i].and_then(|k| r.state.get(k).copied()).unwrap_or(f64::NAN);
                scorer.score_reads(task, Some(&get), bindings)
            }
        })
        .collect()
}

/// The search history a re-bound searcher starts from: every stored point with its new F.
pub fn history(points: &StoredPoints, parts: &[Parts]) -> Vec<(Vec<f64>, f64)> {
    points.raw.iter().zip(parts).map(|(r, p)| (r.x.clone(), p.total())).collect()
}

/// The seed of the `rebinds`-th re-binding of a run started with `seed`.
pub fn rebind_seed(seed: u64, rebinds: usize) -> u64 {
    seed.wrapping_add(0x9e37_79b9_7f4a_7c15u64.wrapping_mul(rebinds as u64))
}

/// The bindings of `meta` with `changes` applied, each checked against the task.
pub fn merged_bindings(
    task: &Task,
    meta: &RunMeta,
    changes: &[(String, [f64; 2])],
) -> Result<BTreeMap<String, [f64; 2]>, TaskError> {
    let names: Vec<&str> = task.minimized().iter().map(|m| m.name.as_str()).collect();
    let mut out = meta.bindings.clone();
    for (name, [lo, hi]) in changes {
        if !names.contains(&name.as_str()) {
            return Err(TaskError::Argument(format!(
                "--binding {name}: no minimized quantity `{name}`; the task's are: {}",
                if names.is_empty() { "none (it has a criterion)".to_string() } else { names.join(", ") }
            )));
        }
        if !(lo.is_finite() && hi.is_finite() && lo < hi) {
            return Err(TaskError::Argument(format!("--binding {name}={lo}:{hi}: expected finite LO < HI")));
        }
        out.insert(name.clone(), [*lo, *hi]);
    }
    Ok(out)
}

impl Engine {
    /// The report `imita resume RUN --binding ... --max-evals 0` gives for `changes`, from
    /// `points` (the run's stored points), storing nothing; `parts` receives every point's
    /// parts under the new intervals.
    pub fn rebound(
        &self,
        stored: &Stored,
        points: &StoredPoints,
        changes: &[(String, [f64; 2])],
    ) -> Result<(RunReport, Vec<Parts>), TaskError> {
        let task = &stored.task;
        let mut meta = stored.meta.clone();
        meta.bindings = merged_bindings(task, &meta, changes)?;
        let scorer = Scorer::new(task).map_err(TaskError::Argument)?;
        let parts = rescore(task, &scorer, points, &meta.bindings);
        let searcher = self.task_searcher(task)?;
        let seed = rebind_seed(task.seed, meta.rebinds + 1);
        let state = searcher.start_from(&task.bounds(), task.extremes, seed, &history(points, &parts))?;
        let report = report_on(task, &meta, points, &parts, &state.extremes());
        Ok((report, parts))
    }
}

/// A run's report from its stored points and their parts under the intervals in force:
/// the extremes found, and the best stored point if it is not one of them, F ascending.
pub fn report_on(
    task: &Task,
    meta: &RunMeta,
    points: &StoredPoints,
    parts: &[Parts],
    extremes: &[Extreme],
) -> RunReport {
    // each extreme's stored point (the last stored at its x): a scan per extreme, no index of every point
    let same = |a: &[f64], b: &[f64]| a.len() == b.len() && a.iter().zip(b).all(|(u, v)| u.to_bits() == v.to_bits());
    let mut chosen: Vec<(usize, bool, Option<String>)> = extremes
        .iter()
        .filter_map(|e| points.raw.iter().rposition(|r| same(&r.x, &e.x)).map(|i| (i, e.converged, e.note.clone())))
        .collect();
    let n_extremes = chosen.len();
    let top = (0..parts.len()).min_by(|&a, &b| parts[a].total().total_cmp(&parts[b].total()));
    if let Some(top) = top {
        if !chosen.iter().any(|c| c.0 == top) {
            let note = "the best stored point under the binding intervals in force, not one of the search's extremes";
            chosen.push((top, false, Some(note.into())));
        }
    }
    let mut best: Vec<Best> = chosen
        .into_iter()
        .map(|(i, converged, note)| {
            let p = parts[i];
            let state = points.state_map(i);
            let normalized = task
                .minimized()
                .iter()
                .filter_map(|m| {
                    let b = meta.bindings.get(&m.name).copied().unwrap_or(m.binding);
                    state.get(&m.side.state).map(|v| (m.name.clone(), m.normalized(*v, b)))
                })
                .collect();
            Best {
                x: task.variables.iter().zip(&points.raw[i].x).map(|(v, x)| (v.name.clone(), *x)).collect(),
                f: p.total(),
                f1: p.f1,
                f2: p.f2,
                f3: p.f3,
                state,
                normalized,
                converged,
                note,
            }
        })
        .collect();
    best.sort_by(|a, b| a.f.total_cmp(&b.f));
    let step = best.first().map(|b| Parts { f1: b.f1, f2: b.f2, f3: b.f3 }.step()).unwrap_or(1);
    RunReport {
        run: meta.id.clone(),
        evaluations: meta.evaluations,
        step,
        best,
        extremes: n_extremes,
        simulations: 0,
        stop: meta.status.clone(),
    }
}
