//! `lyapunov`: the system augmented with the shaping filters of its
//! excitations, $\dot z = F z + G w$, whose stationary covariance solves
//! $F X + X F^T + G Q G^T = 0$; solved by Bartels-Stewart on the real Schur form
//! $F = U T U^T$ of the balanced $F$ (the triangular equation in $T$ solved recursively,
//! by matrix products: [`triangular_lyapunov`]).

use imita_core::linalg::schur_blocks;
use imita_core::random::{RandomProblem, RandomSolution};
use imita_core::{AnalysisError, Context, Shaping, Solver, Unsupported};
use nalgebra::{DMatrix, DMatrixView, DMatrixViewMut, Schur};

/// The Lyapunov-equation method.
#[derive(Debug, Clone, Copy, Default)]
pub struct Lyapunov;

/// Below this order a triangular Sylvester or Lyapunov equation is solved block by block
/// (block column by block column); above it, split in two ([`triangular_sylvester`]).
pub const RECURSION_ORDER: usize = 48;

/// A shorter borrow of a mutable view, for a call that takes it by value.
fn rb<'a>(m: &'a mut DMatrixViewMut<'_, f64>) -> DMatrixViewMut<'a, f64> {
    let shape = m.shape();
    m.view_mut((0, 0), shape)
}

/// A split point of the quasi-triangular `t` near its middle that does not cut a 2x2 block.
fn split(t: &DMatrixView<'_, f64>) -> usize {
    let k = t.nrows() / 2;
    if t[(k, k - 1)] != 0.0 {
        k + 1
    } else {
        k
    }
}

/// Solve the triangular Lyapunov equation $T Y + Y T^T = C$ in place of the symmetric
/// `c` ($T$ upper quasi-triangular, a real Schur form), recursively and by level-3
/// products (Jonsson and Kågström's recursive blocked algorithm): with
/// $T = \begin{pmatrix} T_{11} & T_{12} \\ 0 & T_{22} \end{pmatrix}$ split near its middle,
/// $$ T_{22} Y_{22} + Y_{22} T_{22}^T = C_{22}, \quad
/// T_{11} Y_{12} + Y_{12} T_{22}^T = C_{12} - T_{12} Y_{22}, $$
/// $$ T_{11} Y_{11} + Y_{11} T_{11}^T = C_{11} - T_{12} Y_{12}^T - Y_{12} T_{12}^T, $$
/// the second a triangular Sylvester equation ([`triangular_sylvester`]), and
/// $Y_{21} = Y_{12}^T$: about $m^3/2$ flops for order $m$, most of them in matrix products,
/// where the block back-substitution of Bartels and Stewart takes $m^3$ in vector updates.
/// An error where $\lambda_i + \lambda_j = 0$ for two eigenvalues of $T$.
pub fn triangular_lyapunov(t: DMatrixView<'_, f64>, mut c: DMatrixViewMut<'_, f64>) -> Result<(), AnalysisError> {
    let n = t.nrows();
    if n <= RECURSION_ORDER {
        return small_sylvester(t, t, c);
    }
    let k = split(&t);
    let (t11, t12, t22) = (t.view((0, 0), (k, k)), t.view((0, k), (k, n - k)), t.view((k, k), (n - k, n - k)));
    let (mut left, mut right) = c.columns_range_pair_mut(0..k, k..n);
    let (mut c12, mut c22) = right.rows_range_pair_mut(0..k, k..n);
    triangular_lyapunov(t22, rb(&mut c22))?;
    c12.gemm(-1.0, &t12, &c22, 1.0);
    triangular_sylvester(t11, t22, rb(&mut c12))?;
    let (mut c11, mut c21) = left.rows_range_pair_mut(0..k, k..n);
    let m = t12 * c12.transpose();
    c11 -= &m + m.transpose();
    triangular_lyapunov(t11, c11)?;
    c21.copy_from(&c12.transpose());
    Ok(())
}

