//! Assembly of the linear part: inertia `A`, damping `B`, stiffness `C`,
//! so that the free motion obeys
//!
//! $$ A \ddot q + B \dot q + C q = f(t). $$
//!
//! A body's coordinates are its translation $t$ and small rotation $\theta$;
//! a point at offset $r$ from the centre of mass moves by $u = t + \theta \times r$.
//! A link with per-axis stiffness $K = \mathrm{diag}(k_x, k_y, k_z)$ and
//! relative attachment displacement $\Delta u = J q$ adds $J^T K J$ to $C$
//! (likewise for damping). A nonlinear law adds its slope at zero deformation.
//!
//! The per-link terms are kept as [`Element`]s, so that quadratic forms
//! $x^T C x = \sum_l (J_l x)^T K_l (J_l x)$ can be evaluated without the
//! cancellation that the assembled matrix suffers when a stiffness of 1e9 sits
//! beside one of 1.

use crate::envelope::EnvelopeCholesky;
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

use crate::error::AnalysisError;
use crate::linalg::C64;
use crate::model::{End, Model, Structure};

/// One link's contribution: its Jacobian (relative attachment displacement per
/// coordinate) and its per-axis linear coefficients.
#[derive(Debug, Clone)]
pub struct Element {
    /// The link's name.
    pub name: String,
    /// Sparse Jacobian: `(axis, coordinate, value)`; `dz_axis = sum value * q_coordinate`.
    pub jacobian: Vec<(usize, usize, f64)>,
    /// Linear stiffness per global axis, law slopes included.
    pub stiffness: Vector3<f64>,
    /// Linear damping per global axis, law slopes included.
    pub damping: Vector3<f64>,
}

impl Element {
    /// The relative displacement `J x` (three axes).
    pub fn deformation<T>(&self, x: &DVector<T>) -> [T; 3]
    where
        T: nalgebra::ComplexField<RealField = f64> + Copy,
    {
        let mut z = [T::zero(); 3];
        for &(a, c, v) in &self.jacobian {
            z[a] += x[c] * T::from_real(v);
        }
        z
    }
}

/// The assembled linear part of a model.
#[derive(Debug, Clone)]
pub struct LinearSystem {
    /// Coordinate names, `<body>.<dof>`.
    pub coordinates: Vec<String>,
    /// Inertia matrix `A` (symmetric positive definite).
    pub mass: DMatrix<f64>,
    /// Damping matrix `B` (symmetric).
    pub damping: DMatrix<f64>,
    /// Stiffness matrix `C` (symmetric).
    pub stiffness: DMatrix<f64>,
    /// Per-link terms of `B` and `C`.
    pub elements: Vec<Element>,
}

/// The map from a body's coordinates to the displacement of a point at offset
/// `r` from its centre of mass: a `dim x ndof` matrix, `u = G q_body`.
pub fn point_map(structure: Structure, r: &Vector3<f64>) -> DMatrix<f64> {
    match structure {
        Structure::Chain => DMatrix::from_element(1, 1, 1.0),
        Structure::Planar => DMatrix::from_row_slice(2, 3, &[1.0, 0.0, -r.y, 0.0, 1.0, r.x]),
        Structure::Spatial => {
            // u = t + theta x r = t - [r]x theta
            #[rustfmt::skip]
            let g = DMatrix::from_row_slice(3, 6, &[
                1.0, 0.0, 0.0, 0.0, r.z, -r.y,
                0.0, 1.0, 0.0, -r.z, 0.0, r.x,
                0.0, 0.0, 1.0, r.y, -r.x, 0.0,
            ]);
            g
        }
    }
}

/// The sparse Jacobian of link `l`: relative displacement of its attachment point.
pub fn link_jacobian(model: &Model, l: usize) -> Vec<(usize, usize, f64)> {
    let link = &model.links[l];
    let s = model.structure;
    let mut out = Vec::new();
    let mut add = |body: usize, sign: f64| {
        let g = point_map(s, &(link.at - model.bodies[body].position));
        for a in 0..s.dim() {
            for d in 0..s.ndof() {
                let v = g[(a, d)];
                if v != 0.0 {
                    out.push((a, model.coordinate(body, d), sign * v));
                }
            }
        }
    };
    add(link.first, 1.0);
    if let End::Body(b) = link.second {
        add(b, -1.0);
    }
    out
}

