//! `spectral`: the dispersion as the integral of the response spectral density,
//! $$ D_{qq} = 2\int_0^\infty \sum_s S_s(\omega)\,\mathrm{Re}(u_s u_s^*)\,d\omega,\quad
//! u_s = H(i\omega) \sum_{k \in s} s_k (p_k + i\omega r_k) e^{-i\omega d_k}, $$
//! by globally adaptive Gauss-Kronrod (7-15) quadrature whose initial partition
//! holds every resonance $\nu_j$ (with $\nu_j \pm 3\mu_j$) and every corner of the
//! excitation densities, the tail mapped by $\omega = \omega_c / t$. Any density
//! and any delay. The frequency response comes from the eigenvectors of W
//! ($O(n^2)$ per frequency) where they are well conditioned, else from the
//! Hessenberg form $W = Q H Q^T$ computed once (Laub's method): per frequency
//! one $O(n^2)$ solve of $(i\omega I - H) y = Q^T b$ by Gaussian elimination
//! with adjacent-row pivoting, so nearly repeated eigenvalues (whose
//! eigenvector basis is ill-conditioned) cost no more than distinct ones.

use std::collections::BinaryHeap;

use imita_core::random::{RandomProblem, RandomSolution};
use imita_core::{AnalysisError, Context, Solver, Unsupported, C64};
use nalgebra::{DMatrix, DVector};

/// The spectral-density method.
#[derive(Debug, Clone, Copy, Default)]
pub struct Spectral;

const XGK: [f64; 8] = [
    0.991455371120812639206854697526329,
    0.949107912342758524526189684047851,
    0.864864423359769072789712788640926,
    0.741531185599394439863864773280788,
    0.586087235467691130294144845693013,
    0.405845151377397166906606412076961,
    0.207784955007898467600689403773245,
    0.0,
];
const WGK: [f64; 8] = [
    0.022935322010529224963732008058970,
    0.063092092629978553290700663189204,
    0.104790010322250183839876322541518,
    0.140653259715525918745189590510238,
    0.169004726639267902826583426598550,
    0.190350578064785409913256402421014,
    0.204432940075298892414161999234649,
    0.209482141084727828012999174891714,
];
const WG: [f64; 4] = [
    0.129484966168869693270611432679082,
    0.279705391489276667901467771423780,
    0.381830050505118944950369775488975,
    0.417959183673469387755102040816327,
];

/// The integrand (coordinates and velocities) at one frequency.
/// Coordinates, velocities and `Re(e^{i w tau} S_qq)` at each lag.
type Stack = (DMatrix<f64>, DMatrix<f64>, Vec<DMatrix<f64>>);

/// The modal form of the frequency response, `H(i w) b = [Phi (i w - L)^-1 Phi^-1 (A^-1 b, 0)]_q`:
/// `O(n^2)` per frequency instead of an `O(n^3)` solve.
struct Modal {
    lam: Vec<C64>,
    /// The q-rows of the eigenvector matrix (n x 2n).
    xq: DMatrix<C64>,
    /// `Phi^-1 (A^-1 p_k, 0)` and `Phi^-1 (A^-1 r_k, 0)` of every input.
    cp: Vec<DVector<C64>>,
    cr: Vec<DVector<C64>>,
}

impl Modal {
    /// The modal form, when the eigenvectors of W are well conditioned.
    fn new(p: &RandomProblem, e: &imita_core::Eigen, ctx: &Context<'_>) -> Result<Option<Modal>, AnalysisError> {
        let sys = &p.system;
        let n = sys.n();
        let Some(inv) = e.vectors.clone().try_inverse() else { return Ok(None) };
        let cond = e.vectors.iter().map(|z| z.norm()).fold(0.0, f64::max)
            * inv.iter().map(|z| z.norm()).fold(0.0, f64::max)
            * (2 * n) as f64;
        if !(cond.is_finite() && cond < 1e6) {
            return Ok(None);
        }
        let lift = |v: &DVector<f64>| -> Result<DVector<C64>, AnalysisError> {
            let a = sys.mass_solve(&DMatrix::from_column_slice(n, 1, v.as_slice()), ctx.linalg)?;
            let mut z = DVector::<C64>::zeros(2 * n);
            for i in 0..n {
                z[i] = C64::new(a[(i, 0)], 0.0);
            }
            Ok(&inv * z)
        };
        let mut cp = Vec::new();
        let mut cr = Vec::new();
        for inp in &p.inputs {
            cp.push(lift(&inp.pattern)?);
            cr.push(lift(&inp.rate_pattern)?);
        }
        let xq = e.vectors.rows(n, n).into_owned();
        Ok(Some(Modal { lam: e.values.clone(), xq, cp, cr }))
    }
}

