//! Optimization tasks: the three parts of F on hand-made cases, resumption
//! after a kill, re-scoring after a binding change without simulating, bad
//! task files, and the power-unit example.

use crate::common;

use std::collections::BTreeMap;

use common::{command, example, fresh_dir, stderr, stdout};
use imita::task::{Scorer, Task};
use serde_json::Value;

const MODEL: &str = common::TWO_MASS_MODEL;

const TASK: &str = common::ABSORBER_TASK;

/// A task directory with the model and the task (edited by `edit`).
fn task_dir(edit: impl Fn(&str) -> String) -> String {
    common::task_dir("task", MODEL, &edit(TASK))
}

use common::with_db as run;

fn json(o: &std::process::Output) -> Value {
    assert!(o.status.success(), "imita failed: {}\n{}", stderr(o), stdout(o));
    serde_json::from_str(&stdout(o)).unwrap_or_else(|e| panic!("not JSON ({e}): {}", stdout(o)))
}

fn parse_task(file: &str) -> Task {
    let engine = imita::Engine::new().unwrap();
    engine.load_task(file).unwrap()
}

#[test]
fn the_three_parts_of_f_on_hand_made_states() {
    let task = parse_task(&task_dir(|t| t.to_string()));
    let scorer = Scorer::new(&task).unwrap();
    let none = BTreeMap::new();
    let state = |f1: f64, x1: f64, f2: f64| {
        BTreeMap::from([
            ("modes.f1".to_string(), f1),
            ("run.x1.swing".to_string(), x1),
            ("run.f2.swing".to_string(), f2),
        ])
    };
    // inside everything: F1 = F2 = 0, F3 = max |MQ / binding max|
    let p = scorer.score(&task, Some(&state(5.0, 5e-3, 60.0)), &none);
    assert_eq!((p.f1, p.f2), (0.0, 0.0));
    assert!((p.f3 - 0.5).abs() < 1e-15, "{p:?}");
    // a pure constraint violated by 1 Hz below: 1e6 + 1^2
    let p = scorer.score(&task, Some(&state(2.0, 1e-3, 15.0)), &none);
    assert_eq!(p.f1, 1e6 + 1.0);
    assert_eq!(p.step(), 1);
    // above the upper limit by 0.5 Hz
    assert_eq!(scorer.score(&task, Some(&state(12.5, 1e-3, 15.0)), &none).f1, 1e6 + 0.25);
    // a side constraint violated by 10 N: F2 = 1e4 + 100, F3 still counts it (310/300)
    let p = scorer.score(&task, Some(&state(5.0, 1e-3, 310.0)), &none);
    assert_eq!((p.f1, p.f2), (0.0, 1e4 + 100.0));
    assert!((p.f3 - 310.0 / 300.0).abs() < 1e-15);
    assert_eq!(p.step(), 2);
    // new binding interval for f2: [0, 30] -> MQN = 15/30
    let b = BTreeMap::from([("f2".to_string(), [0.0, 30.0])]);
    let p = scorer.score(&task, Some(&state(5.0, 1e-4, 15.0)), &b);
    assert!((p.f3 - 0.5).abs() < 1e-15, "{p:?}");
    // a failed simulation: the failure level, below every simulated point
    let p = scorer.score(&task, None, &none);
    assert_eq!(p.f1, 1e7);
    // a missing state variable (the analysis did not give it) counts as violated
    let mut s = state(5.0, 1e-3, 15.0);
    s.remove("modes.f1");
    assert!(scorer.score(&task, Some(&s), &none).f1 >= 1e6);
}

