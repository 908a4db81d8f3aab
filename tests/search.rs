//! Searchers through the driver and the binary: the JSON contract, the same
//! results for any thread count, exact resumption from a checkpoint,
//! undefined regions, and bad input.

use crate::common;
use std::ops::ControlFlow;

use common::{imita, stderr, stdout, temp_file};
use imita::core::search::{drive, Checkpoint, DriveOptions, Objective, Outcome};
use imita::core::Bounds;

fn json(args: &[&str]) -> serde_json::Value {
    let o = imita(args);
    assert!(o.status.success(), "{args:?}: {}", stderr(&o));
    serde_json::from_slice(&o.stdout).unwrap_or_else(|e| panic!("{e}: {}", stdout(&o)))
}

#[test]
fn search_json_follows_the_contract_with_distinct_sorted_extremes() {
    let v = json(&["search", "--function", "paper", "--extremes", "4", "--max-evals", "6000", "--seed", "3", "--json"]);
    assert_eq!(v["searcher"], "globex");
    let ex = v["extremes"].as_array().unwrap();
    assert_eq!(ex.len(), 4);
    let f: Vec<f64> = ex.iter().map(|e| e["f"].as_f64().unwrap()).collect();
    assert!(f.windows(2).all(|w| w[0] <= w[1]), "{f:?}");
    for (i, a) in ex.iter().enumerate() {
        for b in &ex[i + 1..] {
            let d = a["x"]
                .as_array()
                .unwrap()
                .iter()
                .zip(b["x"].as_array().unwrap())
                .map(|(p, q)| (p.as_f64().unwrap() - q.as_f64().unwrap()).abs())
                .fold(0.0, f64::max);
            assert!(d > 0.5, "extremes not distinct: {a} {b}");
        }
    }
    assert_eq!(v["best"], ex[0]);
    // the paper's global extreme, X* = [-1.47, 1.54, 1.57, 1.59], f = -42.93
    assert!((f[0] - (-42.93)).abs() < 0.006, "{f:?}");
    let x: Vec<f64> = v["best"]["x"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    for (got, want) in x.iter().zip([-1.47, 1.54, 1.57, 1.59]) {
        assert!((got - want).abs() < 0.006, "{x:?}");
    }
    assert!(v["evaluations"].as_u64().unwrap() <= 6000);
}

#[test]
fn results_are_identical_for_any_thread_count() {
    let run = |t: &str| {
        json(&["search", "--function", "shekel7", "--max-evals", "2000", "--seed", "11", "--threads", t, "--json"])
    };
    assert_eq!(run("1"), run("2"));
}

/// Resume `cp` (through its JSON text) with `searcher` and drive it to the end.
fn finish_from(
    cp: &Checkpoint,
    searcher: &dyn imita::core::Searcher,
    f: Objective<'_>,
    opts: &DriveOptions,
) -> (Checkpoint, Outcome) {
    let cp: Checkpoint = serde_json::from_str(&serde_json::to_string(cp).unwrap()).unwrap();
    let mut s = cp.resume(searcher).unwrap();
    let out =
        drive("globex", s.as_mut(), f, opts, (cp.evaluations, cp.series), &mut |_| ControlFlow::Continue(()), None)
            .unwrap();
    (cp, out)
}

#[test]
fn a_search_resumed_from_a_checkpoint_ends_exactly_where_an_uninterrupted_one_does() {
    let e = imita::Engine::new().unwrap();
    let f = |x: &[f64]| -> Result<f64, String> { Ok(imita_search_paper(x)) };
    let bounds = Bounds { lower: vec![-10.0; 4], upper: vec![10.0; 4] };
    let globex = e.registry().searcher("globex").unwrap();
    let whole = {
        let mut s = globex.start(&bounds, 3, 5).unwrap();
        let opts = DriveOptions { max_evals: 2500, threads: Some(1) };
        drive("globex", s.as_mut(), &f, &opts, (0, 0), &mut |_| ControlFlow::Continue(()), None).unwrap()
    };
    // stop after the 7th series, keeping its checkpoint, then resume from the JSON text
    let mut saved: Option<Checkpoint> = None;
    {
        let mut s = globex.start(&bounds, 3, 5).unwrap();
        let opts = DriveOptions { max_evals: 2500, threads: Some(2) };
        let mut keep = |c: &imita::core::search::Checkpointer<'_>| {
            if c.series == 7 {
                saved = Some(c.checkpoint().unwrap());
            }
        };
        drive(
            "globex",
            s.as_mut(),
            &f,
            &opts,
            (0, 0),
            &mut |r| {
                if r.series == 7 {
                    ControlFlow::Break(())
                } else {
                    ControlFlow::Continue(())
                }
            },
            Some(&mut keep),
        )
        .unwrap();
    }
    let opts = DriveOptions { max_evals: 2500, threads: Some(1) };
    let (cp, resumed) = finish_from(&saved.unwrap(), globex.as_ref(), &f, &opts);
    assert_eq!(resumed.evaluations, whole.evaluations);
    assert_eq!(resumed.series, whole.series);
    assert_eq!(resumed.extremes, whole.extremes);
    // a checkpoint of another searcher is refused
    assert!(cp.resume(e.registry().searcher("supex").unwrap().as_ref()).is_err());
}