/// The Hessenberg form of the state matrix, for a frequency response in `O(m^2)` (m = 2n).
struct Hess {
    h: DMatrix<f64>,
    /// The q-rows of Q.
    qq: DMatrix<f64>,
    /// `Q^T (A^-1 p_k, 0)` and `Q^T (A^-1 r_k, 0)` of every input.
    cp: Vec<DVector<f64>>,
    cr: Vec<DVector<f64>>,
}

impl Hess {
    fn new(p: &RandomProblem, ctx: &Context<'_>) -> Result<Hess, AnalysisError> {
        let sys = &p.system;
        let n = sys.n();
        let aib = sys.mass_solve(&sys.damping, ctx.linalg)?;
        let aic = sys.mass_solve(&sys.stiffness, ctx.linalg)?;
        // on z = (q', q): forces enter the first n rows, q is the last n
        let w = imita_core::assemble::LinearSystem::state_matrix(&aib, &aic);
        let (q, h) = nalgebra::linalg::Hessenberg::new(w).unpack();
        let lift = |v: &DVector<f64>| -> Result<DVector<f64>, AnalysisError> {
            let a = sys.mass_solve(&DMatrix::from_column_slice(n, 1, v.as_slice()), ctx.linalg)?;
            let mut z = DVector::<f64>::zeros(2 * n);
            for i in 0..n {
                z[i] = a[(i, 0)];
            }
            Ok(q.transpose() * z)
        };
        let mut cp = Vec::new();
        let mut cr = Vec::new();
        for inp in &p.inputs {
            cp.push(lift(&inp.pattern)?);
            cr.push(lift(&inp.rate_pattern)?);
        }
        Ok(Hess { qq: q.rows(n, n).into_owned(), h, cp, cr })
    }

    /// Solve `(i w I - H) y_r = rhs_r` for every right-hand side, then return `Q_q y_r`.
    fn solve(&self, w: f64, mut rhs: Vec<DVector<C64>>) -> Result<Vec<DVector<C64>>, AnalysisError> {
        let m = self.h.nrows();
        let s = C64::new(0.0, w);
        // row-major copy of s I - H (upper Hessenberg)
        let mut g = vec![C64::new(0.0, 0.0); m * m];
        for i in 0..m {
            for j in i.saturating_sub(1)..m {
                g[i * m + j] = -C64::new(self.h[(i, j)], 0.0);
            }
            g[i * m + i] += s;
        }
        for k in 0..m.saturating_sub(1) {
            if g[(k + 1) * m + k].norm() > g[k * m + k].norm() {
                for j in k..m {
                    g.swap(k * m + j, (k + 1) * m + j);
                }
                for r in rhs.iter_mut() {
                    r.swap_rows(k, k + 1);
                }
            }
            let piv = g[k * m + k];
            if piv.norm() == 0.0 {
                return Err(AnalysisError::Singular { what: format!("i omega I - W at omega = {w}") });
            }
            let l = g[(k + 1) * m + k] / piv;
            if l.norm() != 0.0 {
                let (top, bottom) = g.split_at_mut((k + 1) * m);
                let (row_k, row_k1) = (&top[k * m..k * m + m], &mut bottom[..m]);
                for j in k + 1..m {
                    row_k1[j] -= l * row_k[j];
                }
                for r in rhs.iter_mut() {
                    let rk = r[k];
                    r[k + 1] -= l * rk;
                }
            }
        }
        for r in rhs.iter_mut() {
            for i in (0..m).rev() {
                let mut acc = r[i];
                for j in i + 1..m {
                    acc -= g[i * m + j] * r[j];
                }
                let d = g[i * m + i];
                if d.norm() == 0.0 {
                    return Err(AnalysisError::Singular { what: format!("i omega I - W at omega = {w}") });
                }
                r[i] = acc / d;
            }
        }
        let qq = self.qq.map(|x| C64::new(x, 0.0));
        Ok(rhs.into_iter().map(|y| &qq * y).collect())
    }
}

