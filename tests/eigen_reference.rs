//! Eigenvalues against independent answers: the published Table 4 of the
//! crumbling-machine paper, closed forms of 2-DOF and rigid-body systems, and
//! LAPACK (dgeev) reference values. Every method and backend is held to them.

use imita::{EigenOptions, Engine, Model};

fn engine() -> Engine {
    Engine::new().expect("registry")
}

fn crumbling(m1: f64, m2: f64, ratio: f64, c0: f64, c2: f64) -> String {
    format!(
        r#"
[model]
name = "crumbling"
structure = "chain"
[[bodies]]
name = "m1"
mass = {m1}
[[bodies]]
name = "m2"
mass = {m2}
[[bodies]]
name = "m3"
mass = {m3}
[[links]]
name = "c"
bodies = ["m3", "ground"]
stiffness = 100e3
damping = 2e3
[[links]]
name = "c0"
bodies = ["m2", "m3"]
stiffness = {c0}
[[links]]
name = "c2"
bodies = ["m1", "m2"]
stiffness = {c2}
damping = 2e3
"#,
        m3 = ratio * m2
    )
}

/// Every (method, backend) pair that applies to the model.
fn all_solutions(e: &Engine, m: &Model) -> Vec<imita::EigenSolution> {
    let mut out = Vec::new();
    for method in ["state-space", "classical"] {
        for linalg in ["nalgebra", "faer"] {
            let o = EigenOptions { method: Some(method.into()), linalg: Some(linalg.into()), shapes: false };
            match e.eigen(m, &o) {
                Ok(s) => out.push(s),
                Err(imita::AnalysisError::Unsupported { .. }) => {}
                Err(err) => panic!("{method}/{linalg}: {err}"),
            }
        }
    }
    assert!(!out.is_empty());
    out
}

/// Table 4 of seed 000 (optima 1, 3 and 4 of Table 3), to the printed digits.
/// Optimum 1's mu_1 is printed 3.53; the parameters give 3.5465 (a rounding
/// slip of the table of about 0.5%), so it is held to 3.55 +- 0.005.
/// Optimum 2 is left out: its printed eigenvalues (nu_1 = 199) do not follow
/// from its printed parameters.
#[test]
fn crumbling_machine_reproduces_table_4() {
    let e = engine();
    // (m1, m2, m3/m2, c0, c2), [(mu, tol), (nu, tol)] for modes 3, 2, 1 of the table (ascending nu)
    let cases: [((f64, f64, f64, f64, f64), [(f64, f64, f64, f64); 3]); 3] = [
        (
            (210.0, 1870.0, 9.9, 9614e3, 1094e3),
            [(0.049, 0.0005, 2.2, 0.05), (1.76, 0.005, 63.4, 0.05), (3.55, 0.005, 86.0, 0.05)],
        ),
        (
            (220.0, 1700.0, 2.0, 4718e3, 1200e3),
            [(0.19, 0.005, 4.3, 0.05), (0.69, 0.005, 58.8, 0.05), (4.55, 0.005, 82.7, 0.05)],
        ),
        (
            (230.0, 1800.0, 2.5, 5973e3, 1383e3),
            [(0.15, 0.005, 3.9, 0.05), (0.66, 0.005, 61.7, 0.05), (4.31, 0.005, 87.16, 0.005)],
        ),
    ];
    for ((m1, m2, r, c0, c2), expect) in cases {
        let model = e.parse_model("table4.toml", &crumbling(m1, m2, r, c0, c2)).unwrap();
        for sol in all_solutions(&e, &model) {
            assert_eq!(sol.modes.len(), 3);
            for (md, (mu, tmu, nu, tnu)) in sol.modes.iter().zip(expect) {
                assert!((md.mu - mu).abs() <= tmu, "{}: mu {} vs {mu}", sol.method, md.mu);
                assert!((md.nu - nu).abs() <= tnu, "{}: nu {} vs {nu}", sol.method, md.nu);
            }
        }
    }
}

/// Stable roots of w^4 - s w^2 + p = 0 (two squared frequencies).
fn squared_frequencies(s: f64, p: f64) -> (f64, f64) {
    let big = 0.5 * (s + (s * s - 4.0 * p).sqrt());
    (p / big, big)
}

