//! The eigen analysis problem: eigenvalues $\lambda = -\mu \pm i\nu$ of the
//! state matrix $W$ of the linear part, i.e. the roots of
//! $\det(\lambda^2 A + \lambda B + C) = 0$.

use nalgebra::{DMatrix, DVector};

use crate::assemble::LinearSystem;
use crate::envelope::EnvelopeCholesky;
use crate::linalg::C64;
use crate::traits::{Features, MethodKind, Problem};

/// Eigen analysis of a model's linear part.
#[derive(Debug, Clone)]
pub struct EigenProblem {
    /// The assembled system.
    pub system: LinearSystem,
    /// Features of the model it came from.
    pub features: Features,
    /// Whether mode shapes are wanted.
    pub shapes: bool,
}

impl Problem for EigenProblem {
    type Solution = EigenSolution;
    const KIND: MethodKind = MethodKind::Eigen;
    fn features(&self) -> Features {
        self.features
    }
}

/// One mode: a complex pair (nu > 0) or a real eigenvalue (nu = 0).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Mode {
    /// Decay rate: the eigenvalue's real part is `-mu`.
    pub mu: f64,
    /// Damped angular frequency (rad/s): the imaginary part, >= 0.
    pub nu: f64,
    /// `nu / 2 pi` (Hz).
    pub frequency_hz: f64,
    /// Undamped natural frequency `|lambda| / 2 pi` (Hz).
    pub natural_frequency_hz: f64,
    /// `mu / |lambda|`; `None` for a zero eigenvalue (a free rigid-body mode).
    pub damping_ratio: Option<f64>,
    /// Mode shape over the coordinates (largest component 1), if asked for.
    #[serde(skip)]
    pub shape: Option<Vec<C64>>,
}

/// The modes, sorted by `nu` ascending, then `mu`.
#[derive(Debug, Clone)]
pub struct EigenSolution {
    /// The method that solved it.
    pub method: String,
    /// The modes.
    pub modes: Vec<Mode>,
}

impl Mode {
    /// The mode of eigenvalue `lambda` (taken with `Im >= 0`).
    pub fn from_eigenvalue(lambda: C64, shape: Option<&DVector<C64>>) -> Mode {
        let mu = -lambda.re;
        let nu = lambda.im.abs();
        let modulus = lambda.norm();
        let tau = 2.0 * std::f64::consts::PI;
        Mode {
            mu,
            nu,
            frequency_hz: nu / tau,
            natural_frequency_hz: modulus / tau,
            damping_ratio: if modulus > 0.0 { Some(mu / modulus) } else { None },
            shape: shape.map(normalize_shape),
        }
    }
}

/// Roots of `a x^2 + b x + c = 0`, computed without cancellation.
pub fn quadratic_roots(a: C64, b: C64, c: C64) -> [C64; 2] {
    let disc = (b * b - a * c * 4.0).sqrt();
    // choose the sign that avoids cancellation in b + sqrt(disc)
    let s = if (b.conj() * disc).re >= 0.0 { disc } else { -disc };
    let q = -(b + s) * 0.5;
    if q.norm() == 0.0 {
        return [C64::new(0.0, 0.0); 2];
    }
    [q / a, c / q]
}

/// The root nearest `lambda` of the Rayleigh functional $\lambda^2 a + \lambda b + c = 0$
/// of a quadratic eigenproblem, with $a = x^T A x$, $b = x^T B x$, $c = x^T C x$ for a
/// mode shape $x$ (the forms summed link by link: [`LinearSystem::stiffness_form`]).
/// Stationary at the exact shape, so the shape's rounding enters squared; each caller
/// decides how large a correction it accepts.
pub fn nearest_root(a: C64, b: C64, c: C64, lambda: C64) -> C64 {
    let r = quadratic_roots(a, b, c);
    if (r[0] - lambda).norm() <= (r[1] - lambda).norm() {
        r[0]
    } else {
        r[1]
    }
}

/// Scale a shape so that its largest component is exactly 1.
pub fn normalize_shape(x: &DVector<C64>) -> Vec<C64> {
    let (mut best, mut big) = (0, 0.0);
    for (i, v) in x.iter().enumerate() {
        if v.norm() > big {
            big = v.norm();
            best = i;
        }
    }
    if big == 0.0 {
        return x.iter().copied().collect();
    }
    let s = x[best];
    x.iter().map(|v| v / s).collect()
}

/// Sort modes by `nu` ascending, then `mu`.
pub fn sort_modes(modes: &mut [Mode]) {
    modes.sort_by(|a, b| a.nu.total_cmp(&b.nu).then(a.mu.total_cmp(&b.mu)));
}

/// An eigenvalue is reported as exactly zero (a free rigid-body mode) only among
/// the `zeros` the structure has (see [`zero_eigenvalues`]), and only below this
/// fraction of the largest `|lambda|`: a rigid mode is a defective zero
/// eigenvalue of `W`, which double precision only resolves to about `sqrt(eps)`
/// of the spectrum's scale.
pub const RIGID_FRACTION: f64 = 1e-6;

