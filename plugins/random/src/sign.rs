//! `sign`: the Lyapunov equation of the augmented system (see [`Augmented`]),
//! $F X + X F^T + R = 0$, by the Newton iteration for the matrix sign function
//! (Roberts 1971; the scaling of Byers 1987), which needs neither an eigenvector
//! basis nor a Schur form.
//!
//! For a stable $F$ the block matrix $\begin{bmatrix} F & R \\ 0 & -F^T \end{bmatrix}$ has the
//! sign $\begin{bmatrix} -I & 2X \\ 0 & I \end{bmatrix}$, and Newton's iteration
//! $Z \leftarrow (c Z + Z^{-1}/c)/2$ on it keeps its two blocks apart:
//!
//! $$A_0 = F,\ Q_0 = R:\qquad A_{k+1} = \tfrac12\,(c_k A_k + c_k^{-1} A_k^{-1}),\qquad
//! Q_{k+1} = \tfrac12\,(c_k Q_k + c_k^{-1} A_k^{-1} Q_k A_k^{-T}),$$
//!
//! $A_k \to -I$ and $Q_k \to 2X$, quadratically once near. Each step is one inverse and two
//! products of order $m$, all level 3 (the backend's blocked parallel kernels), against
//! Bartels-Stewart's sequential Schur form. $F$ is balanced first ($F_b = D^{-1} F D$,
//! $R_b = D^{-1} R D^{-1}$, $X = D X_b D$), and $c_k = \sqrt{\|A_k^{-1}\|_F / \|A_k\|_F}$
//! until the step changes $A$ by less than a hundredth (then $c_k = 1$, which keeps the
//! quadratic convergence). On chains of 250 to 500 bodies this took 11 steps with every
//! body critically damped (where `modal`'s basis is ill-conditioned and it refuses), 14 to
//! 21 with lightly damped modes; unbalanced, 11 to 29.
//!
//! It stops when $\|A_k + I\|_F / \sqrt m$ is below $10^{-15}$, or below $10^{-8}$ and no
//! longer falling (rounding); it refuses an $F$ whose iteration settles elsewhere (not
//! stable: a sign with positive eigenvalues), a singular one, and an answer whose residual
//! exceeds [`MAX_RESIDUAL`], so that the registry goes on to `lyapunov`.

use imita_core::random::{RandomProblem, RandomSolution};
use imita_core::{AnalysisError, Context, DenseLinalg, Solver, Unsupported};
use nalgebra::DMatrix;

use crate::lyapunov::{balanced, residual_estimate, unbalanced, Augmented, Lyapunov};
use crate::modal::MAX_RESIDUAL;

/// The sign-function Lyapunov method.
#[derive(Debug, Clone, Copy, Default)]
pub struct Sign;

/// The most Newton steps taken before the iteration is said not to converge.
pub const MAX_STEPS: usize = 60;

impl Solver<RandomProblem> for Sign {
    fn name(&self) -> &'static str {
        "sign"
    }

    fn supports(&self, p: &RandomProblem) -> Result<(), Unsupported> {
        // the problems of the Bartels-Stewart method (the augmented system exists)
        Lyapunov.supports(p)
    }

    fn accuracy(&self) -> imita_core::Accuracy {
        imita_core::Accuracy::Exact
    }

    fn solve(&self, p: &RandomProblem, ctx: &Context<'_>) -> Result<RandomSolution, AnalysisError> {
        self.supports(p).map_err(|r| AnalysisError::Unsupported { method: self.name().into(), reason: r.0 })?;
        let aug = Augmented::new(p, ctx)?;
        let (x, steps) = sign_lyapunov(&aug.f, &aug.r, ctx.linalg)?;
        let res = residual_estimate(&aug.f, &x, aug.g.as_view(), &aug.q);
        if !(res <= MAX_RESIDUAL) {
            return Err(AnalysisError::Numerical(format!(
                "sign: its residual {res:.1e} exceeds {MAX_RESIDUAL:.0e} (use lyapunov)"
            )));
        }
        let mut sol = aug.solution(p, self.name(), x);
        sol.iterations = steps;
        Ok(sol)
    }
}

