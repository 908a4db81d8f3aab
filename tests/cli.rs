//! The real binary, driven as a user would: the shipped example, JSON
//! contracts, and every kind of bad input (clear message, exit status 2).

use crate::common;
use common::{imita, stderr, stdout, temp_file};

const EXAMPLE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/crumbling/model.toml");

#[test]
fn eigen_json_of_the_shipped_example_reproduces_table_4() {
    let o = imita(&["eigen", EXAMPLE, "--json", "--omega", "70"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let modes = v["modes"].as_array().unwrap();
    assert_eq!(modes.len(), 3);
    // Table 4, optimum 1: (mu, nu, nu/omega)
    let table = [(0.049, 2.2, 0.03), (1.76, 63.4, 0.905), (3.55, 86.0, 1.23)];
    for (m, (mu, nu, r)) in modes.iter().zip(table) {
        assert!((m["mu"].as_f64().unwrap() - mu).abs() < 0.006, "{m}");
        assert!((m["nu"].as_f64().unwrap() - nu).abs() < 0.06, "{m}");
        assert!((m["nu_over_omega"].as_f64().unwrap() - r).abs() < 0.006, "{m}");
        let f = m["frequency_hz"].as_f64().unwrap();
        assert!((f - m["nu"].as_f64().unwrap() / (2.0 * std::f64::consts::PI)).abs() < 1e-12);
        assert!(m["damping_ratio"].as_f64().unwrap() > 0.0);
    }
    let nus: Vec<f64> = modes.iter().map(|m| m["nu"].as_f64().unwrap()).collect();
    assert!(nus.windows(2).all(|w| w[0] <= w[1]), "sorted by nu: {nus:?}");
}

#[test]
fn eigen_text_output_and_shapes() {
    let o = imita(&["eigen", EXAMPLE, "--shapes"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let s = stdout(&o);
    assert!(s.contains("86.005") && s.contains("shape 1:") && s.contains("m3.x"), "{s}");
}

#[test]
fn check_prints_coordinates_and_features() {
    let o = imita(&["check", EXAMPLE]);
    assert!(o.status.success(), "{}", stderr(&o));
    let s = stdout(&o);
    assert!(s.contains("m1.x, m2.x, m3.x"), "{s}");
    assert!(s.contains("n = 3, n_h = 1, n_p = 2"), "{s}");
    let j = imita(&["check", EXAMPLE, "--json"]);
    let v: serde_json::Value = serde_json::from_str(&stdout(&j)).unwrap();
    assert_eq!(v["features"]["n"], 3);
}

#[test]
fn methods_json_lists_every_kind_with_origin() {
    let o = imita(&["methods", "--json"]);
    assert!(o.status.success());
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let list = v["methods"].as_array().unwrap();
    for (name, kind) in [
        ("state-space", "eigen"),
        ("classical", "eigen"),
        ("faer", "linalg"),
        ("nalgebra", "linalg"),
        ("piecewise", "link-law"),
        ("impact", "link-law"),
        ("white", "excitation-law"),
    ] {
        let m = list.iter().find(|m| m["name"] == name).unwrap_or_else(|| panic!("{name} missing"));
        assert_eq!(m["kind"], kind);
        assert!(m["origin"].as_str().unwrap().starts_with("built-in"));
    }
}

#[test]
fn a_refused_method_is_a_failed_analysis_with_the_reason() {
    let o = imita(&["eigen", EXAMPLE, "--method", "classical"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("damping is not classical"), "{}", stderr(&o));
}

#[test]
fn an_unknown_method_or_searcher_name_is_bad_input_with_the_registered_names() {
    let o = imita(&["eigen", EXAMPLE, "--method", "qz"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("unknown method `qz`") && stderr(&o).contains("state-space"), "{}", stderr(&o));
    let o = imita(&["simulate", EXAMPLE, "--t-end", "1", "--dt", "0.01", "--method", "rk4"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("unknown method `rk4`") && stderr(&o).contains("rk45"), "{}", stderr(&o));
    let o = imita(&["search", "--expr", "x1^2", "--bounds", "-1:1", "--searcher", "globx"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("unknown method `globx`") && stderr(&o).contains("globex"), "{}", stderr(&o));
}

#[test]
fn output_into_a_closed_pipe_ends_quietly() {
    use std::io::Read;
    // far more output than a pipe holds (about 2 MB of JSON), into a pipe closed at once:
    // the write fails for sure, where a small output might fit before the close
    let mut child = common::command()
        .args(["simulate", EXAMPLE, "--t-end", "30", "--dt", "0.0005", "--json"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let mut err = String::new();
    child.stderr.take().unwrap().read_to_string(&mut err).unwrap();
    let status = child.wait().unwrap();
    assert!(!err.contains("panicked") && !err.contains("Broken pipe"), "{err}");
    assert_ne!(status.code(), Some(101), "a panic's status");
    assert!(!status.success(), "the whole output was written into a closed pipe?");
}

#[test]
fn counts_take_scientific_notation_and_negative_values_get_a_message_about_the_value() {
    let o = imita(&["search", "--expr", "x1^2", "--bounds", "-1:1", "--max-evals", "1e3", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["evaluations"], 1000);
    let o = imita(&["search", "--expr", "x1^2", "--bounds", "-1:1", "--max-evals", "1.5"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("expected a whole number"), "{}", stderr(&o));
    let o = imita(&["simulate", EXAMPLE, "--t-end", "-1", "--dt", "0.01"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--t-end: expected a positive finite time, found -1"), "{}", stderr(&o));
}

const BASE: &str = r#"[model]
name = "base"
structure = "chain"

[[bodies]]
name = "m1"
mass = 10.0

[[bodies]]
name = "m2"
mass = 5.0

[[links]]
name = "k1"
bodies = ["m1", "ground"]
stiffness = 1000.0
damping = 2.0

[[links]]
name = "k2"
bodies = ["m2", "m1"]
stiffness = 500.0
"#;

/// Each bad model: (what it guards, model text, pieces the message must hold).
fn bad_cases() -> Vec<(&'static str, String, Vec<&'static str>)> {
    let planar_head =
        "[model]\nname = \"p\"\nstructure = \"planar\"\n[[bodies]]\nname = \"b\"\nmass = 1.0\ninertia = 2.0\n";
    vec![
        ("malformed_toml", BASE.replace("[[links]]\nname = \"k2\"", "[[links]\nname = \"k2\""), vec!["malformed TOML", ":19:"]),
        ("unknown_key", BASE.replace("mass = 5.0", "mass = 5.0\nmasss = 1.0"), vec![":12:1", "unknown key `bodies.m2.masss`", "expected one of: name, mass, position"]),
        ("unknown_body", BASE.replace("bodies = [\"m2\", \"m1\"]", "bodies = [\"m2\", \"m9\"]"), vec![":21:", "links.k2.bodies[1]", "unknown body \"m9\""]),
        ("duplicate_body", BASE.replace("name = \"m2\"", "name = \"m1\""), vec![":10:", "duplicate body name \"m1\""]),
        ("duplicate_link", BASE.replace("name = \"k2\"", "name = \"k1\""), vec!["duplicate link name \"k1\""]),
        ("link_to_itself", BASE.replace("bodies = [\"m2\", \"m1\"]", "bodies = [\"m2\", \"m2\"]"), vec!["links.k2.bodies", "to itself"]),
        ("zero_mass", BASE.replace("mass = 5.0", "mass = 0.0"), vec![":11:", "bodies.m2.mass", "positive finite mass"]),
        ("negative_mass", BASE.replace("mass = 5.0", "mass = -5.0"), vec!["bodies.m2.mass", "found -5"]),
        ("nan_mass", BASE.replace("mass = 5.0", "mass = nan"), vec!["bodies.m2.mass", "found NaN"]),
        ("inf_mass", BASE.replace("mass = 5.0", "mass = inf"), vec!["bodies.m2.mass", "found inf"]),
        ("mass_not_a_number", BASE.replace("mass = 5.0", "mass = \"heavy\""), vec!["bodies.m2.mass", "expected a number, found a string"]),
        ("negative_stiffness", BASE.replace("stiffness = 500.0", "stiffness = -500.0"), vec!["links.k2.stiffness", "non-negative"]),
        ("unknown_structure", BASE.replace("\"chain\"", "\"circular\""), vec![":3:", "model.structure", "\"chain\", \"planar\" or \"spatial\""]),
        ("no_bodies", "[model]\nname = \"x\"\nstructure = \"chain\"\n".to_string(), vec!["missing key `bodies`"]),
        ("unknown_law", BASE.replace("stiffness = 500.0", "stiffness = 500.0\ncharacteristic = { kind = \"quintic\" }"), vec!["links.k2.characteristic.kind", "unknown link law \"quintic\"", "piecewise"]),
        ("law_parameter_missing", BASE.replace("stiffness = 500.0", "characteristic = { kind = \"piecewise\", stiffness = [1.0, 2.0] }"), vec!["links.k2.characteristic.switch", "missing key"]),
        ("restitution_out_of_range", BASE.replace("stiffness = 500.0", "characteristic = { kind = \"impact\", gap = 0.01, restitution = 1.5 }"), vec!["links.k2.characteristic.restitution", "[0, 1]"]),
        ("random_with_two_laws", format!("{BASE}[[excitations]]\nname = \"n\"\nkind = \"random\"\nbody = \"m1\"\nwhite = {{ intensity = 1.0 }}\ncorrelation = {{ variance = 1.0, alpha = 1.0 }}\n"), vec!["exactly one of", "correlation, white"]),
        ("road_on_a_body", format!("{BASE}[[excitations]]\nname = \"r\"\nkind = \"random\"\nbody = \"m1\"\nroad = {{ D = 1e-6, u = 2.0, velocity = 10.0, wavelength = 40.0 }}\n"), vec!["kinematic", "ground `link`"]),
        ("kinematic_on_a_body_link", format!("{BASE}[[excitations]]\nname = \"r\"\nkind = \"polyharmonic\"\nlink = \"k2\"\nharmonics = [{{ amplitude = 0.01, frequency = 3.0 }}]\n"), vec!["excitations.r.link", "not attached to ground"]),
        ("output_of_unknown_link", format!("{BASE}[[outputs]]\nname = \"f\"\nkind = \"force\"\nlink = \"k7\"\n"), vec!["outputs.f.link", "unknown link \"k7\""]),
        ("wrong_vector_length", format!("{planar_head}[[links]]\nname = \"s\"\nbodies = [\"b\", \"ground\"]\nat = [0.0, 0.0]\nstiffness = [1.0, 2.0, 3.0]\n"), vec!["links.s.stiffness", "array of 2 numbers, found 3"]),
        ("scalar_stiffness_in_planar", format!("{planar_head}[[links]]\nname = \"s\"\nbodies = [\"b\", \"ground\"]\nat = [0.0, 0.0]\nstiffness = 1.0\n"), vec!["links.s.stiffness", "one per global axis (x, y)"]),
        ("missing_at_in_planar", format!("{planar_head}[[links]]\nname = \"s\"\nbodies = [\"b\", \"ground\"]\nstiffness = [1.0, 1.0]\n"), vec!["missing key `links.s.at`"]),
        ("singular_mass_matrix", planar_head.replace("inertia = 2.0", "inertia = 0.0"), vec!["bodies.b.inertia", "positive finite Izz"]),
        ("missing_inertia_in_planar", planar_head.replace("inertia = 2.0\n", ""), vec!["missing key `bodies.b.inertia`"]),
        ("inertia_not_positive_definite", "[model]\nname = \"s\"\nstructure = \"spatial\"\n[[bodies]]\nname = \"b\"\nmass = 1.0\ninertia = [[1.0, 2.0, 0.0], [2.0, 1.0, 0.0], [0.0, 0.0, 1.0]]\n".to_string(), vec![":7:", "bodies.b.inertia", "not positive definite"]),
        ("inertia_not_symmetric", "[model]\nname = \"s\"\nstructure = \"spatial\"\n[[bodies]]\nname = \"b\"\nmass = 1.0\ninertia = [[1.0, 0.1, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]\n".to_string(), vec!["bodies.b.inertia", "symmetric"]),
        ("inertia_in_chain", BASE.replace("mass = 5.0", "mass = 5.0\ninertia = 1.0"), vec!["unknown key `bodies.m2.inertia`"]),
    ]
}

#[test]
fn bad_models_get_located_errors_and_exit_status_2() {
    for (what, text, pieces) in bad_cases() {
        let p = temp_file(&format!("{what}.toml"), &text);
        for cmd in ["check", "eigen"] {
            let o = imita(&[cmd, &p]);
            let err = stderr(&o);
            assert_eq!(o.status.code(), Some(2), "{what} ({cmd}): {err}");
            assert!(err.contains(&format!("{what}.toml:")), "{what}: no file in {err}");
            for piece in &pieces {
                assert!(err.contains(piece), "{what}: `{piece}` not in: {err}");
            }
            assert!(!err.contains("panicked") && !err.contains("backtrace"), "{what}: {err}");
        }
    }
}

#[test]
fn missing_file_and_bad_arguments_exit_2() {
    let o = imita(&["eigen", "/nonexistent/model.toml"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("/nonexistent/model.toml: cannot read"), "{}", stderr(&o));
    let o = imita(&["eigen", EXAMPLE, "--omega=-3"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--omega"));
    let o = imita(&["frobnicate"]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn unattached_body_is_a_warning_and_eigen_still_works() {
    let text = format!("{BASE}[[bodies]]\nname = \"loose\"\nmass = 1.0\n");
    // bodies after links are fine in TOML (arrays of tables may interleave)
    let p = temp_file("loose.toml", &text);
    let o = imita(&["check", &p]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("body \"loose\" is attached to nothing"));
    let o = imita(&["eigen", &p, "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert!(v["modes"].as_array().unwrap().iter().any(|m| m["damping_ratio"].is_null()));
}

#[test]
fn expressions_take_scientific_literals_and_bad_ones_are_located() {
    let o = imita(&["search", "--expr", "2e3*x1^2", "--bounds", "-1:1", "--max-evals", "200", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = imita(&["search", "--expr", "x1^2 +* 3", "--bounds", "-1:1"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("column 7") && !stderr(&o).contains("Operator {"), "{}", stderr(&o));
    let o = imita(&["search", "--expr", "x1^2", "--bounds", "-1:1,0:1"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("does not use x2"), "{}", stderr(&o));
    let o = imita(&["search", "--expr", "x1/0", "--bounds", "-1:1", "--max-evals", "100"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("every one of the 100 points tried was undefined"), "{}", stderr(&o));
}

#[test]
fn every_searcher_setting_is_checked_against_its_range() {
    for (set, needle) in [
        ("a=-1", "setting `a` must lie in (0, 10], found -1"),
        ("subregions=1", "setting `subregions` must be 0 (automatic) or at least 2"),
        ("polisher=7", "setting `polisher` must lie in [0, 3], found 7"),
        ("penalty=0.6", "setting `penalty` must lie in [0, 0.5], found 0.6"),
        ("points=2.5", "setting `points` needs a whole number >= 0, found 2.5"),
        ("precision=0", "setting `precision` must lie in (0, 1], found 0"),
        ("bogus=1", "no setting `bogus`; settings: a, b,"),
    ] {
        let o = imita(&["--no-db", "search", "--function", "branin", "--max-evals", "50", "--set", set]);
        assert_eq!(o.status.code(), Some(2), "--set {set}: {}", stderr(&o));
        assert!(stderr(&o).contains(needle), "--set {set}: {}", stderr(&o));
    }
    let o = imita(&[
        "--no-db",
        "search",
        "--function",
        "branin",
        "--max-evals",
        "50",
        "--searcher",
        "supex",
        "--set",
        "step=0",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("setting `step` must lie in (0, 1], found 0"), "{}", stderr(&o));
    // 0 is documented as "by dimension" for points and subregions
    let o = imita(&["--no-db", "search", "--function", "branin", "--max-evals", "50", "--set", "points=0"]);
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn a_dense_analysis_above_order_4000_is_refused_with_its_cost_unless_large() {
    // a chain of 2001 bodies: state order 4002 (a 5000-body chain's eigen once ran past 60 s at 1 GB, silent)
    let mut m = String::from("[model]\nname = \"long chain\"\nstructure = \"chain\"\n");
    for i in 0..2001 {
        m.push_str(&format!("[[bodies]]\nname = \"b{i}\"\nmass = 1.0\n"));
    }
    for i in 0..2001 {
        let other = if i == 0 { "ground".to_string() } else { format!("b{}", i - 1) };
        m.push_str(&format!(
            "[[links]]\nname = \"k{i}\"\nbodies = [\"b{i}\", \"{other}\"]\nstiffness = 1.0e3\ndamping = 1.0\n"
        ));
    }
    let model = temp_file("long-chain.toml", &m);
    for cmd in ["eigen", "random"] {
        let t0 = std::time::Instant::now();
        let o = imita(&["--no-db", cmd, &model]);
        assert_eq!(o.status.code(), Some(2), "{cmd}: {}", stderr(&o));
        let e = stderr(&o);
        assert!(
            e.contains(&format!("{cmd}: the model has 2001 coordinates, a dense state matrix of order 4002"))
                && e.contains("GB")
                && e.contains("give --large to run it"),
            "{e}"
        );
        assert!(t0.elapsed().as_secs() < 20, "refused up front");
    }
}
