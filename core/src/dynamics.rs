//! The equations of motion of a model, in the form every transient method uses:
//!
//! $$ A \ddot q + B \dot q + C q = \sum_k f_k(t) - \sum_i J_i^T \big(F_i(a_i) - s_i a_i\big) $$
//!
//! where $B$, $C$ hold the linear part (law slopes $s_i$ at zero included), $f_k$
//! are the excitation forces (kinematic ones as $J^T(k u_g + b \dot u_g)$), and
//! each nonlinear law $F_i$ acts on its argument $a_i$: the deformation
//! $z = J q - u_g(t)$ or its rate. Every excitation is reduced to a
//! polyharmonic series; a random one becomes a seeded realization of
//! `terms` harmonics with random phases, each carrying its frequency bin's
//! variance of the two-sided density $S$ (see [`realize`]).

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

/// A signal sampled on a uniform grid and interpolated linearly between samples:
/// `values[k]` at `start + k step` (zero outside the grid). Monte Carlo realizes white
/// noise this way: independent Gaussian samples of variance $2\pi S_0 / h$ at spacing $h$
/// give the density $S_0 \,\mathrm{sinc}^4(\omega h / 2)$, flat to $(\omega h)^2/6$.
#[derive(Debug, Clone)]
pub struct Sampled {
    /// Time of the first sample (s).
    pub start: f64,
    /// Spacing of the samples (s).
    pub step: f64,
    /// The samples.
    pub values: std::sync::Arc<Vec<f64>>,
}

impl Sampled {
    /// The interpolated value at `t`.
    pub fn at(&self, t: f64) -> f64 {
        let x = (t - self.start) / self.step;
        if !(x >= 0.0) {
            return 0.0;
        }
        let k = x.floor() as usize;
        let f = x - k as f64;
        match (self.values.get(k), self.values.get(k + 1)) {
            (Some(a), Some(b)) => a + (b - a) * f,
            _ => 0.0,
        }
    }
}

/// A force pattern times a signal (polyharmonic, or sampled), possibly switched.
#[derive(Debug, Clone)]
pub struct Forcing {
    /// The excitation's name.
    pub name: String,
    /// Generalized force per unit signal.
    pub pattern: DVector<f64>,
    /// The signal's harmonics.
    pub harmonics: Vec<Harmonic>,
    /// A sampled signal added to the harmonics (Monte Carlo's white noise); only methods
    /// that evaluate forces in time take it (stitching propagates harmonics in closed form
    /// and refuses it).
    pub sampled: Option<Sampled>,
    /// Acts only for `t_on <= t < t_off`.
    pub window: Option<(f64, f64)>,
    /// Acts only while a probe is above (or below) a level.
    pub when: Option<Probe>,
}

