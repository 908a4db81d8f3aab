//! `correlation`: the original system's time-domain method (seed 001, eqs.
//! 25-48; seed 000, eqs. 1-20).
//!
//! For a source of pattern $g$ (the summed force patterns of the excitations
//! that share it) and correlation $K(\tau)$, the first correlation equation
//! $A\ddot\kappa + B\dot\kappa + C\kappa = g K(\tau)$, $K_{qf}(\tau) = \kappa(\tau) g^T$,
//! is solved on $\tau \le 0$ by its particular solution alone (homogeneous terms
//! $e^{\lambda\tau}$ would blow up at $-\infty$) and on $\tau \ge 0$ by a
//! particular solution plus the complementary part $\sum_j x_j a_j e^{\lambda_j\tau}$
//! from the eigenvectors of $W$, the coefficients $a$ fixed by stitching $\kappa$
//! and $\dot\kappa$ at $\tau = 0$. For $\tau \ge 0$ the second correlation equation
//! $A X'' - B X' + C X = K_{qf}(\tau)^T$, $X = K_{qq}(\tau)^T$, has homogeneous
//! solutions $e^{-\lambda\tau}$ that grow, so $K_{qq}$ *is* its particular
//! solution, and $D_{qq} = K_{qq}(0)$. Costs: one eigenproblem of order 2n, the
//! $V_P$, $V_M$ solves of order 2n, and one complex solve of order n per eigenvalue.
//!
//! The printed formulas have typos, corrected here by substituting the trial
//! solutions: $V_{12} = \beta(B - 2\alpha A)$ in $V_P$ (printed $\beta B - 2\alpha A$) and
//! $V_{12} = \beta(B + 2\alpha A)$ in $V_M$ (printed $\beta B + 2\alpha A$); the
//! right-hand side of (17) is $K_{qf}(\tau)^T$; eq. (11) has lost its derivative
//! ($\dot K_{zf} - W K_{zf} = 0$); and the dispersion is $K_{qq}(0)$, not
//! $K_{qq}^{-1}(0)$ as printed after (20). The $\beta = 0$ limit
//! $D e^{-\alpha|\tau|}(1 + \alpha|\tau|)$ and white noise (a jump of $\dot\kappa$
//! at $\tau = 0$) are solved in their own closed forms.

use imita_core::random::{RandomProblem, RandomSolution};
use imita_core::{AnalysisError, Context, Shaping, Solver, Unsupported, C64};
use nalgebra::{DMatrix, DVector};

/// The correlation method.
#[derive(Debug, Clone, Copy, Default)]
pub struct Correlation;

fn solve(a: &DMatrix<f64>, b: &DVector<f64>) -> Result<DVector<f64>, AnalysisError> {
    a.clone()
        .lu()
        .solve(b)
        .ok_or_else(|| AnalysisError::Singular { what: "correlation method: V_P / V_M system".into() })
}

/// `[[V11, s V12], [-s V12, V11]] [x1; x2] = [r1; r2]` of order 2n.
fn block_solve(
    v11: &DMatrix<f64>,
    v12: &DMatrix<f64>,
    s: f64,
    r1: &DVector<f64>,
    r2: &DVector<f64>,
) -> Result<(DVector<f64>, DVector<f64>), AnalysisError> {
    let n = v11.nrows();
    let mut m = DMatrix::zeros(2 * n, 2 * n);
    m.view_mut((0, 0), (n, n)).copy_from(v11);
    m.view_mut((n, n), (n, n)).copy_from(v11);
    m.view_mut((0, n), (n, n)).copy_from(&(v12 * s));
    m.view_mut((n, 0), (n, n)).copy_from(&(v12 * -s));
    let mut r = DVector::zeros(2 * n);
    r.rows_mut(0, n).copy_from(r1);
    r.rows_mut(n, n).copy_from(r2);
    let x = solve(&m, &r)?;
    Ok((x.rows(0, n).into_owned(), x.rows(n, n).into_owned()))
}

