//! The `lapack` backend (cargo feature `lapack`): the system's LAPACK through
//! OpenBLAS (Debian's `libopenblas-dev`), the library numpy and scipy call.
//! `dgesv` (LU), `dposv` (Cholesky), `dgeev` (eigenvalues, and right eigenvectors
//! by back-substitution on the Schur form: backward stable), `dsyevd`
//! (symmetric, divide and conquer), `dgees` (the real Schur form, for
//! Bartels-Stewart) and BLAS `dgemm` (the congruence $a q a^T$); the inverse is `dgesv` on the
//! identity. Matrices are column-major on both sides, so nalgebra's storage is handed
//! over as it is.

use imita_core::{AnalysisError, DenseLinalg, Eigen, C64};
use nalgebra::DMatrix;
use std::os::raw::{c_char, c_int};

type Select = Option<extern "C" fn(*const f64, *const f64) -> c_int>;

#[link(name = "openblas")]
extern "C" {
    fn dgemm_(
        transa: *const c_char,
        transb: *const c_char,
        m: *const c_int,
        n: *const c_int,
        k: *const c_int,
        alpha: *const f64,
        a: *const f64,
        lda: *const c_int,
        b: *const f64,
        ldb: *const c_int,
        beta: *const f64,
        c: *mut f64,
        ldc: *const c_int,
    );
    fn dgesv_(
        n: *const c_int,
        nrhs: *const c_int,
        a: *mut f64,
        lda: *const c_int,
        ipiv: *mut c_int,
        b: *mut f64,
        ldb: *const c_int,
        info: *mut c_int,
    );
    fn dposv_(
        uplo: *const c_char,
        n: *const c_int,
        nrhs: *const c_int,
        a: *mut f64,
        lda: *const c_int,
        b: *mut f64,
        ldb: *const c_int,
        info: *mut c_int,
    );
    fn dgeev_(
        jobvl: *const c_char,
        jobvr: *const c_char,
        n: *const c_int,
        a: *mut f64,
        lda: *const c_int,
        wr: *mut f64,
        wi: *mut f64,
        vl: *mut f64,
        ldvl: *const c_int,
        vr: *mut f64,
        ldvr: *const c_int,
        work: *mut f64,
        lwork: *const c_int,
        info: *mut c_int,
    );
    fn dsyevd_(
        jobz: *const c_char,
        uplo: *const c_char,
        n: *const c_int,
        a: *mut f64,
        lda: *const c_int,
        w: *mut f64,
        work: *mut f64,
        lwork: *const c_int,
        iwork: *mut c_int,
        liwork: *const c_int,
        info: *mut c_int,
    );
    fn dgees_(
        jobvs: *const c_char,
        sort: *const c_char,
        select: Select,
        n: *const c_int,
        a: *mut f64,
        lda: *const c_int,
        sdim: *mut c_int,
        wr: *mut f64,
        wi: *mut f64,
        vs: *mut f64,
        ldvs: *const c_int,
        work: *mut f64,
        lwork: *const c_int,
        bwork: *mut c_int,
        info: *mut c_int,
    );
}

/// The LAPACK backend.
#[derive(Debug, Clone, Copy, Default)]
pub struct Lapack;

fn dim(n: usize) -> Result<c_int, AnalysisError> {
    c_int::try_from(n).map_err(|_| AnalysisError::Numerical(format!("order {n} exceeds LAPACK's 32-bit index")))
}

fn ch(c: u8) -> c_char {
    c as c_char
}

fn failed(routine: &str, info: c_int) -> AnalysisError {
    if info > 0 {
        AnalysisError::NoConvergence { what: format!("LAPACK {routine} (info = {info})") }
    } else {
        AnalysisError::Numerical(format!("LAPACK {routine}: argument {} was illegal", -info))
    }
}

