//! The linear random-response methods over n (degrees of freedom) and n_h
//! (correlation-type excitations): the measurements behind the registry's
//! priors and the crossovers written in the README.
//!
//! Run: `cargo bench --bench random` (spectral at n = 200 takes some seconds
//! per run: the chain repeats its pattern, so its modes nearly coincide and
//! the Hessenberg frequency response is used)

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use imita::Engine;

fn chain(n: usize, nh: usize) -> String {
    let mut s = String::from("[model]\nname = \"bench\"\nstructure = \"chain\"\n");
    for i in 0..n {
        s += &format!("[[bodies]]\nname = \"b{i}\"\nmass = {}\n", 1.0 + (i % 5) as f64);
    }
    for i in 0..n {
        let other = if i == 0 { "ground".to_string() } else { format!("b{}", i - 1) };
        s += &format!(
            "[[links]]\nname = \"k{i}\"\nbodies = [\"b{i}\", \"{other}\"]\nstiffness = {}\ndamping = {}\n",
            1e4 * (1.0 + (i % 3) as f64),
            2.0 + (i % 4) as f64
        );
    }
    for h in 0..nh {
        s += &format!("[[excitations]]\nname = \"x{h}\"\nkind = \"random\"\nbody = \"b{}\"\ncorrelation = {{ variance = 1.0, alpha = {}, beta = {} }}\n", (h * 7) % n, 1.0 + h as f64, 5.0 + 3.0 * h as f64);
    }
    s
}

fn bench(c: &mut Criterion) {
    let engine = Engine::new().unwrap();
    let mut g = c.benchmark_group("random");
    g.sample_size(10);
    for n in [2usize, 10, 50, 200] {
        for nh in [1usize, 10] {
            let model = engine.parse_model("bench.toml", &chain(n, nh)).unwrap();
            for method in ["lyapunov", "correlation", "spectral"] {
                g.bench_with_input(BenchmarkId::new(method, format!("n{n}_h{nh}")), &n, |b, _| {
                    b.iter(|| engine.random(&model, Some(method), 1e-8).unwrap())
                });
            }
        }
    }
    g.finish();
}

/// The nonlinear models of `examples/random-nonlinear`, with the exact variance of the
/// first coordinate where the Fokker-Planck density gives it.
const NONLINEAR: [(&str, Option<f64>); 7] = [
    ("dead-zone", Some(1.60823e-3)),
    ("one-sided-stop", Some(3.69826e-3)),
    ("duffing-0.1", Some(3.21056e-2)),
    ("duffing-1", Some(1.83752e-2)),
    ("duffing-10", Some(7.41818e-3)),
    ("chain-clearances", None),
    ("impact", None),
];

/// statlin (iterations and time) and monte-carlo (cost per realization), by criterion;
/// then, once per model, monte-carlo's time to its +-2% interval, printed as a table row.
fn nonlinear(c: &mut Criterion) {
    let engine = Engine::new().unwrap();
    let load = |name: &str| engine.load_model(&format!("examples/random-nonlinear/{name}.toml")).unwrap();
    let mut g = c.benchmark_group("random-nonlinear");
    g.sample_size(10);
    for (name, _) in NONLINEAR {
        let model = load(name);
        if name != "impact" {
            g.bench_function(BenchmarkId::new("statlin", name), |b| {
                b.iter(|| engine.random_with(&model, Some("statlin"), 1e-10, 0.1).unwrap())
            });
        }
        // two realizations, no interval target: half of it is one realization's cost
        g.bench_function(BenchmarkId::new("monte-carlo-2-realizations", name), |b| {
            b.iter(|| engine.random_full(&model, Some("monte-carlo"), 1e-10, 0.1, Some((2, 128, 1))).unwrap())
        });
    }
    g.finish();
    eprintln!(
        "| model | exact variance | statlin (iterations, error) | monte-carlo +- 95% | realizations | time to +-2% |"
    );
    for (name, exact) in NONLINEAR {
        let model = load(name);
        let statlin = match engine.random_with(&model, Some("statlin"), 1e-10, 0.1) {
            Ok((_, s)) => {
                let v = s.dispersion[(0, 0)];
                match exact {
                    Some(x) => format!("{v:.5e} ({}, {:+.1}%)", s.iterations, 100.0 * (v - x) / x),
                    None => format!("{v:.5e} ({})", s.iterations),
                }
            }
            Err(_) => "refused".into(),
        };
        let start = std::time::Instant::now();
        let o = imita::RandomOptions { method: Some("monte-carlo".into()), ..Default::default() };
        let (_, mc) = engine.random_opts(&model, &o).unwrap();
        let took = start.elapsed().as_secs_f64();
        let (v, half) = (mc.dispersion[(0, 0)], mc.confidence.as_ref().unwrap()[(0, 0)]);
        let exact = exact.map(|x| format!("{x:.5e}")).unwrap_or_else(|| "-".into());
        eprintln!("| {name} | {exact} | {statlin} | {v:.5e} +- {half:.2e} | {} | {took:.1} s |", mc.iterations);
    }
}

criterion_group!(benches, bench, nonlinear);
criterion_main!(benches);
