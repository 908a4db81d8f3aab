//! What transient methods share: the switching functions of a model (law
//! breakpoints and impact gaps), bracketed root finding, and the impact law.
//!
//! Every switching function is oriented so that the allowed side is negative;
//! an event is its reaching zero from below. A function that has just fired is
//! *disarmed* until it is seen strictly negative again, so an event exactly at
//! a restart is never found twice.

use imita_core::dynamics::{Contacts, Dynamics};
use imita_core::AnalysisError;
use nalgebra::DVector;

/// Brent's method for a root of `f` in `[a, b]` with `f(a) f(b) <= 0`.
pub fn brent(mut f: impl FnMut(f64) -> f64, mut a: f64, mut b: f64, mut fa: f64, mut fb: f64, tol: f64) -> f64 {
    if fa == 0.0 {
        return a;
    }
    if fb == 0.0 {
        return b;
    }
    let (mut c, mut fc) = (a, fa);
    let mut d = b - a;
    let mut e = d;
    for _ in 0..200 {
        if (fb > 0.0) == (fc > 0.0) {
            c = a;
            fc = fa;
            d = b - a;
            e = d;
        }
        if fc.abs() < fb.abs() {
            a = b;
            b = c;
            c = a;
            fa = fb;
            fb = fc;
            fc = fa;
        }
        let tol1 = 2.0 * f64::EPSILON * b.abs() + 0.5 * tol;
        let xm = 0.5 * (c - b);
        if xm.abs() <= tol1 || fb == 0.0 {
            return b;
        }
        if e.abs() >= tol1 && fa.abs() > fb.abs() {
            let s = fb / fa;
            let (mut p, mut q);
            if a == c {
                p = 2.0 * xm * s;
                q = 1.0 - s;
            } else {
                let qq = fa / fc;
                let r = fb / fc;
                p = s * (2.0 * xm * qq * (qq - r) - (b - a) * (r - 1.0));
                q = (qq - 1.0) * (r - 1.0) * (s - 1.0);
            }
            if p > 0.0 {
                q = -q;
            }
            p = p.abs();
            if 2.0 * p < (3.0 * xm * q - (tol1 * q).abs()).min((e * q).abs()) {
                e = d;
                d = p / q;
            } else {
                d = xm;
                e = d;
            }
        } else {
            d = xm;
            e = d;
        }
        a = b;
        fa = fb;
        b += if d.abs() > tol1 { d } else { tol1 * xm.signum() };
        fb = f(b);
    }
    b
}

/// What a switching function watches.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Watch {
    /// Law `law` leaving its segment through breakpoint `index` (upward if `up`).
    Breakpoint {
        /// The law (index into `Dynamics::laws`).
        law: usize,
        /// The breakpoint's index in the law's sorted breakpoints.
        index: usize,
        /// Whether the crossing is upward.
        up: bool,
    },
    /// Impact term `term` closing its gap.
    Impact {
        /// Index into `Dynamics::impacts`.
        term: usize,
    },
    /// A holding contact `term` whose stop would have to pull: it lets go.
    Release {
        /// Index into `Dynamics::impacts`.
        term: usize,
    },
    /// A state-controlled force switching on (or off).
    Gate {
        /// Index into `Dynamics::forcings`.
        forcing: usize,
        /// Whether it switches on.
        turn_on: bool,
    },
    /// A time at which a force's window opens or closes.
    Clock {
        /// The time (s).
        time: f64,
    },
}

/// Sorted breakpoints of every law.
pub fn breakpoints(d: &Dynamics) -> Vec<Vec<f64>> {
    d.laws
        .iter()
        .map(|l| {
            let mut b = l.law.breakpoints();
            b.sort_by(f64::total_cmp);
            b
        })
        .collect()
}

/// The segment of `x` among sorted breakpoints (`rate` decides at a breakpoint).
pub fn segment(bp: &[f64], x: f64, rate: f64) -> usize {
    bp.iter().filter(|&&b| b < x || (b == x && rate > 0.0)).count()
}

/// Whether two watches guard the same breakpoint (in either direction) or the same impact.
pub fn same_switch(a: Watch, b: Watch) -> bool {
    match (a, b) {
        (Watch::Breakpoint { law: l1, index: i1, .. }, Watch::Breakpoint { law: l2, index: i2, .. }) => {
            l1 == l2 && i1 == i2
        }
        (
            Watch::Impact { term: a } | Watch::Release { term: a },
            Watch::Impact { term: b } | Watch::Release { term: b },
        ) => a == b,
        (Watch::Gate { forcing: a, .. }, Watch::Gate { forcing: b, .. }) => a == b,
        _ => false,
    }
}

