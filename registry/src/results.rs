//! The results database: optimization runs and every trial point they
//! evaluated, in SQLite (bundled, WAL mode): one writer and any number of
//! readers in other processes at the same time, so `runs`, `show`, `export`,
//! a dashboard or a notebook (`pandas.read_sql`) can watch a run as it goes.
//!
//! Schema (version [`RESULTS_SCHEMA`], in `meta`; `docs/database.md` documents it):
//! `texts` (task and model texts by content hash), `runs` (one row per run:
//! name, files, hashes, state, started, finished, evaluations, series, step,
//! binding intervals in force, the writer's pid and heartbeat), `points` (run,
//! seq, series, design vector and state variables, F, F1, F2, F3, failure),
//! `extremes` and `checkpoints` (the latest only; a commit with an empty
//! checkpoint or extremes leaves the stored ones as they are). A series is one
//! transaction: a run killed at any moment loses at most the series in
//! progress, and its stored checkpoint always matches its stored points.
//! Design vectors and state variables are little-endian f64 blobs (the names
//! once per run, in `runs.state_names`): exact, compact, and non-finite values
//! stored and read back as they are; F and its parts are SQL `NULL` where not finite.
//!
//! The rows are opaque to this crate beyond their shape: what a design vector
//! or a state variable means is the task layer's business.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Duration;

use rusqlite::{params, Connection, OptionalExtension};

pub use crate::runs::{content_hash, PointRow, RunMeta};

/// The schema this build writes and reads.
pub const RESULTS_SCHEMA: i64 = 2;

/// The sections of the criterion through a run's designs (schema 2): the task layer's JSON.
const SECTIONS_TABLE: &str = "CREATE TABLE IF NOT EXISTS sections (
    run TEXT NOT NULL REFERENCES runs(id) ON DELETE CASCADE, id INTEGER NOT NULL,
    created INTEGER NOT NULL, data TEXT NOT NULL, PRIMARY KEY (run, id));";

/// A stored section of the criterion.
#[derive(Debug, Clone, PartialEq)]
pub struct SectionRow {
    /// Its number within the run, from 1.
    pub id: i64,
    /// Seconds since the Unix epoch when it was stored.
    pub created: i64,
    /// The task layer's JSON.
    pub data: String,
}

/// How long a writer waits for another process's transaction before giving up.
pub const BUSY_TIMEOUT: Duration = Duration::from_secs(10);

/// Errors of the results database. None of them advises deleting anything.
#[non_exhaustive]
#[derive(Debug, thiserror::Error)]
pub enum ResultsError {
    /// SQLite refused (disk full, read-only, locked past the timeout, damaged).
    #[error("results database {path}: {detail}")]
    Sqlite {
        /// The database file.
        path: PathBuf,
        /// What SQLite said, and what to do.
        detail: String,
    },
    /// Written by a newer imita.
    #[error(
        "results database {path} has schema {found}, this imita reads schema {supported}: upgrade imita \
         (the file is left as it is)"
    )]
    Newer {
        /// The database file.
        path: PathBuf,
        /// Its schema.
        found: i64,
        /// Ours.
        supported: i64,
    },
    /// A row that cannot be read back.
    #[error("results database {path}: run {run}: {detail} (other runs are not affected; `imita runs --delete {run}` removes it)")]
    Damaged {
        /// The database file.
        path: PathBuf,
        /// The run.
        run: String,
        /// What was wrong.
        detail: String,
    },
}

/// A stored point as stored: its state variables' values in the run's name order.
#[derive(Debug, Clone, PartialEq)]
pub struct RawPoint {
    /// Sequence number within the run.
    pub seq: u64,
    /// Its series.
    pub series: usize,
    /// The design vector.
    pub x: Vec<f64>,
    /// State variables in the order of the run's names (NaN where absent).
    pub state: Vec<f64>,
    /// Constraint part.
    pub f1: f64,
    /// Side-constraint part.
    pub f2: f64,
    /// Compromise part.
    pub f3: f64,
    /// Why the point could not be simulated.
    pub failure: Option<String>,
}

/// Size of one run in the database.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSize {
    /// The run.
    pub id: String,
    /// Its points.
    pub points: u64,
    /// Bytes of its points, checkpoint and extremes (as SQLite counts their payload).
    pub bytes: u64,
}

