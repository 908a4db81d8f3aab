//! Identification (Disint): the right terms from noisy simulated
//! realizations of known characteristics, the CLI contract, the identified
//! characteristic pasted into a model reproducing the realizations, bad input.

use crate::common;

use common::{fresh_dir, imita, stderr, stdout};
use imita::identify::{self, Case, IdentifyOptions, Realization};
use serde_json::Value;

fn write_csv(dir: &std::path::Path, name: &str, r: &Realization) -> String {
    let mut s = String::from("t,z,v,force\n");
    for i in 0..r.f.len() {
        s.push_str(&format!("{:e},{:e},{:e},{:e}\n", i as f64 * 0.002, r.z[i], r.v[i], r.f[i]));
    }
    let p = dir.join(name);
    std::fs::write(&p, s).unwrap();
    p.to_string_lossy().into_owned()
}

#[test]
fn the_right_terms_in_at_least_95_percent_of_seeded_noisy_trials() {
    let engine = imita::Engine::new().unwrap();
    let rows = engine.bench_identify(20, 0.02).unwrap();
    for r in rows.iter().filter(|r| r.method == "disint") {
        assert!(r.right >= 0.95, "{}: right terms and coefficients within 5% in {:.0}%", r.case, 100.0 * r.right);
        assert!(r.median_worst_error < 0.05);
    }
    // plain least squares on the whole bank keeps tens of terms and never the true set
    for r in rows.iter().filter(|r| r.method == "least-squares") {
        assert!(r.right < 0.5 && r.median_terms > 10.0, "{r:?}");
    }
}