/// A LAPACK routine that takes workspaces, called the documented way: first with
/// `lwork = liwork = -1` (the size query), then with workspaces of the sizes it asked for,
/// at least `min` doubles and `imin` integers. `call(work, lwork, iwork, liwork)` makes the
/// call and returns its `info`.
fn with_workspace(
    routine: &str,
    (min, imin): (usize, usize),
    mut call: impl FnMut(*mut f64, c_int, *mut c_int, c_int) -> c_int,
) -> Result<(), AnalysisError> {
    let (mut query, mut iquery) = (0.0, 0 as c_int);
    let info = call(&mut query, -1, &mut iquery, -1);
    if info != 0 {
        return Err(failed(&format!("{routine} (workspace query)"), info));
    }
    let (lwork, liwork) = ((query as usize).max(min).max(1), (iquery.max(0) as usize).max(imin).max(1));
    let (mut work, mut iwork) = (vec![0.0; lwork], vec![0 as c_int; liwork]);
    let info = call(work.as_mut_ptr(), dim(lwork)?, iwork.as_mut_ptr(), dim(liwork)?);
    if info != 0 {
        return Err(failed(routine, info));
    }
    Ok(())
}

/// Values and right eigenvectors (`vectors`) of `a` by `dgeev`.
fn geev(a: &DMatrix<f64>, vectors: bool) -> Result<(Vec<C64>, Option<DMatrix<C64>>), AnalysisError> {
    super::check_finite(a)?;
    let n = a.nrows();
    if n == 0 {
        return Ok((vec![], vectors.then(|| DMatrix::zeros(0, 0))));
    }
    let ni = dim(n)?;
    let mut m = a.clone();
    let (mut wr, mut wi) = (vec![0.0; n], vec![0.0; n]);
    let mut vr = vec![0.0; if vectors { n * n } else { 1 }];
    let mut vl = [0.0f64; 1];
    let (jobvl, jobvr) = (ch(b'N'), ch(if vectors { b'V' } else { b'N' }));
    let ldvr: c_int = if vectors { ni } else { 1 };
    let one: c_int = 1;
    with_workspace("dgeev", (4 * n, 0), |work, lwork, _, _| {
        let mut info = 0;
        // SAFETY: every buffer has the size LAPACK's documentation asks for at this order
        unsafe {
            dgeev_(
                &jobvl,
                &jobvr,
                &ni,
                m.as_mut_ptr(),
                &ni,
                wr.as_mut_ptr(),
                wi.as_mut_ptr(),
                vl.as_mut_ptr(),
                &one,
                vr.as_mut_ptr(),
                &ldvr,
                work,
                &lwork,
                &mut info,
            )
        };
        info
    })?;
    let values: Vec<C64> = wr.iter().zip(&wi).map(|(r, i)| C64::new(*r, *i)).collect();
    if !vectors {
        return Ok((values, None));
    }
    // a complex pair (wi[j] > 0, then wi[j+1] < 0) keeps re and im in columns j and j+1
    let mut v = DMatrix::<C64>::zeros(n, n);
    let mut j = 0;
    while j < n {
        if wi[j] != 0.0 && j + 1 < n {
            for r in 0..n {
                let (re, im) = (vr[r + j * n], vr[r + (j + 1) * n]);
                v[(r, j)] = C64::new(re, im);
                v[(r, j + 1)] = C64::new(re, -im);
            }
            j += 2;
        } else {
            for r in 0..n {
                v[(r, j)] = C64::new(vr[r + j * n], 0.0);
            }
            j += 1;
        }
    }
    Ok((values, Some(v)))
}

impl Lapack {
    /// The real Schur form $a = Q T Q^T$ by `dgees` (no ordering): `(Q, T)`.
    pub fn schur_form(a: &DMatrix<f64>) -> Result<(DMatrix<f64>, DMatrix<f64>), AnalysisError> {
        super::check_finite(a)?;
        let n = a.nrows();
        if n == 0 {
            return Ok((DMatrix::zeros(0, 0), DMatrix::zeros(0, 0)));
        }
        let ni = dim(n)?;
        let mut t = a.clone();
        let mut q = DMatrix::<f64>::zeros(n, n);
        let (mut wr, mut wi) = (vec![0.0; n], vec![0.0; n]);
        let (jobvs, sort) = (ch(b'V'), ch(b'N'));
        let mut sdim = 0;
        let mut bwork = [0 as c_int; 1];
        with_workspace("dgees", (3 * n, 0), |work, lwork, _, _| {
            let mut info = 0;
            // SAFETY: buffers of the documented sizes; no selection function with sort = 'N'
            unsafe {
                dgees_(
                    &jobvs,
                    &sort,
                    None,
                    &ni,
                    t.as_mut_ptr(),
                    &ni,
                    &mut sdim,
                    wr.as_mut_ptr(),
                    wi.as_mut_ptr(),
                    q.as_mut_ptr(),
                    &ni,
                    work,
                    &lwork,
                    bwork.as_mut_ptr(),
                    &mut info,
                )
            };
            info
        })?;
        Ok((q, t))
    }
}

