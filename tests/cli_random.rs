//! `imita random` driven as a user would: the JSON contract, method choice and refusals.

use crate::common;
use common::{imita, temp_file as model};

const TWO: &str = "[model]\nname = \"2dof\"\nstructure = \"chain\"\n[[bodies]]\nname = \"a\"\nmass = 3.0\n[[bodies]]\nname = \"b\"\nmass = 1.0\n[[links]]\nname = \"k1\"\nbodies = [\"a\", \"ground\"]\nstiffness = 300.0\ndamping = 1.5\n[[links]]\nname = \"k2\"\nbodies = [\"b\", \"a\"]\nstiffness = 80.0\ndamping = 0.1\n[[excitations]]\nname = \"f\"\nkind = \"random\"\nbody = \"b\"\ncorrelation = { variance = 2.0, alpha = 1.5, beta = 6.0 }\n[[excitations]]\nname = \"drive\"\nkind = \"polyharmonic\"\nbody = \"a\"\nharmonics = [{ amplitude = 1.0, frequency = 3.0 }]\n[[outputs]]\nname = \"stretch\"\nkind = \"deformation\"\nlink = \"k2\"\n[[outputs]]\nname = \"speed\"\nkind = \"velocity\"\nbody = \"b\"\n";

#[test]
fn random_json_follows_the_contract() {
    let p = model("two.toml", TWO);
    let mut disps = Vec::new();
    for method in ["lyapunov", "correlation", "spectral"] {
        let o = imita(&["random", &p, "--method", method, "--json"]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(v["method"], method);
        assert_eq!(v["coordinates"], serde_json::json!(["a.x", "b.x"]));
        let d: Vec<Vec<f64>> = serde_json::from_value(v["dispersion"].clone()).unwrap();
        assert_eq!((d.len(), d[0].len()), (2, 2));
        assert!((v["rms"]["b.x"].as_f64().unwrap() - d[1][1].sqrt()).abs() < 1e-15);
        // the deformation of k2 is b - a: var = d11 + d00 - 2 d01
        let stretch = (d[0][0] + d[1][1] - 2.0 * d[0][1]).sqrt();
        assert!((v["rms"]["stretch"].as_f64().unwrap() - stretch).abs() < 1e-12 * stretch);
        assert!(v["rms"]["speed"].as_f64().unwrap() > 0.0);
        assert_eq!(v["iterations"], 1);
        assert_eq!(v["ignored"], serde_json::json!(["drive"]));
        disps.push(d);
    }
    for d in &disps[1..] {
        assert!((d[1][1] - disps[0][1][1]).abs() < 1e-6 * disps[0][1][1]);
    }
}

#[test]
fn random_refuses_what_it_cannot_do() {
    let undamped = model("u.toml", &TWO.replace("damping = 1.5\n", "").replace("damping = 0.1\n", ""));
    let o = imita(&["random", &undamped]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("no stationary response: mode 1"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let none = model(
        "n.toml",
        &TWO.replace(
            "kind = \"random\"\nbody = \"b\"\ncorrelation = { variance = 2.0, alpha = 1.5, beta = 6.0 }",
            "kind = \"polyharmonic\"\nbody = \"b\"\nharmonics = [{ amplitude = 1.0, frequency = 2.0 }]",
        ),
    );
    let o = imita(&["random", &none]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("no random excitation"));
    let o = imita(&["random", &model("t.toml", TWO), "--tolerance", "2"]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn random_tau_adds_correlation_functions() {
    let p = model("tau.toml", TWO);
    let o = imita(&["random", &p, "--tau", "0,0.25,1", "--json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["correlation"]["tau"], serde_json::json!([0.0, 0.25, 1.0]));
    let k: Vec<Vec<Vec<f64>>> = serde_json::from_value(v["correlation"]["kqq"].clone()).unwrap();
    let d: Vec<Vec<f64>> = serde_json::from_value(v["dispersion"].clone()).unwrap();
    assert_eq!(k.len(), 3);
    assert!((k[0][1][1] - d[1][1]).abs() < 1e-12 * d[1][1], "K(0) is the dispersion");
    let o = imita(&["random", &p, "--tau", "-1"]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn random_plot_draws_correlation_functions() {
    let p = model("plot.toml", TWO);
    let svg = std::env::temp_dir().join(format!("imita-k-{}.svg", std::process::id()));
    let o = imita(&["random", &p, "--tau", "5", "--plot", svg.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(std::fs::read_to_string(&svg).unwrap().contains("<svg"));
}
