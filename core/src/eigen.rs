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

/// Below this fraction of the largest `|lambda|` an eigenvalue is a free
/// rigid-body mode and is reported as exactly zero. A rigid mode is a defective
/// zero eigenvalue of `W`, which double precision only resolves to about
/// `sqrt(eps)` of the spectrum's scale.
pub const RIGID_FRACTION: f64 = 1e-8;

/// Modes of the eigenvalues `(lambda, shape)` (one per pair, `Im >= 0`):
/// rigid ones snapped to zero, sorted by `nu` then `mu`.
pub fn modes_from(eigen: Vec<(C64, Option<DVector<C64>>)>) -> Vec<Mode> {
    let scale = eigen.iter().map(|(l, _)| l.norm()).fold(0.0, f64::max);
    let mut modes: Vec<Mode> = eigen
        .into_iter()
        .map(|(l, x)| {
            let l = if l.norm() <= RIGID_FRACTION * scale { C64::new(0.0, 0.0) } else { l };
            Mode::from_eigenvalue(l, x.as_ref())
        })
        .collect();
    sort_modes(&mut modes);
    modes
}