/// The stack of the thread every LAPACK call runs on. OpenBLAS's threaded LU
/// (`dgetrf_parallel`) keeps its job tables for every thread it may start on the stack, once
/// per level of its recursion: more than the 2 MiB that Rust gives a spawned thread (cargo
/// test's, rayon's workers) holds. `modal`'s basis solve of order 400 crashed so
/// (a segmentation fault in `dgetrf_parallel`, reproducible with one test thread). The
/// stack is reserved, not touched: only the pages used are committed.
const STACK: usize = 256 << 20;

/// `f` on a thread of its own with a [`STACK`]-sized stack (on the caller's thread if
/// no thread can be started).
fn with_stack<T: Send>(f: impl FnOnce() -> T + Send) -> T {
    let mut slot = Some(f);
    let outcome = std::thread::scope(|s| {
        let slot = &mut slot;
        std::thread::Builder::new().stack_size(STACK).spawn_scoped(s, move || slot.take().map(|f| f())).ok().map(|h| {
            match h.join() {
                Ok(v) => v,
                Err(panic) => std::panic::resume_unwind(panic),
            }
        })
    });
    match outcome.flatten() {
        Some(v) => v,
        None => (slot.take().expect("not run"))(),
    }
}

impl DenseLinalg for Lapack {
    fn name(&self) -> &'static str {
        "lapack"
    }

    fn solve(&self, a: &DMatrix<f64>, b: &DMatrix<f64>) -> Result<DMatrix<f64>, AnalysisError> {
        with_stack(|| solve(a, b))
    }

    fn solve_spd(&self, a: &DMatrix<f64>, b: &DMatrix<f64>) -> Result<DMatrix<f64>, AnalysisError> {
        with_stack(|| solve_spd(a, b))
    }

    fn eigen(&self, a: &DMatrix<f64>) -> Result<Eigen, AnalysisError> {
        let (values, vectors) = with_stack(|| geev(a, true))?;
        Ok(Eigen { values, vectors: vectors.unwrap_or_else(|| DMatrix::zeros(0, 0)) })
    }

    fn eigenvalues(&self, a: &DMatrix<f64>) -> Result<Vec<C64>, AnalysisError> {
        Ok(with_stack(|| geev(a, false))?.0)
    }

    fn eigen_symmetric(&self, a: &DMatrix<f64>) -> Result<(Vec<f64>, DMatrix<f64>), AnalysisError> {
        with_stack(|| eigen_symmetric(a))
    }

    fn schur(&self, a: &DMatrix<f64>) -> Result<(DMatrix<f64>, DMatrix<f64>), AnalysisError> {
        with_stack(|| Lapack::schur_form(a))
    }

    /// Two BLAS `dgemm`s (OpenBLAS's threads), $P = a q$ and $P a^T$, the result's lower
    /// triangle mirrored.
    fn congruence(&self, a: &DMatrix<f64>, q: &DMatrix<f64>) -> Result<DMatrix<f64>, AnalysisError> {
        imita_core::linalg::congruence_shapes(a, q)?;
        let (p, m) = (a.nrows(), a.ncols());
        let mut aq = DMatrix::zeros(p, m);
        let mut out = DMatrix::zeros(p, p);
        if p == 0 || m == 0 {
            return Ok(out);
        }
        let (pi, mi) = (dim(p)?, dim(m)?);
        let (no, tr) = (ch(b'N'), ch(b'T'));
        with_stack(|| {
            // SAFETY: column-major operands of the stated shapes, leading dimensions their row counts
            unsafe {
                dgemm_(&no, &no, &pi, &mi, &mi, &1.0, a.as_ptr(), &pi, q.as_ptr(), &mi, &0.0, aq.as_mut_ptr(), &pi);
                dgemm_(&no, &tr, &pi, &pi, &mi, &1.0, aq.as_ptr(), &pi, a.as_ptr(), &pi, &0.0, out.as_mut_ptr(), &pi);
            }
        });
        imita_core::linalg::mirror_lower(&mut out);
        Ok(out)
    }
}

