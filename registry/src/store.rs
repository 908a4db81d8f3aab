//! The timing database: every measured run of a method, kept in `sled` so the
//! selector learns this machine's costs (from `imita train` and from every
//! run with `--method auto`).
//!
//! A [`Record`] is stored as JSON under a big-endian id, wrapped in the
//! versioned [`Stored`] enum; the tree `meta` holds the schema number. The
//! default place is `$IMITA_HOME`, else `$XDG_DATA_HOME/imita`, else
//! `~/.local/share/imita`, in the directory `timings.sled`.
//!
//! Reliability: a database held by another process opens as
//! [`Opened::Busy`] (the caller runs without recording); a corrupted one or
//! one of a newer schema is a [`StoreError`] naming the path and how to reset it,
//! and [`Store::set_aside`] moves a corrupted one out of the way (the engine does,
//! and starts a new one: a process killed while it created the database must not
//! stop the next command).

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};

use imita_core::Features;
use serde::{Deserialize, Serialize};

/// The schema this build writes and reads.
pub const SCHEMA: u32 = 1;

/// One measured run of one method.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Record {
    /// The method kind (`random`, `transient`, `eigen`) or linear algebra
    /// operation (`linalg.solve`, `linalg.solve-spd`, `linalg.eigen`, `linalg.eigen-symmetric`).
    pub kind: String,
    /// The method's registered name.
    pub method: String,
    /// The problem's features.
    pub features: Features,
    /// Wall time of one run (s; the median of the repeats).
    pub seconds: f64,
    /// Units of work the time covers (output samples of a transient run; 1 otherwise).
    pub work: f64,
    /// The machine fingerprint ([`machine_fingerprint`]).
    pub machine: String,
    /// The engine version that measured it.
    pub engine: String,
    /// Seconds since the Unix epoch.
    pub timestamp: u64,
    /// `train`, `run` or `evaluate`.
    pub source: String,
}

impl Record {
    /// A record measured now on this machine.
    pub fn now(kind: &str, method: &str, features: Features, seconds: f64, work: f64, source: &str) -> Record {
        Record {
            kind: kind.into(),
            method: method.into(),
            features,
            seconds,
            work,
            machine: machine_fingerprint(),
            engine: imita_core::VERSION.into(),
            timestamp: std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map(|d| d.as_secs())
                .unwrap_or(0),
            source: source.into(),
        }
    }
}

/// The stored form of a record: versioned, so a later schema can read this one.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(tag = "schema")]
pub enum Stored {
    /// Schema 1.
    #[serde(rename = "1")]
    V1(Record),
}

/// Errors of the timing database.
#[non_exhaustive]
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    /// Unreadable data.
    #[error(
        "timing database {path} is corrupted ({detail}); reset it by removing that directory \
         (records are rebuilt by `imita train` and by runs) or pass --db to use another"
    )]
    Corrupt {
        /// The database directory.
        path: PathBuf,
        /// What was wrong.
        detail: String,
    },
    /// Written by a newer imita.
    #[error(
        "timing database {path} has schema {found}, this imita reads schema {supported}; upgrade imita, \
         or reset it by removing that directory, or pass --db to use another"
    )]
    Newer {
        /// The database directory.
        path: PathBuf,
        /// Its schema.
        found: u32,
        /// Ours.
        supported: u32,
    },
    /// The file system refused.
    #[error("timing database {path}: {source}{}", io_hint(source))]
    Io {
        /// The database directory.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// No place for the database: no `--db`, `IMITA_HOME`, `XDG_DATA_HOME` or `HOME`.
    #[error("no place for the timing database: set IMITA_HOME or pass --db PATH")]
    NoHome,
}

fn io_hint(e: &std::io::Error) -> &'static str {
    match e.raw_os_error() {
        Some(28) => " (the disk is full: free some space and run the command again; nothing stored is lost)",
        Some(30) | Some(13) => " (not writable: check the permissions, or pass --db to use another place)",
        _ => "",
    }
}

/// An opened database, or the note that another process holds it.
pub enum Opened {
    /// Ready to read and record.
    Ready(Store),
    /// Another process holds the lock: run without recording.
    Busy {
        /// The database directory.
        path: PathBuf,
    },
}

/// The timing database.
pub struct Store {
    pub(crate) db: sled::Db,
    records: sled::Tree,
    path: PathBuf,
    /// Journal lines that could not be read when this opening merged the journal.
    skipped: usize,
}

/// The default database directory.
pub fn default_path() -> Result<PathBuf, StoreError> {
    let var = |k: &str| std::env::var_os(k).filter(|v| !v.is_empty()).map(PathBuf::from);
    let base = var("IMITA_HOME")
        .or_else(|| var("XDG_DATA_HOME").map(|p| p.join("imita")))
        .or_else(|| var("HOME").map(|p| p.join(".local/share/imita")))
        .ok_or(StoreError::NoHome)?;
    Ok(base.join("timings.sled"))
}

