//! Stationary random response: the linear methods against closed forms and an
//! independent brute-force quadrature, and against each other on seeded random
//! non-classically damped chains (n up to 50), planar and spatial models.

use imita::{Engine, Model};
use nalgebra::DMatrix;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn solve(e: &Engine, m: &Model, method: &str) -> imita::RandomSolution {
    e.random(m, Some(method), 1e-11).unwrap_or_else(|err| panic!("{method}: {err}")).1
}

fn rel(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    (a - b).amax() / b.amax()
}

/// SDOF under white noise of two-sided density S0: var x = pi S0 / (k c), var v = pi S0 / (m c).
#[test]
fn white_noise_sdof_matches_the_closed_form() {
    let e = Engine::new().unwrap();
    for (m, k, c, s0) in [(2.0, 50.0, 0.8, 0.3), (1.0, 1e6, 5.0, 2.0), (300.0, 4e4, 900.0, 1e3)] {
        let text = format!("[model]\nname = \"sdof\"\nstructure = \"chain\"\n[[bodies]]\nname = \"m\"\nmass = {m}\n[[links]]\nname = \"k\"\nbodies = [\"m\", \"ground\"]\nstiffness = {k}\ndamping = {c}\n[[excitations]]\nname = \"w\"\nkind = \"random\"\nbody = \"m\"\nwhite = {{ intensity = {s0} }}\n");
        let model = e.parse_model("sdof.toml", &text).unwrap();
        let (vx, vv) = (std::f64::consts::PI * s0 / (k * c), std::f64::consts::PI * s0 / (m * c));
        for (method, tol) in [("lyapunov", 1e-12), ("sign", 1e-12), ("correlation", 1e-10), ("spectral", 1e-8)] {
            let s = solve(&e, &model, method);
            assert!((s.dispersion[(0, 0)] - vx).abs() <= tol * vx, "{method}: {} vs {vx}", s.dispersion[(0, 0)]);
            let d = s.velocity_dispersion.unwrap()[(0, 0)];
            assert!((d - vv).abs() <= tol * vv, "{method}: velocity {d} vs {vv}");
        }
    }
}

/// A random chain of n bodies, non-classically damped, with `nh` correlation-type
/// excitations (some bonded to a shared source with a scale).
fn random_chain(rng: &mut ChaCha8Rng, n: usize, nh: usize) -> String {
    let mut s = String::from("[model]\nname = \"random chain\"\nstructure = \"chain\"\n");
    for i in 0..n {
        s += &format!("[[bodies]]\nname = \"b{i}\"\nmass = {}\n", rng.random_range(0.5..20.0));
    }
    for i in 0..n {
        let other = if i == 0 { "ground".to_string() } else { format!("b{}", i - 1) };
        let k = 10f64.powf(rng.random_range(2.0..5.0));
        s += &format!(
            "[[links]]\nname = \"k{i}\"\nbodies = [\"b{i}\", \"{other}\"]\nstiffness = {k}\ndamping = {}\n",
            rng.random_range(0.02..0.2) * k.sqrt()
        );
        if rng.random_bool(0.3) {
            s += &format!(
                "[[links]]\nname = \"g{i}\"\nbodies = [\"b{i}\", \"ground\"]\nstiffness = {}\ndamping = {}\n",
                10f64.powf(rng.random_range(2.0..4.0)),
                rng.random_range(0.0..2.0)
            );
        }
    }
    for h in 0..nh {
        let body = rng.random_range(0..n);
        let (a, b) = (rng.random_range(0.5..5.0), rng.random_range(0.0..30.0));
        let bond = if h > 0 && rng.random_bool(0.4) {
            format!("source = \"shared\"\nscale = {}\n", rng.random_range(-2.0..2.0))
        } else {
            String::new()
        };
        let law = if bond.is_empty() {
            format!("{{ variance = {}, alpha = {a}, beta = {b} }}", rng.random_range(0.5..10.0))
        } else {
            "{ variance = 3.0, alpha = 2.0, beta = 7.0 }".to_string()
        };
        s += &format!(
            "[[excitations]]\nname = \"x{h}\"\nkind = \"random\"\nbody = \"b{body}\"\ncorrelation = {law}\n{bond}"
        );
    }
    s.replace("source = \"shared\"\nscale", "source = \"shared\"\nscale")
}

