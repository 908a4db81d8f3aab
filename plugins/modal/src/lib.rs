//! # imita-modal
//!
//! Eigen solvers of the linear part, registered as methods of kind `eigen`.
//! Both return the roots $\lambda = -\mu \pm i\nu$ of
//! $\det(\lambda^2 A + \lambda B + C) = 0$ and must agree wherever both apply.
//!
//! - `state-space`: any damping. Forms the state matrix
//!   $W = \begin{bmatrix} -A^{-1}B & -A^{-1}C \\ I & 0 \end{bmatrix}$ of order $2n$,
//!   balances it (faer's eigensolver does not), takes its eigendecomposition
//!   from the chosen backend, and refines every eigenvalue with the two-sided
//!   Rayleigh functional of the quadratic problem: the root nearest $\lambda$ of
//!   $(x^T A x)\lambda^2 + (x^T B x)\lambda + x^T C x = 0$, with the forms summed
//!   link by link so that a contact stiffness of 1e9 beside 1 costs no digits.
//! - `classical`: classically damped systems ($B A^{-1} C = C A^{-1} B$, the
//!   Caughey-O'Kelly condition; undamped ones included). Solves the symmetric
//!   problem $C\varphi = \omega^2 A \varphi$ of order $n$, then each mode's
//!   $\lambda^2 + b_j \lambda + \omega_j^2 = 0$ with $b_j = \varphi_j^T B \varphi_j$.
//!
//! Both are used through the registry, which picks one by predicted cost:
//! `imita_registry::Registry::builtin()?.choose_eigen(None, &problem)` (or by name,
//! `Some("classical")`), or `imita::Engine::eigen` from a model file.

use imita_core::assemble::LinearSystem;
use imita_core::eigen::{modes_from, nearest_root, quadratic_roots, zero_eigenvalues, EigenProblem, EigenSolution};
use imita_core::{AnalysisError, Context, Features, Solver, Unsupported, C64};
use imita_registry::{submit, Entry, Factory};
use nalgebra::{DMatrix, DVector};

pub mod pencil;

/// The general state-space eigen solver.
#[derive(Debug, Clone, Copy, Default)]
pub struct StateSpace;

/// The eigen solver for classically damped systems.
#[derive(Debug, Clone, Copy, Default)]
pub struct Classical;

/// Refine `lambda` with the Rayleigh functional of the quadratic problem for
/// the shape `x`; returns `lambda` unchanged when the refinement is not a small
/// correction (a poor shape, a zero eigenvalue).
pub fn refine(sys: &LinearSystem, lambda: C64, x: &DVector<C64>) -> C64 {
    if lambda.norm() == 0.0 {
        return lambda;
    }
    let (a, b, c) = (sys.mass_form(x), sys.damping_form(x), sys.stiffness_form(x));
    if a.norm() == 0.0 || !(a.re.is_finite() && b.re.is_finite() && c.re.is_finite()) {
        return lambda;
    }
    let best = nearest_root(a, b, c, lambda);
    let best = if lambda.im == 0.0 {
        if best.im.abs() > 1e-9 * best.norm() {
            return lambda;
        }
        C64::new(best.re, 0.0)
    } else {
        best
    };
    if best.re.is_finite() && best.im.is_finite() && (best - lambda).norm() <= 1e-6 * lambda.norm() {
        best
    } else {
        lambda
    }
}

