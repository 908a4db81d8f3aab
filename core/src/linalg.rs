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
    /// Eigenvalues (ascending) and orthonormal eigenvectors of a symmetric matrix
    /// (only its lower triangle is read).
    fn eigen_symmetric(&self, a: &DMatrix<f64>) -> Result<(Vec<f64>, DMatrix<f64>), AnalysisError>;
}

/// Balance `a` in place by a diagonal similarity `D^-1 a D` with powers of two
/// (Parlett and Reinsch), so that each row and its column have comparable norms.
/// Returns the diagonal of `D`: an eigenvector `y` of the balanced matrix is `D y`
/// for the original one. Eigenvalues are unchanged, exactly.
///
/// Balancing matters for badly scaled systems (a contact stiffness of 1e9 beside 1):
/// without it, the small eigenvalues lose digits in proportion to the matrix norm.
pub fn balance(a: &mut DMatrix<f64>) -> DVector<f64> {
    let n = a.nrows();
    let mut d = DVector::from_element(n, 1.0);
    let radix = 2.0f64;
    let mut converged = false;
    let mut sweeps = 0;
    while !converged && sweeps < 100 {
        converged = true;
        sweeps += 1;
        for i in 0..n {
            let mut c = 0.0;
            let mut r = 0.0;
            for j in 0..n {
                if j != i {
                    c += a[(j, i)].abs();
                    r += a[(i, j)].abs();
                }
            }
            if c == 0.0 || r == 0.0 {
                continue;
            }
            let s = c + r;
            let mut f = 1.0;
            let mut cc = c;
            let mut g = r / radix;
            while cc < g {
                f *= radix;
                cc *= radix * radix;
            }
            g = r * radix;
            while cc > g {
                f /= radix;
                cc /= radix * radix;
            }
            if (cc + r) / f < 0.95 * s {
                converged = false;
                d[i] *= f;
                for j in 0..n {
                    a[(i, j)] /= f;
                }
                for j in 0..n {
                    a[(j, i)] *= f;
                }
            }
        }
    }
    d
}

/// The matrix exponential by scaling and squaring of a Taylor series (the
/// scaled matrix has 1-norm <= 1/2; 20 terms leave a truncation error below
/// 1e-25 of it). Exact to rounding for defective matrices too.
pub fn expm(a: &DMatrix<f64>) -> DMatrix<f64> {
    let n = a.nrows();
    let norm = a.column_iter().map(|c| c.abs().sum()).fold(0.0, f64::max);
    let squarings = if norm > 0.5 { (norm / 0.5).log2().ceil() as i32 } else { 0 };
    let x = a / 2f64.powi(squarings);
    let mut term = DMatrix::<f64>::identity(n, n);
    let mut sum = term.clone();
    for k in 1..=20 {
        term = &term * &x / k as f64;
        sum += &term;
    }
    for _ in 0..squarings {
        sum = &sum * &sum;
    }
    sum
}

#[cfg(test)]
mod tests {
    use super::*;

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

    #[test]
    fn expm_of_a_rotation_and_a_jordan_block() {
        let w = 7.3;
        let r = expm(&DMatrix::from_row_slice(2, 2, &[0.0, -w, w, 0.0]));
        assert!((r[(0, 0)] - w.cos()).abs() < 1e-14 && (r[(1, 0)] - w.sin()).abs() < 1e-14);
        let j = expm(&DMatrix::from_row_slice(2, 2, &[-2.0, 5.0, 0.0, -2.0]));
        let e = (-2f64).exp();
        assert!((j[(0, 0)] - e).abs() < 1e-15 && (j[(0, 1)] - 5.0 * e).abs() < 1e-14);
    }
}
