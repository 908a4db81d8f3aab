//! `modal`: the Lyapunov equation of the augmented system (see [`Augmented`]),
//! $F X + X F^T + G Q G^T = 0$, on the eigenvector basis of $F$ in real arithmetic.
//!
//! With $F$ balanced, $F_b = D^{-1} F D$, and its real eigenvector basis $V$ (a real
//! eigenvalue's vector, or the real and imaginary parts $u, w$ of a complex pair's),
//! $F_b V = V \Lambda$ with $\Lambda$ block diagonal: $[\lambda]$ or
//! $\begin{bmatrix} a & b \\ -b & a \end{bmatrix}$ for $\lambda = a + i b$. Then
//!
//! $$S = V^{-1} D^{-1} G,\quad \Lambda_I Y_{IJ} + Y_{IJ} \Lambda_J^T = -(S Q S^T)_{IJ},\quad X = D\, V Y V^T D,$$
//!
//! one eigendecomposition, one real LU solve with as many right-hand sides as sources,
//! $O(m^2)$ block solves of order at most four and two real products: about half the
//! work of Bartels-Stewart on a real Schur form, which needs the Schur form itself and a
//! sequential quasi-triangular solve.
//!
//! Where the mechanical pencil is sparse ([`SparsePencil`]: n >= 64, a sparse factor) the
//! eigendecomposition is not the dense one of $F$: its eigenvalues are the state matrix's
//! (values alone) and the filters', its vectors come from the shapes found by inverse
//! iteration and one sparse solve per filter eigenvalue (`structured_eigen`). Those vectors
//! are backward stable one by one, so the basis is as well conditioned as $F$ allows
//! (on a chain of 500 bodies with cross links, faer's dense vectors had made it look
//! ill-conditioned, kappa >= 2.3e7, and the method refused).
//!
//! It is exact for a diagonalizable $F$ and loses digits in proportion to the condition
//! number of $V$, so it refuses (and the registry goes on to `lyapunov`) where an estimate
//! of $\kappa_1(V)$ exceeds [`MAX_CONDITION`], and where the residual of its answer exceeds
//! [`MAX_RESIDUAL`] (nearly defective eigenvalues: critically damped modes).

use imita_core::eigen::{quadratic_roots, zero_eigenvalues};
use imita_core::linalg::Eigen;
use imita_core::random::{RandomProblem, RandomSolution};
use imita_core::{AnalysisError, Context, Solver, Unsupported, C64};
use imita_modal::pencil::SparsePencil;
use nalgebra::DMatrix;

use crate::lyapunov::{block_sylvester, residual_estimate, sign_probes, singular_sum, Augmented, Lyapunov};

/// The modal Lyapunov method.
#[derive(Debug, Clone, Copy, Default)]
pub struct Modal;

/// Above this estimate of the eigenvector basis' 1-norm condition number the method refuses.
pub const MAX_CONDITION: f64 = 1e7;

/// Above this relative residual $\|F X + X F^T + R\|_F / (2 \|F\|_F \|X\|_F + \|R\|_F)$ the method refuses.
pub const MAX_RESIDUAL: f64 = 1e-12;

impl Solver<RandomProblem> for Modal {
    fn name(&self) -> &'static str {
        "modal"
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
        let x = match structured_eigen(p, &aug, ctx)? {
            Some(e) => modal_lyapunov_with(&aug.f, e, &aug.g, &aug.q, ctx)?,
            None => modal_lyapunov(&aug.f, &aug.g, &aug.q, ctx)?,
        };
        Ok(aug.solution(p, self.name(), x))
    }
}

/// Solve $F X + X F^T + G Q G^T = 0$ for a stable, diagonalizable `f` on its real
/// eigenvector basis (see the module's documentation); refuses an ill-conditioned basis.
pub fn modal_lyapunov(
    f: &DMatrix<f64>,
    g: &DMatrix<f64>,
    q: &DMatrix<f64>,
    ctx: &Context<'_>,
) -> Result<DMatrix<f64>, AnalysisError> {
    let mut fb = f.clone();
    let d = imita_core::linalg::balance(&mut fb);
    let e = ctx.linalg.eigen(&fb)?;
    modal_on(&fb, &d, &e, g, q, ctx)
}