/// A linear function of the state that switches a force: `rows . (q, v) - u_g` compared with `level`.
#[derive(Debug, Clone)]
pub struct Probe {
    /// `(index into the stacked (q, v), coefficient)`.
    pub rows: Vec<(usize, f64)>,
    /// A ground motion subtracted (deformation of a ground link): `(ground, on the rate)`.
    pub ground: Option<(usize, bool)>,
    /// On above the level (else below).
    pub above: bool,
    /// The level.
    pub level: f64,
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

/// Realize a random excitation as `terms` harmonics with seeded random phases
/// over the law's band (see [`realize_in_band`]).
pub fn realize(
    law: &dyn crate::traits::Excitation,
    terms: usize,
    rng: &mut impl Rng,
) -> Result<Vec<Harmonic>, AnalysisError> {
    let band = law.band().ok_or_else(|| AnalysisError::Unsupported {
        method: "transient".into(),
        reason: format!("a `{}` excitation has no finite band to realize as a polyharmonic series", law.kind()),
    })?;
    Ok(realize_in_band(law, band, terms, false, rng))
}

/// `terms` harmonics over `band`: the band is cut into bins (log-spaced when it
/// does not start at zero, as road densities put their variance at the low end);
/// each harmonic carries its bin's variance exactly,
/// $a_k^2 / 2 = \int_{bin} 2 S(\omega)\,d\omega$ (Simpson's rule, 32 panels), with a
/// random phase, at the bin's (log) midpoint, or with `jitter` at a random
/// frequency inside the bin (which makes an ensemble unbiased for any density).
pub fn realize_in_band(
    law: &dyn crate::traits::Excitation,
    band: (f64, f64),
    terms: usize,
    jitter: bool,
    rng: &mut impl Rng,
) -> Vec<Harmonic> {
    let (lo, hi) = band;
    let terms = terms.max(1);
    let log = lo > 0.0;
    let edge = |k: usize| {
        let f = k as f64 / terms as f64;
        if log {
            lo * (hi / lo).powf(f)
        } else {
            lo + (hi - lo) * f
        }
    };
    let s = |w: f64| law.spectral_density(w).unwrap_or(0.0);
    let mut out = Vec::with_capacity(terms);
    for k in 0..terms {
        let (a, b) = (edge(k), edge(k + 1));
        let panels = 32;
        let h = (b - a) / panels as f64;
        let mut sum = s(a) + s(b);
        for i in 1..panels {
            sum += s(a + i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 };
        }
        let variance = 2.0 * sum * h / 3.0;
        let w = if jitter {
            a + (b - a) * rng.random::<f64>()
        } else if log {
            (a * b).sqrt()
        } else {
            0.5 * (a + b)
        };
        out.push(Harmonic { amplitude: (2.0 * variance).sqrt(), frequency: w, phase: rng.random_range(0.0..2.0 * PI) });
    }
    out
}

fn probe(model: &Model, system: &LinearSystem, grounds: &[GroundMotion], g: crate::model::StateGate) -> Probe {
    use crate::model::{OutputKind, OutputOf};
    let n = system.n();
    let out = &model.outputs[g.output];
    let rate = out.kind == OutputKind::Velocity;
    let mut rows = Vec::new();
    let mut ground = None;
    match out.of {
        OutputOf::Body { body, at, dof } => {
            let s = model.structure;
            let base = model.coordinate(body, 0);
            if dof < s.dim() {
                let gm = crate::assemble::point_map(s, &(at - model.bodies[body].position));
                for d in 0..s.ndof() {
                    if gm[(dof, d)] != 0.0 {
                        rows.push((base + d + if rate { n } else { 0 }, gm[(dof, d)]));
                    }
                }
            } else {
                rows.push((base + dof + if rate { n } else { 0 }, 1.0));
            }
        }
        OutputOf::Link { link, axis } => {
            for &(a, c, v) in &system.elements[link].jacobian {
                if a == axis {
                    rows.push((c, v));
                }
            }
            ground = grounds.iter().position(|gm| gm.link == link && gm.axis == axis).map(|i| (i, false));
        }
    }
    Probe { rows, ground, above: g.above, level: g.level }
}

impl Dynamics {
    /// The equations of motion of `model`; random excitations are realized with
    /// `terms` harmonics from `seed` (excitations sharing a source share one realization).
    pub fn new(model: &Model, system: LinearSystem, seed: u64, terms: usize) -> Result<Dynamics, AnalysisError> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        Self::new_with(model, system, &mut |law: &dyn crate::traits::Excitation| realize(law, terms, &mut rng))
    }