impl Solver<EigenProblem> for StateSpace {
    fn name(&self) -> &'static str {
        "state-space"
    }

    fn supports(&self, _problem: &EigenProblem) -> Result<(), Unsupported> {
        Ok(())
    }

    fn accuracy(&self) -> imita_core::Accuracy {
        imita_core::Accuracy::Exact
    }

    fn solve(&self, problem: &EigenProblem, ctx: &Context<'_>) -> Result<EigenSolution, AnalysisError> {
        let sys = &problem.system;
        let n = sys.n();
        let zeros = zero_eigenvalues(sys);
        let (w, d) = sys.balanced_state_matrix(ctx.linalg)?;
        let norm = w.norm();
        // a sparse pencil gives its shapes by inverse iteration on top of the eigenvalues
        // alone (rigid-body modes are a multiple eigenvalue: the dense path takes them);
        // it is built only where shapes or refinement want it
        let pencil_of = || if zeros == 0 { pencil::SparsePencil::of(sys) } else { None };
        let mut pencil = if problem.shapes { pencil_of() } else { None };
        if !problem.shapes || pencil.is_some() {
            let values = ctx.linalg.eigenvalues(&w)?;
            let refining = refinement_pays(&values, norm, zeros);
            if !problem.shapes && !refining {
                let modes = values.into_iter().filter(|l| l.im >= 0.0).map(|l| (l, None)).collect();
                return Ok(EigenSolution { method: self.name().into(), modes: modes_from(modes, zeros) });
            }
            if !problem.shapes {
                pencil = pencil_of();
            }
            if let Some(pencil) = &pencil {
                // the shapes wanted: all of them, or those of the eigenvalues to refine
                let upper: Vec<usize> = (0..values.len()).filter(|&j| values[j].im >= 0.0).collect();
                let wanted: Vec<usize> =
                    upper.iter().copied().filter(|&j| problem.shapes || pays(values[j], norm)).collect();
                let lambdas: Vec<C64> = wanted.iter().map(|&j| values[j]).collect();
                if let Some(shapes) = pencil.shapes(&lambdas) {
                    let mut shapes = wanted.iter().copied().zip(shapes).peekable();
                    let mut modes = Vec::with_capacity(upper.len());
                    for j in upper {
                        let shape = shapes.next_if(|(k, _)| *k == j).map(|(_, x)| x);
                        let lambda = match &shape {
                            Some(x) if pays(values[j], norm) => refine_isolated(sys, &values, j, x),
                            _ => values[j],
                        };
                        modes.push((lambda, shape.filter(|_| problem.shapes)));
                    }
                    return Ok(EigenSolution { method: self.name().into(), modes: modes_from(modes, zeros) });
                }
            }
        }
        let e = ctx.linalg.eigen(&w)?;
        let upper: Vec<usize> = (0..e.values.len()).filter(|&j| e.values[j].im >= 0.0).collect();
        let mut shapes: Vec<DVector<C64>> =
            upper.iter().map(|&j| DVector::from_fn(n, |i, _| e.vectors[(n + i, j)] * d[n + i])).collect();
        if problem.shapes {
            let lambdas: Vec<C64> = upper.iter().map(|&j| e.values[j]).collect();
            pencil::SparsePencil::settle_multiple(sys, pencil.as_ref(), &lambdas, &mut shapes);
        }
        let mut modes = Vec::with_capacity(upper.len());
        for (&j, x) in upper.iter().zip(shapes) {
            let lambda = e.values[j];
            let lambda = if pays(lambda, norm) { refine_isolated(sys, &e.values, j, &x) } else { lambda };
            modes.push((lambda, problem.shapes.then_some(x)));
        }
        Ok(EigenSolution { method: self.name().into(), modes: modes_from(modes, zeros) })
    }
}

/// Whether an eigenvalue `lambda` of a balanced state matrix of Frobenius norm `norm`
/// may carry an error above [`UNREFINED_ERROR`] relative (see [`refinement_pays`]).
fn pays(lambda: C64, norm: f64) -> bool {
    f64::EPSILON * norm > UNREFINED_ERROR * lambda.norm()
}

/// [`refine`] for eigenvalue `j` of `values`, accepted only where the correction is
/// small against the distance to the nearest other eigenvalue: in a cluster the computed
/// vector mixes the cluster's vectors, and their Rayleigh functional lands between them.
fn refine_isolated(sys: &LinearSystem, values: &[C64], j: usize, x: &DVector<C64>) -> C64 {
    let lambda = values[j];
    let refined = refine(sys, lambda, x);
    let gap = values
        .iter()
        .enumerate()
        .filter(|&(k, _)| k != j)
        .map(|(_, l)| (l - lambda).norm())
        .fold(f64::INFINITY, f64::min);
    if (refined - lambda).norm() <= 1e-3 * gap {
        refined
    } else {
        lambda
    }
}

/// The relative error below which an eigenvalue of the QR algorithm is kept as it is.
pub const UNREFINED_ERROR: f64 = 1e-11;

/// Whether the Rayleigh refinement would change digits of eigenvalues `values` of a
/// balanced state matrix of Frobenius norm `norm`: the QR algorithm's error in
/// $\lambda$ is about $\varepsilon \|W\|_F$ (times the eigenvalue's condition, moderate
/// for symmetric $A$, $B$, $C$), so it pays where $\varepsilon \|W\|_F > $
/// [`UNREFINED_ERROR`] $|\lambda|$ for an eigenvalue that is not one of the `zeros`
/// rigid-body ones (a contact stiffness of 1e9 beside a mode at 1 rad/s).
pub fn refinement_pays(values: &[C64], norm: f64, zeros: usize) -> bool {
    let mut moduli: Vec<f64> = values.iter().map(|l| l.norm()).collect();
    moduli.sort_by(f64::total_cmp);
    moduli.get(zeros).is_some_and(|&smallest| pays(C64::new(smallest, 0.0), norm))
}

