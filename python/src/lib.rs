//! `imita._imita`: the engine's own calls for Python (the package `imita` wraps them).
//!
//! Every result crosses as the JSON value the command line prints ([`imita::json`]),
//! turned into Python objects number for number (an `f64` stays the same `float`), so the
//! package and `imita ... --json` agree bit for bit; the Python side turns lists into numpy
//! arrays. Analyses run with the GIL released; a Python objective takes it back per call
//! (or per series with `batch=True`). Panics are caught here and raised as `AnalysisError`.

use std::ops::ControlFlow;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

use imita::core::search::Stop;
use imita::{Engine, EngineOptions, ModelError as CoreModelError};
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray1};
use pyo3::create_exception;
use pyo3::exceptions::{PyException, PyKeyboardInterrupt};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use serde_json::Value;

/// Large matrices on transparent huge pages, as in the `imita` binary: see [`imita::alloc`].
#[global_allocator]
static ALLOCATOR: imita::alloc::HugePages = imita::alloc::HugePages;

create_exception!(_imita, ImitaError, PyException, "Any error of the imita engine.");
create_exception!(
    _imita,
    ModelError,
    ImitaError,
    "A model or task that is not valid: `file`, `line`, `column` and `key` say where and what."
);
create_exception!(_imita, AnalysisError, ImitaError, "An analysis or search that could not be carried out.");

/// The engine every call uses, set up by `configure` (by default as the command line:
/// the timing database in its default place, the results database beside it).
static ENGINE: Mutex<Option<Arc<Engine>>> = Mutex::new(None);

fn engine() -> PyResult<Arc<Engine>> {
    let mut e = ENGINE.lock().unwrap_or_else(|p| p.into_inner());
    if e.is_none() {
        let o = EngineOptions { use_db: true, use_results: true, plugin_path_env: true, ..Default::default() };
        *e = Some(Arc::new(Engine::with_options(&o).map_err(|x| AnalysisError::new_err(x.to_string()))?));
    }
    Ok(e.as_ref().expect("just set").clone())
}

/// Set up the engine: `db` the timing database directory (`None`: the default place),
/// `use_db=False` for none (methods chosen by the built-in priors, runs not kept),
/// `plugins` shared-library plugins to load.
#[pyfunction]
#[pyo3(signature = (db=None, use_db=true, plugins=vec![]))]
fn configure(db: Option<String>, use_db: bool, plugins: Vec<String>) -> PyResult<()> {
    let o = EngineOptions {
        plugins: plugins.into_iter().map(Into::into).collect(),
        plugin_path_env: true,
        use_db,
        db: db.map(Into::into),
        use_results: use_db,
    };
    let e = Engine::with_options(&o).map_err(|x| AnalysisError::new_err(x.to_string()))?;
    *ENGINE.lock().unwrap_or_else(|p| p.into_inner()) = Some(Arc::new(e));
    Ok(())
}

/// Run `f` without the GIL, a panic turned into `AnalysisError`.
fn released<T: Send>(py: Python<'_>, f: impl FnOnce() -> PyResult<T> + Send) -> PyResult<T> {
    py.detach(|| catch_unwind(AssertUnwindSafe(f)))
        .unwrap_or_else(|p| Err(AnalysisError::new_err(format!("internal error (a panic): {}", panic_text(&p)))))
}

fn panic_text(p: &Box<dyn std::any::Any + Send>) -> String {
    p.downcast_ref::<&str>().map(|s| s.to_string()).or_else(|| p.downcast_ref::<String>().cloned()).unwrap_or_default()
}

fn model_error(e: &CoreModelError) -> PyErr {
    let err = ModelError::new_err(e.to_string());
    Python::attach(|py| {
        let v = err.value(py);
        let at = e.location();
        let file = match e {
            CoreModelError::Read { file, .. } => Some(file.clone()),
            _ => at.map(|l| l.file.clone()),
        };
        let _ = v.setattr("file", file);
        let _ = v.setattr("line", at.map(|l| l.line));
        let _ = v.setattr("column", at.map(|l| l.column));
        let _ = v.setattr("key", e.key());
    });
    err
}

