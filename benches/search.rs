//! Searcher overhead and parallel speed-up.
//!
//! - `overhead/<searcher>/m20`: a whole search of 20 000 trial points in
//!   m = 20 with a trivial objective; criterion's throughput is trial points
//!   per second, so the overhead per trial point is its inverse.
//! - `speedup/globex/threads{1,2}`: the seed's function (m = 4) made to cost
//!   1 ms per evaluation (busy wait), 600 evaluations, on 1 and 2 threads.
//!
//! Run: `cargo bench --bench search`

use std::ops::ControlFlow;
use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use imita::core::search::{drive, DriveOptions};
use imita::core::Bounds;
use imita::Engine;

fn bench(c: &mut Criterion) {
    let engine = Engine::new().unwrap();
    let mut g = c.benchmark_group("overhead");
    g.sample_size(10);
    let evals = 20_000usize;
    g.throughput(Throughput::Elements(evals as u64));
    let bounds = Bounds { lower: vec![-1.0; 20], upper: vec![1.0; 20] };
    let trivial = |x: &[f64]| -> Result<f64, String> { Ok(x[0]) };
    for name in ["globex", "lptau", "random"] {
        let searcher = engine.registry().searcher(name).unwrap();
        g.bench_with_input(BenchmarkId::new(name, "m20"), &name, |b, _| {
            b.iter(|| {
                let mut s = searcher.start(&bounds, 1, 0).unwrap();
                let opts = DriveOptions { max_evals: evals, threads: Some(1) };
                drive(name, s.as_mut(), &trivial, &opts, (0, 0), &mut |_| ControlFlow::Continue(()), None).unwrap()
            })
        });
    }
    g.finish();

    let mut g = c.benchmark_group("speedup");
    g.sample_size(10);
    let bounds = Bounds { lower: vec![-10.0; 4], upper: vec![10.0; 4] };
    let costly = |x: &[f64]| -> Result<f64, String> {
        let start = Instant::now();
        while start.elapsed() < Duration::from_millis(1) {
            std::hint::spin_loop();
        }
        let s: f64 = x.iter().enumerate().map(|(i, v)| v * v - (i + 1) as f64 * v).sum();
        Ok(s + 40.0 * x.iter().map(|v| v.sin()).product::<f64>())
    };
    let searcher = engine.registry().searcher("globex").unwrap();
    for threads in [1usize, 2] {
        g.bench_with_input(BenchmarkId::new("globex", format!("threads{threads}")), &threads, |b, &t| {
            b.iter(|| {
                let mut s = searcher.start(&bounds, 1, 0).unwrap();
                let opts = DriveOptions { max_evals: 600, threads: Some(t) };
                drive("globex", s.as_mut(), &costly, &opts, (0, 0), &mut |_| ControlFlow::Continue(()), None).unwrap()
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
