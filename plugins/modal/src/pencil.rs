//! Mode shapes of a sparse quadratic pencil by inverse iteration.
//!
//! A model of bodies and links has sparse $A$, $B$, $C$: a link couples only the bodies it
//! joins. Given an eigenvalue $\lambda$ from the values-only QR algorithm, its shape
//! $\varphi$ spans the null space of $Q(\lambda) = \lambda^2 A + \lambda B + C$; inverse
//! iteration finds it with one sparse LU of $Q(\lambda)$ (faer's, partial pivoting, a
//! fill-reducing column order found once for the pattern) and two or three solves. Where
//! the factor stays sparse, all $n$ shapes cost far less than the eigenvectors of the
//! order-$2n$ state matrix, which cost $O(n^3)$ more than its eigenvalues; [`SparsePencil::of`]
//! takes the pencil only where the symbolic Cholesky factor of its pattern says so.
//!
//! Every shape is accepted only with a small backward error,
//! $\|Q(\lambda)\varphi\| \le$ [`BACKWARD_ERROR`] $(|\lambda|^2\|A\|_F + |\lambda|\|B\|_F + \|C\|_F)\|\varphi\|$
//! (at $\lambda$, or at the Rayleigh-functional root nearest it); otherwise
//! [`SparsePencil::shapes`] returns `None` and the caller takes the dense
//! eigendecomposition. Eigenvalues equal to the QR algorithm's accuracy ([`EQUAL`]; the
//! modes of identical cells far apart in a long chain) would give inverse iteration one
//! vector twice: such a group takes block inverse iteration at a shift off its centre and
//! Rayleigh-Ritz in the subspace found, which gives its eigenspace a basis.

use dyn_stack::{MemBuffer, MemStack};
use faer::sparse::linalg::lu::{factorize_symbolic_lu, LuRef, NumericLu, SymbolicLu};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat};
use faer::{Conj, MatMut, Par};
use imita_core::assemble::LinearSystem;
use imita_core::C64;
use nalgebra::DVector;

/// The largest relative backward error of an accepted shape.
pub const BACKWARD_ERROR: f64 = 1e-11;

/// The largest relative move from the QR algorithm's eigenvalue to the Rayleigh root at
/// which a shape's backward error is also measured.
pub const RAYLEIGH_MOVE: f64 = 1e-6;

/// Eigenvalues closer than this, relative to the larger modulus, are one eigenvalue to
/// the QR algorithm's accuracy: such a group (connected under this relation) gets a basis
/// of its eigenspace.
pub const EQUAL: f64 = 1e-12;

/// Inverse iteration steps tried before giving up.
const STEPS: usize = 4;

/// $A$, $B$, $C$ on the union of their sparsity patterns (compressed columns).
pub struct SparsePencil {
    n: usize,
    pattern: SymbolicSparseColMat<usize>,
    /// The entries of $A$, $B$, $C$ in the pattern's order.
    values: [Vec<f64>; 3],
    norms: [f64; 3],
    symbolic: SymbolicLu<usize>,
}

impl SparsePencil {
    /// The pencil of `sys` where inverse iteration pays: $n \ge 64$ and the Cholesky
    /// factor of the pattern (approximate minimum degree order) has at most
    /// $\sqrt{n}/4$ entries per column on average, so that $n$ sparse factorizations cost
    /// less than the dense eigenvectors (below $n = 64$ those are cheap anyway).
    pub fn of(sys: &LinearSystem) -> Option<SparsePencil> {
        let n = sys.n();
        if n < 64 {
            return None;
        }
        let mats = [&sys.mass, &sys.damping, &sys.stiffness];
        let mut col_ptr = vec![0usize];
        let mut row_idx = Vec::new();
        let mut values = [Vec::new(), Vec::new(), Vec::new()];
        for j in 0..n {
            for i in 0..n {
                if i == j || mats.iter().any(|m| m[(i, j)] != 0.0) {
                    row_idx.push(i);
                    for (v, m) in values.iter_mut().zip(mats) {
                        v.push(m[(i, j)]);
                    }
                }
            }
            col_ptr.push(row_idx.len());
        }
        let pattern = SymbolicSparseColMat::new_checked(n, n, col_ptr, None, row_idx);
        let cholesky = faer::sparse::linalg::cholesky::factorize_symbolic_cholesky(
            pattern.as_ref(),
            faer::Side::Lower,
            Default::default(),
            Default::default(),
        )
        .ok()?;
        let per_column = cholesky.len_val() as f64 / n as f64;
        if per_column * per_column > n as f64 / 16.0 {
            return None;
        }
        let symbolic = factorize_symbolic_lu(pattern.as_ref(), Default::default()).ok()?;
        let norms = [sys.mass.norm(), sys.damping.norm(), sys.stiffness.norm()];
        Some(SparsePencil { n, pattern, values, norms, symbolic })
    }