/// How the frequency response is computed.
enum Response {
    Modal(Modal),
    Hess(Hess),
}

fn integrand(p: &RandomProblem, resp: &Response, w: f64) -> Result<Stack, AnalysisError> {
    let sys = &p.system;
    let n = sys.n();
    let active: Vec<(usize, f64)> = (0..p.sources)
        .map(|s| (s, p.source_law(s).spectral_density(w).unwrap_or(0.0)))
        .filter(|(_, d)| *d != 0.0)
        .collect();
    let us: Vec<DVector<C64>> = match resp {
        Response::Modal(m) => active
            .iter()
            .map(|&(s, _)| {
                let mut c = DVector::<C64>::zeros(2 * n);
                for (k, inp) in p.inputs.iter().enumerate().filter(|(_, i)| i.source == s) {
                    let phase = C64::new(0.0, -w * inp.delay).exp() * inp.scale;
                    c += (&m.cp[k] + &m.cr[k] * C64::new(0.0, w)) * phase;
                }
                for j in 0..2 * n {
                    c[j] /= C64::new(0.0, w) - m.lam[j];
                }
                &m.xq * c
            })
            .collect(),
        Response::Hess(h) => {
            let rhs = active
                .iter()
                .map(|&(s, _)| {
                    let mut c = DVector::<C64>::zeros(2 * n);
                    for (k, inp) in p.inputs.iter().enumerate().filter(|(_, i)| i.source == s) {
                        let phase = C64::new(0.0, -w * inp.delay).exp() * inp.scale;
                        for j in 0..2 * n {
                            c[j] += C64::new(h.cp[k][j], w * h.cr[k][j]) * phase;
                        }
                    }
                    c
                })
                .collect();
            h.solve(w, rhs)?
        }
    };
    let mut dq = DMatrix::zeros(n, n);
    let mut im = DMatrix::zeros(n, n);
    for (u, &(_, density)) in us.iter().zip(&active) {
        for j in 0..n {
            let uj = u[j].conj() * density;
            for i in 0..n {
                let z = u[i] * uj;
                dq[(i, j)] += z.re;
                im[(i, j)] += z.im;
            }
        }
    }
    let dv = &dq * (w * w);
    let ks = p.tau.iter().map(|&t| &dq * (w * t).cos() - &im * (w * t).sin()).collect();
    Ok((dq, dv, ks))
}

struct Piece {
    err: f64,
    a: f64,
    b: f64,
    kq: DMatrix<f64>,
    kv: DMatrix<f64>,
    kt: Vec<DMatrix<f64>>,
}

impl PartialEq for Piece {
    fn eq(&self, o: &Self) -> bool {
        self.err == o.err
    }
}
impl Eq for Piece {}
impl PartialOrd for Piece {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Piece {
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        self.err.total_cmp(&o.err)
    }
}