/// Solve the triangular Sylvester equation $A Y + Y B^T = C$ in place of `c` ($A$ and $B$
/// upper quasi-triangular, of orders $p$ and $q$), recursively: the larger of the two is
/// split, $A$ as $A_{22} Y_2 + Y_2 B^T = C_2$, then $A_{11} Y_1 + Y_1 B^T = C_1 - A_{12} Y_2$
/// (rows $Y = (Y_1; Y_2)$), $B$ as $A Y_2 + Y_2 B_{22}^T = C_2$, then
/// $A Y_1 + Y_1 B_{11}^T = C_1 - Y_2 B_{12}^T$ (columns $Y = (Y_1\ Y_2)$); $pq(p+q)$ flops.
/// An error where $\lambda_i(A) + \lambda_j(B) = 0$.
pub fn triangular_sylvester(
    a: DMatrixView<'_, f64>,
    b: DMatrixView<'_, f64>,
    mut c: DMatrixViewMut<'_, f64>,
) -> Result<(), AnalysisError> {
    let (p, q) = (a.nrows(), b.nrows());
    if p <= RECURSION_ORDER && q <= RECURSION_ORDER {
        return small_sylvester(a, b, c);
    }
    if p >= q {
        let k = split(&a);
        let (mut c1, mut c2) = c.rows_range_pair_mut(0..k, k..p);
        triangular_sylvester(a.view((k, k), (p - k, p - k)), b, rb(&mut c2))?;
        c1.gemm(-1.0, &a.view((0, k), (k, p - k)), &c2, 1.0);
        triangular_sylvester(a.view((0, 0), (k, k)), b, c1)
    } else {
        let k = split(&b);
        let (mut c1, mut c2) = c.columns_range_pair_mut(0..k, k..q);
        triangular_sylvester(a, b.view((k, k), (q - k, q - k)), rb(&mut c2))?;
        c1.gemm(-1.0, &c2, &b.view((0, k), (k, q - k)).transpose(), 1.0);
        triangular_sylvester(a, b.view((0, 0), (k, k)), c1)
    }
}

/// [`triangular_sylvester`] block by block (Bartels and Stewart): for each block column
/// $j$ of $B$ from the last, the columns to its right enter at once,
/// $C_{:j} \mathrel{-}= Y_{:,k>j} B_{j,k>j}^T$, then the rows from the last, each
/// $A_{ii} Y_{ij} + Y_{ij} B_{jj}^T = C_{ij}$ solved ([`block_sylvester`]) and taken from
/// the rows above it, $C_{<i,j} \mathrel{-}= A_{<i,i} Y_{ij}$.
fn small_sylvester(
    a: DMatrixView<'_, f64>,
    b: DMatrixView<'_, f64>,
    mut y: DMatrixViewMut<'_, f64>,
) -> Result<(), AnalysisError> {
    let q_all = b.nrows();
    let (bl_a, bl_b) = (schur_blocks(a), schur_blocks(b));
    // a diagonal block as a 2x2 array
    let block = |t: &DMatrixView<'_, f64>, s0: usize, size: usize| {
        let mut out = [[0.0; 2]; 2];
        for (r, row) in out.iter_mut().enumerate().take(size) {
            for (c, v) in row.iter_mut().enumerate().take(size) {
                *v = t[(s0 + r, s0 + c)];
            }
        }
        out
    };
    for &(js, q) in bl_b.iter().rev() {
        let tail = q_all - js - q;
        if tail > 0 {
            let upd = y.columns(js + q, tail) * b.view((js, js + q), (q, tail)).transpose();
            let mut cj = y.columns_mut(js, q);
            cj -= upd;
        }
        let bjj = block(&b, js, q);
        for &(is, p) in bl_a.iter().rev() {
            let mut cij = [[0.0; 2]; 2];
            for (r, row) in cij.iter_mut().enumerate().take(p) {
                for (c, v) in row.iter_mut().enumerate().take(q) {
                    *v = y[(is + r, js + c)];
                }
            }
            let sol = block_sylvester(&block(&a, is, p), p, &bjj, q, &cij).ok_or_else(singular_sum)?;
            for c in 0..q {
                for r in 0..p {
                    y[(is + r, js + c)] = sol[r][c];
                }
            }
            // the rows above: C_{<i, j} -= A_{<i, i} Y_ij, column by column of A
            if is > 0 {
                for c in 0..q {
                    for r in 0..p {
                        let v = sol[r][c];
                        if v != 0.0 {
                            y.column_mut(js + c).rows_mut(0, is).axpy(-v, &a.column(is + r).rows(0, is), 1.0);
                        }
                    }
                }
            }
        }
    }
    Ok(())
}

/// The error of a Lyapunov equation whose operator is singular.
pub(crate) fn singular_sum() -> AnalysisError {
    AnalysisError::Singular {
        what: "Lyapunov equation: eigenvalues lambda_i + lambda_j = 0 (an undamped or unstable mode)".into(),
    }
}

