//! The task objective F = F1 + F2 + F3 keeps the seeds' order of levels for
//! violations of any size, and "zero" normalization is the default.

use crate::common;
use std::collections::BTreeMap;

use common::{task_dir, ABSORBER_TASK, TWO_MASS_MODEL};
use imita::task::{Parts, Scorer, Task};

fn task(text: &str) -> Task {
    let file = task_dir("objective", TWO_MASS_MODEL, text);
    let engine = imita::Engine::new().unwrap();
    engine.load_task(&file).unwrap()
}

/// State variables with the pure constraint (modes.f1 in [3, 12]) violated by `d1`, the side
/// constraint of x1 (max 1e-2) by `d2` (0: x1 at `x1`), f2 at 150 (MQN 0.5).
fn state(d1: f64, d2: f64, x1: f64) -> BTreeMap<String, f64> {
    let x1 = if d2 > 0.0 { 1e-2 + d2 } else { x1 };
    [("modes.f1", 12.0 + d1), ("run.x1.swing", x1), ("run.f2.swing", 150.0)]
        .iter()
        .map(|&(k, v)| (k.to_string(), v))
        .chain(
            ["modes.f2", "modes.zeta1", "modes.zeta2", "run.x1.min", "run.x1.max", "run.x1.rms"]
                .iter()
                .map(|k| (k.to_string(), 0.0)),
        )
        .collect()
}

#[test]
fn penalty_levels_keep_their_order_for_violations_from_1e_minus_6_to_1e12() {
    let t = task(ABSORBER_TASK);
    let s = Scorer::new(&t).unwrap();
    let none = BTreeMap::new();
    let f = |d1: f64, d2: f64, x1: f64| s.score(&t, Some(&state(d1, d2, x1)), &none);
    let ds: Vec<f64> = (-6..=12).flat_map(|e| [1.0, 3.0].map(|m| m * 10f64.powi(e))).collect();
    let failed = s.score(&t, None, &none).total();
    // the worst point of each level below: the largest violations of the lower groups, and in
    // step 3 the worst compromise inside the side constraints (x1 at its limit: MQN = 1)
    let worst3 = f(0.0, 0.0, 1e-2).total();
    let worst2 = f(0.0, 1e12, 0.0).total();
    let best2 = f(0.0, 1e-6, 0.0).total();
    let mut last = (0.0, 0.0);
    for &d in &ds {
        let p1 = f(d, 1e12, 0.0);
        let p1_best = f(d, 0.0, 0.0);
        let p2 = f(0.0, d, 0.0);
        assert_eq!((p1.step(), p2.step()), (1, 2), "d = {d:e}");
        assert!(p1.total() < failed, "d = {d:e}: F1 point {} at or above the failure level {failed}", p1.total());
        assert!(
            p1_best.total() > worst2,
            "d = {d:e}: F1 point {} not above the worst F2 point {worst2}",
            p1_best.total()
        );
        assert!(p2.total() > worst3 && p2.total() < 1e6, "d = {d:e}: F2 point {} outside ({worst3}, 1e6)", p2.total());
        assert!(best2 > worst3);
        // larger violations rank lower; apart wherever the squared violation is above rounding
        assert!(p1_best.total() >= last.0 && p2.total() >= last.1, "d = {d:e}: not increasing");
        if d >= 1e-2 {
            assert!(p1_best.total() > last.0 && p2.total() > last.1, "d = {d:e}: not strictly increasing");
        }
        last = (p1_best.total(), p2.total());
    }
    // the seeds' form unchanged in the usual range: a constant plus the squared violations
    let p = f(3.0, 0.0, 0.0);
    assert_eq!(p, Parts { f1: 1e6 + 9.0, f2: 0.0, f3: 0.5 });
    assert_eq!(f(0.0, 2.0, 0.0).f2, 1e4 + 4.0);
}

#[test]
fn minimized_quantities_default_to_zero_normalization_and_their_side_constraints() {
    // without normalize and binding: MQN = MQ / max (zero stays zero), binding [0, max]
    let plain = ABSORBER_TASK
        .replace("normalize = \"zero\"\nbinding = [0.0, 1e-2]\n", "")
        .replace("normalize = \"zero\"\nbinding = [0.0, 300.0]\n", "");
    assert!(!plain.contains("normalize"));
    let t = task(&plain);
    let s = Scorer::new(&t).unwrap();
    let p = s.score(&t, Some(&state(0.0, 0.0, 2e-3)), &BTreeMap::new());
    // x1: 2e-3 / 1e-2 = 0.2, f2: 150 / 300 = 0.5
    assert_eq!(p.f3, 0.5);
    let p = s.score(&t, Some(&state(0.0, 0.0, 0.0)), &BTreeMap::new());
    assert_eq!(p.f3, 0.5, "a swing of zero is ideal, not the interval's edge");
    // "interval" keeps the seed's eq. 59 (binding -> [-1, 1]) and needs both sides
    let interval = plain.replace("max = 300.0\n", "max = 300.0\nnormalize = \"interval\"\n");
    let file = task_dir("objective-interval", TWO_MASS_MODEL, &interval);
    let e = imita::Engine::new().unwrap().load_task(&file).unwrap_err().to_string();
    assert!(e.contains("binding") && e.contains("needs both sides"), "{e}");
    let t = task(&interval.replace("max = 300.0\nnormalize", "min = 100.0\nmax = 300.0\nnormalize"));
    let p = Scorer::new(&t).unwrap().score(&t, Some(&state(0.0, 0.0, 0.0)), &BTreeMap::new());
    assert_eq!(p.f3, 0.5, "150 in [100, 300] maps to -0.5");
}

#[test]
fn penalty_constants_that_would_break_the_order_are_refused() {
    let bad = format!("{ABSORBER_TASK}\n[penalties]\npure = 1e4\nside = 1e6\n");
    let file = task_dir("objective-penalties", TWO_MASS_MODEL, &bad);
    let e = imita::Engine::new().unwrap().load_task(&file).unwrap_err().to_string();
    assert!(e.contains("penalties") && e.contains("pure > 2 side"), "{e}");
}

#[test]
fn a_criterion_of_any_size_or_sign_stays_below_the_constraint_levels() {
    let cut = ABSORBER_TASK.find("[[minimize]]").unwrap();
    let text = format!("{}[criterion]\nexpression = \"run.x1.swing\"\n", &ABSORBER_TASK[..cut]);
    let t = task(&text);
    let s = Scorer::new(&t).unwrap();
    let none = BTreeMap::new();
    for c in [-1e12, -1e3, -1.0, 0.5, 1e3, 1e12] {
        let feasible = s.score(&t, Some(&state(0.0, 0.0, c)), &none);
        let infeasible = s.score(&t, Some(&state(1e-6, 0.0, -c)), &none);
        assert!(feasible.total().abs() < 1e4 / 2.0, "criterion {c}: {feasible:?}");
        assert!(infeasible.total() > feasible.total() && infeasible.total() > 1e6 - 1e4 / 2.0, "criterion {c}");
        if c.abs() < 2500.0 {
            assert_eq!(feasible.f3, c, "the criterion itself in the usual range");
        }
    }
}
