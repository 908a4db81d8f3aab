//! Sections of the criterion (seed 001: "the software easily obtains sections
//! of the criterion functions by varying any parameters in the ranges of
//! interest"): one stored design, one or two of its design variables varied
//! over a range on an even grid, every other variable held, each grid point
//! simulated through the same evaluation path as the search (the task's
//! analyses, in parallel, or on a [`Farm`]'s ranks) and scored under the
//! run's binding intervals in force. A section is stored with its run.
//!
//! Grid: $x_k = lo + k\,(hi - lo)/(N - 1)$, $k = 0..N-1$ per varied variable; for
//! two variables the points run over the second variable fastest.

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, Ordering};

use serde::{Deserialize, Serialize};

use super::objective::Scorer;
use super::run::{Stored, TaskError};
use crate::farm::Farm;
use crate::Engine;

/// What to vary.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct SectionSpec {
    /// The design held: its place in the run's best list (`imita show`), from 1.
    pub design: usize,
    /// The design variables varied (one or two).
    pub vary: Vec<String>,
    /// Their ranges (default: the task's bounds).
    #[serde(default)]
    pub ranges: Vec<[f64; 2]>,
    /// Grid points per varied variable.
    pub points: usize,
}

/// One varied variable.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Axis {
    /// Its name.
    pub name: String,
    /// Its grid values.
    pub values: Vec<f64>,
    /// The held design's value.
    pub design: f64,
}

/// One grid point of a section.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct SectionPoint {
    /// The varied variables' values, in the order of the axes.
    pub at: Vec<f64>,
    /// F.
    #[serde(rename = "F")]
    pub f: f64,
    /// F1.
    #[serde(rename = "F1")]
    pub f1: f64,
    /// F2.
    #[serde(rename = "F2")]
    pub f2: f64,
    /// F3.
    #[serde(rename = "F3")]
    pub f3: f64,
    /// The strategy step a point with these parts is in (1: a pure constraint is violated).
    pub step: u8,
    /// State variables (none where the simulation failed).
    pub state: BTreeMap<String, f64>,
    /// Why the point could not be simulated.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub failure: Option<String>,
}

/// A section of the criterion.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Section {
    /// Its number within the run (0 until stored).
    pub id: i64,
    /// The run.
    pub run: String,
    /// What was asked.
    pub spec: SectionSpec,
    /// The held design's variables.
    pub x: BTreeMap<String, f64>,
    /// The binding intervals in force that scored it.
    pub bindings: BTreeMap<String, [f64; 2]>,
    /// The varied variables.
    pub axes: Vec<Axis>,
    /// The grid points.
    pub points: Vec<SectionPoint>,
    /// False if it was cancelled before its last point (then it is not stored).
    pub complete: bool,
}

/// Progress and cancellation of a section.
#[derive(Default)]
pub struct SectionControl<'a> {
    /// Told (done, total) after every batch.
    pub progress: Option<&'a (dyn Fn(usize, usize) + Sync)>,
    /// Set to stop after the batch in progress.
    pub cancel: Option<&'a AtomicBool>,
    /// Worker threads (default: all cores).
    pub threads: Option<usize>,
}

fn linspace(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    if n == 1 {
        return vec![0.5 * (lo + hi)];
    }
    (0..n).map(|k| if k + 1 == n { hi } else { lo + (hi - lo) * k as f64 / (n - 1) as f64 }).collect()
}

