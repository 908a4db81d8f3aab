//! The small dense linear algebra interface that methods call, so that one
//! method runs on either backend (nalgebra for small matrices, faer for large
//! ones; the registry chooses by size), plus backend-independent helpers.
//!
//! Matrices cross the interface as `nalgebra::DMatrix<f64>` (column-major).

use nalgebra::{Complex, DMatrix, DVector};

use crate::error::AnalysisError;

/// Complex double.
pub type C64 = Complex<f64>;

/// Eigenvalues and right eigenvectors of a general real matrix.
#[derive(Debug, Clone)]
pub struct Eigen {
    /// Eigenvalues; complex ones come in conjugate pairs.
    pub values: Vec<C64>,
    /// Column `j` is the eigenvector of `values[j]`.
    pub vectors: DMatrix<C64>,
}

/// Dense linear algebra, implemented by backend plugins.
pub trait DenseLinalg: Send + Sync {
    /// The registered name.
    fn name(&self) -> &'static str;
    /// Solve `a x = b` for a general square `a` (LU with partial pivoting).
    fn solve(&self, a: &DMatrix<f64>, b: &DMatrix<f64>) -> Result<DMatrix<f64>, AnalysisError>;
    /// Solve `a x = b` for a symmetric positive definite `a` (Cholesky).
    fn solve_spd(&self, a: &DMatrix<f64>, b: &DMatrix<f64>) -> Result<DMatrix<f64>, AnalysisError>;
    /// Eigenvalues and right eigenvectors of a general real matrix (no balancing: see [`balance`]).
    fn eigen(&self, a: &DMatrix<f64>) -> Result<Eigen, AnalysisError>;
    /// The eigenvalues alone of a general real matrix (no balancing), in the order
    /// [`DenseLinalg::eigen`] gives them. A backend that can skip the eigenvectors (the
    /// back-substitution on the Schur form and the product with its basis, about a third
    /// of the whole at order 1000) overrides this; the default computes the decomposition.
    fn eigenvalues(&self, a: &DMatrix<f64>) -> Result<Vec<C64>, AnalysisError> {
        self.eigen(a).map(|e| e.values)
    }
    /// The inverse of a general square `a` (LU with partial pivoting). The default solves
    /// `a x = I`; a backend that inverts the triangular factors in place overrides it.
    fn inverse(&self, a: &DMatrix<f64>) -> Result<DMatrix<f64>, AnalysisError> {
        self.solve(a, &DMatrix::identity(a.nrows(), a.nrows()))
    }
    /// The congruence $a q a^T$ of a symmetric `q` (how a covariance maps: $X = U Y U^T$),
    /// symmetric to the last bit; an error where the shapes do not fit. The default is
    /// nalgebra's two products (one thread); a backend with blocked parallel products, and
    /// one that forms only a triangle of the second, overrides it.
    fn congruence(&self, a: &DMatrix<f64>, q: &DMatrix<f64>) -> Result<DMatrix<f64>, AnalysisError> {
        congruence_shapes(a, q)?;
        let mut x = a * q * a.transpose();
        mirror_lower(&mut x);
        Ok(x)
    }
    /// The real Schur form $a = Q T Q^T$ ($Q$ orthogonal, $T$ quasi-upper-triangular with
    /// 1x1 and 2x2 diagonal blocks, no ordering): `(Q, T)`, for Bartels-Stewart. A backend
    /// without one says [`AnalysisError::Unsupported`] (the default), and the caller uses its own.
    fn schur(&self, a: &DMatrix<f64>) -> Result<(DMatrix<f64>, DMatrix<f64>), AnalysisError> {
        let _ = a;
        Err(AnalysisError::Unsupported { method: self.name().into(), reason: "no real Schur form".into() })
    }
    /// Eigenvalues (ascending) and orthonormal eigenvectors of a symmetric matrix
    /// (only its lower triangle is read).
    fn eigen_symmetric(&self, a: &DMatrix<f64>) -> Result<(Vec<f64>, DMatrix<f64>), AnalysisError>;
}

/// The error of a congruence $a q a^T$ whose shapes do not fit ($q$ square, of $a$'s column count).
pub fn congruence_shapes(a: &DMatrix<f64>, q: &DMatrix<f64>) -> Result<(), AnalysisError> {
    if q.nrows() == q.ncols() && q.nrows() == a.ncols() {
        Ok(())
    } else {
        Err(AnalysisError::Numerical(format!(
            "congruence a q a^T: a is {}x{}, q {}x{}",
            a.nrows(),
            a.ncols(),
            q.nrows(),
            q.ncols()
        )))
    }
}

