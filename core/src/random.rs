//! The stationary random problem: the dispersion (covariance) of the
//! generalized coordinates and the rms of outputs under stationary and
//! stationarily bonded random excitations.
//!
//! Each random excitation `k` enters as a generalized force
//! $b_k(\omega)\,\xi_k(t)$ with $b_k = p_k + i\omega\, r_k$ (a kinematic one
//! through a ground link's stiffness $p_k = J^T k$ and damping $r_k = J^T b$), and
//! $\xi_k(t) = s_k\,\xi_{src}(t - d_k)$: excitations that share a source are one
//! process, scaled and delayed. The methods compute
//! $$ D_{qq} = \int_{-\infty}^{\infty} H(i\omega)\, S_{ff}(\omega)\, H(i\omega)^* d\omega,
//! \quad H(i\omega) = (C - \omega^2 A + i\omega B)^{-1}. $$

use std::sync::Arc;

use nalgebra::{DMatrix, DVector};

use crate::assemble::LinearSystem;
use crate::error::AnalysisError;
use crate::model::{Model, OutputKind, OutputOf, Target};
use crate::traits::{Excitation, Features, MethodKind, Problem};

/// One random excitation as it enters the equations.
#[derive(Debug, Clone)]
pub struct RandomInput {
    /// The excitation's name.
    pub name: String,
    /// Generalized force per unit process value.
    pub pattern: DVector<f64>,
    /// Generalized force per unit process rate (kinematic inputs through a damper).
    pub rate_pattern: DVector<f64>,
    /// The law of its source.
    pub law: Arc<dyn Excitation>,
    /// Index of its source (excitations without `source` each have their own).
    pub source: usize,
    /// Delay (s) behind the source.
    pub delay: f64,
    /// Scale.
    pub scale: f64,
}

/// A stationary random problem.
#[derive(Debug, Clone)]
pub struct RandomProblem {
    /// The model.
    pub model: Model,
    /// Its linear part.
    pub system: LinearSystem,
    /// The random inputs.
    pub inputs: Vec<RandomInput>,
    /// Number of independent sources.
    pub sources: usize,
    /// Deterministic excitations left out (they add a mean response, not a random one).
    pub ignored: Vec<String>,
    /// Relative tolerance of the method's quadrature.
    pub tolerance: f64,
    /// Statistical linearization stops when no dispersion changes by more than this (percent).
    pub tolerance_percent: f64,
    /// Monte Carlo: realizations (the least number, with `confidence_percent`).
    pub samples: usize,
    /// Monte Carlo: go on until the 95% interval of every variance is within this
    /// percentage of it; `None` runs exactly `samples` realizations.
    pub confidence_percent: Option<f64>,
    /// Monte Carlo: harmonics per random source and realization.
    pub terms: usize,
    /// Seed of every random choice.
    pub seed: u64,
    /// Lags (s, >= 0) at which the correlation functions `K_qq(tau)` are wanted.
    pub tau: Vec<f64>,
    /// Whether the system is a linearization of the model (set by statistical
    /// linearization for its inner linear steps): linear methods then accept
    /// the model's nonlinear links, which the system already represents.
    pub linearized: bool,
    /// Called with the fraction done while a long analysis goes on.
    pub progress: Option<crate::transient::Progress>,
}

impl Problem for RandomProblem {
    type Solution = RandomSolution;
    const KIND: MethodKind = MethodKind::Random;
    fn features(&self) -> Features {
        Features {
            n: self.system.n(),
            n_h: self.inputs.len(),
            n_p: self.model.outputs.len(),
            n_nonlinear: self.model.features().n_nonlinear,
        }
    }
}

/// The stationary response.
#[derive(Debug, Clone)]
pub struct RandomSolution {
    /// The method.
    pub method: String,
    /// Covariance of the coordinates about their mean, `n x n`.
    pub dispersion: DMatrix<f64>,
    /// The mean of the coordinates, where a method computes one that is not zero (an
    /// asymmetric characteristic under zero-mean excitation: a one-sided stop, a
    /// preloaded spring); `None` is a zero mean.
    pub mean: Option<DVector<f64>>,
    /// Half-width of the 95% confidence interval of each mean (Monte Carlo).
    pub mean_confidence: Option<DVector<f64>>,
    /// Covariance of the velocities, when the method computes it.
    pub velocity_dispersion: Option<DMatrix<f64>>,
    /// Iterations (statistical linearization); 1 otherwise.
    pub iterations: usize,
    /// Half-width of the 95% confidence interval of each dispersion entry (Monte Carlo).
    pub confidence: Option<DMatrix<f64>>,
    /// `K_qq(tau) = E[q(t + tau) q(t)^T]` at the problem's lags.
    pub correlation: Vec<DMatrix<f64>>,
    /// Where the method solves the Lyapunov equation $F X + X F^T + G Q G^T = 0$ of the
    /// system augmented with its excitations' shaping filters (and, for statistical
    /// linearization, its last linear step's): an estimate of its relative residual
    /// $\|F X + X F^T + G Q G^T\|_F / (2 \|F\|_F \|X\|_F + \|G Q G^T\|_F)$.
    pub residual: Option<f64>,
}