/// [`modal_lyapunov`] with the eigendecomposition `e` of `f` itself given (values with
/// each complex one followed by its conjugate, unbalanced vectors).
pub fn modal_lyapunov_with(
    f: &DMatrix<f64>,
    e: Eigen,
    g: &DMatrix<f64>,
    q: &DMatrix<f64>,
    ctx: &Context<'_>,
) -> Result<DMatrix<f64>, AnalysisError> {
    let mut fb = f.clone();
    let d = imita_core::linalg::balance(&mut fb);
    let m = f.nrows();
    let vectors = DMatrix::from_fn(m, m, |i, j| e.vectors[(i, j)] / d[i]);
    modal_on(&fb, &d, &Eigen { values: e.values, vectors }, g, q, ctx)
}

/// The eigendecomposition of the augmented matrix $F$ from the mechanical pencil, where
/// [`SparsePencil`] applies (`None` elsewhere): the eigenvalues of the state matrix alone,
/// each mechanical mode's vector $(\varphi, \lambda\varphi, 0)$ from its shape, and each
/// shaping filter's eigenvalue $\mu$ (a root of $\mu^2 + a_1 \mu + a_0$) with the vector
/// $(a, \mu a, w)$, $w = (1, \mu)$ on the filter's states and
/// $Q(\mu)\, a = A (c_0 + \mu c_1)$ for the filter's columns $c_0, c_1$ of $F$'s
/// acceleration rows: one sparse solve each. No $O(m^3)$ eigenvector work.
fn structured_eigen(p: &RandomProblem, aug: &Augmented, ctx: &Context<'_>) -> Result<Option<Eigen>, AnalysisError> {
    let sys = &p.system;
    let (n, m) = (sys.n(), aug.f.nrows());
    let f = &aug.f;
    if zero_eigenvalues(sys) > 0 {
        return Ok(None);
    }
    let Some(pencil) = SparsePencil::of(sys) else { return Ok(None) };
    let (w, _) = sys.balanced_state_matrix(ctx.linalg)?;
    let upper: Vec<C64> = ctx.linalg.eigenvalues(&w)?.into_iter().filter(|l| l.im >= 0.0).collect();
    let Some(shapes) = pencil.shapes(&upper) else { return Ok(None) };
    let mut values = Vec::with_capacity(m);
    let mut vectors = DMatrix::<C64>::zeros(m, m);
    let mut push = |l: C64, v: &[C64]| {
        let size = v.iter().map(|z| z.norm_sqr()).sum::<f64>().sqrt();
        // the phase of the largest entry removed: a real eigenvalue's vector is real
        let big = v.iter().copied().max_by(|a, b| a.norm().total_cmp(&b.norm())).unwrap_or(C64::new(1.0, 0.0));
        let scale = big.conj() / (big.norm() * size);
        for (copy, value) in [(false, l), (true, l.conj())] {
            if copy && l.im == 0.0 {
                break;
            }
            let c = values.len();
            if c >= m {
                return;
            }
            values.push(value);
            for (i, z) in v.iter().enumerate() {
                let z = z * scale;
                vectors[(i, c)] = if copy { z.conj() } else { z };
            }
        }
    };
    for (&l, phi) in upper.iter().zip(&shapes) {
        let mut v = vec![C64::new(0.0, 0.0); m];
        for i in 0..n {
            v[i] = phi[i];
            v[n + i] = phi[i] * l;
        }
        push(l, &v);
    }
    let mut y = 2 * n;
    while y + 1 < m {
        let (a0, a1) = (-f[(y + 1, y)], -f[(y + 1, y + 1)]);
        let roots = quadratic_roots(C64::new(1.0, 0.0), C64::new(a1, 0.0), C64::new(a0, 0.0));
        let roots: Vec<C64> =
            if roots[0].im != 0.0 { vec![if roots[0].im > 0.0 { roots[0] } else { roots[1] }] } else { roots.to_vec() };
        let drive: Vec<f64> = (0..n).map(|k| f[(n + k, y)]).collect();
        let rate: Vec<f64> = (0..n).map(|k| f[(n + k, y + 1)]).collect();
        for mu in roots {
            let r: Vec<C64> = (0..n)
                .map(|i| (0..n).map(|k| sys.mass[(i, k)] * (C64::new(drive[k], 0.0) + mu * rate[k])).sum())
                .collect();
            let Some(a) = pencil.solve_at(mu, &r) else { return Ok(None) };
            let mut v = vec![C64::new(0.0, 0.0); m];
            for i in 0..n {
                v[i] = a[i];
                v[n + i] = a[i] * mu;
            }
            v[y] = C64::new(1.0, 0.0);
            v[y + 1] = mu;
            push(mu, &v);
        }
        y += 2;
    }
    Ok((values.len() == m).then_some(Eigen { values, vectors }))
}

