//! # imita-linalg
//!
//! The two dense linear algebra backends behind [`imita_core::DenseLinalg`]:
//!
//! - `nalgebra`: LU, Cholesky and a real Schur form, with eigenvectors by
//!   back-substitution on the quasi-triangular factor (as LAPACK's `trevc`);
//!   little overhead, best for small orders;
//! - `faer`: faer's blocked LU, Cholesky and eigendecomposition; best for large orders;
//! - `lapack` (cargo feature `lapack`, the system's OpenBLAS): LAPACK's `dgesv`, `dposv`,
//!   `dgeev`, `dsyevd` and `dgees`, the routines numpy and scipy call (the `lapack` module).
//!
//! Both compute the same quantities; the tests hold them to each other. The
//! registry chooses between them by the cost priors registered here (and, once
//! timings exist, by measurement).
//!
//! ```
//! use imita_core::DenseLinalg;
//! use nalgebra::DMatrix;
//! let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -4.0, 0.0]);
//! let e = imita_linalg::Nalgebra.eigen(&a).unwrap();
//! assert!(e.values.iter().all(|l| (l.im.abs() - 2.0).abs() < 1e-12));
//! ```

use imita_core::{AnalysisError, DenseLinalg, Eigen, Features, C64};
use imita_registry::{submit, Entry, Factory};
use nalgebra::{Cholesky, DMatrix, DVector, Schur};

/// The nalgebra backend.
#[derive(Debug, Clone, Copy, Default)]
pub struct Nalgebra;

/// The faer backend.
#[derive(Debug, Clone, Copy, Default)]
pub struct Faer;

#[cfg(feature = "lapack")]
pub mod lapack;
mod qr;
#[cfg(feature = "lapack")]
pub use lapack::Lapack;

fn singular(what: &str) -> AnalysisError {
    AnalysisError::Singular { what: what.to_string() }
}

fn check_finite(a: &DMatrix<f64>) -> Result<(), AnalysisError> {
    if a.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(AnalysisError::Numerical("matrix has a NaN or infinite entry".into()))
    }
}

/// nalgebra's real Schur form of `a` (unbalanced, order at least one).
fn real_schur(a: &DMatrix<f64>) -> Result<Schur<f64, nalgebra::Dyn>, AnalysisError> {
    Schur::try_new(a.clone(), f64::EPSILON, 100 * a.nrows().max(10))
        .ok_or_else(|| AnalysisError::NoConvergence { what: "real Schur form (QR iteration)".into() })
}

impl DenseLinalg for Nalgebra {
    fn name(&self) -> &'static str {
        "nalgebra"
    }

    fn solve(&self, a: &DMatrix<f64>, b: &DMatrix<f64>) -> Result<DMatrix<f64>, AnalysisError> {
        check_finite(a)?;
        a.clone().lu().solve(b).ok_or_else(|| singular("LU found a zero pivot"))
    }

    fn solve_spd(&self, a: &DMatrix<f64>, b: &DMatrix<f64>) -> Result<DMatrix<f64>, AnalysisError> {
        check_finite(a)?;
        Cholesky::new(a.clone()).map(|c| c.solve(b)).ok_or_else(|| singular("matrix is not positive definite"))
    }

    fn eigen(&self, a: &DMatrix<f64>) -> Result<Eigen, AnalysisError> {
        check_finite(a)?;
        let n = a.nrows();
        if n == 0 {
            return Ok(Eigen { values: vec![], vectors: DMatrix::zeros(0, 0) });
        }
        let schur = real_schur(a)?;
        let values: Vec<C64> = schur.complex_eigenvalues().iter().copied().collect();
        let (q, t) = schur.unpack();
        let vectors = quasi_triangular_eigenvectors(&t, &values);
        let qc = q.map(|x| C64::new(x, 0.0));
        let mut v = qc * vectors;
        for mut col in v.column_iter_mut() {
            let norm = col.norm();
            if norm > 0.0 {
                col /= C64::new(norm, 0.0);
            }
        }
        Ok(Eigen { values, vectors: v })
    }

    fn eigenvalues(&self, a: &DMatrix<f64>) -> Result<Vec<C64>, AnalysisError> {
        check_finite(a)?;
        let n = a.nrows();
        if n == 0 {
            return Ok(vec![]);
        }
        Ok(real_schur(a)?.complex_eigenvalues().iter().copied().collect())
    }

    fn schur(&self, a: &DMatrix<f64>) -> Result<(DMatrix<f64>, DMatrix<f64>), AnalysisError> {
        check_finite(a)?;
        if a.nrows() == 0 {
            return Ok((DMatrix::zeros(0, 0), DMatrix::zeros(0, 0)));
        }
        Ok(real_schur(a)?.unpack())
    }

    fn eigen_symmetric(&self, a: &DMatrix<f64>) -> Result<(Vec<f64>, DMatrix<f64>), AnalysisError> {
        check_finite(a)?;
        let n = a.nrows();
        let sym = DMatrix::from_fn(n, n, |i, j| if i >= j { a[(i, j)] } else { a[(j, i)] });
        let e = nalgebra::SymmetricEigen::try_new(sym, f64::EPSILON, 100 * n.max(10))
            .ok_or_else(|| AnalysisError::NoConvergence { what: "symmetric QR iteration".into() })?;
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by(|&i, &j| e.eigenvalues[i].total_cmp(&e.eigenvalues[j]));
        let values = order.iter().map(|&i| e.eigenvalues[i]).collect();
        let vectors = DMatrix::from_fn(n, n, |r, c| e.eigenvectors[(r, order[c])]);
        Ok((values, vectors))
    }
}

