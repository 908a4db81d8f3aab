//! Eigen analyses at an edge of the QR algorithm: chains of critically damped bodies,
//! weakly coupled, where every eigenvalue is one of a nearly defective pair. faer's
//! multishift QR looped without end on such chains (the sort of its deflation window's
//! 2x2 blocks never ended; imita's copy of that QR, `plugins/linalg/src/qr`, bounds it);
//! each backend runs here in a process of its own, under a time limit, as a user would
//! run it.

use crate::common;

use common::{command, relative_singularity, temp_file};
use imita::core::C64;
use imita::Engine;
use std::time::{Duration, Instant};

/// A chain of `bodies` bodies, each critically damped on the ground ($c = 2\sqrt{k m}$)
/// and tied to its neighbour by a spring of `coupling` times its ground stiffness.
fn critical_chain(bodies: usize, coupling: f64) -> String {
    let mut s = String::from("[model]\nname = \"critical chain\"\nstructure = \"chain\"\n");
    for i in 0..bodies {
        s += &format!("[[bodies]]\nname = \"b{i}\"\nmass = {}\n", (i % 5 + 1) as f64);
    }
    for i in 0..bodies {
        let (m, k) = ((i % 5 + 1) as f64, [1e4, 2e4, 3e4][i % 3]);
        s += &format!(
            "[[links]]\nname = \"g{i}\"\nbodies = [\"b{i}\", \"ground\"]\nstiffness = {k}\ndamping = {}\n",
            2.0 * (k * m).sqrt()
        );
        if i > 0 {
            s += &format!(
                "[[links]]\nname = \"k{i}\"\nbodies = [\"b{i}\", \"b{}\"]\nstiffness = {}\n",
                i - 1,
                coupling * k
            );
        }
    }
    s
}

/// `imita eigen --json` of `model` with backend `linalg`, killed (a failure) past `limit`.
fn eigenvalues_within(model: &str, linalg: &str, limit: Duration) -> Vec<C64> {
    let mut child = command()
        .args(["eigen", model, "--json", "--no-db", "--linalg", linalg])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("run imita");
    let start = Instant::now();
    while child.try_wait().expect("wait for imita").is_none() {
        if start.elapsed() > limit {
            let _ = child.kill();
            panic!("imita eigen --linalg {linalg} did not finish in {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success(), "{linalg}: {}", String::from_utf8_lossy(&out.stderr));
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let modes = json["modes"].as_array().expect("modes");
    let mut values = vec![];
    for m in modes {
        let (mu, nu) = (m["mu"].as_f64().unwrap(), m["nu"].as_f64().unwrap());
        values.push(C64::new(-mu, nu));
        values.push(C64::new(-mu, -nu));
    }
    values
}

/// The largest distance from a value of `a` to the nearest of `b`, relative to its size.
fn farthest(a: &[C64], b: &[C64]) -> f64 {
    a.iter().map(|x| b.iter().map(|y| (x - y).norm()).fold(f64::INFINITY, f64::min) / x.norm()).fold(0.0, f64::max)
}

/// Chains of 100 and 200 bodies (state orders 200 and 400) on which faer's QR did not end
/// in 300 s and 20 s: every backend finishes (faer by giving its deflation window up past
/// a deadline), the backends agree to 1e-9, and each eigenvalue makes
/// $\lambda^2 A + \lambda B + C$ singular to 1e-10 of the size of its terms.
#[test]
fn weakly_coupled_critically_damped_chains_get_their_eigenvalues_with_every_backend() {
    let e = Engine::new().unwrap();
    let backends: Vec<String> = e.registry().linalg_backends().into_iter().map(|(m, _)| m.name).collect();
    assert!(backends.iter().any(|n| n == "faer"), "{backends:?}");
    for (bodies, coupling) in [(100usize, 3e-4), (200, 1e-4)] {
        let text = critical_chain(bodies, coupling);
        let path = temp_file(&format!("critical-{bodies}.toml"), &text);
        let found: Vec<(String, Vec<C64>)> =
            backends.iter().map(|b| (b.clone(), eigenvalues_within(&path, b, Duration::from_secs(120)))).collect();
        let (first, reference) = &found[0];
        for (name, values) in &found {
            assert_eq!(values.len(), 2 * bodies, "{bodies} bodies, {name}");
            let gap = farthest(values, reference).max(farthest(reference, values));
            assert!(gap < 1e-9, "{bodies} bodies: {name} and {first} differ by {gap:.2e}");
        }
        if bodies == 100 {
            let sys = e.assemble(&e.parse_model("critical.toml", &text).unwrap()).unwrap();
            for (name, values) in &found {
                for l in values {
                    let s = relative_singularity(&sys.mass, &sys.damping, &sys.stiffness, *l);
                    assert!(s < 1e-10, "{name}: Q({l}) not singular: {s:.2e}");
                }
            }
        }
    }
}