/// A fingerprint of this machine: records from another are not used for choices.
pub fn machine_fingerprint() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|m| m.trim().to_string())
        })
        .unwrap_or_else(|| "unknown cpu".into());
    let threads = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1);
    format!("{}-{} {cpu} x{threads}", std::env::consts::ARCH, std::env::consts::OS)
}

/// How long [`Store::open`] retries a database whose file lock is held before it says
/// [`Opened::Busy`].
pub const LOCK_WAIT: std::time::Duration = std::time::Duration::from_millis(1000);

impl Store {
    /// Open (creating if absent) the database at `path`; a lock held by another handle is
    /// retried for [`LOCK_WAIT`], then the answer is [`Opened::Busy`].
    pub fn open(path: &Path) -> Result<Opened, StoreError> {
        let io = |source| StoreError::Io { path: path.to_path_buf(), source };
        let corrupt = |detail: String| StoreError::Corrupt { path: path.to_path_buf(), detail };
        if path.exists() && !path.is_dir() {
            return Err(corrupt("not a directory".into()));
        }
        let had_data = std::fs::metadata(path.join("db")).map(|m| m.len() > 0).unwrap_or(false);
        std::fs::create_dir_all(path).map_err(io)?;
        // a handle dropped a moment ago (in this process or one that just ended) may hold
        // the file lock a little longer: retried for up to LOCK_WAIT before "busy"
        let attempt = || catch_unwind(AssertUnwindSafe(|| sled::Config::new().path(path).open()));
        let mut opened = attempt();
        let since = std::time::Instant::now();
        while matches!(&opened, Ok(Err(sled::Error::Io(e))) if is_lock_error(e)) && since.elapsed() < LOCK_WAIT {
            std::thread::sleep(std::time::Duration::from_millis(20));
            opened = attempt();
        }
        let db = match opened {
            Err(_) => return Err(corrupt("the storage engine failed while opening it".into())),
            Ok(Err(sled::Error::Io(e))) if is_lock_error(&e) => return Ok(Opened::Busy { path: path.to_path_buf() }),
            Ok(Err(sled::Error::Io(e))) => return Err(io(e)),
            Ok(Err(e)) => return Err(corrupt(e.to_string())),
            Ok(Ok(db)) => db,
        };
        let sled_err = |e: sled::Error| corrupt(e.to_string());
        let meta = db.open_tree("meta").map_err(sled_err)?;
        match meta.get("schema").map_err(sled_err)? {
            Some(v) => {
                let found = <[u8; 4]>::try_from(v.as_ref())
                    .map(u32::from_be_bytes)
                    .map_err(|_| corrupt("unreadable schema marker".into()))?;
                if found > SCHEMA {
                    return Err(StoreError::Newer { path: path.to_path_buf(), found, supported: SCHEMA });
                }
            }
            None if had_data => return Err(corrupt("its schema marker is missing".into())),
            None => {
                meta.insert("schema", &SCHEMA.to_be_bytes()).map_err(sled_err)?;
                db.flush().map_err(sled_err)?;
            }
        }
        let records = db.open_tree("timings").map_err(sled_err)?;
        let mut store = Store { db, records, path: path.to_path_buf(), skipped: 0 };
        store.merge_journal()?;
        Ok(Opened::Ready(store))
    }

    /// Write the records runs appended to the journal (see [`crate::journal`]) into the
    /// database, and remove them from the journal.
    fn merge_journal(&mut self) -> Result<(), StoreError> {
        let (records, bad, file) = crate::journal::take(&self.path)?;
        if !records.is_empty() {
            self.record(&records)?;
        }
        if let Some(f) = file {
            std::fs::remove_file(&f).map_err(|source| StoreError::Io { path: self.path.clone(), source })?;
        }
        self.skipped = bad;
        Ok(())
    }

    /// How many journal lines the merge at opening could not read (a writer killed mid-line).
    pub fn skipped_journal_lines(&self) -> usize {
        self.skipped
    }

