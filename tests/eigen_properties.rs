//! Property tests on seeded random models: every method and backend computes
//! the same eigenvalues, and each eigenvalue satisfies det(l^2 A + l B + C) = 0.

use imita::core::C64;
use imita::{EigenOptions, Engine};
use nalgebra::DMatrix;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::common;
use common::relative_singularity;

/// A random chain of `n` bodies: each tied to the previous one and some to
/// ground; damping classical (`B = alpha A + beta C`) or not.
fn random_chain(rng: &mut ChaCha8Rng, n: usize, classical: bool) -> String {
    let mut s = String::from("[model]\nname = \"random chain\"\nstructure = \"chain\"\n");
    let masses: Vec<f64> = (0..n).map(|_| rng.random_range(0.5..50.0)).collect();
    for (i, m) in masses.iter().enumerate() {
        s += &format!("[[bodies]]\nname = \"b{i}\"\nmass = {m}\n");
    }
    let (alpha, beta) = (rng.random_range(0.0..0.5), rng.random_range(0.0..1e-3));
    for i in 0..n {
        let k = 10f64.powf(rng.random_range(2.0..6.0));
        let other = if i == 0 { "ground".to_string() } else { format!("b{}", i - 1) };
        let c = if classical { beta * k } else { rng.random_range(0.0..0.05) * k.sqrt() };
        s += &format!("[[links]]\nname = \"k{i}\"\nbodies = [\"b{i}\", \"{other}\"]\nstiffness = {k}\ndamping = {c}\n");
        if classical && alpha > 0.0 {
            s += &format!(
                "[[links]]\nname = \"a{i}\"\nbodies = [\"b{i}\", \"ground\"]\ndamping = {}\n",
                alpha * masses[i]
            );
        } else if !classical && rng.random_bool(0.3) {
            s += &format!(
                "[[links]]\nname = \"g{i}\"\nbodies = [\"b{i}\", \"ground\"]\nstiffness = {}\n",
                10f64.powf(rng.random_range(2.0..5.0))
            );
        }
    }
    s
}

/// The names of every registered linear algebra backend (LAPACK too in a build with
/// `--features lapack`).
fn backends(e: &Engine) -> Vec<String> {
    let names: Vec<String> = e.registry().linalg_backends().into_iter().map(|(m, _)| m.name).collect();
    assert!(names.iter().any(|n| n == "faer") && names.iter().any(|n| n == "nalgebra"), "{names:?}");
    names
}

fn lambdas(sol: &imita::EigenSolution) -> Vec<C64> {
    sol.modes.iter().map(|m| C64::new(-m.mu, m.nu)).collect()
}

#[test]
fn methods_and_backends_agree_on_random_chains() {
    let e = Engine::new().unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(2026);
    for trial in 0..24 {
        let n = [1, 2, 3, 5, 10, 20, 35, 50][trial % 8];
        let classical = trial % 2 == 0;
        let text = random_chain(&mut rng, n, classical);
        let model = e.parse_model("random.toml", &text).unwrap();
        let run = |method: &str, linalg: &str| {
            e.eigen(&model, &EigenOptions { method: Some(method.into()), linalg: Some(linalg.into()), shapes: false })
                .unwrap_or_else(|err| panic!("trial {trial} {method}/{linalg}: {err}"))
        };
        let reference = lambdas(&run("state-space", "faer"));
        let mut others = vec![("state-space/nalgebra", lambdas(&run("state-space", "nalgebra")))];
        if classical {
            others.push(("classical/faer", lambdas(&run("classical", "faer"))));
            others.push(("classical/nalgebra", lambdas(&run("classical", "nalgebra"))));
        } else {
            let c = e.eigen(&model, &EigenOptions { method: Some("classical".into()), ..Default::default() });
            assert!(c.is_err(), "classical must refuse non-classical damping (trial {trial})");
        }
        let scale = reference.iter().map(|l| l.norm()).fold(0.0, f64::max);
        for (name, ls) in others {
            assert_eq!(ls.len(), reference.len(), "trial {trial} {name}");
            for (x, y) in ls.iter().zip(&reference) {
                assert!((x - y).norm() <= 1e-9 * y.norm() + 1e-12 * scale, "trial {trial} n={n} {name}: {x} vs {y}");
            }
        }
        let sys = e.assemble(&model).unwrap();
        for l in &reference {
            let s = relative_singularity(&sys.mass, &sys.damping, &sys.stiffness, *l);
            assert!(s < 1e-9, "trial {trial}: Q({l}) not singular: {s:.2e}");
        }
        // mode count: one per pair, one per real eigenvalue: 2n eigenvalues in all
        let total: usize = reference.iter().map(|l| if l.im > 0.0 { 2 } else { 1 }).sum();
        assert_eq!(total, 2 * n, "trial {trial}");
    }
}

