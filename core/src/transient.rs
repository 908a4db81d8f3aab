//! The transient problem: the motion from `t = 0` (at rest unless the model has
//! `[initial]` values) to `t_end`, sampled at multiples of `dt`, and the
//! statistics of the model's named outputs over a window that can skip the start-up.

use nalgebra::DVector;

use crate::dynamics::Dynamics;
use crate::model::{Model, OutputKind, OutputOf};
use crate::traits::{Features, MethodKind, Problem};

/// Settings of a transient run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TransientSettings {
    /// End time (s).
    pub t_end: f64,
    /// Output interval (s); fixed-step methods also step with it.
    pub dt: f64,
    /// Relative tolerance of adaptive methods.
    pub tolerance: f64,
    /// Seed of every random choice (road realizations, random impact parameters).
    pub seed: u64,
    /// Harmonics of a random excitation's realization.
    pub terms: usize,
    /// Statistics are taken over `[skip, t_end]`.
    pub skip: f64,
    /// Limit on switches and impacts; more is an error (a Zeno sequence, chatter).
    pub max_events: usize,
}

impl Default for TransientSettings {
    fn default() -> Self {
        TransientSettings {
            t_end: 1.0,
            dt: 1e-3,
            tolerance: 1e-8,
            seed: 0,
            terms: 16,
            skip: 0.0,
            max_events: 1_000_000,
        }
    }
}

/// A transient problem.
#[derive(Debug, Clone)]
pub struct TransientProblem {
    /// The model (names of coordinates and outputs).
    pub model: Model,
    /// Its equations of motion.
    pub dynamics: Dynamics,
    /// Settings.
    pub settings: TransientSettings,
}

impl Problem for TransientProblem {
    type Solution = TransientSolution;
    const KIND: MethodKind = MethodKind::Transient;
    fn features(&self) -> Features {
        self.model.features()
    }
    fn work(&self) -> f64 {
        (self.settings.t_end / self.settings.dt).max(1.0)
    }
}

/// One impact.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ImpactRecord {
    /// Time (s).
    pub t: f64,
    /// Index of the link.
    pub link: usize,
    /// Relative approach velocity before the impact (m/s, >= 0).
    pub velocity: f64,
    /// Kinetic energy lost (J).
    pub energy_lost: f64,
}

/// A computed time history.
#[derive(Debug, Clone)]
pub struct TransientSolution {
    /// The method.
    pub method: String,
    /// Sample times.
    pub t: Vec<f64>,
    /// Displacements at the sample times.
    pub q: Vec<DVector<f64>>,
    /// Velocities at the sample times.
    pub v: Vec<DVector<f64>>,
    /// Switches between linear regions (law breakpoints crossed).
    pub switches: usize,
    /// Impacts.
    pub impacts: Vec<ImpactRecord>,
}

impl TransientSolution {
    /// An empty history by `method`.
    pub fn new(method: &str) -> Self {
        TransientSolution { method: method.to_string(), t: vec![], q: vec![], v: vec![], switches: 0, impacts: vec![] }
    }

    /// Append a sample.
    pub fn push(&mut self, t: f64, q: DVector<f64>, v: DVector<f64>) {
        self.t.push(t);
        self.q.push(q);
        self.v.push(v);
    }
}

/// Statistics of one output over the window.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct OutputStats {
    /// Minimum.
    pub min: f64,
    /// Maximum.
    pub max: f64,
    /// `max - min`.
    pub swing: f64,
    /// Root mean square.
    pub rms: f64,
}

/// The value of output `o` at a sample.
pub fn output_value(model: &Model, dyns: &Dynamics, o: usize, t: f64, q: &DVector<f64>, v: &DVector<f64>) -> f64 {
    let out = &model.outputs[o];
    match out.of {
        OutputOf::Body { body, at, dof } => {
            let s = model.structure;
            let b = &model.bodies[body];
            let x = match out.kind {
                OutputKind::Displacement => q.clone(),
                OutputKind::Velocity => v.clone(),
                _ => dyns.acceleration(t, q, v),
            };
            let base = model.coordinate(body, 0);
            if dof < s.dim() {
                let g = crate::assemble::point_map(s, &(at - b.position));
                (0..s.ndof()).map(|d| g[(dof, d)] * x[base + d]).sum()
            } else {
                x[base + dof]
            }
        }
        OutputOf::Link { link, axis } => {
            let row: Vec<(usize, f64)> = dyns.system.elements[link]
                .jacobian
                .iter()
                .filter(|(a, _, _)| *a == axis)
                .map(|&(_, c, val)| (c, val))
                .collect();
            let ground = dyns.grounds.iter().position(|g| g.link == link && g.axis == axis);
            let (z, zd) = dyns.deformation(&row, ground, t, q, v);
            match out.kind {
                OutputKind::Deformation => z,
                _ => {
                    let l = &model.links[link];
                    let mut f = l.stiffness[axis] * z + l.damping[axis] * zd;
                    if let Some(c) = l.characteristic.as_ref().filter(|c| c.axis == axis) {
                        f += c.law.force(z);
                    }
                    if let Some(c) = l.damping_characteristic.as_ref().filter(|c| c.axis == axis) {
                        f += c.law.force(zd);
                    }
                    f
                }
            }
        }
    }
}

/// Statistics of every output over samples with `t >= skip`.
pub fn output_stats(problem: &TransientProblem, sol: &TransientSolution) -> Vec<(String, OutputStats)> {
    let m = &problem.model;
    (0..m.outputs.len())
        .map(|o| {
            let mut st = OutputStats { min: f64::INFINITY, max: f64::NEG_INFINITY, swing: 0.0, rms: 0.0 };
            let mut count = 0usize;
            for k in 0..sol.t.len() {
                if sol.t[k] + 1e-12 * sol.t[k].abs() < problem.settings.skip {
                    continue;
                }
                let y = output_value(m, &problem.dynamics, o, sol.t[k], &sol.q[k], &sol.v[k]);
                st.min = st.min.min(y);
                st.max = st.max.max(y);
                st.rms += y * y;
                count += 1;
            }
            if count > 0 {
                st.rms = (st.rms / count as f64).sqrt();
                st.swing = st.max - st.min;
            }
            (m.outputs[o].name.clone(), st)
        })
        .collect()
}

/// Sample times `0, dt, 2 dt, ..` up to `t_end` (inclusive within rounding).
pub fn sample_times(settings: &TransientSettings) -> Vec<f64> {
    let n = (settings.t_end / settings.dt + 1e-9).floor() as usize;
    (0..=n).map(|k| k as f64 * settings.dt).collect()
}