#[test]
fn lyapunov_and_spectral_agree_on_random_chains() {
    let e = Engine::new().unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(55);
    for (n, nh) in [(1usize, 1usize), (2, 2), (5, 3), (10, 4), (25, 5), (50, 3)] {
        let text = random_chain(&mut rng, n, nh);
        let model = e.parse_model("chain.toml", &text).unwrap_or_else(|err| panic!("{err}\n{text}"));
        let a = solve(&e, &model, "lyapunov");
        let b = solve(&e, &model, "spectral");
        let r = rel(&b.dispersion, &a.dispersion);
        assert!(r <= 1e-6, "n = {n}: spectral vs lyapunov {r:e}");
        let rv = rel(b.velocity_dispersion.as_ref().unwrap(), a.velocity_dispersion.as_ref().unwrap());
        assert!(rv <= 1e-6, "n = {n}: velocities {rv:e}");
        // the two Lyapunov solvers and the quadrature agree to 1e-12 or so (at most 8.8e-13
        // here); Bartels-Stewart on the unbalanced F had been 1.3e-9 off them at n = 25
        let g = solve(&e, &model, "sign");
        let rg = rel(&g.dispersion, &a.dispersion);
        assert!(rg <= 1e-10, "n = {n}: sign vs lyapunov {rg:e}");
        let rgv = rel(g.velocity_dispersion.as_ref().unwrap(), a.velocity_dispersion.as_ref().unwrap());
        assert!(rgv <= 1e-10, "n = {n}: sign velocities {rgv:e}");
        assert!(g.residual.is_some_and(|r| r <= 1e-13), "n = {n}: sign's residual {:?}", g.residual);
        let c = solve(&e, &model, "correlation");
        let rc = rel(&c.dispersion, &a.dispersion);
        assert!(rc <= 1e-10, "n = {n}: correlation vs lyapunov {rc:e}");
        let rcv = rel(c.velocity_dispersion.as_ref().unwrap(), a.velocity_dispersion.as_ref().unwrap());
        assert!(rcv <= 1e-10, "n = {n}: correlation velocities {rcv:e}");
        // the Lyapunov solver reports its equation's residual; the quadratures solve none
        let res = a.residual.expect("lyapunov reports its residual");
        assert!(res <= 1e-13, "n = {n}: lyapunov's residual {res:.1e}");
        assert!(b.residual.is_none() && c.residual.is_none(), "n = {n}: a quadrature reported a residual");
        // a covariance: symmetric, positive semi-definite
        assert!((&a.dispersion - a.dispersion.transpose()).amax() <= 1e-12 * a.dispersion.amax());
        assert!(a.dispersion.symmetric_eigenvalues().iter().all(|l| *l >= -1e-10 * a.dispersion.amax()));
    }
}

/// Identical, lightly damped substructures repeat eigenvalues, so the
/// eigenvector basis of W is singular or nearly so; spectral must then use its
/// Hessenberg frequency response and still agree with lyapunov.
#[test]
fn spectral_agrees_with_lyapunov_on_repeated_modes() {
    let e = Engine::new().unwrap();
    let mut s = String::from("[model]\nname = \"twins\"\nstructure = \"chain\"\n");
    for i in 0..6 {
        s += &format!("[[bodies]]\nname = \"b{i}\"\nmass = 2.0\n");
        s += &format!("[[links]]\nname = \"k{i}\"\nbodies = [\"b{i}\", \"ground\"]\nstiffness = 8e3\ndamping = 0.7\n");
    }
    for (h, b) in [(0, 0), (1, 3), (2, 5)] {
        s += &format!(
            "[[excitations]]\nname = \"x{h}\"\nkind = \"random\"\nbody = \"b{b}\"\ncorrelation = {{ variance = 1.0, alpha = 2.0, beta = 9.0 }}\nsource = \"road\"\nscale = {}\n",
            1.0 + h as f64
        );
    }
    let model = e.parse_model("twins.toml", &s).unwrap_or_else(|err| panic!("{err}\n{s}"));
    let a = solve(&e, &model, "lyapunov");
    let b = solve(&e, &model, "spectral");
    let r = rel(&b.dispersion, &a.dispersion);
    assert!(r <= 1e-6, "spectral vs lyapunov {r:e}");
    let rv = rel(b.velocity_dispersion.as_ref().unwrap(), a.velocity_dispersion.as_ref().unwrap());
    assert!(rv <= 1e-6, "velocities {rv:e}");
}

