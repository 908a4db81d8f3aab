//! The blocked Hessenberg reduction $A = Q H Q^T$ of faer 0.24.4 (its `gqvdg` variant, after
//! G. Quintana-Ortí and R. van de Geijn), written for `f64`, with its one memory-bound
//! product on a kernel of our own.
//!
//! Each column $k$ of a panel needs $y = A_{22} v$, the trailing matrix times the new
//! reflector: about $n - k$ columns of $n - k$ rows read for two flops per entry, half of
//! the reduction's time at order 2000. faer runs it as one axpy per column (the output
//! read and written once per column) and splits the columns between the threads, each
//! into its own output summed at the end. [`trailing_product`] reads eight columns per
//! pass over the output instead, and splits the rows between two threads (no partial sums
//! to add). Measured on two cores (AVX2), the products of a reduction at order 2000:
//! 0.23 s against faer's 0.38-0.47 s; at order 1000 0.025 against 0.031 s. Everything
//! else is faer's, in faer's order: the panel's corrections, the block reflector's
//! level-3 updates, the storage of $H$ and the reflectors (as
//! `faer::linalg::evd::hessenberg::hessenberg_in_place` leaves them).
//!
//! Exact zeros in the reflectors are skipped: the trailing product reads only the columns
//! a reflector weighs, and where a panel's reflectors touch at most half of the rows below
//! it ([`support`]) the block updates read and write only those rows and columns. A chain
//! whose bodies are coupled to their neighbours alone has reflectors of two entries, and its
//! reduction is then $O(n^2 b)$ instead of $O(n^3)$: the critically damped chain of the
//! bench at order 1000, 0.21 s before and 0.057 s after (the whole `imita eigen` 0.26 s to
//! 0.14 s; numpy's `eigvals` 0.25 s), at order 2000 the whole run 0.66 s against numpy's
//! 2.6 s. The skipped terms are exact zeros, so nothing changes but the order in which the
//! gathered products sum: the result is a backward stable reduction as the dense one is.
//!
//! Below order [`BLOCKED_FROM`] (faer's own threshold) faer's unblocked reduction runs as is.

use faer::linalg::matmul::triangular::BlockStructure;
use faer::linalg::matmul::{self, triangular};
use faer::linalg::{householder, triangular_solve};
use faer::prelude::*;
use faer::{Accum, ColMut, ColRef, Mat, MatMut, MatRef, Par};

/// The order from which the reduction is blocked (faer's `blocking_threshold`, $256^2$
/// entries); below it faer's unblocked reduction runs.
pub(crate) const BLOCKED_FROM: usize = 256;

/// The Hessenberg reduction of `a` in place: $H$ in its upper Hessenberg part, the
/// reflectors' essential parts below the subdiagonal and their block factors in
/// `householder` (block size `householder.nrows()`), exactly as faer's
/// `hessenberg_in_place` stores them. `stack` serves faer's unblocked reduction below
/// [`BLOCKED_FROM`] (sized by faer's `hessenberg_in_place_scratch`).
pub(crate) fn hessenberg_in_place(
    a: MatMut<'_, f64>,
    householder: MatMut<'_, f64>,
    par: Par,
    stack: &mut dyn_stack::MemStack,
) {
    let n = a.nrows();
    assert!(a.ncols() == n && householder.ncols() == n.saturating_sub(1));
    if n < BLOCKED_FROM {
        faer::linalg::evd::hessenberg::hessenberg_in_place(a, householder, par, stack, Default::default());
    } else {
        blocked(a, householder, par);
    }
}

