//! Property test (issue 21): seeded random piecewise-linear chains of 1 to 6
//! bodies, with switches anywhere (the initial position included), initial
//! velocities of either sign, with and without damping and stops. Stitching is
//! held to rk45 at a tolerance of 1e-10, newmark to both at its own order, and
//! no method lets a body pass a stop.

use imita::{Engine, TransientOptions, TransientSettings, TransientSolution};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

struct Case {
    text: String,
    /// (body, gap) of each stop to ground.
    stops: Vec<(usize, f64)>,
    /// The fastest circular frequency of the stiffest region (for newmark's error bound).
    omega: f64,
}

fn case(seed: u64) -> Case {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    let n = r.random_range(1..=6usize);
    let damped = r.random_bool(0.5);
    let mut text = format!("[model]\nname = \"case {seed}\"\nstructure = \"chain\"\n");
    let mut masses = vec![];
    for i in 0..n {
        let m = r.random_range(0.5..2.0);
        masses.push(m);
        text += &format!("[[bodies]]\nname = \"b{i}\"\nmass = {m}\n");
    }
    let mut q0 = vec![0.0f64; n];
    let mut v0 = vec![0.0f64; n];
    for i in 0..n {
        q0[i] = if r.random_bool(0.3) { 0.0 } else { r.random_range(-0.01..0.01) };
        v0[i] = if r.random_bool(0.2) { 0.0 } else { r.random_range(-0.3..0.3) };
    }
    let mut kmax: f64 = 0.0;
    // link i joins body i to body i-1 (the first to ground); a switch on some of them
    for i in 0..n {
        let k = r.random_range(100.0..1000.0);
        let (other, z0) =
            if i == 0 { ("ground".to_string(), q0[0]) } else { (format!("b{}", i - 1), q0[i] - q0[i - 1]) };
        text += &format!("[[links]]\nname = \"l{i}\"\nbodies = [\"b{i}\", \"{other}\"]\nstiffness = {k}\n");
        if damped {
            text += &format!("damping = {}\n", r.random_range(0.1..2.0));
        }
        let mut top = k;
        if r.random_bool(0.7) {
            // the switch at the initial deformation (exactly, for a ground link) or anywhere near it
            let s: f64 = if i == 0 && r.random_bool(0.5) { z0 } else { r.random_range(-0.01..0.01) };
            let (k_in, k_out) = (0.0, r.random_range(0.0..2000.0));
            top += k_out;
            let s = if s == 0.0 && r.random_bool(0.5) { "-0.0".to_string() } else { format!("{s:?}") };
            text +=
                &format!("characteristic = {{ kind = \"piecewise\", switch = {s}, stiffness = [{k_in}, {k_out}] }}\n");
        }
        kmax = kmax.max(top);
    }
    let mut stops = vec![];
    if r.random_bool(0.5) {
        // one stop to ground, on the side a body moves to; sometimes the body starts on it moving in
        let b = r.random_range(0..n);
        let side = if v0[b] != 0.0 { v0[b].signum() } else { 1.0 };
        let on_it = r.random_bool(0.3) && q0[b] != 0.0;
        // a stop's side is its gap's sign: beyond the body on the side it moves to
        let gap = if on_it { q0[b] } else { side * ((side * q0[b]).max(0.0) + r.random_range(0.002..0.02)) };
        if on_it {
            // moving into it (at rest on it, undamped, every return would graze it exactly)
            v0[b] = gap.signum() * r.random_range(0.05..0.3);
        }
        let e = r.random_range(0.3..0.9);
        text += &format!(
            "[[links]]\nname = \"stop\"\nbodies = [\"b{b}\", \"ground\"]\ncharacteristic = {{ kind = \"impact\", gap = {gap:?}, restitution = {e} }}\n"
        );
        stops.push((b, gap));
    }
    text += "[initial]\ndisplacement = { ";
    text += &(0..n).map(|i| format!("\"b{i}.x\" = {:?}", q0[i])).collect::<Vec<_>>().join(", ");
    text += " }\nvelocity = { ";
    text += &(0..n).map(|i| format!("\"b{i}.x\" = {:?}", v0[i])).collect::<Vec<_>>().join(", ");
    text += " }\n";
    let mmin = masses.iter().copied().fold(f64::INFINITY, f64::min);
    Case { text, stops, omega: (4.0 * kmax / mmin).sqrt() }
}

