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

/// Exact stationary variance from the Fokker-Planck density p(x) ~ exp(-c G(x) / (pi S0)),
/// G(x) = w^2 (x^2/2 + e x^4/4), c = 2 zeta w (midpoint rule on a wide grid).
pub fn fokker_planck_variance(zeta: f64, w: f64, e: f64, s0: f64) -> f64 {
    let c = 2.0 * zeta * w;
    let g = |x: f64| w * w * (x * x / 2.0 + e * x.powi(4) / 4.0);
    let s = (std::f64::consts::PI * s0 / (2.0 * zeta * w.powi(3))).sqrt();
    let (lo, hi, steps) = (-12.0 * s, 12.0 * s, 400_000);
    let h = (hi - lo) / steps as f64;
    let (mut num, mut den) = (0.0, 0.0);
    for i in 0..steps {
        let x = lo + (i as f64 + 0.5) * h;
        let p = (-c * g(x) / (std::f64::consts::PI * s0)).exp();
        num += x * x * p;
        den += p;
    }
    num / den
}

#[test]
fn statlin_reproduces_the_gaussian_linearization_of_duffing() {
    let eng = Engine::new().unwrap();
    let (zeta, w, s0) = (0.05_f64, 2.0_f64, 0.01_f64);
    let s2 = std::f64::consts::PI * s0 / (2.0 * zeta * w.powi(3));
    for es2 in [0.1, 1.0, 10.0] {
        let e = es2 / s2;
        let model = eng.parse_model("d.toml", &duffing(zeta, w, e, s0)).unwrap();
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
    let (zeta, w, s0) = (0.05_f64, 2.0_f64, 0.01_f64);
    let s2 = std::f64::consts::PI * s0 / (2.0 * zeta * w.powi(3));
    let e = 1.0 / s2;
    let model = eng.parse_model("d.toml", &duffing(zeta, w, e, s0)).unwrap();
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