/// The modal solution on the eigendecomposition `e` of the balanced `fb` (`d` its balancing).
fn modal_on(
    fb: &DMatrix<f64>,
    d: &nalgebra::DVector<f64>,
    e: &Eigen,
    g: &DMatrix<f64>,
    q: &DMatrix<f64>,
    ctx: &Context<'_>,
) -> Result<DMatrix<f64>, AnalysisError> {
    let m = fb.nrows();
    let refuse = |why: String| AnalysisError::Numerical(format!("modal: {why} (use lyapunov or sign)"));
    // the real basis and the blocks of Lambda
    let mut v = DMatrix::<f64>::zeros(m, m);
    // Lambda's blocks: (start, size, eigenvalue, the block)
    let mut blocks: Vec<(usize, usize, C64, [[f64; 2]; 2])> = Vec::with_capacity(m);
    let mut j = 0;
    while j < m {
        let l = e.values[j];
        let col = e.vectors.column(j);
        if l.im == 0.0 {
            let scale = col.norm();
            if !(scale > 0.0 && scale.is_finite()) {
                return Err(refuse(format!("eigenvector {j} is zero or not finite")));
            }
            for i in 0..m {
                v[(i, j)] = col[i].re / scale;
            }
            blocks.push((j, 1, l, [[l.re, 0.0], [0.0, 0.0]]));
            j += 1;
        } else {
            if j + 1 >= m || (e.values[j + 1] - l.conj()).norm() > 1e-12 * l.norm() {
                return Err(refuse(format!("eigenvalue {j} ({l}) is not followed by its conjugate")));
            }
            // the phase that makes the real and imaginary parts orthogonal (sum v_i^2 real),
            // then each part of unit length: the best-conditioned real pair for the vector
            let s2: C64 = col.iter().map(|z| z * z).sum();
            let phase = if s2.norm() > 0.0 { C64::from_polar(1.0, -0.5 * s2.arg()) } else { C64::new(1.0, 0.0) };
            let (nu, nw) = {
                let (mut a, mut b) = (0.0f64, 0.0f64);
                for z in col.iter() {
                    let z = z * phase;
                    a += z.re * z.re;
                    b += z.im * z.im;
                }
                (a.sqrt(), b.sqrt())
            };
            if !(nu > 0.0 && nw > 0.0 && nu.is_finite() && nw.is_finite()) {
                return Err(refuse(format!("eigenvector {j} of the complex eigenvalue {l} has no imaginary part")));
            }
            for i in 0..m {
                let z = col[i] * phase;
                v[(i, j)] = z.re / nu;
                v[(i, j + 1)] = z.im / nw;
            }
            // F [u w] = [u w] [[a, b], [-b, a]]; with u = nu u', w = nw w' the block is
            // diag(nu, nw) [[a, b], [-b, a]] diag(nu, nw)^-1
            blocks.push((j, 2, l, [[l.re, l.im * nu / nw], [-l.im * nw / nu, l.re]]));
            j += 2;
        }
    }
    if let Some(&(_, _, l, _)) = blocks.iter().find(|b| !(b.2.re < 0.0)) {
        return Err(refuse(format!("eigenvalue {l} is not stable")));
    }
    // S = V^-1 D^-1 G, with three probe columns for the condition estimate
    let sources = g.ncols();
    let probes = 3;
    let mut rhs = DMatrix::<f64>::zeros(m, sources + probes);
    for c in 0..sources {
        for i in 0..m {
            rhs[(i, c)] = g[(i, c)] / d[i];
        }
    }
    let signs = sign_probes(m, probes);
    rhs.columns_mut(sources, probes).copy_from(&signs);
    let sol = ctx.linalg.solve(&v, &rhs).map_err(|e| refuse(format!("the eigenvector basis is singular: {e}")))?;
    let norm1 = |a: nalgebra::DVectorView<'_, f64>| a.iter().map(|x| x.abs()).sum::<f64>();
    let v_norm = (0..m).map(|c| norm1(v.column(c))).fold(0.0, f64::max);
    let inv_norm = (sources..sources + probes).map(|c| norm1(sol.column(c)) / m as f64).fold(0.0, f64::max);
    let condition = v_norm * inv_norm;
    if !(condition <= MAX_CONDITION) {
        return Err(refuse(format!(
            "the eigenvector basis is ill-conditioned (kappa_1 >= {condition:.1e} > {MAX_CONDITION:.0e})"
        )));
    }
    let s = sol.columns(0, sources).into_owned();
    let p = &s * q * s.transpose();
    // Lambda_I Y_IJ + Y_IJ Lambda_J^T = -P_IJ, block by block
    let mut y = DMatrix::<f64>::zeros(m, m);
    for &(is, p_size, _, a) in &blocks {
        for &(js, q_size, _, b) in &blocks {
            let mut c = [[0.0; 2]; 2];
            for (aa, row) in c.iter_mut().enumerate().take(p_size) {
                for (bb, v) in row.iter_mut().enumerate().take(q_size) {
                    *v = -p[(is + aa, js + bb)];
                }
            }
            let sol = block_sylvester(&a, p_size, &b, q_size, &c).ok_or_else(singular_sum)?;
            for bb in 0..q_size {
                for aa in 0..p_size {
                    y[(is + aa, js + bb)] = sol[aa][bb];
                }
            }
        }
    }
    let xb = congruence(&v, &y);
    // the residual in balanced coordinates, F_b X_b + X_b F_b^T + D^-1 R D^-1
    let res = residual_estimate(fb, &xb, rhs.columns(0, sources), q);
    if !(res <= MAX_RESIDUAL) {
        return Err(refuse(format!("its residual {res:.1e} exceeds {MAX_RESIDUAL:.0e} (a nearly defective F)")));
    }
    Ok(DMatrix::from_fn(m, m, |i, j| xb[(i, j)] * d[i] * d[j]))
}

