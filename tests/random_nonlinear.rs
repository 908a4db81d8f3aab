//! Nonlinear random vibration: statistical linearization of the Duffing
//! oscillator x'' + 2 z w x' + w^2 (x + e x^3) = noise against its closed form,
//! and the linearization's error against the exact Fokker-Planck variance.

use imita::Engine;

fn duffing(zeta: f64, w: f64, e: f64, s0: f64) -> String {
    format!(
        "[model]\nname = \"duffing\"\nstructure = \"chain\"\n[[bodies]]\nname = \"m\"\nmass = 1.0\n[[links]]\nname = \"spring\"\nbodies = [\"m\", \"ground\"]\ndamping = {}\ncharacteristic = {{ kind = \"cubic\", linear = {}, cubic = {} }}\n[[excitations]]\nname = \"noise\"\nkind = \"random\"\nbody = \"m\"\nwhite = {{ intensity = {s0} }}\n",
        2.0 * zeta * w,
        w * w,
        w * w * e
    )
}

/// The Duffing oscillator of these tests, `(zeta, w, S0)`.
const DUFFING: (f64, f64, f64) = (0.05, 2.0, 0.01);

/// [`DUFFING`] at the strength `e s0^2 = es2`, `s0^2` the linear oscillator's variance:
/// `(e, s0^2, model)`.
fn duffing_at(eng: &Engine, es2: f64) -> (f64, f64, imita::Model) {
    let (zeta, w, s0) = DUFFING;
    let s2 = std::f64::consts::PI * s0 / (2.0 * zeta * w.powi(3));
    let e = es2 / s2;
    (e, s2, eng.parse_model("d.toml", &duffing(zeta, w, e, s0)).unwrap())
}

/// Exact stationary variance from the Fokker-Planck density p(x) ~ exp(-c G(x) / (pi S0)),
/// G(x) = w^2 (x^2/2 + e x^4/4), c = 2 zeta w.
pub fn fokker_planck_variance(zeta: f64, w: f64, e: f64, s0: f64) -> f64 {
    let s = (std::f64::consts::PI * s0 / (2.0 * zeta * w.powi(3))).sqrt();
    let g = |x: f64| w * w * (x * x / 2.0 + e * x.powi(4) / 4.0);
    fokker_planck_moments(g, 2.0 * zeta * w, s0, -12.0 * s, 12.0 * s).1
}

#[test]
fn statlin_reproduces_the_gaussian_linearization_of_duffing() {
    let eng = Engine::new().unwrap();
    for es2 in [0.1, 1.0, 10.0] {
        let (e, s2, model) = duffing_at(&eng, es2);
        let (_, sol) = eng.random_with(&model, Some("statlin"), 1e-11, 1e-7).unwrap();
        let closed = ((1.0 + 12.0 * e * s2).sqrt() - 1.0) / (6.0 * e);
        let got = sol.dispersion[(0, 0)];
        assert!((got - closed).abs() <= 1e-7 * closed, "e s0^2 = {es2}: {got} vs {closed}");
        assert!(sol.iterations > 2);
    }
}

/// The linearization error at e s0^2 = 1: statlin's variance is about 7% off the exact one.
#[test]
fn statlin_error_against_the_exact_fokker_planck_variance() {
    let eng = Engine::new().unwrap();
    let (zeta, w, s0) = DUFFING;
    let (e, _, model) = duffing_at(&eng, 1.0);
    let (_, sol) = eng.random(&model, Some("statlin"), 1e-11).unwrap();
    let exact = fokker_planck_variance(zeta, w, e, s0);
    let err = (sol.dispersion[(0, 0)] - exact) / exact;
    assert!(err.abs() > 0.03 && err.abs() < 0.12, "linearization error {err}");
}

#[test]
fn linear_methods_refuse_nonlinear_links_and_auto_picks_statlin() {
    let eng = Engine::new().unwrap();
    let model = eng.parse_model("d.toml", &duffing(0.05, 2.0, 3.0, 0.01)).unwrap();
    for m in ["lyapunov", "correlation", "spectral"] {
        let err = eng.random(&model, Some(m), 1e-10).unwrap_err().to_string();
        assert!(err.contains("nonlinear law") && err.contains("statlin"), "{m}: {err}");
    }
    assert_eq!(eng.random(&model, None, 1e-10).unwrap().1.method, "statlin");
}

