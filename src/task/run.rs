//! Runs of an optimization task: the search driven over the task's objective,
//! every series committed to the results database (points, state variables,
//! checkpoint) in one transaction, resumption after an interruption, and the
//! dialog's re-binding: new binding intervals re-score every stored point from
//! its state variables (no simulation) and the searcher starts again from the
//! re-ranked points.

use std::cell::RefCell;
use std::collections::{BTreeMap, HashMap};
use std::ops::ControlFlow;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

use imita_core::search::{drive, drive_series, Checkpoint, Checkpointer, DriveOptions, SeriesReport, Stop};
use imita_core::{AnalysisError, Bounds, Extreme, ModelError, SearchState};
use imita_registry::{PointRow, Results, ResultsError, RunMeta, StoreError};
use serde::Serialize;

use super::design::Template;
use super::evaluate::state_at;
use super::objective::{Parts, Scorer};
use super::rebind::{history, merged_bindings, rebind_seed, report_on, rescore, StoredPoints};
use super::spec::Task;
use crate::farm::Farm;
use crate::Engine;

/// Errors of a task run.
#[non_exhaustive]
#[derive(Debug, thiserror::Error)]
pub enum TaskError {
    /// The task or its model is bad input.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// The search could not run.
    #[error(transparent)]
    Analysis(#[from] AnalysisError),
    /// The timing database failed.
    #[error(transparent)]
    Store(#[from] StoreError),
    /// The results database failed.
    #[error(transparent)]
    Results(#[from] ResultsError),
    /// Runs need the results database.
    #[error("{0}")]
    NoDatabase(String),
    /// No such run.
    #[error("no run `{id}` in the database; runs: {known}")]
    UnknownRun {
        /// The name asked for.
        id: String,
        /// The names stored.
        known: String,
    },
    /// A run of that name exists.
    #[error("a run `{0}` already exists: resume it with `imita resume {0}` or choose another --run")]
    RunExists(String),
    /// A bad argument (a binding interval).
    #[error("{0}")]
    Argument(String),
}

/// How to run.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// The run's name (default: the task file's stem and a number).
    pub run: Option<String>,
    /// Evaluation budget: total for a new run, additional for a resumed one.
    pub max_evals: Option<usize>,
    /// Seed (default: the task's).
    pub seed: Option<u64>,
    /// Worker threads (default: all cores).
    pub threads: Option<usize>,
    /// Told after every committed series (the command line draws its bar or lines from it).
    pub progress: Option<RunObserver>,
    /// Set (by a signal handler, say) to stop after the series in progress: it is
    /// committed and the run is left `interrupted`, ready to resume.
    pub stop: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
}

/// Where a run is, after a committed series.
#[derive(Debug, Clone, Copy)]
pub struct RunProgress {
    /// Evaluations stored so far (across resumptions).
    pub evaluations: usize,
    /// Where this invocation stops.
    pub budget: usize,
    /// The parts of F of the best point so far.
    pub best: Option<Parts>,
    /// Distinct extremes the searcher would return now (the final report's count).
    pub extremes: usize,
}

/// A callback told a run's [`RunProgress`].
#[derive(Clone)]
pub struct RunObserver(pub std::sync::Arc<dyn Fn(&RunProgress) + Send + Sync>);

impl std::fmt::Debug for RunObserver {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("RunObserver(..)")
    }
}

/// One of the best designs.
#[derive(Debug, Clone, Serialize)]
pub struct Best {
    /// Design variables by name.
    pub x: BTreeMap<String, f64>,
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
    /// State variables.
    pub state: BTreeMap<String, f64>,
    /// Normalized minimized quantities (MQN) by name.
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub normalized: BTreeMap<String, f64>,
    /// Whether it is a converged local minimum of the search's objective (see
    /// [`imita_core::Extreme::converged`]); the best stored point that is not one of the
    /// extremes is not.
    pub converged: bool,
    /// Why it is not `converged`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
}

/// What a run (or a resumption) reports.
#[derive(Debug, Clone, Serialize)]
pub struct RunReport {
    /// The run's name.
    pub run: String,
    /// Evaluations stored for the run (across resumptions).
    pub evaluations: usize,
    /// The strategy step of the best point: 1, 2 or 3.
    pub step: u8,
    /// The distinct extremes found, best first (and the best stored point, if it is not one of them).
    pub best: Vec<Best>,
    /// How many of `best` are the searcher's distinct extremes.
    pub extremes: usize,
    /// Simulations made by this invocation (re-scoring makes none).
    pub simulations: usize,
    /// Why it stopped: `finished`, `budget` or `interrupted`.
    pub stop: String,
}

fn key(x: &[f64]) -> Vec<u64> {
    x.iter().map(|v| v.to_bits()).collect()
}

fn stop_name(s: Stop) -> &'static str {
    match s {
        Stop::Finished => "finished",
        Stop::Budget => "budget",
        Stop::Interrupted => "interrupted",
    }
}

