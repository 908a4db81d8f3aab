//! The results database (SQLite, issue 20) driven as users drive it: runs killed
//! at any moment resume to the run that was never interrupted, readers in other
//! processes while a run writes, two writers, signals, a full disk, deleting,
//! checking and sizing, and runs copied from an earlier version's database.

use crate::common;

use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use common::{command, fresh_dir, stderr, stdout, with_db};
use serde_json::Value;

/// The optimize tests' task (its budget set per test).
const TASK: &str = common::ABSORBER_TASK;

fn task(budget: usize) -> String {
    common::task_dir(
        "results",
        common::TWO_MASS_MODEL,
        &TASK.replace("max_evals = 400", &format!("max_evals = {budget}")),
    )
}

fn json(o: &std::process::Output) -> Value {
    assert!(o.status.success(), "imita failed: {}\n{}", stderr(o), stdout(o));
    serde_json::from_str(&stdout(o)).unwrap_or_else(|e| panic!("not JSON ({e}): {}", stdout(o)))
}

fn spawn(db: &std::path::Path, args: &[&str]) -> Child {
    command().arg("--db").arg(db).args(args).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().expect("spawn")
}

fn export(db: &std::path::Path, run: &str) -> String {
    let o = with_db(db, &["export", run, "--csv", "-"]);
    assert!(o.status.success(), "export {run}: {}", stderr(&o));
    stdout(&o)
}

fn runs(db: &std::path::Path) -> Value {
    json(&with_db(db, &["runs", "--json"]))
}

fn state_of(db: &std::path::Path, run: &str) -> Option<String> {
    runs(db)["runs"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["run"] == run)
        .map(|r| r["status"].as_str().unwrap().to_string())
}

#[test]
fn a_run_killed_at_any_of_twenty_moments_resumes_to_the_uninterrupted_run() {
    let db = fresh_dir("db").join("timings.sled");
    // evaluations of about 20 ms, so that the kills land across several seconds and checkpoints
    let file = common::task_dir(
        "killed",
        common::TWO_MASS_MODEL,
        &TASK
            .replace("t_end = 3.0", "t_end = 40.0")
            .replace("skip = 2.0", "skip = 39.0")
            .replace("max_evals = 400", "max_evals = 500"),
    );
    let t0 = Instant::now();
    json(&with_db(&db, &["optimize", &file, "--run", "whole", "--json"]));
    let whole_time = t0.elapsed().as_secs_f64();
    let whole = export(&db, "whole");
    assert_eq!(whole.lines().count(), 502);
    // seeded moments: five in the first 100 ms, the rest over the run's own length
    let mut s = 12345u64;
    let mut moments: Vec<f64> = (0..20)
        .map(|i| {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            let u = (s >> 11) as f64 / (1u64 << 53) as f64;
            if i < 5 {
                0.1 * u
            } else {
                u * whole_time
            }
        })
        .collect();
    moments.sort_by(f64::total_cmp);
    for (i, t) in moments.iter().enumerate() {
        let name = format!("k{i}");
        let mut child = spawn(&db, &["optimize", &file, "--run", &name, "--json"]);
        std::thread::sleep(Duration::from_secs_f64(*t));
        let _ = child.kill();
        let _ = child.wait();
        let st = state_of(&db, &name);
        eprintln!("killed {name} at {t:.3} s of {whole_time:.3} s: {st:?}");
        // killed before it was created: start it again, as a user would
        let o = match st.as_deref() {
            None => with_db(&db, &["optimize", &file, "--run", &name, "--json"]),
            Some("finished" | "budget") => with_db(&db, &["show", &name, "--json"]),
            Some(state) => {
                assert_eq!(state, "interrupted", "run {name} killed at {t:.3} s shows as {state}");
                with_db(&db, &["resume", &name, "--json"])
            }
        };
        assert!(o.status.success(), "run {name} killed at {t:.3} s does not continue: {}", stderr(&o));
        let got = export(&db, &name);
        let first = whole.lines().zip(got.lines()).position(|(a, b)| a != b);
        assert_eq!(first, None, "run {name} killed at {t:.3} s: export differs at line {first:?}");
        assert_eq!(got.lines().count(), whole.lines().count(), "run {name} killed at {t:.3} s");
    }
    let check = with_db(&db, &["db", "check"]);
    assert!(check.status.success() && stdout(&check).contains(": ok"), "{}", stdout(&check));
}

