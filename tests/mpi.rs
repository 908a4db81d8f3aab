//! MPI evaluation of trial points (`--features mpi`; run by `.ci/run` after
//! it installs OpenMPI): identical results to the serial run on a search and
//! on an optimization task, failing points reported instead of killing the
//! job, and a killed job resumed from the database.
#![cfg(feature = "mpi")]

use crate::common;

use std::path::Path;
use std::process::{Command, Output};

use common::{fresh_dir, plugin, stderr, stdout};

const MODEL: &str = common::TWO_MASS_MODEL;

/// A task whose m2 bound reaches negative masses: part of the box fails (a model error).
const TASK: &str = r#"
[task]
model = "model.toml"
seed = 3
max_evals = 150

[[variables]]
name = "k2"
path = "links.k2.stiffness"
bounds = [1.0e3, 2.0e4]

[[variables]]
name = "m2"
path = "bodies.m2.mass"
bounds = [-1.0, 4.0]

[[analyses]]
name = "run"
kind = "transient"
t_end = 2.0
dt = 0.002
skip = 1.0

[[minimize]]
name = "x1"
state = "run.x1.swing"
max = 1e-2
normalize = "zero"
binding = [0.0, 1e-2]
"#;

fn task_dir(task: &str) -> String {
    task_dir_with(task, MODEL)
}

fn task_dir_with(task: &str, model: &str) -> String {
    common::task_dir("mpi-task", model, task)
}

use common::with_db as serial;

fn mpirun(n: usize, db: &Path, args: &[&str]) -> Command {
    let mut c = Command::new("mpirun");
    c.args(["--oversubscribe", "-n", &n.to_string()])
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
        .env("IMITA_HOME", fresh_dir("mpi-home"))
        .env_remove("IMITA_PLUGIN_PATH")
        .arg(env!("CARGO_BIN_EXE_imita"))
        .arg("--db")
        .arg(db)
        .arg("--mpi")
        .args(args);
    c
}

fn ok(o: &Output) -> String {
    assert!(o.status.success(), "failed: {}\n{}", stderr(o), stdout(o));
    stdout(o)
}

fn export(db: &Path, run: &str) -> String {
    let f = db.join(format!("{run}.csv"));
    ok(&serial(db, &["export", run, "--csv", f.to_str().unwrap()]));
    std::fs::read_to_string(f).unwrap()
}

#[test]
fn a_search_on_three_ranks_returns_exactly_the_serial_result() {
    let db = fresh_dir("db");
    let args = ["search", "--function", "paper", "--extremes", "4", "--seed", "2", "--max-evals", "800", "--json"];
    let one = ok(&serial(&db, &args));
    let three = ok(&mpirun(3, &db, &args).output().unwrap());
    assert_eq!(one, three);
    let single = ok(&mpirun(1, &db, &args).output().unwrap());
    assert_eq!(one, single);
}

#[test]
fn an_optimization_on_three_ranks_stores_exactly_the_serial_points_failures_included() {
    let file = task_dir(TASK);
    let (a, b) = (fresh_dir("db"), fresh_dir("db"));
    let s = ok(&serial(&a, &["optimize", &file, "--run", "r", "--json"]));
    let m = ok(&mpirun(3, &b, &["optimize", &file, "--run", "r", "--json"]).output().unwrap());
    let (s, m): (serde_json::Value, serde_json::Value) =
        (serde_json::from_str(&s).unwrap(), serde_json::from_str(&m).unwrap());
    assert_eq!(s["best"], m["best"]);
    assert_eq!(m["evaluations"], 150);
    let (ea, eb) = (export(&a, "r"), export(&b, "r"));
    assert_eq!(ea, eb);
    // the negative masses failed on the workers and came back as the points' failures
    assert!(
        eb.contains("must be positive") || eb.contains("positive"),
        "no failure recorded:\n{}",
        &eb[..eb.len().min(2000)]
    );
}

#[test]
fn a_panicking_simulation_on_a_worker_is_the_points_failure_not_the_jobs() {
    let random = MODEL.replace(
        "kind = \"polyharmonic\"\nbody = \"m1\"\nharmonics = [{ amplitude = 100.0, frequency = 60.0 }]",
        "kind = \"random\"\nbody = \"m1\"\ncorrelation = { variance = 100.0, alpha = 2.0, beta = 60.0 }",
    );
    assert_ne!(random, MODEL);
    let file = task_dir_with(
        &TASK
            .replace("bounds = [-1.0, 4.0]", "bounds = [0.5, 4.0]")
            .replace(
                "kind = \"transient\"\nt_end = 2.0\ndt = 0.002\nskip = 1.0",
                "kind = \"random\"\nmethod = \"panicking\"",
            )
            .replace("run.x1.swing", "run.x1.rms")
            .replace("max_evals = 150", "max_evals = 40"),
        &random,
    );
    let db = fresh_dir("db");
    let lib = plugin("imita-plugin-panicking");
    let o = mpirun(3, &db, &["--plugin", &lib, "optimize", &file, "--run", "p", "--json"]).output().unwrap();
    let out = ok(&o);
    let j: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(j["evaluations"], 40);
    let csv = export(&db, "p");
    assert_eq!(csv.lines().count(), 42);
    assert!(csv.contains("panicked"), "{}", &csv[..csv.len().min(1500)]);
}

#[test]
fn a_killed_job_resumes_from_the_database_on_three_ranks() {
    // rounds without end: the search is still going when it is killed (a 2-D search
    // isolates its extremes in a few thousand evaluations, under the 4 s it is given)
    let file = task_dir(&TASK.replace("max_evals = 150", "max_evals = 1000000\nsettings = { extra_rounds = 100000 }"));
    let db = fresh_dir("db");
    let mut child = mpirun(3, &db, &["optimize", &file, "--run", "k", "--json"]).spawn().unwrap();
    std::thread::sleep(std::time::Duration::from_millis(4000));
    // the scheduler's kill: SIGTERM to mpirun, which takes its ranks down
    let _ = Command::new("kill").args(["-TERM", &child.id().to_string()]).status();
    child.wait().unwrap();
    std::thread::sleep(std::time::Duration::from_millis(500));
    let runs: serde_json::Value = serde_json::from_str(&ok(&serial(&db, &["runs", "--json"]))).unwrap();
    let stored = runs["runs"][0]["evaluations"].as_u64().unwrap() as usize;
    assert!(stored > 0, "nothing stored in 4 s");
    let before = export(&db, "k");
    let r = ok(&mpirun(3, &db, &["resume", "k", "--max-evals", "100", "--json"]).output().unwrap());
    let r: serde_json::Value = serde_json::from_str(&r).unwrap();
    assert_eq!(r["evaluations"].as_u64().unwrap() as usize, stored + 100);
    let after = export(&db, "k");
    assert!(after.starts_with(&before));
    // the same as one uninterrupted serial run
    let total = (stored + 100).to_string();
    ok(&serial(&db, &["optimize", &file, "--run", "whole", "--max-evals", &total, "--json"]));
    assert_eq!(export(&db, "whole"), after);
}