/// faer's `hessenberg_gqvdg_blocked` for `f64`.
#[allow(non_snake_case)]
fn blocked(mut A: MatMut<'_, f64>, mut H: MatMut<'_, f64>, par: Par) {
    let n = A.nrows();
    let b = H.nrows();
    let mut Z = Mat::<f64>::zeros(n, b);
    let mut X = Mat::<f64>::zeros(n, b);
    let mut x = vec![0.0; n];
    let mut beta = vec![0.0; b];
    let mut j = 0;
    while j < n {
        let bs = b.min(n - j);
        let bs_u = bs.min(n - j - 1);
        {
            let mut T11 = H.rb_mut().submatrix_mut(0, j, bs_u, bs_u);
            panel(
                A.rb_mut().submatrix_mut(j, j, n - j, n - j),
                Z.rb_mut().submatrix_mut(j, 0, n - j, bs),
                T11.rb_mut(),
                &mut beta[..bs],
                &mut x,
                par,
            );
            let mut X = X.rb_mut().subcols_mut(0, bs_u);
            let (mut X0, X12) = X.rb_mut().split_at_row_mut(j);
            let (_, mut X2) = X12.split_at_row_mut(bs_u);
            let (_, Z12) = Z.rb_mut().subcols_mut(0, bs_u).split_at_row_mut(j);
            let (mut Z1, mut Z2) = Z12.split_at_row_mut(bs_u);
            let (_, A01, _, A11) = A.rb_mut().split_at_mut(j, j);
            let (mut A01, mut A02) = A01.split_at_col_mut(bs_u);
            let (A11, mut A12, A21, mut A22) = A11.split_at_mut(bs_u, bs_u);
            let U1 = A11.rb();
            let U2 = A21.rb();
            let T1 = T11.rb();
            // the reflectors' rows with a nonzero entry below the panel, where they are few:
            // every product with U2 below reads and writes only those rows (columns) of the
            // matrix (the rest would add exact zeros)
            let rows = support(U2);
            let rows = rows.as_deref();
            // the rows above the panel: A0 (I - U T^-1 U^T)
            triangular::matmul(
                X0.rb_mut(),
                BlockStructure::Rectangular,
                Accum::Replace,
                A01.rb(),
                BlockStructure::Rectangular,
                U1,
                BlockStructure::StrictTriangularLower,
                1.0,
                par,
            );
            add_transpose_times(X0.rb_mut().transpose_mut(), U2, A02.rb().transpose(), rows, par);
            triangular_solve::solve_lower_triangular_in_place(T1.transpose(), X0.rb_mut().transpose_mut(), par);
            triangular::matmul(
                A01.rb_mut(),
                BlockStructure::Rectangular,
                Accum::Add,
                X0.rb(),
                BlockStructure::Rectangular,
                U1.transpose(),
                BlockStructure::StrictTriangularUpper,
                -1.0,
                par,
            );
            sub_times_rows(A02.rb_mut().transpose_mut(), U2, X0.rb().transpose(), rows, par);
            // the trailing rows from the right, by the products Z = A U gathered in the panel
            triangular_solve::solve_lower_triangular_in_place(T1.transpose(), Z1.rb_mut().transpose_mut(), par);
            triangular_solve::solve_lower_triangular_in_place(T1.transpose(), Z2.rb_mut().transpose_mut(), par);
            sub_times_rows(A12.rb_mut().transpose_mut(), U2, Z1.rb().transpose(), rows, par);
            sub_times_rows(A22.rb_mut().transpose_mut(), U2, Z2.rb().transpose(), rows, par);
            // and from the left
            let mut X = X2.rb_mut().transpose_mut();
            triangular::matmul(
                X.rb_mut(),
                BlockStructure::Rectangular,
                Accum::Replace,
                U1.transpose(),
                BlockStructure::StrictTriangularUpper,
                A12.rb(),
                BlockStructure::Rectangular,
                1.0,
                par,
            );
            add_transpose_times(X.rb_mut(), U2, A22.rb(), rows, par);
            triangular_solve::solve_lower_triangular_in_place(T1.transpose(), X.rb_mut(), par);
            triangular::matmul(
                A12.rb_mut(),
                BlockStructure::Rectangular,
                Accum::Add,
                U1,
                BlockStructure::StrictTriangularLower,
                X.rb(),
                BlockStructure::Rectangular,
                -1.0,
                par,
            );
            sub_times_rows(A22.rb_mut(), U2, X.rb(), rows, par);
        }
        let m = n - j;
        let mut A = A.rb_mut().submatrix_mut(j, j, m, bs);
        for k in 0..bs {
            if k + 1 < m {
                A[(k + 1, k)] = beta[k];
            }
        }
        j += bs;
    }
}

/// The rows of `u` holding a nonzero entry, when they are at most half of its rows; `None`
/// (all rows, the dense products) otherwise. The reflectors of a state matrix whose bodies
/// are coupled only to their neighbours (a chain without cross links) touch a handful of
/// rows each: there a panel's 48 reflectors span about 48 of the up to 2000 rows, and the
/// block updates restricted to them cost $O(n b^2)$ instead of $O(n^2 b)$.
fn support(u: MatRef<'_, f64>) -> Option<Vec<usize>> {
    let rows: Vec<usize> = (0..u.nrows()).filter(|&i| (0..u.ncols()).any(|c| u[(i, c)] != 0.0)).collect();
    (2 * rows.len() <= u.nrows()).then_some(rows)
}