    /// The entries of $Q(\sigma)$ in the pattern's order.
    fn at(&self, s: C64) -> Vec<C64> {
        let s2 = s * s;
        let [a, b, c] = &self.values;
        (0..a.len()).map(|k| s2 * a[k] + s * b[k] + c[k]).collect()
    }

    /// $|\sigma|^2 \|A\|_F + |\sigma| \|B\|_F + \|C\|_F$.
    fn scale(&self, s: C64) -> f64 {
        s.norm_sqr() * self.norms[0] + s.norm() * self.norms[1] + self.norms[2]
    }

    /// $\|Q x\|$ for the entries `q` of $Q$.
    fn residual(&self, q: &[C64], x: &[C64]) -> f64 {
        let mut y = vec![C64::new(0.0, 0.0); self.n];
        let (ptr, rows) = (self.pattern.col_ptr(), self.pattern.row_idx());
        for j in 0..self.n {
            for k in ptr[j]..ptr[j + 1] {
                y[rows[k]] += q[k] * x[j];
            }
        }
        y.iter().map(|z| z.norm_sqr()).sum::<f64>().sqrt()
    }

    /// The relative backward error of `x` (unit length) as a shape of `lambda`: of the
    /// pair $(\lambda, x)$, or of $(\rho, x)$ for $\rho$ the root nearest $\lambda$ of
    /// $(x^T A x) \rho^2 + (x^T B x) \rho + x^T C x = 0$ where that is smaller (in a cluster
    /// the QR algorithm's eigenvalue carries the cluster's sensitivity, the shape need not).
    fn backward_error(&self, lambda: C64, x: &[C64]) -> f64 {
        let eta = |s: C64| self.residual(&self.at(s), x) / self.scale(s);
        let form = |m: &[f64]| self.product(m, x).iter().zip(x).map(|(y, v)| y * v).sum::<C64>();
        let (a, b, c) = (form(&self.values[0]), form(&self.values[1]), form(&self.values[2]));
        let rho = imita_core::eigen::nearest_root(a, b, c, lambda);
        let at_lambda = eta(lambda);
        if rho.re.is_finite() && rho.im.is_finite() && (rho - lambda).norm() <= RAYLEIGH_MOVE * lambda.norm() {
            at_lambda.min(eta(rho))
        } else {
            at_lambda
        }
    }

    /// $Y = M X$ for the entries `m` of one of $A$, $B$, $C$.
    fn product(&self, m: &[f64], x: &[C64]) -> Vec<C64> {
        let mut y = vec![C64::new(0.0, 0.0); self.n];
        let (ptr, rows) = (self.pattern.col_ptr(), self.pattern.row_idx());
        for j in 0..self.n {
            for k in ptr[j]..ptr[j + 1] {
                y[rows[k]] += x[j] * m[k];
            }
        }
        y
    }

    /// The LU factor of $Q(\sigma)$ into `ws`; a shift that is an eigenvalue to the last
    /// bit gives an exactly singular factor, so it is then moved by a few units in the
    /// last place.
    fn factor(&self, sigma: C64, ws: &mut Workspace) -> Option<()> {
        let mut shift = sigma;
        loop {
            let entries = self.at(shift);
            let mat = SparseColMatRef::new(self.pattern.as_ref(), &entries);
            let stack = MemStack::new(&mut ws.mem);
            match self.symbolic.factorize_numeric_lu(&mut ws.numeric, mat, Par::Seq, stack, Default::default()) {
                Ok(_) => return Some(()),
                Err(_) if shift == sigma => shift += 8.0 * f64::EPSILON * sigma.norm().max(1e-150),
                Err(_) => return None,
            }
        }
    }

    /// Overwrites `x` with $Q(\sigma)^{-1} x$ for the factor in `ws`.
    fn solve(&self, x: &mut [C64], ws: &mut Workspace) {
        let lu = LuRef::new_unchecked(&self.symbolic, &ws.numeric);
        let rhs = MatMut::from_column_major_slice_mut(x, self.n, 1);
        lu.solve_in_place_with_conj(Conj::No, rhs, Par::Seq, MemStack::new(&mut ws.mem));
    }