/// An independent check of the spectral integral: tan substitution and a
/// fine midpoint rule on a 2-DOF system under a correlation-type force.
#[test]
fn correlation_excited_two_dof_matches_brute_force_quadrature() {
    let e = Engine::new().unwrap();
    let text = "[model]\nname = \"2dof\"\nstructure = \"chain\"\n[[bodies]]\nname = \"a\"\nmass = 3.0\n[[bodies]]\nname = \"b\"\nmass = 1.0\n[[links]]\nname = \"k1\"\nbodies = [\"a\", \"ground\"]\nstiffness = 300.0\ndamping = 1.5\n[[links]]\nname = \"k2\"\nbodies = [\"b\", \"a\"]\nstiffness = 80.0\ndamping = 0.1\n[[excitations]]\nname = \"f\"\nkind = \"random\"\nbody = \"b\"\ncorrelation = { variance = 2.0, alpha = 1.5, beta = 6.0 }\n";
    let model = e.parse_model("2dof.toml", text).unwrap();
    let sys = e.assemble(&model).unwrap();
    let (a, d, b) = (1.5_f64, 2.0_f64, 6.0_f64);
    let s = |w: f64| {
        (2.0 * a * d * (a * a + b * b) / std::f64::consts::PI) / ((w * w - a * a - b * b).powi(2) + 4.0 * a * a * w * w)
    };
    // var of coordinate 1 (body b): 2 * int_0^inf |H_{11}|^2 S, omega = tan(theta)
    let steps = 2_000_000;
    let h = std::f64::consts::FRAC_PI_2 / steps as f64;
    let mut var = 0.0;
    for i in 0..steps {
        let th = (i as f64 + 0.5) * h;
        let w = th.tan();
        let z = DMatrix::from_fn(2, 2, |r, c| {
            nalgebra::Complex::new(sys.stiffness[(r, c)] - w * w * sys.mass[(r, c)], w * sys.damping[(r, c)])
        });
        let hinv = z.try_inverse().unwrap();
        var += 2.0 * hinv[(1, 1)].norm_sqr() * s(w) * (1.0 + w * w) * h;
    }
    for method in ["lyapunov", "sign", "correlation", "spectral"] {
        let sol = solve(&e, &model, method);
        assert!((sol.dispersion[(1, 1)] - var).abs() <= 1e-6 * var, "{method}: {} vs {var}", sol.dispersion[(1, 1)]);
    }
    // the beta = 0 limit D e^{-alpha|t|}(1 + alpha|t|), solved in its own closed form by the correlation method
    let zero = e.parse_model("2dof.toml", &text.replace("beta = 6.0", "beta = 0.0")).unwrap();
    let (a0, c0) = (solve(&e, &zero, "lyapunov"), solve(&e, &zero, "correlation"));
    assert!(rel(&c0.dispersion, &a0.dispersion) <= 1e-10, "{:e}", rel(&c0.dispersion, &a0.dispersion));
    assert!(rel(c0.velocity_dispersion.as_ref().unwrap(), a0.velocity_dispersion.as_ref().unwrap()) <= 1e-10);
}

