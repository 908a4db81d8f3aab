//! Kinematic and random excitations in the time domain: a base-excited
//! oscillator against its closed-form steady state, and road realizations
//! against the road density (variance, seeding, a rear wheel delayed behind the front).

use imita::core::dynamics::Dynamics;
use imita::{Engine, TransientOptions, TransientSettings};
use std::f64::consts::PI;

/// m x'' + c (x' - u') + k (x - u) = 0 with u = U cos(w t): steady amplitude |k + i c w| / |k - m w^2 + i c w| U.
#[test]
fn base_excited_oscillator_reaches_the_closed_form_steady_state() {
    let e = Engine::new().unwrap();
    let (m, k, c, u, w) = (2.0_f64, 800.0_f64, 12.0_f64, 0.01_f64, 15.0_f64);
    let text = format!(
        "[model]\nname = \"base\"\nstructure = \"chain\"\n[[bodies]]\nname = \"m\"\nmass = {m}\n[[links]]\nname = \"mount\"\nbodies = [\"m\", \"ground\"]\nstiffness = {k}\ndamping = {c}\n[[excitations]]\nname = \"shaker\"\nkind = \"polyharmonic\"\nlink = \"mount\"\nharmonics = [{{ amplitude = {u}, frequency = {w} }}]\n[[outputs]]\nname = \"x\"\nkind = \"displacement\"\nbody = \"m\"\n[[outputs]]\nname = \"mount_force\"\nkind = \"force\"\nlink = \"mount\"\n"
    );
    let model = e.parse_model("base.toml", &text).unwrap();
    let num = (k * k + (c * w).powi(2)).sqrt();
    let den = ((k - m * w * w).powi(2) + (c * w).powi(2)).sqrt();
    let amplitude = num / den * u;
    // the transient decays as exp(-c t / 2m): after 20 s it is e^-60 of the start
    for method in ["stitching", "rk45"] {
        let settings = TransientSettings { t_end: 22.0, dt: 1e-3, skip: 20.0, tolerance: 1e-10, ..Default::default() };
        let (_, stats) =
            e.simulate(&model, &TransientOptions { method: Some(method.into()), settings, progress: None }).unwrap();
        let x = stats.iter().find(|(n, _)| n == "x").unwrap().1;
        // sampled every 1 ms over 2 s: the peak of the sampled sine is within 1 - cos(w dt / 2)
        let tol = amplitude * (1.0 - (w * 1e-3 / 2.0).cos()) + 1e-9;
        assert!((x.max - amplitude).abs() <= tol && (x.min + amplitude).abs() <= tol, "{method}: {x:?} vs {amplitude}");
        // 4.8 periods in the window: the rms of the sampled sine is within 2% of amplitude / sqrt 2
        assert!((x.rms - amplitude / 2f64.sqrt()).abs() < 0.02 * amplitude, "{method}: rms {}", x.rms);
        // the mount transmits m x'': amplitude m w^2 |x|
        let f = stats.iter().find(|(n, _)| n == "mount_force").unwrap().1;
        assert!((f.max - m * w * w * amplitude).abs() < 2e-3 * m * w * w * amplitude, "{method}: force {f:?}");
    }
}

fn quarter_car(extra: &str) -> String {
    format!(
        r#"[model]
name = "two wheels"
structure = "chain"
[[bodies]]
name = "front"
mass = 40.0
[[bodies]]
name = "rear"
mass = 40.0
[[links]]
name = "front_tyre"
bodies = ["front", "ground"]
stiffness = 2e5
[[links]]
name = "rear_tyre"
bodies = ["rear", "ground"]
stiffness = 2e5
[[excitations]]
name = "road_front"
kind = "random"
link = "front_tyre"
road = {{ D = 5.782e-6, u = 2.08, velocity = 19.444, wavelength = 40.0 }}
source = "asphalt"
[[excitations]]
name = "road_rear"
kind = "random"
link = "rear_tyre"
road = {{ D = 5.782e-6, u = 2.08, velocity = 19.444, wavelength = 40.0 }}
source = "asphalt"
delay = 0.2{extra}
"#
    )
}

