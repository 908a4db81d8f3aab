//! Transient methods against closed forms (bilinear and dead-zone periods, the
//! rigid-stop impact oscillator) and against each other (stitching and rk45 to
//! 1e-8 on piecewise-linear chains of 1, 3 and 10 DOF).

use imita::{Engine, TransientOptions, TransientSettings};
use std::f64::consts::PI;

fn run(e: &Engine, text: &str, method: &str, t_end: f64, dt: f64, tol: f64) -> imita::TransientSolution {
    let model = e.parse_model("t.toml", text).unwrap();
    let settings = TransientSettings { t_end, dt, tolerance: tol, ..Default::default() };
    e.simulate(&model, &TransientOptions { method: Some(method.into()), settings, progress: None })
        .unwrap_or_else(|err| panic!("{method}: {err}"))
        .0
}

fn one_mass(law: &str, v0: f64) -> String {
    format!(
        "[model]\nname = \"m\"\nstructure = \"chain\"\n[[bodies]]\nname = \"m\"\nmass = 1.0\n[[links]]\nname = \"s\"\nbodies = [\"m\", \"ground\"]\ncharacteristic = {law}\n[initial]\nvelocity = {{ \"m.x\" = {v0} }}\n"
    )
}

/// Free bilinear oscillator (k = 16 for z > 0, 4 for z < 0): period pi/w1 + pi/w2.
#[test]
fn bilinear_oscillator_period() {
    let e = Engine::new().unwrap();
    let text = one_mass("{ kind = \"piecewise\", switch = 0.0, stiffness = [4.0, 16.0] }", 1.0);
    let period = PI / 4.0 + PI / 2.0;
    for (method, tol, err) in [("stitching", 1e-8, 1e-12), ("rk45", 1e-11, 1e-8), ("newmark", 0.0, 2e-3)] {
        let dt = period / 400.0;
        let s = run(&e, &text, method, 2.0 * period, dt, if tol > 0.0 { tol } else { 1e-8 });
        for k in [400, 800] {
            let (q, v) = (s.q[k][0], s.v[k][0]);
            assert!((s.t[k] - k as f64 * dt).abs() < 1e-12);
            assert!(q.abs() <= err && (v - 1.0).abs() <= err, "{method}: after {} periods q = {q:e}, v = {v}", k / 400);
        }
        if method != "newmark" {
            // crossings at T/3, T, 4T/3 and (at the very end) 2T
            assert!((3..=4).contains(&s.switches), "{method}: {} switches", s.switches);
        }
    }
}

/// Dead zone of half-width d between springs k: period 4 d / v0 + 2 pi / w.
/// (Inside the clearance the generator is defective: stitching's exponential path.)
#[test]
fn dead_zone_period() {
    let e = Engine::new().unwrap();
    let (d, k, v0) = (0.05_f64, 25.0_f64, 0.4_f64);
    let law = format!(
        "{{ kind = \"table\", points = [[{}, {}], [{}, 0.0], [{d}, 0.0], [{}, {k}]] }}",
        -d - 1.0,
        -k,
        -d,
        d + 1.0
    );
    let text = one_mass(&law, v0);
    let period = 4.0 * d / v0 + 2.0 * PI / k.sqrt();
    for (method, err) in [("stitching", 1e-12), ("rk45", 1e-8)] {
        let dt = period / 500.0;
        let s = run(&e, &text, method, period, dt, 1e-11);
        let last = s.t.len() - 1;
        assert!((s.t[last] - period).abs() < 1e-12);
        let (q, v) = (s.q[last][0], s.v[last][0]);
        assert!(q.abs() <= err * d && (v - v0).abs() <= err * v0 * 10.0, "{method}: q = {q:e}, v = {v}");
        assert_eq!(s.switches, 4, "{method}");
        // half a period: at -0 moving left with -v0
        let (qh, vh) = (s.q[250][0], s.v[250][0]);
        assert!(qh.abs() <= 1e3 * err && (vh + v0).abs() <= 1e3 * err, "{method}: half period q = {qh:e}, v = {vh}");
    }
}