/// A chain of `n` bodies with cross links every `every` bodies; `period` > 0 repeats the
/// parameters with that period, so that far-apart identical cells give eigenvalues
/// equal to the QR algorithm's accuracy (eigenspaces of dimension above one).
fn cross_linked_chain(rng: &mut ChaCha8Rng, n: usize, every: usize, period: usize) -> String {
    let mut s = String::from("[model]\nname = \"cross-linked chain\"\nstructure = \"chain\"\n");
    let draw: Vec<(f64, f64, f64)> =
        (0..n).map(|_| (rng.random_range(1.0..5.0), rng.random_range(1e4..3e4), rng.random_range(1.0..5.0))).collect();
    let at = |i: usize| if period > 0 { draw[i % period] } else { draw[i] };
    for i in 0..n {
        s += &format!("[[bodies]]\nname = \"b{i}\"\nmass = {}\n", at(i).0);
    }
    for i in 0..n {
        let other = if i == 0 { "ground".to_string() } else { format!("b{}", i - 1) };
        let (_, k, c) = at(i);
        s += &format!("[[links]]\nname = \"k{i}\"\nbodies = [\"b{i}\", \"{other}\"]\nstiffness = {k}\ndamping = {c}\n");
        if i >= every && i % every == 0 {
            s += &format!(
                "[[links]]\nname = \"x{i}\"\nbodies = [\"b{i}\", \"b{}\"]\nstiffness = 5000.0\ndamping = 1.0\n",
                i - every
            );
        }
    }
    s
}

#[test]
fn shapes_of_large_sparse_chains_are_eigenvectors_with_every_backend() {
    // n >= 64 and sparse: the shapes come from inverse iteration on the pencil, after
    // the eigenvalues alone; the periodic chains have eigenspaces of dimension above one
    let e = Engine::new().unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(23);
    for (trial, (n, every, period)) in [(80, 10, 0), (150, 25, 0), (150, 25, 30), (240, 20, 12)].into_iter().enumerate()
    {
        let text = cross_linked_chain(&mut rng, n, every, period);
        let model = e.parse_model("chain.toml", &text).unwrap();
        let sys = e.assemble(&model).unwrap();
        let to_c = |m: &DMatrix<f64>| m.map(|x| C64::new(x, 0.0));
        let (a, b, c) = (to_c(&sys.mass), to_c(&sys.damping), to_c(&sys.stiffness));
        let values = lambdas(
            &e.eigen(
                &model,
                &EigenOptions { method: Some("state-space".into()), linalg: Some("faer".into()), shapes: false },
            )
            .unwrap(),
        );
        for linalg in backends(&e) {
            let linalg = linalg.as_str();
            let opts = EigenOptions { method: Some("state-space".into()), linalg: Some(linalg.into()), shapes: true };
            let sol = e.eigen(&model, &opts).unwrap();
            assert_eq!(sol.modes.len(), values.len(), "trial {trial} {linalg}");
            let mut shapes: Vec<nalgebra::DVector<C64>> = Vec::new();
            for (mode, v) in sol.modes.iter().zip(&values) {
                let l = C64::new(-mode.mu, mode.nu);
                assert!((l - v).norm() <= 1e-9 * v.norm(), "trial {trial} {linalg}: {l} vs {v} without shapes");
                let x = nalgebra::DVector::from_vec(mode.shape.clone().expect("a shape"));
                let r = (&a * (l * l) + &b * l + &c) * &x;
                let size = l.norm_sqr() * sys.mass.norm() + l.norm() * sys.damping.norm() + sys.stiffness.norm();
                let eta = r.norm() / (size * x.norm());
                assert!(eta <= 1e-10, "trial {trial} {linalg}: shape of {l} has backward error {eta:.2e}");
                shapes.push(x);
            }
            assert_equal_eigenvalues_have_independent_shapes(&values, &shapes, &format!("trial {trial} {linalg}"));
        }
    }
}

