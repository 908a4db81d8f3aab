//! The equations of motion of a model, in the form every transient method uses:
//!
//! $$ A \ddot q + B \dot q + C q = \sum_k f_k(t) - \sum_i J_i^T \big(F_i(a_i) - s_i a_i\big) $$
//!
//! where $B$, $C$ hold the linear part (law slopes $s_i$ at zero included), $f_k$
//! are the excitation forces (kinematic ones as $J^T(k u_g + b \dot u_g)$), and
//! each nonlinear law $F_i$ acts on its argument $a_i$: the deformation
//! $z = J q - u_g(t)$ or its rate. Every excitation is reduced to a
//! polyharmonic series; a random one becomes a seeded realization of
//! `terms` harmonics with random phases (amplitudes $\sqrt{4 S(\omega_k)\Delta\omega}$
//! for the two-sided density $S$).

use std::f64::consts::PI;
use std::sync::Arc;

use nalgebra::{DMatrix, DVector};
use rand::{Rng, SeedableRng};

use crate::assemble::LinearSystem;
use crate::error::AnalysisError;
use crate::model::{End, Model, Target};
use crate::traits::{Impact, Link};

/// One harmonic `amplitude cos(frequency t + phase)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Harmonic {
    /// Amplitude.
    pub amplitude: f64,
    /// Angular frequency (rad/s).
    pub frequency: f64,
    /// Phase (rad).
    pub phase: f64,
}

/// A force pattern times a polyharmonic signal.
#[derive(Debug, Clone)]
pub struct Forcing {
    /// The excitation's name.
    pub name: String,
    /// Generalized force per unit signal.
    pub pattern: DVector<f64>,
    /// The signal.
    pub harmonics: Vec<Harmonic>,
}

/// A moving ground end: `u_g(t) = sum a cos(w t + phi)` along one axis of a ground link.
#[derive(Debug, Clone)]
pub struct GroundMotion {
    /// The excitation's name.
    pub name: String,
    /// The link.
    pub link: usize,
    /// The axis.
    pub axis: usize,
    /// The signal.
    pub harmonics: Vec<Harmonic>,
}

/// A nonlinear law acting on one link axis.
#[derive(Debug, Clone)]
pub struct LawTerm {
    /// The link.
    pub link: usize,
    /// The axis.
    pub axis: usize,
    /// The Jacobian row of that axis: `(coordinate, value)`.
    pub row: Vec<(usize, f64)>,
    /// Index into [`Dynamics::grounds`] of the motion of this link's ground end along this axis.
    pub ground: Option<usize>,
    /// The law.
    pub law: Arc<dyn Link>,
    /// Its slope at zero, already in the linear part.
    pub slope0: f64,
    /// Whether the argument is the deformation rate (a dissipative law).
    pub on_rate: bool,
}

/// An impact law on one link axis.
#[derive(Debug, Clone)]
pub struct ImpactTerm {
    /// The link.
    pub link: usize,
    /// The axis.
    pub axis: usize,
    /// The Jacobian row.
    pub row: Vec<(usize, f64)>,
    /// The ground motion of this link's ground end, if any.
    pub ground: Option<usize>,
    /// Nominal gap and restitution.
    pub impact: Impact,
    /// `row A^-1 row^T`: the inverse effective mass.
    pub inverse_mass: f64,
}

/// The equations of motion.
#[derive(Debug, Clone)]
pub struct Dynamics {
    /// Degrees of freedom.
    pub n: usize,
    /// The linear part.
    pub system: LinearSystem,
    /// `A^-1`.
    pub mass_inv: DMatrix<f64>,
    /// Forces on bodies.
    pub forcings: Vec<Forcing>,
    /// Ground motions.
    pub grounds: Vec<GroundMotion>,
    /// Nonlinear laws (elastic and dissipative).
    pub laws: Vec<LawTerm>,
    /// Impacts.
    pub impacts: Vec<ImpactTerm>,
    /// Initial displacements.
    pub q0: DVector<f64>,
    /// Initial velocities.
    pub v0: DVector<f64>,
}

