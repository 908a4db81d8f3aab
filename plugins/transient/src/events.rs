//! What transient methods share: the switching functions of a model (law
//! breakpoints and impact gaps), bracketed root finding, and the impact law.
//!
//! Every switching function is oriented so that the allowed side is negative;
//! an event is its reaching zero from below. A function that has just fired is
//! *disarmed* until it is seen strictly negative again, so an event exactly at
//! a restart is never found twice.

use imita_core::dynamics::{ContactOutcome, Contacts, Dynamics};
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

/// A root of `f` in `[a, b]` with `f(a) f(b) <= 0`, where `f` gives the value and
/// its derivative: Newton's steps kept inside the shrinking bracket, bisection
/// where a step would leave it or converge too slowly (Numerical Recipes' `rtsafe`).
/// Quadratic convergence: about half the evaluations of [`brent`] on the smooth
/// switching functions of an analytic solution.
pub fn newton_bracketed(mut f: impl FnMut(f64) -> (f64, f64), a: f64, b: f64, fa: f64, fb: f64, tol: f64) -> f64 {
    if fa == 0.0 {
        return a;
    }
    if fb == 0.0 {
        return b;
    }
    let (mut lo, mut hi) = if fa < 0.0 { (a, b) } else { (b, a) };
    // a secant guess to start
    let mut x = a - fa * (b - a) / (fb - fa);
    if !(x > a.min(b) && x < a.max(b)) {
        x = 0.5 * (a + b);
    }
    let mut dxold = (b - a).abs();
    let mut dx = dxold;
    let (mut g, mut dg) = f(x);
    for _ in 0..200 {
        if g == 0.0 {
            return x;
        }
        let newton_leaves = ((x - hi) * dg - g) * ((x - lo) * dg - g) > 0.0;
        if newton_leaves || (2.0 * g).abs() > (dxold * dg).abs() {
            dxold = dx;
            dx = 0.5 * (hi - lo);
            x = lo + dx;
        } else {
            dxold = dx;
            dx = g / dg;
            x -= dx;
        }
        if dx.abs() <= tol {
            return x;
        }
        (g, dg) = f(x);
        if g < 0.0 {
            lo = x;
        } else {
            hi = x;
        }
    }
    x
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
    let (rv, ra) = row_rates(d, &l.row, l.ground, t, v, &a);
    if l.on_rate || rv == 0.0 {
        ra
    } else {
        rv
    }
}

/// Rate and acceleration of a deformation along `row` (its ground motion included),
/// from the velocities `v` and accelerations `a`.
fn row_rates(
    d: &Dynamics,
    row: &[(usize, f64)],
    ground: Option<usize>,
    t: f64,
    v: &DVector<f64>,
    a: &DVector<f64>,
) -> (f64, f64) {
    let (_, vg, ag) = ground.map(|g| d.ground(g, t)).unwrap_or_default();
    (row.iter().map(|&(c, x)| x * v[c]).sum::<f64>() - vg, row.iter().map(|&(c, x)| x * a[c]).sum::<f64>() - ag)
}