fn now() -> u64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_secs()).unwrap_or(0)
}

impl Task {
    /// The search box.
    pub fn bounds(&self) -> Bounds {
        Bounds {
            lower: self.variables.iter().map(|v| v.min).collect(),
            upper: self.variables.iter().map(|v| v.max).collect(),
        }
    }
}

/// A stored run with its task, ready to continue or to show.
#[derive(Clone)]
pub struct Stored {
    /// The run.
    pub meta: RunMeta,
    /// Its task, rebuilt from the stored texts.
    pub task: Task,
}

impl Engine {
    pub(crate) fn results_db(&self) -> Result<&Results, TaskError> {
        match self.results() {
            Some(r) => Ok(r?),
            None => Err(TaskError::NoDatabase(
                "optimization runs are kept in the results database, and this engine has none (--no-db was given)"
                    .into(),
            )),
        }
    }

    /// Read a task file (and its model) through this engine's catalogue.
    pub fn load_task(&self, file: &str) -> Result<Task, ModelError> {
        Task::read(file, &|f, t| self.parse_model(f, t))
    }

    /// The report of a stored run as it stands: its extremes scored under the binding
    /// intervals in force (what `imita show` prints).
    pub fn stored_report(&self, stored: &Stored) -> Result<RunReport, TaskError> {
        let extremes: Vec<Extreme> = serde_json::from_str(&stored.meta.extremes).unwrap_or_default();
        self.report(&stored.task, &stored.meta, &extremes)
    }

    /// A stored run and its task.
    pub fn stored_run(&self, id: &str) -> Result<Stored, TaskError> {
        let store = self.results_db()?;
        let Some(meta) = store.run(id)? else {
            let known: Vec<String> = store.runs()?.into_iter().map(|m| m.id).collect();
            return Err(TaskError::UnknownRun {
                id: id.into(),
                known: if known.is_empty() { "none".into() } else { known.join(", ") },
            });
        };
        let missing = |what: &str| ResultsError::Damaged {
            path: store.path().to_path_buf(),
            run: id.to_string(),
            detail: format!("its {what} text is missing"),
        };
        let task_text = store.text(&meta.task_hash)?.ok_or_else(|| missing("task"))?;
        let model_text = store.text(&meta.model_hash)?.ok_or_else(|| missing("model"))?;
        let template = Template { file: meta.model_file.clone(), text: model_text };
        let task = Task::parse(&meta.task_file, &task_text, template, &|f, t| self.parse_model(f, t))?;
        Ok(Stored { meta, task })
    }

    /// Start a run of the task in `file`.
    pub fn optimize(&self, file: &str, o: &RunOptions) -> Result<RunReport, TaskError> {
        self.optimize_with(file, o, None)
    }