/// How many eigenvalues of `W` are exactly zero, from the structure of the linear
/// part rather than from their computed size: with $Z$ the null space of the
/// mass-normalized stiffness $L^{-1} C L^{-T}$ ($A = L L^T$; an eigenvalue is null
/// below $64\,n\,\varepsilon$ of the largest, the symmetric eigensolver's own error),
/// $r = \dim Z$ rigid coordinates give $r$ zero eigenvalues, and $r - \operatorname{rank}(Z^T B Z)$
/// more where no damping acts on them. A 22 rad/s decay beside a 1e12 one is
/// then not mistaken for a rigid mode, and a stiffness ratio of 1e12 is not either.
pub fn zero_eigenvalues(sys: &LinearSystem) -> usize {
    let n = sys.n();
    let Some(mass) = EnvelopeCholesky::new(&sys.mass) else { return 0 };
    // the symmetric part of the stiffness, entry by entry (no dense temporaries on the common path)
    let (c, a) = (&sys.stiffness, &sys.mass);
    let sym = |i: usize, j: usize| 0.5 * (c[(i, j)] + c[(j, i)]);
    // the common case first, without an eigendecomposition or the dense L^-1: with
    // k = L^-1 C L^-T, k - floor I is positive definite exactly where C - floor A is (a
    // congruence), and |k|_F^2 = tr k^2 = tr (A^-1 C)^2 (similar matrices); if C - floor A
    // has a Cholesky factor with floor = 64 n eps |k|_F (at least the floor below, as
    // |k|_F >= the largest |eigenvalue|), every eigenvalue is above the floor and none is null.
    // A lumped mass gives tr (A^-1 C)^2 = sum_ij c_ij^2 / (a_ii a_jj) in one pass over C;
    // otherwise A^-1 C is solved column by column.
    // (the dense symmetric part, where it is formed here, serves the general case below too)
    let mut dense: Option<DMatrix<f64>> = None;
    let frob2 = if mass.entries() == n {
        norm2_lumped(a, sym)
    } else {
        norm2_solved(&mass, dense.insert(DMatrix::from_fn(n, n, sym)))
    };
    let frob = frob2.max(0.0).sqrt();
    let floor = 64.0 * n as f64 * f64::EPSILON * frob;
    if frob > 0.0 && EnvelopeCholesky::new(&DMatrix::from_fn(n, n, |i, j| sym(i, j) - a[(i, j)] * floor)).is_some() {
        return 0;
    }
    let stiffness = dense.unwrap_or_else(|| DMatrix::from_fn(n, n, sym));
    let Some(chol) = nalgebra::Cholesky::new(sys.mass.clone()) else { return 0 };
    let l = chol.l();
    let Some(linv) = l.solve_lower_triangular(&DMatrix::identity(n, n)) else { return 0 };
    let k = &linv * &stiffness * linv.transpose();
    let k = (&k + k.transpose()) * 0.5;
    let e = nalgebra::SymmetricEigen::new(k);
    let top = e.eigenvalues.iter().map(|x| x.abs()).fold(0.0, f64::max);
    let floor = 64.0 * n as f64 * f64::EPSILON * top;
    let null: Vec<usize> = (0..n).filter(|&i| e.eigenvalues[i].abs() <= floor).collect();
    let r = null.len();
    if r == 0 {
        return 0;
    }
    // damping on the rigid directions (in the same mass-normalized coordinates)
    let z = DMatrix::from_fn(n, r, |i, j| e.eigenvectors[(i, null[j])]);
    let b = &linv * &sys.damping * linv.transpose();
    let bz = z.transpose() * b * &z;
    let bz = (&bz + bz.transpose()) * 0.5;
    let eb = nalgebra::SymmetricEigen::new(bz);
    let btop = sys.damping.amax() * linv.amax() * linv.amax();
    let rank = eb.eigenvalues.iter().filter(|x| x.abs() > 64.0 * n as f64 * f64::EPSILON * btop).count();
    r + (r - rank)
}

/// $\operatorname{tr}(A^{-1} C)^2 = \sum_{ij} c_{ij}^2 / (a_{ii} a_{jj})$ for a diagonal
/// (lumped) mass $A$ and the symmetric stiffness `sym(i, j)`: one pass over $C$.
fn norm2_lumped(a: &DMatrix<f64>, sym: impl Fn(usize, usize) -> f64) -> f64 {
    let n = a.nrows();
    (0..n).map(|j| (0..n).map(|i| sym(i, j) * sym(i, j) / (a[(i, i)] * a[(j, j)])).sum::<f64>()).sum::<f64>()
}