/// Copy the strict lower triangle of a square `x` onto its upper one (a symmetric result
/// formed as a triangle), block by block so that both sides stay in cache.
pub fn mirror_lower(x: &mut DMatrix<f64>) {
    const B: usize = 64;
    let n = x.nrows().min(x.ncols());
    for jb in (0..n).step_by(B) {
        for ib in (jb..n).step_by(B) {
            for j in jb..(jb + B).min(n) {
                for i in ib.max(j + 1)..(ib + B).min(n) {
                    x[(j, i)] = x[(i, j)];
                }
            }
        }
    }
}

/// The diagonal blocks of a quasi-upper-triangular `t` (a real Schur form): `(first row,
/// order)` with order 1, or 2 where the subdiagonal entry below it is nonzero.
pub fn schur_blocks(t: nalgebra::DMatrixView<'_, f64>) -> Vec<(usize, usize)> {
    let n = t.nrows();
    let mut out = Vec::new();
    let mut i = 0;
    while i < n {
        let size = if i + 1 < n && t[(i + 1, i)] != 0.0 { 2 } else { 1 };
        out.push((i, size));
        i += size;
    }
    out
}

/// `k` probe vectors of length `n` (the columns), entries in $[-1, 1)$ from the additive
/// golden-ratio recurrence $t \leftarrow \{t + (\sqrt 5 - 1)/2\}$, $t_0 = 1/2$, as $2t - 1$,
/// filled column by column: reproducible without a seed, and generic (no structured
/// matrix annihilates them), for checks that probe an operator instead of forming it.
pub fn probes(n: usize, k: usize) -> DMatrix<f64> {
    let mut t = 0.5f64;
    DMatrix::from_fn(n, k, |_, _| {
        t = (t + 0.618_033_988_749_895).fract();
        2.0 * t - 1.0
    })
}

/// Balance `a` in place by a diagonal similarity `D^-1 a D` with powers of two
/// (Parlett and Reinsch), so that each row and its column have comparable norms.
/// Returns the diagonal of `D`: an eigenvector `y` of the balanced matrix is `D y`
/// for the original one. Eigenvalues are unchanged, exactly.
///
/// Balancing matters for badly scaled systems (a contact stiffness of 1e9 beside 1):
/// without it, the small eigenvalues lose digits in proportion to the matrix norm.
///
/// Up to order 64 (the matrix in cache) rows and columns are scaled in place as each
/// $d_i$ changes. Beyond, the sweeps read only the off-diagonal nonzeros, gathered once
/// by column and by row, form the scaled entries $a_{ij} d_j / d_i$ as they sum them,
/// and `a` is scaled once at the end: $O(\mathrm{nnz})$ contiguous reads per sweep
/// instead of $O(n^2)$ with each row read across the columns (a chain's state matrix of
/// order 2000: 50 ms to 20). With $d$ powers of two every scaled entry is exact, so both
/// give the same result bit for bit.
pub fn balance(a: &mut DMatrix<f64>) -> DVector<f64> {
    if a.nrows() <= BALANCE_IN_PLACE {
        balance_in_place(a)
    } else {
        balance_gathered(a)
    }
}

/// The order up to which [`balance`] scales in place (64^2 doubles: 32 KiB, in cache).
const BALANCE_IN_PLACE: usize = 64;

/// The most sweeps [`balance`] makes.
const BALANCE_SWEEPS: usize = 100;

/// The power of two `f` by which balancing scales column `i` up (and row `i` down),
/// given the column's and the row's off-diagonal sums `c` and `r`, if it pays.
#[inline]
fn balance_factor(c: f64, r: f64) -> Option<f64> {
    if c == 0.0 || r == 0.0 || !(c + r).is_finite() {
        return None;
    }
    let radix = 2.0f64;
    let s = c + r;
    let mut f = 1.0;
    let mut cc = c;
    let mut g = r / radix;
    // capped: a scale beyond the exponent range is no balance (the model's
    // magnitudes are validated, but an input matrix may be anything)
    let mut guard = 0;
    while cc < g && guard < 1100 {
        f *= radix;
        cc *= radix * radix;
        guard += 1;
    }
    g = r * radix;
    while cc > g && guard < 2200 {
        f /= radix;
        cc /= radix * radix;
        guard += 1;
    }
    (f.is_finite() && f > 0.0 && (cc + r) / f < 0.95 * s).then_some(f)
}

