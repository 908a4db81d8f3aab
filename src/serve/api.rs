//! The dashboard's view of the runs: a cache of each run's stored points (and
//! their parts of F under the intervals in force) that follows a live run series
//! by series. What the pages show is built from it by `imita::json` (`run_page`,
//! `point_columns`, `state_column`, `preview`), with the same task-layer reports the
//! command line prints (`show --json`, `resume --max-evals 0 --json`).

use std::collections::HashMap;
use std::sync::{Arc, Mutex};

use serde_json::Value;

use crate::task::objective::{Parts, Scorer};
use crate::task::rebind::{report_on, rescore, StoredPoints};
use crate::task::run::{RunReport, Stored};
use crate::task::TaskError;
use crate::Engine;

/// One run as the dashboard holds it: the stored run, its points, their parts under
/// the intervals in force.
pub struct RunView {
    /// The run and its task.
    pub stored: Stored,
    /// Every stored point.
    pub points: StoredPoints,
    /// Their parts of F under `stored.meta.bindings`.
    pub parts: Vec<Parts>,
}

impl RunView {
    /// The report `imita show RUN --json` prints.
    pub fn report(&self) -> RunReport {
        let extremes: Vec<imita_core::Extreme> = serde_json::from_str(&self.stored.meta.extremes).unwrap_or_default();
        report_on(&self.stored.task, &self.stored.meta, &self.points, &self.parts, &extremes)
    }
}

/// The runs the dashboard has read, refreshed from the database on every use.
#[derive(Default)]
pub struct Views {
    map: Mutex<HashMap<String, Arc<Mutex<RunView>>>>,
}

impl Views {
    /// Run `id` as it stands in the database now.
    pub fn get(&self, engine: &Engine, id: &str) -> Result<Arc<Mutex<RunView>>, TaskError> {
        let store = engine.results_db()?;
        let Some(meta) = store.run(id)? else {
            self.map.lock().unwrap_or_else(|e| e.into_inner()).remove(id);
            // the task layer's error, with the names stored
            return Err(engine.stored_run(id).err().unwrap_or_else(|| TaskError::Argument(format!("no run `{id}`"))));
        };
        let cached = self.map.lock().unwrap_or_else(|e| e.into_inner()).get(id).cloned();
        let view = match cached {
            Some(v) if v.lock().unwrap_or_else(|e| e.into_inner()).stored.meta.task_hash == meta.task_hash => v,
            _ => {
                let stored = engine.stored_run(id)?;
                let points = StoredPoints::load(engine, id)?;
                let v = Arc::new(Mutex::new(RunView { stored, points, parts: vec![] }));
                self.map.lock().unwrap_or_else(|e| e.into_inner()).insert(id.to_string(), v.clone());
                v
            }
        };
        {
            let mut v = view.lock().unwrap_or_else(|e| e.into_inner());
            let next = v.points.raw.last().map(|p| p.seq + 1).unwrap_or(0);
            let (names, fresh) = store.points_raw_from(id, next)?;
            let grew = !fresh.is_empty();
            if grew {
                v.points.extend(names, fresh);
            }
            let rebound = v.stored.meta.bindings != meta.bindings;
            v.stored.meta = meta;
            if grew || rebound || v.parts.len() != v.points.len() {
                let scorer = Scorer::new(&v.stored.task).map_err(TaskError::Argument)?;
                v.parts = rescore(&v.stored.task, &scorer, &v.points, &v.stored.meta.bindings);
            }
        }
        Ok(view)
    }

    /// Forget a run (deleted).
    pub fn forget(&self, id: &str) {
        self.map.lock().unwrap_or_else(|e| e.into_inner()).remove(id);
    }
}

/// Parse `{"bindings": {"NAME": [LO, HI], ...}}`.
pub fn bindings_of(body: &Value) -> Result<Vec<(String, [f64; 2])>, String> {
    let Some(b) = body.get("bindings") else { return Ok(vec![]) };
    let Some(obj) = b.as_object() else { return Err("`bindings`: expected an object NAME -> [LO, HI]".into()) };
    obj.iter()
        .map(|(k, v)| {
            let pair = v.as_array().filter(|a| a.len() == 2).and_then(|a| Some([a[0].as_f64()?, a[1].as_f64()?]));
            pair.map(|p| (k.clone(), p)).ok_or_else(|| format!("`bindings.{k}`: expected [LO, HI], two numbers"))
        })
        .collect()
}

impl RunView {
    /// The run page's data (`imita::json::run_page`).
    pub fn json(&self) -> Value {
        crate::json::run_page(&self.stored, &self.points, &self.parts, &self.report())
    }

    /// The preview of `changes` (`imita::json::preview`) as JSON.
    pub fn preview(&self, engine: &Engine, changes: &[(String, [f64; 2])]) -> Result<Value, TaskError> {
        let t0 = std::time::Instant::now();
        let (report, parts) = engine.rebound(&self.stored, &self.points, changes)?;
        Ok(crate::json::preview(&report, &parts, t0.elapsed().as_secs_f64() * 1e3, true))
    }

    /// The preview as the page takes it: `u32` length (little-endian) of the JSON head
    /// (without the arrays), the head, zeros up to a multiple of 8 bytes, every point's F as
    /// little-endian f64 (NaN where undefined), every point's step as a byte. Exact, and
    /// read by the browser without parsing 100 000 numbers.
    pub fn preview_binary(&self, engine: &Engine, changes: &[(String, [f64; 2])]) -> Result<Vec<u8>, TaskError> {
        let t0 = std::time::Instant::now();
        let (report, parts) = engine.rebound(&self.stored, &self.points, changes)?;
        let head = crate::json::preview(&report, &parts, t0.elapsed().as_secs_f64() * 1e3, false).to_string();
        let mut out = Vec::with_capacity(head.len() + 16 + 9 * parts.len());
        out.extend_from_slice(&(head.len() as u32).to_le_bytes());
        out.extend_from_slice(head.as_bytes());
        out.resize(out.len().next_multiple_of(8), 0);
        for p in &parts {
            let f = p.total();
            out.extend_from_slice(&(if f.is_finite() { f } else { f64::NAN }).to_le_bytes());
        }
        out.extend(parts.iter().map(|p| p.step()));
        Ok(out)
    }
}