/// The results database.
pub struct Results {
    conn: std::sync::Mutex<Connection>,
    path: PathBuf,
}

fn now() -> i64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_secs() as i64).unwrap_or(0)
}

/// The results file beside a timing database directory: `<dir>/results.sqlite` next to
/// `timings.sled`, else `<db>.results.sqlite`.
pub fn results_path(timing_db: &Path) -> PathBuf {
    match (timing_db.file_name().and_then(|f| f.to_str()), timing_db.parent()) {
        (Some("timings.sled"), Some(parent)) => parent.join("results.sqlite"),
        _ => {
            let mut s = timing_db.as_os_str().to_owned();
            s.push(".results.sqlite");
            PathBuf::from(s)
        }
    }
}

/// Little-endian f64s: exact, compact, and NaN or infinities as they are.
fn f64_blob(values: impl Iterator<Item = f64>) -> Vec<u8> {
    values.flat_map(|v| v.to_le_bytes()).collect()
}

fn f64s(blob: &[u8]) -> Result<Vec<f64>, String> {
    if blob.len() % 8 != 0 {
        return Err(format!("a vector of {} bytes is not a whole number of f64", blob.len()));
    }
    Ok(blob.chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes"))).collect())
}

fn finite(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

impl Results {
    /// Open (creating if absent) the database at `path`; waits up to [`BUSY_TIMEOUT`] for another writer.
    pub fn open(path: &Path) -> Result<Results, ResultsError> {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|e| ResultsError::Sqlite {
                path: path.to_path_buf(),
                detail: format!("cannot create its directory: {e}"),
            })?;
        }
        let conn = Connection::open(path).map_err(|e| Self::err(path, e))?;
        conn.busy_timeout(BUSY_TIMEOUT).map_err(|e| Self::err(path, e))?;
        // WAL: readers never block the writer, nor it them; NORMAL sync never corrupts
        // (a power cut may lose the last series, not the file)
        let _: String =
            conn.query_row("PRAGMA journal_mode = WAL", [], |row| row.get(0)).map_err(|e| Self::err(path, e))?;
        conn.execute_batch("PRAGMA synchronous = NORMAL; PRAGMA foreign_keys = ON;").map_err(|e| Self::err(path, e))?;
        let r = Results { conn: std::sync::Mutex::new(conn), path: path.to_path_buf() };
        r.migrate()?;
        Ok(r)
    }

    fn err(path: &Path, e: rusqlite::Error) -> ResultsError {
        let text = e.to_string();
        let hint = match &e {
            rusqlite::Error::SqliteFailure(f, _) => match f.code {
                rusqlite::ErrorCode::DiskFull => "; free some space and run the command again (nothing stored is lost)",
                rusqlite::ErrorCode::ReadOnly
                | rusqlite::ErrorCode::PermissionDenied
                | rusqlite::ErrorCode::CannotOpen => {
                    "; check that the file and its directory are writable, or pass --db to use another place"
                }
                rusqlite::ErrorCode::DatabaseBusy | rusqlite::ErrorCode::DatabaseLocked => {
                    "; another imita process is writing this database: wait for it, or pass --db to use another"
                }
                rusqlite::ErrorCode::DatabaseCorrupt | rusqlite::ErrorCode::NotADatabase => {
                    "; `imita db check` reports which pages are damaged (keep a copy of the file before anything else)"
                }
                _ => "",
            },
            _ => "",
        };
        ResultsError::Sqlite { path: path.to_path_buf(), detail: format!("{text}{hint}") }
    }

    fn c(&self) -> std::sync::MutexGuard<'_, Connection> {
        self.conn.lock().unwrap_or_else(|e| e.into_inner())
    }

    fn sql(&self, e: rusqlite::Error) -> ResultsError {
        Self::err(&self.path, e)
    }

    fn damaged(&self, run: &str, detail: impl Into<String>) -> ResultsError {
        ResultsError::Damaged { path: self.path.clone(), run: run.into(), detail: detail.into() }
    }

    /// The database file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    fn migrate(&self) -> Result<(), ResultsError> {
        self.c()
            .execute_batch("CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);")
            .map_err(|e| self.sql(e))?;
        let found: Option<i64> = self
            .c()
            .query_row("SELECT value FROM meta WHERE key = 'schema'", [], |r| r.get::<_, String>(0))
            .optional()
            .map_err(|e| self.sql(e))?
            .and_then(|s| s.parse().ok());
        match found {
            Some(v) if v > RESULTS_SCHEMA => {
                Err(ResultsError::Newer { path: self.path.clone(), found: v, supported: RESULTS_SCHEMA })
            }
            Some(1) => {
                // schema 2 adds the sections of the criterion
                self.c().execute_batch(&format!("BEGIN IMMEDIATE; {SECTIONS_TABLE} INSERT OR REPLACE INTO meta (key, value) VALUES ('schema', '2'); COMMIT;"))
                    .map_err(|e| self.sql(e))?;
                Ok(())
            }
            Some(_) => Ok(()),
            None => {
                self.c()
                    .execute_batch(&format!(
                        "BEGIN IMMEDIATE;
                         CREATE TABLE IF NOT EXISTS texts (hash TEXT PRIMARY KEY, text TEXT NOT NULL);
                         CREATE TABLE IF NOT EXISTS runs (
                             id TEXT PRIMARY KEY, task_file TEXT NOT NULL, task_hash TEXT NOT NULL,
                             model_file TEXT NOT NULL, model_hash TEXT NOT NULL,
                             started INTEGER NOT NULL, finished INTEGER, state TEXT NOT NULL,
                             evaluations INTEGER NOT NULL, series INTEGER NOT NULL, step INTEGER NOT NULL,
                             bindings TEXT NOT NULL, rebinds INTEGER NOT NULL,
                             state_names TEXT NOT NULL DEFAULT '[]',
                             pid INTEGER, heartbeat INTEGER);
                         CREATE TABLE IF NOT EXISTS points (
                             run TEXT NOT NULL REFERENCES runs(id) ON DELETE CASCADE, seq INTEGER NOT NULL,
                             series INTEGER NOT NULL, x BLOB NOT NULL, state BLOB NOT NULL,
                             f REAL, f1 REAL, f2 REAL, f3 REAL, failure TEXT);
                         CREATE UNIQUE INDEX IF NOT EXISTS points_by_run ON points (run, seq);
                         CREATE TABLE IF NOT EXISTS extremes (
                             run TEXT PRIMARY KEY REFERENCES runs(id) ON DELETE CASCADE, data TEXT NOT NULL);
                         CREATE TABLE IF NOT EXISTS checkpoints (
                             run TEXT PRIMARY KEY REFERENCES runs(id) ON DELETE CASCADE, data TEXT NOT NULL);
                         {SECTIONS_TABLE}
                         INSERT OR REPLACE INTO meta (key, value) VALUES ('schema', '2');
                         COMMIT;"
                    ))
                    .map_err(|e| self.sql(e))?;
                Ok(())
            }
        }
    }

    /// Whether runs were already copied from the timing database of an earlier version.
    pub fn migrated(&self) -> Result<bool, ResultsError> {
        let v: Option<String> = self
            .c()
            .query_row("SELECT value FROM meta WHERE key = 'sled_migrated'", [], |r| r.get(0))
            .optional()
            .map_err(|e| self.sql(e))?;
        Ok(v.is_some())
    }

    /// Note that the earlier version's runs were copied (or that there were none).
    pub fn set_migrated(&self) -> Result<(), ResultsError> {
        self.c()
            .execute("INSERT OR REPLACE INTO meta (key, value) VALUES ('sled_migrated', ?1)", [now().to_string()])
            .map_err(|e| self.sql(e))?;
        Ok(())
    }

    /// Keep a text (task or model) by its content hash; returns the hash.
    pub fn put_text(&self, text: &str) -> Result<String, ResultsError> {
        let hash = content_hash(text);
        self.c()
            .execute("INSERT OR IGNORE INTO texts (hash, text) VALUES (?1, ?2)", params![hash, text])
            .map_err(|e| self.sql(e))?;
        Ok(hash)
    }

    /// A kept text.
    pub fn text(&self, hash: &str) -> Result<Option<String>, ResultsError> {
        self.c()
            .query_row("SELECT text FROM texts WHERE hash = ?1", [hash], |r| r.get(0))
            .optional()
            .map_err(|e| self.sql(e))
    }

    fn meta_of(&self, row: &rusqlite::Row<'_>) -> rusqlite::Result<(RunMeta, Option<i64>)> {
        let id: String = row.get(0)?;
        let bindings: String = row.get(10)?;
        Ok((
            RunMeta {
                id,
                task_file: row.get(1)?,
                task_hash: row.get(2)?,
                model_file: row.get(3)?,
                model_hash: row.get(4)?,
                created: row.get::<_, i64>(5)? as u64,
                status: row.get(6)?,
                evaluations: row.get::<_, i64>(7)? as usize,
                series: row.get::<_, i64>(8)? as usize,
                step: row.get::<_, i64>(9)? as u8,
                bindings: serde_json::from_str(&bindings).unwrap_or_default(),
                rebinds: row.get::<_, i64>(11)? as usize,
                checkpoint: row.get::<_, Option<String>>(12)?.unwrap_or_default(),
                extremes: row.get::<_, Option<String>>(13)?.unwrap_or_default(),
            },
            row.get(14)?,
        ))
    }

    const META_SELECT: &'static str =
        "SELECT r.id, r.task_file, r.task_hash, r.model_file, r.model_hash, r.started, r.state,
        r.evaluations, r.series, r.step, r.bindings, r.rebinds, c.data, e.data, r.pid
        FROM runs r LEFT JOIN checkpoints c ON c.run = r.id LEFT JOIN extremes e ON e.run = r.id";

    /// A stored run; a run whose writer died shows as `interrupted`.
    pub fn run(&self, id: &str) -> Result<Option<RunMeta>, ResultsError> {
        let sql = format!("{} WHERE r.id = ?1", Self::META_SELECT);
        let got = self.c().query_row(&sql, [id], |r| self.meta_of(r)).optional().map_err(|e| self.sql(e))?;
        Ok(got.map(|(m, pid)| Self::alive_or_interrupted(m, pid)))
    }

    /// Every stored run, by name; runs whose writer died show as `interrupted`.
    pub fn runs(&self) -> Result<Vec<RunMeta>, ResultsError> {
        let sql = format!("{} ORDER BY r.id", Self::META_SELECT);
        let c = self.c();
        let mut st = c.prepare(&sql).map_err(|e| self.sql(e))?;
        let rows = st.query_map([], |r| self.meta_of(r)).map_err(|e| self.sql(e))?;
        let mut out = Vec::new();
        for r in rows {
            let (m, pid) = r.map_err(|e| self.sql(e))?;
            out.push(Self::alive_or_interrupted(m, pid));
        }
        Ok(out)
    }

    /// `running` only while its writing process lives (same machine: its pid). The
    /// `heartbeat` column, refreshed at every series, is for other readers (how recent).
    fn alive_or_interrupted(mut m: RunMeta, pid: Option<i64>) -> RunMeta {
        if m.status == "running" {
            let alive = pid.is_some_and(|p| p as u32 == std::process::id() || process_alive(p));
            if !alive {
                m.status = "interrupted".into();
            }
        }
        m
    }

    /// Store a run's metadata, its checkpoint and extremes (where not empty: the stored
    /// ones stay otherwise), and a series of its points in one transaction.
    pub fn commit_series(&self, meta: &RunMeta, points: &[PointRow]) -> Result<(), ResultsError> {
        let c = self.c();
        // IMMEDIATE: a second writer waits for the lock here (up to the busy timeout), never mid-way
        let tx = rusqlite::Transaction::new_unchecked(&c, rusqlite::TransactionBehavior::Immediate)
            .map_err(|e| self.sql(e))?;
        let finished = matches!(meta.status.as_str(), "finished" | "budget").then(now);
        let bindings = serde_json::to_string(&meta.bindings).unwrap_or_else(|_| "{}".into());
        tx.execute(
            "INSERT INTO runs (id, task_file, task_hash, model_file, model_hash, started, finished, state,
                 evaluations, series, step, bindings, rebinds, pid, heartbeat)
             VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, ?15)
             ON CONFLICT (id) DO UPDATE SET task_file = excluded.task_file, task_hash = excluded.task_hash,
                 model_file = excluded.model_file, model_hash = excluded.model_hash, finished = excluded.finished,
                 state = excluded.state, evaluations = excluded.evaluations, series = excluded.series,
                 step = excluded.step, bindings = excluded.bindings, rebinds = excluded.rebinds,
                 pid = excluded.pid, heartbeat = excluded.heartbeat",
            params![
                meta.id,
                meta.task_file,
                meta.task_hash,
                meta.model_file,
                meta.model_hash,
                meta.created as i64,
                finished,
                meta.status,
                meta.evaluations as i64,
                meta.series as i64,
                meta.step as i64,
                bindings,
                meta.rebinds as i64,
                std::process::id() as i64,
                now()
            ],
        )
        .map_err(|e| self.sql(e))?;
        if !meta.checkpoint.is_empty() {
            tx.execute(
                "INSERT INTO checkpoints (run, data) VALUES (?1, ?2)
                 ON CONFLICT (run) DO UPDATE SET data = excluded.data",
                params![meta.id, meta.checkpoint],
            )
            .map_err(|e| self.sql(e))?;
        }
        // the state variables' names once per run; each point keeps its values in that order
        let names_text: String = tx
            .query_row("SELECT state_names FROM runs WHERE id = ?1", [&meta.id], |r| r.get(0))
            .map_err(|e| self.sql(e))?;
        let mut names: Vec<String> = serde_json::from_str(&names_text).unwrap_or_default();
        let before = names.len();
        for p in points {
            for k in p.state.keys() {
                if !names.contains(k) {
                    names.push(k.clone());
                }
            }
        }
        if names.len() != before {
            let text = serde_json::to_string(&names).unwrap_or_else(|_| "[]".into());
            tx.execute("UPDATE runs SET state_names = ?2 WHERE id = ?1", params![meta.id, text])
                .map_err(|e| self.sql(e))?;
        }
        if !meta.extremes.is_empty() {
            tx.execute(
                "INSERT INTO extremes (run, data) VALUES (?1, ?2) ON CONFLICT (run) DO UPDATE SET data = excluded.data",
                params![meta.id, meta.extremes],
            )
            .map_err(|e| self.sql(e))?;
        }
        {
            let mut st = tx
                .prepare_cached(
                    "INSERT OR REPLACE INTO points (run, seq, series, x, state, f, f1, f2, f3, failure)
                     VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10)",
                )
                .map_err(|e| self.sql(e))?;
            for p in points {
                let x = f64_blob(p.x.iter().copied());
                // absent (a failed point's) and non-finite values are both NaN-like here;
                // a failed point reads back with no state, as it was stored
                let state = f64_blob(names.iter().map(|n| p.state.get(n).copied().unwrap_or(f64::NAN)));
                let failure = p.failure.clone();
                st.execute(params![
                    meta.id,
                    p.seq as i64,
                    p.series as i64,
                    x,
                    state,
                    finite(p.f1 + p.f2 + p.f3),
                    finite(p.f1),
                    finite(p.f2),
                    finite(p.f3),
                    failure
                ])
                .map_err(|e| self.sql(e))?;
            }
        }
        tx.commit().map_err(|e| self.sql(e))?;
        Ok(())
    }

    /// Every stored point of a run, in sequence order.
    pub fn points(&self, id: &str) -> Result<Vec<PointRow>, ResultsError> {
        let (names, raw) = self.points_raw(id)?;
        Ok(raw
            .into_iter()
            .map(|r| PointRow {
                seq: r.seq,
                series: r.series,
                x: r.x,
                state: if r.failure.is_some() { BTreeMap::new() } else { names.iter().cloned().zip(r.state).collect() },
                f1: r.f1,
                f2: r.f2,
                f3: r.f3,
                failure: r.failure,
            })
            .collect())
    }

    /// Every stored point of a run as stored: the state variables' names once, each
    /// point's values in their order (NaN where a failed point has none). What `export`
    /// reads: no map per point.
    pub fn points_raw(&self, id: &str) -> Result<(Vec<String>, Vec<RawPoint>), ResultsError> {
        self.points_raw_from(id, 0)
    }

    /// [`Results::points_raw`] from sequence number `from` on (a live run's new points).
    pub fn points_raw_from(&self, id: &str, from: u64) -> Result<(Vec<String>, Vec<RawPoint>), ResultsError> {
        let c = self.c();
        let names: Vec<String> = match c
            .query_row("SELECT state_names FROM runs WHERE id = ?1", [id], |r| r.get::<_, String>(0))
            .optional()
            .map_err(|e| self.sql(e))?
        {
            Some(t) => serde_json::from_str(&t).map_err(|e| self.damaged(id, format!("state names: {e}")))?,
            None => return Ok((vec![], vec![])),
        };
        let mut st = c
            .prepare_cached(
                "SELECT seq, series, x, state, f1, f2, f3, failure FROM points WHERE run = ?1 AND seq >= ?2 ORDER BY seq",
            )
            .map_err(|e| self.sql(e))?;
        let mut rows = st.query(params![id, from as i64]).map_err(|e| self.sql(e))?;
        let mut out = Vec::new();
        while let Some(r) = rows.next().map_err(|e| self.sql(e))? {
            let get = |e: rusqlite::Error| self.sql(e);
            let seq: i64 = r.get(0).map_err(get)?;
            let bad = |what: &str, e: String| self.damaged(id, format!("point {seq}: {what}: {e}"));
            let x = f64s(r.get_ref(2).map_err(get)?.as_blob().map_err(|e| bad("design vector", e.to_string()))?)
                .map_err(|e| bad("design vector", e))?;
            let state = f64s(r.get_ref(3).map_err(get)?.as_blob().map_err(|e| bad("state", e.to_string()))?)
                .map_err(|e| bad("state", e))?;
            if state.len() > names.len() {
                return Err(bad("state", format!("{} values for {} names", state.len(), names.len())));
            }
            out.push(RawPoint {
                seq: seq as u64,
                series: r.get::<_, i64>(1).map_err(get)? as usize,
                x,
                state,
                f1: r.get::<_, Option<f64>>(4).map_err(get)?.unwrap_or(f64::NAN),
                f2: r.get::<_, Option<f64>>(5).map_err(get)?.unwrap_or(f64::NAN),
                f3: r.get::<_, Option<f64>>(6).map_err(get)?.unwrap_or(f64::NAN),
                failure: r.get(7).map_err(get)?,
            });
        }
        Ok((names, out))
    }

    /// Store a section of the criterion through one of run `id`'s designs; its number.
    pub fn put_section(&self, id: &str, data: &str) -> Result<i64, ResultsError> {
        let mut c = self.c();
        let tx = c.transaction_with_behavior(rusqlite::TransactionBehavior::Immediate).map_err(|e| self.sql(e))?;
        let k: i64 = tx
            .query_row("SELECT COALESCE(MAX(id), 0) + 1 FROM sections WHERE run = ?1", [id], |r| r.get(0))
            .map_err(|e| self.sql(e))?;
        tx.execute(
            "INSERT INTO sections (run, id, created, data) VALUES (?1, ?2, ?3, ?4)",
            params![id, k, now(), data],
        )
        .map_err(|e| self.sql(e))?;
        tx.commit().map_err(|e| self.sql(e))?;
        Ok(k)
    }

    /// The sections stored with run `id`, oldest first.
    pub fn sections(&self, id: &str) -> Result<Vec<SectionRow>, ResultsError> {
        let c = self.c();
        let mut st = c
            .prepare_cached("SELECT id, created, data FROM sections WHERE run = ?1 ORDER BY id")
            .map_err(|e| self.sql(e))?;
        let rows = st
            .query_map([id], |r| Ok(SectionRow { id: r.get(0)?, created: r.get(1)?, data: r.get(2)? }))
            .map_err(|e| self.sql(e))?;
        rows.collect::<Result<Vec<_>, _>>().map_err(|e| self.sql(e))
    }

    /// Remove a run, its points, checkpoint and extremes; false if there was none.
    pub fn remove_run(&self, id: &str) -> Result<bool, ResultsError> {
        let n = self.c().execute("DELETE FROM runs WHERE id = ?1", [id]).map_err(|e| self.sql(e))?;
        Ok(n > 0)
    }

    /// Size of each run (points, bytes) and of the whole file.
    pub fn info(&self) -> Result<(u64, Vec<RunSize>), ResultsError> {
        let c = self.c();
        let mut st = c
            .prepare(
                "SELECT r.id,
                    (SELECT COUNT(*) FROM points p WHERE p.run = r.id),
                    (SELECT COALESCE(SUM(LENGTH(p.x) + LENGTH(p.state) + 48 + COALESCE(LENGTH(p.failure), 0)), 0)
                        FROM points p WHERE p.run = r.id)
                    + COALESCE((SELECT LENGTH(c.data) FROM checkpoints c WHERE c.run = r.id), 0)
                    + COALESCE((SELECT LENGTH(e.data) FROM extremes e WHERE e.run = r.id), 0)
                 FROM runs r ORDER BY r.id",
            )
            .map_err(|e| self.sql(e))?;
        let rows = st
            .query_map([], |r| {
                Ok(RunSize { id: r.get(0)?, points: r.get::<_, i64>(1)? as u64, bytes: r.get::<_, i64>(2)? as u64 })
            })
            .map_err(|e| self.sql(e))?
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| self.sql(e))?;
        let file = std::fs::metadata(&self.path).map(|m| m.len()).unwrap_or(0)
            + std::fs::metadata(wal_path(&self.path)).map(|m| m.len()).unwrap_or(0);
        Ok((file, rows))
    }

    /// SQLite's `PRAGMA integrity_check`: `ok`, or one line per problem found.
    pub fn check(&self) -> Result<Vec<String>, ResultsError> {
        let c = self.c();
        let mut st = c.prepare("PRAGMA integrity_check").map_err(|e| self.sql(e))?;
        let rows = st.query_map([], |r| r.get::<_, String>(0)).map_err(|e| self.sql(e))?;
        rows.collect::<Result<Vec<_>, _>>().map_err(|e| self.sql(e))
    }

    /// Reclaim the space of deleted runs (and fold the write-ahead log into the file).
    pub fn vacuum(&self) -> Result<(), ResultsError> {
        self.c().execute_batch("PRAGMA wal_checkpoint(TRUNCATE); VACUUM;").map_err(|e| self.sql(e))
    }
}