    /// Move a damaged database directory aside, to `<path>.damaged-<seconds since the epoch>`,
    /// so that a new one can be made in its place; the new name. Timing records are
    /// rebuilt by `imita train` and by every automatic run; the damaged ones are kept for
    /// inspection, not deleted.
    pub fn set_aside(path: &Path) -> Result<PathBuf, StoreError> {
        let secs = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_secs()).unwrap_or(0);
        let mut k = 0;
        let to = loop {
            let mut name = path.as_os_str().to_owned();
            name.push(if k == 0 { format!(".damaged-{secs}") } else { format!(".damaged-{secs}-{k}") });
            let to = PathBuf::from(name);
            if !to.exists() {
                break to;
            }
            k += 1;
        };
        std::fs::rename(path, &to).map_err(|source| StoreError::Io { path: path.to_path_buf(), source })?;
        Ok(to)
    }

    /// The database directory.
    pub fn path(&self) -> &Path {
        &self.path
    }

    pub(crate) fn corrupt(&self, detail: String) -> StoreError {
        StoreError::Corrupt { path: self.path.clone(), detail }
    }

    /// Store records (and flush them to disk).
    pub fn record(&self, records: &[Record]) -> Result<(), StoreError> {
        self.record_unflushed(records)?;
        self.db.flush().map_err(|e| self.corrupt(e.to_string()))?;
        Ok(())
    }

    /// Store records without flushing: the next flush (a run's series commit) persists them.
    pub fn record_unflushed(&self, records: &[Record]) -> Result<(), StoreError> {
        crate::journal::invalidate(&self.path);
        for r in records {
            let id = self.db.generate_id().map_err(|e| self.corrupt(e.to_string()))?;
            let bytes = serde_json::to_vec(&Stored::V1(r.clone())).map_err(|e| self.corrupt(e.to_string()))?;
            self.records.insert(id.to_be_bytes(), bytes).map_err(|e| self.corrupt(e.to_string()))?;
        }
        Ok(())
    }

    /// Every record, oldest first.
    pub fn records(&self) -> Result<Vec<Record>, StoreError> {
        let mut out = Vec::new();
        for item in self.records.iter() {
            let (k, v) = item.map_err(|e| self.corrupt(e.to_string()))?;
            let stored: Stored =
                serde_json::from_slice(&v).map_err(|e| self.corrupt(format!("record {}: {e}", hex(&k))))?;
            match stored {
                Stored::V1(r) => out.push(r),
            }
        }
        Ok(out)
    }

    /// Remove every record (the schema marker stays).
    pub fn clear(&self) -> Result<(), StoreError> {
        crate::journal::invalidate(&self.path);
        let _ = std::fs::remove_file(crate::journal::journal_path(&self.path));
        self.records.clear().map_err(|e| self.corrupt(e.to_string()))?;
        self.db.flush().map_err(|e| self.corrupt(e.to_string()))?;
        Ok(())
    }
}

fn hex(b: &[u8]) -> String {
    b.iter().map(|x| format!("{x:02x}")).collect()
}

fn is_lock_error(e: &std::io::Error) -> bool {
    e.kind() == std::io::ErrorKind::WouldBlock || e.to_string().contains("could not acquire lock")
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A fresh directory for the test `name` of the module `module`.
    pub(crate) fn temp_in(module: &str, name: &str) -> PathBuf {
        let p = std::env::temp_dir().join(format!("imita-{module}-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&p);
        p
    }

    fn temp(name: &str) -> PathBuf {
        temp_in("store", name)
    }

    /// The database at `p`, opened (a busy one fails the test).
    pub(crate) fn ready(p: &Path) -> Store {
        match Store::open(p).unwrap() {
            Opened::Ready(s) => s,
            Opened::Busy { .. } => panic!("busy"),
        }
    }

    #[test]
    fn records_survive_reopening() {
        let p = temp("reopen");
        let r =
            Record::now("random", "lyapunov", Features { n: 3, n_h: 1, n_p: 2, n_nonlinear: 0 }, 1e-4, 1.0, "train");
        {
            let s = ready(&p);
            s.record(&[r.clone(), r.clone()]).unwrap();
        }
        let s = ready(&p);
        assert_eq!(s.records().unwrap(), vec![r.clone(), r]);
        s.clear().unwrap();
        assert!(s.records().unwrap().is_empty());
    }

    #[test]
    fn a_newer_schema_is_refused_with_the_path() {
        let p = temp("newer");
        {
            let s = ready(&p);
            s.db.open_tree("meta").unwrap().insert("schema", &(SCHEMA + 1).to_be_bytes()).unwrap();
            s.db.flush().unwrap();
        }
        let err = Store::open(&p).err().expect("refused").to_string();
        assert!(err.contains(&p.display().to_string()) && err.contains("schema 2"), "{err}");
    }

    #[test]
    fn a_garbage_database_is_a_corruption_error_not_a_panic() {
        let p = temp("garbage");
        std::fs::create_dir_all(&p).unwrap();
        std::fs::write(p.join("conf"), b"not a sled configuration at all").unwrap();
        std::fs::write(p.join("db"), vec![0x5au8; 4096]).unwrap();
        let err = Store::open(&p).err().expect("refused").to_string();
        assert!(err.contains("corrupted") && err.contains("removing that directory"), "{err}");
    }

    #[test]
    fn an_undecodable_record_is_a_corruption_error() {
        let p = temp("badrecord");
        let s = ready(&p);
        s.records.insert(7u64.to_be_bytes(), b"{\"schema\":\"1\",\"kind\":3}".to_vec()).unwrap();
        let err = s.records().unwrap_err().to_string();
        assert!(err.contains("record 0000000000000007"), "{err}");
    }
}