/// $\operatorname{tr}(A^{-1} C)^2 = \sum_{ij} x_{ij} x_{ji}$ with $X = A^{-1} C$ solved
/// column by column through the mass factor: any mass.
fn norm2_solved(mass: &EnvelopeCholesky, stiffness: &DMatrix<f64>) -> f64 {
    let n = stiffness.nrows();
    let x = mass.solve(stiffness);
    (0..n).map(|j| (0..n).map(|i| x[(i, j)] * x[(j, i)]).sum::<f64>()).sum::<f64>()
}

/// Modes of the eigenvalues `(lambda, shape)` (one per pair, `Im >= 0`): the
/// `zeros` smallest (a pair counting two) snapped to zero where they are below
/// [`RIGID_FRACTION`] of the largest, sorted by `nu` then `mu`.
pub fn modes_from(eigen: Vec<(C64, Option<DVector<C64>>)>, zeros: usize) -> Vec<Mode> {
    let scale = eigen.iter().map(|(l, _)| l.norm()).fold(0.0, f64::max);
    let mut order: Vec<usize> = (0..eigen.len()).collect();
    order.sort_by(|&a, &b| eigen[a].0.norm().total_cmp(&eigen[b].0.norm()));
    let mut snap = vec![false; eigen.len()];
    let mut budget = zeros;
    for i in order {
        let l = eigen[i].0;
        let weight = if l.im != 0.0 { 2 } else { 1 };
        if weight > budget || l.norm() > RIGID_FRACTION * scale {
            break;
        }
        budget -= weight;
        snap[i] = true;
    }
    let mut modes: Vec<Mode> = eigen
        .into_iter()
        .zip(snap)
        .map(|((l, x), s)| Mode::from_eigenvalue(if s { C64::new(0.0, 0.0) } else { l }, x.as_ref()))
        .collect();
    sort_modes(&mut modes);
    modes
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// The rigid-mode count's two ways to $\operatorname{tr}(A^{-1}C)^2$ (one pass over
    /// $C$ for a lumped mass, $A^{-1}C$ solved for any other) agree with each other and
    /// with a dense inverse on seeded diagonal masses and symmetric stiffnesses, masses
    /// spread over six decades (as a chain with a light sensor body has).
    #[test]
    fn lumped_mass_norm_equals_the_solved_norm() {
        let mut rng = ChaCha8Rng::seed_from_u64(23);
        for case in 0..40 {
            let n = 1 + case % 13 + (case / 13) * 17;
            let a = DMatrix::from_diagonal(&DVector::from_fn(n, |_, _| 10f64.powf(rng.random_range(-3.0..3.0))));
            let c = DMatrix::from_fn(n, n, |_, _| rng.random_range(-1.0..1.0) * 10f64.powi(rng.random_range(0..4)));
            let sym = |i: usize, j: usize| 0.5 * (c[(i, j)] + c[(j, i)]);
            let dense = DMatrix::from_fn(n, n, sym);
            let mass = EnvelopeCholesky::new(&a).expect("a positive diagonal is definite");
            assert_eq!(mass.entries(), n, "a diagonal mass is lumped");
            let lumped = norm2_lumped(&a, &sym);
            let solved = norm2_solved(&mass, &dense);
            let x = a.clone().try_inverse().unwrap() * &dense;
            let reference = (&x * &x).trace();
            for (name, v) in [("lumped", lumped), ("solved", solved)] {
                assert!(
                    (v - reference).abs() <= 1e-12 * reference.abs(),
                    "case {case} (n = {n}): {name} {v} against the dense inverse's {reference}"
                );
            }
        }
    }

    /// The solved norm on a banded (consistent) mass, tridiagonal and diagonally
    /// dominant, against a dense inverse.
    #[test]
    fn banded_mass_norm_equals_the_dense_inverse() {
        let mut rng = ChaCha8Rng::seed_from_u64(24);
        for n in [2, 5, 16, 41] {
            let off: Vec<f64> = (0..n).map(|_| rng.random_range(-0.4..0.4)).collect();
            let a = DMatrix::from_fn(n, n, |i, j| match i.abs_diff(j) {
                0 => 1.0 + rng.random_range(0.0..1.0),
                1 => off[i.min(j)],
                _ => 0.0,
            });
            let a = (&a + a.transpose()) * 0.5;
            let c = DMatrix::from_fn(n, n, |_, _| rng.random_range(-1.0..1.0));
            let c = (&c + c.transpose()) * 0.5;
            let mass = EnvelopeCholesky::new(&a).expect("diagonally dominant");
            assert!(mass.entries() > n, "a tridiagonal mass is not lumped");
            let x = a.clone().try_inverse().unwrap() * &c;
            let reference = (&x * &x).trace();
            let solved = norm2_solved(&mass, &c);
            assert!((solved - reference).abs() <= 1e-12 * reference.abs(), "n = {n}: {solved} against {reference}");
        }
    }
}
