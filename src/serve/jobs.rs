//! The dashboard's jobs: a `resume` of a run (with the intervals the designer set) or a
//! section of the criterion, each on its own thread of the server's process, with
//! progress for the page and a cancel flag. A resume job is an ordinary run of the task
//! layer: every series is committed as it completes, so a server killed with SIGKILL
//! leaves the run `interrupted` (its writer's pid is gone) with its committed series,
//! and the run resumes from the page after a restart.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

use serde::Serialize;
use serde_json::Value;

/// What a job does.
#[derive(Debug, Clone, Copy, Serialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum JobKind {
    /// Continue a run's search.
    Resume,
    /// Simulate a section of the criterion.
    Section,
}

/// Where a job is.
#[derive(Debug, Clone, Serialize)]
pub struct JobStatus {
    /// `running`, `finished`, `cancelled` or `failed`.
    pub state: String,
    /// Evaluations or grid points done.
    pub done: usize,
    /// Of how many.
    pub total: usize,
    /// The error of a failed job.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    /// What it produced (a run report, a section).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub result: Option<Value>,
}

/// A job.
pub struct Job {
    /// Its number.
    pub id: u64,
    /// What it does.
    pub kind: JobKind,
    /// The run it works on.
    pub run: String,
    /// Set to stop it after the series (or batch of grid points) in progress.
    pub cancel: Arc<AtomicBool>,
    status: Mutex<JobStatus>,
}

impl Job {
    /// Its status now.
    pub fn status(&self) -> JobStatus {
        self.status.lock().unwrap_or_else(|e| e.into_inner()).clone()
    }

    /// Tell its progress.
    pub fn progress(&self, done: usize, total: usize) {
        let mut s = self.status.lock().unwrap_or_else(|e| e.into_inner());
        s.done = done;
        s.total = total;
    }

    /// Do its work (a panic ends it `failed`, not the server) and keep what it produced.
    pub fn run<T: Serialize, E: std::fmt::Display>(&self, work: impl FnOnce() -> Result<T, E>) {
        let out = std::panic::catch_unwind(std::panic::AssertUnwindSafe(work));
        self.end(match out {
            Ok(Ok(r)) => Ok(serde_json::to_value(&r).unwrap_or_default()),
            Ok(Err(e)) => Err(e.to_string()),
            Err(p) => Err(format!("the job panicked: {}", crate::farm::panic_text(&p))),
        });
    }

    /// Its end: a result or an error.
    pub fn end(&self, out: Result<Value, String>) {
        let mut s = self.status.lock().unwrap_or_else(|e| e.into_inner());
        match out {
            Ok(v) => {
                s.state = if self.cancel.load(Ordering::SeqCst) { "cancelled" } else { "finished" }.into();
                s.result = Some(v);
            }
            Err(e) => {
                s.state = "failed".into();
                s.error = Some(e);
            }
        }
    }

    /// Whether it still runs.
    pub fn running(&self) -> bool {
        self.status().state == "running"
    }

    /// As the page shows it.
    pub fn json(&self) -> Value {
        let s = self.status();
        serde_json::json!({ "id": self.id, "kind": self.kind, "run": self.run, "state": s.state, "done": s.done,
            "total": s.total, "error": s.error, "result": s.result })
    }
}

/// The server's jobs, newest last.
#[derive(Default)]
pub struct Jobs {
    next: AtomicU64,
    list: Mutex<Vec<Arc<Job>>>,
}

impl Jobs {
    /// Register a new running job on `run`; refused while another job of the same kind runs on it.
    pub fn add(&self, kind: JobKind, run: &str) -> Result<Arc<Job>, String> {
        let mut list = self.list.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(j) = list.iter().find(|j| j.run == run && j.kind == kind && j.running()) {
            return Err(format!("job {} already works on run {run}: wait for it or cancel it", j.id));
        }
        let job = Arc::new(Job {
            id: self.next.fetch_add(1, Ordering::SeqCst) + 1,
            kind,
            run: run.to_string(),
            cancel: Arc::new(AtomicBool::new(false)),
            status: Mutex::new(JobStatus { state: "running".into(), done: 0, total: 0, error: None, result: None }),
        });
        list.push(job.clone());
        Ok(job)
    }

    /// A job by number.
    pub fn get(&self, id: u64) -> Option<Arc<Job>> {
        self.list.lock().unwrap_or_else(|e| e.into_inner()).iter().find(|j| j.id == id).cloned()
    }

    /// Every job, as the page shows them.
    pub fn json(&self) -> Value {
        let list = self.list.lock().unwrap_or_else(|e| e.into_inner());
        Value::Array(list.iter().map(|j| j.json()).collect())
    }

    /// Whether a job runs on `run`.
    pub fn busy(&self, run: &str) -> bool {
        self.list.lock().unwrap_or_else(|e| e.into_inner()).iter().any(|j| j.run == run && j.running())
    }
}