/// $\max_v \|B A^{-1} C v - C A^{-1} B v\| / (\|B\|_F \|A^{-1} C v\| + \|C\|_F \|A^{-1} B v\|)$
/// over four probe vectors $v$ ([`imita_core::linalg::probes`]): zero for classical damping, of order one
/// otherwise (the commutator of two symmetric matrices that do not commute vanishes on
/// no open set of vectors, so a random probe sees it with probability one). $O(n^2)$ per
/// probe after the Cholesky factor, where the full commutator costs four $O(n^3)$ products.
fn commutator_defect(sys: &LinearSystem) -> Option<f64> {
    let n = sys.n();
    let chol = imita_core::envelope::EnvelopeCholesky::new(&sys.mass)?;
    let (nb, nc) = (sys.damping.norm(), sys.stiffness.norm());
    if nb == 0.0 || nc == 0.0 {
        return Some(0.0);
    }
    let mut worst: f64 = 0.0;
    for v in imita_core::linalg::probes(n, 4).column_iter() {
        let aic = chol.solve_vector(&(&sys.stiffness * &v));
        let aib = chol.solve_vector(&(&sys.damping * &v));
        let scale = nb * aic.norm() + nc * aib.norm();
        if scale > 0.0 {
            worst = worst.max((&sys.damping * aic - &sys.stiffness * aib).norm() / scale);
        }
    }
    Some(worst)
}

impl Solver<EigenProblem> for Classical {
    fn name(&self) -> &'static str {
        "classical"
    }

    fn supports(&self, problem: &EigenProblem) -> Result<(), Unsupported> {
        match commutator_defect(&problem.system) {
            Some(d) if d <= 1e-10 => Ok(()),
            Some(d) => Err(Unsupported(format!(
                "damping is not classical (|(B A^-1 C - C A^-1 B) v| / (|B||A^-1 C v| + |C||A^-1 B v|) = {d:.1e} > 1e-10 for a probe v)"
            ))),
            None => Err(Unsupported("the mass matrix is not positive definite".into())),
        }
    }

    fn accuracy(&self) -> imita_core::Accuracy {
        imita_core::Accuracy::Exact
    }

    fn solve(&self, problem: &EigenProblem, ctx: &Context<'_>) -> Result<EigenSolution, AnalysisError> {
        let sys = &problem.system;
        let n = sys.n();
        let chol = nalgebra::Cholesky::new(sys.mass.clone())
            .ok_or_else(|| AnalysisError::Singular { what: "the mass matrix is not positive definite".into() })?;
        let l = chol.l();
        let linv = l
            .clone()
            .solve_lower_triangular(&DMatrix::identity(n, n))
            .ok_or_else(|| AnalysisError::Singular { what: "Cholesky factor of the mass matrix".into() })?;
        let kt = &linv * &sys.stiffness * linv.transpose();
        let (_, phit) = ctx.linalg.eigen_symmetric(&kt)?;
        let phi = linv.transpose() * phit;
        let mut modes = Vec::new();
        for j in 0..n {
            let x = phi.column(j).map(|v| C64::new(v, 0.0));
            let m = sys.mass_form(&x).re;
            let w2 = (sys.stiffness_form(&x).re / m).max(0.0);
            let b = sys.damping_form(&x).re / m;
            let disc = b * b - 4.0 * w2;
            let shape = problem.shapes.then_some(x);
            if disc < 0.0 {
                modes.push((C64::new(-0.5 * b, 0.5 * (-disc).sqrt()), shape));
            } else {
                let roots = quadratic_roots(C64::new(1.0, 0.0), C64::new(b, 0.0), C64::new(w2, 0.0));
                for r in roots {
                    modes.push((C64::new(r.re, 0.0), shape.clone()));
                }
            }
        }
        Ok(EigenSolution { method: self.name().into(), modes: modes_from(modes, zero_eigenvalues(sys)) })
    }
}

/// Prior: seconds for `state-space` at `n` degrees of freedom (order-2n eigenproblem).
pub fn state_space_cost(f: &Features) -> f64 {
    let m = 2.0 * f.n as f64;
    5e-6 + 3e-9 * m * m * m
}

/// Prior: seconds for `classical` (order-n symmetric problem plus the commutator check).
pub fn classical_cost(f: &Features) -> f64 {
    let n = f.n as f64;
    5e-6 + 4e-9 * n * n * n
}

fn make_state_space() -> Box<dyn Solver<EigenProblem>> {
    Box::new(StateSpace)
}

fn make_classical() -> Box<dyn Solver<EigenProblem>> {
    Box::new(Classical)
}

submit! { Entry { name: "state-space", version: env!("CARGO_PKG_VERSION"), origin: env!("CARGO_PKG_NAME"),
description: "balanced eigendecomposition of W (order 2n) with Rayleigh-functional refinement",
handles: "any damping, free rigid-body modes", prior_cost: state_space_cost, factory: Factory::Eigen(make_state_space) } }
submit! { Entry { name: "classical", version: env!("CARGO_PKG_VERSION"), origin: env!("CARGO_PKG_NAME"),
description: "symmetric eigenproblem C phi = w^2 A phi (order n) and modal damping",
handles: "undamped or classically damped systems only", prior_cost: classical_cost, factory: Factory::Eigen(make_classical) } }

/// Referenced by the binary so the linker keeps this crate's registrations.
pub fn linked() {}