/// Solve `(M - lambda I) x = r` for a 1x1 or 2x2 diagonal block `M`, perturbing
/// an exactly singular pivot to `small`.
fn block_solve(t: &DMatrix<f64>, (s, size): (usize, usize), lambda: C64, r: &[C64], small: f64) -> [C64; 2] {
    let guard = |d: C64| if d.norm() < small { C64::new(small, 0.0) } else { d };
    if size == 1 {
        let d = guard(C64::new(t[(s, s)], 0.0) - lambda);
        [r[0] / d, C64::new(0.0, 0.0)]
    } else {
        let a = C64::new(t[(s, s)], 0.0) - lambda;
        let b = C64::new(t[(s, s + 1)], 0.0);
        let c = C64::new(t[(s + 1, s)], 0.0);
        let d = C64::new(t[(s + 1, s + 1)], 0.0) - lambda;
        let det = guard(a * d - b * c);
        [(r[0] * d - b * r[1]) / det, (a * r[1] - c * r[0]) / det]
    }
}

/// Eigenvectors of a real quasi-upper-triangular `t` for its eigenvalues
/// `values` (in block order), by back-substitution in complex arithmetic.
fn quasi_triangular_eigenvectors(t: &DMatrix<f64>, values: &[C64]) -> DMatrix<C64> {
    let n = t.nrows();
    let small = f64::EPSILON * t.amax().max(f64::MIN_POSITIVE);
    let bl = imita_core::linalg::schur_blocks(t.as_view());
    let mut out = DMatrix::<C64>::zeros(n, n);
    let mut col = 0;
    for (bi, &(s, size)) in bl.iter().enumerate() {
        for k in 0..size {
            let lambda = values[s + k];
            let mut y = DVector::<C64>::zeros(n);
            if size == 1 {
                y[s] = C64::new(1.0, 0.0);
            } else {
                // null vector of the 2x2 block [[a, b], [c, d]] - lambda I
                let (a, b) = (t[(s, s)], t[(s, s + 1)]);
                let (c, d) = (t[(s + 1, s)], t[(s + 1, s + 1)]);
                let v1 = [C64::new(b, 0.0), lambda - a];
                let v2 = [lambda - d, C64::new(c, 0.0)];
                let (p, q) = if v1[0].norm() + v1[1].norm() >= v2[0].norm() + v2[1].norm() {
                    (v1[0], v1[1])
                } else {
                    (v2[0], v2[1])
                };
                y[s] = p;
                y[s + 1] = q;
            }
            let end = s + size;
            for &(js, jsize) in bl[..bi].iter().rev() {
                let mut r = [C64::new(0.0, 0.0); 2];
                for (m, rm) in r.iter_mut().enumerate().take(jsize) {
                    let row = js + m;
                    let mut acc = C64::new(0.0, 0.0);
                    for l in js + jsize..end {
                        acc += y[l] * t[(row, l)];
                    }
                    *rm = -acc;
                }
                let x = block_solve(t, (js, jsize), lambda, &r, small);
                for m in 0..jsize {
                    y[js + m] = x[m];
                }
                // rescale to avoid overflow in long back-substitutions
                let big = y.camax();
                if big > 1e100 {
                    y /= C64::new(big, 0.0);
                }
            }
            out.set_column(col, &y);
            col += 1;
        }
    }
    out
}

fn to_faer(a: &DMatrix<f64>) -> faer::Mat<f64> {
    faer::Mat::from_fn(a.nrows(), a.ncols(), |i, j| a[(i, j)])
}

/// `a` as faer sees it, without a copy (nalgebra stores a matrix column by column).
fn view(a: &DMatrix<f64>) -> faer::MatRef<'_, f64> {
    faer::MatRef::from_column_major_slice(a.as_slice(), a.nrows(), a.ncols())
}

fn from_faer(a: faer::MatRef<'_, f64>) -> DMatrix<f64> {
    DMatrix::from_fn(a.nrows(), a.ncols(), |i, j| a[(i, j)])
}

/// The order from which faer's calls run on all of rayon's threads (the eigendecomposition's
/// QR among them; its Hessenberg reduction from [`REDUCTION_PARALLEL_ORDER`]). Measured on
/// two cores (a chain's balanced state matrix, values only, 3 to 5 interleaved runs):
/// at order 1000 two threads were no faster (0.37-0.44 s against 0.36-0.39 s on one), at
/// order 2000 they were (2.34-2.79 s with 32 shifts against 3.15-3.62 s on one thread
/// with 16), the Hessenberg reduction alone 1.25 s against 2.23 s.
const PARALLEL_ORDER: usize = 1500;

/// Shifts per multishift QR sweep: faer's defaults (32 from order 150, 64 from 590)
/// measured slower here than 16 at every order from 200 to 2000 on one thread (order
/// 1000: 0.36 s against 0.48 s for the eigenvalues of a chain's state matrix); from
/// [`PARALLEL_ORDER`], on two threads, 32 (the sweeps' matrix products are then large
/// enough to share).
extern "C" fn shift_count(n: usize, _active: usize) -> usize {
    match n {
        0..30 => 2,
        30..60 => 4,
        60..150 => 12,
        150..PARALLEL_ORDER => 16,
        _ => 32,
    }
}

/// The aggressive-early-deflation window to go with [`shift_count`]. From order 400 a window
/// of 40 rather than 32: on the balanced state matrices of the bench's chains (one thread,
/// median of five) 40 was level with 32 at orders 500 and 1000 (0.073 against 0.073 s,
/// 0.399 against 0.395 s; the `--ill` chain 0.351 against 0.347 s) and faster on the
/// critically damped chain, whose nearly defective pairs deflate slowly (0.030 against
/// 0.044 s, 0.182 against 0.239 s); at order 300 it cost the chain 9%. Windows of 63 and
/// more at order 1000 made faer's QR crawl on the critically damped chain (minutes: its
/// deflation window reordering, `schur_swap_22`, without progress; measured before the
/// sort that did not end was bounded in [`qr`]).
extern "C" fn deflation_window(n: usize, _active: usize) -> usize {
    match n {
        0..30 => 2,
        30..60 => 4,
        60..150 => 10,
        150..400 => 32,
        400..PARALLEL_ORDER => 40,
        _ => 64,
    }
}

