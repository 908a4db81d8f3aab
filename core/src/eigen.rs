//! The eigen analysis problem: eigenvalues $\lambda = -\mu \pm i\nu$ of the
//! state matrix $W$ of the linear part, i.e. the roots of
//! $\det(\lambda^2 A + \lambda B + C) = 0$.

use nalgebra::DVector;

use crate::assemble::LinearSystem;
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