fn wal_path(p: &Path) -> PathBuf {
    let mut s = p.as_os_str().to_owned();
    s.push("-wal");
    PathBuf::from(s)
}

/// Whether a process of this machine is alive (Linux: its `/proc` entry; elsewhere assumed alive).
fn process_alive(pid: i64) -> bool {
    if cfg!(target_os = "linux") {
        Path::new(&format!("/proc/{pid}")).exists()
            && std::fs::read_to_string(format!("/proc/{pid}/stat"))
                .map(|s| !s.contains(") Z ") && !s.contains(") X "))
                .unwrap_or(false)
    } else {
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn meta(id: &str, evaluations: usize) -> RunMeta {
        RunMeta {
            id: id.into(),
            task_file: "t.toml".into(),
            task_hash: "0".into(),
            model_hash: "0".into(),
            model_file: "m.toml".into(),
            created: 0,
            evaluations,
            series: 1,
            step: 1,
            status: "running".into(),
            checkpoint: "{}".into(),
            bindings: BTreeMap::new(),
            rebinds: 0,
            extremes: String::new(),
        }
    }

    fn row(seq: u64) -> PointRow {
        PointRow {
            seq,
            series: 1,
            x: vec![seq as f64],
            state: BTreeMap::from([("a.b".to_string(), 1.5)]),
            f1: 0.0,
            f2: 0.0,
            f3: 0.5,
            failure: None,
        }
    }

    fn fresh(name: &str) -> PathBuf {
        let p = std::env::temp_dir().join(format!("imita-results-{name}-{}.sqlite", std::process::id()));
        for suffix in ["", "-wal", "-shm"] {
            let mut s = p.as_os_str().to_owned();
            s.push(suffix);
            let _ = std::fs::remove_file(PathBuf::from(s));
        }
        p
    }

    #[test]
    fn series_commit_and_read_back_runs_apart() {
        let p = fresh("apart");
        let s = Results::open(&p).unwrap();
        s.commit_series(&meta("a", 2), &[row(0), row(1)]).unwrap();
        s.commit_series(&meta("ab", 1), &[row(0)]).unwrap();
        s.commit_series(&meta("a", 3), &[row(2)]).unwrap();
        assert_eq!(s.points("a").unwrap().iter().map(|p| p.seq).collect::<Vec<_>>(), vec![0, 1, 2]);
        assert_eq!(s.points("ab").unwrap().len(), 1);
        assert_eq!(s.run("a").unwrap().unwrap().evaluations, 3);
        assert_eq!(s.runs().unwrap().len(), 2);
        let h = s.put_text("hello").unwrap();
        assert_eq!(s.text(&h).unwrap().as_deref(), Some("hello"));
        assert!(s.remove_run("a").unwrap());
        assert!(s.points("a").unwrap().is_empty());
        assert_eq!(s.points("ab").unwrap().len(), 1);
        assert_eq!(s.check().unwrap(), vec!["ok".to_string()]);
    }

    #[test]
    fn non_finite_state_variables_are_stored_and_read_back_as_they_were() {
        let p = fresh("nan");
        let s = Results::open(&p).unwrap();
        let mut r = row(0);
        r.state.insert("c.d".into(), f64::INFINITY);
        r.state.insert("e.f".into(), f64::NAN);
        r.f3 = f64::NAN;
        s.commit_series(&meta("n", 1), &[r]).unwrap();
        let back = &s.points("n").unwrap()[0];
        assert_eq!(back.state["a.b"], 1.5);
        assert!(back.state["c.d"] == f64::INFINITY && back.state["e.f"].is_nan() && back.f3.is_nan());
        assert_eq!(back.failure, None);
    }

    #[test]
    fn a_newer_schema_is_refused_without_touching_the_file() {
        let p = fresh("newer");
        drop(Results::open(&p).unwrap());
        let c = Connection::open(&p).unwrap();
        c.execute("UPDATE meta SET value = '99' WHERE key = 'schema'", []).unwrap();
        drop(c);
        let e = Results::open(&p).err().unwrap().to_string();
        assert!(e.contains("schema 99") && e.contains("upgrade imita") && !e.contains("remov"), "{e}");
    }

    #[test]
    fn a_schema_1_file_is_upgraded_in_place_keeping_its_runs_and_gains_sections() {
        let p = fresh("schema1");
        let db = Results::open(&p).unwrap();
        db.commit_series(&meta("a", 2), &[row(0), row(1)]).unwrap();
        drop(db);
        // as schema 1 left it: no sections table
        let c = Connection::open(&p).unwrap();
        c.execute_batch("DROP TABLE sections; UPDATE meta SET value = '1' WHERE key = 'schema';").unwrap();
        drop(c);
        let db = Results::open(&p).unwrap();
        assert_eq!(db.points("a").unwrap().len(), 2);
        assert_eq!(db.put_section("a", "{}").unwrap(), 1);
        assert_eq!(db.put_section("a", "{\"k\": 2}").unwrap(), 2);
        let s = db.sections("a").unwrap();
        assert_eq!(s.iter().map(|r| (r.id, r.data.as_str())).collect::<Vec<_>>(), vec![(1, "{}"), (2, "{\"k\": 2}")]);
        let v: String = db.c().query_row("SELECT value FROM meta WHERE key = 'schema'", [], |r| r.get(0)).unwrap();
        assert_eq!(v, "2");
        // sections go with their run
        assert!(db.remove_run("a").unwrap());
        assert!(db.sections("a").unwrap().is_empty());
    }

    #[test]
    fn a_reader_in_another_connection_sees_committed_series_while_a_writer_holds_the_file() {
        let p = fresh("readers");
        let w = Results::open(&p).unwrap();
        w.commit_series(&meta("w", 1), &[row(0)]).unwrap();
        let r = Results::open(&p).unwrap();
        assert_eq!(r.points("w").unwrap().len(), 1);
        w.commit_series(&meta("w", 2), &[row(1)]).unwrap();
        assert_eq!(r.points("w").unwrap().len(), 2);
    }
}
