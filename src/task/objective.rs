//! The objective of the three-step strategy (seed 001, eqs. 52-60):
//!
//! $$F = F_1 + F_2 + F_3,$$
//! $$F_1 = P_1 [\text{any } PC_i \notin [PC_{\min i}, PC_{\max i}]] + \sum_i d(PC_i)^2,$$
//! $$F_2 = P_2 [\text{any } MQ_i \notin [MQ_{\min i}, MQ_{\max i}]] + \sum_i d(MQ_i)^2,$$
//! $$F_3 = \max_i |MQN_i|, \quad MQN_i = A_i + B_i MQ_i,$$
//!
//! with $d$ the distance outside the interval, $P_1 = 10^6$, $P_2 = 10^4$ and
//! $A_i, B_i$ mapping the binding interval onto $[-1, 1]$ (`normalize = "interval"`)
//! or $A_i = 0$, $B_i = 1/\max(|lo|, |hi|)$ (`"zero"`, the default).
//!
//! So that the levels keep their order for values of any size (any point with
//! $F_1 > 0$ above every point with $F_1 = 0$, any with $F_2 > 0$ above every
//! step-3 point, a failure above every simulated point), each sum of squared
//! violations and $|F_3|$ are [`bounded`]: unchanged up to half their room, then
//! growing ever more slowly towards it. The rooms ([`Penalties::rooms`](super::spec::Penalties::rooms))
//! are $P_2/2$ for $|F_3|$ (so $F_3$ is itself up to $P_2/4$ = 2500: max |MQN|
//! is 1 at the edge of the binding intervals), $(P_1 - 2P_2)/2$ for $F_2$'s
//! violations and $(P_\text{failed} - P_1 - 2P_2 - \text{room}_2)/2$ for
//! $F_1$'s. A criterion whose values run into the thousands wants larger penalties.
//!
//! With a criterion instead of minimized quantities, $F_3$ is the criterion's value. A point
//! whose simulation failed has $F_1$ = the `failed` penalty (1e7 by default) and
//! keeps its reason. Binding intervals enter only $F_3$, so a stored point is
//! re-scored under new ones from its state variables alone.

use std::collections::BTreeMap;

use exmex::prelude::*;

use super::spec::{Goal, Task};

/// The three parts of F.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Parts {
    /// Pure constraints.
    pub f1: f64,
    /// Side constraints of the minimized quantities.
    pub f2: f64,
    /// The compromise (max |MQN|) or the criterion.
    pub f3: f64,
}

impl Parts {
    /// F.
    pub fn total(&self) -> f64 {
        self.f1 + self.f2 + self.f3
    }

    /// The step of the strategy a point with these parts is in: 1 outside the
    /// pure-constraint region, 2 outside the side-constraint region, else 3.
    pub fn step(&self) -> u8 {
        if self.f1 > 0.0 {
            1
        } else if self.f2 > 0.0 {
            2
        } else {
            3
        }
    }
}

fn outside(v: f64, min: f64, max: f64) -> f64 {
    if v < min {
        min - v
    } else if v > max {
        v - max
    } else {
        0.0
    }
}

/// The penalty part of a group of bounds: `p0` if any is violated, plus the squared
/// violations bounded by `room` (see [`bounded`]).
fn penalty<'a>(p0: f64, room: f64, items: impl Iterator<Item = (f64, f64, f64)> + 'a) -> f64 {
    let mut any = false;
    let mut sum = 0.0;
    for (v, min, max) in items {
        let d = if v.is_nan() { f64::INFINITY } else { outside(v, min, max) };
        if d > 0.0 {
            any = true;
            sum += d * d;
        }
    }
    if any {
        p0 + bounded(sum, room)
    } else {
        0.0
    }
}

/// The sum of squared violations $u$ as it enters F, kept below `room`:
/// $u$ itself up to $h = \text{room}/2$, then
/// $h + (\text{room} - h)\,\bigl(1 - 1/(1 + \ln(1 + v))\bigr)$ with $v = (u - h)/(\text{room} - h)$,
/// which continues with slope 1, keeps increasing (slowly enough that violations up to
/// 1e12 stay apart in double precision) and never reaches `room`.
pub fn bounded(u: f64, room: f64) -> f64 {
    let h = room / 2.0;
    if u <= h {
        return u;
    }
    let v = (u - h) / (room - h);
    h + (room - h) * (1.0 - 1.0 / (1.0 + v.ln_1p()))
}

