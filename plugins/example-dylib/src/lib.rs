//! # imita-example-dylib
//!
//! A method delivered as a shared library, to show (and test) imita's dynamic
//! plugins. Build it with `cargo build --release -p imita-example-dylib` and
//! load it with `imita --plugin target/release/libimita_example_dylib.so ...`
//! (or put the library in a directory named by `IMITA_PLUGIN_PATH`).
//!
//! It adds the random-response method `modal-lyapunov`: the covariance of the
//! system augmented with its shaping filters, $F X + X F^T + R = 0$, by
//! diagonalizing $F = V \Lambda V^{-1}$. With $\tilde R = V^{-1} R V^{-H}$,
//!
//! $$X = V \tilde X V^H, \qquad \tilde X_{ij} = -\frac{\tilde R_{ij}}{\lambda_i + \bar\lambda_j},$$
//!
//! $O(m^3)$ like Bartels-Stewart but with complex arithmetic, exact for a
//! diagonalizable $F$; it refuses (with a reason) an eigenvector basis too
//! ill-conditioned to trust, where `lyapunov` should be used.
//!
//! The crate is an ordinary plugin crate ([`imita_registry::submit!`]) plus
//! the one line [`imita_registry::export_plugin!`]. Only the methods whose
//! origin is this crate are exported, not those of crates it links (here
//! `imita-random`, whose `Augmented` it reuses).

use imita_core::random::{RandomProblem, RandomSolution};
use imita_core::{AnalysisError, Context, Features, Solver, Unsupported, C64};
use imita_random::lyapunov::{Augmented, Lyapunov};
use nalgebra::DMatrix;

/// The modal Lyapunov method.
#[derive(Debug, Clone, Copy, Default)]
pub struct ModalLyapunov;

/// Below this reciprocal condition number of the eigenvector basis the method refuses.
pub const MIN_RCOND: f64 = 1e-9;

impl Solver<RandomProblem> for ModalLyapunov {
    fn name(&self) -> &'static str {
        "modal-lyapunov"
    }

    fn supports(&self, p: &RandomProblem) -> Result<(), Unsupported> {
        // the same problems as the Bartels-Stewart method
        Lyapunov.supports(p)
    }

    fn accuracy(&self) -> imita_core::Accuracy {
        imita_core::Accuracy::Exact
    }

    fn solve(&self, p: &RandomProblem, ctx: &Context<'_>) -> Result<RandomSolution, AnalysisError> {
        self.supports(p).map_err(|r| AnalysisError::Unsupported { method: self.name().into(), reason: r.0 })?;
        let aug = Augmented::new(p, ctx)?;
        let x = modal_lyapunov(&aug.f, &aug.r, ctx)?;
        Ok(aug.solution(p, self.name(), x))
    }
}

/// Solve `F X + X F^T + R = 0` by diagonalizing `F`.
pub fn modal_lyapunov(f: &DMatrix<f64>, r: &DMatrix<f64>, ctx: &Context<'_>) -> Result<DMatrix<f64>, AnalysisError> {
    let m = f.nrows();
    // balance for an accurate eigendecomposition: F = D Fb D^-1
    let mut fb = f.clone();
    let d = imita_core::linalg::balance(&mut fb);
    let eig = ctx.linalg.eigen(&fb)?;
    let v = DMatrix::<C64>::from_fn(m, m, |i, j| eig.vectors[(i, j)] * d[i]);
    let lu = v.clone().lu();
    let vinv = lu.try_inverse().ok_or_else(|| AnalysisError::Singular { what: "eigenvector basis of F".into() })?;
    let norm1 = |a: &DMatrix<C64>| {
        (0..a.ncols()).map(|j| a.column(j).iter().map(|z| z.norm()).sum::<f64>()).fold(0.0, f64::max)
    };
    let rcond = 1.0 / (norm1(&v) * norm1(&vinv));
    if !(rcond >= MIN_RCOND) {
        return Err(AnalysisError::Unsupported {
            method: "modal-lyapunov".into(),
            reason: format!(
                "the augmented system is nearly defective (eigenvector condition {:.1e}); use lyapunov",
                1.0 / rcond
            ),
        });
    }
    let rc = r.map(|x| C64::new(x, 0.0));
    let mut rt = &vinv * rc * vinv.adjoint();
    for j in 0..m {
        for i in 0..m {
            let den = eig.values[i] + eig.values[j].conj();
            if den.norm() == 0.0 {
                return Err(AnalysisError::Singular {
                    what: "Lyapunov equation: lambda_i + conj(lambda_j) = 0 (an undamped or unstable mode)".into(),
                });
            }
            rt[(i, j)] = -rt[(i, j)] / den;
        }
    }
    let x = (&v * rt * v.adjoint()).map(|z| z.re);
    Ok((&x + x.transpose()) * 0.5)
}