fn analysis_error(e: impl std::fmt::Display) -> PyErr {
    AnalysisError::new_err(e.to_string())
}

fn task_error(e: imita::task::TaskError) -> PyErr {
    match e {
        imita::task::TaskError::Model(m) => model_error(&m),
        other => analysis_error(other),
    }
}

/// A JSON value as Python objects: numbers stay the same `float` (or `int`), objects keep
/// their key order.
fn to_py<'py>(py: Python<'py>, v: &Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => b.into_pyobject(py)?.to_owned().into_any(),
        Value::Number(n) => match (n.as_i64(), n.as_u64()) {
            (Some(i), _) => i.into_pyobject(py)?.into_any(),
            (None, Some(u)) => u.into_pyobject(py)?.into_any(),
            _ => n.as_f64().unwrap_or(f64::NAN).into_pyobject(py)?.into_any(),
        },
        Value::String(s) => s.into_pyobject(py)?.into_any(),
        Value::Array(a) => {
            let l = PyList::empty(py);
            for x in a {
                l.append(to_py(py, x)?)?;
            }
            l.into_any()
        }
        Value::Object(o) => {
            let d = PyDict::new(py);
            for (k, x) in o {
                d.set_item(k, to_py(py, x)?)?;
            }
            d.into_any()
        }
    })
}

/// A validated model, with the text it came from (for `with_values`).
#[pyclass(module = "imita._imita", frozen)]
struct Model {
    file: String,
    text: String,
    model: imita::Model,
}

#[pymethods]
impl Model {
    /// Read and validate a model file.
    #[staticmethod]
    fn load(py: Python<'_>, path: String) -> PyResult<Model> {
        let text = std::fs::read_to_string(&path)
            .map_err(|e| model_error(&CoreModelError::Read { file: path.clone(), message: e.to_string() }))?;
        Model::from_toml(py, text, path)
    }

    /// Validate model text (`file` names it in error messages).
    #[staticmethod]
    #[pyo3(signature = (text, file="<string>".to_string()))]
    fn from_toml(py: Python<'_>, text: String, file: String) -> PyResult<Model> {
        let e = engine()?;
        let model = released(py, || e.parse_model(&file, &text).map_err(|x| model_error(&x)))?;
        Ok(Model { file, text, model })
    }

    /// The model with numbers replaced at the task format's paths, validated as a whole.
    fn with_values(&self, py: Python<'_>, values: Vec<(String, f64)>) -> PyResult<Model> {
        let e = engine()?;
        let pairs: Vec<(&str, f64)> = values.iter().map(|(k, v)| (k.as_str(), *v)).collect();
        let file = &self.file;
        // the new text is kept, so that values can be changed again
        let text = Engine::text_with(file, &self.text, &pairs).map_err(|x| model_error(&x))?;
        let model = released(py, || e.parse_model(file, &text).map_err(|x| model_error(&x)))?;
        Ok(Model { file: self.file.clone(), text, model })
    }

    /// The model's coordinates, in the order of every result's columns.
    #[getter]
    fn coordinates(&self) -> Vec<String> {
        self.model.coordinates()
    }

    /// The file the model came from (or the name given to its text).
    #[getter]
    fn file(&self) -> String {
        self.file.clone()
    }

    /// The model's text.
    #[getter]
    fn text(&self) -> String {
        self.text.clone()
    }