/// The periodic one-impact-per-period orbit of m x'' + k x = F cos(w t) against
/// a rigid stop at d with restitution e: the impact velocity v solves
/// (r^2 + ((1-e)/(2w))^2) v^2 + 2 d r v + d^2 - X^2 = 0, r = (1+e) / (2 w0 tan(w0 T / 2)),
/// X = F / (k - m w^2); the impact phase from cos(w t0) = (d + r v) / X, sin(w t0) = -(1-e) v / (2 X w).
#[test]
fn rigid_stop_impact_oscillator_one_impact_per_period() {
    let e = Engine::new().unwrap();
    let (w0, w, f, d, rest) = (1.0_f64, 1.5_f64, 1.0_f64, 0.1_f64, 0.8_f64);
    let period = 2.0 * PI / w;
    let x = f / (w0 * w0 - w * w);
    let r = (1.0 + rest) / (2.0 * w0 * (w0 * period / 2.0).tan());
    let qa = r * r + ((1.0 - rest) / (2.0 * w)).powi(2);
    let (qb, qc) = (2.0 * d * r, d * d - x * x);
    let vi = (-qb + (qb * qb - 4.0 * qa * qc).sqrt()) / (2.0 * qa);
    assert!(vi > 0.0);
    let cos_t0 = (d + r * vi) / x;
    let sin_t0 = -(1.0 - rest) * vi / (2.0 * x * w);
    assert!((cos_t0.hypot(sin_t0) - 1.0).abs() < 1e-12, "orbit exists");
    let phase = sin_t0.atan2(cos_t0);
    let text = format!(
        r#"[model]
name = "impact oscillator"
structure = "chain"
[[bodies]]
name = "m"
mass = 1.0
[[links]]
name = "spring"
bodies = ["m", "ground"]
stiffness = {k}
[[links]]
name = "stop"
bodies = ["m", "ground"]
characteristic = {{ kind = "impact", gap = {d}, restitution = {rest} }}
[[excitations]]
name = "drive"
kind = "polyharmonic"
body = "m"
harmonics = [{{ amplitude = {f}, frequency = {w}, phase = {phase} }}]
[initial]
displacement = {{ "m.x" = {d} }}
velocity = {{ "m.x" = {v} }}
"#,
        k = w0 * w0,
        v = -rest * vi
    );
    for (method, tol, err) in [("stitching", 1e-8, 1e-9), ("rk45", 1e-11, 1e-7)] {
        let s = run(&e, &text, method, 3.0 * period + 0.1, 0.01, tol);
        assert_eq!(s.impacts.len(), 3, "{method}: {:?}", s.impacts);
        for (k, im) in s.impacts.iter().enumerate() {
            assert!(
                (im.t - (k + 1) as f64 * period).abs() <= err * 10.0,
                "{method}: impact {k} at {} vs {}",
                im.t,
                (k + 1) as f64 * period
            );
            assert!(
                (im.velocity - vi).abs() <= err * vi * 10.0,
                "{method}: impact {k} velocity {} vs {vi}",
                im.velocity
            );
            let lost = 0.5 * (1.0 - rest * rest) * vi * vi;
            assert!((im.energy_lost - lost).abs() <= 1e-6 * lost);
        }
    }
}

/// A forced chain of n bodies with stiffening piecewise links (switches at +-1 cm).
fn pwl_chain(n: usize) -> String {
    let mut s = String::from("[model]\nname = \"pwl chain\"\nstructure = \"chain\"\n");
    for i in 0..n {
        s += &format!("[[bodies]]\nname = \"b{i}\"\nmass = {}\n", 1.0 + 0.3 * i as f64);
    }
    for i in 0..n {
        let other = if i == 0 { "ground".to_string() } else { format!("b{}", i - 1) };
        let sw = if i % 2 == 0 { 0.01 } else { -0.01 };
        s += &format!(
            "[[links]]\nname = \"k{i}\"\nbodies = [\"b{i}\", \"{other}\"]\nstiffness = {}\ndamping = {}\ncharacteristic = {{ kind = \"piecewise\", switch = {sw}, stiffness = [0.0, {}] }}\n",
            400.0 + 50.0 * i as f64,
            0.8 + 0.1 * i as f64,
            1200.0 + 30.0 * i as f64
        );
    }
    s += &format!(
        "[[excitations]]\nname = \"f\"\nkind = \"polyharmonic\"\nbody = \"b{}\"\nharmonics = [{{ amplitude = 15.0, frequency = 9.0 }}, {{ amplitude = 4.0, frequency = 23.0, phase = 0.4 }}]\n",
        n - 1
    );
    s
}