/// Solve $F X + X F^T + R = 0$ for a stable `f` and a symmetric `r` by the scaled Newton
/// iteration for the sign function (see the module's documentation): `(X, steps)`.
pub fn sign_lyapunov(
    f: &DMatrix<f64>,
    r: &DMatrix<f64>,
    linalg: &dyn DenseLinalg,
) -> Result<(DMatrix<f64>, usize), AnalysisError> {
    let m = f.nrows();
    let (mut a, mut q, d) = balanced(f, r);
    let root_m = (m.max(1) as f64).sqrt();
    let mut scaled = true;
    let mut last = f64::INFINITY;
    for step in 1..=MAX_STEPS {
        let mut ai = linalg.inverse(&a)?;
        let c = if scaled { (ai.norm() / a.norm()).sqrt() } else { 1.0 };
        if !c.is_finite() || c <= 0.0 {
            return Err(AnalysisError::Singular { what: "sign iteration: the augmented system matrix".into() });
        }
        let aqa = linalg.congruence(&ai, &q)?;
        for (qv, v) in q.iter_mut().zip(aqa.iter()) {
            *qv = 0.5 * (c * *qv + v / c);
        }
        // A <- (c A + A^-1 / c) / 2 in place of the inverse, with its change and distance from -I
        let (mut change, mut size, mut off) = (0.0, 0.0, 0.0);
        for j in 0..m {
            for i in 0..m {
                let old = a[(i, j)];
                let new = 0.5 * (c * old + ai[(i, j)] / c);
                ai[(i, j)] = new;
                change += (new - old) * (new - old);
                size += new * new;
                let e = new + if i == j { 1.0 } else { 0.0 };
                off += e * e;
            }
        }
        a = ai;
        let change = (change / size).sqrt();
        let e = off.sqrt() / root_m;
        if change < 1e-2 {
            scaled = false;
        }
        if !e.is_finite() {
            return Err(AnalysisError::Singular { what: "sign iteration: an iterate is not finite".into() });
        }
        if e < 1e-15 || (e < 1e-8 && e >= last) {
            return Ok((unbalanced(&q, &d, 0.5), step));
        }
        if !scaled && change < 1e-12 {
            // settled on a sign that is not -I: an eigenvalue in the right half-plane
            return Err(AnalysisError::Numerical(format!(
                "sign: the augmented system is not stable (its sign iteration settled {e:.1e} away from -I)"
            )));
        }
        last = e;
    }
    Err(AnalysisError::NoConvergence { what: format!("sign iteration: {MAX_STEPS} Newton steps") })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lyapunov::lyapunov;

    /// A seeded stable matrix $G - s I$, its spectrum shifted to $\operatorname{Re} \lambda \le -0.05$.
    fn stable(m: usize, seed: u64) -> DMatrix<f64> {
        let mut s = seed;
        let g = DMatrix::from_fn(m, m, |_, _| {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        });
        let shift = g.clone().complex_eigenvalues().iter().map(|l| l.re).fold(f64::NEG_INFINITY, f64::max);
        g - DMatrix::identity(m, m) * (shift + 0.05)
    }

    #[test]
    fn sign_iteration_agrees_with_bartels_stewart_on_seeded_stable_matrices() {
        for (m, seed) in [(1, 1), (2, 2), (7, 3), (30, 4), (80, 5)] {
            let f = stable(m, seed);
            let b = DMatrix::from_fn(m, 2, |i, j| ((i * 3 + j * 5) % 7) as f64 - 3.0);
            let r = &b * b.transpose();
            for linalg in [&imita_linalg::Nalgebra as &dyn DenseLinalg, &imita_linalg::Faer] {
                let (x, steps) = sign_lyapunov(&f, &r, linalg).unwrap();
                let want = lyapunov(&f, &r).unwrap();
                let err = (&x - &want).norm() / want.norm();
                assert!(err < 1e-10, "{}, m={m}: relative difference {err:.1e} after {steps} steps", linalg.name());
                assert!(steps < 40, "m={m}: {steps} steps");
            }
        }
    }

    #[test]
    fn sign_iteration_refuses_an_unstable_matrix() {
        let f = -stable(6, 9);
        let r = DMatrix::identity(6, 6);
        let e = sign_lyapunov(&f, &r, &imita_linalg::Faer).unwrap_err();
        assert!(e.to_string().contains("not stable"), "{e}");
    }
}