/// The work $m k n$ of a product from which faer's product runs on all of rayon's threads
/// (order 128 for square factors). Measured on two cores, best of three: two threads took
/// 0.71x one thread's time at order 128, 0.57x at 300, 0.48x at 1000, and 1.43x at 64.
const MATMUL_PARALLEL_WORK: usize = 128 * 128 * 128;

/// One thread below [`PARALLEL_ORDER`], all of rayon's threads from it: every faer call
/// here names its parallelism (faer's global default, with its `rayon` feature, is all
/// threads at every size).
fn parallelism(n: usize) -> faer::Par {
    threads_if(n >= PARALLEL_ORDER)
}

/// All of rayon's threads where `large` (and there are several), else one. `large` is
/// decided first: asking rayon for its thread count starts its global pool, whose idle
/// workers then spin about 10 ms beside the caller before they sleep. On two cores a
/// 60-body chain's `imita random --method modal` (state order 120, no parallel work at all)
/// took 30-31 ms when its eigendecomposition asked, 21-23 ms when it did not (20 runs each).
fn threads_if(large: bool) -> faer::Par {
    if !large {
        return faer::Par::Seq;
    }
    match rayon::current_num_threads() {
        threads @ 2.. => faer::Par::rayon(threads),
        _ => faer::Par::Seq,
    }
}

/// The parallelism of faer's eigendecomposition at order `n`: the Hessenberg reduction on
/// all threads from [`REDUCTION_PARALLEL_ORDER`], the QR from [`PARALLEL_ORDER`].
fn phases(n: usize) -> qr::Parallelism {
    qr::Parallelism { reduction: threads_if(n >= REDUCTION_PARALLEL_ORDER), qr: parallelism(n) }
}

/// The order from which faer's Hessenberg reduction runs on all threads (its QR only from
/// [`PARALLEL_ORDER`]). Measured on two cores, the reduction alone, medians of seven: one
/// thread against two 0.035 against 0.037 s at order 500 (a balanced state matrix), 0.040
/// against 0.034 s at 600, 0.087 against 0.067 s at 750 (seeded random matrices), 0.165
/// against 0.12-0.13 s at 1000. The whole decomposition at order 1000 (values, medians of
/// 11), one thread, the reduction on two, both on two: chain 0.485 / 0.467 / 0.566 s,
/// critically damped chain 0.170 / 0.127 / 0.116 s, `--ill` chain 0.345 / 0.358 / 0.342 s:
/// the chain's QR, most of its time, loses on two threads.
const REDUCTION_PARALLEL_ORDER: usize = 600;

/// Runs `f`, a faer call on parallelism `par`, on one of rayon's worker threads when
/// `par` uses them. Called from outside the pool, faer's sequential stretches (the QR's
/// small bulge chases, the panel factorizations) run on the calling thread while the
/// pool's workers, just idle, spin beside it: three busy threads on two cores. On a
/// worker the caller sleeps instead. Measured on two cores, values of a chain's
/// balanced state matrix of order 2000, five interleaved runs: median 2.95 s from the
/// caller against 2.40 s on a worker (the ill-conditioned chain: 2.44 s against 2.12 s).
fn on_workers<R: Send>(par: faer::Par, f: impl FnOnce() -> R + Send) -> R {
    if matches!(par, faer::Par::Seq) || rayon::current_thread_index().is_some() {
        f()
    } else {
        rayon::scope(|_| f())
    }
}

/// The eigenvalues (a complex pair with `Im > 0` first) and, if asked, the right
/// eigenvectors packed as LAPACK packs them.
type Evd = (Vec<C64>, Option<faer::Mat<f64>>);

/// The order from which faer's QR deflates through an aggressive-early-deflation window
/// (faer's `blocking_threshold`; below it faer runs its double-shift `lahqr`, which has
/// an iteration bound).
const DEFLATION_WINDOW_ORDER: usize = 75;

/// `step`, a factorization of `a` by the vendored QR ([`qr::eigen`] or [`qr::schur`]) that
/// returns the eigenvalues first, on the settings of the tuned multishift QR if `window`,
/// else of the double-shift `lahqr` alone; refused unless the QR converged within its
/// iteration bound and its eigenvalues pass [`trace_holds`].
fn faer_qr_once<R>(
    a: faer::MatRef<'_, f64>,
    window: bool,
    step: impl FnOnce(qr::QrSettings) -> Result<(Vec<C64>, R), usize>,
) -> Result<(Vec<C64>, R), AnalysisError> {
    let settings = qr::QrSettings {
        shift_count,
        deflation_window,
        blocking_threshold: if window { DEFLATION_WINDOW_ORDER } else { usize::MAX },
    };
    let (values, rest) = step(settings).map_err(|missing| AnalysisError::NoConvergence {
        what: format!("faer eigendecomposition ({missing} eigenvalues after the QR's iteration bound)"),
    })?;
    if !trace_holds(a, &values) {
        return Err(AnalysisError::NoConvergence {
            what: "faer eigendecomposition (the eigenvalues' sum is not the trace: the QR did not converge)".into(),
        });
    }
    Ok((values, rest))
}

