//! The results database: reading back a run of 100 000 points (as `show` reads
//! them, and as `export` reads and writes them), and writing a series of 100
//! points in one transaction.
//! 18 design variables and 40 state variables per point, as the power unit has.
//!
//! Run: `cargo bench --bench results`

use std::collections::BTreeMap;

use criterion::{criterion_group, criterion_main, Criterion};
use imita::registry::{PointRow, Results, RunMeta};

fn meta(id: &str, evaluations: usize) -> RunMeta {
    RunMeta {
        id: id.into(),
        task_file: "task.toml".into(),
        task_hash: "0".into(),
        model_hash: "0".into(),
        model_file: "model.toml".into(),
        created: 0,
        evaluations,
        series: evaluations / 100,
        step: 3,
        status: "running".into(),
        checkpoint: "{}".into(),
        bindings: BTreeMap::new(),
        rebinds: 0,
        extremes: String::new(),
    }
}

fn row(seq: u64) -> PointRow {
    let s = seq as f64;
    PointRow {
        seq,
        series: (seq / 100) as usize + 1,
        x: (0..18).map(|i| 1e4 * (1.0 + i as f64) + s * 0.37).collect(),
        state: (0..40).map(|i| (format!("run.output_{i}.swing"), 1e-3 * (s + i as f64).sin())).collect(),
        f1: 0.0,
        f2: 0.0,
        f3: 0.4 + 1e-6 * s,
        failure: None,
    }
}

fn bench(c: &mut Criterion) {
    let path = std::env::temp_dir().join(format!("imita-bench-results-{}.sqlite", std::process::id()));
    let _ = std::fs::remove_file(&path);
    let db = Results::open(&path).unwrap();
    for s in 0..1000u64 {
        let rows: Vec<PointRow> = (0..100).map(|k| row(s * 100 + k)).collect();
        db.commit_series(&meta("big", ((s + 1) * 100) as usize), &rows).unwrap();
    }
    let mut g = c.benchmark_group("results");
    g.sample_size(10);
    g.bench_function("read 100000 points", |b| b.iter(|| assert_eq!(db.points("big").unwrap().len(), 100_000)));
    g.bench_function("read 100000 points as stored and write them as CSV (export)", |b| {
        b.iter(|| {
            use std::io::Write;
            let mut out = std::io::BufWriter::with_capacity(1 << 20, Vec::with_capacity(64 << 20));
            let (_, rows) = db.points_raw("big").unwrap();
            for r in &rows {
                let _ = write!(out, "{},{}", r.seq, r.series);
                for x in r.x.iter().chain(&r.state) {
                    let _ = write!(out, ",{x:e}");
                }
                let _ = out.write_all(b"\n");
            }
            out.into_inner().map(|v| v.len()).unwrap_or(0)
        })
    });
    let mut k = 100_000u64;
    g.bench_function("commit a series of 100 points", |b| {
        b.iter(|| {
            let rows: Vec<PointRow> = (0..100).map(|i| row(k + i)).collect();
            k += 100;
            db.commit_series(&meta("big", k as usize), &rows).unwrap();
        })
    });
    g.finish();
    drop(db);
    let _ = std::fs::remove_file(&path);
}

criterion_group!(benches, bench);
criterion_main!(benches);
