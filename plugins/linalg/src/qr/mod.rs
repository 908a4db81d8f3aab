//! The real eigendecomposition the faer backend runs: faer's blocked Hessenberg reduction
//! written out for `f64` in [`hessenberg`] with its trailing matrix-vector products on a
//! kernel of our own (order 2000: the reduction 1.32-1.44 s with faer's, 0.93 s with it),
//! then the Schur QR of faer 0.24.4 vendored in [`real_schur`] with its deflation window's
//! reordering fixed, then (if asked) the eigenvectors of the quasi-triangular form
//! ([`vectors`]) carried back by the reduction's orthogonal factor.
//!
//! $$A = Z T Z^T,\qquad T \text{ quasi upper triangular},\qquad A (Z X) = (Z X) \Lambda$$
//!
//! Why not `faer::linalg::evd::evd_real`: its Schur QR is crate-private, so it cannot be
//! given a reduction that ran on a different parallelism from the QR (the reduction's
//! products gain from a second thread at order 1000, faer's parallel products in the QR's
//! sweeps do not; the sweeps here share each window's updates between two threads
//! instead, beside the next window's chase: the QR of a chain's balanced state matrix of
//! order 1000 from 0.46-0.52 s to 0.30-0.48 s, medians 0.52 and 0.48 s, on a noisy host),
//! and it
//! drops the QR's convergence verdict. And in faer 0.24.4 that QR could loop without end
//! on weakly coupled, critically damped chains, whose eigenvalues come in nearly
//! defective pairs: the aggressive early deflation bubble-sorts the window's deflated
//! blocks by modulus, and faer's sort ended each pass's range only at the last swap's
//! place, so two blocks of nearly equal modulus whose order flipped back with each swap
//! (rounding in the standardized blocks) were swapped for ever. And `schur_swap` reported
//! every swap as done, also one that `schur_swap_22` had refused as unstable without
//! touching the matrix. Here the sort's range also shrinks by one place each pass, and a
//! refused swap is reported; otherwise the arithmetic is faer's, so that a decomposition
//! faer finished comes out as faer computed it. (LAPACK's `dlaqr3` sorts the undeflated
//! blocks instead, with a range that shrinks by construction. Tried here, it took the
//! critically damped chain of order 1000 from 0.169 to 0.127 s, but its other rounding
//! split a 14-fold eigenvalue of the plain chain of order 2000 so that the sparse
//! pencil's shapes missed their bound and `eigen --shapes` fell back to the dense
//! vectors, 3.6 s to 7.9 s.) Every loop of the QR is then bounded:
//! the sweeps by faer's $30 \max(10, n)$ iterations, whose verdict is returned.

// faer's code in faer's formatting, so that it still reads against its upstream
#[rustfmt::skip]
pub(crate) mod real_schur;
#[rustfmt::skip]
pub(crate) mod vectors;
pub(crate) mod hessenberg;

use faer::linalg::evd::SchurParams;
use faer::{Conj, Mat, MatRef, Par};
use imita_core::C64;

/// The active order from which the QR's sweeps share each window's far updates between
/// two threads, beside the next window's chase (where rayon has two threads or more).
/// Measured on two cores, a chain's balanced state matrix, values only, 40 interleaved runs
/// each: order 1000 QR minimum 0.459 to 0.299 s (median 0.524 to 0.475 s), the `--ill`
/// chain 0.361 to 0.273 s (0.549 to 0.365 s); order 2000 2.6-3.3 s to 2.0-2.5 s. Below a few
/// hundred a window's updates take microseconds, less than waking the other thread.
pub(crate) const PIPELINE_FROM: usize = 300;

/// Shifts and deflation windows (faer's `recommended_*` callbacks) and the order from which
/// the QR deflates through a window (below it faer's double-shift `lahqr`).
#[derive(Clone, Copy, Debug)]
pub(crate) struct QrSettings {
    pub shift_count: extern "C" fn(usize, usize) -> usize,
    pub deflation_window: extern "C" fn(usize, usize) -> usize,
    pub blocking_threshold: usize,
}

/// How the two phases share the threads.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Parallelism {
    /// The Hessenberg reduction and the products with the reduction's orthogonal factor.
    pub reduction: Par,
    /// The Schur QR's sweeps and windows and the eigenvectors of the Schur form.
    pub qr: Par,
}