/// Solve the small Sylvester equation $A Y + Y B^T = C$ for $A$ of order `p` and $B$ of
/// order `q` (each 1 or 2, held in the leading corner of a 2x2 array), as the linear
/// system $(I_q \otimes A + B \otimes I_p)\,\mathrm{vec}(Y) = \mathrm{vec}(C)$ of order
/// $pq \le 4$ by Gaussian elimination with partial pivoting; `None` when a pivot is
/// below $10^{-14}$ of the system's largest entry. The diagonal blocks of a real Schur
/// form (Bartels-Stewart) and of a real eigenvalue basis (the modal method) both meet it.
pub(crate) fn block_sylvester(
    a: &[[f64; 2]; 2],
    p: usize,
    b: &[[f64; 2]; 2],
    q: usize,
    c: &[[f64; 2]; 2],
) -> Option<[[f64; 2]; 2]> {
    let k = p * q;
    let mut m = [[0.0f64; 5]; 4];
    for bb in 0..q {
        for aa in 0..p {
            let row = bb * p + aa;
            for a2 in 0..p {
                m[row][bb * p + a2] += a[aa][a2];
            }
            for b2 in 0..q {
                m[row][b2 * p + aa] += b[bb][b2];
            }
            m[row][4] = c[aa][bb];
        }
    }
    let scale = m.iter().take(k).flat_map(|r| r[..k].iter()).map(|x| x.abs()).fold(0.0, f64::max);
    for col in 0..k {
        let piv = (col..k).max_by(|&i, &j| m[i][col].abs().total_cmp(&m[j][col].abs()))?;
        if !(m[piv][col].abs() > 1e-14 * scale) {
            return None;
        }
        m.swap(col, piv);
        for r in col + 1..k {
            let f = m[r][col] / m[col][col];
            for cc in col..k {
                m[r][cc] -= f * m[col][cc];
            }
            m[r][4] -= f * m[col][4];
        }
    }
    let mut x = [0.0; 4];
    for r in (0..k).rev() {
        let mut acc = m[r][4];
        for cc in r + 1..k {
            acc -= m[r][cc] * x[cc];
        }
        x[r] = acc / m[r][r];
    }
    let mut y = [[0.0; 2]; 2];
    for bb in 0..q {
        for aa in 0..p {
            y[aa][bb] = x[bb * p + aa];
        }
    }
    Some(y)
}

/// Solve `F X + X F^T + R = 0` (Bartels-Stewart on the real Schur form of F).
pub fn lyapunov(f: &DMatrix<f64>, r: &DMatrix<f64>) -> Result<DMatrix<f64>, AnalysisError> {
    lyapunov_with(f, r, None)
}

/// [`lyapunov`] with the Schur form from `linalg` where it has one (faer's backend, the
/// vendored QR; LAPACK's `dgees`), else nalgebra's, on the balanced $F_b = D^{-1} F D$
/// ($R_b = D^{-1} R D^{-1}$, $X = D X_b D$; unbalanced, the velocity dispersions of seeded chains of 10 to 25 bodies had come out
/// 1e-10 to 1.3e-9 away from the correlation quadrature's, balanced 3e-13).
///
/// With $F = U T U^T$ and $C = -U^T R U$, $T Y + Y T^T = C$ is solved for $Y$ by
/// [`triangular_lyapunov`] (recursive, in matrix products, down to blocks of
/// [`RECURSION_ORDER`] solved block column by block column); $X = U Y U^T$.
/// At state order 1000 the recursion took `imita random --method lyapunov` from 2.1 to
/// 1.5 s (the column-by-column solve of the whole had drawn more samples than the Schur form).
pub fn lyapunov_with(
    f: &DMatrix<f64>,
    r: &DMatrix<f64>,
    linalg: Option<&dyn imita_core::DenseLinalg>,
) -> Result<DMatrix<f64>, AnalysisError> {
    let (fb, rb, d) = balanced(f, r);
    let xb = bartels_stewart(&fb, &rb, linalg)?;
    Ok(unbalanced(&xb, &d, 1.0))
}

