//! The Cholesky factor of a symmetric positive definite matrix within its envelope.
//!
//! Mass, damping and stiffness matrices of a chain or a lattice of bodies are sparse, and
//! their nonzeros sit near the diagonal. The *envelope* (profile, skyline) of a symmetric
//! matrix $A$ is, row by row, the span from the first nonzero of the lower triangle to the
//! diagonal, $f_i = \min\{ j \le i : a_{ij} \ne 0 \}$. The Cholesky factor $A = L L^T$ keeps
//! that envelope (no fill outside it: $l_{ij}$ for $j < f_i$ is a sum over an empty range),
//! so with $|E| = \sum_i (i - f_i + 1)$ entries the factor costs
//! $O(\sum_i (i - f_i)^2)$ and a solve $O(|E|)$, against $n^3/3$ and $n^2$ for a dense one.
//!
//! [`EnvelopeCholesky`] is what checks and products reach for where they need
//! $A^{-1}$ or a proof of definiteness: the positive definiteness of the mass matrix at
//! assembly, the rigid-mode count, the decay certificate, the state matrix
//! $A^{-1}B$, $A^{-1}C$. For a dense matrix it is an unblocked Cholesky (callers that solve
//! with many right-hand sides ask [`EnvelopeCholesky::narrow`] first and otherwise use the
//! dense backend).

use nalgebra::{DMatrix, DVector};

/// $A = L L^T$ with $L$ stored row by row within the envelope of $A$'s lower triangle.
#[derive(Debug, Clone)]
pub struct EnvelopeCholesky {
    /// `first[i]`: the first column of row `i`'s envelope.
    first: Vec<usize>,
    /// `start[i]..start[i + 1]`: row `i`'s entries $l_{i, f_i}, \dots, l_{ii}$ in `values`.
    start: Vec<usize>,
    values: Vec<f64>,
}

/// The first column of each row's envelope in the lower triangle of the square `a`,
/// read column by column as `a` is stored (row by row, an order-1000 matrix is a million
/// reads a page apart).
fn envelope(a: &DMatrix<f64>) -> Vec<usize> {
    let n = a.nrows();
    let mut first: Vec<usize> = (0..n).collect();
    for (j, column) in a.column_iter().enumerate().take(n) {
        for (i, &x) in column.iter().enumerate().skip(j + 1) {
            if x != 0.0 && first[i] == i {
                first[i] = j;
            }
        }
    }
    first
}

fn dot(x: &[f64], y: &[f64]) -> f64 {
    x.iter().zip(y).map(|(a, b)| a * b).sum()
}

impl EnvelopeCholesky {
    /// The factor of `a` (only its lower triangle is read), or `None` where `a` is not
    /// square, has an entry that is not finite, or is not positive definite (a pivot
    /// $\le 0$): the same test as a dense Cholesky factorization.
    pub fn new(a: &DMatrix<f64>) -> Option<Self> {
        let n = a.nrows();
        if a.ncols() != n || !a.iter().all(|x| x.is_finite()) {
            return None;
        }
        let first = envelope(a);
        let mut start = Vec::with_capacity(n + 1);
        start.push(0);
        for (i, &f) in first.iter().enumerate() {
            start.push(start[i] + i - f + 1);
        }
        let mut values = vec![0.0; start[n]];
        for i in 0..n {
            let fi = first[i];
            let (done, row) = values.split_at_mut(start[i]);
            let row = &mut row[..i - fi + 1];
            for j in fi..i {
                // l_ij = (a_ij - sum_{k < j} l_ik l_jk) / l_jj, k within both envelopes
                let fj = first[j];
                let k0 = fi.max(fj);
                let lj = &done[start[j]..start[j + 1]];
                let s = dot(&row[k0 - fi..j - fi], &lj[k0 - fj..j - fj]);
                row[j - fi] = (a[(i, j)] - s) / lj[j - fj];
            }
            let pivot = a[(i, i)] - dot(&row[..i - fi], &row[..i - fi]);
            if !(pivot > 0.0 && pivot.is_finite()) {
                return None;
            }
            row[i - fi] = pivot.sqrt();
        }
        Some(EnvelopeCholesky { first, start, values })
    }

    /// Whether the envelope of the square `a` holds at most an eighth of a dense lower
    /// triangle's entries, so that [`EnvelopeCholesky::solve`] with $n$ right-hand sides
    /// ($O(n |E|)$) beats a dense factor and solve (about $2 n^3$), even unblocked: an
    /// $O(n^2)$ scan of the pattern, without factoring.
    pub fn narrow(a: &DMatrix<f64>) -> bool {
        let n = a.nrows();
        let entries: usize = envelope(a).iter().enumerate().map(|(i, &f)| i - f + 1).sum();
        a.ncols() == n && n > 0 && 16 * entries <= n * (n + 1)
    }

    /// The order $n$.
    pub fn dim(&self) -> usize {
        self.first.len()
    }

    /// Entries stored, $|E|$.
    pub fn entries(&self) -> usize {
        self.values.len()
    }