impl Parallelism {
    /// The wider of the two, which sizes the workspace and decides whether the call runs
    /// on rayon's workers.
    pub fn widest(&self) -> Par {
        match (self.reduction, self.qr) {
            (Par::Seq, p) | (p, _) => p,
        }
    }
}

/// The eigenvalues of `a` (a complex pair with `Im > 0` first) and, if `vectors`, its right
/// eigenvectors packed as LAPACK packs them (a pair's real and imaginary parts in two
/// columns): the vectors of the [`schur`] form's $T$, mapped by $Z$. `Err(i)` when the QR
/// did not converge within its iteration bound (`i` eigenvalues from the top are missing).
pub(crate) fn eigen(
    a: MatRef<'_, f64>,
    vectors: bool,
    par: Parallelism,
    settings: QrSettings,
) -> Result<(Vec<C64>, Option<Mat<f64>>), usize> {
    let n = a.nrows();
    let (t, z, values) = schur(a, vectors, par, settings)?;
    let u = z.map(|z| {
        let mut x = Mat::<f64>::zeros(n, n);
        vectors::evd_from_real_schur_imp(t.as_ref(), x.as_mut(), par.qr, faer::Auto::<f64>::auto());
        let mut u = Mat::<f64>::zeros(n, n);
        faer::linalg::matmul::triangular::matmul(
            u.as_mut(),
            faer::linalg::matmul::triangular::BlockStructure::Rectangular,
            faer::Accum::Replace,
            z.as_ref(),
            faer::linalg::matmul::triangular::BlockStructure::Rectangular,
            x.as_ref(),
            faer::linalg::matmul::triangular::BlockStructure::TriangularUpper,
            1.0,
            par.reduction,
        );
        u
    });
    Ok((values, u))
}

/// What [`schur`] returns: $T$ (or $H$), $Z$ where asked for, the eigenvalues.
pub(crate) type SchurForm = (Mat<f64>, Option<Mat<f64>>, Vec<C64>);

/// The real Schur form $A = Z T Z^T$ by faer's Hessenberg reduction and the vendored QR:
/// `(T, Some(Z), values)` if `full` ($T$ quasi-upper-triangular: exact zeros below its
/// 1x1 and 2x2 diagonal blocks), else `(H, None, values)` with only the
/// eigenvalues converged (the QR works on the active rows and columns alone). `Err(i)`
/// as for [`eigen`].
pub(crate) fn schur(
    a: MatRef<'_, f64>,
    full: bool,
    par: Parallelism,
    settings: QrSettings,
) -> Result<SchurForm, usize> {
    use faer::linalg::evd::hessenberg as faer_hessenberg;
    use faer::linalg::householder;
    let n = a.nrows();
    assert_eq!(n, a.ncols(), "a square matrix");
    if n == 0 {
        return Ok((Mat::zeros(0, 0), full.then(|| Mat::zeros(0, 0)), vec![]));
    }
    let mut schur: SchurParams = faer::Auto::<f64>::auto();
    schur.recommended_shift_count = settings.shift_count;
    schur.recommended_deflation_window = settings.deflation_window;
    schur.blocking_threshold = settings.blocking_threshold;
    let block = faer::linalg::qr::no_pivoting::factor::recommended_block_size::<f64>(n - 1, n - 1).max(1);
    let wide = par.widest();
    let scratch = dyn_stack::StackReq::any_of(&[
        faer_hessenberg::hessenberg_in_place_scratch::<f64>(n, block, wide, Default::default()),
        householder::apply_block_householder_sequence_on_the_right_in_place_scratch::<f64>(n - 1, block, n - 1),
        faer::linalg::evd::schur::multishift_qr_scratch::<f64>(n, n, full, full, wide, schur),
    ]);
    let mut memory = dyn_stack::MemBuffer::new(scratch);
    let stack = dyn_stack::MemStack::new(&mut memory);

    let mut h = a.to_owned();
    let mut reflectors = Mat::<f64>::zeros(block, n - 1);
    hessenberg::hessenberg_in_place(h.as_mut(), reflectors.as_mut(), par.reduction, stack);
    let mut z = full.then(|| Mat::<f64>::identity(n, n));
    if let Some(z) = z.as_mut() {
        householder::apply_block_householder_sequence_on_the_right_in_place_with_conj(
            h.as_ref().submatrix(1, 0, n - 1, n - 1),
            reflectors.as_ref(),
            Conj::No,
            z.as_mut().submatrix_mut(1, 1, n - 1, n - 1),
            par.reduction,
            stack,
        );
    }
    clear_below_subdiagonal(h.as_mut());
    let mut re = faer::Col::<f64>::zeros(n);
    let mut im = faer::Col::<f64>::zeros(n);
    let (missing, _, _) = real_schur::multishift_qr(
        full,
        h.as_mut(),
        z.as_mut().map(|z| z.as_mut()),
        re.as_mut(),
        im.as_mut(),
        0,
        n,
        par.qr,
        stack,
        schur,
    );
    if missing != 0 {
        return Err(missing.unsigned_abs());
    }
    if full {
        // the windows' workspace was the lower left of H (as in LAPACK's dlaqr0): cleared,
        // as dhseqr clears it
        clear_below_subdiagonal(h.as_mut());
    }
    let values = (0..n).map(|i| C64::new(re[i], im[i])).collect();
    Ok((h, z, values))
}