fn body_mass(structure: Structure, mass: f64, inertia: &Matrix3<f64>) -> DMatrix<f64> {
    match structure {
        Structure::Chain => DMatrix::from_element(1, 1, mass),
        Structure::Planar => DMatrix::from_diagonal(&DVector::from_vec(vec![mass, mass, inertia[(2, 2)]])),
        Structure::Spatial => {
            let mut m = DMatrix::zeros(6, 6);
            for i in 0..3 {
                m[(i, i)] = mass;
                for j in 0..3 {
                    m[(3 + i, 3 + j)] = inertia[(i, j)];
                }
            }
            m
        }
    }
}

/// Assemble `A`, `B`, `C` of the model's linear part.
pub fn assemble(model: &Model) -> Result<LinearSystem, AnalysisError> {
    let s = model.structure;
    let n = model.n();
    let nd = s.ndof();
    let mut mass = DMatrix::zeros(n, n);
    for (i, b) in model.bodies.iter().enumerate() {
        let m = body_mass(s, b.mass, &b.inertia);
        mass.view_mut((i * nd, i * nd), (nd, nd)).copy_from(&m);
    }
    let mut elements = Vec::new();
    for (l, link) in model.links.iter().enumerate() {
        let mut k = link.stiffness;
        let mut c = link.damping;
        if let Some(law) = &link.characteristic {
            k[law.axis] += law.law.slope_at_zero();
        }
        if let Some(law) = &link.damping_characteristic {
            c[law.axis] += law.law.slope_at_zero();
        }
        elements.push(Element { name: link.name.clone(), jacobian: link_jacobian(model, l), stiffness: k, damping: c });
    }
    let mut damping = DMatrix::zeros(n, n);
    let mut stiffness = DMatrix::zeros(n, n);
    for e in &elements {
        for &(a, i, vi) in &e.jacobian {
            for &(b, j, vj) in &e.jacobian {
                if a == b {
                    stiffness[(i, j)] += e.stiffness[a] * vi * vj;
                    damping[(i, j)] += e.damping[a] * vi * vj;
                }
            }
        }
    }
    if EnvelopeCholesky::new(&mass).is_none() {
        return Err(AnalysisError::Singular { what: "the mass matrix is not positive definite".into() });
    }
    Ok(LinearSystem { coordinates: model.coordinates(), mass, damping, stiffness, elements })
}

impl LinearSystem {
    /// Degrees of freedom.
    pub fn n(&self) -> usize {
        self.coordinates.len()
    }