fn imita_search_paper(x: &[f64]) -> f64 {
    let s: f64 = x.iter().enumerate().map(|(i, v)| v * v - (i + 1) as f64 * v).sum();
    s + 40.0 * x.iter().map(|v| v.sin()).product::<f64>()
}

#[test]
fn undefined_regions_and_failing_objectives_are_penalties_not_crashes() {
    // ln and sqrt are undefined (NaN) for x1 < 0; (x1 - 2)^2 - ln(x1) has its minimum at 1 + sqrt(6)/2
    for searcher in ["globex", "supex", "random", "lptau"] {
        let v = json(&[
            "search",
            "--expr",
            "(x1 - 2)^2 - ln(x1) + sqrt(x1) * 0",
            "--bounds",
            "-3:5",
            "--searcher",
            searcher,
            "--max-evals",
            "3000",
            "--json",
        ]);
        let x = v["best"]["x"][0].as_f64().unwrap();
        assert!((x - (1.0 + 6f64.sqrt() / 2.0)).abs() < 0.02, "{searcher}: {v}");
    }
    // the library: an objective that errs or panics somewhere
    let e = imita::Engine::new().unwrap();
    let f = |x: &[f64]| -> Result<f64, String> {
        if x[0] > 0.5 {
            return Err("undefined".into());
        }
        if x[1] > 0.8 {
            panic!("objective panicked");
        }
        Ok((x[0] + 0.2).powi(2) + (x[1] - 0.1).powi(2))
    };
    let spec = imita::search::SearchSpec {
        searcher: "globex".into(),
        bounds: Bounds { lower: vec![-1.0, -1.0], upper: vec![1.0, 1.0] },
        max_evals: 2000,
        extremes: 1,
        seed: 0,
        threads: None,
        settings: vec![],
    };
    let out = e.search(&spec, &f, &mut |_| ControlFlow::Continue(())).unwrap();
    assert!((out.extremes[0].x[0] + 0.2).abs() < 1e-3 && (out.extremes[0].x[1] - 0.1).abs() < 1e-3, "{out:?}");
}

/// Minima on the bounds of [-1, 1]^3 in x1 and x2, rippled, inside in x3.
fn bound_minima(x: &[f64]) -> f64 {
    -x[0] - 0.5 * x[1] + 0.3 * (5.0 * x[0]).sin() * (3.0 * x[1]).cos() + (x[2] - 0.3).powi(2)
}

#[test]
fn globex_never_evaluates_a_point_twice() {
    // minima on the bounds: polishers clamp vertices and design points onto
    // them (216 repeated points in 3000 before the searcher answered repeats itself)
    let e = imita::Engine::new().unwrap();
    let seen = std::sync::Mutex::new(std::collections::HashSet::new());
    let repeats = std::sync::atomic::AtomicUsize::new(0);
    let f = |x: &[f64]| -> Result<f64, String> {
        let key: Vec<u64> = x.iter().map(|v| v.to_bits()).collect();
        if !seen.lock().unwrap().insert(key) {
            repeats.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        }
        Ok(bound_minima(x))
    };
    for seed in 0..4 {
        let spec = imita::search::SearchSpec {
            searcher: "globex".into(),
            bounds: Bounds { lower: vec![-1.0; 3], upper: vec![1.0; 3] },
            max_evals: 3000,
            extremes: 2,
            seed,
            threads: None,
            settings: vec![],
        };
        let out = e.search(&spec, &f, &mut |_| ControlFlow::Continue(())).unwrap();
        assert_eq!(out.evaluations, 3000);
        assert_eq!(repeats.swap(0, std::sync::atomic::Ordering::Relaxed), 0, "seed {seed}");
        // each seed's search on its own: another seed may meet the same corner
        seen.lock().unwrap().clear();
    }
}

