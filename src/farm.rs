//! Evaluating a series of trial points elsewhere: a [`Farm`] maps each point
//! to the text its work produced (on other processes: see the `mpi` module
//! behind the `mpi` feature). The work of a point is a pure function of the
//! point, so a farmed run gives the same values as a local one, in point order.

use std::collections::BTreeMap;

use crate::task::Task;
use crate::Engine;

/// Evaluates the work of every point of a series; `result[i]` belongs to `points[i]`.
pub trait Farm {
    /// The work's texts, in point order.
    fn map(&self, points: &[Vec<f64>]) -> Vec<String>;
}

/// A task's work at a point: its state variables, or why it failed (JSON).
pub fn task_work(engine: &Engine, task: &Task, x: &[f64]) -> String {
    let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| crate::task::evaluate::state_at(engine, task, x)))
        .unwrap_or_else(|p| Err(format!("the simulation panicked: {}", panic_text(&p))));
    serde_json::to_string(&r).unwrap_or_else(|e| {
        serde_json::to_string(&Err::<BTreeMap<String, f64>, String>(format!("unencodable state: {e}")))
            .unwrap_or_default()
    })
}

/// The state variables back from a task's work text.
pub fn task_result(text: &str) -> Result<BTreeMap<String, f64>, String> {
    serde_json::from_str::<Result<BTreeMap<String, f64>, String>>(text)
        .unwrap_or_else(|e| Err(format!("a worker's answer could not be read: {e}")))
}

/// An objective's work at a point: its value (JSON; `null` where undefined).
pub fn value_work(objective: &(dyn Fn(&[f64]) -> Result<f64, String> + Sync), x: &[f64]) -> String {
    let v = imita_core::search::evaluate(objective, x);
    serde_json::to_string(&if v.is_finite() { Some(v) } else { None }).unwrap_or_else(|_| "null".into())
}

/// The value back from an objective's work text.
pub fn value_result(text: &str) -> f64 {
    serde_json::from_str::<Option<f64>>(text).ok().flatten().unwrap_or(f64::NAN)
}

/// A panic's message.
pub fn panic_text(p: &Box<dyn std::any::Any + Send>) -> String {
    p.downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "(no message)".into())
}