    /// The shapes of the eigenvalues `values`, or `None` when one of them does not reach
    /// [`BACKWARD_ERROR`].
    ///
    /// A lone eigenvalue takes inverse iteration at itself. A group equal within [`EQUAL`]
    /// takes block inverse iteration on as many vectors as it has members, at a shift off
    /// its centre by its diameter (so that the solves amplify its members alike), then
    /// Rayleigh-Ritz in the subspace $X$ found: the Ritz values $\theta$ of
    /// $X^H Q(\theta) X\, y = 0$ (linearized, order $2k$), each member taking the nearest
    /// one, and $y$ the right singular vector of the $(d+1)$-th smallest singular value of
    /// $X^H Q(\theta) X$ where $d$ earlier members took a Ritz value equal to $\theta$
    /// (an eigenspace of dimension above one gets a basis, not one vector twice).
    pub fn shapes(&self, values: &[C64]) -> Option<Vec<DVector<C64>>> {
        let mut ws = Workspace {
            mem: MemBuffer::try_new(
                self.symbolic
                    .factorize_numeric_lu_scratch::<C64>(Par::Seq, Default::default())
                    .or(self.symbolic.solve_in_place_scratch::<C64>(1, Par::Seq)),
            )
            .ok()?,
            numeric: NumericLu::new(),
        };
        let mut shapes: Vec<Option<DVector<C64>>> = vec![None; values.len()];
        for members in groups(values) {
            let k = members.len();
            if k > self.n / 4 {
                return None;
            }
            // an isolated eigenvalue is its own shift; a cluster's shift sits off its
            // centre by its diameter, so that the solves amplify all its members alike
            let sigma = if k == 1 {
                values[members[0]]
            } else {
                let centre = members.iter().map(|&j| values[j]).sum::<C64>() / k as f64;
                let diameter = members.iter().map(|&j| (values[j] - centre).norm()).fold(0.0, f64::max) * 2.0;
                centre + C64::new(0.6, 0.8) * diameter.max(EQUAL * centre.norm())
            };
            self.factor(sigma, &mut ws)?;
            let mut basis: Vec<Vec<C64>> = (0..k).map(|c| start(self.n, c)).collect();
            orthonormal(&mut basis)?;
            let mut found = None;
            for _ in 0..STEPS {
                for x in basis.iter_mut() {
                    self.solve(x, &mut ws);
                }
                orthonormal(&mut basis)?;
                found = self.ritz(values, &members, &basis);
                if found.is_some() {
                    break;
                }
            }
            let found = found?;
            for (&j, x) in members.iter().zip(found) {
                shapes[j] = Some(DVector::from_vec(x));
            }
        }
        shapes.into_iter().collect()
    }

    /// The shapes of the cluster `members` of `values` in the orthonormal `basis` of its
    /// subspace (see [`SparsePencil::shapes`]), each checked against [`BACKWARD_ERROR`].
    fn ritz(&self, values: &[C64], members: &[usize], basis: &[Vec<C64>]) -> Option<Vec<Vec<C64>>> {
        let k = basis.len();
        let project = |m: &[f64]| {
            let images: Vec<Vec<C64>> = basis.iter().map(|x| self.product(m, x)).collect();
            nalgebra::DMatrix::from_fn(k, k, |r, c| {
                basis[r].iter().zip(&images[c]).map(|(u, v)| u.conj() * v).sum::<C64>()
            })
        };
        let [a, b, c] = [project(&self.values[0]), project(&self.values[1]), project(&self.values[2])];
        // the Ritz values: the 2k eigenvalues of the projected problem, linearized
        let inv = a.clone().try_inverse()?;
        let mut linear = nalgebra::DMatrix::<C64>::zeros(2 * k, 2 * k);
        for i in 0..k {
            linear[(i, k + i)] = C64::new(1.0, 0.0);
        }
        linear.view_mut((k, 0), (k, k)).copy_from(&(-&inv * &c));
        linear.view_mut((k, k), (k, k)).copy_from(&(-&inv * &b));
        let mut ritz: Vec<Option<C64>> = linear.eigenvalues()?.iter().map(|&t| Some(t)).collect();
        let mut chosen: Vec<C64> = Vec::with_capacity(k);
        let mut out = Vec::with_capacity(k);
        for &j in members {
            // each member takes the nearest Ritz value not taken yet
            let target = values[j];
            let (slot, _) = ritz
                .iter()
                .enumerate()
                .filter_map(|(p, t)| t.map(|t| (p, (t - target).norm())))
                .min_by(|x, y| x.1.total_cmp(&y.1))?;
            let lambda = ritz[slot].take()?;
            let equal = chosen.iter().filter(|&&e| (e - lambda).norm() <= EQUAL * lambda.norm()).count();
            chosen.push(lambda);
            let small = &a * (lambda * lambda) + &b * lambda + &c;
            let svd = nalgebra::SVD::new(small, false, true);
            let v_t = svd.v_t?;
            let mut order: Vec<usize> = (0..k).collect();
            order.sort_by(|&p, &q| svd.singular_values[p].total_cmp(&svd.singular_values[q]));
            let y: Vec<C64> = v_t.row(*order.get(equal)?).iter().map(|z| z.conj()).collect();
            let mut x = vec![C64::new(0.0, 0.0); self.n];
            for (col, w) in basis.iter().zip(&y) {
                x.iter_mut().zip(col).for_each(|(xi, ci)| *xi += ci * w);
            }
            let norm = x.iter().map(|z| z.norm_sqr()).sum::<f64>().sqrt();
            if !(norm.is_finite() && norm > 0.0) {
                return None;
            }
            x.iter_mut().for_each(|z| *z /= norm);
            if self.backward_error(lambda, &x) > BACKWARD_ERROR {
                return None;
            }
            out.push(x);
        }
        Some(out)
    }
}

