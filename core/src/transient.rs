//! The transient problem: the motion from `t = 0` (at rest unless the model has
//! `[initial]` values) to `t_end`, sampled at multiples of `dt`, and the
//! statistics of the model's named outputs over a window that can skip the start-up.

use nalgebra::DVector;

use crate::dynamics::Dynamics;
use crate::error::AnalysisError;
use crate::model::{Model, OutputKind, OutputOf};
use crate::traits::{Features, MethodKind, Problem};

/// Settings of a transient run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TransientSettings {
    /// End time (s).
    pub t_end: f64,
    /// Output interval (s); fixed-step methods also step with it.
    pub dt: f64,
    /// Relative tolerance of adaptive methods, within [`TOLERANCE_RANGE`].
    pub tolerance: f64,
    /// Seed of every random choice (road realizations, random impact parameters).
    pub seed: u64,
    /// Harmonics of a random excitation's realization.
    pub terms: usize,
    /// Statistics are taken over `[skip, t_end]`.
    pub skip: f64,
    /// Limit on switches and impacts; more is an error (a Zeno sequence, chatter).
    pub max_events: usize,
    /// Which samples are kept in memory: every `every`-th (1: all; 0: none but the last).
    /// Statistics always see every sample.
    pub every: usize,
    /// Memory the kept samples (and a method's own matrices) may take, bytes; a run
    /// that would need more is refused before it starts.
    pub max_memory: f64,
    /// A body that starts inside a stop is pushed out onto it (instead of an error).
    pub push_out: bool,
    /// Allow `dt` below [`FINE_DT`] of `t_end` (never below [`FINEST_DT`]).
    pub fine_dt: bool,
}

/// The most harmonics a random excitation's realization may have: each is summed in
/// every force evaluation (or carried as two states by stitching).
pub const MAX_TERMS: usize = 1 << 16;

/// The range of `tolerance` an adaptive method accepts.
pub const TOLERANCE_RANGE: (f64, f64) = (1e-14, 1e-1);

/// Below this fraction of `t_end`, `dt` needs `fine_dt`.
pub const FINE_DT: f64 = 1e-12;

/// Below this fraction of `t_end`, `dt` is refused: double precision cannot tell the samples apart.
pub const FINEST_DT: f64 = 1e-15;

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
            every: 1,
            max_memory: 1e9,
            push_out: false,
            fine_dt: false,
        }
    }
}

impl TransientSettings {
    /// Check every setting; the message names the setting and the accepted range.
    pub fn validate(&self) -> Result<(), AnalysisError> {
        let bad = |m: String| Err(AnalysisError::Numerical(m));
        if !(self.t_end.is_finite() && self.t_end > 0.0) {
            return bad(format!("t_end: expected a positive finite time, found {}", self.t_end));
        }
        if !(self.dt.is_finite() && self.dt > 0.0 && self.dt <= self.t_end) {
            return bad(format!("dt: expected 0 < dt <= t_end = {}, found {}", self.t_end, self.dt));
        }
        if self.dt < FINEST_DT * self.t_end {
            return bad(format!(
                "dt = {:e} is below {FINEST_DT:e} of t_end = {:e}: double precision cannot tell such samples apart",
                self.dt, self.t_end
            ));
        }
        if self.dt < FINE_DT * self.t_end && !self.fine_dt {
            return bad(format!(
                "dt = {:e} is below {FINE_DT:e} of t_end = {:e} ({:.3e} samples); pass the fine-dt option if this is meant",
                self.dt,
                self.t_end,
                self.t_end / self.dt
            ));
        }
        let (lo, hi) = TOLERANCE_RANGE;
        if !(self.tolerance >= lo && self.tolerance <= hi) {
            return bad(format!(
                "tolerance: expected a relative tolerance in [{lo:e}, {hi:e}], found {:e}",
                self.tolerance
            ));
        }
        if !(self.skip.is_finite() && self.skip >= 0.0 && self.skip < self.t_end) {
            return bad(format!("skip: expected 0 <= skip < t_end = {}, found {}", self.t_end, self.skip));
        }
        if self.terms == 0 || self.max_events == 0 || self.terms > MAX_TERMS {
            return bad(format!("terms must be between 1 and {MAX_TERMS}, and max_events at least 1"));
        }
        if !(self.max_memory.is_finite() && self.max_memory > 0.0) {
            return bad(format!("max_memory: expected a positive number of bytes, found {}", self.max_memory));
        }
        Ok(())
    }
}

/// The output grid `0, dt, 2 dt, ..` up to `t_end` (inclusive within rounding), computed, never stored.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Samples {
    dt: f64,
    count: usize,
}

impl Samples {
    /// The grid of `settings`.
    pub fn of(settings: &TransientSettings) -> Samples {
        let k = (settings.t_end / settings.dt + 1e-9).floor();
        // saturating: validation keeps the count far below usize::MAX
        let count = if k.is_finite() && k >= 0.0 { (k as usize).saturating_add(1) } else { 1 };
        Samples { dt: settings.dt, count }
    }
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.count
    }
    /// Whether the grid is empty (never: `t = 0` is always a sample).
    pub fn is_empty(&self) -> bool {
        self.count == 0
    }
    /// The time of sample `k`.
    pub fn at(&self, k: usize) -> f64 {
        k as f64 * self.dt
    }
}

/// Called with the fraction of the run done (`t / t_end`), a few times a second at most
/// while a long run goes on. Set by whoever shows progress (the command line).
#[derive(Clone)]
pub struct Progress(pub std::sync::Arc<dyn Fn(f64) + Send + Sync>);

impl std::fmt::Debug for Progress {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Progress(..)")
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
    /// Progress report of long runs.
    pub progress: Option<Progress>,
}