fn run(e: &Engine, c: &Case, method: &str, dt: f64, tol: f64, t_end: f64) -> Result<TransientSolution, String> {
    let model = e.parse_model("case.toml", &c.text).map_err(|x| x.to_string())?;
    let settings = TransientSettings { t_end, dt, tolerance: tol, max_events: 100_000, ..Default::default() };
    let opts = TransientOptions { method: Some(method.into()), settings, progress: None };
    e.simulate(&model, &opts).map(|x| x.0).map_err(|x| x.to_string())
}

/// max |a - b| over common samples (every `stride`-th of `b`), relative to the largest |q| of `a`.
fn deviation(a: &TransientSolution, b: &TransientSolution, stride: usize) -> f64 {
    let scale = a.q.iter().map(|q| q.amax()).fold(0.0, f64::max).max(1e-12);
    let mut worst: f64 = 0.0;
    for (k, qa) in a.q.iter().enumerate() {
        worst = worst.max((qa - &b.q[k * stride]).amax());
    }
    worst / scale
}

fn passes_a_stop(s: &TransientSolution, stops: &[(usize, f64)]) -> Option<f64> {
    for q in &s.q {
        for &(b, gap) in stops {
            let over = gap.signum() * q[b] - gap.abs();
            if over > 1e-9 * gap.abs() {
                return Some(over);
            }
        }
    }
    None
}

#[test]
fn random_piecewise_linear_chains_agree_across_methods_and_never_pass_a_stop() {
    let e = Engine::new().unwrap();
    let t_end = 0.5;
    let mut compared_newmark = 0;
    for seed in 0..100u64 {
        let c = case(seed);
        let st = run(&e, &c, "stitching", 1e-3, 1e-8, t_end)
            .unwrap_or_else(|x| panic!("seed {seed}: stitching: {x}\n{}", c.text));
        let rk =
            run(&e, &c, "rk45", 1e-3, 1e-10, t_end).unwrap_or_else(|x| panic!("seed {seed}: rk45: {x}\n{}", c.text));
        let d = deviation(&st, &rk, 1);
        assert!(d < 1e-6, "seed {seed}: stitching and rk45 differ by {d:.3e} of the motion\n{}", c.text);
        assert_eq!(st.impacts.len(), rk.impacts.len(), "seed {seed}: impacts\n{}", c.text);
        for (name, s) in [("stitching", &st), ("rk45", &rk)] {
            assert!(passes_a_stop(s, &c.stops).is_none(), "seed {seed}: {name} passes a stop\n{}", c.text);
        }
        // newmark at 1/10 of the output step: second order, (w h)^2 / 12 per radian of phase
        let h = 1e-4;
        match run(&e, &c, "newmark", h, 1e-8, t_end) {
            Ok(nm) => {
                let stride = 10;
                let nm_thin = TransientSolution { q: nm.q.iter().step_by(stride).cloned().collect(), ..nm.clone() };
                // (impacts located by linear interpolation inside a step add their own share)
                let bound = (c.omega * h).powi(2) / 12.0 * c.omega * t_end + 1e-6;
                let bound = if c.stops.is_empty() { bound } else { bound + 1e-3 };
                let dn = deviation(&nm_thin, &st, 1);
                assert!(dn < bound, "seed {seed}: newmark differs by {dn:.3e} (bound {bound:.3e})\n{}", c.text);
                assert!(passes_a_stop(&nm, &c.stops).is_none(), "seed {seed}: newmark passes a stop\n{}", c.text);
                compared_newmark += 1;
            }
            Err(x) => assert!(x.contains("holding contact"), "seed {seed}: newmark: {x}\n{}", c.text),
        }
    }
    assert!(compared_newmark >= 80, "newmark compared on {compared_newmark} of 100 cases");
}