#[test]
fn globex_resumed_from_any_series_with_sweeps_and_repeats_ends_where_an_uninterrupted_run_does() {
    // minima on the bounds (repeated points answered from the record, which a
    // resumed state rebuilds) and new best extremes (coordinate sweeps under way)
    let e = imita::Engine::new().unwrap();
    let f = |x: &[f64]| -> Result<f64, String> { Ok(bound_minima(x)) };
    let bounds = Bounds { lower: vec![-1.0; 3], upper: vec![1.0; 3] };
    let globex = e.registry().searcher("globex").unwrap();
    let opts = DriveOptions { max_evals: 1500, threads: Some(1) };
    let mut saved: Vec<Checkpoint> = Vec::new();
    let whole = {
        let mut s = globex.start(&bounds, 2, 3).unwrap();
        let mut keep = |c: &imita::core::search::Checkpointer<'_>| {
            if c.series % 3 == 0 {
                saved.push(c.checkpoint().unwrap());
            }
        };
        drive("globex", s.as_mut(), &f, &opts, (0, 0), &mut |_| ControlFlow::Continue(()), Some(&mut keep)).unwrap()
    };
    assert!(saved.len() > 50, "{} checkpoints", saved.len());
    for cp in &saved {
        let (cp, resumed) = finish_from(cp, globex.as_ref(), &f, &opts);
        assert_eq!(
            (resumed.evaluations, resumed.series, &resumed.extremes),
            (whole.evaluations, whole.series, &whole.extremes),
            "resumed after series {}",
            cp.series
        );
    }
}

#[test]
fn a_2d_search_plot_is_written_and_higher_dimensions_are_refused() {
    let svg = temp_file("search.svg", "");
    let o = imita(&["search", "--function", "branin", "--max-evals", "1500", "--plot", &svg]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.contains("<svg") && text.contains("<rect"), "no boxes drawn");
    let o = imita(&["search", "--function", "paper", "--max-evals", "200", "--plot", &svg]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("2-D searches only"));
}

