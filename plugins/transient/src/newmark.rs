//! `newmark`: the average-acceleration Newmark method ($\gamma = 1/2$,
//! $\beta = 1/4$) with a fixed step `dt`, Newton iterations on the tangent of
//! the nonlinear laws, and impacts located by linear interpolation inside the
//! step. The structural-dynamics baseline: second order, unconditionally
//! stable, no event location at breakpoints.

use imita_core::transient::{Recorder, Samples, TransientProblem, TransientSolution};
use imita_core::{AnalysisError, Context, Solver, Unsupported};
use nalgebra::DVector;

use crate::events::{breakpoints, switching_value, too_many_events, Watch};
use imita_core::dynamics::{ContactOutcome, Contacts};

/// The Newmark method.
#[derive(Debug, Clone, Copy, Default)]
pub struct Newmark;

const BETA: f64 = 0.25;
const GAMMA: f64 = 0.5;

struct State {
    q: DVector<f64>,
    v: DVector<f64>,
    a: DVector<f64>,
}

fn step(p: &TransientProblem, st: &State, t: f64, h: f64) -> Result<State, AnalysisError> {
    let d = &p.dynamics;
    let sys = &d.system;
    let mut q = &st.q + &st.v * h + &st.a * (0.5 * h * h);
    let kin = |q: &DVector<f64>| {
        let a = (q - &st.q - &st.v * h) / (BETA * h * h) - &st.a * (0.5 / BETA - 1.0);
        let v = &st.v + (&st.a * (1.0 - GAMMA) + &a * GAMMA) * h;
        (v, a)
    };
    let scale = st.q.amax().max(q.amax()).max(1e-300);
    for _ in 0..50 {
        let (v, a) = kin(&q);
        let r = &sys.mass * &a - d.force(t + h, &q, &v);
        // tangent: A / (beta h^2) + gamma / (beta h) B_t + K_t
        let mut kt = &sys.stiffness + &sys.damping * (GAMMA / (BETA * h)) + &sys.mass / (BETA * h * h);
        for (i, l) in d.laws.iter().enumerate() {
            let x = d.law_argument(i, t + h, &q, &v);
            let ds = l.law.slope(x) - l.slope0;
            let w = if l.on_rate { ds * GAMMA / (BETA * h) } else { ds };
            for &(c1, a1) in &l.row {
                for &(c2, a2) in &l.row {
                    kt[(c1, c2)] += w * a1 * a2;
                }
            }
        }
        let dq =
            kt.lu().solve(&(-r)).ok_or_else(|| AnalysisError::Singular { what: "newmark tangent matrix".into() })?;
        q += &dq;
        if dq.amax() <= 1e-13 * scale.max(q.amax()) {
            let (v, a) = kin(&q);
            return Ok(State { q, v, a });
        }
    }
    Err(AnalysisError::NoConvergence { what: format!("newmark: Newton iterations at t = {t}") })
}

impl Solver<TransientProblem> for Newmark {
    fn name(&self) -> &'static str {
        "newmark"
    }

    fn supports(&self, _p: &TransientProblem) -> Result<(), Unsupported> {
        Ok(())
    }

    fn accuracy(&self) -> imita_core::Accuracy {
        imita_core::Accuracy::FixedOrder(2)
    }

    /// The average-acceleration rule's phase error is $(\omega h)^2 / 12$ per radian, so
    /// over the run about $\omega t_{end} (\omega h)^2 / 12$ of the motion, taken at the
    /// fastest frequency ([`imita_core::dynamics::Dynamics::frequency_bound`]).
    fn meets(&self, p: &TransientProblem) -> Result<(), Unsupported> {
        let s = &p.settings;
        let w = p.dynamics.frequency_bound();
        let e = w * s.t_end * (w * s.dt).powi(2) / 12.0;
        if e <= s.tolerance {
            Ok(())
        } else {
            Err(Unsupported(format!(
                "fixed order 2 at dt = {}: estimated error {e:.1e} of the motion (omega_max = {w:.3e} rad/s) \
                 above the tolerance {:.0e}; name it (--method newmark) or take dt below {:.1e}",
                s.dt,
                s.tolerance,
                (12.0 * s.tolerance / (w.powi(3) * s.t_end)).sqrt()
            )))
        }
    }

    fn solve(&self, p: &TransientProblem, _ctx: &Context<'_>) -> Result<TransientSolution, AnalysisError> {
        let d = &p.dynamics;
        let s = &p.settings;
        let bps = breakpoints(d);
        let samples = Samples::of(s);
        let mut sol = Recorder::new(p, self.name())?;
        let mut contacts = Contacts::new(d, s.seed);
        let (q0, v0) = crate::events::start(p, &mut contacts, &mut sol.impacts)?;
        if contacts.stuck.iter().any(|&b| b) {
            return Err(AnalysisError::Unsupported {
                method: "newmark".into(),
                reason:
                    "the initial state rests against a stop that holds it: a holding contact needs stitching or rk45"
                        .into(),
            });
        }
        let a0 = d.acceleration(0.0, &q0, &v0);
        let mut segs = crate::events::initial_segments(d, &bps, 0.0, &q0, &v0);
        let mut st = State { q: q0, v: v0, a: a0 };
        sol.push(0.0, st.q.clone(), st.v.clone());
        let mut events = 0usize;
        for k in 1..samples.len() {
            let (t_a, t_b) = (samples.at(k - 1), samples.at(k));
            let mut t = t_a;
            while t < t_b - 1e-12 * t_b {
                let h = t_b - t;
                let mut next = step(p, &st, t, h)?;
                // impacts: locate by linear interpolation of the gap function, step to it, jump
                let mut hit: Option<(f64, usize)> = None;
                for term in 0..d.impacts.len() {
                    let w = Watch::Impact { term };
                    let g0 = switching_value(d, &bps, &contacts, w, t, &st.q, &st.v);
                    let g1 = switching_value(d, &bps, &contacts, w, t + h, &next.q, &next.v);
                    if g0 < 0.0 && g1 >= 0.0 {
                        let th = g0 / (g0 - g1);
                        if hit.is_none_or(|(x, _)| th < x) {
                            hit = Some((th, term));
                        }
                    }
                }
                if let Some((th, term)) = hit {
                    let he = (th * h).max(1e-12 * h);
                    let mut at = step(p, &st, t, he)?;
                    t += he;
                    match contacts.contact(d, term, t, &at.q, &mut at.v, s.t_end) {
                        ContactOutcome::Bounce(r) => sol.impacts.push(r),
                        ContactOutcome::Graze => {}
                        ContactOutcome::Stick(_) => {
                            return Err(AnalysisError::Unsupported {
                                method: "newmark".into(),
                                reason: format!(
                                "impacts chatter to rest at t = {t:.9} s: a holding contact needs stitching or rk45"
                            ),
                            })
                        }
                    }
                    at.a = d.acceleration(t, &at.q, &at.v);
                    st = at;
                    events += 1;
                    if events > s.max_events {
                        return Err(too_many_events(s.max_events, t));
                    }
                    continue;
                }
                for (i, seg) in segs.iter_mut().enumerate() {
                    let x = d.law_argument(i, t + h, &next.q, &next.v);
                    let now = crate::events::segment(&bps[i], x, 0.0);
                    if now != *seg {
                        sol.switches += now.abs_diff(*seg);
                        *seg = now;
                    }
                }
                next.a = d.acceleration(t + h, &next.q, &next.v);
                st = next;
                t = t_b;
            }
            sol.push(t_b, st.q.clone(), st.v.clone());
        }
        Ok(sol.finish())
    }
}
