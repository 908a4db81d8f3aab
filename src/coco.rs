//! COCO's `bbob` suite as the external yardstick of the searchers (feature `coco`).
//!
//! The problems are COCO's own (its C code through the `coco-rs` bindings: the 24
//! noiseless functions, each instance rotated and shifted as COCO defines it), and COCO's
//! observer writes the standard data folder (`exdata/<folder>`), which `cocopp` reads
//! beside the data of other algorithms (`scripts/coco_bench.py` runs pycma's BIPOP-CMA-ES
//! and scipy's differential evolution on the same problems through `cocoex`).
//!
//! Each problem gets a budget of `budget x dimension` evaluations. The searcher runs on
//! the region of interest $[-5, 5]^d$ with one worker thread (the observer logs
//! evaluations in order); when it finishes with budget left it is started again with the
//! next seed (independent restarts, as COCO's example experiment does), until the budget
//! is spent or COCO's final target $f_{opt} + 10^{-8}$ is hit.

use std::ops::ControlFlow;
use std::sync::Mutex;

use coco_rs::{observer, suite, Observer, Suite};
use imita_core::{AnalysisError, Bounds};

use crate::search::SearchSpec;
use crate::Engine;

/// What to run.
#[derive(Debug, Clone)]
pub struct CocoOptions {
    /// The registered searcher.
    pub searcher: String,
    /// Its settings.
    pub settings: Vec<(String, f64)>,
    /// Dimensions (COCO's bbob has 2, 3, 5, 10, 20, 40).
    pub dimensions: Vec<usize>,
    /// Function indices, COCO's syntax (`1-24`, `1,3,15-19`).
    pub functions: String,
    /// Instances, COCO's syntax (`1-15`).
    pub instances: String,
    /// Evaluations per problem, times the dimension.
    pub budget: f64,
    /// Seed of the first start; restart k uses `seed + k`.
    pub seed: u64,
    /// The data folder's name under `exdata/` (COCO adds a number if it exists).
    pub folder: String,
}

impl Default for CocoOptions {
    /// Globex, dimensions 2 and 5, every function, instances 1-15, 10^4 x d evaluations, seed 0.
    fn default() -> Self {
        CocoOptions {
            searcher: "globex".into(),
            settings: vec![],
            dimensions: vec![2, 5],
            functions: "1-24".into(),
            instances: "1-15".into(),
            budget: 1e4,
            seed: 0,
            folder: "imita-globex".into(),
        }
    }
}

/// One problem's run.
#[derive(Debug, Clone, serde::Serialize)]
pub struct CocoRun {
    /// COCO's problem id, `bbob_f<f>_i<i>_d<d>`.
    pub id: String,
    /// Evaluations spent.
    pub evaluations: u64,
    /// Starts of the searcher.
    pub starts: u64,
    /// Whether the final target was hit.
    pub hit: bool,
    /// The best value found above the problem's optimum, $f_{best} - f_{opt}$.
    pub precision: f64,
}

/// Run the searcher on every selected problem of `bbob`; `progress` hears each problem's
/// run. The data folder COCO wrote, and the runs.
pub fn bench_coco(
    engine: &Engine,
    o: &CocoOptions,
    progress: &mut dyn FnMut(&CocoRun),
) -> Result<(String, Vec<CocoRun>), AnalysisError> {
    let bad = |what: String| AnalysisError::Numerical(what);
    if !(o.budget.is_finite() && o.budget > 0.0) {
        return Err(bad(format!("budget: expected a positive multiple of the dimension, found {}", o.budget)));
    }
    if o.dimensions.is_empty() {
        return Err(bad("no dimension asked for".into()));
    }
    // COCO's progress lines go to stdout, which is the caller's (the runs as JSON lines)
    coco_rs::LogLevel::Warning.set();
    let dims = o.dimensions.iter().map(|d| d.to_string()).collect::<Vec<_>>().join(",");
    let filter = format!("dimensions: {dims} function_indices: {}", o.functions);
    let mut suite =
        Suite::new(suite::Name::Bbob, &format!("instances: {}", o.instances), &filter).ok_or_else(|| {
            bad(format!(
                "COCO refused the suite (instances `{}`, functions `{}`, dimensions {dims})",
                o.instances, o.functions
            ))
        })?;
    let info = format!("{} with independent restarts", o.searcher);
    let options = format!("result_folder: {} algorithm_name: {} algorithm_info: \"{info}\"", o.folder, o.searcher);
    let mut obs = Observer::new(observer::Name::Bbob, &options)
        .ok_or_else(|| bad(format!("COCO refused the observer options `{options}`")))?;
    let folder = obs.result_folder().to_string();
    let mut runs = Vec::new();
    while let Some(problem) = suite.next_problem(Some(&mut obs)) {
        let id = problem.id().to_string();
        let d = problem.dimension();
        let budget = (o.budget * d as f64).round().max(1.0) as u64;
        let ranges = problem.ranges_of_interest();
        let bounds = Bounds {
            lower: ranges.iter().map(|r| *r.start()).collect(),
            upper: ranges.iter().map(|r| *r.end()).collect(),
        };
        let cell = Mutex::new(problem);
        let lock = || cell.lock().unwrap_or_else(|e| e.into_inner());
        let objective = |x: &[f64]| -> Result<f64, String> {
            let mut y = [0.0];
            lock().evaluate_function(x, &mut y);
            Ok(y[0])
        };
        let mut starts = 0u64;
        loop {
            let (used, hit) = {
                let p = lock();
                (p.evaluations(), p.final_target_hit())
            };
            if hit || used >= budget {
                break;
            }
            let spec = SearchSpec {
                searcher: o.searcher.clone(),
                bounds: bounds.clone(),
                max_evals: (budget - used) as usize,
                extremes: 1,
                seed: o.seed.wrapping_add(starts),
                threads: Some(1),
                settings: o.settings.clone(),
            };
            let mut stop_at_target = |_: &imita_core::search::SeriesReport<'_>| match lock().final_target_hit() {
                true => ControlFlow::Break(()),
                false => ControlFlow::Continue(()),
            };
            let out = engine.search(&spec, &objective, &mut stop_at_target)?;
            starts += 1;
            if out.evaluations == 0 {
                break;
            }
        }
        let p = lock();
        let precision = p.best_observed_value() - p.best_value();
        let run = CocoRun { id, evaluations: p.evaluations(), starts, hit: p.final_target_hit(), precision };
        drop(p);
        progress(&run);
        runs.push(run);
    }
    Ok((folder, runs))
}