    /// Whether every mode of $A \ddot q + B \dot q + C q = 0$ is certainly damped, decay
    /// rate over modulus $\mu / |\lambda| >$ `ratio`, shown without an eigen analysis; `false`
    /// means "not shown" (an undamped coordinate, a rigid-body mode, or simply a case the
    /// argument does not reach), not "unstable".
    ///
    /// For an eigenpair $(\lambda, \varphi)$, $|\varphi| = 1$, the Rayleigh quotients
    /// $a = \varphi^* A \varphi$, $b = \varphi^* B \varphi$, $c = \varphi^* C \varphi$ are real and
    /// $a \lambda^2 + b \lambda + c = 0$. With $a, b, c > 0$ both roots have a negative real
    /// part: real ones ($\mu / |\lambda| = 1$), or a pair with $\mu = b / 2a$,
    /// $|\lambda| = \sqrt{c / a}$, so
    ///
    /// $$\frac{\mu}{|\lambda|} \ge \min\Big(1, \frac{\lambda_{\min}(B)}{2 \sqrt{\lambda_{\max}(A)\, \lambda_{\max}(C)}}\Big).$$
    ///
    /// The maxima are bounded by the matrices' infinity norms, and $\lambda_{\min}(B) > \sigma$ is
    /// shown by a Cholesky factor of $B - \sigma I$; $A$ and $C$ by their own, each shifted by
    /// $4 (n + 1) \varepsilon \|\cdot\|_\infty$ against rounding. Three Cholesky factors of order
    /// $n$: at $n = 500$ a few milliseconds, where the eigenvalues of the state matrix of
    /// order $2n$ take a third of a second.
    pub fn damped_by_energy(&self, ratio: f64) -> bool {
        let n = self.n();
        let (a, b, c) = (&self.mass, &self.damping, &self.stiffness);
        let square = |m: &DMatrix<f64>| m.nrows() == n && m.ncols() == n;
        if n == 0 || !(square(a) && square(b) && square(c)) {
            return false;
        }
        let inf_norm =
            |m: &DMatrix<f64>| m.row_iter().map(|r| r.iter().map(|x| x.abs()).sum::<f64>()).fold(0.0, f64::max);
        let symmetric = |m: &DMatrix<f64>| {
            let tol = 8.0 * f64::EPSILON * inf_norm(m);
            (0..n).all(|i| (0..i).all(|j| (m[(i, j)] - m[(j, i)]).abs() <= tol))
        };
        if !(symmetric(a) && symmetric(b) && symmetric(c)) {
            return false;
        }
        let rounding = |norm: f64| 4.0 * (n as f64 + 1.0) * f64::EPSILON * norm;
        let definite_beyond = |m: &DMatrix<f64>, sigma: f64| {
            let shifted = m - DMatrix::<f64>::identity(n, n) * sigma;
            EnvelopeCholesky::new(&shifted).is_some()
        };
        let (na, nb, nc) = (inf_norm(a), inf_norm(b), inf_norm(c));
        if !(na.is_finite() && nb.is_finite() && nc.is_finite() && na > 0.0 && nc > 0.0) {
            return false;
        }
        let sigma = 2.0 * ratio * (na * nc).sqrt() + rounding(nb);
        definite_beyond(a, rounding(na)) && definite_beyond(c, rounding(nc)) && definite_beyond(b, sigma)
    }

    /// $x^T C x$ (no conjugation) summed link by link.
    pub fn stiffness_form(&self, x: &DVector<C64>) -> C64 {
        self.elements
            .iter()
            .map(|e| {
                let z = e.deformation(x);
                (0..3).map(|a| z[a] * z[a] * e.stiffness[a]).sum::<C64>()
            })
            .sum()
    }

    /// $x^T B x$ (no conjugation) summed link by link.
    pub fn damping_form(&self, x: &DVector<C64>) -> C64 {
        self.elements
            .iter()
            .map(|e| {
                let z = e.deformation(x);
                (0..3).map(|a| z[a] * z[a] * e.damping[a]).sum::<C64>()
            })
            .sum()
    }

    /// $x^T A x$ (no conjugation): with $x = u + i w$ and $A$ real symmetric,
    /// $u^T A u - w^T A w + 2 i\, u^T A w$, by two real products (no complex copy of $A$,
    /// which made this the costliest step of a refined eigen analysis at order 1000).
    pub fn mass_form(&self, x: &DVector<C64>) -> C64 {
        let u = x.map(|z| z.re);
        let w = x.map(|z| z.im);
        let (au, aw) = (&self.mass * &u, &self.mass * &w);
        C64::new(u.dot(&au) - w.dot(&aw), u.dot(&aw) + w.dot(&au))
    }

    /// Eigenvalues and eigenvectors of the state matrix $W$ (order 2n, on the
    /// state $z = (\dot q, q)$), balanced before the decomposition; the vectors
    /// are returned for the unbalanced $W$.
    pub fn state_eigen(&self, linalg: &dyn crate::linalg::DenseLinalg) -> Result<crate::linalg::Eigen, AnalysisError> {
        let (w, d) = self.balanced_state_matrix(linalg)?;
        let mut e = linalg.eigen(&w)?;
        for (i, mut row) in e.vectors.row_iter_mut().enumerate() {
            row *= C64::new(d[i], 0.0);
        }
        Ok(e)
    }

