//! # imita
//!
//! An engine for the dynamics of mechanical systems made of rigid bodies joined
//! by massless elastic and damping links with nonlinear characteristics.
//!
//! This crate is the embedding facade: [`Engine`] owns the method registry
//! (every built-in plugin crate is linked here) and runs the pipeline
//! **parse -> validate -> assemble -> registry picks a method -> solve**.
//! The `imita` binary is a thin command line over it.
//!
//! ```no_run
//! let engine = imita::Engine::new()?;
//! let model = engine.load_model("examples/crumbling/model.toml")?;
//! let modes = engine.eigen(&model, &imita::EigenOptions::default())?;
//! for m in &modes.modes {
//!     println!("{:.3} {:.3}", m.mu, m.nu);
//! }
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! A time history, with a number changed at a task-format path:
//!
//! ```no_run
//! let engine = imita::Engine::new()?;
//! let model = engine.model_with("examples/tutorial/model.toml", &[("links.isolator.stiffness", 4.0e3)])?;
//! let settings = imita::TransientSettings { t_end: 8.0, dt: 0.002, skip: 4.0, ..Default::default() };
//! let (_, stats) = engine.simulate(&model, &imita::TransientOptions { settings, ..Default::default() })?;
//! for (output, s) in &stats {
//!     println!("{output}: swing {:.4e}, rms {:.4e}", s.swing, s.rms);
//! }
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! A global search of a closure (each point a design vector; `Err` or NaN: undefined there):
//!
//! ```no_run
//! use std::ops::ControlFlow;
//! let engine = imita::Engine::new()?;
//! let spec = imita::search::SearchSpec {
//!     bounds: imita::core::Bounds { lower: vec![-5.0, -5.0], upper: vec![5.0, 5.0] },
//!     extremes: 3,
//!     ..Default::default()
//! };
//! let f = |x: &[f64]| -> Result<f64, String> { Ok((x[0] - 1.0).powi(2) + (x[1] * x[0]).sin()) };
//! let out = engine.search(&spec, &f, &mut |_| ControlFlow::Continue(()))?;
//! for e in &out.extremes {
//!     println!("{:?} -> {}", e.x, e.f);
//! }
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! An optimization task, kept in the results database:
//!
//! ```no_run
//! let engine = imita::Engine::new()?;
//! let report = engine.optimize("examples/tutorial/task.toml", &imita::task::RunOptions::default())?;
//! println!("best F = {} after {} evaluations", report.best[0].f, report.evaluations);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub use imita_core as core;
pub use imita_core::eigen::{EigenProblem, EigenSolution, Mode};
pub use imita_core::model::Model;
pub use imita_core::random::{RandomProblem, RandomSolution};
pub use imita_core::transient::{OutputStats, TransientProblem, TransientSettings, TransientSolution};
pub use imita_core::{AnalysisError, ModelError};
pub use imita_registry as registry;
pub use imita_registry::{Registry, RegistryError, StoreError};

// the command line's modules name the library `imita::`, as the binary did
extern crate self as imita;

pub mod alloc;
pub mod cli;
#[cfg(feature = "coco")]
pub mod coco;
pub mod farm;
pub mod identify;
pub mod json;
#[cfg(feature = "mpi")]
pub mod mpi;
pub mod search;
pub mod serve;
pub mod task;
pub mod train;

use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Instant;

use imita_core::assemble::{assemble, LinearSystem};
use imita_core::{Context, Features};
use imita_registry::store::{machine_fingerprint, Opened, Record, Store};
use imita_registry::Buildable;

/// Force the linker to keep every built-in plugin crate (and so its registrations).
fn link_builtin_plugins() {
    imita_links::linked();
    imita_excitations::linked();
    imita_linalg::linked();
    imita_modal::linked();
    imita_transient::linked();
    imita_random::linked();
    imita_search::linked();
    imita_disint::linked();
}

/// Options of an eigen analysis.
#[derive(Debug, Clone, Default)]
pub struct EigenOptions {
    /// The eigen solver; `None` lets the registry choose.
    pub method: Option<String>,
    /// The linear algebra backend; `None` lets the registry choose by size.
    pub linalg: Option<String>,
    /// Whether to return mode shapes.
    pub shapes: bool,
}

