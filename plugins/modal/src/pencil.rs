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
//! Rayleigh-Ritz in the subspace found, which gives its eigenspace a basis. The dense
//! eigenvectors get such groups wrong, so the dense path hands them back here
//! ([`SparsePencil::settle_multiple`]).

use dyn_stack::{MemBuffer, MemStack};
use faer::prelude::*;
use faer::sparse::linalg::lu::{factorize_symbolic_lu, LuRef, NumericLu, SymbolicLu};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat};
use faer::{Conj, MatMut, Par};
use imita_core::assemble::LinearSystem;
use imita_core::C64;
use nalgebra::DVector;
use rayon::prelude::*;

/// The largest relative backward error of an accepted shape.
pub const BACKWARD_ERROR: f64 = 1e-11;

/// The largest relative move from the QR algorithm's eigenvalue to the Rayleigh root at
/// which a shape's backward error is also measured.
pub const RAYLEIGH_MOVE: f64 = 1e-6;

/// Eigenvalues closer than this, relative to the larger modulus, are one eigenvalue to
/// the QR algorithm's accuracy: such a group (connected under this relation) gets a basis
/// of its eigenspace. (A fourfold eigenvalue of a 240-body chain, four uncoupled copies,
/// comes out of the QR algorithm spread over 1.5e-12: at 1e-12 it fell into three groups
/// whose shapes were dependent, smallest singular value 2e-6.)
pub const EQUAL: f64 = 1e-11;

/// Eigenvalues this close (relative, connected under this relation) whose shapes come
/// out dependent as a set ([`DEPENDENT`]) are one eigenspace found twice over (equal
/// eigenvalues the backend computed less accurately than [`EQUAL`]) and are solved
/// again as one group.
pub const NEAR: f64 = 1e-8;