/// The sparse LU's numeric part and scratch space, reused from shift to shift.
struct Workspace {
    mem: MemBuffer,
    numeric: NumericLu<usize, C64>,
}

/// Start vector `c` of inverse iteration: fixed, with no special direction (a mode
/// orthogonal to it is as unlikely as for a random one, and the run is reproducible).
fn start(n: usize, c: usize) -> Vec<C64> {
    let f = (c + 1) as f64;
    (0..n).map(|i| C64::new(1.0 + 0.5 * (i as f64 * 0.754877 * f).sin(), (i as f64 * 1.32472 * f + f).cos())).collect()
}

/// Orthonormalizes `basis` in place (modified Gram-Schmidt, twice, for the
/// orthogonality to hold to rounding); `None` if a vector has nothing left.
fn orthonormal(basis: &mut [Vec<C64>]) -> Option<()> {
    for i in 0..basis.len() {
        let (done, rest) = basis.split_at_mut(i);
        let x = &mut rest[0];
        for _ in 0..2 {
            let norm = x.iter().map(|z| z.norm_sqr()).sum::<f64>().sqrt();
            if !(norm.is_finite() && norm > 0.0) {
                return None;
            }
            x.iter_mut().for_each(|z| *z /= norm);
            for phi in done.iter() {
                let dot: C64 = phi.iter().zip(x.iter()).map(|(p, v)| p.conj() * v).sum();
                x.iter_mut().zip(phi).for_each(|(v, p)| *v -= p * dot);
            }
        }
        let norm = x.iter().map(|z| z.norm_sqr()).sum::<f64>().sqrt();
        if !(norm.is_finite() && norm > 0.0) {
            return None;
        }
        x.iter_mut().for_each(|z| *z /= norm);
    }
    Some(())
}

/// The groups of `values`: the connected sets under "within [`EQUAL`] of each other,
/// relative to the larger modulus", each in increasing index order.
fn groups(values: &[C64]) -> Vec<Vec<usize>> {
    let n = values.len();
    let mut root: Vec<usize> = (0..n).collect();
    fn find(root: &mut [usize], mut i: usize) -> usize {
        while root[i] != i {
            root[i] = root[root[i]];
            i = root[i];
        }
        i
    }
    let mut by_re: Vec<usize> = (0..n).collect();
    by_re.sort_by(|&a, &b| values[a].re.total_cmp(&values[b].re));
    for (i, &a) in by_re.iter().enumerate() {
        for &b in &by_re[i + 1..] {
            let tol = EQUAL * values[a].norm().max(values[b].norm());
            if values[b].re - values[a].re > tol {
                break;
            }
            if (values[a] - values[b]).norm() <= tol {
                let (ra, rb) = (find(&mut root, a), find(&mut root, b));
                root[ra.max(rb)] = ra.min(rb);
            }
        }
    }
    let mut groups: std::collections::BTreeMap<usize, Vec<usize>> = Default::default();
    for i in 0..n {
        let r = find(&mut root, i);
        groups.entry(r).or_default().push(i);
    }
    groups.into_values().collect()
}