/// The rows `rows` of `m` (all its columns) as a matrix of their own.
fn gather_rows(m: MatRef<'_, f64>, rows: &[usize]) -> Mat<f64> {
    Mat::from_fn(rows.len(), m.ncols(), |i, j| m[(rows[i], j)])
}

/// $Y \mathrel{+}= U^T A$, on the rows of $A$ (and $U$) in `rows` where given. With
/// transposed arguments, $Y^T \mathrel{+}= A^T U$ on the columns of $A^T$ in `rows`.
fn add_transpose_times(y: MatMut<'_, f64>, u: MatRef<'_, f64>, a: MatRef<'_, f64>, rows: Option<&[usize]>, par: Par) {
    match rows {
        None => matmul::matmul(y, Accum::Add, u.transpose(), a, 1.0, par),
        Some(r) => matmul::matmul(y, Accum::Add, gather_rows(u, r).transpose(), gather_rows(a, r), 1.0, par),
    }
}

/// $A \mathrel{-}= U X$, on the rows of $A$ (and $U$) in `rows` where given. With
/// transposed arguments, $A^T \mathrel{-}= X^T U^T$ on the columns of $A^T$ in `rows`.
fn sub_times_rows(mut a: MatMut<'_, f64>, u: MatRef<'_, f64>, x: MatRef<'_, f64>, rows: Option<&[usize]>, par: Par) {
    match rows {
        None => matmul::matmul(a, Accum::Add, u, x, -1.0, par),
        Some(r) => {
            let mut part = gather_rows(a.rb(), r);
            matmul::matmul(part.as_mut(), Accum::Add, gather_rows(u, r), x, -1.0, par);
            for (p, &i) in r.iter().enumerate() {
                a.rb_mut().row_mut(i).copy_from(part.row(p));
            }
        }
    }
}

/// faer's `hessenberg_gqvdg_unblocked` for `f64`: the reflectors of one panel, the
/// products $Z = A U$ and the block factor $T$, with the trailing product on
/// [`trailing_product`]. `x` is scratch of at least the panel's width.
#[allow(non_snake_case)]
fn panel(
    mut A: MatMut<'_, f64>,
    mut Z: MatMut<'_, f64>,
    mut H: MatMut<'_, f64>,
    beta: &mut [f64],
    x: &mut [f64],
    par: Par,
) {
    let n = A.nrows();
    let b = H.nrows();
    for k in 0..b {
        let mut x0 = ColMut::from_slice_mut(&mut x[..k]);
        let (T00, T01, _, T11) = H.rb_mut().split_at_mut(k, k);
        let (mut T01, _) = T01.split_first_col_mut().unwrap();
        let (mut T11, _, _, _) = T11.split_at_mut(1, 1);
        let T11 = &mut T11[(0, 0)];
        let (U0, A12) = A.rb_mut().split_at_col_mut(k);
        let (mut A1, A2) = A12.split_first_col_mut().unwrap();
        let (Z0, Z12) = Z.rb_mut().split_at_col_mut(k);
        let (Z1, _) = Z12.split_first_col_mut().unwrap();
        let U0 = U0.rb();
        let Z0 = Z0.rb();
        let T00 = T00.rb();
        let (U00, U10) = U0.split_at_row(k);
        let (U10, U20) = U10.split_first_row().unwrap();
        x0.copy_from(U10.transpose());
        triangular_solve::solve_upper_triangular_in_place(T00, x0.rb_mut().as_mat_mut(), par);
        matmul::matmul(A1.rb_mut().as_mat_mut(), Accum::Add, Z0, x0.rb().as_mat(), -1.0, par);
        let (mut A01, A11) = A1.rb_mut().split_at_row_mut(k);
        let (mut A11, mut A21) = A11.split_at_row_mut(1);
        let A11 = &mut A11[0];
        triangular::matmul(
            x0.rb_mut().as_mat_mut(),
            BlockStructure::Rectangular,
            Accum::Replace,
            U00.transpose(),
            BlockStructure::StrictTriangularUpper,
            A01.rb().as_mat(),
            BlockStructure::Rectangular,
            1.0,
            par,
        );
        for (xi, &u) in x0.rb_mut().iter_mut().zip(U10.iter()) {
            *xi += *A11 * u;
        }
        matmul::matmul(x0.rb_mut().as_mat_mut(), Accum::Add, U20.transpose(), A21.rb().as_mat(), 1.0, par);
        triangular_solve::solve_lower_triangular_in_place(T00.transpose(), x0.rb_mut().as_mat_mut(), par);
        triangular::matmul(
            A01.rb_mut().as_mat_mut(),
            BlockStructure::Rectangular,
            Accum::Add,
            U00,
            BlockStructure::StrictTriangularLower,
            x0.rb().as_mat(),
            BlockStructure::Rectangular,
            -1.0,
            par,
        );
        *A11 -= U10.iter().zip(x0.rb().iter()).map(|(u, x)| u * x).sum::<f64>();
        matmul::matmul(A21.rb_mut().as_mat_mut(), Accum::Add, U20, x0.rb().as_mat(), -1.0, par);
        if k + 1 < n {
            let (mut A11, mut A21) = A21.rb_mut().split_at_row_mut(1);
            let A11 = &mut A11[0];
            let info = householder::make_householder_in_place(A11, A21.rb_mut());
            beta[k] = *A11;
            *A11 = 1.0;
            *T11 = info.tau;
        } else {
            *T11 = f64::INFINITY;
        }
        trailing_product(Z1, A2.rb(), A21.rb(), par);
        matmul::matmul(T01.rb_mut().as_mat_mut(), Accum::Replace, U20.transpose(), A21.rb().as_mat(), 1.0, par);
    }
}