impl RandomProblem {
    /// The random problem of a model's linear part.
    pub fn new(model: &Model, system: LinearSystem, tolerance: f64) -> Result<RandomProblem, AnalysisError> {
        let n = system.n();
        let mut inputs = Vec::new();
        let mut ignored = Vec::new();
        let mut sources: Vec<String> = Vec::new();
        for e in &model.excitations {
            if !e.law.is_random() {
                ignored.push(e.name.clone());
                continue;
            }
            let (pattern, rate_pattern) = match e.target {
                Target::Body { body, dof } => {
                    let mut p = DVector::zeros(n);
                    p[model.coordinate(body, dof)] = 1.0;
                    (p, DVector::zeros(n))
                }
                Target::Ground { link, axis } => {
                    let el = &system.elements[link];
                    let mut p = DVector::zeros(n);
                    let mut r = DVector::zeros(n);
                    for &(a, c, v) in &el.jacobian {
                        if a == axis {
                            p[c] += v * el.stiffness[axis];
                            r[c] += v * el.damping[axis];
                        }
                    }
                    (p, r)
                }
            };
            let key = e.source.clone().unwrap_or_else(|| format!("\u{0}{}", e.name));
            let source = match sources.iter().position(|s| *s == key) {
                Some(i) => i,
                None => {
                    sources.push(key);
                    sources.len() - 1
                }
            };
            inputs.push(RandomInput {
                name: e.name.clone(),
                pattern,
                rate_pattern,
                law: e.law.clone(),
                source,
                delay: e.delay,
                scale: e.scale,
            });
        }
        if inputs.is_empty() {
            return Err(AnalysisError::Unsupported {
                method: "random".into(),
                reason: "the model has no random excitation".into(),
            });
        }
        Ok(RandomProblem {
            model: model.clone(),
            system,
            inputs,
            sources: sources.len(),
            ignored,
            tolerance,
            tolerance_percent: 0.1,
            samples: 16,
            confidence_percent: None,
            terms: 128,
            seed: 0,
            tau: vec![],
            linearized: false,
            progress: None,
        })
    }

    /// The refusal of a linear method for a model with nonlinear links (unless linearized).
    pub fn refuse_nonlinear(&self) -> Result<(), crate::error::Unsupported> {
        if self.linearized {
            return Ok(());
        }
        match self.model.links.iter().find(|l| l.is_nonlinear()) {
            Some(l) => Err(crate::error::Unsupported(format!(
                "link {} has a nonlinear law: a linear method would linearize it at zero (use statlin or monte-carlo)",
                l.name
            ))),
            None => Ok(()),
        }
    }

    /// The refusal of a state-space method for delays between bonded excitations.
    pub fn refuse_delays(&self) -> Result<(), crate::error::Unsupported> {
        match self.inputs.iter().find(|i| i.delay != 0.0) {
            Some(i) => Err(crate::error::Unsupported(format!(
                "excitation {}: delays between bonded excitations need the spectral method",
                i.name
            ))),
            None => Ok(()),
        }
    }

    /// The law of a source.
    pub fn source_law(&self, s: usize) -> &dyn Excitation {
        self.inputs.iter().find(|i| i.source == s).expect("every source has an input").law.as_ref()
    }
}

/// The rms of each output that is a linear function of the coordinates (or, with
/// velocity dispersion, of the velocities); `None` for the others.
pub fn output_rms(p: &RandomProblem, sol: &RandomSolution) -> Vec<(String, Option<f64>)> {
    let m = &p.model;
    let n = p.system.n();
    m.outputs
        .iter()
        .map(|o| {
            let mut c = DVector::zeros(n);
            let cov = match (o.kind, o.of) {
                (OutputKind::Displacement | OutputKind::Velocity, OutputOf::Body { body, at, dof }) => {
                    let s = m.structure;
                    let base = m.coordinate(body, 0);
                    if dof < s.dim() {
                        let g = crate::assemble::point_map(s, &(at - m.bodies[body].position));
                        for d in 0..s.ndof() {
                            c[base + d] = g[(dof, d)];
                        }
                    } else {
                        c[base + dof] = 1.0;
                    }
                    if o.kind == OutputKind::Velocity {
                        sol.velocity_dispersion.as_ref()
                    } else {
                        Some(&sol.dispersion)
                    }
                }
                (OutputKind::Deformation, OutputOf::Link { link, axis }) => {
                    let kinematic = p
                        .model
                        .excitations
                        .iter()
                        .any(|e| matches!(e.target, Target::Ground { link: l, .. } if l == link));
                    for &(a, i, v) in &p.system.elements[link].jacobian {
                        if a == axis {
                            c[i] += v;
                        }
                    }
                    if kinematic {
                        None
                    } else {
                        Some(&sol.dispersion)
                    }
                }
                _ => None,
            };
            // the root mean square: the fluctuation about the mean and the mean itself
            // (velocities have a zero mean in a stationary state)
            let mean = match (o.kind, &sol.mean) {
                (OutputKind::Velocity, _) | (_, None) => 0.0,
                (_, Some(m)) => c.dot(m),
            };
            (o.name.clone(), cov.map(|d| ((c.transpose() * d * &c)[0].max(0.0) + mean * mean).sqrt()))
        })
        .collect()
}