#[test]
fn bad_search_input_exits_2_with_the_reason() {
    for (args, want) in [
        (vec!["search", "--expr", "x1 + y", "--bounds", "0:1"], "unknown variable `y`"),
        (vec!["search", "--expr", "x1", "--bounds", "1:0"], "need finite LO < HI"),
        (vec!["search", "--expr", "x1"], "--expr needs --bounds"),
        (vec!["search", "--function", "nope"], "unknown `nope`"),
        (vec!["search", "--function", "branin", "--dim", "3"], "m = 2 only"),
        (vec!["search", "--function", "paper", "--set", "wiggle=2"], "no setting `wiggle`"),
        (vec!["search", "--function", "paper", "--set", "points=1.5"], "whole number"),
        (vec!["bench-search", "--functions", "branin", "--dim", "3"], "m = 2 only"),
        (vec!["bench-search", "--dim", "0"], "at least 1"),
    ] {
        let o = imita(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(want), "{args:?}: {}", stderr(&o));
    }
    // an unknown searcher is bad input too (issue 22)
    let o = imita(&["search", "--function", "paper", "--searcher", "simplex"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("unknown method `simplex`"), "{}", stderr(&o));
}

#[test]
fn bench_search_json_reports_success_and_evaluations() {
    let v = json(&[
        "bench-search",
        "--functions",
        "branin,camel",
        "--searchers",
        "globex,random",
        "--seeds",
        "3",
        "--max-evals",
        "1500",
        "--json",
    ]);
    let rows = v["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 4);
    let globex_branin = rows.iter().find(|r| r["function"] == "branin" && r["searcher"] == "globex").unwrap();
    assert_eq!(globex_branin["success"].as_f64(), Some(1.0), "{v}");
    assert_eq!(globex_branin["runs"], 3);
    assert_eq!(globex_branin["dim"], 2);
    // --dim: the catalogue's functions of any dimension, at that dimension
    let v =
        json(&["bench-search", "--dim", "7", "--searchers", "random", "--seeds", "1", "--max-evals", "50", "--json"]);
    let rows = v["rows"].as_array().unwrap();
    let names: Vec<&str> = rows.iter().map(|r| r["function"].as_str().unwrap()).collect();
    assert_eq!(names, ["rastrigin", "schwefel", "griewank", "ackley", "rosenbrock"], "{v}");
    assert!(rows.iter().all(|r| r["dim"] == 7), "{v}");
}

#[test]
fn globex_returns_the_papers_four_best_extremes_of_its_function() {
    // seed 001, section 2.1: -42.93, -39.93, -39.09, -36.94 (the bench matches each within 0.006)
    let v = json(&["bench-search", "--functions", "paper", "--searchers", "globex", "--seeds", "20", "--json"]);
    let row = &v["rows"][0];
    assert_eq!(row["success"].as_f64(), Some(1.0), "{v}");
    assert!(row["four_best"].as_f64().unwrap() >= 0.85, "{v}");
    assert!(row["median_evals_to_success"].as_f64().unwrap() <= 1500.0, "{v}");
}

#[test]
fn globex_finds_the_minima_of_rippled_bowls_griewank_and_rastrigin() {
    // the response surface of the planned experiment points to the bowl's centre
    let v = json(&[
        "bench-search",
        "--functions",
        "griewank,rastrigin",
        "--searchers",
        "globex",
        "--seeds",
        "20",
        "--json",
    ]);
    let rows = v["rows"].as_array().unwrap();
    let success = |name: &str| rows.iter().find(|r| r["function"] == name).unwrap()["success"].as_f64().unwrap();
    assert!(success("griewank") >= 0.9, "{v}");
    assert!(success("rastrigin") >= 0.6, "{v}");
}

#[test]
fn globex_sweeps_the_axes_of_an_extreme_so_schwefel_and_rastrigin_are_solved() {
    // their failed runs end one coordinate off (Schwefel -302.5 for 420.97,
    // Rastrigin +-1 for 0); the coordinate sweep through each new best extreme
    // moves it. scipy's differential evolution: 92% at 3003, 78% at 4201
    let v = json(&[
        "bench-search",
        "--functions",
        "schwefel,rastrigin",
        "--searchers",
        "globex",
        "--seeds",
        "20",
        "--json",
    ]);
    let rows = v["rows"].as_array().unwrap();
    for (name, de_median) in [("schwefel", 3003.0), ("rastrigin", 4201.0)] {
        let row = rows.iter().find(|r| r["function"] == name).unwrap();
        assert!(row["success"].as_f64().unwrap() >= 0.95, "{v}");
        assert!(row["median_evals_to_success"].as_f64().unwrap() <= de_median, "{v}");
    }
}

/// The six local minima of the six-hump camel (each polished by BFGS to a gradient of 1e-12).
const CAMEL_MINIMA: [([f64; 2], f64); 6] = [
    ([0.08984201, -0.71265641], -1.031628453489877),
    ([-0.08984202, 0.7126564], -1.0316284534898768),
    ([1.7036067, -0.79608357], -0.21546382438371858),
    ([-1.70360672, 0.79608357], -0.21546382438371992),
    ([1.60710475, 0.56865145], 2.104250310311257),
    ([-1.60710476, -0.56865146], 2.1042503103112566),
];

#[test]
fn every_converged_extreme_of_the_camel_is_one_of_its_six_minima_all_six_in_most_seeds() {
    let engine = imita::Engine::new().unwrap();
    let f = imita::search::test_function(&imita_search::functions::by_name("camel").unwrap());
    let mut converged = Vec::new();
    let mut all_six = 0;
    for seed in 0..50 {
        let spec = imita::search::SearchSpec {
            bounds: Bounds { lower: vec![-3.0, -2.0], upper: vec![3.0, 2.0] },
            extremes: 6,
            max_evals: 5000,
            seed,
            threads: Some(1),
            ..Default::default()
        };
        let out = engine.search(&spec, &f, &mut |_| ControlFlow::Continue(())).unwrap();
        assert_eq!(out.extremes.len(), 6, "seed {seed}");
        let mut n = 0;
        let mut which = std::collections::BTreeSet::new();
        for e in &out.extremes {
            if e.converged {
                let far = |x: &[f64; 2]| (e.x[0] - x[0]).abs().max((e.x[1] - x[1]).abs());
                let k =
                    (0..6).min_by(|&a, &b| far(&CAMEL_MINIMA[a].0).total_cmp(&far(&CAMEL_MINIMA[b].0))).expect("six");
                let (x, fm) = &CAMEL_MINIMA[k];
                which.insert(k);
                assert!((e.f - fm).abs() <= 1e-6, "seed {seed}: {e:?} is no minimum (nearest f {fm})");
                assert!((e.x[0] - x[0]).abs() < 1e-3 && (e.x[1] - x[1]).abs() < 1e-3, "seed {seed}: {e:?} vs {x:?}");
                assert!(e.note.is_none());
                n += 1;
            } else {
                assert!(e.note.as_deref().is_some_and(|n| !n.is_empty()), "seed {seed}: {e:?} says not why");
            }
        }
        converged.push(n);
        all_six += usize::from(which.len() == 6);
    }
    // the two at f = 2.1043 lie above the slopes of the global basins the rounds descend
    // into; the single-linkage starts of the restarts find them (49 of 50 when measured)
    assert!(converged.iter().all(|&n| n >= 4), "converged extremes per seed: {converged:?}");
    assert!(all_six >= 45, "all six minima converged in {all_six} of 50 runs: {converged:?}");
}

#[test]
fn no_converged_extreme_of_a_random_quadratic_with_ripples_has_a_descent_direction() {
    use rand::{Rng, SeedableRng};
    let engine = imita::Engine::new().unwrap();
    for case in 0..24u64 {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(case);
        let m = 2 + (case as usize) % 3;
        let c: Vec<f64> = (0..m).map(|_| rng.random_range(-1.0..1.0)).collect();
        // a positive definite A = L L^T + 0.1 I and ripples a sin(w x_i + p_i)
        let l: Vec<Vec<f64>> = (0..m).map(|_| (0..m).map(|_| rng.random_range(-1.0..1.0)).collect()).collect();
        let a = rng.random_range(0.05..0.5);
        let w: Vec<f64> = (0..m).map(|_| rng.random_range(2.0..8.0)).collect();
        let p: Vec<f64> = (0..m).map(|_| rng.random_range(0.0..6.28)).collect();
        let f = move |x: &[f64]| -> Result<f64, String> {
            let d: Vec<f64> = x.iter().zip(&c).map(|(x, c)| x - c).collect();
            let mut q = 0.1 * d.iter().map(|v| v * v).sum::<f64>();
            for row in &l {
                let r: f64 = row.iter().zip(&d).map(|(a, b)| a * b).sum();
                q += r * r;
            }
            Ok(q + a * x.iter().zip(&w).zip(&p).map(|((x, w), p)| (w * x + p).sin()).sum::<f64>())
        };
        let (lo, hi) = (-2.0, 2.0);
        let spec = imita::search::SearchSpec {
            bounds: Bounds { lower: vec![lo; m], upper: vec![hi; m] },
            extremes: 3,
            max_evals: 3000,
            seed: case,
            threads: Some(1),
            ..Default::default()
        };
        let out = engine.search(&spec, &f, &mut |_| ControlFlow::Continue(())).unwrap();
        let checked = out.extremes.iter().filter(|e| e.converged).count();
        assert!(checked >= 1, "case {case}: no converged extreme in {:?}", out.extremes);
        for e in out.extremes.iter().filter(|e| e.converged) {
            let fx = f(&e.x).unwrap();
            assert_eq!(fx, e.f, "case {case}: the reported value is not the objective's");
            // axis and random directions at steps other than the searcher's own probes
            let mut dirs: Vec<Vec<f64>> =
                (0..m).map(|i| (0..m).map(|j| f64::from(u8::from(i == j))).collect()).collect();
            for _ in 0..2 * m {
                let v: Vec<f64> = (0..m).map(|_| rng.random_range(-1.0..1.0)).collect();
                let n = v.iter().map(|x| x * x).sum::<f64>().sqrt();
                dirs.push(v.iter().map(|x| x / n).collect());
            }
            for h in [3e-5, 3e-4] {
                for d in &dirs {
                    for s in [1.0, -1.0] {
                        let y: Vec<f64> = e.x.iter().zip(d).map(|(x, d)| x + s * h * (hi - lo) * d).collect();
                        if y.iter().any(|v| *v < lo || *v > hi) {
                            continue;
                        }
                        let fy = f(&y).unwrap();
                        assert!(
                            fy >= fx - 1e-12 * (1.0 + fx.abs()),
                            "case {case}: {e:?} descends to {fy} at {y:?} (step {h})"
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn a_rotated_and_shifted_catalogue_function_is_searched_and_benched() {
    let v = json(&[
        "search",
        "--function",
        "rastrigin",
        "--rotate",
        "3",
        "--shift",
        "3",
        "--max-evals",
        "3000",
        "--seed",
        "1",
        "--json",
    ]);
    let t = imita_search::functions::Transformed::new(
        imita_search::functions::by_name("rastrigin").unwrap(),
        4,
        Some(3),
        Some(3),
    )
    .unwrap();
    // the value reported is the moved function's at the point reported
    let x: Vec<f64> = v["best"]["x"].as_array().unwrap().iter().map(|c| c.as_f64().unwrap()).collect();
    assert_eq!(t.eval(&x), v["best"]["f"].as_f64().unwrap());
    let b = json(&[
        "bench-search",
        "--searchers",
        "globex",
        "--functions",
        "ellipsoid",
        "--transformed",
        "--seeds",
        "3",
        "--max-evals",
        "2000",
        "--json",
    ]);
    assert_eq!(b["transformed"], true);
    assert_eq!(b["rows"][0]["function"], "ellipsoid");
    assert!(b["rows"][0]["success"].as_f64().unwrap() > 0.0, "{b}");
    // a function without a known minimizer cannot be moved, nor can an expression
    let o = imita(&["search", "--function", "shekel5", "--rotate", "1"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("minimizer is not known"), "{}", stderr(&o));
    let o = imita(&["search", "--expr", "x1*x1", "--bounds", "-1:1", "--shift", "1"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("move a catalogue --function"), "{}", stderr(&o));
}

/// Without the `coco` feature, `bench-coco` says how to build it (exit 2), never a panic.
#[cfg(not(feature = "coco"))]
#[test]
fn bench_coco_without_the_feature_says_how_to_build_it() {
    let o = common::imita(&["--no-db", "bench-coco", "--dims", "2", "--functions", "1"]);
    assert_eq!(o.status.code(), Some(2), "{}", common::stderr(&o));
    let err = common::stderr(&o);
    assert!(err.contains("--features coco") && err.contains("libclang"), "{err}");
}

/// The evolution strategy's restarts (globex step 9) solve Schaffer's F7 turned off the
/// axes, where the rounds alone isolate one shell of ripples after another: over 10 moved
/// instances at m = 4 and 10 000 evaluations, the default settings succeed in at least 8,
/// the same searcher without restarts (`evolve = 0`) in at most 2 (measured: 10 and 0 of 10;
/// over 50 seeds 100% and 6%).
#[test]
fn globex_restarts_solve_a_rotated_shifted_schaffer_f7_the_rounds_alone_do_not() {
    let rate = |extra: &[&str]| -> f64 {
        let mut args = vec![
            "--no-db",
            "bench-search",
            "--searchers",
            "globex",
            "--functions",
            "schaffer-f7",
            "--dim",
            "4",
            "--transformed",
            "--seeds",
            "10",
            "--max-evals",
            "10000",
            "--json",
        ];
        args.extend_from_slice(extra);
        let b = json(&args);
        b["rows"][0]["success"].as_f64().unwrap()
    };
    let with = rate(&[]);
    let without = rate(&["--set", "evolve=0"]);
    assert!(with >= 0.8, "with restarts: {with}");
    assert!(without <= 0.2, "without restarts: {without}");
}

#[test]
fn single_linkage_starts_find_hartmann6s_global_basin_when_every_search_falls_into_one_local_basin() {
    // seed 6: the first round and a restart of the evolution strategy both end in the basin
    // of -3.2032; only the single-linkage starts of plan points above it (taken since half
    // of the searches have ended in known basins) reach the global minimum, -3.32237
    let v = json(&[
        "--no-db",
        "bench-search",
        "--functions",
        "hartmann6",
        "--searchers",
        "globex",
        "--seeds",
        "50",
        "--json",
    ]);
    let row = &v["rows"][0];
    assert_eq!(row["success"].as_f64(), Some(1.0), "{v}");
    assert!(row["median_evals_to_success"].as_f64().unwrap() <= 400.0, "{v}");
}
