//! Sections of the criterion (`imita sections`) and the dialog's preview
//! (`Engine::rebound`, what the dashboard shows while a handle moves): a section
//! varies exactly the named variables over an even grid, holds the others at the
//! design, and each of its points equals a direct analysis of the model with those
//! numbers; it is stored with the run; bad requests are refused with what was
//! expected; the preview equals `resume --binding ... --max-evals 0`.

use crate::common;

use common::{fresh_dir, stderr, stdout, with_db as run};
use imita::task::rebind::StoredPoints;
use imita::task::RunOptions;
use serde_json::Value;

fn fixture() -> String {
    format!("{}/tests/fixtures/dashboard/task.toml", env!("CARGO_MANIFEST_DIR"))
}

fn json(o: &std::process::Output) -> Value {
    assert!(o.status.success(), "imita failed: {}\n{}", stderr(o), stdout(o));
    serde_json::from_str(&stdout(o)).unwrap_or_else(|e| panic!("not JSON ({e}): {}", stdout(o)))
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-300)
}

#[test]
fn a_section_varies_one_variable_holds_the_others_and_equals_direct_eigen_analyses() {
    let db = fresh_dir("sections");
    json(&run(&db, &["optimize", &fixture(), "--run", "s", "--max-evals", "300", "--json"]));
    let shown = json(&run(&db, &["show", "s", "--json"]));
    let design = &shown["best"][1]["x"];
    let s = json(&run(
        &db,
        &["sections", "s", "--design", "2", "--vary", "k_iso", "--range", "2000:40000", "--points", "5", "--json"],
    ));
    assert_eq!(s["id"], 1);
    let grid: Vec<f64> = s["axes"][0]["values"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    assert_eq!(grid, vec![2000.0, 11500.0, 21000.0, 30500.0, 40000.0]);
    assert_eq!(s["axes"][0]["design"], design["k_iso"]);
    let engine = imita::Engine::new().unwrap();
    let model = format!("{}/examples/tutorial/model.toml", env!("CARGO_MANIFEST_DIR"));
    let task = engine.load_task(&fixture()).unwrap();
    let scorer = imita::task::Scorer::new(&task).unwrap();
    for (p, k) in s["points"].as_array().unwrap().iter().zip(&grid) {
        assert_eq!(p["at"][0].as_f64().unwrap(), *k);
        // the model with the three numbers written by path, analysed directly
        let m = engine
            .model_with(
                &model,
                &[
                    ("links.isolator.stiffness", *k),
                    ("links.isolator.damping", design["c_iso"].as_f64().unwrap()),
                    ("links.mount.stiffness", design["k_mount"].as_f64().unwrap()),
                ],
            )
            .unwrap();
        let mut f: Vec<f64> = engine
            .eigen(&m, &imita::EigenOptions::default())
            .unwrap()
            .modes
            .iter()
            .map(|m| m.natural_frequency_hz)
            .collect();
        f.sort_by(f64::total_cmp);
        for (j, fj) in f.iter().take(2).enumerate() {
            let got = p["state"][format!("modes.f{}", j + 1)].as_f64().unwrap();
            assert!(rel(got, *fj) < 1e-12, "k_iso = {k}: f{} {got} against {fj}", j + 1);
        }
        let state: std::collections::BTreeMap<String, f64> = serde_json::from_value(p["state"].clone()).unwrap();
        let parts = scorer.score(&task, Some(&state), &Default::default());
        assert_eq!(p["F"].as_f64().unwrap(), parts.total());
        assert_eq!(p["step"].as_u64().unwrap(), parts.step() as u64);
    }
    // the design's own point is on the F the run reports for it
    let at = json(&run(&db, &["sections", "s", "--design", "1", "--vary", "c_iso", "--points", "2", "--json"]));
    assert_eq!(at["id"], 2);
    assert_eq!(at["x"], shown["best"][0]["x"]);
}

#[test]
fn a_two_variable_section_runs_the_second_fastest_and_is_stored_with_the_run() {
    let db = fresh_dir("sections2");
    json(&run(&db, &["optimize", &fixture(), "--run", "s", "--max-evals", "200", "--json"]));
    let plot = db.join("s.svg");
    let o = run(&db, &["sections", "s", "--vary", "k_iso,k_mount", "--points", "3", "--plot", plot.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("section 1 of run s through design 1 (9 points"), "{}", stdout(&o));
    let svg = std::fs::read_to_string(&plot).unwrap();
    assert!(svg.contains("log10 F") && svg.matches("<rect").count() >= 9, "the heat map has its nine cells");
    let engine = imita::Engine::with_options(&imita::EngineOptions {
        db: Some(db.clone()),
        use_results: true,
        ..Default::default()
    })
    .unwrap();
    let stored = engine.sections("s").unwrap();
    assert_eq!(stored.len(), 1);
    let s = &stored[0];
    let (a, b) = (&s.axes[0].values, &s.axes[1].values);
    let at: Vec<Vec<f64>> = s.points.iter().map(|p| p.at.clone()).collect();
    let want: Vec<Vec<f64>> = a.iter().flat_map(|u| b.iter().map(move |w| vec![*u, *w])).collect();
    assert_eq!(at, want);
    assert_eq!((a[0], a[2], b[0], b[2]), (1.0e3, 6.0e4, 5.0e3, 8.0e4), "the default ranges are the task's bounds");
}

#[test]
fn bad_section_requests_are_refused_with_what_was_expected() {
    let db = fresh_dir("sections-bad");
    json(&run(&db, &["optimize", &fixture(), "--run", "s", "--max-evals", "100", "--json"]));
    for (args, needle) in [
        (vec!["--design", "0", "--vary", "k_iso"], "numbered from 1"),
        (vec!["--design", "99", "--vary", "k_iso"], "designs in its best list"),
        (vec!["--vary", "nope"], "no design variable `nope`; the task's are: k_iso, c_iso, k_mount"),
        (vec!["--vary", "k_iso,k_iso"], "named twice"),
        (vec!["--vary", "k_iso,c_iso,k_mount"], "one or two design variables"),
        (vec!["--vary", "k_iso", "--range", "5:1"], "expected finite LO < HI"),
        (vec!["--vary", "k_iso", "--range", "a:1"], "--range `a:1`: expected LO:HI"),
        (vec!["--vary", "k_iso", "--points", "1"], "--points 1: expected at least 2"),
    ] {
        let mut all = vec!["sections", "s"];
        all.extend(args.iter());
        let o = run(&db, &all);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(needle), "{args:?}: {}", stderr(&o));
    }
    let o = run(&db, &["sections", "nothing", "--vary", "k_iso"]);
    assert_ne!(o.status.code(), Some(0));
    assert!(stderr(&o).contains("no run `nothing`"), "{}", stderr(&o));
}

#[test]
fn the_dashboard_preview_of_new_intervals_equals_resume_with_no_evaluations() {
    let db = fresh_dir("preview");
    let engine = imita::Engine::with_options(&imita::EngineOptions {
        db: Some(db.clone()),
        use_results: true,
        ..Default::default()
    })
    .unwrap();
    let o = RunOptions { run: Some("p".into()), max_evals: Some(400), ..Default::default() };
    engine.optimize(&fixture(), &o).unwrap();
    for changes in [vec![("f2".to_string(), [0.0, 3.0])], vec![("zeta1".to_string(), [0.2, 0.25])]] {
        let stored = engine.stored_run("p").unwrap();
        let points = StoredPoints::load(&engine, "p").unwrap();
        let (preview, parts) = engine.rebound(&stored, &points, &changes).unwrap();
        assert_eq!(parts.len(), 400);
        let o = RunOptions { max_evals: Some(0), ..Default::default() };
        let stored_now = engine.resume("p", &changes, &o).unwrap();
        let v = |r: &imita::task::RunReport| serde_json::to_value(&r.best).unwrap();
        assert_eq!(v(&preview), v(&stored_now), "{changes:?}");
        assert_eq!(preview.extremes, stored_now.extremes);
        assert_eq!(preview.step, stored_now.step);
    }
}
