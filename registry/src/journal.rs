//! How a run chooses and records without opening the timing database.
//!
//! Opening `sled` costs 3-10 ms and reading and fitting a thousand records another
//! 3 ms: on a chain of 40 bodies that is more than the analysis itself, so an
//! automatic choice that opened the database for every run was slower than the
//! method it chose. Two small files inside the database directory take that cost
//! off the run:
//!
//! * the *fit cache* `selector.json`: the [`Selector`] fitted to every record of the
//!   database, with the machine it was fitted for. A run reads it (tens of
//!   microseconds) instead of opening the database;
//! * the *journal* `journal.jsonl`: the records of runs, one JSON line each
//!   ([`Stored`]), appended under an exclusive file lock. A run appends to it
//!   instead of writing the database.
//!
//! Whoever opens the database merges the journal into it first (a step of
//! [`Store::open`]); every write to the database removes the fit cache, and
//! [`refit`] writes a new one. A run uses the cache while fewer than
//! [`REFIT_AFTER`] records wait in the journal; then it opens the database, which
//! merges them, and refits. So runs teach the selector within [`REFIT_AFTER`]
//! records, and the commands that read the records (`selector stats`, `train`) see all
//! of them.
//!
//! Concurrency: the journal is appended with one `write` under `flock`; the merge
//! (which holds the database's own lock, so only one process merges) renames the
//! journal aside, takes its lock (waiting for a writer that opened it before the
//! rename), reads it, writes the records and removes it. A writer whose lock arrives
//! after the rename finds that its file is no longer the journal and opens the new one.
//! A line cut short by a killed writer is skipped with a warning when merged.

use std::fs::{File, OpenOptions};
use std::io::{Read, Write};
use std::os::unix::fs::MetadataExt;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::selector::Selector;
use crate::store::{Record, Store, StoreError, Stored, SCHEMA};

/// A run refits (opening the database) once this many records wait in the journal.
pub const REFIT_AFTER: usize = 32;

const JOURNAL: &str = "journal.jsonl";
const MERGING: &str = "journal.merging";
const CACHE: &str = "selector.json";

/// The journal of database directory `db`.
pub fn journal_path(db: &Path) -> PathBuf {
    db.join(JOURNAL)
}

fn cache_path(db: &Path) -> PathBuf {
    db.join(CACHE)
}

fn io(db: &Path) -> impl Fn(std::io::Error) -> StoreError + '_ {
    move |source| StoreError::Io { path: db.to_path_buf(), source }
}

/// Append `records` to the journal of database directory `db` (created if absent).
pub fn append(db: &Path, records: &[Record]) -> Result<(), StoreError> {
    if records.is_empty() {
        return Ok(());
    }
    let mut buf = Vec::new();
    for r in records {
        serde_json::to_writer(&mut buf, &Stored::V1(r.clone()))
            .map_err(|e| StoreError::Corrupt { path: db.to_path_buf(), detail: e.to_string() })?;
        buf.push(b'\n');
    }
    std::fs::create_dir_all(db).map_err(io(db))?;
    let path = journal_path(db);
    loop {
        let mut f = OpenOptions::new().create(true).append(true).open(&path).map_err(io(db))?;
        f.lock().map_err(io(db))?;
        // a merge may have renamed this file aside while we waited for its lock
        let ours = f.metadata().map_err(io(db))?.ino();
        match std::fs::metadata(&path) {
            Ok(m) if m.ino() == ours => {
                f.write_all(&buf).map_err(io(db))?;
                return Ok(());
            }
            Ok(_) => continue,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => continue,
            Err(e) => return Err(io(db)(e)),
        }
    }
}

/// How many records wait in the journal of `db` (0 when there is none).
pub fn pending(db: &Path) -> usize {
    std::fs::read(journal_path(db)).map(|bytes| bytes.iter().filter(|&&b| b == b'\n').count()).unwrap_or(0)
}

/// The journal's records taken out for merging: the records, and how many lines were unreadable.
pub(crate) fn take(db: &Path) -> Result<(Vec<Record>, usize, Option<PathBuf>), StoreError> {
    let merging = db.join(MERGING);
    // a merge cut short earlier left its file: merge it first (it was never removed, so
    // its records were not all written)
    if !merging.exists() {
        match std::fs::rename(journal_path(db), &merging) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok((vec![], 0, None)),
            Err(e) => return Err(io(db)(e)),
        }
    }
    let mut f = File::open(&merging).map_err(io(db))?;
    f.lock().map_err(io(db))?;
    let mut bytes = Vec::new();
    f.read_to_end(&mut bytes).map_err(io(db))?;
    let text = String::from_utf8_lossy(&bytes);
    let (mut records, mut bad) = (Vec::new(), 0);
    for line in text.lines().filter(|l| !l.trim().is_empty()) {
        match serde_json::from_str::<Stored>(line) {
            Ok(Stored::V1(r)) => records.push(r),
            Err(_) => bad += 1,
        }
    }
    Ok((records, bad, Some(merging)))
}

/// The cached fit as written by [`refit`].
#[derive(Serialize, Deserialize)]
struct Cache {
    schema: u32,
    machine: String,
    selector: Selector,
}