/// $V Y V^T$ for a symmetric $Y$: $W = V Y$, then only the lower triangle of $W V^T$, in
/// column panels, mirrored (three products' work instead of four).
fn congruence(v: &DMatrix<f64>, y: &DMatrix<f64>) -> DMatrix<f64> {
    let m = v.nrows();
    let w = v * y;
    let mut x = DMatrix::<f64>::zeros(m, m);
    const PANEL: usize = 96;
    let mut j = 0;
    while j < m {
        let b = PANEL.min(m - j);
        x.view_mut((j, j), (m - j, b)).gemm(1.0, &w.rows(j, m - j), &v.rows(j, b).transpose(), 0.0);
        j += b;
    }
    for c in 0..m {
        for r in 0..c {
            x[(r, c)] = x[(c, r)];
        }
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// On seeded random stable matrices (real and complex eigenvalues) the modal solution
    /// has the residual of an exact one and equals Bartels-Stewart's.
    #[test]
    fn modal_solution_matches_bartels_stewart_on_seeded_stable_matrices() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let backend = imita_linalg::Faer;
        let ctx = Context::new(&backend);
        for &m in &[1usize, 2, 3, 6, 11, 24] {
            let a = DMatrix::from_fn(m, m, |_, _| rng.random_range(-1.0..1.0));
            // shift the spectrum left of the imaginary axis
            let shift = a.clone().complex_eigenvalues().iter().map(|l| l.re).fold(f64::NEG_INFINITY, f64::max);
            let f = a - DMatrix::identity(m, m) * (shift + 0.5);
            let g = DMatrix::from_fn(m, 2, |_, _| rng.random_range(-1.0..1.0));
            let q = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![1.5, 0.25]));
            let x = modal_lyapunov(&f, &g, &q, &ctx).unwrap();
            let r = &g * &q * g.transpose();
            let res = (&f * &x + &x * f.transpose() + &r).norm() / (2.0 * f.norm() * x.norm() + r.norm());
            assert!(res < 1e-13, "m = {m}: residual {res:.1e}");
            let bs = crate::lyapunov::lyapunov(&f, &r).unwrap();
            assert!((&x - &bs).amax() <= 1e-11 * bs.amax(), "m = {m}: {:.1e}", (&x - &bs).amax() / bs.amax());
        }
    }

    /// A Jordan-like (nearly defective) matrix is refused, not solved wrongly.
    #[test]
    fn nearly_defective_matrix_is_refused() {
        let backend = imita_linalg::Faer;
        let ctx = Context::new(&backend);
        let f = DMatrix::from_row_slice(3, 3, &[-1.0, 1.0, 0.0, 0.0, -1.0 - 1e-12, 1.0, 0.0, 0.0, -1.0 + 1e-12]);
        let g = DMatrix::from_column_slice(3, 1, &[0.0, 0.0, 1.0]);
        let q = DMatrix::identity(1, 1);
        let err = modal_lyapunov(&f, &g, &q, &ctx).unwrap_err().to_string();
        assert!(err.contains("use lyapunov"), "{err}");
    }
}