/// The equation $F X + X F^T + R = 0$ balanced: $F_b = D^{-1} F D$ by
/// [`imita_core::linalg::balance`] and $R_b = D^{-1} R D^{-1}$, with `d` the diagonal of $D$.
/// Its solution $X_b$ maps back by [`unbalanced`].
pub(crate) fn balanced(f: &DMatrix<f64>, r: &DMatrix<f64>) -> (DMatrix<f64>, DMatrix<f64>, nalgebra::DVector<f64>) {
    let mut fb = f.clone();
    let d = imita_core::linalg::balance(&mut fb);
    let rb = DMatrix::from_fn(f.nrows(), f.nrows(), |i, j| r[(i, j)] / (d[i] * d[j]));
    (fb, rb, d)
}

/// $X = s\, D X_b D$: a solution of the [`balanced`] equation in the model's coordinates,
/// times `scale`.
pub(crate) fn unbalanced(xb: &DMatrix<f64>, d: &nalgebra::DVector<f64>, scale: f64) -> DMatrix<f64> {
    DMatrix::from_fn(xb.nrows(), xb.ncols(), |i, j| scale * xb[(i, j)] * d[i] * d[j])
}

/// Bartels-Stewart on `f` as it is (see [`lyapunov_with`]).
fn bartels_stewart(
    f: &DMatrix<f64>,
    r: &DMatrix<f64>,
    linalg: Option<&dyn imita_core::DenseLinalg>,
) -> Result<DMatrix<f64>, AnalysisError> {
    let n = f.nrows();
    let from_backend = match linalg.map(|l| l.schur(f)) {
        Some(Ok(ut)) => Some(ut),
        Some(Err(AnalysisError::Unsupported { .. })) | None => None,
        Some(Err(e)) => return Err(e),
    };
    let (u, t) = match from_backend {
        Some(ut) => ut,
        None => Schur::try_new(f.clone(), f64::EPSILON, 100 * n.max(10))
            .ok_or_else(|| AnalysisError::NoConvergence { what: "real Schur form of the augmented system".into() })?
            .unpack(),
    };
    // the congruences U^T R U and U Y U^T by the backend's products where there is one
    let congruence = |a: &DMatrix<f64>, q: &DMatrix<f64>| match linalg {
        Some(l) => l.congruence(a, q),
        None => Ok(a * q * a.transpose()),
    };
    // y holds the right-hand side, and the solution where it is final
    let mut y = -congruence(&u.transpose(), r)?;
    triangular_lyapunov(t.as_view(), y.as_view_mut())?;
    let y = (&y + y.transpose()) * 0.5;
    let x = congruence(&u, &y)?;
    Ok((&x + x.transpose()) * 0.5)
}

/// An estimate of the relative residual of a symmetric solution `x` of
/// $F X + X F^T + G Q G^T = 0$,
/// $$ \rho = \frac{\|F X + X F^T + G Q G^T\|_F}{2 \|F\|_F \|X\|_F + \|G Q G^T\|_F}, $$
/// from [`RESIDUAL_PROBES`] sign vectors $z$ (for any $A$, $E\,|A z|^2 = \|A\|_F^2$):
/// $O(m^2)$ for order $m$, where forming the residual would be two products of order $m$
/// (at order 2000, a third of the modal method's work). $\|G Q G^T\|_F^2 =
/// \operatorname{tr}((G^T G Q)^2)$ for a symmetric $Q$.
pub fn residual_estimate(
    f: &DMatrix<f64>,
    x: &DMatrix<f64>,
    g: nalgebra::DMatrixView<'_, f64>,
    q: &DMatrix<f64>,
) -> f64 {
    let z = sign_probes(f.nrows(), RESIDUAL_PROBES);
    let r = f * (x * &z) + x * (f.transpose() * &z) + g * (q * (g.transpose() * &z));
    let r_norm = (r.norm_squared() / z.ncols() as f64).sqrt();
    let gqg_norm = {
        let a = g.transpose() * g * q;
        (&a * &a).trace().max(0.0).sqrt()
    };
    r_norm / (2.0 * f.norm() * x.norm() + gqg_norm)
}

/// The sign vectors [`residual_estimate`] applies the residual to.
pub const RESIDUAL_PROBES: usize = 4;

/// `k` columns of signs from [`imita_core::linalg::probes`] (deterministic Rademacher-like probes).
pub(crate) fn sign_probes(m: usize, k: usize) -> DMatrix<f64> {
    imita_core::linalg::probes(m, k).map(|x| if x < 0.0 { -1.0 } else { 1.0 })
}