    /// [`Engine::optimize`] with the trial points of every series evaluated by `farm`.
    pub fn optimize_with(&self, file: &str, o: &RunOptions, farm: Option<&dyn Farm>) -> Result<RunReport, TaskError> {
        if o.max_evals == Some(0) {
            return Err(TaskError::Argument(
                "--max-evals 0: a new run needs at least one evaluation (resume takes 0, to re-score)".into(),
            ));
        }
        let store = self.results_db()?;
        let task = self.load_task(file)?;
        let id = match &o.run {
            Some(r) => {
                if r.is_empty() || r.contains('\0') {
                    return Err(TaskError::Argument(format!("--run `{r}`: expected a non-empty name")));
                }
                if store.run(r)?.is_some() {
                    return Err(TaskError::RunExists(r.clone()));
                }
                r.clone()
            }
            None => {
                let stem = std::path::Path::new(file)
                    .parent()
                    .and_then(|p| p.file_name())
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_else(|| "run".into());
                let mut k = 1;
                while store.run(&format!("{stem}-{k}"))?.is_some() {
                    k += 1;
                }
                format!("{stem}-{k}")
            }
        };
        let seed = o.seed.unwrap_or(task.seed);
        let meta = RunMeta {
            id,
            task_file: file.to_string(),
            task_hash: store.put_text(&task.text)?,
            model_hash: store.put_text(&task.template.text)?,
            model_file: task.template.file.clone(),
            created: now(),
            evaluations: 0,
            series: 0,
            step: 1,
            status: "running".into(),
            checkpoint: String::new(),
            bindings: BTreeMap::new(),
            rebinds: 0,
            extremes: String::new(),
        };
        let searcher = self.task_searcher(&task)?;
        let mut state = searcher.start(&task.bounds(), task.extremes, seed)?;
        // created with a valid checkpoint: a run killed before its first series resumes
        let mut meta = meta;
        meta.checkpoint = serde_json::to_string(&Checkpoint {
            searcher: task.searcher.clone(),
            evaluations: 0,
            series: 0,
            state: state.checkpoint()?,
        })
        .map_err(|e| TaskError::Argument(format!("the search state cannot be stored: {e}")))?;
        store.commit_series(&meta, &[])?;
        let budget = o.max_evals.unwrap_or(task.max_evals);
        self.run_loop(&task, meta, state.as_mut(), budget, o, farm, (0, 0), HashMap::new())
    }

    /// Continue a stored run; with `bindings`, re-score it under the new binding intervals first.
    pub fn resume(&self, id: &str, bindings: &[(String, [f64; 2])], o: &RunOptions) -> Result<RunReport, TaskError> {
        self.resume_with(id, bindings, o, None)
    }

    /// [`Engine::resume`] with the trial points of every series evaluated by `farm`.
    pub fn resume_with(
        &self,
        id: &str,
        bindings: &[(String, [f64; 2])],
        o: &RunOptions,
        farm: Option<&dyn Farm>,
    ) -> Result<RunReport, TaskError> {
        let Stored { mut meta, task } = self.stored_run(id)?;
        let store = self.results_db()?;
        let searcher = self.task_searcher(&task)?;
        meta.bindings = merged_bindings(&task, &meta, bindings)?;
        let mut replay = HashMap::new();
        let (mut state, progress): (Box<dyn SearchState>, (usize, usize)) = if bindings.is_empty() {
            let cp: Checkpoint = serde_json::from_str(&meta.checkpoint).map_err(|e| ResultsError::Damaged {
                path: store.path().to_path_buf(),
                run: id.to_string(),
                detail: format!("checkpoint: {e}"),
            })?;
            // points stored after the checkpoint are asked again: they replay from the database
            for r in store.points(id)?.into_iter().filter(|r| r.seq as usize >= cp.evaluations) {
                let got = match r.failure {
                    Some(f) => Err(f),
                    None => Ok(r.state),
                };
                replay.insert(key(&r.x), got);
            }
            (cp.resume(searcher.as_ref())?, (cp.evaluations, cp.series))
        } else {
            // re-score every stored point from its state variables: no simulation
            let scorer = Scorer::new(&task).map_err(TaskError::Argument)?;
            let points = StoredPoints::load(self, id)?;
            let history = history(&points, &rescore(&task, &scorer, &points, &meta.bindings));
            meta.rebinds += 1;
            let seed = rebind_seed(o.seed.unwrap_or(task.seed), meta.rebinds);
            (searcher.start_from(&task.bounds(), task.extremes, seed, &history)?, (meta.evaluations, meta.series))
        };
        meta.status = "running".into();
        let budget = meta.evaluations + o.max_evals.unwrap_or(task.max_evals.saturating_sub(meta.evaluations));
        self.run_loop(&task, meta, state.as_mut(), budget, o, farm, progress, replay)
    }