/// Sweeps `i = 0..n` until a sweep scales nothing, at most [`BALANCE_SWEEPS`] times;
/// `scale(i)` balances row and column `i` and says whether it scaled them.
fn balance_sweeps(n: usize, mut scale: impl FnMut(usize) -> bool) {
    for _ in 0..BALANCE_SWEEPS {
        let mut converged = true;
        for i in 0..n {
            if scale(i) {
                converged = false;
            }
        }
        if converged {
            break;
        }
    }
}

/// [`balance`] scaling rows and columns in place as each $d_i$ changes.
fn balance_in_place(a: &mut DMatrix<f64>) -> DVector<f64> {
    let n = a.nrows();
    let mut d = DVector::from_element(n, 1.0);
    balance_sweeps(n, |i| {
        let mut c = 0.0;
        let mut r = 0.0;
        for j in 0..n {
            if j != i {
                c += a[(j, i)].abs();
                r += a[(i, j)].abs();
            }
        }
        let Some(f) = balance_factor(c, r) else { return false };
        d[i] *= f;
        for j in 0..n {
            a[(i, j)] /= f;
        }
        for j in 0..n {
            a[(j, i)] *= f;
        }
        true
    });
    d
}

/// [`balance`] on the gathered nonzeros, `a` scaled once at the end.
fn balance_gathered(a: &mut DMatrix<f64>) -> DVector<f64> {
    let n = a.nrows();
    let off = OffDiagonal::of(a);
    // 1 / d kept beside d (powers of two: exact) so that the sums multiply, not divide
    let (mut d, mut inv) = (vec![1.0f64; n], vec![1.0f64; n]);
    balance_sweeps(n, |i| {
        // |a_ji| d_i / d_j down column i, |a_ij| d_j / d_i along row i
        let c: f64 = off.column(i).map(|(j, v)| v * d[i] * inv[j]).sum();
        let r: f64 = off.row(i).map(|(j, v)| v * d[j] * inv[i]).sum();
        let Some(f) = balance_factor(c, r) else { return false };
        d[i] *= f;
        inv[i] /= f;
        true
    });
    if d.iter().any(|&x| x != 1.0) {
        // only the gathered entries: a zero stays zero (the scales are finite), so the
        // matrix is the one scaling every entry gives, without a pass over all n^2 of them
        for j in 0..n {
            for &i in &off.col_index[off.col_start[j]..off.col_start[j + 1]] {
                let i = i as usize;
                a[(i, j)] = a[(i, j)] * d[j] * inv[i];
            }
        }
    }
    DVector::from_vec(d)
}

/// The magnitudes of a square matrix's nonzero off-diagonal entries, gathered by
/// column and by row (compressed storage both ways, indices ascending), for [`balance`].
struct OffDiagonal {
    col_start: Vec<usize>,
    col_index: Vec<u32>,
    col_value: Vec<f64>,
    row_start: Vec<usize>,
    row_index: Vec<u32>,
    row_value: Vec<f64>,
}

impl OffDiagonal {
    fn of(a: &DMatrix<f64>) -> Self {
        let n = a.nrows();
        let (mut col_start, mut col_index, mut col_value) = (Vec::with_capacity(n + 1), Vec::new(), Vec::new());
        let mut row_start = vec![0usize; n + 1];
        col_start.push(0);
        for (j, col) in a.column_iter().enumerate() {
            for (i, &x) in col.iter().enumerate() {
                // NaN included: its sums then fail the finiteness test, as in place
                if x != 0.0 && i != j {
                    col_index.push(i as u32);
                    col_value.push(x.abs());
                    row_start[i + 1] += 1;
                }
            }
            col_start.push(col_index.len());
        }
        for i in 0..n {
            row_start[i + 1] += row_start[i];
        }
        let nnz = col_index.len();
        let (mut row_index, mut row_value) = (vec![0u32; nnz], vec![0.0f64; nnz]);
        let mut next = row_start.clone();
        for j in 0..n {
            for k in col_start[j]..col_start[j + 1] {
                let i = col_index[k] as usize;
                row_index[next[i]] = j as u32;
                row_value[next[i]] = col_value[k];
                next[i] += 1;
            }
        }
        OffDiagonal { col_start, col_index, col_value, row_start, row_index, row_value }
    }

    /// `(i, |a_ij|)` down column `j`.
    fn column(&self, j: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        let r = self.col_start[j]..self.col_start[j + 1];
        self.col_index[r.clone()].iter().zip(&self.col_value[r]).map(|(&i, &v)| (i as usize, v))
    }