impl Solver<RandomProblem> for Lyapunov {
    fn name(&self) -> &'static str {
        "lyapunov"
    }

    fn supports(&self, p: &RandomProblem) -> Result<(), Unsupported> {
        p.refuse_nonlinear()?;
        for i in &p.inputs {
            match i.law.shaping() {
                None => {
                    return Err(Unsupported(format!(
                        "excitation {}: a `{}` law has no finite shaping filter (use spectral)",
                        i.name,
                        i.law.kind()
                    )))
                }
                Some(Shaping::White { .. }) if i.rate_pattern.iter().any(|x| *x != 0.0) => {
                    return Err(Unsupported(format!(
                        "excitation {}: white noise through a damper has infinite variance",
                        i.name
                    )))
                }
                _ => {}
            }
        }
        p.refuse_delays()
    }

    fn accuracy(&self) -> imita_core::Accuracy {
        imita_core::Accuracy::Exact
    }

    fn solve(&self, p: &RandomProblem, ctx: &Context<'_>) -> Result<RandomSolution, AnalysisError> {
        self.supports(p).map_err(|r| AnalysisError::Unsupported { method: self.name().into(), reason: r.0 })?;
        let aug = Augmented::new(p, ctx)?;
        let x = lyapunov_with(&aug.f, &aug.r, Some(ctx.linalg))?;
        Ok(aug.solution(p, self.name(), x))
    }
}

/// The system augmented with the shaping filters of its excitations:
/// $\dot z = F z + G w$ with $E[w w^T] = Q \delta$, and $R = G Q G^T$.
/// Its stationary covariance $X$ solves $F X + X F^T + R = 0$.
#[derive(Debug, Clone)]
pub struct Augmented {
    /// Degrees of freedom of the mechanical system (the first 2n states are q, q').
    pub n: usize,
    /// The augmented system matrix.
    pub f: DMatrix<f64>,
    /// The covariance intensity of the driving noise, `G Q G^T`.
    pub r: DMatrix<f64>,
    /// How the sources drive the states, `G` (one column per source).
    pub g: DMatrix<f64>,
    /// The sources' intensities, `Q` (diagonal).
    pub q: DMatrix<f64>,
}

impl Augmented {
    /// Augment problem `p` (whose excitations all have finite shaping filters; see [`Lyapunov`]'s `supports`).
    pub fn new(p: &RandomProblem, ctx: &Context<'_>) -> Result<Augmented, AnalysisError> {
        let sys = &p.system;
        let n = sys.n();
        let mut shapes = Vec::with_capacity(p.sources);
        for s in 0..p.sources {
            shapes.push(p.source_law(s).shaping().ok_or_else(|| {
                AnalysisError::Numerical(format!("source {s}: its law has no finite shaping filter"))
            })?);
        }
        let mut filter_at = vec![usize::MAX; p.sources];
        let mut dim = 2 * n;
        for (s, sh) in shapes.iter().enumerate() {
            if matches!(sh, Shaping::SecondOrder { .. }) {
                filter_at[s] = dim;
                dim += 2;
            }
        }
        let aib = sys.mass_solve(&sys.damping, ctx.linalg)?;
        let aic = sys.mass_solve(&sys.stiffness, ctx.linalg)?;
        let mut f = DMatrix::zeros(dim, dim);
        for i in 0..n {
            f[(i, n + i)] = 1.0;
        }
        f.view_mut((n, 0), (n, n)).copy_from(&(-aic));
        f.view_mut((n, n), (n, n)).copy_from(&(-aib));
        let mut g = DMatrix::zeros(dim, p.sources);
        for inp in &p.inputs {
            let ap =
                sys.mass_solve(&DMatrix::from_column_slice(n, 1, (&inp.pattern * inp.scale).as_slice()), ctx.linalg)?;
            let ar = sys.mass_solve(
                &DMatrix::from_column_slice(n, 1, (&inp.rate_pattern * inp.scale).as_slice()),
                ctx.linalg,
            )?;
            match shapes[inp.source] {
                Shaping::White { .. } => {
                    for i in 0..n {
                        g[(n + i, inp.source)] += ap[(i, 0)];
                    }
                }
                Shaping::SecondOrder { .. } => {
                    let y = filter_at[inp.source];
                    for i in 0..n {
                        f[(n + i, y)] += ap[(i, 0)];
                        f[(n + i, y + 1)] += ar[(i, 0)];
                    }
                }
            }
        }
        let mut q = DMatrix::zeros(p.sources, p.sources);
        for (s, sh) in shapes.iter().enumerate() {
            match *sh {
                Shaping::White { intensity } => q[(s, s)] = intensity,
                Shaping::SecondOrder { a1, a0, intensity } => {
                    let y = filter_at[s];
                    f[(y, y + 1)] = 1.0;
                    f[(y + 1, y)] = -a0;
                    f[(y + 1, y + 1)] = -a1;
                    g[(y + 1, s)] = 1.0;
                    q[(s, s)] = intensity;
                }
            }
        }
        let r = &g * &q * g.transpose();
        Ok(Augmented { n, f, r, g, q })
    }

