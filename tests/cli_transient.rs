//! `imita simulate`, `plot-link` and `compare-transient` driven as a user would.

use crate::common;
use common::{example, imita};

fn tmp(name: &str) -> String {
    common::temp_file(name, "")
}

#[test]
fn simulate_json_follows_the_contract_and_writes_csv_and_svg() {
    let (csv, svg) = (tmp("h.csv"), tmp("h.svg"));
    let o = imita(&[
        "simulate",
        &example("crumbling/impact-optimum4.toml"),
        "--t-end",
        "2",
        "--dt",
        "0.01",
        "--skip",
        "1",
        "--json",
        "--out",
        &csv,
        "--plot",
        &svg,
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["method"], "stitching", "auto picks stitching for a piecewise-linear model");
    let t = v["t"].as_array().unwrap();
    assert_eq!(t.len(), 201);
    assert!((t[100].as_f64().unwrap() - 1.0).abs() < 1e-12);
    for c in ["m1.x", "m2.x", "m3.x"] {
        assert_eq!(v["q"][c].as_array().unwrap().len(), 201);
        assert_eq!(v["v"][c].as_array().unwrap().len(), 201);
    }
    assert!(v["switches"].is_u64());
    let acc = &v["outputs"]["m1_acceleration"];
    let (min, max) = (acc["min"].as_f64().unwrap(), acc["max"].as_f64().unwrap());
    assert!((acc["swing"].as_f64().unwrap() - (max - min)).abs() < 1e-9 * (max - min));
    assert!(acc["rms"].as_f64().unwrap() > 0.0);
    assert!(v["impacts"]["per_period"].as_f64().unwrap() > 0.9);
    let text = std::fs::read_to_string(&csv).unwrap();
    let head = text.lines().next().unwrap();
    assert_eq!(head, "t,q:m1.x,q:m2.x,q:m3.x,v:m1.x,v:m2.x,v:m3.x,m1_acceleration");
    assert_eq!(text.lines().count(), 202);
    assert!(std::fs::read_to_string(&svg).unwrap().contains("<svg"));
}

#[test]
fn auto_picks_rk45_for_a_smooth_nonlinear_law() {
    let model = tmp("cubic.toml");
    std::fs::write(&model, "[model]\nname = \"duffing\"\nstructure = \"chain\"\n[[bodies]]\nname = \"m\"\nmass = 1.0\n[[links]]\nname = \"s\"\nbodies = [\"m\", \"ground\"]\ndamping = 0.1\ncharacteristic = { kind = \"cubic\", linear = 1.0, cubic = 5.0 }\n[initial]\ndisplacement = { \"m.x\" = 0.5 }\n").unwrap();
    let o = imita(&["simulate", &model, "--t-end", "1", "--dt", "0.1", "--json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["method"], "rk45");
    let o = imita(&["simulate", &model, "--t-end", "1", "--dt", "0.1", "--method", "stitching"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("not piecewise linear"));
}

#[test]
fn bad_simulate_arguments_exit_2() {
    let m = example("crumbling/impact-optimum4.toml");
    for args in [
        vec!["--t-end", "0", "--dt", "0.1"],
        vec!["--t-end", "1", "--dt", "2"],
        vec!["--t-end", "1", "--dt", "0.1", "--skip", "5"],
        vec!["--t-end", "nan", "--dt", "0.1"],
    ] {
        let mut all = vec!["simulate", m.as_str()];
        all.extend(args.iter());
        let o = imita(&all);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", String::from_utf8_lossy(&o.stderr));
    }
    let o = imita(&["plot-link", &m, "nosuch", &tmp("x.svg")]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("links: c, c0, split, c2"));
}

#[test]
fn plot_link_and_compare_transient_run() {
    let svg = tmp("link.svg");
    let o = imita(&["plot-link", &example("pwl-chain/chain-3.toml"), "k1", &svg]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(std::fs::read_to_string(&svg).unwrap().contains("<svg"));
    let o = imita(&[
        "compare-transient",
        &example("pwl-chain/chain-1.toml"),
        "--t-end",
        "5",
        "--dt",
        "0.01",
        "--repeats",
        "1",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("faster than rk45"));
}

#[test]
fn too_many_events_is_a_clear_failed_analysis() {
    let o =
        imita(&["simulate", &example("pwl-chain/chain-10.toml"), "--t-end", "3", "--dt", "0.01", "--max-events", "20"]);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("more than 20 switches and impacts before t ="), "{err}");
}

#[test]
fn simulate_out_holds_the_models_outputs_and_every_written_file_is_named() {
    let (csv, svg) = (tmp("outputs.csv"), tmp("outputs.svg"));
    let model = example("crumbling/impact-optimum4.toml");
    let o = imita(&["simulate", &model, "--t-end", "1", "--dt", "0.01", "--out", &csv, "--plot", &svg, "--every", "2"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains(&format!("wrote {csv}")) && out.contains(&format!("wrote {svg}")), "{out}");
    let text = std::fs::read_to_string(&csv).unwrap();
    let head: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    assert!(head.contains(&"m1_acceleration"), "{head:?}");
    // every second sample of 101, each row as long as the header
    assert_eq!(text.lines().count(), 1 + 51);
    assert!(text.lines().all(|l| l.split(',').count() == head.len()));
}

/// The text elements of an SVG file.
fn svg_texts(path: &std::path::Path) -> Vec<String> {
    let s = std::fs::read_to_string(path).unwrap();
    s.split("<text")
        .skip(1)
        .filter_map(|t| t.split_once('>').and_then(|(_, r)| r.split_once("</text>")))
        .map(|(t, _)| t.trim().to_string())
        .collect()
}

#[test]
fn a_long_run_is_plotted_as_its_envelope_from_skip_on_with_short_tick_labels() {
    let dir = common::fresh_dir("plot");
    let svg = dir.join("long.svg");
    let model = common::example("tutorial/model.toml");
    let o = imita(&[
        "--no-db",
        "simulate",
        &model,
        "--t-end",
        "60",
        "--dt",
        "0.002",
        "--skip",
        "20",
        "--plot",
        svg.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let texts = svg_texts(&svg);
    assert!(texts.iter().any(|t| t.contains("envelope of 20001 samples in 800 bins")), "{texts:?}");
    assert!(texts.iter().any(|t| t == "frame.x") && texts.iter().any(|t| t == "machine.x"), "a legend: {texts:?}");
    let ticks: Vec<f64> = texts.iter().filter_map(|t| t.parse::<f64>().ok()).collect();
    assert!(ticks.len() > 6, "{texts:?}");
    for t in texts.iter().filter(|t| t.parse::<f64>().is_ok()) {
        assert!(t.len() <= 7, "tick label {t}");
    }
    // the time axis starts at --skip: no tick below 20 s among the time ticks (the ones >= 1)
    assert!(ticks.iter().filter(|v| **v >= 1.0).all(|v| *v >= 20.0), "{ticks:?}");
    // a short run is a line per coordinate, no envelope
    let o = imita(&["--no-db", "simulate", &model, "--t-end", "2", "--dt", "0.002", "--plot", svg.to_str().unwrap()]);
    assert!(o.status.success());
    assert!(!svg_texts(&svg).iter().any(|t| t.contains("envelope")));
}