#[test]
fn runs_show_and_export_read_while_an_optimization_writes_and_sigint_leaves_it_resumable() {
    let db = fresh_dir("db").join("timings.sled");
    let file = task(1_000_000);
    let child = spawn(&db, &["optimize", &file, "--run", "live", "--json"]);
    // wait for its first series
    let t0 = Instant::now();
    loop {
        std::thread::sleep(Duration::from_millis(200));
        let r = runs(&db);
        if r["runs"].as_array().unwrap().iter().any(|r| r["run"] == "live" && r["evaluations"].as_u64().unwrap() > 0) {
            break;
        }
        assert!(t0.elapsed() < Duration::from_secs(30), "no series stored in 30 s");
    }
    assert_eq!(state_of(&db, "live").as_deref(), Some("running"));
    let shown = with_db(&db, &["show", "live", "--json"]);
    assert!(shown.status.success(), "show while writing: {}", stderr(&shown));
    let csv = export(&db, "live");
    assert!(csv.lines().count() > 2, "the intervals line, the header and points: {csv}");
    let info = with_db(&db, &["db", "info"]);
    assert!(info.status.success() && stdout(&info).contains("live"), "{}", stdout(&info));
    // SIGINT: the series in progress is committed, the run is interrupted, the hint printed
    let pid = child.id().to_string();
    assert!(Command::new("kill").args(["-INT", &pid]).status().unwrap().success());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "exit after SIGINT: {:?} {err}", out.status);
    assert!(err.contains("resume with: imita resume live"), "{err}");
    assert_eq!(state_of(&db, "live").as_deref(), Some("interrupted"));
    let before = export(&db, "live").lines().count() - 2;
    let r = json(&with_db(&db, &["resume", "live", "--max-evals", "20", "--json"]));
    assert_eq!(r["evaluations"].as_u64().unwrap() as usize, before + 20);
}

#[test]
fn two_optimizations_on_one_database_both_complete_without_corruption() {
    let db = fresh_dir("db").join("timings.sled");
    let file = task(60);
    let a = spawn(&db, &["optimize", &file, "--run", "a", "--json"]);
    let b = spawn(&db, &["optimize", &file, "--run", "b", "--json"]);
    for c in [a, b] {
        let out = c.wait_with_output().unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    }
    assert_eq!(export(&db, "a"), export(&db, "b"), "the same task and seed give the same points");
    assert_eq!(export(&db, "a").lines().count(), 62);
    let check = with_db(&db, &["db", "check"]);
    assert!(check.status.success(), "{}", stdout(&check));
}

