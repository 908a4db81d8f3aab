//! The dashboard's JSON: the same functions the command line prints through
//! (`imita::json::runs` for `runs --json`, the task layer's reports for `show
//! --json` and `resume --max-evals 0 --json`, its sections for `sections
//! --json`), over a cache of each run's stored points that follows a live run
//! series by series.

use std::collections::{BTreeMap, HashMap};
use std::sync::{Arc, Mutex};

use serde_json::{json, Value};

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

/// Non-finite numbers as `null` (JSON has no NaN).
fn num(v: f64) -> Value {
    if v.is_finite() {
        json!(v)
    } else {
        Value::Null
    }
}

/// What the run page is built on: the run's state, its task's variables, constraints and
/// minimized quantities with their intervals in force, and the report `show --json` prints.
pub fn run_json(v: &RunView) -> Value {
    let t = &v.stored.task;
    let m = &v.stored.meta;
    let report = v.report();
    let in_force: BTreeMap<String, ([f64; 2], bool)> =
        t.bindings_in_force(&m.bindings).into_iter().map(|(n, b, set)| (n, (b, set))).collect();
    let minimized: Vec<Value> = t
        .minimized()
        .iter()
        .map(|q| {
            let (b, set) = in_force.get(&q.name).copied().unwrap_or((q.binding, false));
            json!({ "name": q.name, "state": q.side.state, "side": [num(q.side.min), num(q.side.max)],
                "unit": q.side.unit, "task_binding": q.binding, "binding": b, "rebound": set,
                "normalize": format!("{:?}", q.normalize).to_lowercase() })
        })
        .collect();
    let best = v.parts.iter().copied().min_by(|a, b| a.total().total_cmp(&b.total()));
    json!({
        "run": m.id, "status": m.status, "task_file": m.task_file, "task": t.name, "created": m.created,
        "evaluations": m.evaluations, "series": m.series, "step": m.step, "rebinds": m.rebinds,
        "bindings": m.bindings, "max_evals": t.max_evals,
        "best_parts": best.map(|p| json!({"F": p.total(), "F1": p.f1, "F2": p.f2, "F3": p.f3})),
        "variables": t.variables.iter().map(|x| json!({"name": x.name, "min": x.min, "max": x.max})).collect::<Vec<_>>(),
        "constraints": t.constraints.iter().map(|c| json!({"state": c.state, "min": num(c.min), "max": num(c.max), "unit": c.unit})).collect::<Vec<_>>(),
        "minimized": minimized,
        "criterion": matches!(t.goal, crate::task::spec::Goal::Criterion { .. }),
        "states": v.points.names,
        "report": report,
    })
}

/// Every stored point from `from` on: sequence number, F and step under the intervals in
/// force, and the design vector by variable (columns).
pub fn points_json(v: &RunView, from: usize) -> Value {
    let from = from.min(v.points.len());
    let raw = &v.points.raw[from..];
    let parts = &v.parts[from..];
    let dims = v.stored.task.variables.len();
    let x: Vec<Vec<Value>> =
        (0..dims).map(|k| raw.iter().map(|p| num(p.x.get(k).copied().unwrap_or(f64::NAN))).collect()).collect();
    json!({
        "from": from,
        "seq": raw.iter().map(|p| p.seq).collect::<Vec<_>>(),
        "F": parts.iter().map(|p| num(p.total())).collect::<Vec<_>>(),
        "step": parts.iter().map(|p| p.step()).collect::<Vec<_>>(),
        "x": x,
    })
}

/// One state variable over every stored point (`null` where a point failed).
pub fn column_json(v: &RunView, name: &str) -> Option<Value> {
    if !v.points.names.iter().any(|n| n == name) {
        return None;
    }
    Some(json!({ "name": name, "values": (0..v.points.len()).map(|i| num(v.points.get(i, name))).collect::<Vec<_>>() }))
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

/// The preview of new intervals: the report `resume --max-evals 0` would give, and every
/// point's F and step under them.
pub fn rescore_json(engine: &Engine, v: &RunView, changes: &[(String, [f64; 2])]) -> Result<Value, TaskError> {
    let t0 = std::time::Instant::now();
    let (report, parts) = engine.rebound(&v.stored, &v.points, changes)?;
    let ms = t0.elapsed().as_secs_f64() * 1e3;
    Ok(json!({
        "report": report,
        "F": parts.iter().map(|p| num(p.total())).collect::<Vec<_>>(),
        "step": parts.iter().map(|p| p.step()).collect::<Vec<_>>(),
        "server_ms": ms,
    }))
}
