//! docs/tutorial.md, command by command, on the files in examples/tutorial/: what the
//! tutorial says each prints is what it prints, and the numbers agree with closed forms
//! and with each other.

use crate::common;
use common::{example, fresh_dir, stderr, stdout, with_db};

fn ok(o: std::process::Output) -> String {
    assert!(o.status.success(), "{}\n{}", stderr(&o), stdout(&o));
    stdout(&o)
}

#[test]
fn the_tutorial_model_checks_and_its_modes_are_the_closed_form() {
    let db = fresh_dir("tutorial-db");
    let model = example("tutorial/model.toml");
    let out = ok(with_db(&db, &["check", &model]));
    assert!(out.contains("coordinates (2): frame.x, machine.x"), "{out}");
    assert!(out.contains("mount: frame - ground (elastic law piecewise)"), "{out}");
    // undamped frequencies of the 2-DOF chain (the damping is 0.005 times the stiffness)
    let (m1, m2, k1, k2) = (50.0f64, 20.0f64, 2.0e4f64, 8.0e3f64);
    let (a, b, c) = (m1 * m2, -(m1 * k2 + m2 * (k1 + k2)), k1 * k2);
    let root = (b * b - 4.0 * a * c).sqrt();
    let w = [((-b - root) / (2.0 * a)).sqrt(), ((-b + root) / (2.0 * a)).sqrt()];
    let v: serde_json::Value = serde_json::from_str(&ok(with_db(&db, &["eigen", &model, "--json"]))).unwrap();
    for (k, wk) in w.iter().enumerate() {
        let f = v["modes"][k]["natural_frequency_hz"].as_f64().unwrap();
        let want = wk / (2.0 * std::f64::consts::PI);
        assert!((f - want).abs() < 1e-9 * want, "mode {}: {f} Hz vs {want}", k + 1);
    }
    // the error the tutorial shows for a negative mass
    let bad = db.join("bad.toml");
    std::fs::write(&bad, std::fs::read_to_string(&model).unwrap().replace("mass = 50.0 ", "mass = -50.0 ")).unwrap();
    let o = with_db(&db, &["check", bad.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains(":9:8: `bodies.frame.mass`: expected a positive finite mass (kg), found -50"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn the_tutorial_simulation_writes_its_files_and_passes_the_stop() {
    let db = fresh_dir("tutorial-db");
    let model = example("tutorial/model.toml");
    let (csv, svg) = (db.join("tutorial.csv"), db.join("tutorial.svg"));
    let out = ok(with_db(
        &db,
        &[
            "simulate",
            &model,
            "--t-end",
            "8",
            "--dt",
            "0.002",
            "--skip",
            "4",
            "--out",
            csv.to_str().unwrap(),
            "--plot",
            svg.to_str().unwrap(),
        ],
    ));
    assert!(
        out.contains(&format!("wrote {}", csv.display())) && out.contains(&format!("wrote {}", svg.display())),
        "{out}"
    );
    let text = std::fs::read_to_string(&csv).unwrap();
    let head = text.lines().next().unwrap();
    assert_eq!(head, "t,q:frame.x,q:machine.x,v:frame.x,v:machine.x,frame_x,machine_a,mount_force,isolator_z");
    assert_eq!(text.lines().count(), 1 + 4001);
    // the mount's force is its linear part plus the stop, sample by sample
    let rows: Vec<Vec<f64>> =
        text.lines().skip(1).map(|l| l.split(',').map(|x| x.parse().unwrap()).collect()).collect();
    let mut beyond = 0;
    for r in &rows {
        let (z, zd) = (r[1], r[3]);
        let stop = if z > 0.005 { 2e5 * (z - 0.005) } else { 0.0 };
        beyond += (z > 0.005) as usize;
        let want = 2e4 * z + 100.0 * zd + stop;
        assert!((r[7] - want).abs() <= 1e-9 * want.abs().max(1.0), "t = {}: force {} vs {want}", r[0], r[7]);
    }
    assert!(beyond > 100, "the mount goes past the stop's switch ({beyond} samples)");
    assert!(std::fs::read_to_string(&svg).unwrap().contains("<svg"));
}

#[test]
fn the_tutorial_task_finds_a_design_inside_every_constraint_and_the_dialog_goes_on() {
    let db = fresh_dir("tutorial-db");
    let task = example("tutorial/task.toml");
    let v: serde_json::Value =
        serde_json::from_str(&ok(with_db(&db, &["optimize", &task, "--run", "tutorial", "--json"]))).unwrap();
    let best = &v["best"][0];
    assert_eq!((best["F1"].as_f64(), best["F2"].as_f64()), (Some(0.0), Some(0.0)), "{best}");
    let st = &best["state"];
    let force = st["run.mount_force.swing"].as_f64().unwrap();
    assert!(st["modes.f1"].as_f64().unwrap() >= 1.5 && st["run.isolator_z.swing"].as_f64().unwrap() <= 0.03);
    assert!((best["F3"].as_f64().unwrap() - force / 2000.0).abs() < 1e-15, "zero normalization: F3 = force / 2000");
    // the best stiffness simulated on its own gives the same swing
    let k = best["x"]["k_iso"].as_f64().unwrap();
    let model = db.join("best.toml");
    let text = std::fs::read_to_string(example("tutorial/model.toml")).unwrap();
    std::fs::write(&model, text.replace("stiffness = 8.0e3", &format!("stiffness = {k:e}"))).unwrap();
    let s: serde_json::Value = serde_json::from_str(&ok(with_db(
        &db,
        &[
            "simulate",
            model.to_str().unwrap(),
            "--t-end",
            "8",
            "--dt",
            "0.002",
            "--skip",
            "4",
            "--json",
            "--every",
            "100000",
        ],
    )))
    .unwrap();
    let swing = s["outputs"]["mount_force"]["swing"].as_f64().unwrap();
    assert!((swing - force).abs() <= 1e-9 * force, "{swing} vs {force}");
    // the report's legend, the plots, the export and a tighter interval
    let out = ok(with_db(&db, &["show", "tutorial", "--plot", db.join("plots").to_str().unwrap()]));
    assert!(out.contains("binding intervals: ground_force = [0, 2000]"), "{out}");
    // the task's units beside the values
    assert!(out.contains(" N [MQN +") && out.contains("modes.f1 = ") && out.contains(" Hz"), "{out}");
    for f in ["objective.svg", "compromise.svg", "projections.svg"] {
        assert!(db.join("plots").join(f).exists(), "{f}");
    }
    ok(with_db(&db, &["export", "tutorial", "--csv", db.join("points.csv").to_str().unwrap()]));
    let out = ok(with_db(&db, &["resume", "tutorial", "--binding", "ground_force=0:500", "--max-evals", "0"]));
    assert!(out.contains("ground_force = [0, 500] (re-bound)"), "{out}");
}
