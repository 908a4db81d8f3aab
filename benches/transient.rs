//! stitching against rk45 at equal accuracy (1e-8 relative to the exact
//! stitched solution) on the piecewise-linear chains of 1, 3 and 10 DOF,
//! 30 s of forced motion sampled every 10 ms. The rk45 tolerances are the
//! loosest that reach 1e-8 (found by `imita compare-transient`).
//!
//! Run: `cargo bench --bench transient`

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use imita::{Engine, TransientOptions, TransientSettings};

fn bench(c: &mut Criterion) {
    let engine = Engine::new().unwrap();
    let mut g = c.benchmark_group("transient");
    g.sample_size(10);
    for (n, rk_tol) in [(1usize, 1e-11), (3, 1e-10), (10, 1e-11)] {
        let path = format!("{}/examples/pwl-chain/chain-{n}.toml", env!("CARGO_MANIFEST_DIR"));
        let model = engine.load_model(&path).unwrap();
        let base = TransientSettings { t_end: 30.0, dt: 0.01, ..Default::default() };
        for (method, tol) in [("stitching", 1e-8), ("rk45", rk_tol)] {
            let opts = TransientOptions {
                method: Some(method.into()),
                settings: TransientSettings { tolerance: tol, ..base },
                progress: None,
            };
            g.bench_with_input(BenchmarkId::new(method, n), &n, |b, _| {
                b.iter(|| engine.simulate(&model, &opts).unwrap())
            });
        }
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