    /// [`Dynamics::new`] with the realization of each random source given by `realizer`
    /// (called once per source, in excitation order).
    pub fn new_with(
        model: &Model,
        system: LinearSystem,
        realizer: &mut dyn FnMut(&dyn crate::traits::Excitation) -> Result<Vec<Harmonic>, AnalysisError>,
    ) -> Result<Dynamics, AnalysisError> {
        let n = system.n();
        let mass_inv = nalgebra::Cholesky::new(system.mass.clone())
            .ok_or_else(|| AnalysisError::Singular { what: "the mass matrix is not positive definite".into() })?
            .inverse();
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
                        let h = realizer(e.law.as_ref())?;
                        if let Some(s) = &e.source {
                            sources.push((s.clone(), h.clone()));
                        }
                        h
                    }
                };
                // shifted by the delay, scaled: x(t - delay) * scale
                base.iter()
                    .map(|h| Harmonic {
                        amplitude: h.amplitude * e.scale,
                        frequency: h.frequency,
                        phase: h.phase - h.frequency * e.delay,
                    })
                    .collect()
            };
            match e.target {
                Target::Body { body, dof } => {
                    let mut pattern = DVector::zeros(n);
                    pattern[model.coordinate(body, dof)] = 1.0;
                    forcings.push(Forcing {
                        name: e.name.clone(),
                        pattern,
                        harmonics,
                        sampled: None,
                        window: e.window,
                        when: None,
                    });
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
                        return Err(AnalysisError::Unsupported {
                            method: "transient".into(),
                            reason: format!("link {}: an impact law acts on deformation, not on its rate", link.name),
                        });
                    }
                    let inverse_mass =
                        row.iter().map(|&(i, a)| row.iter().map(|&(j, b)| a * mass_inv[(i, j)] * b).sum::<f64>()).sum();
                    impacts.push(ImpactTerm { link: l, axis: law.axis, row, ground, impact, inverse_mass });
                } else {
                    laws.push(LawTerm {
                        link: l,
                        axis: law.axis,
                        row,
                        ground,
                        law: law.law.clone(),
                        slope0: law.law.slope_at_zero(),
                        on_rate,
                    });
                }
            }
        }
        // probes of state-controlled switches (after the ground motions are known)
        let mut fi = 0;
        for e in &model.excitations {
            if !matches!(e.target, Target::Body { .. }) {
                continue;
            }
            if let Some(g) = e.when {
                forcings[fi].when = Some(probe(model, &system, &grounds, g));
            }
            fi += 1;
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
    pub fn deformation(
        &self,
        row: &[(usize, f64)],
        ground: Option<usize>,
        t: f64,
        q: &DVector<f64>,
        v: &DVector<f64>,
    ) -> (f64, f64) {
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

    /// The probe of forcing `f`'s state switch minus its level (`None` without one).
    pub fn probe_value(&self, f: usize, t: f64, q: &DVector<f64>, v: &DVector<f64>) -> Option<f64> {
        let p = self.forcings[f].when.as_ref()?;
        let n = self.n;
        let mut y: f64 = p.rows.iter().map(|&(i, a)| a * if i < n { q[i] } else { v[i - n] }).sum();
        if let Some((g, rate)) = p.ground {
            let (u, ud, _) = self.ground(g, t);
            y -= if rate { ud } else { u };
        }
        Some(y - p.level)
    }

    /// Whether forcing `f` acts at this state (its window and its state switch).
    pub fn forcing_on(&self, f: usize, t: f64, q: &DVector<f64>, v: &DVector<f64>) -> bool {
        let fo = &self.forcings[f];
        let in_window = fo.window.is_none_or(|(a, b)| t >= a && t < b);
        let state = match (self.probe_value(f, t, q, v), &fo.when) {
            (Some(x), Some(p)) => {
                if p.above {
                    x > 0.0
                } else {
                    x < 0.0
                }
            }
            _ => true,
        };
        in_window && state
    }

    /// The generalized force on the bodies, inertia excluded: `A qdd = force(t, q, v)`.
    ///
    /// The linear part is summed link by link, $-\sum_e J_e^T (k_e J_e q + c_e J_e \dot q)$,
    /// not as $-(B \dot q + C q)$: an assembled entry such as $k_1 + k_2$ with
    /// $k_1 = 10^{12}$ rounds $k_2 = 0.7$ by $10^{-4}$, a bias on the soft mode that no step size
    /// removes, while each link's own force carries only its own rounding.
    pub fn force(&self, t: f64, q: &DVector<f64>, v: &DVector<f64>) -> DVector<f64> {
        let sys = &self.system;
        let mut f = DVector::zeros(self.n);
        for e in &sys.elements {
            let (z, zd) = (e.deformation(q), e.deformation(v));
            let p: [f64; 3] = std::array::from_fn(|a| e.stiffness[a] * z[a] + e.damping[a] * zd[a]);
            for &(a, c, val) in &e.jacobian {
                f[c] -= val * p[a];
            }
        }
        for (k, fo) in self.forcings.iter().enumerate() {
            if !self.forcing_on(k, t, q, v) {
                continue;
            }
            let mut s: f64 = fo.harmonics.iter().map(|h| h.amplitude * (h.frequency * t + h.phase).cos()).sum();
            if let Some(x) = &fo.sampled {
                s += x.at(t);
            }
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

    /// An upper bound on the angular frequencies of every linear state (rad/s): the
    /// Gershgorin bound of $A^{-1} C$ with each elastic law at its stiffest segment (its
    /// breakpoints' slopes; a law without breakpoints at its slope at zero). What a
    /// fixed-step method's error estimate takes.
    pub fn frequency_bound(&self) -> f64 {
        let mut c = self.system.stiffness.clone();
        for l in self.laws.iter().filter(|l| !l.on_rate) {
            let bps = l.law.breakpoints();
            let probes: Vec<f64> = if bps.is_empty() {
                vec![0.0]
            } else {
                let mut p: Vec<f64> = bps.windows(2).map(|w| 0.5 * (w[0] + w[1])).collect();
                p.push(bps[0] - 1.0 - bps[0].abs());
                p.push(bps[bps.len() - 1] + 1.0 + bps[bps.len() - 1].abs());
                p
            };
            let extra = probes.iter().map(|&x| l.law.slope(x) - l.slope0).fold(0.0, f64::max);
            for &(i, a) in &l.row {
                for &(j, b) in &l.row {
                    c[(i, j)] += extra * a * b;
                }
            }
        }
        let k = &self.mass_inv * c;
        (0..k.nrows()).map(|i| k.row(i).iter().map(|x| x.abs()).sum::<f64>()).fold(0.0, f64::max).sqrt()
    }

    /// Accelerations `A^-1 force`.
    pub fn acceleration(&self, t: f64, q: &DVector<f64>, v: &DVector<f64>) -> DVector<f64> {
        &self.mass_inv * self.force(t, q, v)
    }

    /// Every excitation frequency, for step-size choices.
    pub fn frequencies(&self) -> impl Iterator<Item = f64> + '_ {
        self.forcings
            .iter()
            .flat_map(|f| f.harmonics.iter())
            .chain(self.grounds.iter().flat_map(|g| g.harmonics.iter()))
            .map(|h| h.frequency)
    }
}

/// Below this fraction of the run's length, a rebound's flight time ends a
/// chattering sequence of impacts (Zeno): the contact sticks.
pub const STICK_TIME_FRACTION: f64 = 1e-9;

/// A rebound that would rise less than this fraction of the gap also ends the
/// sequence: double precision cannot follow it beside the gap.
pub const STICK_HEIGHT_FRACTION: f64 = 1e-10;

/// What a contact event did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ContactOutcome {
    /// An impact with restitution.
    Bounce(crate::transient::ImpactRecord),
    /// A final plastic impact: the contact holds from now on.
    Stick(crate::transient::ImpactRecord),
    /// A touch with no approach velocity and no force into the stop: nothing happens.
    Graze,
}

/// The running state of the impact terms: current restitution and contact
/// offset (drawn per impact for random laws), and which contacts stick.
#[derive(Debug, Clone)]
pub struct Contacts {
    rng: rand_chacha::ChaCha8Rng,
    /// Contact offset `|gap| - layer` of each term (the watch is `sign(gap) z - offset`).
    pub offset: Vec<f64>,
    /// Current restitution of each term.
    pub restitution: Vec<f64>,
    /// Whether each contact is holding.
    pub stuck: Vec<bool>,
}

impl Contacts {
    /// Initial values; random laws draw their first restitution and layer from `seed`.
    pub fn new(d: &Dynamics, seed: u64) -> Contacts {
        let mut c = Contacts {
            rng: rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0x9e37_79b9_7f4a_7c15),
            offset: d.impacts.iter().map(|i| i.impact.gap.abs() - i.impact.layer).collect(),
            restitution: d.impacts.iter().map(|i| i.impact.restitution).collect(),
            stuck: vec![false; d.impacts.len()],
        };
        for term in 0..d.impacts.len() {
            c.draw(d, term);
        }
        c
    }

    fn draw(&mut self, d: &Dynamics, term: usize) {
        let im = d.impacts[term].impact;
        if im.random {
            // triangular on [0.5 e, 1.5 e]: the mean of two uniforms
            let u = 0.5 * (self.rng.random::<f64>() + self.rng.random::<f64>());
            self.restitution[term] = im.restitution * (0.5 + u);
            self.offset[term] = im.gap.abs() - im.layer * (0.5 + self.rng.random::<f64>());
        }
    }

    /// Free accelerations and the multipliers `mu` of the holding contacts
    /// (the generalized contact force is `sum row^T mu`).
    pub fn multipliers(&self, d: &Dynamics, t: f64, q: &DVector<f64>, v: &DVector<f64>) -> (DVector<f64>, Vec<f64>) {
        let a = d.acceleration(t, q, v);
        let held: Vec<usize> = (0..d.impacts.len()).filter(|&k| self.stuck[k]).collect();
        let mut mu = vec![0.0; d.impacts.len()];
        if held.is_empty() {
            return (a, mu);
        }
        let k = held.len();
        let mut g = DMatrix::zeros(k, k);
        let mut rhs = DVector::zeros(k);
        for (i, &ti) in held.iter().enumerate() {
            let ri = &d.impacts[ti].row;
            let ag = d.impacts[ti].ground.map(|gr| d.ground(gr, t).2).unwrap_or(0.0);
            rhs[i] = ag - ri.iter().map(|&(c, x)| x * a[c]).sum::<f64>();
            for (j, &tj) in held.iter().enumerate() {
                let rj = &d.impacts[tj].row;
                g[(i, j)] = ri
                    .iter()
                    .map(|&(c1, x1)| rj.iter().map(|&(c2, x2)| x1 * d.mass_inv[(c1, c2)] * x2).sum::<f64>())
                    .sum();
            }
        }
        if let Some(sol) = g.lu().solve(&rhs) {
            for (i, &ti) in held.iter().enumerate() {
                mu[ti] = sol[i];
            }
        }
        (a, mu)
    }

    /// Accelerations with the holding contacts enforced.
    pub fn acceleration(&self, d: &Dynamics, t: f64, q: &DVector<f64>, v: &DVector<f64>) -> DVector<f64> {
        let (mut a, mu) = self.multipliers(d, t, q, v);
        for (k, m) in mu.iter().enumerate() {
            if *m != 0.0 {
                for &(c, x) in &d.impacts[k].row {
                    for i in 0..d.n {
                        a[i] += d.mass_inv[(i, c)] * x * m;
                    }
                }
            }
        }
        a
    }

    /// The release function of a holding contact: `sign(gap) mu`, negative while the stop pushes.
    pub fn release_value(&self, d: &Dynamics, term: usize, t: f64, q: &DVector<f64>, v: &DVector<f64>) -> f64 {
        let (_, mu) = self.multipliers(d, t, q, v);
        d.impacts[term].impact.gap.signum() * mu[term]
    }

    /// The contact of `term` at `t`: an impact with the current restitution, or,
    /// when the rebound would fly for less than [`STICK_TIME_FRACTION`] of
    /// `horizon` (a chattering, Zeno sequence), a plastic impact after which the contact holds.
    pub fn contact(
        &mut self,
        d: &Dynamics,
        term: usize,
        t: f64,
        q: &DVector<f64>,
        v: &mut DVector<f64>,
        horizon: f64,
    ) -> ContactOutcome {
        let im = &d.impacts[term];
        let sign = im.impact.gap.signum();
        let (_, zd) = d.deformation(&im.row, im.ground, t, q, v);
        let approach = sign * zd;
        let a = d.acceleration(t, q, v);
        let ag = im.ground.map(|g| d.ground(g, t).2).unwrap_or(0.0);
        let push = sign * (im.row.iter().map(|&(c, x)| x * a[c]).sum::<f64>() - ag);
        let e = self.restitution[term];
        // stick when the rebound would last less than a tiny fraction of the run, or
        // rise less than double precision can resolve beside the gap (1e-10 of it)
        let rebound = e * approach;
        let stick = push > 0.0
            && (approach <= 0.0
                || 2.0 * rebound / push < STICK_TIME_FRACTION * horizon
                || rebound * rebound / (2.0 * push)
                    < STICK_HEIGHT_FRACTION * self.offset[term].abs().max(im.impact.gap.abs()));
        if approach <= 0.0 && !stick {
            return ContactOutcome::Graze;
        }
        let factor = if stick { 1.0 } else { 1.0 + e };
        let p = -factor * zd / im.inverse_mass;
        for &(c, x) in &im.row {
            for i in 0..d.n {
                v[i] += d.mass_inv[(i, c)] * x * p;
            }
        }
        let kept = if stick { 0.0 } else { e * e };
        let rec = crate::transient::ImpactRecord {
            t,
            link: im.link,
            velocity: approach.max(0.0),
            energy_lost: 0.5 * (1.0 - kept) * zd * zd / im.inverse_mass,
        };
        if stick {
            self.stuck[term] = true;
            ContactOutcome::Stick(rec)
        } else {
            self.draw(d, term);
            ContactOutcome::Bounce(rec)
        }
    }

    /// The contact of `term` lets go.
    pub fn release(&mut self, d: &Dynamics, term: usize) {
        self.stuck[term] = false;
        self.draw(d, term);
    }
}