/// Eigenvalues equal to 1e-10 (connected under that relation, found here from the
/// values, not by the code under test) have shapes independent as a set: the smallest
/// singular value of their unit shapes side by side is at least 1e-3 (for two shapes,
/// not parallel to within 1e-6).
fn assert_equal_eigenvalues_have_independent_shapes(values: &[C64], shapes: &[nalgebra::DVector<C64>], what: &str) {
    let n = values.len();
    let mut root: Vec<usize> = (0..n).collect();
    fn find(root: &mut [usize], mut i: usize) -> usize {
        while root[i] != i {
            i = root[i];
        }
        i
    }
    for i in 0..n {
        for j in i + 1..n {
            if (values[i] - values[j]).norm() <= 1e-10 * values[i].norm() {
                let (ri, rj) = (find(&mut root, i), find(&mut root, j));
                root[ri.max(rj)] = ri.min(rj);
            }
        }
    }
    let mut sets: std::collections::BTreeMap<usize, Vec<usize>> = Default::default();
    for i in 0..n {
        let r = find(&mut root, i);
        sets.entry(r).or_default().push(i);
    }
    for set in sets.values().filter(|s| s.len() > 1) {
        let side = DMatrix::from_fn(shapes[0].len(), set.len(), |r, c| shapes[set[c]][r] / shapes[set[c]].norm());
        let smallest = side.singular_values().min();
        assert!(
            smallest >= 1e-3,
            "{what}: {} equal eigenvalues at {} have dependent shapes (smallest singular value {smallest:.1e})",
            set.len(),
            values[set[0]]
        );
    }
}

/// `copies` uncoupled copies of one random chain of `n` bodies, each tied to ground:
/// every eigenvalue of multiplicity `copies`.
fn uncoupled_copies(rng: &mut ChaCha8Rng, n: usize, copies: usize) -> String {
    let mut s = String::from("[model]\nname = \"copies\"\nstructure = \"chain\"\n");
    let draw: Vec<(f64, f64, f64)> =
        (0..n).map(|_| (rng.random_range(1.0..5.0), rng.random_range(1e4..3e4), rng.random_range(1.0..5.0))).collect();
    for c in 0..copies {
        for (i, (m, _, _)) in draw.iter().enumerate() {
            s += &format!("[[bodies]]\nname = \"c{c}b{i}\"\nmass = {m}\n");
        }
    }
    for c in 0..copies {
        for (i, (_, k, d)) in draw.iter().enumerate() {
            let other = if i == 0 { "ground".to_string() } else { format!("c{c}b{}", i - 1) };
            s += &format!(
                "[[links]]\nname = \"c{c}k{i}\"\nbodies = [\"c{c}b{i}\", \"{other}\"]\nstiffness = {k}\ndamping = {d}\n"
            );
        }
    }
    s
}

