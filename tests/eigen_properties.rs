//! Property tests on seeded random models: every method and backend computes
//! the same eigenvalues, and each eigenvalue satisfies det(l^2 A + l B + C) = 0.

use imita::core::C64;
use imita::{EigenOptions, Engine};
use nalgebra::DMatrix;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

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

fn lambdas(sol: &imita::EigenSolution) -> Vec<C64> {
    sol.modes.iter().map(|m| C64::new(-m.mu, m.nu)).collect()
}

/// Smallest singular value of Q(l) = l^2 A + l B + C relative to the size of its terms.
fn relative_singularity(a: &DMatrix<f64>, b: &DMatrix<f64>, c: &DMatrix<f64>, l: C64) -> f64 {
    let to_c = |m: &DMatrix<f64>| m.map(|x| C64::new(x, 0.0));
    let q = to_c(a) * (l * l) + to_c(b) * l + to_c(c);
    let sv = q.singular_values();
    let size = l.norm_sqr() * a.norm() + l.norm() * b.norm() + c.norm();
    sv.min() / size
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