    /// `imita check --json`.
    fn check<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &imita::json::check(&self.model))
    }

    /// `imita eigen --json`.
    #[pyo3(signature = (method=None, linalg=None, shapes=false, omega=None))]
    fn eigen<'py>(
        &self,
        py: Python<'py>,
        method: Option<String>,
        linalg: Option<String>,
        shapes: bool,
        omega: Option<f64>,
    ) -> PyResult<Bound<'py, PyAny>> {
        if let Some(w) = omega {
            if !(w.is_finite() && w > 0.0) {
                return Err(pyo3::exceptions::PyValueError::new_err(format!(
                    "omega: expected a positive angular frequency (rad/s), found {w}"
                )));
            }
        }
        let e = engine()?;
        let m = &self.model;
        let v = released(py, || {
            let opts = imita::EigenOptions { method: auto(method), linalg: auto(linalg), shapes };
            let sol = e.eigen(m, &opts).map_err(analysis_error)?;
            Ok(imita::json::eigen(m, &sol, omega))
        })?;
        to_py(py, &v)
    }

    /// `imita simulate --json` (every `every`-th sample kept).
    #[pyo3(signature = (t_end, dt, method=None, tolerance=1e-8, seed=0, skip=0.0, terms=16, max_events=1_000_000,
                        every=1, max_memory=1e9, push_out=false, fine_dt=false))]
    #[allow(clippy::too_many_arguments)]
    fn simulate<'py>(
        &self,
        py: Python<'py>,
        t_end: f64,
        dt: f64,
        method: Option<String>,
        tolerance: f64,
        seed: u64,
        skip: f64,
        terms: usize,
        max_events: usize,
        every: usize,
        max_memory: f64,
        push_out: bool,
        fine_dt: bool,
    ) -> PyResult<Bound<'py, PyAny>> {
        if every == 0 {
            return Err(pyo3::exceptions::PyValueError::new_err("every: expected a whole number >= 1"));
        }
        let settings = imita::TransientSettings {
            t_end,
            dt,
            tolerance,
            seed,
            skip,
            terms,
            max_events,
            every,
            max_memory,
            push_out,
            fine_dt,
        };
        settings.validate().map_err(|x| {
            let msg = x.to_string();
            pyo3::exceptions::PyValueError::new_err(msg.strip_prefix("numerical failure: ").unwrap_or(&msg).to_string())
        })?;
        let e = engine()?;
        let m = &self.model;
        let v = released(py, || {
            let opts = imita::TransientOptions { method: auto(method), settings, progress: None };
            let (sol, stats) = e.simulate(m, &opts).map_err(analysis_error)?;
            Ok(imita::json::transient(m, &sol, &stats, skip, t_end))
        })?;
        to_py(py, &v)
    }

    /// `imita random --json`.
    #[pyo3(signature = (method=None, tolerance=1e-10, tolerance_percent=0.1, samples=16, confidence_percent=2.0,
                        terms=128, seed=0, tau=vec![]))]
    #[allow(clippy::too_many_arguments)]
    fn random<'py>(
        &self,
        py: Python<'py>,
        method: Option<String>,
        tolerance: f64,
        tolerance_percent: f64,
        samples: usize,
        confidence_percent: Option<f64>,
        terms: usize,
        seed: u64,
        tau: Vec<f64>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let opts = imita::RandomOptions {
            method: auto(method),
            tolerance,
            tolerance_percent,
            samples,
            confidence_percent: confidence_percent.filter(|c| *c != 0.0),
            terms,
            seed,
            tau,
            progress: None,
        };
        opts.validate().map_err(pyo3::exceptions::PyValueError::new_err)?;
        let e = engine()?;
        let m = &self.model;
        let v = released(py, || {
            let (p, sol) = e.random_opts(m, &opts).map_err(analysis_error)?;
            Ok(imita::json::random(m, &p, &sol))
        })?;
        to_py(py, &v)
    }

    /// `imita selector explain --json` (the transient with `t_end` and `dt`).
    #[pyo3(signature = (t_end=10.0, dt=0.01))]
    fn explain<'py>(&self, py: Python<'py>, t_end: f64, dt: f64) -> PyResult<Bound<'py, PyAny>> {
        let e = engine()?;
        let m = &self.model;
        let settings = imita::TransientSettings { t_end, dt, ..Default::default() };
        let v = released(py, || {
            let x = imita::json::explain_candidates(&e, m, settings).map_err(analysis_error)?;
            Ok(imita::json::explain(m, &x))
        })?;
        to_py(py, &v)
    }

    fn __repr__(&self) -> String {
        format!("Model({:?} from {:?})", self.model.name, self.file)
    }
}