/// Gauss-Kronrod on [a, b] of `map(t)`, where the integrand at t is `f(omega(t)) * jac(t)`.
fn kronrod(p: &RandomProblem, resp: &Response, a: f64, b: f64, tail: Option<f64>) -> Result<Piece, AnalysisError> {
    let n = p.system.n();
    let (c, h) = (0.5 * (a + b), 0.5 * (b - a));
    let eval = |t: f64| -> Result<Stack, AnalysisError> {
        match tail {
            None => integrand(p, resp, t),
            Some(wc) => {
                // omega = wc / t, d omega = wc / t^2 dt
                if t <= 0.0 {
                    return Ok((DMatrix::zeros(n, n), DMatrix::zeros(n, n), vec![DMatrix::zeros(n, n); p.tau.len()]));
                }
                let (q, v, ks) = integrand(p, resp, wc / t)?;
                let jac = wc / (t * t);
                Ok((q * jac, v * jac, ks.into_iter().map(|k| k * jac).collect()))
            }
        }
    };
    let nt = p.tau.len();
    let mut kq = DMatrix::zeros(n, n);
    let mut kv = DMatrix::zeros(n, n);
    let mut kt = vec![DMatrix::zeros(n, n); nt];
    let mut gq = DMatrix::zeros(n, n);
    let mut gt = vec![DMatrix::zeros(n, n); nt];
    for i in 0..8 {
        let xs: Vec<f64> = if XGK[i] == 0.0 { vec![c] } else { vec![c - h * XGK[i], c + h * XGK[i]] };
        for x in xs {
            let (q, v, ks) = eval(x)?;
            kq += &q * WGK[i];
            kv += &v * WGK[i];
            for (k, m) in ks.iter().enumerate() {
                kt[k] += m * WGK[i];
                if i % 2 == 1 {
                    gt[k] += m * WG[i / 2];
                }
            }
            if i % 2 == 1 {
                gq += &q * WG[i / 2];
            }
        }
    }
    kq *= h;
    kv *= h;
    gq *= h;
    let mut err = (&kq - &gq).amax();
    for (k, g) in kt.iter_mut().zip(gt.iter_mut()) {
        *k *= h;
        *g *= h;
        err = err.max((&*k - &*g).amax());
    }
    Ok(Piece { err, a, b, kq, kv, kt })
}