/// The smallest singular value of unit shapes side by side at or below which they are
/// dependent (for two shapes: $|u^H v| \ge 1 - 10^{-6}$, parallel).
pub const DEPENDENT: f64 = 1e-3;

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
        let (pattern, values) = union_pattern(sys);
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
        Self::on(sys, pattern, values)
    }

    /// The pencil of `sys` whatever its size and fill: for the shapes of a multiple
    /// eigenvalue, which the dense eigenvectors get wrong (see
    /// [`SparsePencil::settle_multiple`]).
    pub fn full(sys: &LinearSystem) -> Option<SparsePencil> {
        let (pattern, values) = union_pattern(sys);
        Self::on(sys, pattern, values)
    }

    fn on(sys: &LinearSystem, pattern: SymbolicSparseColMat<usize>, values: [Vec<f64>; 3]) -> Option<SparsePencil> {
        let symbolic = factorize_symbolic_lu(pattern.as_ref(), Default::default()).ok()?;
        let norms = [sys.mass.norm(), sys.damping.norm(), sys.stiffness.norm()];
        Some(SparsePencil { n: sys.n(), pattern, values, norms, symbolic })
    }

    /// Replaces the `shapes` of each group of equal eigenvalues (within [`EQUAL`], none
    /// of them a rigid-body zero: below [`RIGID_FRACTION`](imita_core::eigen::RIGID_FRACTION)
    /// of the largest) by the pencil's (see [`SparsePencil::shapes`]): the eigenvectors of
    /// the state matrix at a multiple eigenvalue come out of the Schur form's back
    /// substitution by near-zero divisors, inaccurate and dependent (four uncoupled
    /// copies of a 12-body chain: backward errors up to 1.8e-4, in one plane). A group
    /// too large for the pencil's block inverse iteration (above $n/4$ members), or one
    /// it cannot settle, takes the right singular vectors of the dense $Q(\lambda)$ at its
    /// first member, smallest first, each kept only where its backward error is below the
    /// state matrix's vector's (a defective eigenvalue has fewer null vectors than members).
    /// `known` is the pencil of `sys` where the caller has one already ([`SparsePencil::of`]).
    pub fn settle_multiple(
        sys: &LinearSystem,
        known: Option<&SparsePencil>,
        values: &[C64],
        shapes: &mut [DVector<C64>],
    ) {
        let scale = values.iter().map(|l| l.norm()).fold(0.0, f64::max);
        let rigid = imita_core::eigen::RIGID_FRACTION * scale;
        let multiple: Vec<Vec<usize>> = groups(values.len(), &near_pairs(values, EQUAL))
            .into_iter()
            .filter(|g| g.len() > 1 && g.iter().all(|&j| values[j].norm() > rigid))
            .collect();
        if multiple.is_empty() {
            return;
        }
        let built;
        let pencil = match known {
            Some(pencil) => pencil,
            None => match Self::full(sys) {
                Some(pencil) => {
                    built = pencil;
                    &built
                }
                None => return,
            },
        };
        for group in multiple {
            let lambdas: Vec<C64> = group.iter().map(|&j| values[j]).collect();
            let found = if group.len() <= pencil.n / 4 { pencil.shapes(&lambdas) } else { None };
            match found {
                Some(found) => group.iter().zip(found).for_each(|(&j, x)| shapes[j] = x),
                None => pencil.dense_null_vectors(sys, &group, values, shapes),
            }
        }
    }

    /// The fallback of [`SparsePencil::settle_multiple`] for one `group`.
    fn dense_null_vectors(&self, sys: &LinearSystem, group: &[usize], values: &[C64], shapes: &mut [DVector<C64>]) {
        let theta = values[group[0]];
        let to_c = |m: &nalgebra::DMatrix<f64>| m.map(|x| C64::new(x, 0.0));
        let q = to_c(&sys.mass) * (theta * theta) + to_c(&sys.damping) * theta + to_c(&sys.stiffness);
        let Some((order, v_t)) = null_space(q) else { return };
        for (&j, &row) in group.iter().zip(&order) {
            let mut candidate = conj_row(&v_t, row);
            let mut current: Vec<C64> = shapes[j].iter().copied().collect();
            if normalize(&mut candidate).is_none() || normalize(&mut current).is_none() {
                continue;
            }
            if self.backward_error(values[j], &candidate) < self.backward_error(values[j], &current) {
                shapes[j] = DVector::from_vec(candidate);
            }
        }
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
        norm(&self.times(q, x))
    }

    /// The relative backward error of `x` (unit length) as a shape of `lambda`: of the
    /// pair $(\lambda, x)$, or of $(\rho, x)$ for $\rho$ the root nearest $\lambda$ of
    /// $(x^T A x) \rho^2 + (x^T B x) \rho + x^T C x = 0$ where that is smaller (in a cluster
    /// the QR algorithm's eigenvalue carries the cluster's sensitivity, the shape need not).
    fn backward_error(&self, lambda: C64, x: &[C64]) -> f64 {
        let eta = |s: C64| self.residual(&self.at(s), x) / self.scale(s);
        let form = |m: &[f64]| self.times(m, x).iter().zip(x).map(|(y, v)| y * v).sum::<C64>();
        let (a, b, c) = (form(&self.values[0]), form(&self.values[1]), form(&self.values[2]));
        let rho = imita_core::eigen::nearest_root(a, b, c, lambda);
        let at_lambda = eta(lambda);
        if rho.re.is_finite() && rho.im.is_finite() && (rho - lambda).norm() <= RAYLEIGH_MOVE * lambda.norm() {
            at_lambda.min(eta(rho))
        } else {
            at_lambda
        }
    }

    /// $M x$ for the entries `m` (in the pattern's order) of one of $A$, $B$, $C$ or of $Q$.
    fn times<T: Copy>(&self, m: &[T], x: &[C64]) -> Vec<C64>
    where
        C64: std::ops::Mul<T, Output = C64>,
    {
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

    /// A workspace for this pencil's factorizations and solves.
    fn workspace(&self) -> Option<Workspace> {
        let scratch = self
            .symbolic
            .factorize_numeric_lu_scratch::<C64>(Par::Seq, Default::default())
            .or(self.symbolic.solve_in_place_scratch::<C64>(1, Par::Seq));
        Some(Workspace { mem: MemBuffer::try_new(scratch).ok()?, numeric: NumericLu::new() })
    }

    /// $Q(\sigma)^{-1} r$, or `None` where $Q(\sigma)$ is singular.
    pub fn solve_at(&self, sigma: C64, r: &[C64]) -> Option<Vec<C64>> {
        let mut ws = self.workspace()?;
        let entries = self.at(sigma);
        let mat = SparseColMatRef::new(self.pattern.as_ref(), &entries);
        let stack = MemStack::new(&mut ws.mem);
        self.symbolic.factorize_numeric_lu(&mut ws.numeric, mat, Par::Seq, stack, Default::default()).ok()?;
        let mut x = r.to_vec();
        self.solve(&mut x, &mut ws);
        x.iter().all(|z| z.re.is_finite() && z.im.is_finite()).then_some(x)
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
    /// one. A Ritz value with no other within [`NEAR`] takes $y$ from its eigenvector
    /// $[y; \theta y]$ of the linearization (one eigendecomposition for the group). Ritz
    /// values within [`EQUAL`] of a cluster's first, $\theta_1$, take the right singular
    /// vectors of $X^H Q(\theta_1) X$ in turn, smallest singular value first: one SVD per
    /// cluster, and an eigenspace of dimension above one gets an orthonormal basis, not
    /// one vector twice (measured on a critically damped chain of 500 bodies, clusters of
    /// 33: backward errors 1e-15 to 1e-13, and all shapes 0.52 -> 0.41 s). A vector that
    /// misses the bound is replaced by the right singular vector of the $(d+1)$-th smallest
    /// singular value of $X^H Q(\theta) X$ at its own $\theta$, where $d$ earlier members
    /// took a Ritz value equal to $\theta$ (within [`EQUAL`]). Near eigenvalues ([`NEAR`])
    /// of different groups whose shapes come out dependent as a set ([`DEPENDENT`]; a
    /// backend that computes a multiple eigenvalue less accurately than [`EQUAL`]) are
    /// solved again as one group.
    /// The groups are independent and solved in parallel (a workspace per thread); each
    /// group's arithmetic is the same on any number of threads, and so are the shapes.
    pub fn shapes(&self, values: &[C64]) -> Option<Vec<DVector<C64>>> {
        let mut links = near_pairs(values, EQUAL);
        let near = near_pairs(values, NEAR);
        let mut shapes: Vec<Option<Vec<C64>>> = vec![None; values.len()];
        let mut group = vec![0; values.len()];
        for _ in 0..2 {
            let mut todo = Vec::new();
            for (g, members) in groups(values.len(), &links).into_iter().enumerate() {
                members.iter().for_each(|&j| group[j] = g);
                if !members.iter().all(|&j| shapes[j].is_some()) {
                    todo.push(members);
                }
            }
            // the groups are independent: solved in parallel, a workspace per thread
            let solved: Vec<Option<Vec<Vec<C64>>>> = todo
                .par_iter()
                .map_init(|| self.workspace(), |ws, members| self.group_shapes(values, members, ws.as_mut()?))
                .collect();
            for (members, found) in todo.iter().zip(solved) {
                for (&j, x) in members.iter().zip(found?) {
                    shapes[j] = Some(x);
                }
            }
            // near eigenvalues of different groups whose shapes came out dependent as a
            // set: one eigenspace found twice over; they are solved again as one group
            // (within a group Rayleigh-Ritz separates the shapes, and dependent ones are
            // the pencil's own: a nearly defective eigenvalue)
            let twice: Vec<(usize, usize)> = groups(values.len(), &near)
                .into_iter()
                .filter(|set| set.iter().any(|&j| group[j] != group[set[0]]))
                .filter(|set| dependent(set.iter().map(|&j| shapes[j].as_deref())))
                .flat_map(|set| set.windows(2).map(|w| (w[0], w[1])).collect::<Vec<_>>())
                .collect();
            if twice.is_empty() {
                return shapes.into_iter().map(|x| x.map(DVector::from_vec)).collect();
            }
            for &(i, j) in &twice {
                shapes[i] = None;
                shapes[j] = None;
            }
            links.extend(twice);
        }
        None
    }

    /// The shapes of the group `members` of `values` (see [`SparsePencil::shapes`]).
    fn group_shapes(&self, values: &[C64], members: &[usize], ws: &mut Workspace) -> Option<Vec<Vec<C64>>> {
        let k = members.len();
        if k > self.n / 4 {
            return None;
        }
        // a lone eigenvalue is its own shift; a group's shift sits off its centre by its
        // diameter, so that the solves amplify all its members alike
        let sigma = if k == 1 {
            values[members[0]]
        } else {
            let centre = members.iter().map(|&j| values[j]).sum::<C64>() / k as f64;
            let diameter = members.iter().map(|&j| (values[j] - centre).norm()).fold(0.0, f64::max) * 2.0;
            centre + C64::new(0.6, 0.8) * diameter.max(EQUAL * centre.norm())
        };
        self.factor(sigma, ws)?;
        let mut basis: Vec<Vec<C64>> = (0..k).map(|c| start(self.n, c)).collect();
        orthonormal(&mut basis)?;
        for _ in 0..STEPS {
            for x in basis.iter_mut() {
                self.solve(x, ws);
            }
            orthonormal(&mut basis)?;
            if let Some(found) = self.ritz(values, members, &basis) {
                return Some(found);
            }
        }
        None
    }

    /// The shapes of the cluster `members` of `values` in the orthonormal `basis` of its
    /// subspace (see [`SparsePencil::shapes`]), each checked against [`BACKWARD_ERROR`].
    fn ritz(&self, values: &[C64], members: &[usize], basis: &[Vec<C64>]) -> Option<Vec<Vec<C64>>> {
        let k = basis.len();
        // X^H (M X) for each of A, B, C: the images by sparse products, the k x k
        // products of the vectors side by side by faer's
        let x = side_by_side(self.n, basis);
        let project = |m: &[f64]| {
            let images: Vec<Vec<C64>> = basis.iter().map(|v| self.times(m, v)).collect();
            let images = side_by_side(self.n, &images);
            let mut p = faer::Mat::<C64>::zeros(k, k);
            faer::linalg::matmul::matmul(
                p.as_mut(),
                faer::Accum::Replace,
                x.adjoint(),
                images.as_ref(),
                C64::new(1.0, 0.0),
                Par::Seq,
            );
            nalgebra::DMatrix::from_fn(k, k, |r, c| p[(r, c)])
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
        let (thetas, vectors) = small_eigen(&linear)?;
        // a Ritz value alone (no other within NEAR) has its y in its eigenvector of the
        // linearization, [y; theta y] (the larger half is taken): one eigendecomposition
        // for the group; Ritz values with near neighbours take singular vectors of the
        // projected pencil, one SVD per cluster
        let alone: Vec<bool> = (0..thetas.len())
            .map(|p| {
                thetas
                    .iter()
                    .enumerate()
                    .all(|(q, t)| q == p || (t - thetas[p]).norm() > NEAR * t.norm().max(thetas[p].norm()))
            })
            .collect();
        let mut ritz: Vec<Option<C64>> = thetas.iter().copied().map(Some).collect();
        let mut chosen: Vec<C64> = Vec::with_capacity(k);
        let mut clusters: Vec<(C64, (Vec<usize>, nalgebra::DMatrix<C64>))> = Vec::new();
        let mut out = Vec::with_capacity(k);
        let combine = |y: &[C64]| {
            let mut x = vec![C64::new(0.0, 0.0); self.n];
            for (col, w) in basis.iter().zip(y) {
                x.iter_mut().zip(col).for_each(|(xi, ci)| *xi += ci * w);
            }
            normalize(&mut x).map(|_| x)
        };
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
            if alone[slot] {
                let half = if lambda.norm() > 1.0 { k } else { 0 };
                let y: Vec<C64> = (0..k).map(|r| vectors[(half + r, slot)]).collect();
                if let Some(x) = combine(&y).filter(|x| self.backward_error(lambda, x) <= BACKWARD_ERROR) {
                    out.push(x);
                    continue;
                }
            }
            // in a cluster, the singular vectors of the projected pencil at its first Ritz
            // value in turn (one SVD, independent shapes); where one of those misses the
            // bound, the (equal + 1)-th smallest singular vector at this Ritz value itself
            let at = match clusters.iter().position(|(e, _)| (e - lambda).norm() <= EQUAL * lambda.norm()) {
                Some(at) => at,
                None => {
                    clusters.push((lambda, null_vectors(&a, &b, &c, lambda)?));
                    clusters.len() - 1
                }
            };
            let (order, v_t) = &mut clusters[at].1;
            let shared = (!order.is_empty()).then(|| order.remove(0)).and_then(|row| combine(&conj_row(v_t, row)));
            let x = match shared.filter(|x| self.backward_error(lambda, x) <= BACKWARD_ERROR) {
                Some(x) => x,
                None => {
                    let (order, v_t) = null_vectors(&a, &b, &c, lambda)?;
                    let x = combine(&conj_row(&v_t, *order.get(equal)?))?;
                    if self.backward_error(lambda, &x) > BACKWARD_ERROR {
                        return None;
                    }
                    x
                }
            };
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

/// The Euclidean norm of `x`.
fn norm(x: &[C64]) -> f64 {
    x.iter().map(|z| z.norm_sqr()).sum::<f64>().sqrt()
}

/// Scales `x` to unit length; `None` if it is zero or not finite.
fn normalize(x: &mut [C64]) -> Option<()> {
    let size = norm(x);
    if !(size.is_finite() && size > 0.0) {
        return None;
    }
    x.iter_mut().for_each(|z| *z /= size);
    Some(())
}

/// The vectors of `basis` (each of `n` entries) as the columns of one matrix.
fn side_by_side(n: usize, basis: &[Vec<C64>]) -> faer::Mat<C64> {
    faer::Mat::<C64>::from_fn(n, basis.len(), |i, j| basis[j][i])
}

/// Orthonormalizes `basis` in place (classical Gram-Schmidt, twice, for the
/// orthogonality to hold to rounding); `None` if a vector has nothing left. The
/// projections are faer's matrix-vector products on the vectors side by side: a group of
/// 33 shapes of a critically damped chain of 500 bodies took 6.6% of `eigen --shapes` in
/// the scalar loop this replaced.
fn orthonormal(basis: &mut [Vec<C64>]) -> Option<()> {
    let k = basis.len();
    let Some(n) = basis.first().map(Vec::len) else { return Some(()) };
    let mut q = side_by_side(n, basis);
    let mut h = faer::Col::<C64>::zeros(k);
    for j in 0..k {
        let (done, rest) = q.as_mut().split_at_col_mut(j);
        let mut x = rest.col_mut(0);
        for _ in 0..2 {
            normalize(x.rb_mut().try_as_col_major_mut()?.as_slice_mut())?;
            if j > 0 {
                let mut h = h.as_mut().subrows_mut(0, j);
                faer::linalg::matmul::matmul(
                    h.rb_mut().as_mat_mut(),
                    faer::Accum::Replace,
                    done.rb().adjoint(),
                    x.rb().as_mat(),
                    C64::new(1.0, 0.0),
                    Par::Seq,
                );
                faer::linalg::matmul::matmul(
                    x.rb_mut().as_mat_mut(),
                    faer::Accum::Add,
                    done.rb(),
                    h.rb().as_mat(),
                    C64::new(-1.0, 0.0),
                    Par::Seq,
                );
            }
        }
        normalize(x.try_as_col_major_mut()?.as_slice_mut())?;
    }
    for (j, v) in basis.iter_mut().enumerate() {
        v.copy_from_slice(q.col(j).try_as_col_major()?.as_slice());
    }
    Some(())
}

/// Sweeps allowed to nalgebra's SVD of a projected pencil (a few dozen suffice; its
/// default is no limit).
const SMALL_ITERATIONS: usize = 10_000;

/// The right singular vectors of the projected pencil $\theta^2 a + \theta b + c$ (rows of
/// $V^H$) and their order by increasing singular value.
fn null_vectors(
    a: &nalgebra::DMatrix<C64>,
    b: &nalgebra::DMatrix<C64>,
    c: &nalgebra::DMatrix<C64>,
    theta: C64,
) -> Option<(Vec<usize>, nalgebra::DMatrix<C64>)> {
    null_space(a * (theta * theta) + b * theta + c)
}

/// The right singular vectors of `q` (rows of $V^H$) and their order by increasing
/// singular value.
fn null_space(q: nalgebra::DMatrix<C64>) -> Option<(Vec<usize>, nalgebra::DMatrix<C64>)> {
    let n = q.ncols();
    let svd = nalgebra::SVD::try_new(q, false, true, f64::EPSILON, SMALL_ITERATIONS)?;
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&p, &q| svd.singular_values[p].total_cmp(&svd.singular_values[q]));
    Some((order, svd.v_t?))
}

/// Whether the `shapes` (all found) are dependent as a set: the smallest singular value
/// of the unit shapes side by side at most [`DEPENDENT`] (the square root of the smallest
/// eigenvalue of their Gram matrix, resolved far below that).
fn dependent<'a>(shapes: impl Iterator<Item = Option<&'a [C64]>>) -> bool {
    let Some(units) = shapes
        .map(|x| {
            let x = x?;
            let size = norm(x);
            Some(x.iter().map(|z| z / size).collect::<Vec<C64>>())
        })
        .collect::<Option<Vec<_>>>()
    else {
        return false;
    };
    let s = units.len();
    let gram =
        nalgebra::DMatrix::from_fn(s, s, |r, c| units[r].iter().zip(&units[c]).map(|(u, v)| u.conj() * v).sum::<C64>());
    gram.symmetric_eigenvalues().min() <= DEPENDENT * DEPENDENT
}

/// Row `r` of $V^H$, conjugated: a right singular vector.
fn conj_row(v_t: &nalgebra::DMatrix<C64>, r: usize) -> Vec<C64> {
    v_t.row(r).iter().map(|z| z.conj()).collect()
}

/// The eigenvalues of a small complex matrix and its right eigenvectors (columns), by
/// faer's QR algorithm: nalgebra's complex Schur form has no exceptional shifts and
/// stalled for 11.6 s on one 14 x 14 projected pencil of a 1000-body chain, where faer
/// takes microseconds. Without faer's deflation window (its `lahqr`, which has an
/// iteration bound): faer's complex QR sorts its window as its real one did before
/// `imita-linalg` bounded the sort in its copy of the real one, a sort that could loop
/// without end. The
/// projections of the critically damped chain of order 2000 have order 132-134, and
/// all its shapes took 2.07-3.06 s against 2.37-3.83 s with the window (five runs each).
fn small_eigen(m: &nalgebra::DMatrix<C64>) -> Option<(Vec<C64>, faer::Mat<C64>)> {
    use faer::linalg::evd::{self, ComputeEigenvectors};
    let n = m.nrows();
    let a = faer::Mat::<C64>::from_fn(n, n, |i, j| m[(i, j)]);
    let mut s = faer::diag::Diag::<C64>::zeros(n);
    let mut u = faer::Mat::<C64>::zeros(n, n);
    let mut params: evd::EvdParams = faer::Auto::<C64>::auto();
    params.schur.blocking_threshold = usize::MAX;
    let mut mem = MemBuffer::new(evd::evd_scratch::<C64>(
        n,
        ComputeEigenvectors::No,
        ComputeEigenvectors::Yes,
        Par::Seq,
        params.into(),
    ));
    let stack = MemStack::new(&mut mem);
    evd::evd_cplx(a.as_ref(), s.as_mut(), None, Some(u.as_mut()), Par::Seq, stack, params.into()).ok()?;
    let values: Vec<C64> = (0..n).map(|i| s[i]).collect();
    let finite = values.iter().all(|z| z.is_finite()) && (0..n).all(|j| (0..n).all(|i| u[(i, j)].is_finite()));
    finite.then_some((values, u))
}

/// $A$, $B$, $C$ of `sys` on the union of their patterns and the diagonal (compressed
/// columns), their entries in the pattern's order.
fn union_pattern(sys: &LinearSystem) -> (SymbolicSparseColMat<usize>, [Vec<f64>; 3]) {
    let n = sys.n();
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
    (SymbolicSparseColMat::new_checked(n, n, col_ptr, None, row_idx), values)
}

/// The pairs `(i, j)` of `values` within `tol` of each other, relative to the larger modulus.
fn near_pairs(values: &[C64], tol: f64) -> Vec<(usize, usize)> {
    let mut by_re: Vec<usize> = (0..values.len()).collect();
    by_re.sort_by(|&a, &b| values[a].re.total_cmp(&values[b].re));
    let mut pairs = Vec::new();
    for (i, &a) in by_re.iter().enumerate() {
        for &b in &by_re[i + 1..] {
            let limit = tol * values[a].norm().max(values[b].norm());
            if values[b].re - values[a].re > limit {
                break;
            }
            if (values[a] - values[b]).norm() <= limit {
                pairs.push((a.min(b), a.max(b)));
            }
        }
    }
    pairs
}

/// The connected sets of `0..n` under `pairs`, each in increasing order.
fn groups(n: usize, pairs: &[(usize, usize)]) -> Vec<Vec<usize>> {
    let mut root: Vec<usize> = (0..n).collect();
    fn find(root: &mut [usize], mut i: usize) -> usize {
        while root[i] != i {
            root[i] = root[root[i]];
            i = root[i];
        }
        i
    }
    for &(a, b) in pairs {
        let (ra, rb) = (find(&mut root, a), find(&mut root, b));
        root[ra.max(rb)] = ra.min(rb);
    }
    let mut groups: std::collections::BTreeMap<usize, Vec<usize>> = Default::default();
    for i in 0..n {
        let r = find(&mut root, i);
        groups.entry(r).or_default().push(i);
    }
    groups.into_values().collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DMatrix;

    /// A chain of `n` masses with cross links every `every` bodies, its parameters
    /// repeating with period `period`: far-apart identical cells give groups of equal
    /// eigenvalues.
    fn periodic_chain(n: usize, every: usize, period: usize) -> LinearSystem {
        let (mut a, mut b, mut c) = (DMatrix::zeros(n, n), DMatrix::zeros(n, n), DMatrix::zeros(n, n));
        let mut link = |i: usize, j: Option<usize>, k: f64, d: f64| {
            c[(i, i)] += k;
            b[(i, i)] += d;
            if let Some(j) = j {
                c[(j, j)] += k;
                b[(j, j)] += d;
                c[(i, j)] -= k;
                c[(j, i)] -= k;
                b[(i, j)] -= d;
                b[(j, i)] -= d;
            }
        };
        for i in 0..n {
            let p = i % period;
            link(i, i.checked_sub(1), 1e4 * (1.0 + (p % 3) as f64), 1.0 + (p % 4) as f64);
            if i >= every && i % every == 0 {
                link(i, Some(i - every), 5e3, 1.0);
            }
        }
        for i in 0..n {
            a[(i, i)] = 1.0 + (i % period % 5) as f64;
        }
        let coordinates = (0..n).map(|i| format!("b{i}.x")).collect();
        LinearSystem { coordinates, mass: a, damping: b, stiffness: c, elements: Vec::new() }
    }

    /// Two uncoupled copies of `sys`: every eigenvalue double, its eigenspace a plane.
    fn twice(sys: &LinearSystem) -> LinearSystem {
        let n = sys.n();
        let double = |m: &DMatrix<f64>| {
            let mut out = DMatrix::zeros(2 * n, 2 * n);
            out.view_mut((0, 0), (n, n)).copy_from(m);
            out.view_mut((n, n), (n, n)).copy_from(m);
            out
        };
        let coordinates = (0..2 * n).map(|i| format!("b{i}.x")).collect();
        let (mass, damping, stiffness) = (double(&sys.mass), double(&sys.damping), double(&sys.stiffness));
        LinearSystem { coordinates, mass, damping, stiffness, elements: Vec::new() }
    }

    /// The projected pencil of one cluster of a 1000-body chain (a triple eigenvalue,
    /// $\lambda^2 + 4.78\,\lambda + 22487 \approx 0$ three times, linearized; column-major):
    /// nalgebra's complex Schur form took seconds on such matrices (11.6 s on a 14 x 14
    /// one); the eigenvalues must come out as the closed form's, three each.
    #[test]
    fn small_eigenvalues_of_a_triple_cluster_do_not_stall() {
        let entries: [(f64, f64); 36] = [
            (0.0, 0.0),
            (0.0, 0.0),
            (0.0, 0.0),
            (-22486.552802125425, -2.0941076891099815e-14),
            (1.6910338046808137e-09, -7.219509138870736e-09),
            (9.575467119954825e-09, -2.4698305349679813e-08),
            (0.0, 0.0),
            (0.0, 0.0),
            (0.0, 0.0),
            (1.694724354411913e-09, 7.2319244490842976e-09),
            (-22486.552802124694, -2.1594160210588163e-13),
            (-3.967575510894083e-09, -1.5060306592426995e-08),
            (0.0, 0.0),
            (0.0, 0.0),
            (0.0, 0.0),
            (9.567714038080025e-09, 2.4689542970035602e-08),
            (-3.9614228124518614e-09, 1.5049886208495323e-08),
            (-22486.552802116126, 2.5713965830884124e-13),
            (1.0, 0.0),
            (0.0, 0.0),
            (0.0, 0.0),
            (-4.783926434556676, 6.168578389644843e-17),
            (3.074239546077979e-11, -6.429603540371538e-13),
            (1.8164143394709215e-10, 1.0267341277584948e-10),
            (0.0, 0.0),
            (1.0, 0.0),
            (0.0, 0.0),
            (3.0741551571086056e-11, 6.425113793215593e-13),
            (-4.783926434518523, -6.757783522525159e-17),
            (7.749825650321797e-11, 1.6356801743812436e-11),
            (0.0, 0.0),
            (0.0, 0.0),
            (1.0, 0.0),
            (1.8163987577378328e-10, -1.0267279532604854e-10),
            (7.750096008806982e-11, -1.635700047561267e-11),
            (-4.783926434717516, -1.2754778801548749e-17),
        ];
        let m = nalgebra::DMatrix::from_iterator(6, 6, entries.iter().map(|&(re, im)| C64::new(re, im)));
        let (values, _) = small_eigen(&m).expect("faer's QR converges");
        assert_eq!(values.len(), 6);
        let (k, c) = (2.2486552802e4, 4.7839264346);
        let root = |sign: f64| C64::new(-c / 2.0, sign * (k - c * c / 4.0).sqrt());
        for sign in [1.0, -1.0] {
            let near = values.iter().filter(|&&z| (z - root(sign)).norm() < 1e-6 * root(sign).norm()).count();
            assert_eq!(near, 3, "three eigenvalues at {}: {values:?}", root(sign));
        }
        let trace: C64 = (0..6).map(|i| m[(i, i)]).sum();
        assert!((values.iter().sum::<C64>() - trace).norm() < 1e-10 * trace.norm());
    }

    #[test]
    fn equal_eigenvalues_get_independent_shapes_by_the_sparse_path() {
        // a periodic chain has eigenvalues equal to 1e-10 (far-apart identical cells);
        // two uncoupled copies of it have every eigenvalue double
        for sys in [periodic_chain(240, 20, 12), twice(&periodic_chain(120, 20, 12))] {
            check_shapes(&sys);
        }
    }

    #[test]
    fn a_fourfold_eigenvalue_gets_four_independent_shapes_by_the_sparse_path() {
        // four uncoupled copies: every eigenvalue fourfold, its eigenspace of dimension 4
        check_shapes(&twice(&twice(&periodic_chain(60, 20, 12))));
    }

    /// Every shape of `sys` from the sparse path, each held to a dense backward error,
    /// and independent shapes for eigenvalues equal to 1e-10.
    fn check_shapes(sys: &LinearSystem) {
        let inv = sys.mass.clone().try_inverse().unwrap();
        let w = LinearSystem::state_matrix(&(&inv * &sys.damping), &(&inv * &sys.stiffness));
        let values: Vec<C64> = w.complex_eigenvalues().iter().copied().filter(|l| l.im >= 0.0).collect();
        let pencil = SparsePencil::of(sys).expect("a sparse pencil at n = 240");
        let shapes = pencil.shapes(&values).expect("every shape within its bound");
        let to_c = |m: &DMatrix<f64>| m.map(|x| C64::new(x, 0.0));
        let (a, b, c) = (to_c(&sys.mass), to_c(&sys.damping), to_c(&sys.stiffness));
        for (l, x) in values.iter().zip(&shapes) {
            let size = l.norm_sqr() * sys.mass.norm() + l.norm() * sys.damping.norm() + sys.stiffness.norm();
            let eta = ((&a * (l * l) + &b * *l + &c) * x).norm() / (size * x.norm());
            assert!(eta <= 1e-10, "shape of {l}: dense backward error {eta:.2e}");
        }
        // eigenvalues equal to 1e-10 (found here, not by the code under test) have
        // independent shapes
        let mut pairs = 0;
        for i in 0..values.len() {
            for j in i + 1..values.len() {
                if (values[i] - values[j]).norm() <= 1e-10 * values[i].norm() {
                    pairs += 1;
                    let (u, v) = (&shapes[i], &shapes[j]);
                    let cos = u.dotc(v).norm() / (u.norm() * v.norm());
                    assert!(cos < 1.0 - 1e-6, "{} and {}: one shape twice (cos {cos})", values[i], values[j]);
                }
            }
        }
        assert!(pairs > 0, "the chain has equal eigenvalues");
        // and the shapes of each set of equal eigenvalues are independent as a set: the
        // smallest singular value of their unit vectors side by side is far from zero
        let links: Vec<(usize, usize)> = (0..values.len())
            .flat_map(|i| (i + 1..values.len()).map(move |j| (i, j)))
            .filter(|&(i, j)| (values[i] - values[j]).norm() <= 1e-10 * values[i].norm())
            .collect();
        for set in groups(values.len(), &links).into_iter().filter(|s| s.len() > 1) {
            let side = DMatrix::from_fn(sys.n(), set.len(), |r, c| shapes[set[c]][r] / shapes[set[c]].norm());
            let smallest = side.singular_values().min();
            assert!(
                smallest > 1e-3,
                "{} equal eigenvalues near {}: shapes nearly dependent ({smallest:.1e})",
                set.len(),
                values[set[0]]
            );
        }
    }
}