fn auto(m: Option<String>) -> Option<String> {
    m.filter(|m| m != "auto")
}

/// `imita methods --json`.
#[pyfunction]
fn methods(py: Python<'_>) -> PyResult<Bound<'_, PyAny>> {
    to_py(py, &imita::json::methods(engine()?.registry()))
}

/// Whether a Python error is the user's interruption.
fn interrupts(py: Python<'_>, e: &PyErr) -> bool {
    e.is_instance_of::<PyKeyboardInterrupt>(py)
}

/// A global search of a Python objective. `f(x)` of one point (a float64 vector), or with
/// `batch` `f(X)` of a series (one row per point) returning one value per row; an
/// exception or NaN is "undefined there"; `callback(report)` after each series, False stops;
/// Ctrl-C stops after the series in progress. Returns the search's JSON with the history.
#[pyfunction]
#[pyo3(signature = (f, lower, upper, searcher="globex".to_string(), max_evals=5000, extremes=1, seed=0,
                    batch=false, workers=None, callback=None, settings=vec![]))]
#[allow(clippy::too_many_arguments)]
fn search<'py>(
    py: Python<'py>,
    f: Py<PyAny>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    searcher: String,
    max_evals: usize,
    extremes: usize,
    seed: u64,
    batch: bool,
    workers: Option<usize>,
    callback: Option<Py<PyAny>>,
    settings: Vec<(String, f64)>,
) -> PyResult<Bound<'py, PyAny>> {
    let e = engine()?;
    if lower.len() != upper.len() || lower.is_empty() {
        return Err(pyo3::exceptions::PyValueError::new_err(format!(
            "bounds: expected one (lower, upper) pair per variable, found {} lower and {} upper",
            lower.len(),
            upper.len()
        )));
    }
    if let Some(i) = (0..lower.len()).find(|&i| !(lower[i].is_finite() && upper[i].is_finite() && lower[i] < upper[i]))
    {
        return Err(pyo3::exceptions::PyValueError::new_err(format!(
            "bounds: variable {} has lower {} and upper {}; expected finite lower < upper",
            i + 1,
            lower[i],
            upper[i]
        )));
    }
    if max_evals == 0 || extremes == 0 {
        return Err(pyo3::exceptions::PyValueError::new_err("max_evals and extremes must be at least 1"));
    }
    let mut probe = e.registry().searcher(&searcher).map_err(analysis_error)?;
    for (k, v) in &settings {
        probe.set(k, *v).map_err(|x| pyo3::exceptions::PyValueError::new_err(format!("settings {k}={v}: {x}")))?;
    }
    let m = lower.len();
    let spec = imita::search::SearchSpec {
        searcher: searcher.clone(),
        bounds: imita::core::Bounds { lower, upper },
        max_evals,
        extremes,
        seed,
        // a Python objective holds the GIL while it runs: one thread unless asked
        threads: Some(workers.unwrap_or(1)),
        settings,
    };
    // what stops the search, raised again when it is not the user's own interruption
    let stop = AtomicBool::new(false);
    let raised: Mutex<Option<PyErr>> = Mutex::new(None);
    let keep = |err: PyErr| {
        let mut r = raised.lock().unwrap_or_else(|p| p.into_inner());
        if r.is_none() {
            *r = Some(err);
        }
    };
    let mut xs: Vec<f64> = Vec::new();
    let mut fs: Vec<f64> = Vec::new();
    let mut observer = |r: &imita::core::search::SeriesReport<'_>| -> ControlFlow<()> {
        for (p, v) in r.points.iter().zip(r.values) {
            xs.extend_from_slice(p);
            fs.push(*v);
        }
        let go_on = Python::attach(|py| -> PyResult<bool> {
            py.check_signals()?;
            let Some(cb) = &callback else { return Ok(true) };
            let d = PyDict::new(py);
            d.set_item("series", r.series)?;
            d.set_item("evaluations", r.evaluations)?;
            d.set_item("extremes", r.extremes())?;
            match &r.best {
                Some(b) => {
                    d.set_item("best_x", PyArray1::from_slice(py, &b.x))?;
                    d.set_item("best_f", b.f)?;
                }
                None => {
                    d.set_item("best_x", py.None())?;
                    d.set_item("best_f", py.None())?;
                }
            }
            let answer = cb.call1(py, (d,))?;
            Ok(!answer.bind(py).is(&pyo3::types::PyBool::new(py, false).to_owned()))
        });
        match go_on {
            Ok(true) if !stop.load(Ordering::Relaxed) => ControlFlow::Continue(()),
            Ok(_) => ControlFlow::Break(()),
            Err(err) => {
                Python::attach(|py| {
                    if !interrupts(py, &err) {
                        keep(err);
                    }
                });
                ControlFlow::Break(())
            }
        }
    };
    let point = |x: &[f64]| -> Result<f64, String> {
        if stop.load(Ordering::Relaxed) {
            return Err("stopped".into());
        }
        Python::attach(|py| {
            let a = PyArray1::from_slice(py, x);
            match f.call1(py, (a,)).and_then(|v| v.extract::<f64>(py)) {
                Ok(v) => Ok(v),
                Err(err) if interrupts(py, &err) => {
                    stop.store(true, Ordering::Relaxed);
                    Err("interrupted".into())
                }
                Err(err) => Err(err.to_string()),
            }
        })
    };
    let mut series = |points: &[Vec<f64>]| -> Vec<f64> {
        let nan = vec![f64::NAN; points.len()];
        if stop.load(Ordering::Relaxed) {
            return nan;
        }
        Python::attach(|py| {
            let flat: Vec<f64> = points.iter().flatten().copied().collect();
            let call = || -> PyResult<Vec<f64>> {
                let a = PyArray1::from_vec(py, flat).reshape([points.len(), m])?;
                let out = f.call1(py, (a,))?;
                let out = out.bind(py);
                let v: Vec<f64> = match out.extract::<PyReadonlyArray1<'_, f64>>() {
                    Ok(arr) => arr.as_slice().map(<[f64]>::to_vec).unwrap_or_else(|_| arr.as_array().to_vec()),
                    Err(_) => out.extract::<Vec<f64>>()?,
                };
                if v.len() != points.len() {
                    return Err(pyo3::exceptions::PyValueError::new_err(format!(
                        "the batch objective returned {} values for {} points",
                        v.len(),
                        points.len()
                    )));
                }
                Ok(v)
            };
            match call() {
                Ok(v) => v,
                Err(err) if interrupts(py, &err) => {
                    stop.store(true, Ordering::Relaxed);
                    nan
                }
                Err(err)
                    if err.is_instance_of::<pyo3::exceptions::PyValueError>(py)
                        && err.to_string().contains("the batch objective returned") =>
                {
                    keep(err);
                    stop.store(true, Ordering::Relaxed);
                    nan
                }
                // an exception from the objective: the whole series is undefined
                Err(_) => nan,
            }
        })
    };
    let out = py.detach(|| {
        catch_unwind(AssertUnwindSafe(|| {
            if batch {
                e.search_series(&spec, &mut series, &mut observer)
            } else {
                e.search(&spec, &point, &mut observer)
            }
        }))
    });
    if let Some(err) = raised.lock().unwrap_or_else(|p| p.into_inner()).take() {
        return Err(err);
    }
    let mut out = match out {
        Ok(r) => r.map_err(analysis_error)?,
        Err(p) => return Err(AnalysisError::new_err(format!("internal error (a panic): {}", panic_text(&p)))),
    };
    if stop.load(Ordering::Relaxed) {
        out.stop = Stop::Interrupted;
    }
    let v = imita::json::search(&searcher, &out);
    let d = to_py(py, &v)?;
    let n = fs.len();
    d.set_item("history_x", PyArray1::from_vec(py, xs).reshape([n, m])?)?;
    d.set_item("history_f", PyArray1::from_vec(py, fs))?;
    Ok(d)
}