/// Options of a transient run.
#[derive(Debug, Clone, Default)]
pub struct TransientOptions {
    /// The method; `None` lets the registry choose.
    pub method: Option<String>,
    /// Settings (end time, step, tolerance, seed, kept samples, memory limit, ...).
    pub settings: TransientSettings,
    /// Called with the fraction done while a long run goes on.
    pub progress: Option<imita_core::transient::Progress>,
}

/// Options of a random-response analysis.
#[derive(Debug, Clone)]
pub struct RandomOptions {
    /// The method; `None` lets the registry choose.
    pub method: Option<String>,
    /// Relative tolerance of quadratures.
    pub tolerance: f64,
    /// Statistical linearization's stopping rule (percent).
    pub tolerance_percent: f64,
    /// Monte Carlo realizations (the least number, with `confidence_percent`).
    pub samples: usize,
    /// Monte Carlo: realizations go on until every variance's 95% interval is within this
    /// percentage of it (default 2); `None`: exactly `samples` realizations.
    pub confidence_percent: Option<f64>,
    /// Monte Carlo harmonics per source.
    pub terms: usize,
    /// Seed.
    pub seed: u64,
    /// Lags of the correlation functions wanted.
    pub tau: Vec<f64>,
    /// Called with the fraction done while a long analysis goes on (Monte Carlo).
    pub progress: Option<imita_core::transient::Progress>,
}

impl Default for RandomOptions {
    fn default() -> Self {
        RandomOptions {
            method: None,
            tolerance: 1e-10,
            tolerance_percent: 0.1,
            samples: 16,
            confidence_percent: Some(2.0),
            terms: 128,
            seed: 0,
            tau: vec![],
            progress: None,
        }
    }
}

impl RandomOptions {
    /// Refuses options no analysis can honour, naming the option as the task format and
    /// the command line do (`samples`, `terms`, `tolerance`, ...; the command line adds `--`).
    pub fn validate(&self) -> Result<(), String> {
        if let Some(c) = self.confidence_percent {
            if !(c.is_finite() && c > 0.0) {
                return Err(format!(
                    "confidence-percent: expected a number > 0 (or none: exactly `samples` realizations), found {c}"
                ));
            }
        }
        if let Some(t) = self.tau.iter().find(|t| !(t.is_finite() && **t >= 0.0)) {
            return Err(format!("tau: expected lags >= 0, found {t}"));
        }
        if self.samples < 2 {
            return Err(format!("samples: expected at least 2, found {}", self.samples));
        }
        if self.terms == 0 || self.terms > imita_core::transient::MAX_TERMS {
            return Err(format!(
                "terms: expected a number between 1 and {}, found {}",
                imita_core::transient::MAX_TERMS,
                self.terms
            ));
        }
        if !(self.tolerance_percent.is_finite() && self.tolerance_percent > 0.0) {
            return Err(format!("tolerance-percent: expected a positive number, found {}", self.tolerance_percent));
        }
        if !(self.tolerance.is_finite() && self.tolerance > 0.0 && self.tolerance < 1.0) {
            return Err(format!("tolerance: expected a number in (0, 1), found {}", self.tolerance));
        }
        Ok(())
    }
}

/// A linear model has a stationary random response when every mode decays with
/// $\mu / |\lambda|$ above this (a smaller decay is "undamped").
pub const STATIONARY_RATIO: f64 = 1e-12;

/// How an [`Engine`] is set up.
#[derive(Debug, Clone, Default)]
pub struct EngineOptions {
    /// Shared-library plugins to load.
    pub plugins: Vec<PathBuf>,
    /// Also load the plugins in the directories of `IMITA_PLUGIN_PATH`.
    pub plugin_path_env: bool,
    /// Use a timing database (to choose methods and to record runs).
    pub use_db: bool,
    /// The database directory; `None` for the default place (see [`imita_registry::store`]).
    pub db: Option<PathBuf>,
    /// Keep optimization runs in the results database beside it (SQLite, opened when first used).
    pub use_results: bool,
}