#[test]
fn road_realization_matches_the_density_and_is_seeded() {
    let e = Engine::new().unwrap();
    let model = e.parse_model("road.toml", &quarter_car("")).unwrap();
    let sys = e.assemble(&model).unwrap();
    let d1 = Dynamics::new(&model, sys.clone(), 5, 16).unwrap();
    let d2 = Dynamics::new(&model, sys.clone(), 5, 16).unwrap();
    let d3 = Dynamics::new(&model, sys, 6, 16).unwrap();
    let (front, rear) = (&d1.grounds[0], &d1.grounds[1]);
    assert_eq!(front.harmonics.len(), 16);
    // same seed, same realization; another seed, other phases
    assert_eq!(front.harmonics, d2.grounds[0].harmonics);
    assert_ne!(front.harmonics[0].phase, d3.grounds[0].harmonics[0].phase);
    // the rear wheel sees the front's profile 0.2 s later
    for t in [0.3, 1.7, 4.2] {
        let (uf, _, _) = d1.ground(0, t - 0.2);
        let (ur, _, _) = d1.ground(1, t);
        assert!((uf - ur).abs() < 1e-12, "{uf} vs {ur}");
    }
    // variance of the series: the one-sided D Omega^-u over the band, in closed form
    let (lo, hi) = (2.0 * PI * 19.444 / 40.0, 2.0 * PI * 19.444 / 40.0 * 100f64.powf(1.0 / 1.08));
    let (lo, hi) = (lo / 19.444, hi / 19.444);
    let exact = 5.782e-6 / (2.08 - 1.0) * (lo.powf(1.0 - 2.08) - hi.powf(1.0 - 2.08));
    let var: f64 = front.harmonics.iter().map(|h| h.amplitude * h.amplitude / 2.0).sum();
    assert!((var - exact).abs() < 1e-6 * exact, "series variance {var:e} vs {exact:e}");
    // frequencies log-spaced over the band
    assert!(front
        .harmonics
        .windows(2)
        .all(|p| (p[1].frequency / p[0].frequency - (hi / lo).powf(1.0 / 16.0)).abs() < 1e-9));
    assert_eq!(rear.harmonics.len(), 16);
    // it simulates, reproducibly
    let settings = TransientSettings { t_end: 2.0, dt: 0.01, seed: 5, ..Default::default() };
    let a =
        e.simulate(&model, &TransientOptions { method: Some("stitching".into()), settings, progress: None }).unwrap().0;
    let b =
        e.simulate(&model, &TransientOptions { method: Some("stitching".into()), settings, progress: None }).unwrap().0;
    assert_eq!(a.q, b.q);
    assert!(a.q.iter().any(|q| q.amax() > 1e-4));
    let _ = PI;
}

fn switched(extra: &str) -> String {
    format!(
        "[model]\nname = \"switched\"\nstructure = \"chain\"\n[[bodies]]\nname = \"m\"\nmass = 1.0\n[[links]]\nname = \"k\"\nbodies = [\"m\", \"ground\"]\nstiffness = 1.0\n[[outputs]]\nname = \"x\"\nkind = \"displacement\"\nbody = \"m\"\n[[excitations]]\nname = \"push\"\nkind = \"polyharmonic\"\nbody = \"m\"\nharmonics = [{{ amplitude = 1.0, frequency = 0.0 }}]\n{extra}\n"
    )
}

/// A unit force on a unit oscillator for t in [0, pi): x = 1 - cos t, then x = -2 cos t.
#[test]
fn force_switched_by_a_time_window() {
    let e = Engine::new().unwrap();
    let model = e.parse_model("w.toml", &switched("window = [0.0, 3.141592653589793]")).unwrap();
    for (method, err) in [("stitching", 1e-12), ("rk45", 1e-8)] {
        let settings = TransientSettings { t_end: 8.0, dt: 0.01, tolerance: 1e-11, ..Default::default() };
        let (sol, _) =
            e.simulate(&model, &TransientOptions { method: Some(method.into()), settings, progress: None }).unwrap();
        for (t, q) in sol.t.iter().zip(&sol.q) {
            let x = if *t < PI { 1.0 - t.cos() } else { -2.0 * t.cos() };
            assert!((q[0] - x).abs() <= err, "{method} at {t}: {} vs {x}", q[0]);
        }
    }
}

/// The force acts while x < 1/2: x = 1 - cos t up to t = pi/3, then it flies to
/// the amplitude sqrt(1/4 + sin^2(pi/3)) = 1 about zero, and the force returns below 1/2.
#[test]
fn force_switched_by_the_state() {
    let e = Engine::new().unwrap();
    let model = e.parse_model("s.toml", &switched("when = { output = \"x\", below = 0.5 }")).unwrap();
    for (method, err) in [("stitching", 1e-10), ("rk45", 1e-8)] {
        let settings = TransientSettings { t_end: 20.0, dt: 0.001, tolerance: 1e-11, ..Default::default() };
        let (sol, stats) =
            e.simulate(&model, &TransientOptions { method: Some(method.into()), settings, progress: None }).unwrap();
        let x = stats[0].1;
        assert!((x.max - 1.0).abs() <= 1e-6, "{method}: max {}", x.max);
        for (t, q) in sol.t.iter().zip(&sol.q) {
            if *t <= PI / 3.0 {
                assert!((q[0] - (1.0 - t.cos())).abs() <= err, "{method} at {t}");
            }
        }
    }
    // bad switches are refused with their key
    let err = e.parse_model("s.toml", &switched("when = { output = \"nope\", below = 0.5 }")).unwrap_err().to_string();
    assert!(err.contains("excitations.push.when.output") && err.contains("unknown output"), "{err}");
    let err = e.parse_model("s.toml", &switched("window = [2.0, 1.0]")).unwrap_err().to_string();
    assert!(err.contains("excitations.push.window"), "{err}");
}