/// Planar and spatial models, several excitations including moments.
#[test]
fn planar_and_spatial_models_agree() {
    let e = Engine::new().unwrap();
    let planar = r#"[model]
name = "bar"
structure = "planar"
[[bodies]]
name = "bar"
mass = 120.0
inertia = 35.0
[[links]]
name = "left"
bodies = ["bar", "ground"]
at = [-0.8, 0.0]
stiffness = [2e3, 4e4]
damping = [50.0, 300.0]
[[links]]
name = "right"
bodies = ["bar", "ground"]
at = [0.9, 0.1]
stiffness = [1e3, 3e4]
damping = [20.0, 100.0]
[[excitations]]
name = "heave"
kind = "random"
body = "bar"
dof = "y"
correlation = { variance = 1e4, alpha = 2.0, beta = 9.0 }
[[excitations]]
name = "pitch"
kind = "random"
body = "bar"
dof = "phi"
correlation = { variance = 400.0, alpha = 1.0, beta = 0.0 }
[[outputs]]
name = "nose"
kind = "displacement"
body = "bar"
axis = "y"
at = [1.5, 0.0]
"#;
    let mut spatial = String::from("[model]\nname = \"block\"\nstructure = \"spatial\"\n[[bodies]]\nname = \"block\"\nmass = 80.0\ninertia = [[6.0, 0.3, 0.1], [0.3, 9.0, 0.2], [0.1, 0.2, 12.0]]\nposition = [0.05, -0.02, 0.3]\n");
    for (i, (x, y)) in [(0.5, 0.4), (0.5, -0.3), (-0.6, 0.35), (-0.45, -0.4)].iter().enumerate() {
        spatial += &format!("[[links]]\nname = \"m{i}\"\nbodies = [\"block\", \"ground\"]\nat = [{x}, {y}, 0.0]\nstiffness = [{}, {}, {}]\ndamping = [{}, {}, {}]\n",
            2e4 + 3e3 * i as f64, 2.5e4, 6e4 - 5e3 * i as f64, 40.0 + 10.0 * i as f64, 60.0, 120.0);
    }
    spatial += "[[excitations]]\nname = \"fz\"\nkind = \"random\"\nbody = \"block\"\ndof = \"z\"\ncorrelation = { variance = 1e5, alpha = 3.0, beta = 40.0 }\n[[excitations]]\nname = \"mx\"\nkind = \"random\"\nbody = \"block\"\ndof = \"rx\"\nwhite = { intensity = 2.0 }\n";
    for text in [planar.to_string(), spatial] {
        let model = e.parse_model("m.toml", &text).unwrap();
        let a = solve(&e, &model, "lyapunov");
        let b = solve(&e, &model, "spectral");
        let r = rel(&b.dispersion, &a.dispersion);
        assert!(r <= 1e-6, "{}: {r:e}", model.name);
        let g = solve(&e, &model, "sign");
        let rg = rel(&g.dispersion, &a.dispersion);
        assert!(rg <= 1e-10, "{}: sign vs lyapunov {rg:e}", model.name);
        let c = solve(&e, &model, "correlation");
        let rc = rel(&c.dispersion, &a.dispersion);
        assert!(rc <= 1e-8, "{}: correlation {rc:e}", model.name);
    }
}

#[test]
fn no_stationary_response_without_damping_names_the_mode() {
    let e = Engine::new().unwrap();
    let text = "[model]\nname = \"undamped\"\nstructure = \"chain\"\n[[bodies]]\nname = \"m\"\nmass = 1.0\n[[bodies]]\nname = \"n\"\nmass = 1.0\n[[links]]\nname = \"k\"\nbodies = [\"m\", \"ground\"]\nstiffness = 4.0\ndamping = 1.0\n[[links]]\nname = \"k2\"\nbodies = [\"n\", \"ground\"]\nstiffness = 9.0\n[[excitations]]\nname = \"w\"\nkind = \"random\"\nbody = \"m\"\nwhite = { intensity = 1.0 }\n";
    let model = e.parse_model("u.toml", text).unwrap();
    let err = e.random(&model, None, 1e-10).unwrap_err().to_string();
    assert!(err.contains("no stationary response") && err.contains("undamped") && err.contains("3.0"), "{err}");
    let free = text.replace("[[links]]\nname = \"k2\"\nbodies = [\"n\", \"ground\"]\nstiffness = 9.0\n", "");
    let model = e.parse_model("f.toml", &free).unwrap();
    let err = e.random(&model, None, 1e-10).unwrap_err().to_string();
    assert!(err.contains("free rigid-body mode"), "{err}");
}

