//! The shipped optimization examples: the crumbling machine's experiment 1
//! and the lorry's rear spring under criterion (21).

use crate::common;

use common::{command, example, fresh_dir, stderr, stdout};
use serde_json::Value;

fn optimize(task: &str, evals: &str) -> Value {
    let db = fresh_dir("db");
    let o = command()
        .arg("--db")
        .arg(&db)
        .args(["optimize", &example(task), "--max-evals", evals, "--json"])
        .output()
        .expect("run imita");
    assert!(o.status.success(), "{}", stderr(&o));
    serde_json::from_str(&stdout(&o)).unwrap()
}

#[test]
fn crumbling_experiment_1_maximizes_the_power_lost_in_impacts() {
    let r = optimize("crumbling/task.toml", "400");
    let b = &r["best"][0];
    let n = b["state"]["run.impact_power"].as_f64().unwrap();
    // the criterion is Cr = -N in kW (Table 3)
    assert!((b["F3"].as_f64().unwrap() + n / 1000.0).abs() < 1e-9 * n);
    // Table 3's tendencies of experiment 1: F to its upper bound, m1 to its lower bound
    let x = |k: &str| b["x"][k].as_f64().unwrap();
    assert!(x("F") > 0.9 * 2.0e6, "F = {}", x("F"));
    assert!(x("m1") < 1000.0, "m1 = {}", x("m1"));
    // far more than the seed's optimum 4 region (139 kW): the order of optimum 1 (128 MW)
    assert!(n > 5.0e7, "N = {n}");
}

#[test]
fn lorry_criterion_21_is_the_weighted_sum_over_roads_loads_and_points() {
    let r = optimize("lorry/task.toml", "10");
    let b = &r["best"][0];
    let s = &b["state"];
    // (21) recomputed from the state variables with Table 1's weights
    let roads = [("asphalt", 0.75), ("pavement", 0.15), ("country", 0.06), ("terrain", 0.04)];
    let loads = [(0, 0.2), (30, 0.5), (60, 0.3)];
    let mut cr = 0.0;
    for (road, rho) in roads {
        for (load, lambda) in loads {
            let mut sum = 0.0;
            for p in ["cab", "middle", "tail"] {
                for e in ["min", "max"] {
                    let key = format!("{road}_{load}.{p}.{e}");
                    let v = s[&key].as_f64().unwrap_or_else(|| panic!("no {key}"));
                    sum += v * v;
                }
            }
            cr += rho * lambda * sum / 3.0;
        }
    }
    let f3 = b["F3"].as_f64().unwrap();
    assert!((f3 - cr).abs() < 1e-9 * cr, "F3 = {f3}, (21) = {cr}");
    // the spring stays a spring: the switch points keep their order
    assert!(b["x"]["Delta1"].as_f64().unwrap() < b["x"]["Delta2"].as_f64().unwrap());
    // heavier loads shake the body less on the same road (the body's mass grows)
    let rms = |k: &str| s[k].as_f64().unwrap();
    assert!(rms("asphalt_60.middle.rms") < rms("asphalt_0.middle.rms"));
}