/// A criterion compiled once.
pub struct Scorer {
    criterion: Option<(exmex::FlatEx<f64>, Vec<String>)>,
}

impl Scorer {
    /// Compile the task's criterion, if it has one.
    pub fn new(task: &Task) -> Result<Scorer, String> {
        let criterion = match &task.goal {
            Goal::Criterion { braced, vars, .. } => {
                Some((exmex::parse::<f64>(braced).map_err(|e| e.to_string())?, vars.clone()))
            }
            Goal::Minimize(_) => None,
        };
        Ok(Scorer { criterion })
    }

    /// The parts of F for simulated state variables (`None`: the simulation failed),
    /// under `bindings` (name -> interval) overriding the task's.
    pub fn score(
        &self,
        task: &Task,
        state: Option<&BTreeMap<String, f64>>,
        bindings: &BTreeMap<String, [f64; 2]>,
    ) -> Parts {
        match state {
            Some(st) => self.score_by(task, Some(&|s: &str| st.get(s).copied().unwrap_or(f64::NAN)), bindings),
            None => self.score_by(task, None, bindings),
        }
    }

    /// [`Scorer::score`] with the state variables read by `get` (NaN where absent).
    pub fn score_by(
        &self,
        task: &Task,
        get: Option<&dyn Fn(&str) -> f64>,
        bindings: &BTreeMap<String, [f64; 2]>,
    ) -> Parts {
        match get {
            Some(get) => self.score_reads(task, Some(&|i: usize| get(self.read_name(task, i))), bindings),
            None => self.score_reads(task, None, bindings),
        }
    }

    /// The name of the `i`-th state variable F reads: the constraints' in order, then the
    /// minimized quantities', then the criterion's variables ([`Scorer::reads`]).
    fn read_name<'t>(&'t self, task: &'t Task, i: usize) -> &'t str {
        let c = task.constraints.len();
        let mqs = task.minimized();
        if i < c {
            &task.constraints[i].state
        } else if i < c + mqs.len() {
            &mqs[i - c].side.state
        } else {
            self.criterion.as_ref().map(|(_, v)| v[i - c - mqs.len()].as_str()).unwrap_or("")
        }
    }

    /// Every state variable F reads, in the order [`Scorer::score_reads`] asks for them.
    pub fn reads(&self, task: &Task) -> Vec<String> {
        let n = task.constraints.len()
            + task.minimized().len()
            + self.criterion.as_ref().map(|(_, v)| v.len()).unwrap_or(0);
        (0..n).map(|i| self.read_name(task, i).to_string()).collect()
    }

    /// [`Scorer::score`] with the `i`-th of [`Scorer::reads`] given by `get(i)` (NaN where
    /// absent): resolve the names once, score many points.
    pub fn score_reads(
        &self,
        task: &Task,
        get: Option<&dyn Fn(usize) -> f64>,
        bindings: &BTreeMap<String, [f64; 2]>,
    ) -> Parts {
        let Some(get) = get else {
            return Parts { f1: task.penalties.failed, f2: 0.0, f3: 0.0 };
        };
        let p = &task.penalties;
        let (room1, room2, room3) = p.rooms();
        let c = task.constraints.len();
        let f1 = penalty(p.pure, room1, task.constraints.iter().enumerate().map(|(i, b)| (get(i), b.min, b.max)));
        let mqs = task.minimized();
        let f2 = penalty(p.side, room2, mqs.iter().enumerate().map(|(k, m)| (get(c + k), m.side.min, m.side.max)));
        let f3 = match &self.criterion {
            Some((expr, vars)) => {
                let vals: Vec<f64> = (0..vars.len()).map(|j| get(c + mqs.len() + j)).collect();
                expr.eval(&vals).unwrap_or(f64::NAN)
            }
            None => mqs
                .iter()
                .enumerate()
                .map(|(k, m)| {
                    let b = bindings.get(&m.name).copied().unwrap_or(m.binding);
                    m.normalized(get(c + k), b).abs()
                })
                .fold(0.0, |a: f64, b: f64| if a.is_nan() || b.is_nan() { f64::NAN } else { a.max(b) }),
        };
        // an undefined compromise (a state the analyses could not give) ranks with the failures
        if !f3.is_finite() {
            return Parts { f1: p.failed, f2, f3: 0.0 };
        }
        Parts { f1, f2, f3: f3.signum() * bounded(f3.abs(), room3) }
    }
}