/// $y = A v$ for the trailing matrix $A$ (column-major) of a panel step: eight columns per
/// pass over $y$ (AVX2 and FMA where the processor has them, else faer's product), the
/// rows split between two threads where `par` has them and the product is large
/// (faer's own threshold for a parallel product, $256^2$ entries).
fn trailing_product(y: ColMut<'_, f64>, a: MatRef<'_, f64>, v: ColRef<'_, f64>, par: Par) {
    let (m, k) = (a.nrows(), a.ncols());
    if m == 0 {
        return;
    }
    #[cfg(target_arch = "x86_64")]
    if a.row_stride() == 1 && y.row_stride() == 1 && k > 0 && simd_available() {
        // the columns with a nonzero weight (a chain's reflectors have a handful) and
        // their weights; the others would add exact zeros
        let (cols, weights): (Vec<usize>, Vec<f64>) = (0..k).filter(|&j| v[j] != 0.0).map(|j| (j, v[j])).unzip();
        let lda = a.col_stride() as usize;
        let threads = if m * cols.len() >= 256 * 256 { par.degree().min(2) } else { 1 };
        let out = y.as_ptr_mut();
        // SAFETY: `a` is column-major with column stride `lda`, `m` rows and `k` columns, and
        // every listed column is below `k`, so every read below is inside it; `out` is `m`
        // contiguous entries; the two halves write disjoint rows.
        unsafe {
            let out = std::slice::from_raw_parts_mut(out, m);
            if threads < 2 {
                axpy8(m, &cols, a.as_ptr(), lda, &weights, out);
            } else {
                let half = (m / 2) & !7;
                let (top, bottom) = out.split_at_mut(half);
                let (p, q) = (a.as_ptr() as usize, a.as_ptr().add(half) as usize);
                rayon::join(
                    || axpy8(half, &cols, p as *const f64, lda, &weights, top),
                    || axpy8(m - half, &cols, q as *const f64, lda, &weights, bottom),
                );
            }
        }
        return;
    }
    matmul::matmul(y.as_mat_mut(), Accum::Replace, a, v.as_mat(), 1.0, par);
}