fn row_of(system: &LinearSystem, link: usize, axis: usize) -> Vec<(usize, f64)> {
    system.elements[link].jacobian.iter().filter(|(a, _, _)| *a == axis).map(|&(_, c, v)| (c, v)).collect()
}

/// Realize a random excitation as `terms` harmonics with seeded random phases.
pub fn realize(
    law: &dyn crate::traits::Excitation,
    terms: usize,
    rng: &mut impl Rng,
) -> Result<Vec<Harmonic>, AnalysisError> {
    let (lo, hi) = law.band().ok_or_else(|| AnalysisError::Unsupported {
        method: "transient".into(),
        reason: format!("a `{}` excitation has no finite band to realize as a polyharmonic series", law.kind()),
    })?;
    let dw = (hi - lo) / terms as f64;
    let mut out = Vec::with_capacity(terms);
    for k in 0..terms {
        let w = lo + (k as f64 + 0.5) * dw;
        let s = law.spectral_density(w).unwrap_or(0.0);
        out.push(Harmonic { amplitude: (4.0 * s * dw).sqrt(), frequency: w, phase: rng.random_range(0.0..2.0 * PI) });
    }
    Ok(out)
}

impl Dynamics {
    /// The equations of motion of `model`; random excitations are realized with
    /// `terms` harmonics from `seed` (excitations sharing a source share one realization).
    pub fn new(model: &Model, system: LinearSystem, seed: u64, terms: usize) -> Result<Dynamics, AnalysisError> {
        let n = system.n();
        let mass_inv = nalgebra::Cholesky::new(system.mass.clone())
            .ok_or_else(|| AnalysisError::Singular { what: "the mass matrix is not positive definite".into() })?
            .inverse();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut sources: Vec<(String, Vec<Harmonic>)> = Vec::new();
        let mut forcings = Vec::new();
        let mut grounds: Vec<GroundMotion> = Vec::new();
        for e in &model.excitations {
            let harmonics = if let Some(h) = e.law.harmonics() {
                h.into_iter().map(|(amplitude, frequency, phase)| Harmonic { amplitude, frequency, phase }).collect()
            } else {
                let base = match e.source.as_ref().and_then(|s| sources.iter().find(|(n, _)| n == s)) {
                    Some((_, h)) => h.clone(),
                    None => {
                        let h = realize(e.law.as_ref(), terms, &mut rng)?;
                        if let Some(s) = &e.source {
                            sources.push((s.clone(), h.clone()));
                        }
                        h
                    }
                };
                // shifted by the delay, scaled: x(t - delay) * scale
                base.iter()
                    .map(|h| Harmonic { amplitude: h.amplitude * e.scale, frequency: h.frequency, phase: h.phase - h.frequency * e.delay })
                    .collect()
            };
            match e.target {
                Target::Body { body, dof } => {
                    let mut pattern = DVector::zeros(n);
                    pattern[model.coordinate(body, dof)] = 1.0;
                    forcings.push(Forcing { name: e.name.clone(), pattern, harmonics });
                }
                Target::Ground { link, axis } => {
                    grounds.push(GroundMotion { name: e.name.clone(), link, axis, harmonics });
                }
            }
        }
        let ground_of = |link: usize, axis: usize| grounds.iter().position(|g| g.link == link && g.axis == axis);
        let mut laws = Vec::new();
        let mut impacts = Vec::new();
        for (l, link) in model.links.iter().enumerate() {
            for (law, on_rate) in [(&link.characteristic, false), (&link.damping_characteristic, true)] {
                let Some(law) = law else { continue };
                let row = row_of(&system, l, law.axis);
                let ground = if link.second == End::Ground { ground_of(l, law.axis) } else { None };
                if let Some(impact) = law.law.impact() {
                    if on_rate {
                        return Err(AnalysisError::Unsupported { method: "transient".into(), reason: format!("link {}: an impact law acts on deformation, not on its rate", link.name) });
                    }
                    let inverse_mass = row.iter().map(|&(i, a)| row.iter().map(|&(j, b)| a * mass_inv[(i, j)] * b).sum::<f64>()).sum();
                    impacts.push(ImpactTerm { link: l, axis: law.axis, row, ground, impact, inverse_mass });
                } else {
                    laws.push(LawTerm { link: l, axis: law.axis, row, ground, law: law.law.clone(), slope0: law.law.slope_at_zero(), on_rate });
                }
            }
        }
        let mut q0 = DVector::zeros(n);
        let mut v0 = DVector::zeros(n);
        for &(i, x) in &model.initial.displacement {
            q0[i] = x;
        }
        for &(i, x) in &model.initial.velocity {
            v0[i] = x;
        }
        Ok(Dynamics { n, system, mass_inv, forcings, grounds, laws, impacts, q0, v0 })
    }