    /// Overwrite `b` with $A^{-1} b$: $L y = b$ forward by rows, then $L^T x = y$
    /// backward, each row of $L$ read once.
    pub fn solve_in_place(&self, b: &mut [f64]) {
        let n = self.dim();
        assert_eq!(b.len(), n, "right-hand side of length {} for a factor of order {n}", b.len());
        for i in 0..n {
            let (fi, row) = (self.first[i], &self.values[self.start[i]..self.start[i + 1]]);
            b[i] = (b[i] - dot(&row[..i - fi], &b[fi..i])) / row[i - fi];
        }
        for i in (0..n).rev() {
            let (fi, row) = (self.first[i], &self.values[self.start[i]..self.start[i + 1]]);
            b[i] /= row[i - fi];
            let xi = b[i];
            for (bk, l) in b[fi..i].iter_mut().zip(&row[..i - fi]) {
                *bk -= l * xi;
            }
        }
    }

    /// $A^{-1} B$, column by column.
    pub fn solve(&self, b: &DMatrix<f64>) -> DMatrix<f64> {
        let mut x = b.clone();
        for mut col in x.column_iter_mut() {
            self.solve_in_place(col.as_mut_slice());
        }
        x
    }

    /// $A^{-1} b$.
    pub fn solve_vector(&self, b: &DVector<f64>) -> DVector<f64> {
        let mut x = b.clone();
        self.solve_in_place(x.as_mut_slice());
        x
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// A seeded symmetric matrix with the envelope of a chain plus long links, made
    /// positive definite (or not) by its diagonal.
    fn banded(n: usize, reach: usize, seed: u64, diagonal: f64) -> DMatrix<f64> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut a = DMatrix::zeros(n, n);
        for i in 0..n {
            for j in 0..i {
                if i - j == 1 || (i % 7 == 0 && i - j == reach.min(i)) {
                    let v: f64 = rng.random_range(-1.0..1.0);
                    a[(i, j)] = v;
                    a[(j, i)] = v;
                }
            }
            a[(i, i)] = diagonal + rng.random_range(0.0..1.0);
        }
        a
    }

    #[test]
    fn envelope_factor_solves_and_agrees_with_a_dense_cholesky() {
        for (seed, n, reach) in [(1, 1, 1), (2, 9, 3), (3, 60, 11), (4, 200, 25), (5, 40, 39)] {
            let a = banded(n, reach, seed, 2.5);
            let f = EnvelopeCholesky::new(&a).expect("diagonally dominant");
            let dense = nalgebra::Cholesky::new(a.clone()).unwrap();
            let b = DMatrix::from_fn(n, 3, |i, j| ((i * 7 + j * 3) % 11) as f64 - 5.0);
            let x = f.solve(&b);
            let reference = dense.solve(&b);
            let err = (&x - &reference).amax() / reference.amax();
            assert!(err < 1e-13, "n = {n}: {err:e}");
            let residual = (&a * &x - &b).amax() / b.amax();
            assert!(residual < 1e-13, "n = {n}: residual {residual:e}");
            assert!(f.entries() <= n * (n + 1) / 2);
        }
    }

    #[test]
    fn envelope_factor_refuses_what_a_dense_cholesky_refuses() {
        // shifted just past and just short of the smallest eigenvalue
        for seed in 0..10 {
            let a = banded(50, 9, seed, 0.0);
            let lowest = nalgebra::SymmetricEigen::new(a.clone()).eigenvalues.min();
            for (shift, definite) in [(lowest - 1e-9, true), (lowest + 1e-9, false)] {
                let shifted = &a - DMatrix::<f64>::identity(50, 50) * shift;
                assert_eq!(EnvelopeCholesky::new(&shifted).is_some(), definite, "seed {seed}, shift {shift}");
                assert_eq!(nalgebra::Cholesky::new(shifted).is_some(), definite, "seed {seed}");
            }
        }
        let singular = DMatrix::from_row_slice(2, 2, &[1.0, 1.0, 1.0, 1.0]);
        assert!(EnvelopeCholesky::new(&singular).is_none());
        let mut nan = DMatrix::<f64>::identity(3, 3);
        nan[(2, 0)] = f64::NAN;
        assert!(EnvelopeCholesky::new(&nan).is_none());
        assert!(EnvelopeCholesky::new(&DMatrix::zeros(2, 3)).is_none());
    }

    #[test]
    fn envelope_read_by_columns_is_each_rows_first_nonzero() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        for n in [0, 1, 2, 5, 17, 64] {
            for density in [0.0, 0.05, 0.3, 1.0] {
                let a =
                    DMatrix::from_fn(
                        n,
                        n,
                        |_, _| if rng.random_bool(density) { rng.random_range(-1.0..1.0) } else { 0.0 },
                    );
                let by_rows: Vec<usize> = (0..n).map(|i| (0..i).find(|&j| a[(i, j)] != 0.0).unwrap_or(i)).collect();
                assert_eq!(envelope(&a), by_rows, "order {n}, density {density}");
            }
        }
        // a NaN is an entry too
        let mut a = DMatrix::<f64>::identity(4, 4);
        a[(3, 1)] = f64::NAN;
        assert_eq!(envelope(&a), vec![0, 1, 2, 1]);
    }

    #[test]
    fn narrow_tells_a_chain_from_a_dense_matrix() {
        assert!(EnvelopeCholesky::narrow(&banded(200, 25, 1, 3.0)));
        assert!(!EnvelopeCholesky::narrow(&DMatrix::from_element(40, 40, 1.0)));
        assert!(EnvelopeCholesky::narrow(&DMatrix::<f64>::identity(16, 16)));
    }
}