/// lambda of lambda^2 + b lambda + w2 = 0 with Im >= 0 (underdamped).
fn damped(b: f64, w2: f64) -> (f64, f64) {
    (0.5 * b, 0.5 * (4.0 * w2 - b * b).sqrt())
}

fn two_mass(k1: f64, k2: f64, m1: f64, m2: f64, alpha: f64, beta: f64) -> String {
    // ground -(k1)- m1 -(k2)- m2, damping B = alpha A + beta C built link by link:
    // a grounded damper alpha*m on each body plus beta*k on each spring.
    format!(
        r#"
[model]
name = "two masses"
structure = "chain"
[[bodies]]
name = "a"
mass = {m1}
[[bodies]]
name = "b"
mass = {m2}
[[links]]
name = "k1"
bodies = ["a", "ground"]
stiffness = {k1}
damping = {d1}
[[links]]
name = "k2"
bodies = ["b", "a"]
stiffness = {k2}
damping = {d2}
[[links]]
name = "mass_damping_b"
bodies = ["b", "ground"]
damping = {d3}
"#,
        d1 = alpha * m1 + beta * k1,
        d2 = beta * k2,
        d3 = alpha * m2,
    )
}

/// Proportionally damped 2-DOF: each mode solves lambda^2 + (alpha + beta w^2) lambda + w^2 = 0,
/// w^2 from det(C - w^2 A) = 0. Includes the badly scaled case (1e9 beside 1), at 1e-9.
#[test]
fn proportionally_damped_two_mass_matches_closed_form_even_badly_scaled() {
    let e = engine();
    for &(k1, k2, m1, m2) in
        &[(1.0_f64, 1.0_f64, 1.0_f64, 1.0_f64), (1.0, 1e9, 1.0, 1.0), (3.0e4, 2.0e9, 2.5, 0.5), (1e9, 1.0, 1.0, 1.0)]
    {
        let (alpha, beta) = (0.01, 1e-4 / (k1.max(k2) / 1.0).sqrt());
        let model = e.parse_model("two.toml", &two_mass(k1, k2, m1, m2, alpha, beta)).unwrap();
        // det([[k1+k2 - w2 m1, -k2], [-k2, k2 - w2 m2]]) = 0
        let s = (k1 + k2) / m1 + k2 / m2;
        let p = k1 * k2 / (m1 * m2);
        let (w2a, w2b) = squared_frequencies(s, p);
        let expect = [damped(alpha + beta * w2a, w2a), damped(alpha + beta * w2b, w2b)];
        for sol in all_solutions(&e, &model) {
            assert_eq!(sol.modes.len(), 2, "{}", sol.method);
            for (md, (mu, nu)) in sol.modes.iter().zip(expect) {
                let lam = (mu * mu + nu * nu).sqrt();
                let err = ((md.mu - mu).powi(2) + (md.nu - nu).powi(2)).sqrt() / lam;
                assert!(
                    err <= 1e-9,
                    "{} k1={k1} k2={k2}: ({}, {}) vs ({mu}, {nu}): rel {err:.2e}",
                    sol.method,
                    md.mu,
                    md.nu
                );
            }
        }
    }
}

/// Non-classically damped 3-DOF against LAPACK dgeev (numpy.linalg.eigvals of W,
/// scripts/lapack_reference.py), to 1e-9 relative.
#[test]
fn non_classical_damping_matches_lapack() {
    let e = engine();
    let text = crumbling(210.0, 1870.0, 9.9, 9614e3, 1094e3);
    let model = e.parse_model("lapack.toml", &text).unwrap();
    // numpy 2.x (OpenBLAS LAPACK) eigenvalues with Im >= 0, ascending Im
    let lapack = [
        (-0.048548997574284_f64, 2.202975508824912_f64),
        (-1.755628510481067, 63.389180783985978),
        (-3.546502708935028, 86.005495020155109),
    ];
    let sols = all_solutions(&e, &model);
    assert_eq!(sols.len(), 2, "classical must refuse, both backends of state-space apply");
    for sol in sols {
        for (md, (re, im)) in sol.modes.iter().zip(lapack) {
            let lam = (re * re + im * im).sqrt();
            let err = ((-md.mu - re).powi(2) + (md.nu - im).powi(2)).sqrt() / lam;
            assert!(err <= 1e-9, "{}: ({}, {}) vs ({re}, {im}): {err:.2e}", sol.method, -md.mu, md.nu);
        }
    }
}