    /// `(j, |a_ij|)` along row `i`.
    fn row(&self, i: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        let r = self.row_start[i]..self.row_start[i + 1];
        self.row_index[r.clone()].iter().zip(&self.row_value[r]).map(|(&j, &v)| (j as usize, v))
    }
}

/// The matrix exponential by scaling and squaring with the diagonal Padé
/// approximant of degree 13 (Higham, "The scaling and squaring method for the
/// matrix exponential revisited", SIAM J. Matrix Anal. Appl. 26, 2005).
///
/// With $\theta_{13} = 5.371920351148152$, $s = \max(0, \lceil \log_2(\|X\|_1 / \theta_{13}) \rceil)$:
/// $e^{X} = \big(r_{13}(2^{-s} X)\big)^{2^s}$, $r_{13} = q_{13}^{-1} p_{13}$, whose
/// backward error is below the unit roundoff for $\|2^{-s} X\|_1 \le \theta_{13}$;
/// degrees 3, 5, 7 and 9 where $\|X\|_1$ allows. The cost is at most six matrix
/// products, one LU solve and $s$ squarings: it grows with the logarithm of
/// $\|X\|$, so a stiffness ratio of $10^{12}$ costs about thirty more products
/// than one of $10^4$. Exact to rounding for defective matrices too.
/// A non-finite `a` gives a matrix of NaN.
pub fn expm(a: &DMatrix<f64>) -> DMatrix<f64> {
    // balanced first (an exact similarity): a badly scaled generator (a stiff link's
    // [[0, -k/m], [1, 0]]) has a 1-norm of k/m where its spectrum is sqrt(k/m)
    let mut b = a.clone();
    let d = balance(&mut b);
    match try_expm(&b) {
        Some(e) => DMatrix::from_fn(a.nrows(), a.ncols(), |i, j| e[(i, j)] * d[i] / d[j]),
        None => DMatrix::from_element(a.nrows(), a.ncols(), f64::NAN),
    }
}

const THETA: [(usize, f64); 4] =
    [(3, 1.495585217958292e-2), (5, 2.539398330063230e-1), (7, 9.504178996162932e-1), (9, 2.097847961257068)];
const THETA13: f64 = 5.371920351148152;

const B13: [f64; 14] = [
    64764752532480000.0,
    32382376266240000.0,
    7771770303897600.0,
    1187353796428800.0,
    129060195264000.0,
    10559470521600.0,
    670442572800.0,
    33522128640.0,
    1323241920.0,
    40840800.0,
    960960.0,
    16380.0,
    182.0,
    1.0,
];

fn pade_coefficients(m: usize) -> &'static [f64] {
    match m {
        3 => &[120.0, 60.0, 12.0, 1.0],
        5 => &[30240.0, 15120.0, 3360.0, 420.0, 30.0, 1.0],
        7 => &[17297280.0, 8648640.0, 1995840.0, 277200.0, 25200.0, 1512.0, 56.0, 1.0],
        9 => &[
            17643225600.0,
            8821612800.0,
            2075673600.0,
            302702400.0,
            30270240.0,
            2162160.0,
            110880.0,
            3960.0,
            90.0,
            1.0,
        ],
        _ => &B13,
    }
}

fn norm1(x: &DMatrix<f64>) -> f64 {
    x.column_iter().map(|c| c.iter().map(|v| v.abs()).sum::<f64>()).fold(0.0, f64::max)
}

/// $e^{X}$; `None` if $X$ is not finite (or the Padé denominator is singular, which
/// does not happen for finite $X$ within the chosen degree's bound).
pub fn try_expm(x: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let n = x.nrows();
    if x.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let eye = DMatrix::<f64>::identity(n, n);
    let norm = norm1(x);
    if norm == 0.0 {
        return Some(eye);
    }
    let x2 = x * x;
    for &(m, theta) in &THETA {
        if norm <= theta {
            let b = pade_coefficients(m);
            // p = U + V, q = -U + V; U odd part, V even part
            let mut pw = eye.clone();
            let mut u = &eye * b[1];
            let mut v = &eye * b[0];
            for k in 1..=m / 2 {
                pw = &pw * &x2;
                u += &pw * b[2 * k + 1];
                v += &pw * b[2 * k];
            }
            let u = x * u;
            return solve_pade(&u, &v);
        }
    }
    let s = (norm / THETA13).log2().ceil().max(0.0);
    if s > 1100.0 {
        return None;
    }
    let scale = 2f64.powi(-(s as i32));
    let a = x * scale;
    let a2 = &a * &a;
    let a4 = &a2 * &a2;
    let a6 = &a4 * &a2;
    let b = &B13;
    let u_inner = &a6 * (b[13] * &a6 + b[11] * &a4 + b[9] * &a2) + b[7] * &a6 + b[5] * &a4 + b[3] * &a2 + b[1] * &eye;
    let u = &a * u_inner;
    let v = &a6 * (b[12] * &a6 + b[10] * &a4 + b[8] * &a2) + b[6] * &a6 + b[4] * &a4 + b[2] * &a2 + b[0] * &eye;
    let mut r = solve_pade(&u, &v)?;
    for _ in 0..s as usize {
        r = &r * &r;
    }
    Some(r)
}