/// Whether `values` can be the eigenvalues of `a` as a backward stable QR leaves them: all
/// finite, their sum $\operatorname{tr} A$ to within $16 n \varepsilon (\sqrt n \|A\|_F +
/// \sum |\lambda_i|)$ (the trace of a backward error $E$ is at most $\sqrt n \|E\|_F$). A
/// QR's unconverged leftovers fail it.
fn trace_holds(a: faer::MatRef<'_, f64>, values: &[C64]) -> bool {
    let n = a.nrows() as f64;
    let trace: f64 = (0..a.nrows()).map(|i| a[(i, i)]).sum();
    let sum: f64 = values.iter().map(|l| l.re).sum();
    let size: f64 = values.iter().map(|l| l.norm()).sum();
    let tolerance = 16.0 * n * f64::EPSILON * (n.sqrt() * a.norm_l2() + size);
    values.iter().all(|l| l.re.is_finite() && l.im.is_finite()) && (sum - trace).abs() <= tolerance
}

/// A factorization of `a` by the vendored QR (`step`, as for [`faer_qr_once`], given the
/// phases' parallelism at `a`'s order) with the tuned QR and, should that QR miss its
/// iteration bound or the trace test, once more with `lahqr` alone (below
/// [`DEFLATION_WINDOW_ORDER`] the QR is `lahqr` either way).
fn faer_qr<R: Send>(
    a: &DMatrix<f64>,
    step: impl Fn(faer::MatRef<'_, f64>, qr::Parallelism, qr::QrSettings) -> Result<(Vec<C64>, R), usize> + Sync,
) -> Result<(Vec<C64>, R), AnalysisError> {
    let n = a.nrows();
    let par = phases(n);
    let run = |window| on_workers(par.widest(), || faer_qr_once(view(a), window, |s| step(view(a), par, s)));
    match run(true) {
        Err(_) if n >= DEFLATION_WINDOW_ORDER => run(false),
        done => done,
    }
}

/// faer's real eigendecomposition of `a` (values, and vectors if asked) by [`faer_qr`].
fn faer_evd(a: &DMatrix<f64>, vectors: bool) -> Result<Evd, AnalysisError> {
    faer_qr(a, |a, par, settings| qr::eigen(a, vectors, par, settings))
}

impl DenseLinalg for Faer {
    fn name(&self) -> &'static str {
        "faer"
    }

    fn solve(&self, a: &DMatrix<f64>, b: &DMatrix<f64>) -> Result<DMatrix<f64>, AnalysisError> {
        use faer::linalg::lu::partial_pivoting::{factor, solve};
        check_finite(a)?;
        let n = a.nrows();
        let par = parallelism(n);
        let (mut lu, mut x) = (to_faer(a), to_faer(b));
        let (mut perm, mut perm_inv) = (vec![0usize; n], vec![0usize; n]);
        let mut mem = dyn_stack::MemBuffer::new(dyn_stack::StackReq::any_of(&[
            factor::lu_in_place_scratch::<usize, f64>(n, n, par, Default::default()),
            solve::solve_in_place_scratch::<usize, f64>(n, x.ncols(), par),
        ]));
        on_workers(par, || {
            let stack = dyn_stack::MemStack::new(&mut mem);
            let (_, p) = factor::lu_in_place(lu.as_mut(), &mut perm, &mut perm_inv, par, stack, Default::default());
            solve::solve_in_place_with_conj(lu.as_ref(), lu.as_ref(), p, faer::Conj::No, x.as_mut(), par, stack);
        });
        let out = from_faer(x.as_ref());
        if out.iter().all(|v| v.is_finite()) {
            Ok(out)
        } else {
            Err(singular("LU found a zero pivot"))
        }
    }

    fn solve_spd(&self, a: &DMatrix<f64>, b: &DMatrix<f64>) -> Result<DMatrix<f64>, AnalysisError> {
        use faer::linalg::cholesky::llt::{factor, solve};
        check_finite(a)?;
        let n = a.nrows();
        let par = parallelism(n);
        let (mut l, mut x) = (to_faer(a), to_faer(b));
        let mut mem = dyn_stack::MemBuffer::new(dyn_stack::StackReq::any_of(&[
            factor::cholesky_in_place_scratch::<f64>(n, par, Default::default()),
            solve::solve_in_place_scratch::<f64>(n, x.ncols(), par),
        ]));
        on_workers(par, || {
            let stack = dyn_stack::MemStack::new(&mut mem);
            let none =
                factor::LltRegularization { dynamic_regularization_delta: 0.0, dynamic_regularization_epsilon: 0.0 };
            factor::cholesky_in_place(l.as_mut(), none, par, stack, Default::default())
                .map_err(|_| singular("matrix is not positive definite"))?;
            solve::solve_in_place_with_conj(l.as_ref(), faer::Conj::No, x.as_mut(), par, stack);
            Ok(())
        })?;
        Ok(from_faer(x.as_ref()))
    }

    fn eigen(&self, a: &DMatrix<f64>) -> Result<Eigen, AnalysisError> {
        check_finite(a)?;
        let n = a.nrows();
        let (values, u) = faer_evd(a, true)?;
        // faer packs a complex pair's vector as LAPACK does: columns j and j + 1 hold
        // its real and imaginary parts, for the eigenvalue with Im > 0 at j
        let u = u.expect("vectors were asked for");
        let mut vectors = DMatrix::<C64>::zeros(n, n);
        let mut j = 0;
        while j < n {
            if values[j].im == 0.0 {
                for i in 0..n {
                    vectors[(i, j)] = C64::new(u[(i, j)], 0.0);
                }
                j += 1;
            } else {
                for i in 0..n {
                    vectors[(i, j)] = C64::new(u[(i, j)], u[(i, j + 1)]);
                    vectors[(i, j + 1)] = C64::new(u[(i, j)], -u[(i, j + 1)]);
                }
                j += 2;
            }
        }
        Ok(Eigen { values, vectors })
    }

    fn eigenvalues(&self, a: &DMatrix<f64>) -> Result<Vec<C64>, AnalysisError> {
        check_finite(a)?;
        faer_evd(a, false).map(|(values, _)| values)
    }

    /// The real Schur form by faer's reduction and the vendored QR (`qr::schur`), on the
    /// eigendecomposition's phases and parallelism.
    fn schur(&self, a: &DMatrix<f64>) -> Result<(DMatrix<f64>, DMatrix<f64>), AnalysisError> {
        check_finite(a)?;
        let (_, (t, z)) =
            faer_qr(a, |a, par, settings| qr::schur(a, true, par, settings).map(|(t, z, values)| (values, (t, z))))?;
        let z = z.expect("the full Schur form was asked for");
        Ok((from_faer(z.as_ref()), from_faer(t.as_ref())))
    }

    fn inverse(&self, a: &DMatrix<f64>) -> Result<DMatrix<f64>, AnalysisError> {
        use faer::linalg::lu::partial_pivoting::{factor, inverse};
        check_finite(a)?;
        let n = a.nrows();
        if a.ncols() != n {
            return Err(AnalysisError::Numerical(format!("inverse of a {n}x{} matrix", a.ncols())));
        }
        let par = parallelism(n);
        let mut lu = to_faer(a);
        let mut out = DMatrix::zeros(n, n);
        let (mut perm, mut perm_inv) = (vec![0usize; n], vec![0usize; n]);
        let mut mem = dyn_stack::MemBuffer::new(dyn_stack::StackReq::any_of(&[
            factor::lu_in_place_scratch::<usize, f64>(n, n, par, Default::default()),
            inverse::inverse_scratch::<usize, f64>(n, par),
        ]));
        on_workers(par, || {
            let stack = dyn_stack::MemStack::new(&mut mem);
            let (_, p) = factor::lu_in_place(lu.as_mut(), &mut perm, &mut perm_inv, par, stack, Default::default());
            let dst = faer::MatMut::from_column_major_slice_mut(out.as_mut_slice(), n, n);
            inverse::inverse(dst, lu.as_ref(), lu.as_ref(), p, par, stack);
        });
        if out.iter().all(|v| v.is_finite()) {
            Ok(out)
        } else {
            Err(singular("LU found a zero pivot"))
        }
    }

    /// faer's blocked products, $P = a q$ and the lower triangle of $P a^T$ (half a
    /// product), mirrored; on all of rayon's threads from the work `MATMUL_PARALLEL_WORK`.
    fn congruence(&self, a: &DMatrix<f64>, q: &DMatrix<f64>) -> Result<DMatrix<f64>, AnalysisError> {
        use faer::linalg::matmul::triangular::{self, BlockStructure};
        imita_core::linalg::congruence_shapes(a, q)?;
        let (p, m) = (a.nrows(), a.ncols());
        let par = threads_if(p * m * m >= MATMUL_PARALLEL_WORK);
        let mut aq = DMatrix::zeros(p, m);
        let dst = faer::MatMut::from_column_major_slice_mut(aq.as_mut_slice(), p, m);
        faer::linalg::matmul::matmul(dst, faer::Accum::Replace, view(a), view(q), 1.0, par);
        let mut out = DMatrix::zeros(p, p);
        let dst = faer::MatMut::from_column_major_slice_mut(out.as_mut_slice(), p, p);
        let rect = BlockStructure::Rectangular;
        triangular::matmul(
            dst,
            BlockStructure::TriangularLower,
            faer::Accum::Replace,
            view(&aq),
            rect,
            view(a).transpose(),
            rect,
            1.0,
            par,
        );
        imita_core::linalg::mirror_lower(&mut out);
        Ok(out)
    }

    fn eigen_symmetric(&self, a: &DMatrix<f64>) -> Result<(Vec<f64>, DMatrix<f64>), AnalysisError> {
        check_finite(a)?;
        let n = a.nrows();
        use faer::linalg::evd::{self, ComputeEigenvectors};
        let par = parallelism(n);
        let mut s = faer::diag::Diag::<f64>::zeros(n);
        let mut u = faer::Mat::<f64>::zeros(n, n);
        let mut mem = dyn_stack::MemBuffer::new(evd::self_adjoint_evd_scratch::<f64>(
            n,
            ComputeEigenvectors::Yes,
            par,
            Default::default(),
        ));
        // faer reads the lower triangle
        on_workers(par, || {
            evd::self_adjoint_evd(
                view(a),
                s.as_mut(),
                Some(u.as_mut()),
                par,
                dyn_stack::MemStack::new(&mut mem),
                Default::default(),
            )
        })
        .map_err(|e| AnalysisError::NoConvergence { what: format!("faer symmetric eigendecomposition: {e:?}") })?;
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by(|&i, &j| s[i].total_cmp(&s[j]));
        let values = order.iter().map(|&i| s[i]).collect();
        let vectors = DMatrix::from_fn(n, n, |r, c| u[(r, order[c])]);
        Ok((values, vectors))
    }
}