/// The options of a run, and a stop flag raised by Ctrl-C (checked after each series).
fn run_options(
    run: Option<String>,
    max_evals: Option<usize>,
    seed: Option<u64>,
    threads: Option<usize>,
) -> imita::task::RunOptions {
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    let progress = imita::task::RunObserver(Arc::new(move |_p: &imita::task::RunProgress| {
        if Python::attach(|py| py.check_signals()).is_err() {
            flag.store(true, Ordering::Relaxed);
        }
    }));
    imita::task::RunOptions { run, max_evals, seed, threads, progress: Some(progress), stop: Some(stop) }
}

/// `imita optimize TASK --json`: the run's report.
#[pyfunction]
#[pyo3(signature = (task, run=None, max_evals=None, seed=None, threads=None))]
fn optimize(
    py: Python<'_>,
    task: String,
    run: Option<String>,
    max_evals: Option<usize>,
    seed: Option<u64>,
    threads: Option<usize>,
) -> PyResult<Bound<'_, PyAny>> {
    let e = engine()?;
    let o = run_options(run, max_evals, seed, threads);
    let v = released(py, || {
        let r = e.optimize(&task, &o).map_err(task_error)?;
        serde_json::to_value(&r).map_err(analysis_error)
    })?;
    to_py(py, &v)
}