/// A rigid bar on two vertical springs and one horizontal one (planar), and a
/// rigid block on four corner springs (spatial): decoupled closed forms.
#[test]
fn rigid_bodies_on_springs_match_closed_forms() {
    let e = engine();
    let (m, izz, k, kx, a) = (120.0, 35.0, 4.0e4, 1.5e4, 0.8);
    let planar = format!(
        r#"
[model]
name = "bar"
structure = "planar"
[[bodies]]
name = "bar"
mass = {m}
inertia = {izz}
position = [0.0, 0.0]
[[links]]
name = "left"
bodies = ["bar", "ground"]
at = [-{a}, 0.0]
stiffness = [0.0, {k}]
[[links]]
name = "right"
bodies = ["bar", "ground"]
at = [{a}, 0.0]
stiffness = [0.0, {k}]
[[links]]
name = "horizontal"
bodies = ["bar", "ground"]
at = [0.0, 0.0]
stiffness = [{kx}, 0.0]
"#
    );
    let model = e.parse_model("bar.toml", &planar).unwrap();
    let mut expect = [kx / m, 2.0 * k / m, 2.0 * k * a * a / izz].map(f64::sqrt);
    expect.sort_by(f64::total_cmp);
    for sol in all_solutions(&e, &model) {
        assert_eq!(sol.modes.len(), 3);
        for (md, w) in sol.modes.iter().zip(expect) {
            assert!((md.nu - w).abs() <= 1e-11 * w && md.mu.abs() <= 1e-9 * w, "{}: {} vs {w}", sol.method, md.nu);
        }
    }

    let (ixx, iyy, izz, b) = (20.0, 30.0, 45.0, 0.5);
    let mut spatial = format!(
        "[model]\nname = \"block\"\nstructure = \"spatial\"\n[[bodies]]\nname = \"block\"\nmass = {m}\ninertia = [{ixx}, {iyy}, {izz}]\nposition = [0.0, 0.0, 0.0]\n"
    );
    for (i, (sx, sy)) in [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)].iter().enumerate() {
        spatial += &format!(
            "[[links]]\nname = \"s{i}\"\nbodies = [\"block\", \"ground\"]\nat = [{}, {}, 0.0]\nstiffness = [{k}, {k}, {k}]\n",
            sx * a,
            sy * b
        );
    }
    let model = e.parse_model("block.toml", &spatial).unwrap();
    let mut expect = [
        4.0 * k / m,
        4.0 * k / m,
        4.0 * k / m,
        4.0 * k * b * b / ixx,
        4.0 * k * a * a / iyy,
        4.0 * k * (a * a + b * b) / izz,
    ]
    .map(f64::sqrt);
    expect.sort_by(f64::total_cmp);
    for sol in all_solutions(&e, &model) {
        assert_eq!(sol.modes.len(), 6);
        for (md, w) in sol.modes.iter().zip(expect) {
            assert!((md.nu - w).abs() <= 1e-10 * w, "{}: {} vs {w}", sol.method, md.nu);
        }
    }
}

/// A body attached to nothing has a free rigid-body mode: eigen still works and
/// reports the zero eigenvalue (no damping ratio) beside the closed-form one.
#[test]
fn unattached_body_gives_a_zero_eigenvalue() {
    let e = engine();
    let text = r#"
[model]
name = "free"
structure = "chain"
[[bodies]]
name = "held"
mass = 2.0
[[bodies]]
name = "loose"
mass = 3.0
[[links]]
name = "k"
bodies = ["held", "ground"]
stiffness = 8.0
"#;
    let model = e.parse_model("free.toml", text).unwrap();
    assert_eq!(model.unattached_bodies(), vec!["loose"]);
    for sol in all_solutions(&e, &model) {
        let zero: Vec<_> = sol.modes.iter().filter(|m| m.damping_ratio.is_none()).collect();
        assert!(!zero.is_empty(), "{}: {:?}", sol.method, sol.modes);
        let osc = sol.modes.iter().find(|m| m.nu > 0.0).expect("oscillating mode");
        assert!((osc.nu - 2.0).abs() < 1e-12, "{}: {}", sol.method, osc.nu);
    }
}