/// Zeros below the first subdiagonal of the square `h` (the reflectors' storage after
/// the reduction, the windows' workspace after the QR).
fn clear_below_subdiagonal(mut h: faer::MatMut<'_, f64>) {
    let n = h.nrows();
    for j in 0..n {
        for i in j + 2..n {
            h[(i, j)] = 0.0;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::real_schur::schur_swap;
    use faer::Mat;

    /// Two strongly non-normal 2x2 blocks with eigenvalues $1 \pm 2i$ and $1 + 10^{-6} \pm 2i$
    /// cannot be swapped stably: `schur_swap_22` refuses, and the refusal must reach the
    /// caller with the matrix as it was (faer 0.24.4 reported it as done).
    #[test]
    fn a_refused_swap_of_two_blocks_is_reported_and_leaves_the_matrix() {
        let rows =
            [[1.0, 2e6, 1.0, -0.3], [-2e-6, 1.0, 0.4, 0.9], [0.0, 0.0, 1.0 + 1e-6, 2e-6], [0.0, 0.0, -2e6, 1.0 + 1e-6]];
        let t0 = Mat::<f64>::from_fn(4, 4, |i, j| rows[i][j]);
        let mut t = t0.clone();
        let mut q = Mat::<f64>::identity(4, 4);
        let refused = schur_swap(t.as_mut(), Some(q.as_mut()), 0, 2, 2);
        assert_ne!(refused, 0, "an unstable swap was reported as done");
        assert_eq!(t, t0, "a refused swap changed the matrix");
        assert_eq!(q, Mat::<f64>::identity(4, 4), "a refused swap changed the basis");
    }

    /// Two blocks with distinct eigenvalues are swapped: the Schur form is the same matrix
    /// in the new basis and the eigenvalues have traded places.
    #[test]
    fn a_stable_swap_of_two_blocks_moves_the_eigenvalues_and_keeps_the_matrix() {
        let rows = [[1.0, 2.0, 0.7, -0.3], [-2.0, 1.0, 0.4, 0.9], [0.0, 0.0, -3.0, 5.0], [0.0, 0.0, -1.0, -3.0]];
        let t0 = Mat::<f64>::from_fn(4, 4, |i, j| rows[i][j]);
        let mut t = t0.clone();
        let mut q = Mat::<f64>::identity(4, 4);
        assert_eq!(schur_swap(t.as_mut(), Some(q.as_mut()), 0, 2, 2), 0);
        let back = &q * &t * q.transpose();
        assert!((&back - &t0).norm_l2() < 1e-14 * t0.norm_l2(), "Q T Q^T is not the matrix");
        assert!(t[(2, 0)] == 0.0 && t[(2, 1)] == 0.0 && t[(3, 0)] == 0.0 && t[(3, 1)] == 0.0);
        // the top block now carries -3 +- i sqrt(5): trace -6, determinant 14
        let (tr, det) = (t[(0, 0)] + t[(1, 1)], t[(0, 0)] * t[(1, 1)] - t[(0, 1)] * t[(1, 0)]);
        assert!((tr + 6.0).abs() < 1e-13 && (det - 14.0).abs() < 1e-12, "trace {tr}, determinant {det}");
    }
}
