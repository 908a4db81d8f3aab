//! The runs as versions before the SQLite results database ([`crate::results`])
//! kept them: in the sled timing database, its own trees. Read once, to copy
//! them into the results database (`Engine::results`); the row types
//! [`RunMeta`] and [`PointRow`] are the task layer's view of a run in both.
//!
//! Trees: `texts` (task and model texts by content hash), `runs` (run id ->
//! [`RunMeta`]) and `points` (run id, NUL, 8-byte big-endian sequence number ->
//! [`PointRow`]). A series is committed in one transaction over `runs` and
//! `points` and flushed: an interrupted run loses at most the series in progress,
//! and the stored checkpoint always matches the stored points.
//!
//! The rows are opaque to this crate beyond their serde shape: what a design
//! vector or a state variable means is the task layer's business.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use sled::transaction::{ConflictableTransactionError, TransactionError};
use sled::Transactional;

use crate::store::{Store, StoreError};

/// One run of an optimization task.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct RunMeta {
    /// The run's name (unique).
    pub id: String,
    /// The task file as the user named it.
    pub task_file: String,
    /// Content hash of the task text (key into `texts`).
    pub task_hash: String,
    /// Content hash of the model text.
    pub model_hash: String,
    /// The model file as the task named it.
    pub model_file: String,
    /// Seconds since the Unix epoch when it was created.
    pub created: u64,
    /// Evaluations stored.
    pub evaluations: usize,
    /// Series stored.
    pub series: usize,
    /// The strategy step reached (1, 2 or 3).
    pub step: u8,
    /// `running`, `finished`, `budget` or `interrupted`.
    pub status: String,
    /// The search driver's checkpoint (JSON) after the last stored series.
    pub checkpoint: String,
    /// Binding intervals changed in the dialog (name -> [lo, hi]).
    #[serde(default)]
    pub bindings: BTreeMap<String, [f64; 2]>,
    /// How many times the run was resumed with new binding intervals.
    #[serde(default)]
    pub rebinds: usize,
    /// The task layer's own data (JSON): the extremes found.
    #[serde(default)]
    pub extremes: String,
}

/// One evaluated trial point.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct PointRow {
    /// Sequence number within the run, from 0.
    pub seq: u64,
    /// The series it belonged to, from 1.
    pub series: usize,
    /// The design vector, in the task's variable order.
    pub x: Vec<f64>,
    /// State variables by name (absent where the simulation failed).
    pub state: BTreeMap<String, f64>,
    /// The objective's parts under the binding intervals in force when it was stored.
    pub f1: f64,
    /// Side-constraint part.
    pub f2: f64,
    /// Compromise part.
    pub f3: f64,
    /// Why the point could not be simulated.
    #[serde(default)]
    pub failure: Option<String>,
}

#[derive(Serialize, Deserialize)]
#[serde(tag = "schema")]
enum StoredRun {
    #[serde(rename = "1")]
    V1(RunMeta),
}

#[derive(Serialize, Deserialize)]
#[serde(tag = "schema")]
enum StoredPoint {
    #[serde(rename = "1")]
    V1(PointRow),
}

fn point_key(run: &str, seq: u64) -> Vec<u8> {
    let mut k = run.as_bytes().to_vec();
    k.push(0);
    k.extend_from_slice(&seq.to_be_bytes());
    k
}

/// A stable content hash (FNV-1a, 64 bit), hex.
pub fn content_hash(text: &str) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in text.bytes() {
        h ^= b as u64;
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    format!("{h:016x}")
}

impl Store {
    fn tree(&self, name: &str) -> Result<sled::Tree, StoreError> {
        self.db.open_tree(name).map_err(|e| self.corrupt(e.to_string()))
    }

    /// Keep a text (task or model) by its content hash; returns the hash.
    pub fn put_text(&self, text: &str) -> Result<String, StoreError> {
        let hash = content_hash(text);
        self.tree("texts")?.insert(hash.as_bytes(), text.as_bytes()).map_err(|e| self.corrupt(e.to_string()))?;
        Ok(hash)
    }

    /// A kept text.
    pub fn text(&self, hash: &str) -> Result<Option<String>, StoreError> {
        let v = self.tree("texts")?.get(hash.as_bytes()).map_err(|e| self.corrupt(e.to_string()))?;
        Ok(v.map(|b| String::from_utf8_lossy(&b).into_owned()))
    }

    /// A stored run.
    pub fn run(&self, id: &str) -> Result<Option<RunMeta>, StoreError> {
        let v = self.tree("runs")?.get(id.as_bytes()).map_err(|e| self.corrupt(e.to_string()))?;
        match v {
            None => Ok(None),
            Some(b) => match serde_json::from_slice::<StoredRun>(&b) {
                Ok(StoredRun::V1(m)) => Ok(Some(m)),
                Err(e) => Err(self.corrupt(format!("run {id}: {e}"))),
            },
        }
    }

    /// Every stored run, by id.
    pub fn runs(&self) -> Result<Vec<RunMeta>, StoreError> {
        let mut out = Vec::new();
        for item in self.tree("runs")?.iter() {
            let (k, v) = item.map_err(|e| self.corrupt(e.to_string()))?;
            match serde_json::from_slice::<StoredRun>(&v) {
                Ok(StoredRun::V1(m)) => out.push(m),
                Err(e) => return Err(self.corrupt(format!("run {}: {e}", String::from_utf8_lossy(&k)))),
            }
        }
        Ok(out)
    }

    /// Store a run's metadata and a series of its points in one transaction, then flush.
    pub fn commit_series(&self, meta: &RunMeta, points: &[PointRow]) -> Result<(), StoreError> {
        let runs = self.tree("runs")?;
        let pts = self.tree("points")?;
        let meta_bytes = serde_json::to_vec(&StoredRun::V1(meta.clone())).map_err(|e| self.corrupt(e.to_string()))?;
        let rows: Vec<(Vec<u8>, Vec<u8>)> = points
            .iter()
            .map(|p| {
                serde_json::to_vec(&StoredPoint::V1(p.clone()))
                    .map(|b| (point_key(&meta.id, p.seq), b))
                    .map_err(|e| self.corrupt(e.to_string()))
            })
            .collect::<Result<_, _>>()?;
        let res: Result<(), TransactionError<()>> = (&runs, &pts).transaction(|(r, p)| {
            for (k, v) in &rows {
                p.insert(k.as_slice(), v.as_slice())?;
            }
            r.insert(meta.id.as_bytes(), meta_bytes.as_slice())?;
            Ok::<(), ConflictableTransactionError<()>>(())
        });
        res.map_err(|e| self.corrupt(format!("{e:?}")))?;
        self.db.flush().map_err(|e| self.corrupt(e.to_string()))?;
        Ok(())
    }

    /// Every stored point of a run, in sequence order.
    pub fn points(&self, id: &str) -> Result<Vec<PointRow>, StoreError> {
        let mut prefix = id.as_bytes().to_vec();
        prefix.push(0);
        let mut out = Vec::new();
        for item in self.tree("points")?.scan_prefix(&prefix) {
            let (_, v) = item.map_err(|e| self.corrupt(e.to_string()))?;
            match serde_json::from_slice::<StoredPoint>(&v) {
                Ok(StoredPoint::V1(p)) => out.push(p),
                Err(e) => return Err(self.corrupt(format!("a point of run {id}: {e}"))),
            }
        }
        Ok(out)
    }
}