#[test]
fn identify_cli_reports_terms_fits_validation_and_a_characteristic() {
    let engine = imita::Engine::new().unwrap();
    let dir = fresh_dir("identify");
    let data = identify::synthetic(&engine, Case::PiecewiseFriction, 0.02, 5).unwrap();
    let files: Vec<String> = data.iter().enumerate().map(|(k, r)| write_csv(&dir, &format!("r{k}.csv"), r)).collect();
    let held = identify::synthetic(&engine, Case::PiecewiseFriction, 0.02, 99).unwrap().remove(0);
    let hf = write_csv(&dir, "held.csv", &held);
    let plot = dir.join("fit.svg");
    let mut args: Vec<&str> = vec!["identify"];
    args.extend(files.iter().map(String::as_str));
    args.extend(["--signals", "z=z,v=v,force=force", "--validate", &hf, "--json", "--plot", plot.to_str().unwrap()]);
    let o = imita(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let j: Value = serde_json::from_str(&stdout(&o)).unwrap();
    let names: Vec<&str> = j["terms"].as_array().unwrap().iter().map(|t| t["name"].as_str().unwrap()).collect();
    assert_eq!(names.len(), 4, "{names:?}");
    assert!(names.contains(&"z") && names.contains(&"z'") && names.contains(&"sign(z')"));
    assert!(names.iter().any(|n| n.starts_with("kink(z; ")));
    for t in j["terms"].as_array().unwrap() {
        assert!(t["coefficient"].is_f64() && t["std_error"].as_f64().unwrap() >= 0.0);
    }
    let fit = j["fit"].as_array().unwrap();
    assert_eq!(fit.len(), 3);
    for f in fit {
        // the noise alone makes about 2% (force) plus what noisy z and z' carry
        assert!(f["relative_error"].as_f64().unwrap() < 0.06, "{f}");
        assert!(f["file"].as_str().unwrap().ends_with(".csv"));
    }
    assert!(j["validation"]["relative_error"].as_f64().unwrap() < 0.06);
    assert_eq!(j["characteristic"]["characteristic"]["kind"], "table");
    assert_eq!(j["characteristic"]["damping_characteristic"]["kind"], "table");
    // paste-ready: the linear terms as the link's stiffness and damping (truth 1e4 N/m and
    // 60 N s/m), every number at 6 significant digits
    let (k, b) = (j["characteristic"]["stiffness"].as_f64().unwrap(), j["characteristic"]["damping"].as_f64().unwrap());
    assert!((k - 1e4).abs() < 0.05 * 1e4 && (b - 60.0).abs() < 0.05 * 60.0, "stiffness {k}, damping {b}");
    let toml = j["toml"].as_str().unwrap();
    assert!(toml.starts_with(&format!("stiffness = {k:.5e}\ndamping = {b:.5e}\n")), "{toml}");
    for n in toml
        .split(|c: char| c == '[' || c == ']' || c == ',' || c == ' ')
        .filter(|w| w.contains('e') && w.parse::<f64>().is_ok())
    {
        assert_eq!(n.split('e').next().unwrap().trim_start_matches('-').len(), 7, "{n}: not 6 significant digits");
    }
    assert!(std::fs::metadata(&plot).unwrap().len() > 1000);
}

#[test]
fn an_identified_characteristic_pasted_into_the_model_reproduces_the_realization() {
    let engine = imita::Engine::new().unwrap();
    let data = identify::synthetic(&engine, Case::PiecewiseFriction, 0.02, 11).unwrap();
    let (_, rep) = engine.identify(&data, None, &IdentifyOptions::default()).unwrap();
    // the same body and drive as the second realization, with the identified link instead of the true one
    let truth = identify::case_model(Case::PiecewiseFriction, 100.0, 11u64.wrapping_mul(7919).wrapping_add(1));
    let start = truth.find("stiffness = 0.0").unwrap();
    let end = truth.find("\n\n[[excitations]]").unwrap();
    let pasted = format!("{}{}{}", &truth[..start], rep.toml.trim_end(), &truth[end..]);
    let a = identify::sample(&engine, "truth", &truth, 12.0, 0.002, 2.0).unwrap();
    let b = identify::sample(&engine, "pasted", &pasted, 12.0, 0.002, 2.0).unwrap();
    let rel = |x: &[f64], y: &[f64]| {
        let e: f64 = x.iter().zip(y).map(|(a, b)| (a - b).powi(2)).sum();
        let n: f64 = x.iter().map(|a| a * a).sum();
        (e / n).sqrt()
    };
    let (ez, ef) = (rel(&a.z, &b.z), rel(&a.f, &b.f));
    assert!(ez < 0.03 && ef < 0.03, "deformation off by {ez:.4}, force by {ef:.4}\n{}", rep.toml);
}

#[test]
fn bad_realizations_are_refused_with_file_line_and_column() {
    let dir = fresh_dir("identify-bad");
    let good = dir.join("a.csv");
    let mut s = String::from("t,z,v,force\n");
    for i in 0..100 {
        s.push_str(&format!("{i},0.1,0.2,0.3\n"));
    }
    std::fs::write(&good, &s).unwrap();
    let g = good.to_str().unwrap();
    let o = imita(&["identify", g, "--signals", "z=z,v=speed,force=force"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("v=speed: no such column; the columns are: t, z, v, force"), "{}", stderr(&o));
    let bad = dir.join("b.csv");
    std::fs::write(&bad, "t,z,v,force\n0,1,2,3\n1,1,x,3\n").unwrap();
    let o = imita(&["identify", bad.to_str().unwrap(), "--signals", "z=z,v=v,force=force"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("b.csv:3: column `v`: `x` is not a number"), "{}", stderr(&o));
    let o = imita(&["identify", g, "--signals", "z=z,v=v"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("force=COL"), "{}", stderr(&o));
    let o = imita(&["identify", g, "--signals", "z=z,v=v,force=force", "--bank", "nosuch"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("nosuch"), "{}", stderr(&o));
    assert!(!stderr(&o).contains("panicked"));
}

#[test]
fn smoothing_wider_than_the_record_and_a_slow_band_that_drops_everything_are_refused() {
    let dir = fresh_dir("identify-range");
    let f = dir.join("r.csv");
    let mut s = String::from("t,z,v,force\n");
    for i in 0..400 {
        let t = i as f64 * 0.01;
        // a little deterministic roughness, so the rate has a noise level
        let wiggle = 1e-3 * ((i * 7919) % 13) as f64;
        s.push_str(&format!("{t},{},{},{}\n", t.sin(), t.cos() + wiggle, 2.0 * t.sin()));
    }
    std::fs::write(&f, &s).unwrap();
    let f = f.to_str().unwrap();
    let o = imita(&["identify", f, "--signals", "z=z,v=v,force=force", "--smooth", "100000"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--smooth 100000") && stderr(&o).contains("has 400"), "{}", stderr(&o));
    let o = imita(&["identify", f, "--signals", "z=z,v=v,force=force", "--slow-band", "1e308"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--slow-band") && stderr(&o).contains("leaves 0 of 400"), "{}", stderr(&o));
}