/// A rear wheel following the front one: spectral handles the delay, lyapunov
/// refuses it; the road profile (no shaping filter) is spectral's alone.
#[test]
fn delays_and_road_profiles_need_the_spectral_method() {
    let e = Engine::new().unwrap();
    let base = "[model]\nname = \"two wheels\"\nstructure = \"chain\"\n[[bodies]]\nname = \"f\"\nmass = 40.0\n[[bodies]]\nname = \"r\"\nmass = 40.0\n[[links]]\nname = \"ft\"\nbodies = [\"f\", \"ground\"]\nstiffness = 2e5\ndamping = 300.0\n[[links]]\nname = \"rt\"\nbodies = [\"r\", \"ground\"]\nstiffness = 2e5\ndamping = 300.0\n[[links]]\nname = \"frame\"\nbodies = [\"r\", \"f\"]\nstiffness = 5e4\ndamping = 100.0\n";
    let wheels = |law: &str, delay: f64| {
        format!("{base}[[excitations]]\nname = \"front\"\nkind = \"random\"\nlink = \"ft\"\n{law}\nsource = \"road\"\n[[excitations]]\nname = \"rear\"\nkind = \"random\"\nlink = \"rt\"\n{law}\nsource = \"road\"\ndelay = {delay}\n")
    };
    let corr = "correlation = { variance = 1e-4, alpha = 3.0, beta = 10.0 }";
    let m0 = e.parse_model("w.toml", &wheels(corr, 0.0)).unwrap();
    let (a, b) = (solve(&e, &m0, "lyapunov"), solve(&e, &m0, "spectral"));
    assert!(rel(&b.dispersion, &a.dispersion) <= 1e-6);
    let md = e.parse_model("w.toml", &wheels(corr, 0.15)).unwrap();
    let err = e.random(&md, Some("lyapunov"), 1e-10).unwrap_err().to_string();
    assert!(err.contains("delays"), "{err}");
    let delayed = solve(&e, &md, "spectral");
    // with a delay the two wheels decorrelate: the frame's relative motion grows
    let frame = |d: &DMatrix<f64>| d[(0, 0)] + d[(1, 1)] - 2.0 * d[(0, 1)];
    assert!(frame(&delayed.dispersion) > 1.5 * frame(&b.dispersion));
    // auto picks the one that applies
    assert_eq!(e.random(&md, None, 1e-10).unwrap().1.method, "spectral");
    let road = e
        .parse_model("w.toml", &wheels("road = { D = 5.782e-6, u = 2.08, velocity = 19.444, wavelength = 40.0 }", 0.2))
        .unwrap();
    let err = e.random(&road, Some("lyapunov"), 1e-10).unwrap_err().to_string();
    assert!(err.contains("no finite shaping filter"), "{err}");
    let r = solve(&e, &road, "spectral");
    assert!(r.dispersion[(0, 0)] > 0.0);
}

fn with_tau(e: &Engine, m: &Model, method: &str, tau: &[f64]) -> imita::RandomSolution {
    let o =
        imita::RandomOptions { method: Some(method.into()), tolerance: 1e-11, tau: tau.to_vec(), ..Default::default() };
    e.random_opts(m, &o).unwrap_or_else(|err| panic!("{method}: {err}")).1
}