    /// The state matrix balanced ([`crate::linalg::balance`]) and the balancing diagonal
    /// `d`: an eigenvector `y` of the balanced matrix is `d .* y` for $W$. The QR
    /// algorithm's error in an eigenvalue of it is about $\varepsilon \|W_b\|_F$ times
    /// the eigenvalue's condition, which decides whether a Rayleigh refinement (it needs
    /// the vectors) would change digits.
    pub fn balanced_state_matrix(
        &self,
        linalg: &dyn crate::linalg::DenseLinalg,
    ) -> Result<(DMatrix<f64>, nalgebra::DVector<f64>), AnalysisError> {
        let mut w = match self.mass_factor() {
            // the top blocks solved where they lie: no copies of A^-1 B and A^-1 C (at
            // order 1000 two 8 MB matrices written and read once more)
            Some(f) => Self::state_matrix_by(self.n(), |j, top_b, top_c| {
                top_b.copy_from_slice(self.damping.column(j).as_slice());
                top_c.copy_from_slice(self.stiffness.column(j).as_slice());
                f.solve_in_place(top_b);
                f.solve_in_place(top_c);
            }),
            None => Self::state_matrix(
                &linalg.solve_spd(&self.mass, &self.damping)?,
                &linalg.solve_spd(&self.mass, &self.stiffness)?,
            ),
        };
        let d = crate::linalg::balance(&mut w);
        Ok((w, d))
    }

    /// The mass matrix's [`EnvelopeCholesky`] factor where its envelope is narrow (a
    /// lumped or banded mass), else `None` (the dense backend's Cholesky solve then).
    fn mass_factor(&self) -> Option<EnvelopeCholesky> {
        EnvelopeCholesky::narrow(&self.mass).then(|| EnvelopeCholesky::new(&self.mass)).flatten()
    }

    /// $A^{-1} B$ for the mass matrix $A$: by its [`EnvelopeCholesky`] factor where the
    /// envelope is narrow (a lumped or banded mass: $O(n |E|)$ for $n$ columns), else by
    /// the dense backend's Cholesky solve.
    pub fn mass_solve(
        &self,
        b: &DMatrix<f64>,
        linalg: &dyn crate::linalg::DenseLinalg,
    ) -> Result<DMatrix<f64>, AnalysisError> {
        match self.mass_factor() {
            Some(f) => Ok(f.solve(b)),
            None => linalg.solve_spd(&self.mass, b),
        }
    }

    /// The state matrix $W = \begin{bmatrix} -A^{-1}B & -A^{-1}C \\ I & 0 \end{bmatrix}$ of order 2n,
    /// acting on $z = (\dot q, q)$, given $A^{-1}B$ and $A^{-1}C$.
    pub fn state_matrix(a_inv_b: &DMatrix<f64>, a_inv_c: &DMatrix<f64>) -> DMatrix<f64> {
        Self::state_matrix_by(a_inv_b.nrows(), |j, top_b, top_c| {
            top_b.copy_from_slice(a_inv_b.column(j).as_slice());
            top_c.copy_from_slice(a_inv_c.column(j).as_slice());
        })
    }

    /// The state matrix of order 2n with `fill(j, b, c)` writing column `j` of
    /// $A^{-1}B$ into `b` and of $A^{-1}C$ into `c` (the top halves of columns `j` and
    /// `n + j`, negated here), column by column without temporaries.
    fn state_matrix_by(n: usize, mut fill: impl FnMut(usize, &mut [f64], &mut [f64])) -> DMatrix<f64> {
        let mut w = DMatrix::zeros(2 * n, 2 * n);
        let storage = w.as_mut_slice();
        for j in 0..n {
            let (left, right) = storage.split_at_mut(2 * n * (n + j));
            let (top_b, top_c) = (&mut left[2 * n * j..2 * n * j + n], &mut right[..n]);
            fill(j, top_b, top_c);
            top_b.iter_mut().chain(top_c.iter_mut()).for_each(|x| *x = -*x);
            left[2 * n * j + n + j] = 1.0;
        }
        w
    }
}