/// `(n, nrhs, A, B)` as [`operands`] gives them.
type Operands = (c_int, c_int, DMatrix<f64>, DMatrix<f64>);

/// What `A X = B` hands LAPACK: the order and the count of right-hand sides as `c_int`,
/// and copies of `a` and `b` to be overwritten; `None` where there is nothing to solve
/// (no rows or no right-hand sides), an error for an entry that is not finite.
fn operands(a: &DMatrix<f64>, b: &DMatrix<f64>) -> Result<Option<Operands>, AnalysisError> {
    super::check_finite(a)?;
    if a.nrows() == 0 || b.ncols() == 0 {
        return Ok(None);
    }
    Ok(Some((dim(a.nrows())?, dim(b.ncols())?, a.clone(), b.clone())))
}

fn solve(a: &DMatrix<f64>, b: &DMatrix<f64>) -> Result<DMatrix<f64>, AnalysisError> {
    let Some((ni, nrhs, mut m, mut x)) = operands(a, b)? else {
        return Ok(DMatrix::zeros(a.nrows(), b.ncols()));
    };
    let n = a.nrows();
    let mut ipiv = vec![0 as c_int; n];
    let mut info = 0;
    // SAFETY: a is n x n, b is n x nrhs, ipiv has n entries
    unsafe { dgesv_(&ni, &nrhs, m.as_mut_ptr(), &ni, ipiv.as_mut_ptr(), x.as_mut_ptr(), &ni, &mut info) };
    match info {
        0 if x.iter().all(|v| v.is_finite()) => Ok(x),
        0 => Err(super::singular("LU gave a non-finite solution")),
        i if i > 0 => Err(super::singular("LU found a zero pivot")),
        i => Err(failed("dgesv", i)),
    }
}

fn solve_spd(a: &DMatrix<f64>, b: &DMatrix<f64>) -> Result<DMatrix<f64>, AnalysisError> {
    let Some((ni, nrhs, mut m, mut x)) = operands(a, b)? else {
        return Ok(DMatrix::zeros(a.nrows(), b.ncols()));
    };
    let mut info = 0;
    let uplo = ch(b'L');
    // SAFETY: a is n x n (its lower triangle read), b is n x nrhs
    unsafe { dposv_(&uplo, &ni, &nrhs, m.as_mut_ptr(), &ni, x.as_mut_ptr(), &ni, &mut info) };
    match info {
        0 => Ok(x),
        i if i > 0 => Err(super::singular("the matrix is not positive definite (Cholesky)")),
        i => Err(failed("dposv", i)),
    }
}

fn eigen_symmetric(a: &DMatrix<f64>) -> Result<(Vec<f64>, DMatrix<f64>), AnalysisError> {
    super::check_finite(a)?;
    let n = a.nrows();
    if n == 0 {
        return Ok((vec![], DMatrix::zeros(0, 0)));
    }
    let ni = dim(n)?;
    let mut v = a.clone();
    let mut w = vec![0.0; n];
    let (jobz, uplo) = (ch(b'V'), ch(b'L'));
    with_workspace("dsyevd", (1 + 6 * n + 2 * n * n, 3 + 5 * n), |work, lwork, iwork, liwork| {
        let mut info = 0;
        // SAFETY: workspaces of the sizes asked for (or the size query)
        unsafe {
            dsyevd_(&jobz, &uplo, &ni, v.as_mut_ptr(), &ni, w.as_mut_ptr(), work, &lwork, iwork, &liwork, &mut info)
        };
        info
    })?;
    Ok((w, v))
}