#[test]
fn stitching_and_rk45_agree_to_1e_8_on_piecewise_linear_chains() {
    let e = Engine::new().unwrap();
    for n in [1usize, 3, 10] {
        let text = pwl_chain(n);
        let a = run(&e, &text, "stitching", 3.0, 0.01, 1e-8);
        let b = run(&e, &text, "rk45", 3.0, 0.01, 1e-12);
        assert!(a.switches > 4 * n, "n = {n}: only {} switches", a.switches);
        let scale = a.q.iter().map(|q| q.amax()).fold(0.0, f64::max);
        let diff = a.q.iter().zip(&b.q).map(|(x, y)| (x - y).amax()).fold(0.0, f64::max);
        assert!(diff <= 1e-8 * scale, "n = {n}: max |stitching - rk45| = {diff:e} over max |q| = {scale:e}");
        assert_eq!(a.switches, b.switches, "n = {n}");
    }
}

fn bouncing_ball(extra: &str) -> String {
    format!(
        r#"[model]
name = "ball"
structure = "chain"
[[bodies]]
name = "ball"
mass = 0.5
[[links]]
name = "floor"
bodies = ["ball", "ground"]
characteristic = {{ kind = "impact", gap = -1.0, restitution = 0.5 }}
[[excitations]]
name = "weight"
kind = "polyharmonic"
body = "ball"
harmonics = [{{ amplitude = -4.905, frequency = 0.0 }}{extra}]
"#
    )
}

/// A ball dropped 1 m with restitution 0.5: impacts accumulate (a Zeno sequence)
/// at t = sqrt(2/g) (1 + 2 e / (1 - e)); the contact then holds, at rest on the floor.
#[test]
fn chattering_impacts_come_to_rest_in_a_holding_contact() {
    let e = Engine::new().unwrap();
    let g = 9.81_f64;
    let t_rest = (2.0 / g).sqrt() * (1.0 + 2.0 * 0.5 / (1.0 - 0.5));
    for method in ["stitching", "rk45"] {
        let s = run(&e, &bouncing_ball(""), method, 3.0, 0.01, 1e-10);
        let last = s.impacts.last().unwrap();
        assert!(s.impacts.len() > 10 && s.impacts.len() < 200, "{method}: {} impacts", s.impacts.len());
        // the last rebounds, shorter than the stick threshold (rise < 1e-10 of the gap), are skipped: 2e-5 s
        assert!((last.t - t_rest).abs() < 5e-5, "{method}: at rest from {} vs {t_rest}", last.t);
        let first = s.impacts[0];
        assert!(
            (first.t - (2.0 / g).sqrt()).abs() < 1e-9 && (first.velocity - (2.0 * g).sqrt()).abs() < 1e-8,
            "{method}: {first:?}"
        );
        let (q, v) = (s.q.last().unwrap()[0], s.v.last().unwrap()[0]);
        assert!((q + 1.0).abs() < 1e-9 && v.abs() < 1e-9, "{method}: q = {q}, v = {v}");
        let lost: f64 = s.impacts.iter().map(|i| i.energy_lost).sum();
        assert!((lost - 0.5 * g * 1.0).abs() < 1e-6, "{method}: all potential energy is lost: {lost}");
    }
    // newmark refuses the holding contact with a clear reason
    let model = e.parse_model("ball.toml", &bouncing_ball("")).unwrap();
    let settings = TransientSettings { t_end: 3.0, dt: 0.001, ..Default::default() };
    let err = e
        .simulate(&model, &TransientOptions { method: Some("newmark".into()), settings, progress: None })
        .unwrap_err()
        .to_string();
    assert!(err.contains("chatter to rest"), "{err}");
}