/// `imita resume RUN --binding NAME=LO:HI ... --json`: re-scored under the new intervals,
/// then searched on for `max_evals` more (0: only re-score).
#[pyfunction]
#[pyo3(signature = (run, binding=vec![], max_evals=None, threads=None))]
fn resume(
    py: Python<'_>,
    run: String,
    binding: Vec<(String, (f64, f64))>,
    max_evals: Option<usize>,
    threads: Option<usize>,
) -> PyResult<Bound<'_, PyAny>> {
    let e = engine()?;
    let b: Vec<(String, [f64; 2])> = binding.into_iter().map(|(k, (lo, hi))| (k, [lo, hi])).collect();
    let o = run_options(None, max_evals, None, threads);
    let v = released(py, || {
        let r = e.resume(&run, &b, &o).map_err(task_error)?;
        serde_json::to_value(&r).map_err(analysis_error)
    })?;
    to_py(py, &v)
}

fn results(e: &Engine) -> PyResult<&imita::registry::Results> {
    match e.results() {
        Some(r) => r.map_err(analysis_error),
        None => {
            Err(AnalysisError::new_err("optimization runs are kept in the results database: configure(use_db=True)"))
        }
    }
}

/// `imita runs --json`.
#[pyfunction]
fn runs(py: Python<'_>) -> PyResult<Bound<'_, PyAny>> {
    let e = engine()?;
    let v = released(py, || imita::json::runs(results(&e)?).map_err(analysis_error))?;
    to_py(py, &v)
}

/// `imita show RUN --json`: the stored run's report under the intervals in force.
#[pyfunction]
fn show(py: Python<'_>, run: String) -> PyResult<Bound<'_, PyAny>> {
    let e = engine()?;
    let v = released(py, || {
        let stored = e.stored_run(&run).map_err(task_error)?;
        let r = e.stored_report(&stored).map_err(task_error)?;
        serde_json::to_value(&r).map_err(analysis_error)
    })?;
    to_py(py, &v)
}

/// Every stored point of a run as columns, scored under the intervals in force.
#[pyfunction]
fn points(py: Python<'_>, run: String) -> PyResult<Bound<'_, PyAny>> {
    let e = engine()?;
    let v = released(py, || {
        let stored = e.stored_run(&run).map_err(task_error)?;
        let rows = e.points_in_force(&stored).map_err(task_error)?;
        let mut v = imita::json::points(&stored.task, &rows);
        v["bindings"] = serde_json::to_value(&stored.meta.bindings).map_err(analysis_error)?;
        Ok(v)
    })?;
    to_py(py, &v)
}

/// A function of the test catalogue, optionally rotated and shifted as BBOB moves its
/// functions (`imita search --function NAME --rotate SEED --shift SEED`).
#[pyclass(module = "imita._imita", frozen)]
struct TestFunction {
    f: imita_search::functions::Transformed,
}

#[pymethods]
impl TestFunction {
    #[new]
    #[pyo3(signature = (name, dim=None, rotate=None, shift=None))]
    fn new(name: String, dim: Option<usize>, rotate: Option<u64>, shift: Option<u64>) -> PyResult<TestFunction> {
        let base = imita_search::functions::by_name(&name).ok_or_else(|| {
            let names: Vec<&str> = imita_search::functions::catalogue().iter().map(|f| f.name).collect();
            pyo3::exceptions::PyValueError::new_err(format!(
                "unknown function `{name}`; catalogue: {}",
                names.join(", ")
            ))
        })?;
        let m = base.dim(dim).map_err(pyo3::exceptions::PyValueError::new_err)?;
        let f = if rotate.is_none() && shift.is_none() {
            // unmoved: also the functions whose minimizer is not known in closed form
            imita_search::functions::Transformed::identity(base, m)
        } else {
            imita_search::functions::Transformed::new(base, m, rotate, shift)
                .map_err(pyo3::exceptions::PyValueError::new_err)?
        };
        Ok(TestFunction { f })
    }

    /// The value at one point.
    fn __call__(&self, x: PyReadonlyArray1<'_, f64>) -> PyResult<f64> {
        // (a strided view, as some optimizers pass, is copied)
        let x = x.as_array().to_vec();
        if x.len() != self.f.m {
            return Err(pyo3::exceptions::PyValueError::new_err(format!(
                "expected a point of {} coordinates, found {}",
                self.f.m,
                x.len()
            )));
        }
        Ok(self.f.eval(&x))
    }

    /// The values at the rows of a 2-D array.
    fn batch<'py>(&self, py: Python<'py>, x: numpy::PyReadonlyArray2<'_, f64>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let a = x.as_array();
        if a.ncols() != self.f.m {
            return Err(pyo3::exceptions::PyValueError::new_err(format!(
                "expected rows of {} coordinates, found {}",
                self.f.m,
                a.ncols()
            )));
        }
        let v: Vec<f64> = a.rows().into_iter().map(|r| self.f.eval(&r.to_vec())).collect();
        Ok(PyArray1::from_vec(py, v))
    }

    /// `(lower, upper)` pairs, one per variable.
    #[getter]
    fn bounds(&self) -> Vec<(f64, f64)> {
        let b = self.f.bounds();
        b.lower.into_iter().zip(b.upper).collect()
    }

    /// The global minimum's value.
    #[getter]
    fn f_star(&self) -> f64 {
        self.f.f_star()
    }

    /// Where it is (`None` where not known in closed form).
    #[getter]
    fn x_opt(&self) -> Option<Vec<f64>> {
        self.f.x_opt_known().map(<[f64]>::to_vec)
    }

    #[getter]
    fn dim(&self) -> usize {
        self.f.m
    }

    #[getter]
    fn name(&self) -> &'static str {
        self.f.base.name
    }
}

#[pymodule]
fn _imita(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("ImitaError", py.get_type::<ImitaError>())?;
    m.add("ModelError", py.get_type::<ModelError>())?;
    m.add("AnalysisError", py.get_type::<AnalysisError>())?;
    m.add_class::<Model>()?;
    m.add_class::<TestFunction>()?;
    m.add_function(wrap_pyfunction!(configure, m)?)?;
    m.add_function(wrap_pyfunction!(methods, m)?)?;
    m.add_function(wrap_pyfunction!(search, m)?)?;
    m.add_function(wrap_pyfunction!(optimize, m)?)?;
    m.add_function(wrap_pyfunction!(resume, m)?)?;
    m.add_function(wrap_pyfunction!(runs, m)?)?;
    m.add_function(wrap_pyfunction!(show, m)?)?;
    m.add_function(wrap_pyfunction!(points, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