/// Errors of setting up an engine.
#[non_exhaustive]
#[derive(Debug, thiserror::Error)]
pub enum EngineError {
    /// Registration or a plugin failed.
    #[error(transparent)]
    Registry(#[from] RegistryError),
    /// The timing database is unusable.
    #[error(transparent)]
    Store(#[from] StoreError),
}

/// The engine: a registry of methods, the timing database that teaches its
/// selector, and the pipeline that uses them.
pub struct Engine {
    registry: Registry,
    /// The timing database's directory (`None`: `--no-db`), and the database once opened
    /// ([`Engine::store`]); runs record into its journal without opening it.
    timings: Option<PathBuf>,
    store: std::sync::OnceLock<Store>,
    /// Where the results database is (`None`: runs are not kept), and the database once opened.
    results_path: Option<PathBuf>,
    results: std::sync::OnceLock<imita_registry::Results>,
    /// The timing database's place, for copying an earlier version's runs out of it.
    timing_path: Option<PathBuf>,
    warnings: Mutex<Vec<String>>,
    /// While `Some`, timing records wait here (see [`Engine::defer_records`]).
    deferred: Mutex<Option<Vec<Record>>>,
}

impl Engine {
    /// An engine with every built-in method, choosing by the built-in priors
    /// (no timing database, no dynamic plugins).
    pub fn new() -> Result<Engine, RegistryError> {
        link_builtin_plugins();
        Ok(Engine {
            registry: Registry::builtin()?,
            timings: None,
            store: std::sync::OnceLock::new(),
            results_path: None,
            results: std::sync::OnceLock::new(),
            timing_path: None,
            warnings: Mutex::new(vec![]),
            deferred: Mutex::new(None),
        })
    }

    /// An engine set up by `o`. A database held by another process is not an
    /// error: the engine runs on priors without recording, with a warning (see [`Engine::take_warnings`]).
    pub fn with_options(o: &EngineOptions) -> Result<Engine, EngineError> {
        let mut engine = Engine::new()?;
        for p in &o.plugins {
            engine.registry.load_plugin(p)?;
        }
        // a library found through IMITA_PLUGIN_PATH that cannot be loaded is skipped with a
        // warning: one bad file in a shared directory must not stop every command
        if o.plugin_path_env {
            for p in imita_registry::dynamic::from_env() {
                if let Err(e) = engine.registry.load_plugin(&p) {
                    engine.warn(format!("warning: skipping a plugin found through IMITA_PLUGIN_PATH: {e}"));
                }
            }
        }
        if o.use_results {
            let path = match &o.db {
                Some(p) => p.clone(),
                None => imita_registry::store::default_path()?,
            };
            engine.results_path = Some(imita_registry::results::results_path(&path));
            engine.timing_path = Some(path);
        }
        if o.use_db {
            let path = match &o.db {
                Some(p) => p.clone(),
                None => imita_registry::store::default_path()?,
            };
            // the selector fitted when the database last changed, kept beside it: a run
            // opens the database only when enough records wait in the journal to refit
            let machine = machine_fingerprint();
            let cached = imita_registry::journal::cached(&path, &machine);
            engine.timings = Some(path.clone());
            match cached {
                Some((selector, true)) => engine.registry.set_selector(selector),
                stale => match engine.open_store(&path)? {
                    Opened::Ready(store) => {
                        engine.registry.set_selector(imita_registry::journal::refit(&store, &machine)?);
                        engine.note_skipped(&store);
                    }
                    Opened::Busy { path } => {
                        let on = match stale {
                            Some((selector, _)) => {
                                engine.registry.set_selector(selector);
                                "on the models fitted when it was last opened"
                            }
                            None => "on built-in priors",
                        };
                        engine.warn(format!(
                            "warning: timing database {} is in use by another process; running {on} \
                             (this run's timing waits in its journal)",
                            path.display()
                        ))
                    }
                },
            }
        }
        Ok(engine)
    }

    /// The registry.
    pub fn registry(&self) -> &Registry {
        &self.registry
    }

    /// The timing database, opened on first use (merging the records runs left in its
    /// journal); `None` with `--no-db` or while another process holds it.
    pub fn store(&self) -> Result<Option<&Store>, StoreError> {
        if let Some(s) = self.store.get() {
            return Ok(Some(s));
        }
        let Some(path) = &self.timings else { return Ok(None) };
        match self.open_store(path)? {
            Opened::Ready(s) => {
                self.note_skipped(&s);
                Ok(Some(self.store.get_or_init(|| s)))
            }
            Opened::Busy { .. } => Ok(None),
        }
    }

    /// Open the timing database at `path`; a damaged one is kept aside with a warning and
    /// started anew.
    fn open_store(&self, path: &Path) -> Result<Opened, StoreError> {
        match Store::open(path) {
            // damaged (a process killed while it created the database, a disk fault): the
            // records are a cache of measurements, so keep the damaged copy aside and start anew
            Err(imita_registry::StoreError::Corrupt { detail, .. }) => {
                let kept = Store::set_aside(path)?;
                self.warn(format!(
                    "warning: timing database {} was damaged ({detail}); kept as {} and started anew \
                     (methods are chosen on built-in priors until timings are recorded again, as `imita train` does)",
                    path.display(),
                    kept.display()
                ));
                Store::open(path)
            }
            other => other,
        }
    }

    fn note_skipped(&self, store: &Store) {
        let k = store.skipped_journal_lines();
        if k > 0 {
            self.warn(format!(
                "warning: {k} unreadable line(s) of the timing journal in {} skipped (a run killed while it wrote)",
                store.path().display()
            ));
        }
    }

    /// The results database (optimization runs), opened on first use; `None` when
    /// this engine keeps no runs (`--no-db`, or [`Engine::new`]). On its first
    /// opening, the runs an earlier version kept in the timing database are copied in.
    pub fn results(&self) -> Option<Result<&imita_registry::Results, imita_registry::ResultsError>> {
        let path = self.results_path.as_ref()?;
        if let Some(r) = self.results.get() {
            return Some(Ok(r));
        }
        let opened = match imita_registry::Results::open(path) {
            Ok(r) => r,
            Err(e) => return Some(Err(e)),
        };
        if let Err(e) = self.copy_old_runs(&opened) {
            self.warn(format!("warning: {e}"));
        }
        Some(Ok(self.results.get_or_init(|| opened)))
    }

    /// Copy the runs of the sled timing database (versions before the SQLite results
    /// database) once; a busy or absent timing database is tried again next time / noted as done.
    fn copy_old_runs(&self, to: &imita_registry::Results) -> Result<(), String> {
        if to.migrated().map_err(|e| e.to_string())? {
            return Ok(());
        }
        let Some(tpath) = &self.timing_path else { return Ok(()) };
        let opened;
        let store = match self.store.get() {
            Some(s) => s,
            None if tpath.exists() => match Store::open(tpath).map_err(|e| e.to_string())? {
                Opened::Ready(s) => {
                    opened = s;
                    &opened
                }
                Opened::Busy { .. } => return Ok(()),
            },
            None => return to.set_migrated().map_err(|e| e.to_string()),
        };
        let runs = store.runs().map_err(|e| format!("copying earlier runs: {e}"))?;
        for mut meta in runs {
            if to.run(&meta.id).map_err(|e| e.to_string())?.is_some() {
                continue;
            }
            for h in [&meta.task_hash, &meta.model_hash] {
                if let Some(t) = store.text(h).map_err(|e| e.to_string())? {
                    to.put_text(&t).map_err(|e| e.to_string())?;
                }
            }
            let points = match store.points(&meta.id) {
                Ok(p) => p,
                Err(e) => {
                    self.warn(format!(
                        "warning: run {} of the earlier database is unreadable ({e}); not copied",
                        meta.id
                    ));
                    continue;
                }
            };
            if meta.status == "running" {
                meta.status = "interrupted".into();
            }
            to.commit_series(&meta, &points).map_err(|e| e.to_string())?;
        }
        to.set_migrated().map_err(|e| e.to_string())
    }

    /// Warnings collected since the last call (a busy database, a record not written).
    pub fn take_warnings(&self) -> Vec<String> {
        std::mem::take(&mut *self.warnings.lock().unwrap_or_else(|e| e.into_inner()))
    }

    fn warn(&self, w: String) {
        self.warnings.lock().unwrap_or_else(|e| e.into_inner()).push(w);
    }

    /// Keep timing records in memory until [`Engine::flush_records`] (an
    /// optimization writes them once per series, not once per analysis).
    pub fn defer_records(&self) {
        let mut d = self.deferred.lock().unwrap_or_else(|e| e.into_inner());
        d.get_or_insert_with(Vec::new);
    }

    /// Write the deferred timing records without flushing the database (they go
    /// on being deferred; the caller's next flush, a run's series commit, persists them).
    pub fn flush_records(&self) {
        let records = {
            let mut d = self.deferred.lock().unwrap_or_else(|e| e.into_inner());
            d.as_mut().map(std::mem::take).unwrap_or_default()
        };
        if !records.is_empty() {
            self.write(&records, false);
        }
    }

    /// Record timings; a failure to write is a warning, never the user's analysis failing.
    pub fn record(&self, records: &[Record]) {
        {
            let mut d = self.deferred.lock().unwrap_or_else(|e| e.into_inner());
            if let Some(buf) = d.as_mut() {
                buf.extend_from_slice(records);
                return;
            }
        }
        self.write(records, true);
    }

    /// Whether a record would be kept anywhere (a deferring caller, the open database or
    /// its journal). With `--no-db` none is, and none is made: a record reads
    /// `/proc/cpuinfo` for the machine's fingerprint.
    fn recording(&self) -> bool {
        self.store.get().is_some()
            || self.timings.is_some()
            || self.deferred.lock().unwrap_or_else(|e| e.into_inner()).is_some()
    }

    /// Into the database when this process has it open (`train`; flushed if `flush`),
    /// else into its journal; a failure is a warning.
    fn write(&self, records: &[Record], flush: bool) {
        let written = match (self.store.get(), &self.timings) {
            (Some(store), _) if flush => store.record(records),
            (Some(store), _) => store.record_unflushed(records),
            (None, Some(path)) => imita_registry::journal::append(path, records),
            (None, None) => Ok(()),
        };
        if let Err(e) = written {
            self.warn(format!("warning: timing not recorded: {e}"));
        }
    }

    /// Solve with method `method`, or with `None` the one the selector predicts
    /// fastest; an automatic choice records its own timing (the engine keeps training itself).
    pub fn solve<P: Buildable>(
        &self,
        method: Option<&str>,
        linalg: Option<&str>,
        problem: &P,
    ) -> Result<P::Solution, AnalysisError> {
        let linalg = match linalg {
            Some(name) => self.registry.linalg(name)?,
            None => self.registry.linalg_auto()?,
        };
        let ctx = Context { linalg: linalg.as_ref(), inner: Some(&self.registry) };
        let ranked = if method.is_none() { self.registry.ranked(problem) } else { vec![] };
        if ranked.is_empty() {
            // a named method, or no method with a finite predicted time: the registry's choice
            return self.registry.choose(method, problem)?.solve(problem, &ctx);
        }
        // the automatic choice, and should it fail at run time (no convergence, a panic, a
        // refusal only the run finds), the next fastest, said in one line
        let mut failed: Vec<(String, AnalysisError)> = Vec::new();
        for (name, solver) in ranked {
            let start = Instant::now();
            match solver.solve(problem, &ctx) {
                Ok(sol) => {
                    if self.recording() {
                        let f: Features = problem.features();
                        let secs = start.elapsed().as_secs_f64();
                        self.record(&[Record::now(P::KIND.as_str(), solver.name(), f, secs, problem.work(), "run")]);
                    }
                    if !failed.is_empty() {
                        let tried: Vec<String> = failed.iter().map(|(n, e)| format!("`{n}` ({e})")).collect();
                        self.warn(format!(
                            "note: the automatic choice failed: {}; `{name}` solved the {} problem",
                            tried.join(", then "),
                            P::KIND
                        ));
                    }
                    return Ok(sol);
                }
                Err(e) => failed.push((name, e)),
            }
        }
        // the same error from every method is the problem's, not a method's (a start inside a
        // stop, a memory limit): said once, without the list
        let same = failed.windows(2).all(|w| w[0].1.to_string() == w[1].1.to_string());
        let mut failed = failed.into_iter();
        let (first_name, first) = failed.next().expect("at least one was tried");
        let rest: Vec<String> = failed.map(|(n, e)| format!("`{n}`: {e}")).collect();
        if !rest.is_empty() && !same {
            self.warn(format!(
                "note: every applicable method failed; after `{first_name}` (below) also {}",
                rest.join("; ")
            ));
        }
        Err(first)
    }

    /// Read and validate a model file.
    pub fn load_model(&self, path: &str) -> Result<Model, ModelError> {
        imita_core::parse::read_model(path, &self.registry)
    }

    /// Validate model text known to the user as `file`.
    pub fn parse_model(&self, file: &str, text: &str) -> Result<Model, ModelError> {
        imita_core::parse::parse_model(file, text, &self.registry)
    }

    /// The model in `file` with numbers replaced at the task format's paths
    /// (`links.S1.stiffness[2]`, `bodies.m1.mass`; see docs/task-format.md), validated
    /// as a whole: vary parameters without editing text. A path that names no number
    /// is an error listing the valid paths nearest to it.
    ///
    /// ```no_run
    /// let engine = imita::Engine::new()?;
    /// let stiffer = engine.model_with("examples/tutorial/model.toml", &[("links.isolator.stiffness", 1.2e4)])?;
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn model_with(&self, file: &str, values: &[(&str, f64)]) -> Result<Model, ModelError> {
        let text = std::fs::read_to_string(file)
            .map_err(|e| ModelError::Read { file: file.to_string(), message: e.to_string() })?;
        self.model_text_with(file, &text, values)
    }

    /// [`Engine::model_with`] of model text known to the user as `file`.
    pub fn model_text_with(&self, file: &str, text: &str, values: &[(&str, f64)]) -> Result<Model, ModelError> {
        self.parse_model(file, &Self::text_with(file, text, values)?)
    }

    /// Model text with numbers replaced at the task format's paths (not yet validated:
    /// [`Engine::parse_model`] does that).
    pub fn text_with(file: &str, text: &str, values: &[(&str, f64)]) -> Result<String, ModelError> {
        let template = task::design::Template::new(file, text);
        let paths: Vec<&str> = values.iter().map(|(p, _)| *p).collect();
        let slots = match template.resolve(&paths)? {
            Ok(s) => s,
            Err((i, near)) => {
                return Err(ModelError::Missing {
                    at: imita_core::error::Location { file: file.to_string(), line: 1, column: 1 },
                    key: paths[i].to_string(),
                    expected: format!("a number at this path in the model; valid paths nearby: {}", near.join(", ")),
                })
            }
        };
        let refs: Vec<&task::design::Slot> = slots.iter().collect();
        let numbers: Vec<f64> = values.iter().map(|(_, v)| *v).collect();
        Ok(template.with(&refs, &numbers))
    }

    /// Assemble the linear part.
    pub fn assemble(&self, model: &Model) -> Result<LinearSystem, AnalysisError> {
        assemble(model)
    }

    /// Eigen analysis of the model's linear part.
    pub fn eigen(&self, model: &Model, opts: &EigenOptions) -> Result<EigenSolution, AnalysisError> {
        let problem = EigenProblem { system: assemble(model)?, features: model.features(), shapes: opts.shapes };
        self.solve(opts.method.as_deref(), opts.linalg.as_deref(), &problem)
    }

    /// The stationary random response of the model's linear part. A model with an
    /// undamped, free or unstable mode has none: the error names the mode.
    pub fn random(
        &self,
        model: &Model,
        method: Option<&str>,
        tolerance: f64,
    ) -> Result<(RandomProblem, RandomSolution), AnalysisError> {
        self.random_with(model, method, tolerance, 0.1)
    }

    /// [`Engine::random`] with statistical linearization's stopping rule (percent).
    pub fn random_with(
        &self,
        model: &Model,
        method: Option<&str>,
        tolerance: f64,
        tolerance_percent: f64,
    ) -> Result<(RandomProblem, RandomSolution), AnalysisError> {
        self.random_full(model, method, tolerance, tolerance_percent, None)
    }

    /// [`Engine::random_with`] with Monte Carlo's `(samples, terms, seed)`.
    pub fn random_full(
        &self,
        model: &Model,
        method: Option<&str>,
        tolerance: f64,
        tolerance_percent: f64,
        monte_carlo: Option<(usize, usize, u64)>,
    ) -> Result<(RandomProblem, RandomSolution), AnalysisError> {
        let (samples, terms, seed) = monte_carlo.unwrap_or((16, 128, 0));
        let opts = RandomOptions {
            method: method.map(str::to_string),
            tolerance,
            tolerance_percent,
            samples,
            confidence_percent: None,
            terms,
            seed,
            tau: vec![],
            progress: None,
        };
        self.random_opts(model, &opts)
    }

    /// The stationary random response with every option.
    pub fn random_opts(
        &self,
        model: &Model,
        o: &RandomOptions,
    ) -> Result<(RandomProblem, RandomSolution), AnalysisError> {
        let method = o.method.as_deref();
        let system = assemble(model)?;
        // stationarity is decided by what governs it: for a linear model its linear part
        // (here); for a nonlinear one the method's own system (statlin's linearization at
        // each iterate, the simulated response for monte-carlo), as the slope at zero of a
        // clearance or an impact says nothing about it
        let nonlinear = model.links.iter().any(|l| l.is_nonlinear());
        // a positive definite damping matrix damps every mode (the energy argument of
        // `damped_by_energy`, three Cholesky factors); otherwise the eigenvalues decide
        let certain = nonlinear || system.damped_by_energy(STATIONARY_RATIO);
        let modes = if certain { vec![] } else { self.eigen(model, &EigenOptions::default())?.modes };
        for (k, m) in modes.iter().enumerate() {
            let modulus = m.mu.hypot(m.nu);
            if !(m.mu > STATIONARY_RATIO * modulus) || modulus == 0.0 {
                return Err(AnalysisError::Numerical(format!(
                    "no stationary response: mode {} (lambda = {:.6e} +- {:.6e} i) is {}",
                    k + 1,
                    -m.mu,
                    m.nu,
                    if modulus == 0.0 {
                        "a free rigid-body mode"
                    } else if m.mu.abs() <= STATIONARY_RATIO * modulus {
                        "undamped"
                    } else {
                        "unstable"
                    }
                )));
            }
        }
        if let Some(t) = o.tau.iter().find(|t| !(t.is_finite() && **t >= 0.0)) {
            return Err(AnalysisError::Numerical(format!("lags must be finite and >= 0, found {t}")));
        }
        let mut problem = RandomProblem::new(model, system, o.tolerance)?;
        problem.tolerance_percent = o.tolerance_percent;
        problem.samples = o.samples;
        problem.confidence_percent = o.confidence_percent;
        problem.terms = o.terms;
        problem.seed = o.seed;
        problem.tau = o.tau.clone();
        problem.progress = o.progress.clone();
        let sol = self.solve(method, None, &problem)?;
        Ok((problem, sol))
    }

    /// The transient problem of a model (its equations of motion, random excitations realized).
    pub fn transient_problem(
        &self,
        model: &Model,
        settings: TransientSettings,
    ) -> Result<TransientProblem, AnalysisError> {
        let s = settings;
        s.validate()?;
        let dynamics = imita_core::dynamics::Dynamics::new(model, assemble(model)?, s.seed, s.terms)?;
        Ok(TransientProblem::new(model.clone(), dynamics, settings))
    }

    /// Simulate; returns the chosen method's solution and the output statistics.
    pub fn simulate(
        &self,
        model: &Model,
        opts: &TransientOptions,
    ) -> Result<(TransientSolution, Vec<(String, OutputStats)>), AnalysisError> {
        let mut problem = self.transient_problem(model, opts.settings)?;
        problem.progress = opts.progress.clone();
        let sol = self.solve(opts.method.as_deref(), None, &problem)?;
        let stats = sol.stats.clone();
        Ok((sol, stats))
    }
}