impl Engine {
    /// Simulate a section through one of `stored`'s designs and (if complete) store it with the run.
    pub fn section(
        &self,
        stored: &Stored,
        spec: &SectionSpec,
        control: &SectionControl<'_>,
        farm: Option<&dyn Farm>,
    ) -> Result<Section, TaskError> {
        let task = &stored.task;
        let report = self.stored_report(stored)?;
        let bad = |m: String| Err(TaskError::Argument(m));
        if spec.design == 0 || spec.design > report.best.len() {
            return bad(format!(
                "--design {}: the run has {} designs in its best list (`imita show {}`), numbered from 1",
                spec.design,
                report.best.len(),
                stored.meta.id
            ));
        }
        if spec.vary.is_empty() || spec.vary.len() > 2 {
            return bad(format!("--vary: expected one or two design variables, found {}", spec.vary.len()));
        }
        if !spec.ranges.is_empty() && spec.ranges.len() != spec.vary.len() {
            return bad(format!("--range: {} ranges for {} varied variables", spec.ranges.len(), spec.vary.len()));
        }
        if spec.points < 2 || spec.points.pow(spec.vary.len() as u32) > 1_000_000 {
            return bad(format!("--points {}: expected at least 2 (and at most a million grid points)", spec.points));
        }
        let design = &report.best[spec.design - 1];
        let names: Vec<&str> = task.variables.iter().map(|v| v.name.as_str()).collect();
        let mut slots = Vec::new();
        let mut axes = Vec::new();
        for (k, name) in spec.vary.iter().enumerate() {
            let Some(slot) = names.iter().position(|n| n == name) else {
                return bad(format!(
                    "--vary {name}: no design variable `{name}`; the task's are: {}",
                    names.join(", ")
                ));
            };
            if slots.contains(&slot) {
                return bad(format!("--vary {name}: named twice"));
            }
            let v = &task.variables[slot];
            let [lo, hi] = spec.ranges.get(k).copied().unwrap_or([v.min, v.max]);
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                return bad(format!("--range {lo}:{hi} for {name}: expected finite LO < HI"));
            }
            slots.push(slot);
            axes.push(Axis { name: name.clone(), values: linspace(lo, hi, spec.points), design: design.x[name] });
        }
        let base: Vec<f64> = task.variables.iter().map(|v| design.x[&v.name]).collect();
        let grid: Vec<Vec<f64>> = match axes.as_slice() {
            [a] => a.values.iter().map(|&u| vec![u]).collect(),
            [a, b] => a.values.iter().flat_map(|&u| b.values.iter().map(move |&w| vec![u, w])).collect(),
            _ => unreachable!("one or two axes"),
        };
        let xs: Vec<Vec<f64>> = grid
            .iter()
            .map(|at| {
                let mut x = base.clone();
                for (s, v) in slots.iter().zip(at) {
                    x[*s] = *v;
                }
                x
            })
            .collect();
        let scorer = Scorer::new(task).map_err(TaskError::Argument)?;
        let bindings = stored.meta.bindings.clone();
        let threads = control.threads.unwrap_or_else(rayon::current_num_threads).max(1);
        let batch = (4 * threads).max(8);
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|e| TaskError::Argument(format!("thread pool: {e}")))?;
        let mut points = Vec::with_capacity(xs.len());
        let mut complete = true;
        for (chunk, ats) in xs.chunks(batch).zip(grid.chunks(batch)) {
            if control.cancel.is_some_and(|c| c.load(Ordering::SeqCst)) {
                complete = false;
                break;
            }
            let texts: Vec<String> = match farm {
                Some(f) => f.map(chunk),
                None => {
                    use rayon::prelude::*;
                    pool.install(|| chunk.par_iter().map(|x| crate::farm::task_work(self, task, x)).collect())
                }
            };
            for (at, text) in ats.iter().zip(texts) {
                let got = crate::farm::task_result(&text);
                let p = scorer.score(task, got.as_ref().ok(), &bindings);
                points.push(SectionPoint {
                    at: at.clone(),
                    f: p.total(),
                    f1: p.f1,
                    f2: p.f2,
                    f3: p.f3,
                    step: p.step(),
                    state: got.as_ref().cloned().unwrap_or_default(),
                    failure: got.err(),
                });
            }
            if let Some(pr) = control.progress {
                pr(points.len(), xs.len());
            }
        }
        let mut section = Section {
            id: 0,
            run: stored.meta.id.clone(),
            spec: spec.clone(),
            x: design.x.clone(),
            bindings,
            axes,
            points,
            complete,
        };
        if complete {
            let text = serde_json::to_string(&section)
                .map_err(|e| TaskError::Argument(format!("the section cannot be stored: {e}")))?;
            section.id = self.results_db()?.put_section(&stored.meta.id, &text)?;
        }
        Ok(section)
    }

    /// The sections stored with a run, oldest first.
    pub fn sections(&self, id: &str) -> Result<Vec<Section>, TaskError> {
        let store = self.results_db()?;
        store
            .sections(id)?
            .into_iter()
            .map(|row| {
                let mut s: Section =
                    serde_json::from_str(&row.data).map_err(|e| imita_registry::ResultsError::Damaged {
                        path: store.path().to_path_buf(),
                        run: id.to_string(),
                        detail: format!("section {}: {e}", row.id),
                    })?;
                s.id = row.id;
                Ok(s)
            })
            .collect()
    }
}