/// Badly scaled and non-classically damped (a contact stiffness of 1e9 beside 1,
/// masses 1e-3 and 1: frequencies 1 and 1e6 rad/s) against LAPACK dgeev
/// (scripts/lapack_reference.py), to 1e-9 relative, every method and backend that applies.
/// (On this case LAPACK itself agrees with the exact quartic roots to 3e-16.)
#[test]
fn badly_scaled_non_classical_damping_matches_lapack() {
    let e = engine();
    let text = "[model]\nname = \"stiff contact\"\nstructure = \"chain\"\n[[bodies]]\nname = \"a\"\nmass = 1e-3\n[[bodies]]\nname = \"b\"\nmass = 1.0\n[[links]]\nname = \"contact\"\nbodies = [\"a\", \"ground\"]\nstiffness = 1e9\ndamping = 10.0\n[[links]]\nname = \"soft\"\nbodies = [\"b\", \"a\"]\nstiffness = 1.0\ndamping = 0.01\n";
    let model = e.parse_model("stiff.toml", text).unwrap();
    let lapack = [(-0.0049999999900005015_f64, 0.9999874994219681_f64), (-5005.000000000007, 999987.4754090174)];
    let sols = all_solutions(&e, &model);
    assert_eq!(sols.len(), 2, "classical must refuse, both backends of state-space apply");
    for sol in sols {
        for (md, (re, im)) in sol.modes.iter().zip(lapack) {
            let lam = (re * re + im * im).sqrt();
            let err = ((-md.mu - re).powi(2) + (md.nu - im).powi(2)).sqrt() / lam;
            assert!(err <= 1e-9, "{}: ({}, {}) vs ({re}, {im}): {err:.2e}", sol.method, -md.mu, md.nu);
        }
    }
}

/// A 500-body chain whose cells repeat every 60 bodies (masses 1..5, stiffnesses 1e4..3e4,
/// dampings 2..5 in cycles): its eigenvalues come in clusters of up to eight that agree
/// to 1e-14. The Rayleigh refinement had moved one eigenvalue of such a cluster by 6e-7
/// (its vector mixes the cluster's); every computed eigenvalue must lie on LAPACK's.
#[test]
fn refinement_leaves_clustered_eigenvalues_on_lapacks() {
    let bodies = 500;
    let mut text = String::from("[model]\nname = \"cells\"\nstructure = \"chain\"\n");
    for i in 0..bodies {
        text += &format!("[[bodies]]\nname = \"b{i}\"\nmass = {}\n", (i % 5 + 1) as f64);
    }
    for i in 0..bodies {
        let other = if i == 0 { "ground".to_string() } else { format!("b{}", i - 1) };
        let k = [1e4, 2e4, 3e4][i % 3];
        let c = [2.0, 3.0, 4.0, 5.0][i % 4];
        text +=
            &format!("[[links]]\nname = \"k{i}\"\nbodies = [\"b{i}\", \"{other}\"]\nstiffness = {k}\ndamping = {c}\n");
    }
    let e = engine();
    let model = e.parse_model("cells.toml", &text).unwrap();
    // numpy.linalg.eigvals (dgeev) of its W: the clusters with 215.9 < Im < 216.1
    // (33 eigenvalues; within each cluster they agree to 1e-14 relative)
    let lapack = [
        (-5.192459627270463, 215.98466750004243, 8),
        (-4.098571488912228, 216.00670744706545, 1),
        (-4.098566288607033, 216.00677078760557, 8),
        (-4.0832095631102465, 216.02486598634195, 8),
        (-2.9920303705047333, 216.03234309387307, 8),
    ];
    for shapes in [false, true] {
        let o = EigenOptions { method: Some("state-space".into()), linalg: Some("faer".into()), shapes };
        let sol = e.eigen(&model, &o).unwrap();
        let window: Vec<_> = sol.modes.iter().filter(|m| m.nu > 215.9 && m.nu < 216.1).collect();
        assert_eq!(window.len(), 33, "shapes {shapes}");
        let mut counts = [0usize; 5];
        for m in window {
            let (k, err) = lapack
                .iter()
                .enumerate()
                .map(|(k, &(re, im, _))| (k, ((-m.mu - re).hypot(m.nu - im)) / re.hypot(im)))
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .unwrap();
            assert!(err < 1e-10, "shapes {shapes}: -{} + {} i is {err:.1e} from LAPACK's nearest", m.mu, m.nu);
            counts[k] += 1;
        }
        assert_eq!(counts.to_vec(), lapack.iter().map(|c| c.2).collect::<Vec<_>>(), "shapes {shapes}");
    }
}