/// SDOF under white noise: K(tau) = var e^{-zeta w tau} (cos w_d tau + zeta w / w_d sin w_d tau).
#[test]
fn correlation_functions_match_the_closed_form_and_each_other() {
    let e = Engine::new().unwrap();
    let (m, k, c, s0) = (2.0_f64, 50.0_f64, 0.8_f64, 0.3_f64);
    let text = format!("[model]\nname = \"sdof\"\nstructure = \"chain\"\n[[bodies]]\nname = \"m\"\nmass = {m}\n[[links]]\nname = \"k\"\nbodies = [\"m\", \"ground\"]\nstiffness = {k}\ndamping = {c}\n[[excitations]]\nname = \"w\"\nkind = \"random\"\nbody = \"m\"\nwhite = {{ intensity = {s0} }}\n");
    let model = e.parse_model("sdof.toml", &text).unwrap();
    let (w, var) = ((k / m).sqrt(), std::f64::consts::PI * s0 / (k * c));
    let z = c / (2.0 * m * w);
    let wd = w * (1.0 - z * z).sqrt();
    let tau = [0.0, 0.3, 1.0, 4.0];
    for (method, tol) in [("lyapunov", 1e-11), ("correlation", 1e-10), ("spectral", 1e-7)] {
        let s = with_tau(&e, &model, method, &tau);
        for (t, kq) in tau.iter().zip(&s.correlation) {
            let exact = var * (-z * w * t).exp() * ((wd * t).cos() + z * w / wd * (wd * t).sin());
            assert!((kq[(0, 0)] - exact).abs() <= tol * var, "{method} at {t}: {} vs {exact}", kq[(0, 0)]);
        }
    }
    // a chain with correlation-type forces: the three methods' K_qq(tau), full matrices
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let chain = e.parse_model("chain.toml", &random_chain(&mut rng, 6, 3)).unwrap();
    let tau = [0.05, 0.4, 1.5];
    let a = with_tau(&e, &chain, "lyapunov", &tau);
    let b = with_tau(&e, &chain, "correlation", &tau);
    let s = with_tau(&e, &chain, "spectral", &tau);
    for k in 0..tau.len() {
        let scale = a.dispersion.amax();
        assert!((&b.correlation[k] - &a.correlation[k]).amax() <= 1e-8 * scale, "correlation at {}", tau[k]);
        assert!((&s.correlation[k] - &a.correlation[k]).amax() <= 1e-6 * scale, "spectral at {}", tau[k]);
    }
}

/// The stationarity certificate without an eigen analysis (`damped_by_energy`): on seeded
/// random systems it never says "damped" where a mode decays slower than the ratio
/// (checked on the state matrix's eigenvalues), and says it for plainly damped ones.
#[test]
fn damped_by_energy_never_certifies_a_mode_below_the_ratio() {
    use nalgebra::DMatrix;
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let spd = |n: usize, floor: f64, rng: &mut rand_chacha::ChaCha8Rng| {
        let q = DMatrix::from_fn(n, n, |_, _| rng.random_range(-1.0..1.0));
        let scale = 10f64.powf(rng.random_range(-2.0..3.0));
        (&q * q.transpose() + DMatrix::identity(n, n) * floor) * scale
    };
    let (mut certified, mut refused) = (0, 0);
    for case in 0..200 {
        let n = 1 + case % 7;
        let a = spd(n, 0.1, &mut rng);
        let c = spd(n, 0.1, &mut rng);
        // damping from plainly definite down to singular and to tiny
        let b = match case % 4 {
            0 => spd(n, 0.5, &mut rng),
            1 => spd(n, 0.0, &mut rng) * 1e-13,
            2 => {
                let v = DMatrix::from_fn(n, 1, |_, _| rng.random_range(-1.0..1.0));
                &v * v.transpose()
            }
            _ => spd(n, 1e-3, &mut rng) * 10f64.powf(rng.random_range(-14.0..0.0)),
        };
        let s = imita::core::assemble::LinearSystem {
            coordinates: (0..n).map(|i| format!("b{i}.x")).collect(),
            mass: a.clone(),
            damping: b.clone(),
            stiffness: c.clone(),
            elements: vec![],
        };
        let ai = a.clone().try_inverse().unwrap();
        let mut f = DMatrix::<f64>::zeros(2 * n, 2 * n);
        f.view_mut((0, n), (n, n)).copy_from(&DMatrix::identity(n, n));
        f.view_mut((n, 0), (n, n)).copy_from(&(-&ai * &c));
        f.view_mut((n, n), (n, n)).copy_from(&(-&ai * &b));
        let worst = f.complex_eigenvalues().iter().map(|l| -l.re / l.norm()).fold(f64::INFINITY, f64::min);
        if s.damped_by_energy(1e-12) {
            certified += 1;
            assert!(worst > 1e-12, "case {case}: certified, but a mode has mu/|lambda| = {worst:e}");
        } else {
            refused += 1;
        }
        if n > 1 && case % 4 == 2 {
            assert!(!s.damped_by_energy(1e-12), "case {case}: rank-one damping certified");
        }
    }
    assert!(certified >= 50 && refused >= 50, "certified {certified}, refused {refused}");
}

