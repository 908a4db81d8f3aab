//! The timing database and the learned selector through the binary:
//! training, self-recording runs, explain/stats/evaluate contracts, and a
//! busy or corrupted database.

use crate::common;
use common::{example, fresh_dir, imita, stderr, stdout};

fn db() -> String {
    fresh_dir("db").join("timings.sled").to_string_lossy().into_owned()
}

fn json(args: &[&str]) -> serde_json::Value {
    let o = imita(args);
    assert!(o.status.success(), "{:?}: {}", args, stderr(&o));
    serde_json::from_slice(&o.stdout).unwrap_or_else(|e| panic!("{e}: {}", stdout(&o)))
}

#[test]
fn training_stores_records_that_the_selector_then_fits() {
    let db = db();
    // each kind its own budget: under the load of a parallel test run a shared 8 s once left
    // the random methods one record short of a fitted model (MIN_RECORDS = 8)
    for (kinds, budget) in [("random", "12"), ("linalg", "3")] {
        let o = imita(&["--db", &db, "train", "--kinds", kinds, "--budget", budget]);
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(stdout(&o).contains("timing records in"), "{}", stdout(&o));
    }
    let s = json(&["--db", &db, "selector", "stats", "--json"]);
    assert!(s["records"].as_u64().unwrap() > 16, "{s}");
    // the text table's columns line up (serde values once ignored the widths)
    let text = stdout(&imita(&["--db", &db, "selector", "stats"]));
    let lines: Vec<&str> = text.lines().skip_while(|l| !l.starts_with("kind ")).collect();
    assert!(lines.len() > 3, "{text}");
    let at = lines[0].find("model").unwrap();
    let records = lines[0].find("records").unwrap() + "records".len();
    for l in &lines[1..] {
        assert!(l[at..].starts_with("fitted") || l[at..].starts_with("prior"), "misaligned: {l}\n{text}");
        assert!(l.as_bytes()[records - 1].is_ascii_digit() && l.as_bytes()[records] == b' ', "records column: {l}");
    }
    let methods: Vec<&str> = s["methods"].as_array().unwrap().iter().map(|m| m["method"].as_str().unwrap()).collect();
    for m in ["lyapunov", "correlation", "nalgebra", "faer"] {
        assert!(methods.contains(&m), "{m} not trained: {methods:?}");
    }
    let e = json(&["--db", &db, "selector", "explain", &example("random/two-mass.toml"), "--json"]);
    let random = &e["kinds"]["random"];
    let choice = random["choice"].as_str().unwrap();
    let cands = random["candidates"].as_array().unwrap();
    let chosen = cands.iter().find(|c| c["name"] == choice).unwrap();
    // the choice is the fastest predicted among the applicable
    for c in cands.iter().filter(|c| c["predicted_seconds"].is_number()) {
        assert!(chosen["predicted_seconds"].as_f64() <= c["predicted_seconds"].as_f64(), "{e}");
    }
    assert!(cands.iter().any(|c| c["source"] == "fitted"), "{e}");
    assert!(cands.iter().any(|c| c["name"] == "statlin" && c["refused"].is_string()), "{e}");
}