/// Whether the processor runs [`axpy8`] (AVX2 and FMA), asked once.
#[cfg(target_arch = "x86_64")]
fn simd_available() -> bool {
    static AVAILABLE: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *AVAILABLE.get_or_init(|| is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma"))
}

/// $y = \sum_t w_t a_{c_t}$ over the columns $c_t$ of `cols` (of `a`, `m` rows, column
/// stride `lda`) with the weights `w`: each pass over `y` adds eight columns.
///
/// # Safety
/// The processor has AVX2 and FMA; `a` points to columns of at least `m` entries each,
/// `lda` apart, every index in `cols` one of them; `w` has as many entries as `cols` and
/// `y` has `m`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn axpy8(m: usize, cols: &[usize], a: *const f64, lda: usize, w: &[f64], y: &mut [f64]) {
    use std::arch::x86_64::*;
    let k = cols.len();
    debug_assert!(w.len() == k && y.len() == m);
    y.fill(0.0);
    let out = y.as_mut_ptr();
    let mut j = 0;
    // SAFETY (all pointer arithmetic below): rows i < m of the listed columns, by the contract
    unsafe {
        while j < k {
            let width = (k - j).min(8);
            let mut s = [_mm256_setzero_pd(); 8];
            let mut c = [a; 8];
            for t in 0..width {
                s[t] = _mm256_set1_pd(w[j + t]);
                c[t] = a.add(cols[j + t] * lda);
            }
            // columns past the last repeat the first with a zero weight
            for t in width..8 {
                c[t] = c[0];
            }
            let mut i = 0;
            while i + 8 <= m {
                let mut y0 = _mm256_loadu_pd(out.add(i));
                let mut y1 = _mm256_loadu_pd(out.add(i + 4));
                for t in 0..8 {
                    y0 = _mm256_fmadd_pd(_mm256_loadu_pd(c[t].add(i)), s[t], y0);
                    y1 = _mm256_fmadd_pd(_mm256_loadu_pd(c[t].add(i + 4)), s[t], y1);
                }
                _mm256_storeu_pd(out.add(i), y0);
                _mm256_storeu_pd(out.add(i + 4), y1);
                i += 8;
            }
            while i < m {
                let mut acc = *out.add(i);
                for t in 0..width {
                    acc += *c[t].add(i) * w[j + t];
                }
                *out.add(i) = acc;
                i += 1;
            }
            j += width;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::Mat;
    use rand::{Rng, SeedableRng};

    /// $Q^T A Q$ with $Q$ from the reflectors `h`, `factors` (block size `block`), which
    /// must be orthogonal to within $10^{-13}$.
    fn similar(a: &Mat<f64>, h: &Mat<f64>, factors: &Mat<f64>, par: Par) -> Mat<f64> {
        let n = a.nrows();
        let mut q = Mat::<f64>::identity(n, n);
        let block = factors.nrows();
        let mut memory = dyn_stack::MemBuffer::new(
            householder::apply_block_householder_sequence_on_the_right_in_place_scratch::<f64>(n - 1, block, n - 1),
        );
        householder::apply_block_householder_sequence_on_the_right_in_place_with_conj(
            h.as_ref().submatrix(1, 0, n - 1, n - 1),
            factors.as_ref(),
            faer::Conj::No,
            q.as_mut().submatrix_mut(1, 1, n - 1, n - 1),
            par,
            dyn_stack::MemStack::new(&mut memory),
        );
        let gram = q.transpose() * &q - Mat::<f64>::identity(n, n);
        assert!(gram.norm_max() <= 1e-13, "Q^T Q - I: {:e}", gram.norm_max());
        q.transpose() * a * &q
    }

    /// The state matrix $\begin{bmatrix} -M^{-1}B & -M^{-1}C \\ I & 0 \end{bmatrix}$ of a
    /// chain of `bodies` seeded masses, each coupled to its neighbours only, but for the
    /// last `tail` bodies, which are coupled to each other all to all (so that the
    /// reflectors are sparse until the reduction reaches them, and dense from there on).
    fn chain_state(bodies: usize, tail: usize, rng: &mut impl Rng) -> Mat<f64> {
        let mut b = Mat::<f64>::zeros(bodies, bodies);
        let mut c = Mat::<f64>::zeros(bodies, bodies);
        let mut link = |i: usize, j: usize, rng: &mut dyn rand::RngCore| {
            let (k, d) = (rng.random_range(1e3..3e4), rng.random_range(0.5..50.0));
            for (m, v) in [(&mut c, k), (&mut b, d)] {
                m[(i, i)] += v;
                if j < bodies {
                    m[(j, j)] += v;
                    m[(i, j)] -= v;
                    m[(j, i)] -= v;
                }
            }
        };
        for i in 0..bodies {
            // to the ground (j out of range) and to the previous body
            link(i, bodies, rng);
            if i > 0 {
                link(i, i - 1, rng);
            }
        }
        for i in bodies - tail..bodies {
            for j in bodies - tail..i.saturating_sub(1) {
                link(i, j, rng);
            }
        }
        let mass: Vec<f64> = (0..bodies).map(|_| rng.random_range(1.0..5.0)).collect();
        Mat::from_fn(2 * bodies, 2 * bodies, |i, j| match (i < bodies, j < bodies) {
            (true, true) => -b[(i, j)] / mass[i],
            (true, false) => -c[(i, j - bodies)] / mass[i],
            (false, true) => f64::from(u8::from(i - bodies == j)),
            (false, false) => 0.0,
        })
    }

    /// On seeded random matrices (orders about the blocked threshold, one not a multiple of
    /// the block) and on chains' state matrices (whose reflectors are sparse, so that the
    /// block updates run on their rows alone: all the way, and until a densely coupled
    /// tail), on one thread and on two: $Q$ is orthogonal and $Q^T A Q$ is the Hessenberg
    /// matrix to within $10^{-13} \|A\|_F$, and on the random matrices $H$ agrees with
    /// faer's own reduction to $10^{-12} \|A\|_F$ (the same reflectors up to rounding: an
    /// unreduced Hessenberg reduction of $A$ is unique once $Q e_1 = e_1$ and the signs are
    /// fixed, as both fix them).
    #[test]
    fn the_reduction_is_a_similarity_to_a_hessenberg_matrix_and_matches_faers() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(23);
        let mut cases = vec![];
        for (n, block) in [(256, 32), (301, 48), (517, 64)] {
            cases.push((Mat::<f64>::from_fn(n, n, |_, _| rng.random_range(-1.0..1.0)), block, false));
        }
        cases.push((chain_state(150, 0, &mut rng), 48, true));
        cases.push((chain_state(263, 0, &mut rng), 64, true));
        cases.push((chain_state(200, 40, &mut rng), 48, true));
        for (a, block, sparse) in cases {
            let n = a.nrows();
            for par in [Par::Seq, Par::rayon(2)] {
                let mut ours = a.clone();
                let mut factors = Mat::<f64>::zeros(block, n - 1);
                let mut memory =
                    dyn_stack::MemBuffer::new(faer::linalg::evd::hessenberg::hessenberg_in_place_scratch::<f64>(
                        n,
                        block,
                        par,
                        Default::default(),
                    ));
                hessenberg_in_place(ours.as_mut(), factors.as_mut(), par, dyn_stack::MemStack::new(&mut memory));
                if sparse {
                    // the first panel's reflectors below it (as stored, the heads aside)
                    // touch few rows, so its updates ran on those rows alone
                    let below = ours.as_ref().submatrix(block + 1, 0, n - block - 1, block);
                    assert!(support(below).is_some(), "n {n}: the chain's reflectors are dense");
                }
                // faer's own, compared on the random matrices only (see below)
                let mut theirs = a.clone();
                if !sparse {
                    let mut their_factors = Mat::<f64>::zeros(block, n - 1);
                    faer::linalg::evd::hessenberg::hessenberg_in_place(
                        theirs.as_mut(),
                        their_factors.as_mut(),
                        par,
                        dyn_stack::MemStack::new(&mut memory),
                        Default::default(),
                    );
                }
                let scale = a.norm_l2();
                let back = similar(&a, &ours, &factors, par);
                for j in 0..n {
                    for i in 0..n {
                        let want = if i <= j + 1 { ours[(i, j)] } else { 0.0 };
                        assert!((back[(i, j)] - want).abs() <= 1e-13 * scale, "n {n}: Q^T A Q ({i}, {j})");
                        // a chain's Hessenberg matrix is nearly reducible (its reflectors are
                        // fixed by rounding-level columns), so it is not unique: faer's own on
                        // one thread and on two differ by 0.11-0.17 ||A||_F there
                        if i <= j + 1 && !sparse {
                            assert!((ours[(i, j)] - theirs[(i, j)]).abs() <= 1e-12 * scale, "n {n}: H ({i}, {j})");
                        }
                    }
                }
            }
        }
    }

    /// The kernel against a plain sum on odd shapes (rows not a multiple of eight, fewer
    /// than eight columns left over, a column stride above the rows) and on both thread
    /// counts.
    #[test]
    fn the_trailing_product_is_the_matrix_times_the_vector() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        for (m, k) in [(1, 1), (7, 3), (13, 9), (300, 301), (517, 260)] {
            let big = Mat::<f64>::from_fn(m + 3, k, |_, _| rng.random_range(-1.0..1.0));
            let a = big.as_ref().subrows(2, m);
            let v = faer::Col::<f64>::from_fn(k, |_| rng.random_range(-1.0..1.0));
            for par in [Par::Seq, Par::rayon(2)] {
                let mut y = faer::Col::<f64>::from_fn(m, |_| f64::NAN);
                trailing_product(y.as_mut(), a, v.as_ref(), par);
                for i in 0..m {
                    let want: f64 = (0..k).map(|j| a[(i, j)] * v[j]).sum();
                    assert!((y[i] - want).abs() <= 1e-13 * (k as f64), "{m}x{k} row {i}: {} against {want}", y[i]);
                }
            }
        }
    }
}