fn solve_pade(u: &DMatrix<f64>, v: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let p = v + u;
    let q = v - u;
    q.lu().solve(&p)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Seeded uniform numbers in [0, 1) (splitmix64), for the balancing tests.
    fn uniform(mut state: u64) -> impl FnMut() -> f64 {
        move || {
            state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
            let mut z = state;
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    #[test]
    fn balancing_is_a_similarity_that_evens_row_and_column_norms() {
        let a0 = DMatrix::from_row_slice(3, 3, &[1.0, 1e6, 0.0, 1e-6, 2.0, 1e6, 0.0, 1e-6, 3.0]);
        let mut a = a0.clone();
        let d = balance(&mut a);
        // D^-1 a0 D == a
        for i in 0..3 {
            for j in 0..3 {
                let expect = a0[(i, j)] * d[j] / d[i];
                assert!((a[(i, j)] - expect).abs() <= 1e-15 * expect.abs().max(1.0));
            }
        }
        assert!(a.amax() < 10.0, "balanced norm {}", a.amax());
    }

    /// What balancing promises, checked on its output alone (orders 2 to 300, so both the
    /// in-place and the gathered sweeps; entries spanning 1e-30..1e30): `D` is powers of
    /// two, the result is exactly $D^{-1} A D$, and it is a fixed point. No row and column
    /// pair could lose 5 % of $c_i + r_i$ (their off-diagonal 1-norms) by a factor of two
    /// either way. So every row's norm is within 7/3 of its column's.
    #[test]
    fn balancing_leaves_every_row_within_seven_thirds_of_its_column_norm() {
        let mut next = uniform(0x0bad_cafe_f00d_1234);
        for case in 0..40 {
            let n = 2 + (case * 53) % 299;
            let density = [1.0, 0.2, 0.03][case % 3];
            let a0 = DMatrix::from_fn(n, n, |_, _| {
                if next() < density {
                    (next() - 0.5) * 10f64.powf(60.0 * next() - 30.0)
                } else {
                    0.0
                }
            });
            let mut a = a0.clone();
            let d = balance(&mut a);
            for (j, &dj) in d.iter().enumerate() {
                let mantissa = dj.to_bits() & ((1u64 << 52) - 1);
                assert!(dj > 0.0 && mantissa == 0, "case {case}: d_{j} = {dj:e} is not a power of two");
                for i in 0..n {
                    let expect = if i == j { a0[(i, j)] } else { a0[(i, j)] * dj / d[i] };
                    assert_eq!(a[(i, j)].to_bits(), expect.to_bits(), "case {case}: entry ({i}, {j})");
                }
            }
            for i in 0..n {
                let c: f64 = (0..n).filter(|&k| k != i).map(|k| a[(k, i)].abs()).sum();
                let r: f64 = (0..n).filter(|&k| k != i).map(|k| a[(i, k)].abs()).sum();
                if c == 0.0 || r == 0.0 {
                    continue;
                }
                let (s, slack) = (c + r, 1.0 - 1e-12);
                assert!(2.0 * c + r / 2.0 >= 0.95 * s * slack, "case {case}, n = {n}, i = {i}: doubling would pay");
                assert!(c / 2.0 + 2.0 * r >= 0.95 * s * slack, "case {case}, n = {n}, i = {i}: halving would pay");
                assert!(r <= 7.0 / 3.0 * c / slack && c <= 7.0 / 3.0 * r / slack, "case {case}: c = {c:e}, r = {r:e}");
            }
        }
    }

    #[test]
    fn balancing_by_gathered_nonzeros_equals_scaling_in_place_bit_for_bit() {
        // seeded (splitmix64): dense and sparse matrices whose entries span 1e-60..1e60,
        // with empty rows and columns, and one with a NaN and one with an infinity
        let mut next = uniform(0x1234_5678_9abc_def0);
        for case in 0..60 {
            let n = 1 + (case * 37) % 148;
            let density = [1.0, 0.3, 0.08][case % 3];
            let mut a = DMatrix::from_fn(n, n, |_, _| {
                if next() < density {
                    (next() - 0.5) * 10f64.powf(120.0 * next() - 60.0)
                } else {
                    0.0
                }
            });
            if case % 7 == 3 {
                a.row_mut(n / 2).fill(0.0);
            }
            if case == 41 {
                a[(0, n - 1)] = f64::NAN;
            }
            if case == 53 {
                a[(n - 1, 0)] = f64::INFINITY;
            }
            let (mut fast, mut slow) = (a.clone(), a.clone());
            let (d_fast, d_slow) = (balance_gathered(&mut fast), balance_in_place(&mut slow));
            assert!(d_fast.iter().zip(d_slow.iter()).all(|(x, y)| x.to_bits() == y.to_bits()), "case {case}: D");
            assert!(fast.iter().zip(slow.iter()).all(|(x, y)| x.to_bits() == y.to_bits()), "case {case}: entries");
        }
    }

    #[test]
    fn expm_of_a_rotation_and_a_jordan_block() {
        let w = 7.3;
        let r = expm(&DMatrix::from_row_slice(2, 2, &[0.0, -w, w, 0.0]));
        assert!((r[(0, 0)] - w.cos()).abs() < 1e-14 && (r[(1, 0)] - w.sin()).abs() < 1e-14);
        let j = expm(&DMatrix::from_row_slice(2, 2, &[-2.0, 5.0, 0.0, -2.0]));
        let e = (-2f64).exp();
        assert!((j[(0, 0)] - e).abs() < 1e-15 && (j[(0, 1)] - 5.0 * e).abs() < 1e-14);
    }

    fn max_diff(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
        (a - b).amax() / b.amax()
    }

    #[test]
    fn rotation_generator_gives_cos_and_sin_at_every_degree() {
        for w in [1e-3, 0.1, 1.0, 3.0, 50.0, 1e4] {
            let x = DMatrix::from_row_slice(2, 2, &[0.0, -w, w, 0.0]);
            let e = try_expm(&x).unwrap();
            let exact = DMatrix::from_row_slice(2, 2, &[w.cos(), -w.sin(), w.sin(), w.cos()]);
            assert!((&e - &exact).amax() < 1e-12 * w.max(1.0), "w = {w}: {e}");
        }
    }

    #[test]
    fn jordan_block_gives_the_polynomial_part() {
        // [[l, 1], [0, l]] t -> e^{l t} [[1, t], [0, 1]]
        for (l, t) in [(0.0, 3.0), (-2.0, 0.7), (-1e6, 1e-3), (0.5, 10.0)] {
            let x = DMatrix::from_row_slice(2, 2, &[l * t, t, 0.0, l * t]);
            let e = try_expm(&x).unwrap();
            let f = (l * t).exp();
            let exact = DMatrix::from_row_slice(2, 2, &[f, t * f, 0.0, f]);
            let err = (&e - &exact).amax();
            assert!(err <= 1e-13 * exact.amax().max(1e-300) + 1e-300, "l = {l}, t = {t}: {e} vs {exact}");
        }
    }

    #[test]
    fn stiff_oscillator_keeps_its_energy() {
        // x'' = -k x, k = 1e12, one second: a norm of 1e6 (about 20 squarings)
        let k: f64 = 1e12;
        let w = k.sqrt();
        let x = DMatrix::from_row_slice(2, 2, &[0.0, -k, 1.0, 0.0]);
        let e = expm(&x);
        let exact = DMatrix::from_row_slice(2, 2, &[w.cos(), -w * w.sin(), w.sin() / w, w.cos()]);
        // balanced, its norm is w = 1e6: the phase error is about eps * w t, squarings included
        let scaled = |m: &DMatrix<f64>| {
            DMatrix::from_fn(2, 2, |i, j| m[(i, j)] * if i == 0 { 1.0 / w } else { 1.0 } * if j == 1 { w } else { 1.0 })
        };
        let err = max_diff(&scaled(&e), &scaled(&exact));
        assert!(err < 1e-8, "{err:e}");
    }
}