#[test]
fn interval_normalization_maps_the_binding_interval_to_plus_minus_one() {
    let file = task_dir(|t| {
        t.replace("normalize = \"zero\"\nbinding = [0.0, 300.0]", "normalize = \"interval\"\nbinding = [10.0, 50.0]")
    });
    let task = parse_task(&file);
    let scorer = Scorer::new(&task).unwrap();
    let s = |f2: f64| {
        BTreeMap::from([
            ("modes.f1".to_string(), 5.0),
            ("run.x1.swing".to_string(), 0.0),
            ("run.f2.swing".to_string(), f2),
        ])
    };
    for (f2, want) in [(10.0, 1.0), (50.0, 1.0), (30.0, 0.0), (20.0, 0.5)] {
        let p = scorer.score(&task, Some(&s(f2)), &BTreeMap::new());
        assert!((p.f3 - want).abs() < 1e-12, "f2 = {f2}: {p:?}");
    }
}

#[test]
fn a_run_finds_designs_inside_every_constraint_and_stores_every_point() {
    let db = fresh_dir("db");
    let file = task_dir(|t| t.to_string());
    let r = json(&run(&db, &["optimize", &file, "--run", "a", "--json"]));
    assert_eq!(r["run"], "a");
    assert_eq!(r["evaluations"], 400);
    assert_eq!(r["step"], 3);
    let best = r["best"].as_array().unwrap();
    assert!(!best.is_empty());
    let fs: Vec<f64> = best.iter().map(|b| b["F"].as_f64().unwrap()).collect();
    assert!(fs.windows(2).all(|w| w[0] <= w[1]), "sorted by F: {fs:?}");
    let b = &best[0];
    assert_eq!((b["F1"].as_f64(), b["F2"].as_f64()), (Some(0.0), Some(0.0)));
    let f1 = b["state"]["modes.f1"].as_f64().unwrap();
    assert!((3.0..=12.0).contains(&f1));
    // F3 recomputed here from the state: max of swing / binding max
    let f3 =
        (b["state"]["run.x1.swing"].as_f64().unwrap() / 1e-2).max(b["state"]["run.f2.swing"].as_f64().unwrap() / 300.0);
    assert!((b["F3"].as_f64().unwrap() - f3).abs() < 1e-12);
    for k in ["k2", "m2"] {
        assert!(b["x"][k].is_f64());
    }
    // every evaluated point is in the export
    let csv = db.join("a.csv");
    let o = run(&db, &["export", "a", "--csv", csv.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(text.lines().count(), 402, "the intervals line, the header and 400 points");
    assert!(text
        .lines()
        .next()
        .unwrap()
        .starts_with("# F scored under the binding intervals x1 = [0, 0.01], f2 = [0, 300]"));
    assert!(text.lines().nth(1).unwrap().starts_with("seq,series,x.k2,x.m2,F,F1,F2,F3,failure,"));
    // runs lists it; show reports the same best
    let runs = json(&run(&db, &["runs", "--json"]));
    assert_eq!(runs["runs"][0]["run"], "a");
    let shown = json(&run(&db, &["show", "a", "--json"]));
    assert_eq!(shown["best"][0]["F"], r["best"][0]["F"]);
    // the plots
    let plots = db.join("plots");
    let o = run(&db, &["show", "a", "--plot", plots.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    for f in ["objective.svg", "compromise.svg", "projections.svg"] {
        assert!(std::fs::metadata(plots.join(f)).unwrap().len() > 1000, "{f}");
    }
}

#[test]
fn a_killed_run_resumes_losing_at_most_the_series_in_progress() {
    let db = fresh_dir("db");
    // a budget it cannot finish in the time it is given
    let file = task_dir(|t| t.replace("max_evals = 400", "max_evals = 1000000"));
    let mut child =
        command().arg("--db").arg(&db).args(["optimize", &file, "--run", "k", "--json"]).spawn().expect("spawn imita");
    std::thread::sleep(std::time::Duration::from_millis(2500));
    child.kill().unwrap();
    child.wait().unwrap();
    let shown = json(&run(&db, &["runs", "--json"]));
    let stored = shown["runs"][0]["evaluations"].as_u64().unwrap() as usize;
    assert!(stored > 0, "nothing stored in 2.5 s");
    let before = db.join("before.csv");
    assert!(run(&db, &["export", "k", "--csv", before.to_str().unwrap()]).status.success());
    let before = std::fs::read_to_string(&before).unwrap();
    assert_eq!(before.lines().count(), stored + 2, "every stored evaluation is a stored point");
    // resume for 150 more: the count continues, nothing is lost
    let r = json(&run(&db, &["resume", "k", "--max-evals", "150", "--json"]));
    assert_eq!(r["evaluations"].as_u64().unwrap() as usize, stored + 150);
    assert_eq!(r["simulations"], 150);
    let after = db.join("after.csv");
    assert!(run(&db, &["export", "k", "--csv", after.to_str().unwrap()]).status.success());
    let after = std::fs::read_to_string(&after).unwrap();
    assert!(after.starts_with(&before), "the stored points are not kept as they were");
    // and the resumed run is the run that was never interrupted
    let total = (stored + 150).to_string();
    let fresh = json(&run(&db, &["optimize", &file, "--run", "whole", "--max-evals", &total, "--json"]));
    let whole = db.join("whole.csv");
    assert!(run(&db, &["export", "whole", "--csv", whole.to_str().unwrap()]).status.success());
    let whole = std::fs::read_to_string(&whole).unwrap();
    let first_difference = whole.lines().zip(after.lines()).position(|(a, b)| a != b);
    assert_eq!(first_difference, None, "resumed and uninterrupted runs differ");
    assert_eq!(whole.lines().count(), after.lines().count());
    assert_eq!(fresh["best"], r["best"]);
}

#[test]
fn a_binding_change_rescores_every_point_without_simulating() {
    let db = fresh_dir("db");
    let file = task_dir(|t| t.to_string());
    let first = json(&run(&db, &["optimize", &file, "--run", "b", "--max-evals", "300", "--json"]));
    assert_eq!(first["simulations"], 300);
    // tighten the force's binding interval: re-scored, no new simulation
    let r = json(&run(&db, &["resume", "b", "--binding", "f2=0:20", "--max-evals", "0", "--json"]));
    assert_eq!(r["simulations"], 0);
    assert_eq!(r["evaluations"], 300);
    let b = &r["best"][0];
    let x1 = b["state"]["run.x1.swing"].as_f64().unwrap();
    let f2 = b["state"]["run.f2.swing"].as_f64().unwrap();
    assert!((b["F3"].as_f64().unwrap() - (x1 / 1e-2).max(f2 / 20.0)).abs() < 1e-12);
    // the new best is the best stored point under the new interval
    let csv = db.join("b.csv");
    assert!(run(&db, &["export", "b", "--csv", csv.to_str().unwrap()]).status.success());
    let text = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(
        text.lines().next().unwrap(),
        "# F scored under the binding intervals x1 = [0, 0.01], f2 = [0, 20] (re-bound)"
    );
    let head: Vec<&str> = text.lines().nth(1).unwrap().split(',').collect();
    let col = |n: &str| head.iter().position(|h| *h == n).unwrap();
    let (cx, cf, cp1, cp2) = (col("run.x1.swing"), col("run.f2.swing"), col("F1"), col("F2"));
    let best = text
        .lines()
        .skip(2)
        .map(|l| l.split(',').collect::<Vec<_>>())
        .filter(|f| f[cp1] == "0e0" && f[cp2] == "0e0")
        .map(|f| (f[cx].parse::<f64>().unwrap() / 1e-2).max(f[cf].parse::<f64>().unwrap() / 20.0))
        .fold(f64::INFINITY, f64::min);
    assert!(b["F3"].as_f64().unwrap() <= best + 1e-15, "best {} vs stored {best}", b["F3"]);
    // every exported row is scored under the intervals now in force (the export once mixed the
    // old and the new: F3 = max(x1 / 1e-2, f2 / 300) on the rows stored before the change)
    let (c3, cf_all) = (col("F3"), col("F"));
    let mut feasible = 0;
    for f in text.lines().skip(2).map(|l| l.split(',').collect::<Vec<_>>()) {
        if f[cp1] == "0e0" && f[cp2] == "0e0" {
            feasible += 1;
            let want = (f[cx].parse::<f64>().unwrap() / 1e-2).max(f[cf].parse::<f64>().unwrap() / 20.0);
            let got = f[c3].parse::<f64>().unwrap();
            assert!((got - want).abs() <= 1e-12 * want, "seq {}: F3 {got}, under the new interval {want}", f[0]);
            assert_eq!(f[cf_all], f[c3]);
        }
    }
    assert!(feasible > 20, "{feasible} feasible rows");
    // continuing the dialog simulates only the new points
    let r = json(&run(&db, &["resume", "b", "--binding", "f2=0:20", "--max-evals", "90", "--json"]));
    assert_eq!(r["simulations"], 90);
    assert_eq!(r["evaluations"], 390);
    // a binding of something that is not a minimized quantity
    let o = run(&db, &["resume", "b", "--binding", "nothing=0:1"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("no minimized quantity `nothing`"), "{}", stderr(&o));
}

fn refused(edit: impl Fn(&str) -> String, needles: &[&str]) {
    let db = fresh_dir("db");
    let file = task_dir(edit);
    let o = run(&db, &["optimize", &file]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    for n in needles {
        assert!(e.contains(n), "`{n}` not in: {e}");
    }
    assert!(!e.contains("panicked"), "{e}");
}

#[test]
fn a_bad_path_is_refused_with_the_valid_paths_nearby() {
    refused(
        |t| t.replace("path = \"links.k2.stiffness\"", "path = \"links.k2.stifness\""),
        &["task.toml:", "variables[0].path", "no number at `links.k2.stifness`", "links.k2.stiffness"],
    );
    refused(|t| t.replace("path = \"bodies.m2.mass\"", "path = \"bodies.m9.mass\""), &["bodies.m2.mass"]);
}

#[test]
fn bounds_with_min_above_max_are_refused() {
    refused(
        |t| t.replace("bounds = [0.5, 4.0]", "bounds = [4.0, 0.5]"),
        &["task.toml:", "variables[1].bounds", "min <= max"],
    );
}

#[test]
fn an_output_that_does_not_exist_is_refused() {
    refused(
        |t| t.replace("state = \"run.f2.swing\"", "state = \"run.f3.swing\""),
        &["task.toml:", "minimize[1].state", "unknown state variable `run.f3.swing`", "run.f2.swing"],
    );
    refused(|t| t.replace("[[minimize]]\nname = \"x1\"", "[[minimize]]\nnme = \"x1\""), &["unknown key", "nme"]);
}

#[test]
fn a_criterion_over_state_variables_is_the_compromise() {
    let file = task_dir(|t| {
        let cut = t.find("[[minimize]]").unwrap();
        format!("{}[criterion]\nexpression = \"run.x1.rms / 0.001 + (run.f2.rms / 30)^2\"\n", &t[..cut])
    });
    let task = parse_task(&file);
    let scorer = Scorer::new(&task).unwrap();
    let s = BTreeMap::from([
        ("modes.f1".to_string(), 5.0),
        ("run.x1.rms".to_string(), 2e-3),
        ("run.f2.rms".to_string(), 15.0),
    ]);
    let p = scorer.score(&task, Some(&s), &BTreeMap::new());
    assert!((p.f3 - 2.25).abs() < 1e-12, "{p:?}");
    refused(
        |t| {
            let cut = t.find("[[minimize]]").unwrap();
            format!("{}[criterion]\nexpression = \"run.x9.rms * 2\"\n", &t[..cut])
        },
        &["criterion", "unknown state variable"],
    );
}

#[test]
fn power_unit_example_meets_every_pure_and_side_constraint() {
    let db = fresh_dir("db");
    let r = json(&run(&db, &["optimize", &example("power-unit/task.toml"), "--max-evals", "1500", "--json"]));
    let b = &r["best"][0];
    assert_eq!((b["F1"].as_f64(), b["F2"].as_f64()), (Some(0.0), Some(0.0)), "{b}");
    for k in 1..=6 {
        let f = b["state"][format!("modes.f{k}")].as_f64().unwrap();
        assert!((10.0..=19.0).contains(&f), "f{k} = {f}");
    }
    assert_eq!(b["x"].as_object().unwrap().len(), 18);
}

#[test]
fn a_run_without_a_feasible_design_says_so_and_names_the_constraint_it_misses() {
    // f1 of the absorber lies between about 2 and 9 Hz over the bounds: 40 Hz is out of reach
    let db = fresh_dir("db");
    let file = task_dir(|t| t.replace("min = 3.0\nmax = 12.0", "min = 40.0\nmax = 50.0"));
    let o = run(&db, &["optimize", &file, "--run", "none", "--max-evals", "60"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    assert!(out.contains("no feasible design: none of the 60 evaluations satisfies every pure constraint"), "{out}");
    assert!(out.contains("modes.f1 = ") && out.contains("below its min 40"), "{out}");
    // the legend and the intervals in force come first
    assert!(out.contains("binding intervals: x1 = [0, 0.01], f2 = [0, 300]"), "{out}");
    assert!(out.contains("F = F1 + F2 + F3: F1 > 0 while a pure constraint is violated"), "{out}");
}

#[test]
fn an_unreachable_binding_interval_is_named_after_resume() {
    let db = fresh_dir("db");
    let file = task_dir(|t| t.to_string());
    assert!(run(&db, &["optimize", &file, "--run", "u", "--max-evals", "200"]).status.success());
    // no design can bring the absorber force's swing down to 1e-6 N
    let o = run(&db, &["resume", "u", "--binding", "f2=0:1e-6", "--max-evals", "0"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    assert!(out.contains("binding intervals: x1 = [0, 0.01], f2 = [0, 0.000001] (re-bound)"), "{out}");
    assert!(
        out.contains("no stored design brings every minimized quantity into its binding interval: f2 = ")
            && out.contains("is outside [0, 0.000001]"),
        "{out}"
    );
    // inside every interval: no such line
    let o = run(&db, &["resume", "u", "--binding", "f2=0:300", "--max-evals", "0"]);
    assert!(!stdout(&o).contains("no stored design"), "{}", stdout(&o));
}

#[test]
fn the_progress_extreme_count_is_the_final_reports() {
    // the bar once showed the searcher's subregions as "extremes" (7 against a final 3)
    let db = fresh_dir("db");
    let file = task_dir(|t| t.to_string());
    let engine = imita::Engine::with_options(&imita::EngineOptions {
        db: Some(db.join("timings.sled")),
        use_db: true,
        use_results: true,
        ..Default::default()
    })
    .unwrap();
    let seen = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
    let s = seen.clone();
    let o = imita::task::RunOptions {
        progress: Some(imita::task::RunObserver(std::sync::Arc::new(move |p: &imita::task::RunProgress| {
            s.lock().unwrap().push(*p)
        }))),
        max_evals: Some(300),
        ..Default::default()
    };
    let r = engine.optimize(&file, &o).unwrap();
    let seen = seen.lock().unwrap();
    let last = seen.last().expect("told after every series");
    assert_eq!(last.evaluations, 300);
    assert_eq!(last.extremes, r.extremes, "progress {last:?}, report {}", r.extremes);
    assert!(r.extremes >= 1 && r.extremes <= 2, "the task asks for 2");
    assert!(seen.windows(2).all(|w| w[0].evaluations < w[1].evaluations));
}

#[test]
fn off_a_terminal_optimize_writes_a_progress_line_at_the_set_interval() {
    let db = fresh_dir("db");
    let file = task_dir(|t| t.to_string());
    let o = command()
        .env("IMITA_PROGRESS_EVERY", "0.05")
        .arg("--db")
        .arg(&db)
        .args(["optimize", &file, "--run", "p", "--max-evals", "400", "--threads", "1"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let err = stderr(&o);
    let lines: Vec<&str> = err.lines().filter(|l| l.starts_with("optimize: ")).collect();
    assert!(!lines.is_empty(), "no progress line: {err}");
    let n: usize = stdout(&o).split(" distinct, ").next().unwrap().rsplit('(').next().unwrap().parse().unwrap();
    for l in &lines {
        assert!(l.contains("/400 evaluations") && l.contains("distinct extremes"), "{l}");
        let k: usize = l.split(" distinct extremes").next().unwrap().rsplit(' ').next().unwrap().parse().unwrap();
        assert!(k <= 2 && n <= 2, "{l}");
    }
    // a bad interval is said, not ignored
    let o = command()
        .env("IMITA_PROGRESS_EVERY", "soon")
        .arg("--db")
        .arg(&db)
        .args(["optimize", &file, "--run", "q", "--max-evals", "20"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("IMITA_PROGRESS_EVERY=soon: expected seconds in (0, 1e6]; using 10"), "{}", stderr(&o));
}

#[test]
fn a_criterion_beyond_the_penalties_range_is_warned_and_larger_penalties_keep_it_whole() {
    let db = fresh_dir("db");
    let cut = TASK.find("[[minimize]]").unwrap();
    // the absorber force's swing is some tens of N: times 1000, tens of thousands
    let big = format!("{}[criterion]\nexpression = \"run.f2.swing * 1000\"\n", &TASK[..cut]);
    let file = common::task_dir("big", MODEL, &big);
    let o = run(&db, &["optimize", &file, "--run", "big", "--max-evals", "60"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stdout(&o).contains("warning: the criterion's value is beyond the range where F3 is the criterion itself"),
        "{}",
        stdout(&o)
    );
    let file =
        common::task_dir("big2", MODEL, &format!("{big}\n[penalties]\nside = 1e9\npure = 1e11\nfailed = 1e12\n"));
    let r = json(&run(&db, &["optimize", &file, "--run", "big2", "--max-evals", "60", "--json"]));
    let b = &r["best"][0];
    assert_eq!(b["F3"].as_f64().unwrap(), b["state"]["run.f2.swing"].as_f64().unwrap() * 1000.0);
}

#[test]
fn show_plot_projections_name_every_variable_with_short_ticks_and_a_legend() {
    let db = fresh_dir("db");
    // three variables: the odd one gets a panel too
    let file = task_dir(|t| {
        t.replace("[[analyses]]\nname = \"modes\"", "[[variables]]\nname = \"c2\"\npath = \"links.k2.damping\"\nbounds = [1.0, 50.0]\n\n[[analyses]]\nname = \"modes\"")
    });
    assert!(run(&db, &["optimize", &file, "--run", "pl", "--max-evals", "100"]).status.success());
    let dir = db.join("plots");
    let o = run(&db, &["show", "pl", "--plot", dir.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let s = std::fs::read_to_string(dir.join("projections.svg")).unwrap();
    let texts: Vec<String> = s
        .split("<text")
        .skip(1)
        .filter_map(|t| t.split_once('>').and_then(|(_, r)| r.split_once("</text>")))
        .map(|(t, _)| t.trim().to_string())
        .collect();
    for v in ["k2", "m2", "c2"] {
        assert!(texts.iter().any(|t| t == v), "{v} not drawn: {texts:?}");
    }
    assert!(texts.iter().any(|t| t.contains("red: the best 10 by F")), "{texts:?}");
    for t in texts.iter().filter(|t| t.parse::<f64>().is_ok()) {
        assert!(t.len() <= 7, "tick label {t}: {texts:?}");
    }
}