/// The ball at rest is lifted off when an upward force exceeds its weight, and
/// both methods agree on the whole history of landings and lift-offs.
#[test]
fn holding_contact_releases_when_the_stop_would_pull() {
    let e = Engine::new().unwrap();
    let text = bouncing_ball(", { amplitude = 8.0, frequency = 3.0, phase = 1.5 }");
    let a = run(&e, &text, "stitching", 6.0, 0.01, 1e-8);
    let b = run(&e, &text, "rk45", 6.0, 0.01, 1e-12);
    let diff = a.q.iter().zip(&b.q).map(|(x, y)| (x - y).amax()).fold(0.0, f64::max);
    assert!(diff < 1e-6, "stitching vs rk45: {diff:e}");
    // it lifts off: some sample is well above the floor after the first rest
    assert!(a.t.iter().zip(&a.q).any(|(t, q)| *t > 3.0 && q[0] > -0.99), "never lifted off");
}

/// A forced oscillator whose steady motion just touches the stop (zero approach
/// velocity, force pulling away): grazing contacts change nothing, and the run
/// neither loops nor reports impacts.
#[test]
fn grazing_contact_changes_nothing() {
    let e = Engine::new().unwrap();
    let (k, w, f) = (4.0_f64, 1.0_f64, 3.0_f64);
    let x = f / (k - w * w);
    let text = format!(
        "[model]\nname = \"graze\"\nstructure = \"chain\"\n[[bodies]]\nname = \"m\"\nmass = 1.0\n[[links]]\nname = \"k\"\nbodies = [\"m\", \"ground\"]\nstiffness = {k}\n[[links]]\nname = \"stop\"\nbodies = [\"m\", \"ground\"]\ncharacteristic = {{ kind = \"impact\", gap = {x}, restitution = 0.5 }}\n[[excitations]]\nname = \"f\"\nkind = \"polyharmonic\"\nbody = \"m\"\nharmonics = [{{ amplitude = {f}, frequency = {w} }}]\n[initial]\ndisplacement = {{ \"m.x\" = {x} }}\n"
    );
    for method in ["stitching", "rk45"] {
        let s = run(&e, &text, method, 4.0 * PI, 0.01, 1e-10);
        assert!(s.impacts.iter().all(|i| i.velocity < 1e-6), "{method}: {:?}", s.impacts);
        for (t, q) in s.t.iter().zip(&s.q) {
            assert!((q[0] - x * (w * t).cos()).abs() < 1e-7, "{method}: at {t}: {} vs {}", q[0], x * (w * t).cos());
        }
    }
}

/// A breakpoint just below the amplitude is crossed twice in quick succession
/// each half period; even with a loose tolerance (long steps) rk45 finds both.
#[test]
fn two_sign_changes_inside_one_step_are_found() {
    let e = Engine::new().unwrap();
    let amp = 0.02;
    let law = format!("{{ kind = \"piecewise\", switch = {}, stiffness = [0.0, 1e-3] }}", 0.995 * amp);
    let text = format!(
        "[model]\nname = \"near amplitude\"\nstructure = \"chain\"\n[[bodies]]\nname = \"m\"\nmass = 1.0\n[[links]]\nname = \"s\"\nbodies = [\"m\", \"ground\"]\nstiffness = 1.0\ncharacteristic = {law}\n[initial]\nvelocity = {{ \"m.x\" = {amp} }}\n"
    );
    for (method, tol) in [("stitching", 1e-8), ("rk45", 1e-5), ("rk45", 1e-9)] {
        let s = run(&e, &text, method, 3.0 * 2.0 * PI, 0.05, tol);
        assert_eq!(s.switches, 6, "{method} at tol {tol}: {} switches", s.switches);
    }
}