/// Where a law's argument is heading: its rate, or (when that is zero) the rate of the rate.
pub fn argument_trend(d: &Dynamics, i: usize, t: f64, q: &DVector<f64>, v: &DVector<f64>) -> f64 {
    let l = &d.laws[i];
    let a = d.acceleration(t, q, v);
    let (_, vg, ag) = l.ground.map(|g| d.ground(g, t)).unwrap_or_default();
    let rv: f64 = l.row.iter().map(|&(c, x)| x * v[c]).sum::<f64>() - vg;
    let ra: f64 = l.row.iter().map(|&(c, x)| x * a[c]).sum::<f64>() - ag;
    if l.on_rate || rv == 0.0 {
        ra
    } else {
        rv
    }
}

/// The segment of every law at a state; at a breakpoint, the side the motion heads to.
pub fn initial_segments(d: &Dynamics, bps: &[Vec<f64>], t: f64, q: &DVector<f64>, v: &DVector<f64>) -> Vec<usize> {
    (0..d.laws.len()).map(|i| segment(&bps[i], d.law_argument(i, t, q, v), argument_trend(d, i, t, q, v))).collect()
}

/// The state switches of the forcings at a state: on while the probe is on its side.
pub fn initial_gates(d: &Dynamics, t: f64, q: &DVector<f64>, v: &DVector<f64>) -> Vec<bool> {
    (0..d.forcings.len())
        .map(|f| match (&d.forcings[f].when, d.probe_value(f, t, q, v)) {
            (Some(p), Some(x)) => {
                if p.above {
                    x > 0.0
                } else {
                    x < 0.0
                }
            }
            _ => true,
        })
        .collect()
}

/// Window boundaries after `t`, ascending.
pub fn clock_times(d: &Dynamics, t: f64) -> Vec<f64> {
    let mut out: Vec<f64> =
        d.forcings.iter().filter_map(|f| f.window).flat_map(|(a, b)| [a, b]).filter(|&x| x > t).collect();
    out.sort_by(f64::total_cmp);
    out.dedup();
    out
}

/// The switching functions active while each law is in `segments`, the contacts
/// are as in `stuck` and the state switches as in `gates`, at time `t`.
pub fn watches(
    d: &Dynamics,
    bps: &[Vec<f64>],
    segments: &[usize],
    stuck: &[bool],
    gates: &[bool],
    t: f64,
) -> Vec<Watch> {
    let mut out = Vec::new();
    for (law, (bp, &j)) in bps.iter().zip(segments).enumerate() {
        if j > 0 {
            out.push(Watch::Breakpoint { law, index: j - 1, up: false });
        }
        if j < bp.len() {
            out.push(Watch::Breakpoint { law, index: j, up: true });
        }
    }
    for term in 0..d.impacts.len() {
        out.push(if stuck[term] { Watch::Release { term } } else { Watch::Impact { term } });
    }
    for (forcing, f) in d.forcings.iter().enumerate() {
        if f.when.is_some() {
            out.push(Watch::Gate { forcing, turn_on: !gates[forcing] });
        }
    }
    if let Some(&time) = clock_times(d, t).first() {
        out.push(Watch::Clock { time });
    }
    out
}

/// The value of a switching function at a state (allowed side negative).
pub fn switching_value(
    d: &Dynamics,
    bps: &[Vec<f64>],
    contacts: &Contacts,
    w: Watch,
    t: f64,
    q: &DVector<f64>,
    v: &DVector<f64>,
) -> f64 {
    match w {
        Watch::Breakpoint { law, index, up } => {
            let x = d.law_argument(law, t, q, v);
            let b = bps[law][index];
            if up {
                x - b
            } else {
                b - x
            }
        }
        Watch::Impact { term } => {
            let im = &d.impacts[term];
            let (z, _) = d.deformation(&im.row, im.ground, t, q, v);
            im.impact.gap.signum() * z - contacts.offset[term]
        }
        Watch::Release { term } => contacts.release_value(d, term, t, q, v),
        Watch::Gate { forcing, turn_on } => {
            let x = d.probe_value(forcing, t, q, v).unwrap_or(-1.0);
            let above = d.forcings[forcing].when.as_ref().is_none_or(|p| p.above);
            if above == turn_on {
                x
            } else {
                -x
            }
        }
        Watch::Clock { time } => t - time,
    }
}

/// Error for too many events.
pub fn too_many_events(limit: usize, t: f64) -> AnalysisError {
    AnalysisError::NoConvergence {
        what: format!("more than {limit} switches and impacts before t = {t:.9} s (impacts accumulating: a Zeno sequence?); raise max_events or check the model"),
    }
}