/// Prior (seconds): a complex eigendecomposition and inverse of order m = 2n + 2 n_h
/// (fitted like the built-in priors of imita-random to `imita --plugin ... random --method
/// modal-lyapunov` on chains of m = 44 to 404: 0.78 s at m = 404).
pub fn modal_lyapunov_cost(f: &Features) -> f64 {
    let m = (2 * f.n + 2 * f.n_h) as f64;
    8e-5 * m + 1.2e-8 * m * m * m
}

fn make() -> Box<dyn Solver<RandomProblem>> {
    Box::new(ModalLyapunov)
}

imita_registry::submit! { imita_registry::Entry { name: "modal-lyapunov", version: env!("CARGO_PKG_VERSION"),
origin: env!("CARGO_PKG_NAME"),
description: "shaping filters + Lyapunov equation by modal decomposition (example dynamic plugin)",
handles: "correlation-type and white excitations, bonded without delay; diagonalizable systems",
prior_cost: modal_lyapunov_cost, factory: imita_registry::Factory::Random(make) } }

imita_registry::export_plugin!();

#[cfg(test)]
mod tests {
    use super::*;
    use imita_random::lyapunov::lyapunov;
    use rand::{Rng, SeedableRng};

    #[test]
    fn agrees_with_bartels_stewart_on_seeded_random_stable_matrices() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(17);
        let linalg = imita_linalg::Nalgebra;
        let ctx = Context::new(&linalg);
        for m in [1usize, 2, 5, 12, 30] {
            // stable: a random matrix shifted left of its spectral abscissa
            let a = DMatrix::from_fn(m, m, |_, _| rng.random_range(-1.0..1.0));
            let shift = a.complex_eigenvalues().iter().map(|z| z.re).fold(f64::NEG_INFINITY, f64::max) + 0.3;
            let f = a - DMatrix::identity(m, m) * shift;
            let g = DMatrix::from_fn(m, 2, |_, _| rng.random_range(-1.0..1.0));
            let r = &g * g.transpose();
            let want = lyapunov(&f, &r).unwrap();
            let got = modal_lyapunov(&f, &r, &ctx).unwrap();
            let err = (&got - &want).amax() / want.amax();
            assert!(err < 1e-10, "m = {m}: {err:e}");
            let residual = &f * &got + &got * f.transpose() + &r;
            assert!(residual.amax() < 1e-10 * r.amax().max(1.0), "m = {m}");
        }
    }

    #[test]
    fn a_defective_system_is_refused_with_a_reason() {
        let linalg = imita_linalg::Nalgebra;
        let ctx = Context::new(&linalg);
        // a Jordan block: one eigenvector
        let f = DMatrix::from_row_slice(2, 2, &[-1.0, 1.0, 0.0, -1.0]);
        let r = DMatrix::identity(2, 2);
        let err = modal_lyapunov(&f, &r, &ctx).unwrap_err().to_string();
        assert!(err.contains("defective") || err.contains("singular"), "{err}");
    }
}
