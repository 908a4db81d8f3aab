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

criterion_group!(benches, bench);
criterion_main!(benches);