    /// Ground motion `(u, du/dt, d2u/dt2)` of ground `g` at `t`.
    pub fn ground(&self, g: usize, t: f64) -> (f64, f64, f64) {
        let mut out = (0.0, 0.0, 0.0);
        for h in &self.grounds[g].harmonics {
            let (s, c) = (h.frequency * t + h.phase).sin_cos();
            out.0 += h.amplitude * c;
            out.1 -= h.amplitude * h.frequency * s;
            out.2 -= h.amplitude * h.frequency * h.frequency * c;
        }
        out
    }

    fn dot(row: &[(usize, f64)], x: &DVector<f64>) -> f64 {
        row.iter().map(|&(i, a)| a * x[i]).sum()
    }

    /// Deformation and its rate along a law's or impact's row, ground motion included.
    pub fn deformation(&self, row: &[(usize, f64)], ground: Option<usize>, t: f64, q: &DVector<f64>, v: &DVector<f64>) -> (f64, f64) {
        let (ug, vg, _) = ground.map(|g| self.ground(g, t)).unwrap_or_default();
        (Self::dot(row, q) - ug, Self::dot(row, v) - vg)
    }

    /// The argument of law `i` (deformation, or its rate for a dissipative law).
    pub fn law_argument(&self, i: usize, t: f64, q: &DVector<f64>, v: &DVector<f64>) -> f64 {
        let l = &self.laws[i];
        let (z, zd) = self.deformation(&l.row, l.ground, t, q, v);
        if l.on_rate {
            zd
        } else {
            z
        }
    }

    /// The generalized force on the bodies, inertia excluded: `A qdd = force(t, q, v)`.
    pub fn force(&self, t: f64, q: &DVector<f64>, v: &DVector<f64>) -> DVector<f64> {
        let sys = &self.system;
        let mut f = -(&sys.damping * v) - (&sys.stiffness * q);
        for fo in &self.forcings {
            let s: f64 = fo.harmonics.iter().map(|h| h.amplitude * (h.frequency * t + h.phase).cos()).sum();
            f.axpy(s, &fo.pattern, 1.0);
        }
        for (g, gm) in self.grounds.iter().enumerate() {
            let (u, ud, _) = self.ground(g, t);
            let e = &sys.elements[gm.link];
            let p = e.stiffness[gm.axis] * u + e.damping[gm.axis] * ud;
            for &(a, c, val) in &e.jacobian {
                if a == gm.axis {
                    f[c] += val * p;
                }
            }
        }
        for (i, l) in self.laws.iter().enumerate() {
            let x = self.law_argument(i, t, q, v);
            let residual = l.law.force(x) - l.slope0 * x;
            for &(c, a) in &l.row {
                f[c] -= a * residual;
            }
        }
        f
    }

    /// Accelerations `A^-1 force`.
    pub fn acceleration(&self, t: f64, q: &DVector<f64>, v: &DVector<f64>) -> DVector<f64> {
        &self.mass_inv * self.force(t, q, v)
    }

    /// Every excitation frequency, for step-size choices.
    pub fn frequencies(&self) -> impl Iterator<Item = f64> + '_ {
        self.forcings.iter().flat_map(|f| f.harmonics.iter()).chain(self.grounds.iter().flat_map(|g| g.harmonics.iter())).map(|h| h.frequency)
    }
}