#[test]
fn runs_are_deleted_one_at_a_time_and_the_space_is_reclaimed() {
    let db = fresh_dir("db").join("timings.sled");
    let file = task(40);
    for r in ["one", "two"] {
        json(&with_db(&db, &["optimize", &file, "--run", r, "--json"]));
    }
    let listed = runs(&db);
    let one = listed["runs"].as_array().unwrap().iter().find(|r| r["run"] == "one").unwrap().clone();
    assert!(one["best_f"].is_number() && one["feasible"].is_boolean() && one["created"].is_u64(), "{one}");
    let o = with_db(&db, &["runs", "--delete", "one"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(state_of(&db, "one"), None);
    assert_eq!(export(&db, "two").lines().count(), 42, "the other run is untouched");
    let o = with_db(&db, &["runs", "--delete", "nope"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("no run `nope`") && stderr(&o).contains("two"), "{}", stderr(&o));
    let o = with_db(&db, &["db", "vacuum"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let info = json(&with_db(&db, &["db", "info", "--json"]));
    assert_eq!(info["runs"].as_array().unwrap().len(), 1);
    assert_eq!(info["runs"][0]["points"], 40);
}

#[test]
fn bounds_whose_width_overflows_are_refused_at_validation() {
    let db = fresh_dir("db").join("timings.sled");
    let file = common::task_dir(
        "wide",
        common::TWO_MASS_MODEL,
        &TASK.replace("bounds = [1.0e3, 2.0e4]", "bounds = [-1e308, 1e308]"),
    );
    let o = with_db(&db, &["optimize", &file, "--run", "w"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("overflows"), "{}", stderr(&o));
}

#[test]
fn a_full_disk_fails_clearly_within_seconds_and_the_run_resumes_once_space_is_freed() {
    let dir = fresh_dir("tmpfs");
    let mounted = Command::new("mount")
        .args(["-t", "tmpfs", "-o", "size=16m", "tmpfs"])
        .arg(&dir)
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if !mounted {
        eprintln!("a_full_disk_fails_clearly_within_seconds...: SKIPPED (cannot mount a tmpfs here: needs root)");
        return;
    }
    struct Unmount(std::path::PathBuf);
    impl Drop for Unmount {
        fn drop(&mut self) {
            let _ = Command::new("umount").arg("-l").arg(&self.0).status();
        }
    }
    let _guard = Unmount(dir.clone());
    let db = dir.join("timings.sled");
    let file = task(300);
    json(&with_db(&db, &["optimize", &file, "--run", "full", "--max-evals", "60", "--json"]));
    // fill the disk to the last byte
    let filler = dir.join("filler");
    {
        use std::io::Write;
        let mut f = std::fs::File::create(&filler).unwrap();
        let chunk = vec![0u8; 64 * 1024];
        while f.write_all(&chunk).is_ok() {}
        let small = [0u8; 512];
        while f.write_all(&small).is_ok() {}
        let _ = f.flush();
    }
    let t0 = Instant::now();
    let mut child = spawn(&db, &["resume", "full", "--json"]);
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break Some(s);
        }
        if t0.elapsed() > Duration::from_secs(20) {
            let _ = child.kill();
            break None;
        }
        std::thread::sleep(Duration::from_millis(100));
    };
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    let status = status.unwrap_or_else(|| panic!("resume on a full disk hangs (20 s): {err}"));
    assert!(!status.success(), "the run did not notice the full disk: {err}");
    assert!(t0.elapsed() < Duration::from_secs(10), "took {:?}", t0.elapsed());
    assert!(err.contains("full") && !err.contains("remov"), "{err}");
    // space freed: it resumes, and ends as the run that never met a full disk
    std::fs::remove_file(&filler).unwrap();
    let o = with_db(&db, &["resume", "full", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    // the same run, budget ended at 60 and resumed, on a disk with room
    json(&with_db(&db, &["optimize", &file, "--run", "whole", "--max-evals", "60", "--json"]));
    json(&with_db(&db, &["resume", "whole", "--json"]));
    let (full, whole) = (export(&db, "full"), export(&db, "whole"));
    let first = full.lines().zip(whole.lines()).position(|(a, b)| a != b);
    assert_eq!(first, None, "first difference: {:?}", first.map(|i| (full.lines().nth(i), whole.lines().nth(i))));
    assert_eq!(full.lines().count(), whole.lines().count());
}

#[test]
fn runs_kept_by_an_earlier_version_in_the_timing_database_are_copied_once() {
    use imita::registry::store::{Opened, Store};
    use imita::registry::{PointRow, RunMeta};
    let db = fresh_dir("db").join("timings.sled");
    let file = task(30);
    let task_text = std::fs::read_to_string(&file).unwrap();
    {
        let Opened::Ready(s) = Store::open(&db).unwrap() else { panic!("busy") };
        let th = s.put_text(&task_text).unwrap();
        let mh = s.put_text(common::TWO_MASS_MODEL).unwrap();
        let meta = RunMeta {
            id: "old".into(),
            task_file: file.clone(),
            task_hash: th,
            model_hash: mh,
            model_file: std::path::Path::new(&file).with_file_name("model.toml").to_string_lossy().into_owned(),
            created: 1_700_000_000,
            evaluations: 2,
            series: 1,
            step: 3,
            status: "running".into(),
            checkpoint: String::new(),
            bindings: Default::default(),
            rebinds: 0,
            extremes: String::new(),
        };
        let row = |seq: u64| PointRow {
            seq,
            series: 1,
            x: vec![5e3 + seq as f64, 1.0],
            state: [("run.x1.swing".to_string(), 1e-3)].into(),
            f1: 0.0,
            f2: 0.0,
            f3: 0.1,
            failure: None,
        };
        s.commit_series(&meta, &[row(0), row(1)]).unwrap();
    }
    let r = runs(&db);
    let old = r["runs"].as_array().unwrap().iter().find(|r| r["run"] == "old").expect("the old run is copied");
    assert_eq!(old["evaluations"], 2);
    assert_eq!(old["status"], "interrupted", "its writer is gone");
    assert_eq!(export(&db, "old").lines().count(), 4);
    // once: deleting it in the new database does not bring it back
    assert!(with_db(&db, &["runs", "--delete", "old"]).status.success());
    assert!(runs(&db)["runs"].as_array().unwrap().is_empty());
}

#[test]
fn a_damaged_page_is_reported_by_db_check_without_advice_to_delete() {
    let db = fresh_dir("db").join("timings.sled");
    let file = task(200);
    json(&with_db(&db, &["optimize", &file, "--run", "d", "--json"]));
    // fold the write-ahead log into the file, then damage a page in its middle
    assert!(with_db(&db, &["db", "vacuum"]).status.success());
    let path = imita::registry::results::results_path(&db);
    let mut bytes = std::fs::read(&path).unwrap();
    let page = 4096;
    let mid = (bytes.len() / page / 2) * page;
    for b in &mut bytes[mid + 100..mid + page] {
        *b = 0xA5;
    }
    std::fs::write(&path, &bytes).unwrap();
    let o = with_db(&db, &["db", "check"]);
    assert!(!o.status.success(), "a damaged page passes the check: {}", stdout(&o));
    let all = format!("{}{}", stdout(&o), stderr(&o));
    assert!(all.contains(&path.display().to_string()), "{all}");
    assert!(!all.to_lowercase().contains("remov") && !all.to_lowercase().contains("delete the"), "{all}");
}

#[test]
fn a_new_run_of_no_evaluations_is_refused_and_stores_nothing() {
    let db = fresh_dir("db").join("timings.sled");
    let o = with_db(&db, &["optimize", &task(40), "--run", "z", "--max-evals", "0"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("at least one evaluation"), "{}", stderr(&o));
    assert_eq!(state_of(&db, "z"), None);
}