    /// The solution from the augmented covariance `x`: dispersions, and the
    /// correlation functions $K_{zz}(\tau) = e^{F \tau} X$ at the problem's lags.
    pub fn solution(&self, p: &RandomProblem, method: &str, x: DMatrix<f64>) -> RandomSolution {
        let n = self.n;
        let correlation = p
            .tau
            .iter()
            .map(|&t| (imita_core::linalg::expm(&(&self.f * t)) * &x).view((0, 0), (n, n)).into_owned())
            .collect();
        let residual = Some(residual_estimate(&self.f, &x, self.g.as_view(), &self.q));
        RandomSolution {
            method: method.into(),
            residual,
            dispersion: x.view((0, 0), (n, n)).into_owned(),
            velocity_dispersion: Some(x.view((n, n), (n, n)).into_owned()),
            iterations: 1,
            mean: None,
            mean_confidence: None,
            confidence: None,
            correlation,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lyapunov_residual_is_small_on_a_random_stable_matrix() {
        // a stable matrix with complex and real eigenvalues
        let f = DMatrix::from_row_slice(
            4,
            4,
            &[-1.0, 2.0, 0.0, 0.3, -2.0, -0.5, 0.1, 0.0, 0.0, 0.4, -3.0, 1.0, 0.2, 0.0, -0.7, -2.0],
        );
        let r = DMatrix::from_row_slice(
            4,
            4,
            &[2.0, 0.1, 0.0, 0.0, 0.1, 1.0, 0.2, 0.0, 0.0, 0.2, 3.0, 0.1, 0.0, 0.0, 0.1, 1.0],
        );
        let x = lyapunov(&f, &r).unwrap();
        let res = &f * &x + &x * f.transpose() + &r;
        assert!(res.amax() < 1e-13, "{}", res.amax());
    }

    /// A seeded upper quasi-triangular matrix of order `n` with stable 1x1 and 2x2 diagonal
    /// blocks (a 2x2 block at about a third of the positions, so that splits meet them).
    fn quasi_triangular(n: usize, rng: &mut rand_chacha::ChaCha8Rng) -> DMatrix<f64> {
        use rand::Rng;
        let mut t = DMatrix::from_fn(n, n, |i, j| if j > i { rng.random_range(-1.0..1.0) } else { 0.0 });
        let mut i = 0;
        while i < n {
            if i + 1 < n && rng.random_range(0.0..1.0) < 0.35 {
                let (re, b, c) = (-rng.random_range(0.1..2.0), rng.random_range(0.3..2.0), rng.random_range(0.3..2.0));
                t[(i, i)] = re;
                t[(i + 1, i + 1)] = re;
                t[(i, i + 1)] = b;
                t[(i + 1, i)] = -c;
                i += 2;
            } else {
                t[(i, i)] = -rng.random_range(0.1..2.0);
                i += 1;
            }
        }
        t
    }

    /// The recursive triangular Sylvester solve meets $A Y + Y B^T = C$ to rounding, for
    /// seeded quasi-triangular $A$, $B$ of orders on both sides of [`RECURSION_ORDER`]
    /// (square and not, so that both splits run, and 2x2 blocks where a split would fall).
    #[test]
    fn triangular_sylvester_meets_its_equation_on_seeded_quasi_triangular_matrices() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(23);
        for &(p, q) in &[(1usize, 1usize), (2, 3), (47, 49), (50, 7), (9, 120), (130, 97), (201, 200)] {
            let (a, b) = (quasi_triangular(p, &mut rng), quasi_triangular(q, &mut rng));
            let c = DMatrix::from_fn(p, q, |_, _| rng.random_range(-1.0..1.0));
            let mut y = c.clone();
            triangular_sylvester(a.as_view(), b.as_view(), y.as_view_mut()).unwrap();
            let res = (&a * &y + &y * b.transpose() - &c).norm() / ((a.norm() + b.norm()) * y.norm() + c.norm());
            assert!(res < 1e-15, "p = {p}, q = {q}: relative residual {res:.1e}");
        }
    }

    /// The recursive triangular Lyapunov solve gives a $Y$ symmetric to rounding, meeting
    /// $T Y + Y T^T = C$ to rounding, on orders across [`RECURSION_ORDER`] and its
    /// multiples; and the whole Bartels-Stewart meets $F X + X F^T + R = 0$ on seeded
    /// stable matrices of order 150 and 300, with either Schur form.
    #[test]
    fn triangular_lyapunov_meets_its_equation_and_is_symmetric() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(29);
        for &n in &[1usize, 2, 48, 49, 97, 193, 260] {
            let t = quasi_triangular(n, &mut rng);
            let e = DMatrix::from_fn(n, n, |_, _| rng.random_range(-1.0..1.0));
            let c = &e + e.transpose();
            let mut y = c.clone();
            triangular_lyapunov(t.as_view(), y.as_view_mut()).unwrap();
            let res = (&t * &y + &y * t.transpose() - &c).norm() / (2.0 * t.norm() * y.norm() + c.norm());
            assert!(res < 1e-15, "n = {n}: relative residual {res:.1e}");
            let asym = (&y - y.transpose()).amax() / y.amax();
            assert!(asym < 1e-14, "n = {n}: asymmetry {asym:.1e}");
        }
        for &m in &[150usize, 300] {
            let a = DMatrix::from_fn(m, m, |_, _| rng.random_range(-1.0..1.0));
            let shift = a.clone().complex_eigenvalues().iter().map(|l| l.re).fold(f64::NEG_INFINITY, f64::max);
            let f = a - DMatrix::identity(m, m) * (shift + 0.3);
            let g = DMatrix::from_fn(m, 3, |_, _| rng.random_range(-1.0..1.0));
            let r = &g * g.transpose();
            let faer = imita_linalg::Faer;
            for linalg in [None, Some(&faer as &dyn imita_core::DenseLinalg)] {
                let x = lyapunov_with(&f, &r, linalg).unwrap();
                let res = (&f * &x + &x * f.transpose() + &r).norm() / (2.0 * f.norm() * x.norm() + r.norm());
                assert!(res < 1e-14, "m = {m}, {:?}: relative residual {res:.1e}", linalg.map(|l| l.name()));
            }
        }
    }