impl Solver<RandomProblem> for Correlation {
    fn name(&self) -> &'static str {
        "correlation"
    }

    fn supports(&self, p: &RandomProblem) -> Result<(), Unsupported> {
        p.refuse_nonlinear()?;
        for i in &p.inputs {
            if i.law.kind() != "correlation" && i.law.kind() != "white" {
                return Err(Unsupported(format!(
                    "excitation {}: a `{}` law is not of the correlation type (use spectral)",
                    i.name,
                    i.law.kind()
                )));
            }
            if i.rate_pattern.iter().any(|x| *x != 0.0) {
                return Err(Unsupported(format!(
                    "excitation {}: a kinematic input through a damper (use lyapunov or spectral)",
                    i.name
                )));
            }
        }
        p.refuse_delays()
    }

    fn accuracy(&self) -> imita_core::Accuracy {
        imita_core::Accuracy::Adaptive
    }

    fn solve(&self, p: &RandomProblem, ctx: &Context<'_>) -> Result<RandomSolution, AnalysisError> {
        self.supports(p).map_err(|r| AnalysisError::Unsupported { method: self.name().into(), reason: r.0 })?;
        let sys = &p.system;
        let (a, b, c) = (&sys.mass, &sys.damping, &sys.stiffness);
        let n = sys.n();
        // eigenvectors of W (state z = (qdot, q)), balanced
        let e = sys.state_eigen(ctx.linalg)?;
        let phi = e.vectors.clone();
        let phi_lu = phi.clone().lu();
        let lam = e.values.clone();
        // (lambda_j^2 A - lambda_j B + C)^-1 for every eigenvalue, as LU factors
        let flipped: Vec<_> = lam
            .iter()
            .map(|&l| {
                DMatrix::from_fn(n, n, |i, j| {
                    C64::new(a[(i, j)], 0.0) * l * l - C64::new(b[(i, j)], 0.0) * l + C64::new(c[(i, j)], 0.0)
                })
                .lu()
            })
            .collect();
        let mut dq = DMatrix::<f64>::zeros(n, n);
        let mut dv = DMatrix::<f64>::zeros(n, n);
        let mut correlation: Vec<DMatrix<f64>> = vec![DMatrix::zeros(n, n); p.tau.len()];
        for s in 0..p.sources {
            let mut g = DVector::zeros(n);
            for i in p.inputs.iter().filter(|i| i.source == s) {
                g += &i.pattern * i.scale;
            }
            // particular parts of the FCE (tau >= 0: u, tau <= 0: u') and the stitching data
            // X_P(tau) = e^{-al tau} (S1 cos be tau + S2 sin be tau), or e^{-al tau}(S1 + S2 tau) when be = 0
            let (xp0, xp2, rq, rqd, part): (
                DMatrix<f64>,
                DMatrix<f64>,
                DVector<f64>,
                DVector<f64>,
                Option<(DMatrix<f64>, DMatrix<f64>, f64, f64)>,
            ) = match p.source_law(s).shaping() {
                Some(Shaping::White { intensity }) => {
                    // kappa = 0 for tau < 0; at 0+ kappa = 0, kappa' = intensity A^-1 g
                    let jump =
                        ctx.linalg.solve_spd(a, &DMatrix::from_column_slice(n, 1, (&g * intensity).as_slice()))?;
                    (DMatrix::zeros(n, n), DMatrix::zeros(n, n), DVector::zeros(n), jump.column(0).into_owned(), None)
                }
                Some(Shaping::SecondOrder { a1, a0, intensity }) => {
                    let al = 0.5 * a1;
                    let be = (a0 - al * al).max(0.0).sqrt();
                    let d = intensity / (2.0 * a1 * a0);
                    if be > 0.0 {
                        let v11p = a * (al * al - be * be) - b * al + c;
                        let v12p = (b - a * (2.0 * al)) * be;
                        let v11m = a * (al * al - be * be) + b * al + c;
                        let v12m = (b + a * (2.0 * al)) * be;
                        let (m1, m2) = (&g * d, &g * (d * al / be));
                        let (u1, u2) = block_solve(&v11p, &v12p, 1.0, &m1, &m2)?;
                        let (u1m, u2m) = block_solve(&v11m, &v12m, 1.0, &m1, &(-&m2))?;
                        let rq = &u1m - &u1;
                        let rqd = (&u1m + &u1) * al + (&u2m - &u2) * be;
                        // SCE particular for g e^{-al t}(u1_c cos + u2_c sin): [[V11M, -V12M], [V12M, V11M]] [s1; s2] = [u g; ...]
                        let zero = DVector::zeros(n);
                        let (s1a, s2a) = block_solve(&v11m, &v12m, -1.0, &g, &zero)?;
                        let (s1b, s2b) = block_solve(&v11m, &v12m, -1.0, &zero, &g)?;
                        let big_s1 = &s1a * u1.transpose() + &s1b * u2.transpose();
                        let big_s2 = &s2a * u1.transpose() + &s2b * u2.transpose();
                        let x2 = &big_s1 * (al * al - be * be) - &big_s2 * (2.0 * al * be);
                        (big_s1.clone(), x2, rq, rqd, Some((big_s1, big_s2, al, be)))
                    } else {
                        // K = D e^{-al|t|} (1 + al|t|): particular solutions e^{-+al t}(u1 + u2 t)
                        let gp = a * (al * al) - b * al + c;
                        let gm = a * (al * al) + b * al + c;
                        let u2 = solve(&gp, &(&g * (d * al)))?;
                        let u1 = solve(&gp, &(&g * d - (b - a * (2.0 * al)) * &u2))?;
                        let u2m = solve(&gm, &(&g * (-d * al)))?;
                        let u1m = solve(&gm, &(&g * d - (b + a * (2.0 * al)) * &u2m))?;
                        let rq = &u1m - &u1;
                        let rqd = (&u1m * al + &u2m) - (&u1 * (-al) + &u2);
                        let h1 = solve(&gm, &g)?;
                        let h2 = solve(&gm, &((b + a * (2.0 * al)) * &h1))?;
                        // s2 = u2_c h1, s1 = u1_c h1 + u2_c h2; X'' (0) = al^2 s1 - 2 al s2
                        let big_s1 = &h1 * u1.transpose() + &h2 * u2.transpose();
                        let big_s2 = &h1 * u2.transpose();
                        let x2 = &big_s1 * (al * al) - &big_s2 * (2.0 * al);
                        (big_s1.clone(), x2, rq, rqd, Some((big_s1, big_s2, al, 0.0)))
                    }
                }
                None => unreachable!("checked"),
            };
            // complementary part on tau >= 0: z_c(0) = (rqd, rq) = Phi a
            let mut z0 = DVector::<C64>::zeros(2 * n);
            for i in 0..n {
                z0[i] = C64::new(rqd[i], 0.0);
                z0[n + i] = C64::new(rq[i], 0.0);
            }
            let coef = phi_lu
                .solve(&z0)
                .ok_or_else(|| AnalysisError::Singular { what: "eigenvector matrix of W (defective W)".into() })?;
            let gc = g.map(|x| C64::new(x, 0.0));
            let mut xc0 = DMatrix::<C64>::zeros(n, n);
            let mut xc2 = DMatrix::<C64>::zeros(n, n);
            let mut xct: Vec<DMatrix<C64>> = vec![DMatrix::zeros(n, n); p.tau.len()];
            for (j, &l) in lam.iter().enumerate() {
                let wj = flipped[j].solve(&gc).ok_or_else(|| AnalysisError::Singular {
                    what: format!("lambda^2 A - lambda B + C at lambda = {l}"),
                })?;
                // kappa_c(tau) = sum_j x_j a_j e^{lambda_j tau}, x_j the q-part of phi_j
                let xa = DVector::from_fn(n, |i, _| phi[(n + i, j)] * coef[j]);
                let term = &wj * xa.transpose();
                for (k, &t) in p.tau.iter().enumerate() {
                    xct[k] += &term * (l * t).exp();
                }
                xc2 += &term * (l * l);
                xc0 += term;
            }
            for (k, &t) in p.tau.iter().enumerate() {
                let mut x = xct[k].map(|z| z.re);
                if let Some((s1, s2, al, be)) = &part {
                    let decay = (-al * t).exp();
                    x += if *be > 0.0 {
                        (s1 * (be * t).cos() + s2 * (be * t).sin()) * decay
                    } else {
                        (s1 + s2 * t) * decay
                    };
                }
                correlation[k] += x.transpose();
            }
            let x0 = xp0 + xc0.map(|z| z.re);
            let x2 = xp2 + xc2.map(|z| z.re);
            dq += x0.transpose();
            dv -= x2.transpose();
        }
        Ok(RandomSolution {
            method: self.name().into(),
            residual: None,
            dispersion: (&dq + dq.transpose()) * 0.5,
            velocity_dispersion: Some((&dv + dv.transpose()) * 0.5),
            iterations: 1,
            mean: None,
            mean_confidence: None,
            confidence: None,
            correlation,
        })
    }
}