/// Monte Carlo on the Duffing oscillator reproduces the exact Fokker-Planck
/// variance within its 95% confidence interval, where statlin is 7% off.
#[test]
fn monte_carlo_reproduces_the_fokker_planck_variance() {
    let eng = Engine::new().unwrap();
    let (zeta, w, s0) = (0.2_f64, 2.0_f64, 0.05_f64);
    let s2 = std::f64::consts::PI * s0 / (2.0 * zeta * w.powi(3));
    let e = 1.0 / s2;
    let model = eng.parse_model("d.toml", &duffing(zeta, w, e, s0)).unwrap();
    let exact = fokker_planck_variance(zeta, w, e, s0);
    // 512 harmonics over 8 times the top frequency: bins of 0.03 rad/s, fine beside the 0.8 rad/s resonance
    let (_, mc) = eng.random_full(&model, Some("monte-carlo"), 1e-10, 0.1, Some((12, 512, 1))).unwrap();
    let (v, half) = (mc.dispersion[(0, 0)], mc.confidence.as_ref().unwrap()[(0, 0)]);
    assert!((v - exact).abs() <= half, "monte-carlo {v} +- {half} vs exact {exact}");
    assert!(half < 0.05 * exact, "confidence interval too wide: {half} of {exact}");
    let (_, sl) = eng.random(&model, Some("statlin"), 1e-10).unwrap();
    assert!((sl.dispersion[(0, 0)] - exact).abs() > half, "statlin's linearization error exceeds the interval");
    // the same seed gives the same estimate, another seed another one
    let quick =
        |seed| eng.random_full(&model, Some("monte-carlo"), 1e-10, 0.1, Some((2, 16, seed))).unwrap().1.dispersion;
    assert_eq!(quick(3), quick(3));
    assert_ne!(quick(3), quick(4));
}

/// The text of a model in `examples/random-nonlinear`.
fn example(name: &str) -> String {
    let path = format!("{}/examples/random-nonlinear/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"))
}

/// The exact stationary (mean, variance) of one mass m = 1 with damping c under white noise
/// of intensity s0, restoring potential `g`: the Fokker-Planck density exp(-c G(x) / (pi s0)).
fn fokker_planck_moments(g: impl Fn(f64) -> f64, c: f64, s0: f64, lo: f64, hi: f64) -> (f64, f64) {
    let steps = 400_000;
    let h = (hi - lo) / steps as f64;
    let (mut s_0, mut s_1, mut s_2) = (0.0, 0.0, 0.0);
    for i in 0..steps {
        let x = lo + (i as f64 + 0.5) * h;
        let p = (-c * g(x) / (std::f64::consts::PI * s0)).exp();
        s_0 += p;
        s_1 += x * p;
        s_2 += x * x * p;
    }
    let mean = s_1 / s_0;
    (mean, s_2 / s_0 - mean * mean)
}

/// One mass on a damper between two stops (stiffness 0 inside +-0.05, 400 beyond), with
/// its exact variance.
fn dead_zone(eng: &Engine) -> (imita::Model, f64) {
    let model = eng.parse_model("dead-zone.toml", &example("dead-zone")).unwrap();
    let g = |x: f64| if x.abs() > 0.05 { 200.0 * (x.abs() - 0.05).powi(2) } else { 0.0 };
    (model, fokker_planck_moments(g, 0.4, 0.01, -1.0, 1.0).1)
}

/// A soft spring (10 N/m) with a stop on one side (400 N/m beyond 0.02 m), with its exact
/// (mean, variance).
fn one_sided_stop(eng: &Engine) -> (imita::Model, f64, f64) {
    let model = eng.parse_model("one-sided-stop.toml", &example("one-sided-stop")).unwrap();
    let g = |x: f64| 5.0 * x * x + if x > 0.02 { 200.0 * (x - 0.02).powi(2) } else { 0.0 };
    let (mean, var) = fokker_planck_moments(g, 0.4, 0.01, -3.0, 1.0);
    (model, mean, var)
}

#[test]
fn a_clearance_with_a_free_linear_part_is_not_refused_and_statlin_converges() {
    let eng = Engine::new().unwrap();
    let (model, exact) = dead_zone(&eng);
    // the linear part (slopes at zero) is a free mass: no method refuses for that
    let (_, sol) = eng.random_with(&model, Some("statlin"), 1e-10, 0.01).unwrap();
    let v = sol.dispersion[(0, 0)];
    // equivalent linearization's known bias on a clearance: about -22% here
    let err = (v - exact) / exact;
    assert!(err < -0.1 && err > -0.3, "statlin {v} against the exact {exact}: {err}");
    assert!(sol.mean.is_none(), "a symmetric clearance keeps a zero mean: {:?}", sol.mean);
    let (_, auto) = eng.random(&model, None, 1e-10).unwrap();
    assert_eq!(auto.method, "statlin");
}

#[test]
fn a_one_sided_stop_moves_the_mean_and_statlin_computes_it() {
    let eng = Engine::new().unwrap();
    let (model, mean, var) = one_sided_stop(&eng);
    let (_, sol) = eng.random_with(&model, Some("statlin"), 1e-10, 0.01).unwrap();
    let m = sol.mean.as_ref().expect("a mean")[0];
    assert!(m < 0.0 && ((m - mean) / mean).abs() < 0.15, "statlin mean {m} against the exact {mean}");
    assert!(sol.dispersion[(0, 0)] > 0.3 * var && sol.dispersion[(0, 0)] < var, "{} vs {var}", sol.dispersion[(0, 0)]);
}

/// `monte-carlo` at its defaults (realizations until the 95% interval is within 2%).
fn monte_carlo(eng: &Engine, model: &imita::Model) -> imita::RandomSolution {
    let o = imita::RandomOptions { method: Some("monte-carlo".into()), ..Default::default() };
    eng.random_opts(model, &o).unwrap().1
}