    /// The probe estimate of the relative residual is within a factor of three of the
    /// residual formed in full, for seeded stable matrices and solutions perturbed by a
    /// known amount (from 1e-12 to 1e-3, so that the residual is not rounding alone); and
    /// the solution itself has an estimate below 1e-14.
    #[test]
    fn residual_estimate_is_within_a_factor_of_three_of_the_formed_residual() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        for &m in &[3usize, 8, 20, 60] {
            let a = DMatrix::from_fn(m, m, |_, _| rng.random_range(-1.0..1.0));
            let shift = a.clone().complex_eigenvalues().iter().map(|l| l.re).fold(f64::NEG_INFINITY, f64::max);
            let f = a - DMatrix::identity(m, m) * (shift + 0.3);
            let g = DMatrix::from_fn(m, 2, |_, _| rng.random_range(-1.0..1.0));
            let q = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![2.0, 0.5]));
            let r = &g * &q * g.transpose();
            let x = lyapunov(&f, &r).unwrap();
            let exact =
                |x: &DMatrix<f64>| (&f * x + x * f.transpose() + &r).norm() / (2.0 * f.norm() * x.norm() + r.norm());
            let own = residual_estimate(&f, &x, g.as_view(), &q);
            assert!(own < 1e-14, "m = {m}: {own:.1e}");
            for &delta in &[1e-12, 1e-8, 1e-3] {
                let e = DMatrix::from_fn(m, m, |_, _| rng.random_range(-1.0..1.0));
                let xp = &x + (&e + e.transpose()) * (delta * x.amax());
                let (est, formed) = (residual_estimate(&f, &xp, g.as_view(), &q), exact(&xp));
                assert!(
                    est > formed / 3.0 && est < formed * 3.0,
                    "m = {m}, delta = {delta:e}: {est:.2e} against {formed:.2e}"
                );
            }
        }
    }
}