/// The scale against which an impact term's gap function is zero "within rounding":
/// its contact offset and the sizes of the displacements along its row.
fn impact_scale(contacts: &Contacts, d: &Dynamics, term: usize, q: &DVector<f64>) -> f64 {
    contacts.offset[term].abs() + d.impacts[term].row.iter().map(|&(c, a)| (a * q[c]).abs()).sum::<f64>()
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

/// The state a run starts from: the model's initial state with every stop it
/// touches resolved the same way by every method.
///
/// - A body inside a stop (its gap function positive beyond rounding) is an
///   error naming the link and the penetration, or, with `push_out`, is moved
///   onto the stop along the link by the least mass-weighted change
///   $\Delta q = -g\,A^{-1} r^T / (r A^{-1} r^T)$.
/// - A body at a stop moving into it takes the impact at `t = 0` (restitution,
///   or a holding contact when it rests against the stop and is pushed into it).
/// - A body at a stop moving away leaves it: its watch starts disarmed.
pub fn start(
    p: &imita_core::transient::TransientProblem,
    contacts: &mut Contacts,
    impacts: &mut Vec<imita_core::transient::ImpactRecord>,
) -> Result<(DVector<f64>, DVector<f64>), AnalysisError> {
    let d = &p.dynamics;
    let (mut q, mut v) = (d.q0.clone(), d.v0.clone());
    for (term, im) in d.impacts.iter().enumerate() {
        let sign = im.impact.gap.signum();
        let (z, _) = d.deformation(&im.row, im.ground, 0.0, &q, &v);
        let g = sign * z - contacts.offset[term];
        if g <= 1e-12 * impact_scale(contacts, d, term, &q) {
            continue;
        }
        let name = &p.model.links[im.link].name;
        if !p.settings.push_out {
            return Err(AnalysisError::Numerical(format!(
                "link {name}: the initial state is inside the stop by {g:.6e} (deformation {z:.6e}, contact at {:.6e}); \
                 move the [initial] displacement onto or outside the stop, or ask for it to be pushed out",
                sign * contacts.offset[term]
            )));
        }
        for &(c, x) in &im.row {
            for i in 0..d.n {
                q[i] -= d.mass_inv[(i, c)] * x * sign * g / im.inverse_mass;
            }
        }
    }
    for term in 0..d.impacts.len() {
        let w = Watch::Impact { term };
        let g = switching_value(d, &[], contacts, w, 0.0, &q, &v);
        let im = &d.impacts[term];
        let scale = impact_scale(contacts, d, term, &q);
        if g > 1e-12 * scale {
            let name = &p.model.links[im.link].name;
            return Err(AnalysisError::Numerical(format!(
                "link {name}: pushing the initial state out of one stop left it inside this one by {g:.6e}"
            )));
        }
        let (_, zd) = d.deformation(&im.row, im.ground, 0.0, &q, &v);
        if g.abs() <= 1e-12 * scale && im.impact.gap.signum() * zd >= 0.0 {
            match contacts.contact(d, term, 0.0, &q, &mut v, p.settings.t_end) {
                ContactOutcome::Bounce(r) | ContactOutcome::Stick(r) => impacts.push(r),
                ContactOutcome::Graze => {}
            }
        }
    }
    Ok((q, v))
}

/// Whether watch `w` sits on its switch at a state (within rounding of its own
/// scale), and if so where the motion takes it: `Some(+1)` across (an event
/// now), `Some(-1)` back to the allowed side, `Some(0)` nowhere (at rest on it).
/// The rate decides, then the acceleration (exact for breakpoints and impacts,
/// whose functions are linear in the state), then a finite difference.
pub fn on_switch(
    d: &Dynamics,
    bps: &[Vec<f64>],
    contacts: &Contacts,
    w: Watch,
    t: f64,
    q: &DVector<f64>,
    v: &DVector<f64>,
) -> Option<f64> {
    let g = switching_value(d, bps, contacts, w, t, q, v);
    let row_scale = |row: &[(usize, f64)]| row.iter().map(|&(c, a)| (a * q[c]).abs() + (a * v[c]).abs()).sum::<f64>();
    let scale = match w {
        Watch::Breakpoint { law, index, .. } => bps[law][index].abs() + row_scale(&d.laws[law].row),
        Watch::Impact { term } => contacts.offset[term].abs() + row_scale(&d.impacts[term].row),
        _ => 0.0,
    };
    if scale > 0.0 && g.abs() > 1e-11 * scale || scale == 0.0 && g != 0.0 {
        return None;
    }
    let a = contacts.acceleration(d, t, q, v);
    let (rate, accel) = match w {
        Watch::Breakpoint { law, up, .. } => {
            let l = &d.laws[law];
            let (rv, ra) = row_rates(d, &l.row, l.ground, t, v, &a);
            let s = if up { 1.0 } else { -1.0 };
            if l.on_rate {
                (s * ra, 0.0)
            } else {
                (s * rv, s * ra)
            }
        }
        Watch::Impact { term } => {
            let im = &d.impacts[term];
            let (rv, ra) = row_rates(d, &im.row, im.ground, t, v, &a);
            let s = im.impact.gap.signum();
            (s * rv, s * ra)
        }
        _ => {
            // along the motion's Taylor path, over a step far below any of its time scales
            let vmax = v.amax().max(1e-300);
            let eps = 1e-7 * (q.amax().max(1e-12) / vmax).min(1.0);
            let at = |e: f64| {
                let qe = q + v * e + &a * (0.5 * e * e);
                let ve = v + &a * e;
                switching_value(d, bps, contacts, w, t + e, &qe, &ve)
            };
            let (g1, g2) = (at(eps), at(2.0 * eps));
            (g1 - g, g2 - 2.0 * g1 + g)
        }
    };
    let floor = 1e-12 * (scale + v.amax() + a.amax());
    if rate.abs() > floor * 1e-3 {
        Some(rate.signum())
    } else if accel.abs() > floor * 1e-3 {
        Some(accel.signum())
    } else {
        Some(0.0)
    }
}

/// After a start or an event: which watches are armed (strictly on the allowed side,
/// or on their switch heading back and so armed once strictly negative), and the
/// first one due now (on its switch heading across). `fired` and its twin start disarmed.
pub fn arm(
    d: &Dynamics,
    bps: &[Vec<f64>],
    contacts: &Contacts,
    ws: &[Watch],
    fired: Option<Watch>,
    t: f64,
    q: &DVector<f64>,
    v: &DVector<f64>,
) -> (Vec<bool>, Option<usize>) {
    let mut due = None;
    let armed = ws
        .iter()
        .enumerate()
        .map(|(wi, &w)| {
            if fired.is_some_and(|f| same_switch(w, f)) {
                return false;
            }
            match on_switch(d, bps, contacts, w, t, q, v) {
                Some(h) => {
                    if h > 0.0 && due.is_none() {
                        due = Some(wi);
                    }
                    false
                }
                None => {
                    let g = switching_value(d, bps, contacts, w, t, q, v);
                    if g >= 0.0 && due.is_none() {
                        due = Some(wi);
                    }
                    g < 0.0
                }
            }
        })
        .collect();
    (armed, due)
}

/// What a watch's event does to the run: a law changes segment (a switch counted),
/// an impact changes the velocities `v` by its impulse (recorded), a holding contact
/// lets go, a force switches. Every method applies its events through here.
#[allow(clippy::too_many_arguments)]
pub fn fire(
    p: &imita_core::transient::TransientProblem,
    contacts: &mut Contacts,
    sol: &mut imita_core::transient::Recorder<'_>,
    segs: &mut [usize],
    gates: &mut [bool],
    w: Watch,
    t: f64,
    q: &DVector<f64>,
    v: &mut DVector<f64>,
) {
    let d = &p.dynamics;
    match w {
        Watch::Breakpoint { law, up, .. } => {
            sol.switches += 1;
            if up {
                segs[law] += 1;
            } else {
                segs[law] -= 1;
            }
        }
        Watch::Impact { term } => match contacts.contact(d, term, t, q, v, p.settings.t_end) {
            ContactOutcome::Bounce(r) | ContactOutcome::Stick(r) => sol.impacts.push(r),
            ContactOutcome::Graze => {}
        },
        Watch::Release { term } => contacts.release(d, term),
        Watch::Gate { forcing, turn_on } => gates[forcing] = turn_on,
        Watch::Clock { .. } => {}
    }
}