/// The selector cached in `db` for `machine`, if one of this schema and machine is there,
/// and whether it is current: fewer than [`REFIT_AFTER`] records wait in the journal (a
/// stale one is still better than the priors when the database is busy).
pub fn cached(db: &Path, machine: &str) -> Option<(Selector, bool)> {
    let text = std::fs::read(cache_path(db)).ok()?;
    let c: Cache = serde_json::from_slice(&text).ok()?;
    (c.schema == SCHEMA && c.machine == machine).then(|| (c.selector, pending(db) < REFIT_AFTER))
}

/// Fit the selector to every record of `store` (whose journal [`Store::open`] merged) for
/// `machine`, and cache it for the runs that follow. A cache that cannot be written is no
/// error: the next run refits.
pub fn refit(store: &Store, machine: &str) -> Result<Selector, StoreError> {
    let records = store.records()?;
    let selector = Selector::fit(&records, machine);
    let cache = Cache { schema: SCHEMA, machine: machine.into(), selector };
    if let Ok(bytes) = serde_json::to_vec(&cache) {
        let tmp = store.path().join(format!("{CACHE}.{}", std::process::id()));
        if std::fs::write(&tmp, bytes).is_ok() && std::fs::rename(&tmp, cache_path(store.path())).is_err() {
            let _ = std::fs::remove_file(&tmp);
        }
    }
    Ok(cache.selector)
}

/// Remove the fit cache of `db` (the database changed).
pub(crate) fn invalidate(db: &Path) {
    let _ = std::fs::remove_file(cache_path(db));
}

#[cfg(test)]
mod tests {
    use super::*;
    use imita_core::Features;

    fn temp(name: &str) -> PathBuf {
        crate::store::tests::temp_in("journal", name)
    }

    fn rec(n: usize, secs: f64) -> Record {
        Record::now("random", "m", Features { n, n_h: 1, n_p: 2, n_nonlinear: 0 }, secs, 1.0, "run")
    }

    fn open(p: &Path) -> Store {
        crate::store::tests::ready(p)
    }

    #[test]
    fn journal_records_reach_the_database_when_it_is_next_opened() {
        let p = temp("merge");
        drop(open(&p));
        let rs: Vec<Record> = (1..6).map(|n| rec(n, 1e-3 * n as f64)).collect();
        append(&p, &rs[..2]).unwrap();
        append(&p, &rs[2..]).unwrap();
        assert_eq!(pending(&p), 5);
        let s = open(&p);
        assert_eq!(s.records().unwrap(), rs);
        assert_eq!(pending(&p), 0);
        assert!(!p.join(MERGING).exists());
        drop(s);
        // merged once: reopening adds nothing
        assert_eq!(open(&p).records().unwrap().len(), 5);
    }

    #[test]
    fn the_cache_holds_until_the_journal_fills_or_the_database_changes() {
        let p = temp("cache");
        let machine = crate::store::machine_fingerprint();
        let s = open(&p);
        s.record(&(1..20).map(|n| rec(n, 1e-6 * (n * n) as f64)).collect::<Vec<_>>()).unwrap();
        let fitted = refit(&s, &machine).unwrap();
        assert_eq!(fitted.fitted(), 1);
        drop(s);
        let (c, current) = cached(&p, &machine).expect("cached");
        assert!(current);
        assert_eq!(serde_json::to_string(&c).unwrap(), serde_json::to_string(&fitted).unwrap());
        assert!(cached(&p, "another machine").is_none());
        append(&p, &vec![rec(3, 1e-5); REFIT_AFTER - 1]).unwrap();
        assert!(cached(&p, &machine).unwrap().1);
        append(&p, &[rec(3, 1e-5)]).unwrap();
        assert!(!cached(&p, &machine).unwrap().1, "a full journal asks for a refit");
        // opening merges (a write): the cache is gone until the next refit
        let s = open(&p);
        assert!(cached(&p, &machine).is_none());
        assert_eq!(s.records().unwrap().len(), 19 + REFIT_AFTER);
        refit(&s, &machine).unwrap();
        assert!(cached(&p, &machine).is_some());
    }

    #[test]
    fn a_torn_journal_line_is_counted_not_fatal() {
        let p = temp("torn");
        drop(open(&p));
        append(&p, &[rec(4, 1e-3)]).unwrap();
        OpenOptions::new().append(true).open(journal_path(&p)).unwrap().write_all(b"{\"schema\":\"1\",\"kin").unwrap();
        let s = open(&p);
        assert_eq!(s.records().unwrap().len(), 1);
        assert_eq!(s.skipped_journal_lines(), 1);
    }

    #[test]
    fn concurrent_appends_and_a_merge_lose_nothing() {
        let p = temp("race");
        drop(open(&p));
        let writers: Vec<_> = (0..4)
            .map(|w| {
                let p = p.clone();
                std::thread::spawn(move || {
                    for i in 0..50 {
                        append(&p, &[rec(1 + w * 100 + i, 1e-3)]).unwrap();
                    }
                })
            })
            .collect();
        // merge while they write
        let mut merges = 0;
        while writers.iter().any(|w| !w.is_finished()) {
            drop(open(&p));
            merges += 1;
        }
        for w in writers {
            w.join().unwrap();
        }
        assert!(merges > 0);
        assert_eq!(open(&p).records().unwrap().len(), 200);
    }
}