/// The estimate `v +- half` holds `exact` and its interval is at most +-2% of it.
fn holds(what: &str, v: f64, half: f64, exact: f64) {
    assert!((v - exact).abs() <= half, "{what}: monte-carlo {v} +- {half} against the exact {exact}");
    assert!(half <= 0.02 * v.abs() * 1.0001, "{what}: interval +-{half} wider than 2% of {v}");
}

#[test]
fn monte_carlo_holds_the_exact_variance_of_a_clearance_in_a_two_percent_interval() {
    let eng = Engine::new().unwrap();
    let (model, exact) = dead_zone(&eng);
    let mc = monte_carlo(&eng, &model);
    holds("dead zone", mc.dispersion[(0, 0)], mc.confidence.as_ref().unwrap()[(0, 0)], exact);
}

#[test]
fn monte_carlo_holds_the_mean_and_variance_beside_a_one_sided_stop() {
    let eng = Engine::new().unwrap();
    let (model, mean, var) = one_sided_stop(&eng);
    let mc = monte_carlo(&eng, &model);
    let half = mc.confidence.as_ref().unwrap()[(0, 0)];
    // the dispersion is the covariance about the mean, not the raw mean square
    holds("one-sided stop", mc.dispersion[(0, 0)], half, var);
    let m = mc.mean.as_ref().expect("a mean")[0];
    let m_half = mc.mean_confidence.as_ref().expect("an interval of the mean")[0];
    assert!((m - mean).abs() <= m_half, "mean {m} +- {m_half} against the exact {mean}");
    assert!(m_half <= 0.02 * mean.abs(), "mean interval +-{m_half} of {m}");
}

#[test]
fn monte_carlo_holds_the_exact_duffing_variance_at_every_strength() {
    let eng = Engine::new().unwrap();
    let (zeta, w, s0) = DUFFING;
    for es2 in [0.1, 1.0, 10.0] {
        let (e, _, model) = duffing_at(&eng, es2);
        let mc = monte_carlo(&eng, &model);
        let exact = fokker_planck_variance(zeta, w, e, s0);
        holds(
            &format!("duffing e s0^2 = {es2}"),
            mc.dispersion[(0, 0)],
            mc.confidence.as_ref().unwrap()[(0, 0)],
            exact,
        );
    }
}

#[test]
fn an_impact_oscillator_goes_to_monte_carlo_and_statlin_says_why_not() {
    let eng = Engine::new().unwrap();
    let text = example("impact");
    let model = eng.parse_model("impact.toml", &text).unwrap();
    let err = eng.random(&model, Some("statlin"), 1e-10).unwrap_err().to_string();
    assert!(err.contains("link stop: an impact has no smooth equivalent slope (use monte-carlo)"), "{err}");
    let o = imita::RandomOptions { confidence_percent: Some(5.0), ..Default::default() };
    let (_, sol) = eng.random_opts(&model, &o).unwrap();
    assert_eq!(sol.method, "monte-carlo");
    // the stop holds the mass below the gap: less spread than the free linear oscillator's
    // pi s0 / (c k) = 7.85e-4, and a mean pushed away from the stop
    let v = sol.dispersion[(0, 0)];
    assert!(v > 0.0 && v < 7.854e-4, "{v}");
    assert!(sol.mean.as_ref().expect("a mean")[0] < 0.0, "{:?}", sol.mean);
}

#[test]
fn statlin_converges_on_a_chain_with_two_clearances_and_auto_takes_it() {
    let eng = Engine::new().unwrap();
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/random-nonlinear/chain-clearances.toml");
    let model = eng.load_model(path).unwrap();
    let (_, sol) = eng.random_with(&model, Some("statlin"), 1e-10, 0.01).unwrap();
    assert!(sol.iterations > 2 && sol.iterations < 400, "{}", sol.iterations);
    // symmetric clearances: a zero mean; a covariance (symmetric, positive diagonal)
    assert!(sol.mean.is_none());
    for i in 0..3 {
        assert!(sol.dispersion[(i, i)] > 0.0);
        for j in 0..3 {
            assert!((sol.dispersion[(i, j)] - sol.dispersion[(j, i)]).abs() <= 1e-12 * sol.dispersion[(i, i)]);
        }
    }
    let (_, auto) = eng.random(&model, None, 1e-10).unwrap();
    assert_eq!(auto.method, "statlin");
}

#[test]
fn an_undamped_clearance_is_refused_by_both_methods_saying_why() {
    let eng = Engine::new().unwrap();
    let text =
        example("dead-zone").replace("[[links]]\nname = \"damper\"\nbodies = [\"m\", \"ground\"]\ndamping = 0.4\n", "");
    let model = eng.parse_model("undamped.toml", &text).unwrap();
    let e = eng.random(&model, Some("statlin"), 1e-10).unwrap_err().to_string();
    assert!(e.contains("with no decay: no stationary response"), "{e}");
    let e = eng.random(&model, Some("monte-carlo"), 1e-10).unwrap_err().to_string();
    assert!(e.contains("no damping acts on some motion of the model"), "{e}");
}