impl TransientProblem {
    /// A problem with no progress report.
    pub fn new(model: Model, dynamics: Dynamics, settings: TransientSettings) -> TransientProblem {
        TransientProblem { model, dynamics, settings, progress: None }
    }

    /// Bytes the kept samples will take (each a time and two vectors of `n`, with their headers).
    pub fn history_bytes(&self) -> f64 {
        let kept = match self.settings.every {
            0 => 1.0,
            k => (Samples::of(&self.settings).len() as f64 / k as f64).ceil(),
        };
        kept * sample_bytes(self.dynamics.n, self.model.outputs.len())
    }
}

/// Memory one kept sample takes: its time, two heap vectors of `n` and the `outputs` values.
pub fn sample_bytes(n: usize, outputs: usize) -> f64 {
    8.0 + 2.0 * (24.0 + 16.0 + 8.0 * n as f64) + 24.0 + 16.0 + 8.0 * outputs as f64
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
    /// The model's outputs at the kept samples: `outputs[k][o]` is output `o` at `t[k]`.
    pub outputs: Vec<Vec<f64>>,
    /// Samples computed (kept or not).
    pub samples: usize,
    /// Statistics of every output over `[skip, t_end]`, accumulated over every sample.
    pub stats: Vec<(String, OutputStats)>,
    /// The last sample `(t, q, v)`, kept or not.
    pub last: Option<(f64, DVector<f64>, DVector<f64>)>,
}

impl TransientSolution {
    /// An empty history by `method`.
    pub fn new(method: &str) -> Self {
        TransientSolution {
            method: method.to_string(),
            t: vec![],
            q: vec![],
            v: vec![],
            switches: 0,
            impacts: vec![],
            outputs: vec![],
            samples: 0,
            stats: vec![],
            last: None,
        }
    }
}

/// Where a method puts its samples: it keeps those the settings ask for
/// (every `every`-th), accumulates the output statistics over every sample in
/// the window, and reports progress. Methods use it as their solution
/// (`switches`, `impacts` through `Deref`) and end with [`Recorder::finish`].
pub struct Recorder<'a> {
    problem: &'a TransientProblem,
    sol: TransientSolution,
    acc: Vec<(f64, f64, f64, usize)>,
    last_report: std::time::Instant,
}

impl<'a> Recorder<'a> {
    /// A recorder for `problem` by `method`; refuses a run whose kept samples would
    /// exceed the memory limit, with the size it would need.
    pub fn new(problem: &'a TransientProblem, method: &str) -> Result<Recorder<'a>, AnalysisError> {
        let need = problem.history_bytes();
        if need > problem.settings.max_memory {
            return Err(AnalysisError::Numerical(format!(
                "keeping {} samples of {} coordinates would take {:.3e} bytes, above the memory limit of {:.3e}; \
                 keep fewer (every K-th sample, or statistics only) or raise the limit",
                Samples::of(&problem.settings).len(),
                problem.dynamics.n,
                need,
                problem.settings.max_memory
            )));
        }
        let outs = problem.model.outputs.len();
        Ok(Recorder {
            problem,
            sol: TransientSolution::new(method),
            acc: vec![(f64::INFINITY, f64::NEG_INFINITY, 0.0, 0); outs],
            last_report: std::time::Instant::now(),
        })
    }

    /// A sample at `t`.
    pub fn push(&mut self, t: f64, q: DVector<f64>, v: DVector<f64>) {
        let p = self.problem;
        let s = &p.settings;
        let k = self.sol.samples;
        let kept = s.every > 0 && k % s.every == 0;
        let in_window = t + 1e-12 * t.abs() >= s.skip;
        if in_window || kept {
            let ys: Vec<f64> = (0..self.acc.len()).map(|o| output_value(&p.model, &p.dynamics, o, t, &q, &v)).collect();
            if in_window {
                for (a, &y) in self.acc.iter_mut().zip(&ys) {
                    a.0 = a.0.min(y);
                    a.1 = a.1.max(y);
                    a.2 += y * y;
                    a.3 += 1;
                }
            }
            if kept {
                self.sol.outputs.push(ys);
            }
        }
        self.sol.samples += 1;
        if let Some(pr) = &p.progress {
            if k % 1024 == 0 && self.last_report.elapsed().as_secs_f64() > 0.25 {
                self.last_report = std::time::Instant::now();
                (pr.0)(t / s.t_end);
            }
        }
        if kept {
            self.sol.t.push(t);
            self.sol.q.push(q);
            self.sol.v.push(v);
            self.sol.last = None;
        } else {
            self.sol.last = Some((t, q, v));
        }
    }

    /// The solution, statistics included.
    pub fn finish(mut self) -> TransientSolution {
        if self.sol.last.is_none() {
            if let (Some(&t), Some(q), Some(v)) = (self.sol.t.last(), self.sol.q.last(), self.sol.v.last()) {
                self.sol.last = Some((t, q.clone(), v.clone()));
            }
        }
        let m = &self.problem.model;
        self.sol.stats = self
            .acc
            .iter()
            .enumerate()
            .map(|(o, &(min, max, sq, count))| {
                let st = if count > 0 {
                    OutputStats { min, max, swing: max - min, rms: (sq / count as f64).sqrt() }
                } else {
                    OutputStats { min, max, swing: 0.0, rms: 0.0 }
                };
                (m.outputs[o].name.clone(), st)
            })
            .collect();
        self.sol
    }
}

impl std::ops::Deref for Recorder<'_> {
    type Target = TransientSolution;
    fn deref(&self) -> &TransientSolution {
        &self.sol
    }
}

impl std::ops::DerefMut for Recorder<'_> {
    fn deref_mut(&mut self) -> &mut TransientSolution {
        &mut self.sol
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
