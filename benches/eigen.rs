//! Eigen analysis of chains of n = 10, 100, 500 bodies (state matrix of order 2n),
//! on each backend, and with the registry's automatic choice.
//!
//! Run: `cargo bench --bench eigen`

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use imita::{EigenOptions, Engine};

/// A non-classically damped chain of n bodies with varied masses and stiffnesses.
fn chain(n: usize) -> String {
    let mut s = String::from("[model]\nname = \"bench chain\"\nstructure = \"chain\"\n");
    for i in 0..n {
        s += &format!("[[bodies]]\nname = \"b{i}\"\nmass = {}\n", 1.0 + (i % 7) as f64);
    }
    for i in 0..n {
        let other = if i == 0 { "ground".to_string() } else { format!("b{}", i - 1) };
        s += &format!(
            "[[links]]\nname = \"k{i}\"\nbodies = [\"b{i}\", \"{other}\"]\nstiffness = {}\ndamping = {}\n",
            1e4 * (1.0 + (i % 5) as f64),
            if i % 3 == 0 { 5.0 } else { 0.5 }
        );
    }
    s
}

fn bench(c: &mut Criterion) {
    let engine = Engine::new().unwrap();
    let mut g = c.benchmark_group("eigen");
    g.sample_size(10);
    for n in [10usize, 100, 500] {
        let model = engine.parse_model("chain.toml", &chain(n)).unwrap();
        for linalg in ["nalgebra", "faer", "auto"] {
            if linalg == "nalgebra" && n > 100 {
                continue; // minutes per run at order 1000: the selector never picks it there
            }
            let opts = EigenOptions {
                method: Some("state-space".into()),
                linalg: (linalg != "auto").then(|| linalg.to_string()),
                shapes: false,
            };
            g.bench_with_input(BenchmarkId::new(linalg, n), &n, |b, _| b.iter(|| engine.eigen(&model, &opts).unwrap()));
        }
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