/// Prior for the nalgebra backend: seconds for an eigen analysis with a state
/// matrix of order `features.n`, fitted to `cargo bench --bench eigen` on the
/// development machine (97 us at order 20, 48 ms at order 200).
pub fn nalgebra_cost(f: &Features) -> f64 {
    let n = f.n as f64;
    2e-5 + 6.0e-9 * n * n * n
}

/// Prior for the faer backend (153 us at order 20, 21 ms at 200, 1.2 s at 1000).
pub fn faer_cost(f: &Features) -> f64 {
    let n = f.n as f64;
    1e-4 + 2.0e-9 * n * n * n
}

fn make_nalgebra() -> Box<dyn DenseLinalg> {
    Box::new(Nalgebra)
}

fn make_faer() -> Box<dyn DenseLinalg> {
    Box::new(Faer)
}

submit! { Entry { name: "nalgebra", version: env!("CARGO_PKG_VERSION"), origin: env!("CARGO_PKG_NAME"),
description: "nalgebra LU / Cholesky / real Schur with back-substituted eigenvectors",
handles: "dense general and symmetric positive definite; small orders",
prior_cost: nalgebra_cost, factory: Factory::Linalg(make_nalgebra) } }
submit! { Entry { name: "faer", version: env!("CARGO_PKG_VERSION"), origin: env!("CARGO_PKG_NAME"),
description: "faer blocked LU / Cholesky / eigendecomposition / real Schur",
handles: "dense general and symmetric positive definite; large orders",
prior_cost: faer_cost, factory: Factory::Linalg(make_faer) } }