/// On chains large and sparse enough (n >= 64) `modal` takes its eigenvector basis from
/// the mechanical pencil's shapes and the shaping filters' sparse solves (no dense
/// eigenvectors); it must still agree with Bartels-Stewart.
#[test]
fn modal_on_its_sparse_basis_and_sign_agree_with_lyapunov_on_large_chains() {
    let e = Engine::new().unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(77);
    for (n, nh) in [(80usize, 1usize), (120, 3), (200, 2)] {
        let text = random_chain(&mut rng, n, nh);
        let model = e.parse_model("chain.toml", &text).unwrap_or_else(|err| panic!("{err}\n{text}"));
        let a = solve(&e, &model, "lyapunov");
        let b = solve(&e, &model, "modal");
        let g = solve(&e, &model, "sign");
        for (s, tol) in [(&b, 1e-8), (&g, 1e-10)] {
            let r = rel(&s.dispersion, &a.dispersion);
            assert!(r <= tol, "n = {n}: {} vs lyapunov {r:e}", s.method);
            let rv = rel(s.velocity_dispersion.as_ref().unwrap(), a.velocity_dispersion.as_ref().unwrap());
            assert!(rv <= tol, "n = {n}: {} velocities {rv:e}", s.method);
        }
        for s in [&a, &b, &g] {
            let res = s.residual.unwrap_or_else(|| panic!("{} reports no residual", s.method));
            assert!(res <= 1e-13, "n = {n}: {}'s residual {res:.1e}", s.method);
        }
    }
}

/// Every body critically damped on the ground and weakly coupled (the bench's `--critical`
/// chain at 50 bodies): each mode is one of a nearly defective pair, so the eigenvector
/// basis is ill-conditioned. `modal` refuses, saying why, where the backend's basis exceeds
/// its bound (faer's does, kappa near 1e13; LAPACK's stays below it) and is right where it
/// answers. `sign`, which needs no basis, answers, and so does the automatic choice. Every answer has a small residual and
/// agrees with the correlation method's quadrature, which needs no basis.
#[test]
fn nearly_defective_chain_is_refused_or_solved_right_by_modal_and_solved_by_sign_and_the_automatic_choice() {
    let e = Engine::new().unwrap();
    let mut s = String::from("[model]\nname = \"critical chain\"\nstructure = \"chain\"\n");
    let n = 50;
    for i in 0..n {
        s += &format!("[[bodies]]\nname = \"b{i}\"\nmass = {}\n", (i % 5 + 1) as f64);
    }
    for i in 0..n {
        let (m, k) = ((i % 5 + 1) as f64, [1e4, 2e4, 3e4][i % 3]);
        s += &format!(
            "[[links]]\nname = \"g{i}\"\nbodies = [\"b{i}\", \"ground\"]\nstiffness = {k}\ndamping = {}\n",
            2.0 * (k * m).sqrt()
        );
        if i > 0 {
            s +=
                &format!("[[links]]\nname = \"k{i}\"\nbodies = [\"b{i}\", \"b{}\"]\nstiffness = {}\n", i - 1, 1e-3 * k);
        }
    }
    s += "[[excitations]]\nname = \"f\"\nkind = \"random\"\nbody = \"b3\"\ncorrelation = { variance = 1.0, alpha = 1.0, beta = 5.0 }\n";
    let model = e.parse_model("critical.toml", &s).unwrap_or_else(|err| panic!("{err}\n{s}"));
    let quadrature = solve(&e, &model, "correlation");
    let mut answers = vec![e.random(&model, None, 1e-11).unwrap().1, solve(&e, &model, "sign")];
    match e.random(&model, Some("modal"), 1e-11) {
        Err(err) => assert!(err.to_string().contains("ill-conditioned"), "{err}"),
        Ok((_, s)) => answers.push(s),
    }
    for s in &answers {
        let res = s.residual.unwrap_or_else(|| panic!("{} reports no residual", s.method));
        assert!(res <= 1e-13, "{}: residual {res:.1e}", s.method);
        let r = rel(&s.dispersion, &quadrature.dispersion);
        assert!(r <= 1e-8, "{} against correlation: {r:.1e}", s.method);
    }
}