impl Solver<RandomProblem> for Spectral {
    fn name(&self) -> &'static str {
        "spectral"
    }

    fn supports(&self, p: &RandomProblem) -> Result<(), Unsupported> {
        p.refuse_nonlinear()?;
        for i in &p.inputs {
            if i.law.spectral_density(1.0).is_none() {
                return Err(Unsupported(format!(
                    "excitation {}: law `{}` has no spectral density",
                    i.name,
                    i.law.kind()
                )));
            }
        }
        Ok(())
    }

    fn accuracy(&self) -> imita_core::Accuracy {
        imita_core::Accuracy::Adaptive
    }

    fn solve(&self, p: &RandomProblem, ctx: &Context<'_>) -> Result<RandomSolution, AnalysisError> {
        let sys = &p.system;
        // resonances of W, for the initial partition
        let eig = sys.state_eigen(ctx.linalg)?;
        let resp = match Modal::new(p, &eig, ctx)? {
            Some(m) => Response::Modal(m),
            None => Response::Hess(Hess::new(p, ctx)?),
        };
        let modal = &resp;
        let mut points = vec![0.0];
        let mut top: f64 = 0.0;
        for l in &eig.values {
            if l.im >= 0.0 {
                let (nu, mu) = (l.im, -l.re);
                top = top.max(l.norm());
                for x in [nu - 3.0 * mu, nu - mu, nu, nu + mu, nu + 3.0 * mu] {
                    if x > 0.0 {
                        points.push(x);
                    }
                }
            }
        }
        for s in 0..p.sources {
            if let Some((lo, hi)) = p.source_law(s).band() {
                for x in [lo, hi] {
                    if x > 0.0 {
                        points.push(x);
                        top = top.max(x);
                    }
                }
            }
        }
        let wc = 4.0 * top.max(1e-6);
        points.push(wc);
        points.sort_by(f64::total_cmp);
        points.dedup_by(|a, b| (*a - *b).abs() <= 1e-12 * b.abs().max(1e-300));
        let mut heap = BinaryHeap::new();
        for pair in points.windows(2) {
            heap.push(kronrod(p, modal, pair[0], pair[1], None)?);
        }
        // the tail [wc, inf) as t in (0, 1]
        let tail_piece = |a: f64, b: f64| kronrod(p, modal, a, b, Some(wc));
        let mut tails = BinaryHeap::new();
        tails.push(tail_piece(0.0, 1.0)?);
        let tol = p.tolerance.max(1e-14);
        // running sums: the total so far and its error estimate
        let nn = sys.n();
        let mut total = heap.iter().chain(tails.iter()).fold(DMatrix::zeros(nn, nn), |acc, x: &Piece| acc + &x.kq);
        let mut err: f64 = heap.iter().chain(tails.iter()).map(|x| x.err).sum();
        for iteration in 0..20_000 {
            if iteration % 512 == 511 {
                err = heap.iter().chain(tails.iter()).map(|x| x.err).sum();
            }
            if err <= tol * total.amax() {
                let mut dq =
                    heap.iter().chain(tails.iter()).fold(DMatrix::zeros(sys.n(), sys.n()), |acc, x| acc + &x.kq);
                let mut dv =
                    heap.iter().chain(tails.iter()).fold(DMatrix::zeros(sys.n(), sys.n()), |acc, x| acc + &x.kv);
                dq *= 2.0;
                dv *= 2.0;
                let correlation = (0..p.tau.len())
                    .map(|k| {
                        heap.iter().chain(tails.iter()).fold(DMatrix::zeros(sys.n(), sys.n()), |acc, x| acc + &x.kt[k])
                            * 2.0
                    })
                    .collect();
                return Ok(RandomSolution {
                    method: self.name().into(),
                    residual: None,
                    dispersion: (&dq + dq.transpose()) * 0.5,
                    velocity_dispersion: Some((&dv + dv.transpose()) * 0.5),
                    iterations: 1,
                    mean: None,
                    mean_confidence: None,
                    confidence: None,
                    correlation,
                });
            }
            let worst_main = heap.peek().map(|x| x.err).unwrap_or(0.0);
            let worst_tail = tails.peek().map(|x| x.err).unwrap_or(0.0);
            let (x, halves) = if worst_main >= worst_tail {
                let x = heap.pop().expect("non-empty");
                let m = 0.5 * (x.a + x.b);
                let h = [kronrod(p, modal, x.a, m, None)?, kronrod(p, modal, m, x.b, None)?];
                (x, (h, true))
            } else {
                let x = tails.pop().expect("non-empty");
                let m = 0.5 * (x.a + x.b);
                let h = [tail_piece(x.a, m)?, tail_piece(m, x.b)?];
                (x, (h, false))
            };
            total -= &x.kq;
            err -= x.err;
            let (h, main) = halves;
            for piece in h {
                total += &piece.kq;
                err += piece.err;
                if main {
                    heap.push(piece);
                } else {
                    tails.push(piece);
                }
            }
        }
        Err(AnalysisError::NoConvergence {
            what: format!("spectral quadrature did not reach relative error {tol:e} in 20000 subdivisions"),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn hessenberg_frequency_response_equals_a_dense_complex_solve() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        for m in [1usize, 2, 7, 30] {
            let w = DMatrix::from_fn(m, m, |_, _| rng.random_range(-2.0..2.0));
            let (q, h) = nalgebra::linalg::Hessenberg::new(w.clone()).unpack();
            let n = m.div_ceil(2);
            let hess = Hess { qq: q.rows(0, n).into_owned(), h, cp: vec![], cr: vec![] };
            let b = DVector::from_fn(m, |_, _| C64::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)));
            for omega in [0.0, 0.7, 3.0, 40.0] {
                let qc = q.map(|x| C64::new(x, 0.0));
                let got = hess.solve(omega, vec![qc.adjoint() * &b]).unwrap().remove(0);
                let g = DMatrix::<C64>::identity(m, m) * C64::new(0.0, omega) - w.map(|x| C64::new(x, 0.0));
                let want = g.lu().solve(&b).unwrap().rows(0, n).into_owned();
                let amax = |v: &DVector<C64>| v.iter().map(|z| z.norm()).fold(0.0, f64::max);
                let err = amax(&(&got - &want)) / amax(&want);
                assert!(err < 1e-10, "m = {m}, omega = {omega}: {err:e}");
            }
        }
    }
}