/// Prior for the LAPACK backend (OpenBLAS on two threads): a little more to call than
/// nalgebra, at large orders about numpy's times (eigvals 0.46 s at order 1000).
#[cfg(feature = "lapack")]
pub fn lapack_cost(f: &Features) -> f64 {
    let n = f.n as f64;
    3e-5 + 1.2e-9 * n * n * n
}

#[cfg(feature = "lapack")]
fn make_lapack() -> Box<dyn DenseLinalg> {
    Box::new(Lapack)
}

#[cfg(feature = "lapack")]
submit! { Entry { name: "lapack", version: env!("CARGO_PKG_VERSION"), origin: env!("CARGO_PKG_NAME"),
description: "LAPACK (the system's OpenBLAS): dgesv / dposv / dgeev / dsyevd / dgees",
handles: "dense general and symmetric positive definite; large orders",
prior_cost: lapack_cost, factory: Factory::Linalg(make_lapack) } }

/// Referenced by the binary so the linker keeps this crate's registrations.
pub fn linked() {}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn residual(a: &DMatrix<f64>, e: &Eigen) -> f64 {
        let ac = a.map(|x| C64::new(x, 0.0));
        let mut worst: f64 = 0.0;
        for (j, l) in e.values.iter().enumerate() {
            let v = e.vectors.column(j);
            let r = &ac * v - v * *l;
            worst = worst.max(r.norm() / (v.norm() * a.norm()));
        }
        worst
    }

    /// Every backend this build has.
    fn backends() -> Vec<&'static dyn DenseLinalg> {
        #[allow(unused_mut)]
        let mut v: Vec<&'static dyn DenseLinalg> = vec![&Nalgebra, &Faer];
        #[cfg(feature = "lapack")]
        v.push(&Lapack);
        v
    }

    /// Every backend's real Schur form (where it has one): Q orthogonal, T quasi-upper
    /// triangular, Q T Q^T = A; the eigen analyses of the same matrices agree across backends.
    #[test]
    fn schur_forms_reconstruct_the_matrix_on_seeded_random_matrices() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(23);
        // faer's QR deflates through windows from order 75 and pipelines its sweeps from 300
        for &n in &[1usize, 2, 5, 16, 33, 120, 320] {
            let a = DMatrix::from_fn(n, n, |_, _| rng.random_range(-1.0..1.0));
            let mut had = 0;
            let tol = 1e-14 * n.max(50) as f64;
            for be in backends() {
                let Ok((q, t)) = be.schur(&a) else { continue };
                had += 1;
                let orthogonality = (&q * q.transpose() - DMatrix::identity(n, n)).amax();
                assert!(orthogonality < tol, "{} n={n}: {orthogonality}", be.name());
                assert!((&q * &t * q.transpose() - &a).amax() < tol * a.amax().max(1.0), "{} n={n}", be.name());
                for j in 0..n {
                    for i in j + 1..n {
                        // below the first subdiagonal: zero; on it, only inside a 2x2 block
                        let sub_ok = i == j + 1 && (j == 0 || t[(j, j - 1)] == 0.0);
                        assert!(t[(i, j)] == 0.0 || sub_ok, "{} n={n}: T[{i},{j}] = {}", be.name(), t[(i, j)]);
                    }
                }
            }
            assert!(had >= 2, "nalgebra and faer have a Schur form");
        }
    }

    /// Every backend, on seeded random matrices: small residuals, and the same eigenvalues.
    /// Every backend's inverse and congruence against the definitions, on seeded matrices
    /// of orders 0 to 200 (faer's products go parallel from order 128) and rectangular
    /// congruences; the congruence symmetric to the last bit, misfit shapes an error.
    #[test]
    fn inverses_and_congruences_are_right_and_symmetric_on_every_backend() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        for &(p, m) in &[(0usize, 0usize), (1, 1), (3, 5), (7, 7), (40, 33), (200, 200)] {
            let a = DMatrix::from_fn(p, m, |_, _| rng.random_range(-1.0..1.0));
            let g = DMatrix::from_fn(m, m, |_, _| rng.random_range(-1.0..1.0));
            let q = &g * g.transpose();
            let want = &a * &q * a.transpose();
            let sq = DMatrix::from_fn(m, m, |_, _| rng.random_range(-1.0..1.0)) + DMatrix::identity(m, m) * 3.0;
            for be in backends() {
                let x = be.congruence(&a, &q).unwrap();
                let err = (&x - &want).amax() / want.amax().max(f64::MIN_POSITIVE);
                assert!(err <= 1e-13, "{} {p}x{m}: congruence off by {err:.1e}", be.name());
                assert!(x == x.transpose(), "{} {p}x{m}: congruence not symmetric", be.name());
                let inv = be.inverse(&sq).unwrap();
                let off = (&sq * &inv - DMatrix::identity(m, m)).amax();
                assert!(off <= 1e-12, "{} order {m}: A A^-1 - I = {off:.1e}", be.name());
            }
        }
        for be in backends() {
            let e = be.congruence(&DMatrix::zeros(2, 3), &DMatrix::zeros(2, 2)).unwrap_err();
            assert!(e.to_string().contains("a is 2x3, q 2x2"), "{}: {e}", be.name());
            assert!(be.inverse(&DMatrix::zeros(3, 3)).is_err(), "{}: the inverse of zero", be.name());
        }
    }

    #[test]
    fn backends_agree_on_seeded_random_matrices() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for &n in &[1usize, 2, 3, 7, 20, 41] {
            let a = DMatrix::from_fn(n, n, |_, _| rng.random_range(-1.0..1.0));
            let key = |c: &C64| (c.re, c.im);
            let mut reference: Option<Vec<C64>> = None;
            for be in backends() {
                let e = be.eigen(&a).unwrap();
                assert!(residual(&a, &e) < 1e-12, "{} n={n}: {}", be.name(), residual(&a, &e));
                // the eigenvalues alone are those of the decomposition, in its order
                let alone = be.eigenvalues(&a).unwrap();
                assert_eq!(alone.len(), n);
                for (p, q) in alone.iter().zip(&e.values) {
                    assert!((p - q).norm() <= 1e-12 * q.norm().max(1.0), "{} n={n}: {p} vs {q}", be.name());
                }
                let mut x: Vec<C64> = e.values.clone();
                x.sort_by(|a, b| key(a).partial_cmp(&key(b)).unwrap());
                match &reference {
                    None => reference = Some(x),
                    Some(y) => {
                        for (p, q) in x.iter().zip(y) {
                            assert!((p - q).norm() < 1e-10, "{} n={n}: {p} vs {q}", be.name());
                        }
                    }
                }
            }
        }
    }

    /// The trace test behind [`faer_evd`]'s refusals: a computed spectrum passes; one
    /// eigenvalue moved by a millionth of the matrix's size, or a NaN, does not.
    #[test]
    fn trace_holds_for_a_spectrum_and_not_for_an_unconverged_one() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(31);
        for &n in &[3usize, 40, 120] {
            let a = DMatrix::from_fn(n, n, |_, _| rng.random_range(-1.0..1.0));
            let values = Nalgebra.eigenvalues(&a).unwrap();
            assert!(trace_holds(view(&a), &values), "n={n}");
            let mut moved = values.clone();
            moved[n / 2] += C64::new(1e-6 * a.norm(), 0.0);
            assert!(!trace_holds(view(&a), &moved), "n={n}: a moved eigenvalue passed");
            let mut lost = values.clone();
            lost[0] = C64::new(f64::NAN, 0.0);
            assert!(!trace_holds(view(&a), &lost), "n={n}: a NaN passed");
        }
    }

    /// faer without the deflation window (its double-shift `lahqr`, [`faer_evd`]'s second
    /// try when the windowed QR misses its iteration bound) computes what nalgebra
    /// computes, values and vectors, on both sides of [`DEFLATION_WINDOW_ORDER`].
    #[test]
    fn faer_without_the_deflation_window_agrees_with_nalgebra() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(37);
        for &n in &[DEFLATION_WINDOW_ORDER - 5, DEFLATION_WINDOW_ORDER + 45] {
            let a = DMatrix::from_fn(n, n, |_, _| rng.random_range(-1.0..1.0));
            let seq = qr::Parallelism { reduction: faer::Par::Seq, qr: faer::Par::Seq };
            let (values, u) = faer_qr_once(view(&a), false, |s| qr::eigen(view(&a), true, seq, s)).unwrap();
            let mut want = Nalgebra.eigenvalues(&a).unwrap();
            let mut got = values.clone();
            let key = |l: &C64| (l.re, l.im);
            want.sort_by(|x, y| key(x).partial_cmp(&key(y)).unwrap());
            got.sort_by(|x, y| key(x).partial_cmp(&key(y)).unwrap());
            for (x, y) in got.iter().zip(&want) {
                assert!((x - y).norm() < 1e-10, "n={n}: {x} vs {y}");
            }
            // packed as LAPACK packs them: a pair's vector in columns j, j + 1
            let u = u.unwrap();
            let mut j = 0;
            while j < n {
                let l = values[j];
                let v = nalgebra::DVector::from_fn(n, |i, _| {
                    if l.im == 0.0 {
                        C64::new(u[(i, j)], 0.0)
                    } else {
                        C64::new(u[(i, j)], u[(i, j + 1)])
                    }
                });
                let r = a.map(|x| C64::new(x, 0.0)) * &v - &v * l;
                assert!(r.norm() < 1e-11 * a.norm() * v.norm(), "n={n}: residual {:.2e}", r.norm());
                j += if l.im == 0.0 { 1 } else { 2 };
            }
        }
    }

    /// From [`PARALLEL_ORDER`] faer runs on all threads: on a seeded random matrix of that
    /// order its eigenvalues keep the trace identities $\sum \lambda_i = \operatorname{tr} A$
    /// and $\sum \lambda_i^2 = \operatorname{tr} A^2$, and its solves their residuals.
    #[test]
    fn faer_on_all_threads_keeps_trace_identities_and_residuals() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(29);
        let n = PARALLEL_ORDER + 8;
        let a = DMatrix::from_fn(n, n, |_, _| rng.random_range(-1.0..1.0));
        let values = Faer.eigenvalues(&a).unwrap();
        assert_eq!(values.len(), n);
        let scale = a.norm_squared();
        let sum: C64 = values.iter().sum();
        assert!((sum - C64::new(a.trace(), 0.0)).norm() < 1e-10 * scale.sqrt(), "{sum}");
        let squares: C64 = values.iter().map(|l| l * l).sum();
        let want = a.component_mul(&a.transpose()).sum();
        assert!((squares - C64::new(want, 0.0)).norm() < 1e-10 * scale, "{squares} vs {want}");
        let b = DMatrix::from_fn(n, 2, |_, _| rng.random_range(-1.0..1.0));
        let x = Faer.solve(&a, &b).unwrap();
        assert!((&a * &x - &b).amax() < 1e-9);
        let spd = a.tr_mul(&a) + DMatrix::identity(n, n);
        let y = Faer.solve_spd(&spd, &b).unwrap();
        assert!((&spd * &y - &b).amax() < 1e-9);
        assert!(Faer.solve_spd(&(-&spd), &b).is_err(), "not positive definite, refused from the pool");
        let (lambda, v) = Faer.eigen_symmetric(&spd).unwrap();
        let residual = &spd * &v - &v * DMatrix::from_diagonal(&nalgebra::DVector::from_vec(lambda.clone()));
        assert!(residual.amax() < 1e-9 * lambda[n - 1], "symmetric residual {}", residual.amax());
        // called from one of rayon's workers (run in place there) or from outside it (sent
        // to one): the same arithmetic
        let inside = rayon::join(|| Faer.eigenvalues(&a).unwrap(), || ()).0;
        assert!(inside.iter().zip(&values).all(|(x, y)| x == y));
    }

    /// The balanced state matrix, built in place on a narrow mass's envelope factor or
    /// from a dense mass's backend solves, is $D^{-1} W D$ for
    /// $W = \begin{bmatrix} -A^{-1}B & -A^{-1}C \\ I & 0 \end{bmatrix}$ with $A^{-1}$ from
    /// nalgebra's dense Cholesky factor.
    #[test]
    fn balanced_state_matrix_is_a_scaling_of_the_state_matrix_for_narrow_and_dense_masses() {
        use imita_core::assemble::LinearSystem;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let n = 90;
        let symmetric = |rng: &mut rand_chacha::ChaCha8Rng, reach: usize, diagonal: f64| {
            let mut a = DMatrix::zeros(n, n);
            for i in 0..n {
                for j in 0..i {
                    if i - j <= reach || (i % 9 == 0 && i - j == 5) {
                        let v: f64 = rng.random_range(-1.0..1.0);
                        a[(i, j)] = v;
                        a[(j, i)] = v;
                    }
                }
                a[(i, i)] = diagonal + rng.random_range(0.0..1.0);
            }
            a
        };
        for (reach, narrow) in [(1, true), (n, false)] {
            let mass = symmetric(&mut rng, reach, n as f64);
            assert_eq!(imita_core::envelope::EnvelopeCholesky::narrow(&mass), narrow);
            let sys = LinearSystem {
                coordinates: (0..n).map(|i| format!("b{i}.x")).collect(),
                mass: mass.clone(),
                damping: symmetric(&mut rng, 2, 3.0) * 0.01,
                stiffness: symmetric(&mut rng, 2, 3.0) * 1e4,
                elements: Vec::new(),
            };
            let inverse = nalgebra::Cholesky::new(mass).unwrap().inverse();
            let (ab, ac) = (&inverse * &sys.damping, &inverse * &sys.stiffness);
            for be in backends() {
                let (w, d) = sys.balanced_state_matrix(be).unwrap();
                for i in 0..2 * n {
                    for j in 0..2 * n {
                        let expected = match (i < n, j < n) {
                            (true, true) => -ab[(i, j)],
                            (true, false) => -ac[(i, j - n)],
                            (false, true) => f64::from(i - n == j),
                            (false, false) => 0.0,
                        };
                        let scale = if i < n {
                            if j < n {
                                ab.amax()
                            } else {
                                ac.amax()
                            }
                        } else {
                            1.0
                        };
                        let got = w[(i, j)] * d[i] / d[j];
                        assert!(
                            (got - expected).abs() <= 1e-12 * scale,
                            "{} (narrow {narrow}): W[{i},{j}] = {got:e}, expected {expected:e}",
                            be.name()
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn solvers_agree_and_refuse_singular_matrices() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let n = 12;
        let m = DMatrix::from_fn(n, n, |_, _| rng.random_range(-1.0..1.0));
        let spd = &m * m.transpose() + DMatrix::identity(n, n);
        let b = DMatrix::from_fn(n, 2, |_, _| rng.random_range(-1.0..1.0));
        for be in backends() {
            let x = be.solve(&m, &b).unwrap();
            assert!((&m * &x - &b).amax() < 1e-10);
            let y = be.solve_spd(&spd, &b).unwrap();
            assert!((&spd * &y - &b).amax() < 1e-10);
            // symmetric eigen: ascending, orthonormal, reconstructing the matrix
            let (w, v) = be.eigen_symmetric(&spd).unwrap();
            assert!(w.windows(2).all(|p| p[0] <= p[1]), "{}: {w:?}", be.name());
            assert!((v.transpose() * &v - DMatrix::identity(n, n)).amax() < 1e-12, "{}", be.name());
            let back = &v * DMatrix::from_diagonal(&DVector::from_vec(w.clone())) * v.transpose();
            assert!((back - &spd).amax() < 1e-11 * spd.amax(), "{}", be.name());
            let zero = DMatrix::zeros(3, 3);
            assert!(be.solve(&zero, &DMatrix::identity(3, 3)).is_err(), "{}", be.name());
            assert!(be.solve_spd(&(-DMatrix::<f64>::identity(3, 3)), &DMatrix::identity(3, 3)).is_err());
        }
    }
}