    pub(crate) fn task_searcher(&self, task: &Task) -> Result<Box<dyn imita_core::Searcher>, TaskError> {
        let mut s = self.registry().searcher(&task.searcher)?;
        for (k, v) in &task.settings {
            s.set(k, *v).map_err(|e| TaskError::Argument(format!("{}: task.settings.{k} = {v}: {e}", task.file)))?;
        }
        Ok(s)
    }

    fn run_loop(
        &self,
        task: &Task,
        mut meta: RunMeta,
        state: &mut dyn SearchState,
        budget: usize,
        o: &RunOptions,
        farm: Option<&dyn Farm>,
        progress: (usize, usize),
        replay: HashMap<Vec<u64>, Result<BTreeMap<String, f64>, String>>,
    ) -> Result<RunReport, TaskError> {
        let store = self.results_db()?;
        let scorer = Scorer::new(task).map_err(TaskError::Argument)?;
        let cache: Mutex<HashMap<Vec<u64>, Result<BTreeMap<String, f64>, String>>> = Mutex::new(HashMap::new());
        let sims = AtomicUsize::new(0);
        let bindings = meta.bindings.clone();
        let replayed = |x: &[f64]| replay.get(&key(x)).cloned();
        let objective = |x: &[f64]| -> Result<f64, String> {
            let r = match replayed(x) {
                Some(r) => r,
                None => {
                    sims.fetch_add(1, Ordering::Relaxed);
                    state_at(self, task, x)
                }
            };
            let parts = scorer.score(task, r.as_ref().ok(), &bindings);
            cache.lock().unwrap_or_else(|e| e.into_inner()).insert(key(x), r);
            Ok(parts.total())
        };
        self.defer_records();
        let last_cp: RefCell<Option<Checkpoint>> = RefCell::new(None);
        // the checkpoint (the searcher's whole state, growing with its archive) is
        // stored at most once a second; points after it replay on resumption
        let cp_written: std::cell::Cell<Option<std::time::Instant>> = std::cell::Cell::new(None);
        let mut failure: Option<TaskError> = None;
        let mut best: Option<Parts> = None;
        // (and at most once per 20 times what taking it costs, so a large archive's
        // checkpoint never takes more than a twentieth of the run)
        let cp_cost: std::cell::Cell<f64> = std::cell::Cell::new(0.0);
        let mut on_cp = |c: &Checkpointer<'_>| {
            let every = (20.0 * cp_cost.get()).max(1.0);
            if cp_written.get().is_none_or(|t: std::time::Instant| t.elapsed().as_secs_f64() >= every) {
                let t0 = std::time::Instant::now();
                *last_cp.borrow_mut() = c.checkpoint().ok();
                cp_written.set(Some(std::time::Instant::now()));
                cp_cost.set(t0.elapsed().as_secs_f64());
            }
        };
        let mut observer = |r: &SeriesReport<'_>| -> ControlFlow<()> {
            let mut cache = cache.lock().unwrap_or_else(|e| e.into_inner());
            let first = r.evaluations - r.points.len();
            let rows: Vec<PointRow> = r
                .points
                .iter()
                .enumerate()
                .map(|(i, x)| {
                    let got = cache.get(&key(x)).cloned().unwrap_or_else(|| Err("the simulation panicked".into()));
                    let parts = scorer.score(task, got.as_ref().ok(), &bindings);
                    if best.is_none_or(|b| parts.total() < b.total()) {
                        best = Some(parts);
                    }
                    PointRow {
                        seq: (first + i) as u64,
                        series: r.series,
                        x: x.clone(),
                        state: got.as_ref().cloned().unwrap_or_default(),
                        f1: parts.f1,
                        f2: parts.f2,
                        f3: parts.f3,
                        failure: got.err(),
                    }
                })
                .collect();
            cache.clear();
            meta.evaluations = meta.evaluations.max(r.evaluations);
            meta.series = meta.series.max(r.series);
            if let Some(b) = best {
                meta.step = meta.step.max(b.step());
            }
            // a new checkpoint is written with this series; otherwise the stored one stays
            meta.checkpoint = match last_cp.borrow_mut().take() {
                Some(cp) => serde_json::to_string(&cp).unwrap_or_default(),
                None => String::new(),
            };
            // the timing records ride on the series' flush
            self.flush_records();
            if let Err(e) = store.commit_series(&meta, &rows) {
                failure = Some(e.into());
                return ControlFlow::Break(());
            }
            if let Some(p) = &o.progress {
                (p.0)(&RunProgress { evaluations: r.evaluations, budget, best, extremes: r.extremes() });
            }
            if o.stop.as_ref().is_some_and(|s| s.load(Ordering::SeqCst)) {
                return ControlFlow::Break(());
            }
            ControlFlow::Continue(())
        };
        let searcher_name = task.searcher.clone();
        let out = match farm {
            None => {
                let opts = DriveOptions { max_evals: budget, threads: o.threads };
                drive(&searcher_name, state, &objective, &opts, progress, &mut observer, Some(&mut on_cp))
            }
            Some(farm) => {
                // the work of a point comes back as text: its state variables go into the cache
                let mut farmed = |points: &[Vec<f64>]| -> Vec<f64> {
                    // only what the database cannot replay goes to the farm
                    let fresh: Vec<Vec<f64>> = points.iter().filter(|x| replayed(x).is_none()).cloned().collect();
                    let mut texts = farm.map(&fresh).into_iter();
                    points
                        .iter()
                        .map(|x| {
                            let r = match replayed(x) {
                                Some(r) => r,
                                None => {
                                    sims.fetch_add(1, Ordering::Relaxed);
                                    crate::farm::task_result(&texts.next().unwrap_or_default())
                                }
                            };
                            let parts = scorer.score(task, r.as_ref().ok(), &bindings);
                            cache.lock().unwrap_or_else(|e| e.into_inner()).insert(key(x), r);
                            parts.total()
                        })
                        .collect()
                };
                drive_series(&searcher_name, state, &mut farmed, budget, progress, &mut observer, Some(&mut on_cp))
            }
        };
        if let Some(e) = failure {
            return Err(e);
        }
        let out = out?;
        meta.status = stop_name(out.stop).into();
        meta.extremes = serde_json::to_string(&out.extremes).unwrap_or_default();
        // the final state, always (the last series' checkpoint may have been skipped)
        meta.checkpoint = serde_json::to_string(&Checkpoint {
            searcher: task.searcher.clone(),
            evaluations: out.evaluations,
            series: out.series,
            state: state.checkpoint()?,
        })
        .unwrap_or_default();
        store.commit_series(&meta, &[])?;
        let mut report = self.report(task, &meta, &out.extremes)?;
        report.simulations = sims.load(Ordering::Relaxed);
        report.stop = meta.status.clone();
        Ok(report)
    }

    /// Every stored point of a run, F1, F2 and F3 scored under the binding intervals now in
    /// force (its re-bindings), from the stored state variables: what is shown and exported.
    pub fn points_in_force(&self, stored: &Stored) -> Result<Vec<PointRow>, TaskError> {
        let scorer = Scorer::new(&stored.task).map_err(TaskError::Argument)?;
        let mut rows = self.results_db()?.points(&stored.meta.id)?;
        for r in &mut rows {
            let st = if r.failure.is_some() { None } else { Some(&r.state) };
            let p = scorer.score(&stored.task, st, &stored.meta.bindings);
            (r.f1, r.f2, r.f3) = (p.f1, p.f2, p.f3);
        }
        Ok(rows)
    }

    /// The report of a stored run: its extremes with their parts and state variables.
    pub fn report(&self, task: &Task, meta: &RunMeta, extremes: &[Extreme]) -> Result<RunReport, TaskError> {
        let points = StoredPoints::load(self, &meta.id)?;
        let scorer = Scorer::new(task).map_err(TaskError::Argument)?;
        let parts = rescore(task, &scorer, &points, &meta.bindings);
        Ok(report_on(task, meta, &points, &parts, extremes))
    }
}
