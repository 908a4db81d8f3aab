//! The dialog's re-scoring (issue 19): every stored point of a run scored again under new
//! binding intervals from its state variables, no simulation. The power unit's task
//! (18 design variables, its constraints and minimized quantities, 40-odd state
//! variables) with 100 000 stored points whose state values are drawn (seeded) around
//! the task's bounds and intervals, so that every part of F is exercised.
//!
//! Run: `cargo bench --bench rescore` (the target: at most 50 ms for `rescore`).

use criterion::{criterion_group, criterion_main, Criterion};
use imita::registry::{RawPoint, RunMeta};
use imita::task::objective::Scorer;
use imita::task::rebind::{rescore, StoredPoints};
use imita::task::run::Stored;
use rand::{Rng, SeedableRng};

const POINTS: usize = 100_000;

fn bench(c: &mut Criterion) {
    let engine = imita::Engine::with_options(&imita::EngineOptions::default()).unwrap();
    let task = engine.load_task("examples/power-unit/task.toml").unwrap();
    let names = task.states.clone();
    // each state variable's typical size: the bound or interval it meets, else 1
    let scale = |n: &str| -> f64 {
        let c = task.constraints.iter().find(|c| c.state == n).map(|c| if c.max.is_finite() { c.max } else { c.min });
        let m = task.minimized().iter().find(|m| m.side.state == n).map(|m| m.binding[1]);
        c.or(m).filter(|v| v.is_finite() && *v != 0.0).unwrap_or(1.0).abs()
    };
    let scales: Vec<f64> = names.iter().map(|n| scale(n)).collect();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(19);
    let raw: Vec<RawPoint> = (0..POINTS)
        .map(|i| RawPoint {
            seq: i as u64,
            series: i / 100 + 1,
            x: task.variables.iter().map(|v| rng.random_range(v.min..v.max)).collect(),
            state: scales.iter().map(|s| s * rng.random_range(0.0..2.0)).collect(),
            f1: 0.0,
            f2: 0.0,
            f3: 0.0,
            failure: (i % 997 == 0).then(|| "a failed simulation".to_string()),
        })
        .collect();
    let points = StoredPoints::new(names, raw);
    let scorer = Scorer::new(&task).unwrap();
    let changes: Vec<(String, [f64; 2])> = task
        .minimized()
        .iter()
        .map(|m| (m.name.clone(), [m.binding[0], 0.5 * (m.binding[0] + m.binding[1])]))
        .collect();
    let bindings = changes.iter().cloned().collect();
    let mut g = c.benchmark_group("rescore");
    g.sample_size(20);
    g.bench_function("rescore 100000 stored points (power unit) under new binding intervals", |b| {
        b.iter(|| assert_eq!(rescore(&task, &scorer, &points, &bindings).len(), POINTS))
    });
    let meta = RunMeta {
        id: "bench".into(),
        task_file: task.file.clone(),
        task_hash: String::new(),
        model_hash: String::new(),
        model_file: task.template.file.clone(),
        created: 0,
        evaluations: POINTS,
        series: POINTS / 100,
        step: 3,
        status: "budget".into(),
        checkpoint: String::new(),
        bindings: Default::default(),
        rebinds: 0,
        extremes: String::new(),
    };
    let stored = Stored { meta, task: task.clone() };
    g.bench_function("the dashboard's preview of 100000 points: rescore, re-ranked searcher, best list", |b| {
        b.iter(|| assert!(!engine.rebound(&stored, &points, &changes).unwrap().0.best.is_empty()))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
