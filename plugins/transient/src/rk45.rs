//! `rk45`: adaptive Dormand-Prince 5(4) with its 4th-order dense output, and
//! event location at every switch and impact on that dense output (Brent),
//! checked at interior points of each step so that two sign changes inside one
//! step are not missed.

use imita_core::dynamics::{Contacts, Dynamics};
use imita_core::transient::{Recorder, Samples, TransientProblem, TransientSolution};
use imita_core::{AnalysisError, Context, Solver, Unsupported};
use nalgebra::DVector;

use crate::events::{
    arm, breakpoints, brent, clock_times, fire, initial_gates, initial_segments, switching_value, too_many_events,
    watches, Watch,
};

/// The Dormand-Prince integrator.
#[derive(Debug, Clone, Copy, Default)]
pub struct Rk45;

const C: [f64; 7] = [0.0, 0.2, 0.3, 0.8, 8.0 / 9.0, 1.0, 1.0];
const A: [[f64; 6]; 7] = [
    [0.0; 6],
    [0.2, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
    [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
    [19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0, 0.0, 0.0],
    [9017.0 / 3168.0, -355.0 / 33.0, 46732.0 / 5247.0, 49.0 / 176.0, -5103.0 / 18656.0, 0.0],
    [35.0 / 384.0, 0.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0],
];
const E: [f64; 7] =
    [71.0 / 57600.0, 0.0, -71.0 / 16695.0, 71.0 / 1920.0, -17253.0 / 339200.0, 22.0 / 525.0, -1.0 / 40.0];
const D: [f64; 7] = [
    -12715105075.0 / 11282082432.0,
    0.0,
    87487479700.0 / 32700410799.0,
    -10690763975.0 / 1880347072.0,
    701980252875.0 / 199316789632.0,
    -1453857185.0 / 822651844.0,
    69997945.0 / 29380423.0,
];

fn rhs(d: &Dynamics, contacts: &Contacts, t: f64, y: &DVector<f64>) -> DVector<f64> {
    let n = d.n;
    let q = y.rows(0, n).into_owned();
    let v = y.rows(n, n).into_owned();
    let a = contacts.acceleration(d, t, &q, &v);
    let mut out = DVector::zeros(2 * n);
    out.rows_mut(0, n).copy_from(&v);
    out.rows_mut(n, n).copy_from(&a);
    out
}

/// Dense output of one step: y(t0 + theta h).
struct Dense {
    r: [DVector<f64>; 5],
}

impl Dense {
    fn at(&self, th: f64) -> DVector<f64> {
        let th1 = 1.0 - th;
        &self.r[0] + (&self.r[1] + (&self.r[2] + (&self.r[3] + &self.r[4] * th1) * th) * th1) * th
    }
}

fn split(y: &DVector<f64>, n: usize) -> (DVector<f64>, DVector<f64>) {
    (y.rows(0, n).into_owned(), y.rows(n, n).into_owned())
}

impl Solver<TransientProblem> for Rk45 {
    fn name(&self) -> &'static str {
        "rk45"
    }

    fn supports(&self, _p: &TransientProblem) -> Result<(), Unsupported> {
        Ok(())
    }

    fn accuracy(&self) -> imita_core::Accuracy {
        imita_core::Accuracy::Adaptive
    }

    fn solve(&self, p: &TransientProblem, _ctx: &Context<'_>) -> Result<TransientSolution, AnalysisError> {
        let d = &p.dynamics;
        let s = &p.settings;
        let n = d.n;
        let rtol = s.tolerance;
        let atol = s.tolerance * 1e-6;
        let bps = breakpoints(d);
        let samples = Samples::of(s);
        let mut sol = Recorder::new(p, "rk45")?;
        let mut contacts = Contacts::new(d, s.seed);
        let (q, v) = crate::events::start(p, &mut contacts, &mut sol.impacts)?;
        let mut y = DVector::zeros(2 * n);
        y.rows_mut(0, n).copy_from(&q);
        y.rows_mut(n, n).copy_from(&v);
        let mut t = 0.0;
        let f0 = rhs(d, &contacts, t, &y);
        let mut segs = initial_segments(d, &bps, t, &q, &v);
        let mut gates = initial_gates(d, t, &q, &v);
        let mut ws = watches(d, &bps, &segs, &contacts.stuck, &gates, t);
        ws.retain(|w| !matches!(w, Watch::Clock { .. }));
        let (mut armed, mut due) = arm(d, &bps, &contacts, &ws, None, t, &q, &v);
        let mut next_sample = 0;
        while next_sample < samples.len() && samples.at(next_sample) <= 0.0 {
            sol.push(samples.at(next_sample), q.clone(), v.clone());
            next_sample += 1;
        }
        let wmax = d.frequencies().fold(0.0, f64::max);
        let mut h = (s.dt).min(if wmax > 0.0 { 0.05 / wmax } else { s.dt }).min(s.t_end.max(1e-300)) * 0.1;
        let mut k1 = f0;
        let mut events = 0usize;
        let t_end = s.t_end;
        let mut steps = 0usize;
        // the event of watch `wi` at the state `y`, time `t`: applied, the watches rebuilt (the
        // function that fired, or its twin across the breakpoint, starts disarmed)
        macro_rules! event {
            ($wi:expr) => {{
                events += 1;
                if events > s.max_events {
                    return Err(too_many_events(s.max_events, t));
                }
                let fired = ws[$wi];
                let (q, mut v) = split(&y, n);
                fire(p, &mut contacts, &mut sol, &mut segs, &mut gates, fired, t, &q, &mut v);
                y.rows_mut(n, n).copy_from(&v);
                ws = watches(d, &bps, &segs, &contacts.stuck, &gates, t);
                ws.retain(|w| !matches!(w, Watch::Clock { .. }));
                (armed, due) = arm(d, &bps, &contacts, &ws, Some(fired), t, &q, &v);
                k1 = rhs(d, &contacts, t, &y);
            }};
        }
        while t < t_end * (1.0 - 1e-15) {
            if let Some(wi) = due.take() {
                // a watch on its switch heading across: its event now, before any step
                event!(wi);
                h = h.min(1e-3 * t_end.max(1e-300));
                continue;
            }
            steps += 1;
            if steps > 100_000_000 {
                return Err(AnalysisError::NoConvergence { what: "rk45: more than 1e8 steps".into() });
            }
            h = h.min(t_end - t);
            // a window opening or closing: land exactly on it (the right-hand side jumps there)
            let clock = clock_times(d, t).first().copied().filter(|&c| c < t_end && t + h >= c);
            if let Some(c) = clock {
                h = c - t;
            }
            let mut k: Vec<DVector<f64>> = vec![k1.clone()];
            for st in 1..7 {
                let mut yi = y.clone();
                for (j, kj) in k.iter().enumerate() {
                    if A[st][j] != 0.0 {
                        yi.axpy(h * A[st][j], kj, 1.0);
                    }
                }
                // landing on a window boundary: the step sees the left limit of the jump
                let ts = match clock {
                    Some(c) => (t + C[st] * h).min(c.next_down()),
                    None => t + C[st] * h,
                };
                k.push(rhs(d, &contacts, ts, &yi));
            }
            let mut y1 = y.clone();
            for (j, kj) in k.iter().enumerate().take(6) {
                if A[6][j] != 0.0 {
                    y1.axpy(h * A[6][j], kj, 1.0);
                }
            }
            let mut err = 0.0;
            for i in 0..2 * n {
                let e: f64 = (0..7).map(|j| E[j] * k[j][i]).sum::<f64>() * h;
                let sc = atol + rtol * y[i].abs().max(y1[i].abs());
                err += (e / sc).powi(2);
            }
            let err = (err / (2 * n) as f64).sqrt();
            if !err.is_finite() {
                return Err(AnalysisError::Numerical(format!("rk45: non-finite state at t = {t}")));
            }
            if err > 1.0 {
                h *= (0.9 * err.powf(-0.2)).max(0.2);
                if h < 1e-14 * t.max(1e-300) {
                    return Err(AnalysisError::NoConvergence { what: format!("rk45: step size underflow at t = {t}") });
                }
                continue;
            }
            let r2 = &y1 - &y;
            let r3 = &k[0] * h - &r2;
            let r4 = &r2 - &k[6] * h - &r3;
            let mut r5 = DVector::zeros(2 * n);
            for (j, kj) in k.iter().enumerate() {
                if D[j] != 0.0 {
                    r5.axpy(h * D[j], kj, 1.0);
                }
            }
            let dense = Dense { r: [y.clone(), r2, r3, r4, r5] };
            // events on the dense output
            let tt = t;
            let g_at = |w: Watch, th: f64| {
                let yy = dense.at(th);
                let (q, v) = split(&yy, n);
                switching_value(d, &bps, &contacts, w, tt + th * h, &q, &v)
            };
            let mut first: Option<(f64, usize)> = None;
            for (wi, &w) in ws.iter().enumerate() {
                let mut th_prev = 0.0;
                let mut g_prev = g_at(w, 0.0);
                let mut arm = armed[wi];
                for th in [0.25, 0.5, 0.75, 1.0] {
                    let g = g_at(w, th);
                    if !arm {
                        if g < 0.0 {
                            arm = true;
                        }
                    } else if g >= 0.0 && g_prev < 0.0 {
                        let root = brent(|x| g_at(w, x), th_prev, th, g_prev, g, 1e-15);
                        if first.is_none_or(|(r, _)| root < r) {
                            first = Some((root, wi));
                        }
                        break;
                    }
                    th_prev = th;
                    g_prev = g;
                }
                armed[wi] = arm;
            }
            let th_end = first.map(|(r, _)| r).unwrap_or(1.0);
            let t_stop = t + th_end * h;
            while next_sample < samples.len() && samples.at(next_sample) <= t_stop + 1e-12 * t_stop.abs() {
                let th = ((samples.at(next_sample) - t) / h).clamp(0.0, 1.0);
                let (q, v) = split(&dense.at(th), n);
                sol.push(samples.at(next_sample), q, v);
                next_sample += 1;
            }
            let h_next = h * (0.9 * err.max(1e-10).powf(-0.2)).clamp(0.2, 5.0);
            match first {
                None => {
                    t = clock.unwrap_or(t + h);
                    y = y1;
                    k1 = if clock.is_some() {
                        ws = watches(d, &bps, &segs, &contacts.stuck, &gates, t);
                        ws.retain(|w| !matches!(w, Watch::Clock { .. }));
                        let (q, v) = split(&y, n);
                        (armed, due) = arm(d, &bps, &contacts, &ws, None, t, &q, &v);
                        rhs(d, &contacts, t, &y)
                    } else {
                        k[6].clone()
                    };
                }
                Some((th, wi)) => {
                    t = t_stop;
                    y = dense.at(th);
                    event!(wi);
                }
            }
            // restart small after an event, so that a quick return across the same switch is seen
            h = if first.is_some() { h_next.min(0.05 * h) } else { h_next };
        }
        while next_sample < samples.len() {
            let (q, v) = split(&y, n);
            sol.push(samples.at(next_sample), q, v);
            next_sample += 1;
        }
        Ok(sol.finish())
    }
}