#[test]
fn every_automatic_run_records_its_own_timing() {
    let db = db();
    let model = example("random/two-mass.toml");
    for _ in 0..2 {
        let o = imita(&["--db", &db, "random", &model]);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    // a run with a named method is not a choice and is not recorded
    let o = imita(&["--db", &db, "random", &model, "--method", "spectral"]);
    assert!(o.status.success());
    let s = json(&["--db", &db, "selector", "stats", "--json"]);
    let runs = |kind: &str| -> u64 {
        s["methods"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|m| m["kind"] == kind)
            .map(|m| m["from_runs"].as_u64().unwrap())
            .sum()
    };
    assert_eq!(runs("random"), 2, "{s}");
    // the example's damping matrix is positive definite: stationarity needs no eigen analysis
    assert_eq!(runs("eigen"), 0, "{s}");
    assert!(s["methods"].as_array().unwrap().iter().all(|m| m["method"] != "spectral"), "{s}");
}

#[test]
fn evaluate_json_follows_the_contract() {
    let db = db();
    let o = imita(&["--db", &db, "train", "--kinds", "linalg", "--budget", "2"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v = json(&["--db", &db, "selector", "evaluate", "--kinds", "linalg", "--cases", "2", "--json"]);
    assert!(v["cases"].as_u64().unwrap() >= 4, "{v}");
    for k in ["within_1_25", "mean_regret"] {
        let x = v[k].as_f64().unwrap();
        assert!((0.0..=f64::MAX).contains(&x), "{k} = {x}");
    }
    assert!(v["within_1_25"].as_f64().unwrap() <= 1.0);
    assert!(v["by_kind"]["linalg.solve"]["cases"].as_u64().unwrap() >= 1, "{v}");
    // held-out sizes are not design levels
    for c in v["detail"].as_array().unwrap() {
        let n = c["features"]["n"].as_u64().unwrap() as usize;
        assert!(!imita::train::is_level(n), "held-out n = {n} is a design level");
    }
}

#[test]
fn a_database_held_by_another_process_is_one_warning_and_the_run_goes_on() {
    let db = db();
    let _held = match imita::registry::Store::open(std::path::Path::new(&db)).unwrap() {
        imita::registry::Opened::Ready(s) => s,
        imita::registry::Opened::Busy { .. } => panic!("fresh database busy"),
    };
    let o = imita(&["--db", &db, "random", &example("random/two-mass.toml"), "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let err = stderr(&o);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("in use by another process") && err.contains(&db), "{err}");
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v["dispersion"].is_array());
}

#[test]
fn a_run_chooses_from_the_cached_fit_without_opening_the_database() {
    use imita::registry::{journal, Opened, Store};
    let db = db();
    let model = example("random/two-mass.toml");
    let path = std::path::Path::new(&db);
    // the database held by this process, with a current fit cache beside it
    let held = match Store::open(path).unwrap() {
        Opened::Ready(s) => s,
        Opened::Busy { .. } => panic!("fresh database busy"),
    };
    let machine = imita::registry::store::machine_fingerprint();
    journal::refit(&held, &machine).unwrap();
    let o = imita(&["--db", &db, "random", &model, "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(stderr(&o), "", "the run opened the database");
    // its timing waits in the journal
    assert_eq!(journal::pending(path), 1);
    // with a full journal a run would refit; the database is busy, so it runs on the
    // cached models and says so
    let filler: Vec<_> = (0..journal::REFIT_AFTER)
        .map(|i| imita::registry::Record::now("eigen", "x", Default::default(), 1e-3 + i as f64, 1.0, "run"))
        .collect();
    journal::append(path, &filler).unwrap();
    let o = imita(&["--db", &db, "random", &model, "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(err.contains("in use by another process") && err.contains("fitted when it was last opened"), "{err}");
    drop(held);
    // the next opening merges every journal record into the database
    let s = json(&["--db", &db, "selector", "stats", "--json"]);
    assert_eq!(s["records"].as_u64().unwrap(), 2 + journal::REFIT_AFTER as u64, "{s}");
    assert_eq!(journal::pending(path), 0);
}

#[test]
fn a_corrupted_database_is_kept_aside_with_a_warning_and_the_analysis_runs() {
    let db = db();
    std::fs::create_dir_all(&db).unwrap();
    std::fs::write(std::path::Path::new(&db).join("conf"), b"\x00garbage that is not a sled config").unwrap();
    std::fs::write(std::path::Path::new(&db).join("db"), vec![0xa5u8; 8192]).unwrap();
    let o = imita(&["--db", &db, "eigen", &example("crumbling/model.toml")]);
    assert!(o.status.success(), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(err.contains(&db) && err.contains("was damaged") && err.contains("kept as"), "{err}");
    // the damaged copy is kept, byte for byte, and the new database records
    let kept = err.split("kept as ").nth(1).and_then(|r| r.split(" and started").next()).unwrap();
    assert_eq!(std::fs::read(std::path::Path::new(kept).join("db")).unwrap(), vec![0xa5u8; 8192]);
    let o = imita(&["--db", &db, "eigen", &example("crumbling/model.toml")]);
    assert!(o.status.success() && !stderr(&o).contains("damaged"), "{}", stderr(&o));
    // --no-db still works
    let o = imita(&["--db", &db, "--no-db", "eigen", &example("crumbling/model.toml")]);
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn bad_train_arguments_exit_2() {
    let o = imita(&["--db", &db(), "train", "--kinds", "fft"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("unknown kind `fft`"), "{}", stderr(&o));
    let o = imita(&["--db", &db(), "train", "--budget", "-1"]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn explain_says_a_method_without_a_finite_cost_is_not_chosen_automatically() {
    // the fixture's `host-panics` has an infinite prior: it runs only when named
    let lib = common::plugin("imita-plugin-panicking");
    let model = example("random/two-mass.toml");
    let o = imita(&["--no-db", "--plugin", &lib, "selector", "explain", &model]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    assert!(text.contains("host-panics    not chosen automatically: it runs only when named"), "{text}");
    assert!(!text.contains("inf s"), "{text}");
    let e = json(&["--no-db", "--plugin", &lib, "selector", "explain", &model, "--json"]);
    let r = e["kinds"]["random"]["candidates"].as_array().expect("random candidates");
    let hp = r.iter().find(|c| c["name"] == "host-panics").unwrap();
    assert!(hp["not_chosen_automatically"].is_string(), "{hp}");
}

#[test]
fn auto_chooses_only_methods_that_can_meet_the_tolerance_and_explain_shows_each_contract() {
    // a cubic link: stitching does not apply; newmark at dt = 0.01 is far from 1e-8
    let model = common::temp_file(
        "cubic.toml",
        "[model]\nname = \"cubic\"\nstructure = \"chain\"\n[[bodies]]\nname = \"m\"\nmass = 1.0\n\
         [[links]]\nname = \"k\"\nbodies = [\"m\", \"ground\"]\nstiffness = 400.0\ndamping = 0.5\n\
         characteristic = { kind = \"cubic\", cubic = 1e5 }\n[initial]\nvelocity = { \"m.x\" = 0.3 }\n",
    );
    let e = json(&["--no-db", "selector", "explain", &model, "--t-end", "5", "--dt", "0.01", "--json"]);
    let t = &e["kinds"]["transient"];
    assert_eq!(t["choice"], "rk45", "{t}");
    let by = |n: &str| t["candidates"].as_array().unwrap().iter().find(|c| c["name"] == n).unwrap().clone();
    let nm = by("newmark");
    assert_eq!(nm["accuracy"], "fixed order 2");
    let why = nm["refused"].as_str().unwrap();
    assert!(why.starts_with("not chosen automatically: fixed order 2 at dt = 0.01: estimated error"), "{why}");
    assert_eq!(by("rk45")["accuracy"], "adaptive to the tolerance");
    assert_eq!(by("stitching")["accuracy"], "exact");
    let o = imita(&["--no-db", "simulate", &model, "--t-end", "5", "--dt", "0.01"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("by rk45"), "{}", stdout(&o));
    // named, newmark runs at any step
    let o = imita(&["--no-db", "simulate", &model, "--t-end", "5", "--dt", "0.01", "--method", "newmark"]);
    assert!(o.status.success() && stdout(&o).contains("by newmark"), "{}", stderr(&o));
    // a step fine enough for the tolerance asked makes newmark a candidate again
    let e = json(&["--no-db", "selector", "explain", &model, "--t-end", "0.01", "--dt", "1e-6", "--json"]);
    let nm = e["kinds"]["transient"]["candidates"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["name"] == "newmark")
        .unwrap()
        .clone();
    assert!(nm["predicted_seconds"].is_number(), "{nm}");
}