#[test]
fn multiple_eigenvalues_get_independent_shapes_on_the_dense_and_the_sparse_path_with_every_backend() {
    // 4 copies of 12 bodies (n = 48: the dense path) and 4 copies of 20 (n = 80: the
    // sparse pencil): every eigenvalue fourfold, its eigenspace of dimension 4
    let e = Engine::new().unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    for bodies in [12, 20] {
        let text = uncoupled_copies(&mut rng, bodies, 4);
        let model = e.parse_model("copies.toml", &text).unwrap();
        for linalg in backends(&e) {
            let linalg = linalg.as_str();
            // the dense path's vectors carry the state matrix's rounding (eps times its
            // norm, not the mode's size): 1.2e-10 measured at the lowest mode
            let bound = if bodies * 4 < 64 { 1e-9 } else { 1e-10 };
            let what = format!("{bodies} bodies a copy, {linalg}");
            let (values, shapes) = shapes_held_to(&e, &model, linalg, 4 * bodies, bound, &what);
            assert_equal_eigenvalues_have_independent_shapes(&values, &shapes, &what);
        }
    }
}

#[test]
fn two_identical_bodies_and_a_critically_damped_oscillator_get_their_shapes_with_every_backend() {
    // groups too small for the pencil's block inverse iteration (n / 4): two uncoupled
    // identical bodies, a double eigenvalue with a plane of shapes; one critically damped
    // body, a defective double eigenvalue with one shape
    let e = Engine::new().unwrap();
    let two = "[model]\nname = \"two\"\nstructure = \"chain\"\n[[bodies]]\nname = \"a\"\nmass = 1.0\n\
               [[bodies]]\nname = \"b\"\nmass = 1.0\n[[links]]\nname = \"ka\"\nbodies = [\"a\", \"ground\"]\n\
               stiffness = 100.0\ndamping = 1.0\n[[links]]\nname = \"kb\"\nbodies = [\"b\", \"ground\"]\n\
               stiffness = 100.0\ndamping = 1.0\n";
    let critical = "[model]\nname = \"critical\"\nstructure = \"chain\"\n[[bodies]]\nname = \"a\"\nmass = 1.0\n\
                    [[links]]\nname = \"k\"\nbodies = [\"a\", \"ground\"]\nstiffness = 100.0\ndamping = 20.0\n";
    for (text, modes) in [(two, 2), (critical, 2)] {
        let model = e.parse_model("small.toml", text).unwrap();
        for linalg in backends(&e) {
            let linalg = linalg.as_str();
            // the defective eigenvalue is known to the QR algorithm to about sqrt(eps)
            let what = format!("{}, {linalg}", model.name);
            let (values, shapes) = shapes_held_to(&e, &model, linalg, modes, 1e-7, &what);
            if model.name == "two" {
                assert_equal_eigenvalues_have_independent_shapes(&values, &shapes, &format!("two bodies, {linalg}"));
            }
        }
    }
}

/// The eigenvalues and shapes of `state-space` on `linalg`: `modes` of them, each shape's
/// backward error on $\lambda^2 A + \lambda B + C$ at most `bound`.
fn shapes_held_to(
    e: &Engine,
    model: &imita::Model,
    linalg: &str,
    modes: usize,
    bound: f64,
    what: &str,
) -> (Vec<C64>, Vec<nalgebra::DVector<C64>>) {
    let sys = e.assemble(model).unwrap();
    let to_c = |m: &DMatrix<f64>| m.map(|x| C64::new(x, 0.0));
    let (a, b, c) = (to_c(&sys.mass), to_c(&sys.damping), to_c(&sys.stiffness));
    let opts = EigenOptions { method: Some("state-space".into()), linalg: Some(linalg.into()), shapes: true };
    let sol = e.eigen(model, &opts).unwrap_or_else(|err| panic!("{what}: {err}"));
    assert_eq!(sol.modes.len(), modes, "{what}");
    let values = lambdas(&sol);
    let shapes: Vec<nalgebra::DVector<C64>> =
        sol.modes.iter().map(|m| nalgebra::DVector::from_vec(m.shape.clone().expect("a shape"))).collect();
    for (l, x) in values.iter().zip(&shapes) {
        let size = l.norm_sqr() * sys.mass.norm() + l.norm() * sys.damping.norm() + sys.stiffness.norm();
        let eta = ((&a * (l * l) + &b * *l + &c) * x).norm() / (size * x.norm());
        assert!(eta <= bound, "{what}: shape of {l} has backward error {eta:.2e}");
    }
    (values, shapes)
}
