//! The results as JSON values: one shape for every front (`imita ... --json` prints these;
//! the Python package turns the same values into dictionaries and numpy arrays), so a
//! number reaches a user the same, bit for bit, whichever way they asked.

use std::collections::BTreeMap;
use std::sync::Arc;

use imita_core::C64;

use imita_core::model::{End, Model};
use serde_json::{json, Map, Value};

use imita_core::eigen::EigenProblem;
use imita_registry::{Candidate, CostSource};

use crate::{EigenSolution, OutputStats, RandomProblem, RandomSolution, Registry, TransientSolution};

fn end_name(m: &Model, e: End) -> String {
    match e {
        End::Body(b) => m.bodies[b].name.clone(),
        End::Ground => "ground".into(),
    }
}

/// A model's summary (`imita check --json`): coordinates, links and their laws,
/// excitations, outputs, features and the bodies attached to nothing.
pub fn check(m: &Model) -> Value {
    let f = m.features();
    let links: Vec<_> = m
        .links
        .iter()
        .map(|l| {
            json!({"name": l.name, "bodies": [m.bodies[l.first].name, end_name(m, l.second)],
                   "characteristic": l.characteristic.as_ref().map(|c| c.law.kind().to_string()),
                   "damping_characteristic": l.damping_characteristic.as_ref().map(|c| c.law.kind().to_string())})
        })
        .collect();
    let exc: Vec<_> = m.excitations.iter().map(|e| json!({"name": e.name, "law": e.law.kind()})).collect();
    let outs: Vec<_> = m.outputs.iter().map(|o| json!({"name": o.name, "kind": o.kind.as_str()})).collect();
    json!({"model": m.name, "structure": m.structure.as_str(), "coordinates": m.coordinates(),
        "links": links, "excitations": exc, "outputs": outs,
        "features": {"n": f.n, "n_h": f.n_h, "n_p": f.n_p, "n_nonlinear": f.n_nonlinear},
        "unattached_bodies": m.unattached_bodies()})
}

/// An eigen analysis (`imita eigen --json`): the method and every mode's decay rate `mu`,
/// damped angular frequency `nu`, frequencies and damping ratio (`null` for a rigid mode),
/// `nu / omega` when an excitation frequency is given, and the shape by coordinate as
/// `[re, im]` when it was asked for.
pub fn eigen(m: &Model, sol: &EigenSolution, omega: Option<f64>) -> Value {
    let coords = m.coordinates();
    serde_json::to_value(EigenJson::new(&coords, sol, omega)).expect("an eigen analysis serializes")
}

/// The eigen analysis of [`eigen`] as it serializes, borrowing the solution: the command
/// line writes it straight to its output (an order-1000 model's shapes are half a million
/// numbers, which as a [`Value`] tree cost a sixth of `imita eigen --shapes`). Its fields are
/// in the order of [`eigen`]'s keys, so both print the same text.
#[derive(serde::Serialize)]
pub struct EigenJson<'a> {
    method: &'a str,
    modes: Vec<ModeJson<'a>>,
}

#[derive(serde::Serialize)]
struct ModeJson<'a> {
    damping_ratio: Option<f64>,
    frequency_hz: f64,
    mu: f64,
    natural_frequency_hz: f64,
    nu: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    nu_over_omega: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    shape: Option<ShapeJson<'a>>,
}

/// A mode's shape as a JSON object from coordinate name to `[re, im]`, its keys in sorted
/// order (as a `BTreeMap` gives them; the order is sorted once for all modes).
struct ShapeJson<'a> {
    coords: &'a [String],
    order: Arc<[usize]>,
    shape: &'a [C64],
}

impl ShapeJson<'_> {
    fn entries(&self) -> impl Iterator<Item = (usize, [f64; 2])> + '_ {
        self.order.iter().enumerate().filter(|&(_, &i)| i < self.shape.len()).map(|(k, &i)| {
            let z = self.shape[i];
            (k, [z.re, z.im])
        })
    }
}

impl serde::Serialize for ShapeJson<'_> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_map(self.entries().map(|(k, z)| (self.coords[self.order[k]].as_str(), z)))
    }
}

impl<'a> EigenJson<'a> {
    /// The analysis `sol` of a model with coordinates `coords`, at excitation frequency `omega`.
    pub fn new(coords: &'a [String], sol: &'a EigenSolution, omega: Option<f64>) -> EigenJson<'a> {
        let mut order: Vec<usize> = (0..coords.len()).collect();
        order.sort_by(|&i, &j| coords[i].cmp(&coords[j]));
        order.dedup_by(|i, j| coords[*i] == coords[*j]);
        let order: Arc<[usize]> = order.into();
        let modes = sol
            .modes
            .iter()
            .map(|md| ModeJson {
                damping_ratio: md.damping_ratio,
                frequency_hz: md.frequency_hz,
                mu: md.mu,
                natural_frequency_hz: md.natural_frequency_hz,
                nu: md.nu,
                nu_over_omega: omega.map(|w| md.nu / w),
                shape: md.shape.as_ref().map(|shape| ShapeJson { coords, order: order.clone(), shape }),
            })
            .collect();
        EigenJson { method: &sol.method, modes }
    }

    /// Writes the analysis as `serde_json::to_writer_pretty` would, byte for byte, with the
    /// modes rendered in parallel and each shape's keys escaped once for all modes (an
    /// order-1000 model's shapes are 32 MB of text: 0.1 s through serde_json on one thread).
    pub fn write_pretty<W: std::io::Write>(&self, out: &mut W) -> std::io::Result<()> {
        use rayon::prelude::*;
        let keys: Vec<Vec<u8>> = match self.modes.iter().find_map(|m| m.shape.as_ref()) {
            Some(shape) => {
                shape.order.iter().map(|&i| serde_json::to_vec(&shape.coords[i])).collect::<Result<_, _>>()?
            }
            None => Vec::new(),
        };
        let rendered: Vec<Vec<u8>> = self.modes.par_iter().map(|mode| mode.render(&keys)).collect();
        out.write_all(b"{\n  \"method\": ")?;
        serde_json::to_writer(&mut *out, self.method)?;
        out.write_all(b",\n  \"modes\": ")?;
        if rendered.is_empty() {
            return out.write_all(b"[]\n}");
        }
        out.write_all(b"[\n")?;
        for (i, mode) in rendered.iter().enumerate() {
            if i > 0 {
                out.write_all(b",\n")?;
            }
            out.write_all(mode)?;
        }
        out.write_all(b"\n  ]\n}")
    }
}

impl ModeJson<'_> {
    /// The mode as serde_json's pretty printer writes it at depth 2 of the document,
    /// `keys` the shape's escaped keys in order.
    fn render(&self, keys: &[Vec<u8>]) -> Vec<u8> {
        // serde_json's own number text (and `null` for a missing or non-finite value)
        fn number(buf: &mut Vec<u8>, x: Option<f64>) {
            serde_json::to_writer(&mut *buf, &x).expect("a number serializes into memory");
        }
        let entries = self.shape.as_ref().map_or(0, |s| s.shape.len().min(keys.len()));
        let mut buf = Vec::with_capacity(256 + entries * 72);
        buf.extend_from_slice(b"    {");
        let scalars = [
            ("damping_ratio", Some(self.damping_ratio)),
            ("frequency_hz", Some(Some(self.frequency_hz))),
            ("mu", Some(Some(self.mu))),
            ("natural_frequency_hz", Some(Some(self.natural_frequency_hz))),
            ("nu", Some(Some(self.nu))),
            ("nu_over_omega", self.nu_over_omega.map(Some)),
        ];
        let mut first = true;
        for (name, value) in scalars {
            let Some(value) = value else { continue };
            buf.extend_from_slice(if first { b"\n      \"" } else { b",\n      \"" });
            first = false;
            buf.extend_from_slice(name.as_bytes());
            buf.extend_from_slice(b"\": ");
            number(&mut buf, value);
        }
        if let Some(shape) = &self.shape {
            buf.extend_from_slice(b",\n      \"shape\": {");
            let mut any = false;
            for (k, [re, im]) in shape.entries() {
                buf.extend_from_slice(if any { b",\n        " } else { b"\n        " });
                any = true;
                buf.extend_from_slice(&keys[k]);
                buf.extend_from_slice(b": [\n          ");
                number(&mut buf, Some(re));
                buf.extend_from_slice(b",\n          ");
                number(&mut buf, Some(im));
                buf.extend_from_slice(b"\n        ]");
            }
            buf.extend_from_slice(if any { b"\n      }" } else { b"}" });
        }
        buf.extend_from_slice(b"\n    }");
        buf
    }
}

/// A stationary random response (`imita random --json`): means, the dispersion matrix
/// (covariance about the mean) by coordinate, the rms of every coordinate and output, the
/// correlation matrices at the lags asked for, and Monte Carlo's 95% half-widths.
pub fn random(m: &Model, p: &RandomProblem, sol: &RandomSolution) -> Value {
    let coords = m.coordinates();
    let n = coords.len();
    let square =
        |a: &nalgebra::DMatrix<f64>| -> Vec<Vec<f64>> { (0..n).map(|i| (0..n).map(|j| a[(i, j)]).collect()).collect() };
    let mean = |i: usize| sol.mean.as_ref().map_or(0.0, |m| m[i]);
    let mut rms = Map::new();
    for (i, c) in coords.iter().enumerate() {
        rms.insert(c.clone(), json!((sol.dispersion[(i, i)].max(0.0) + mean(i).powi(2)).sqrt()));
    }
    for (name, r) in imita_core::random::output_rms(p, sol) {
        if let Some(r) = r {
            rms.insert(name, json!(r));
        }
    }
    let means: Vec<f64> = (0..n).map(mean).collect();
    let mut v = json!({"method": sol.method, "coordinates": coords, "mean": means,
        "dispersion": square(&sol.dispersion), "rms": rms, "iterations": sol.iterations, "ignored": p.ignored});
    if !p.tau.is_empty() {
        let k: Vec<Vec<Vec<f64>>> = sol.correlation.iter().map(square).collect();
        v["correlation"] = json!({"tau": p.tau, "kqq": k});
    }
    if let Some(c) = &sol.confidence {
        v["confidence_95"] = json!(square(c));
    }
    if let Some(c) = &sol.mean_confidence {
        v["mean_confidence_95"] = json!(c.iter().collect::<Vec<_>>());
    }
    if let Some(r) = sol.residual {
        v["residual"] = json!(r);
    }
    v
}

/// The impacts of a transient in the window `[skip, t_end]`: how many, the energy and power
/// lost, and per period of the excitation where there is one harmonic frequency.
pub struct ImpactSummary {
    /// Impacts at `t >= skip`.
    pub in_window: usize,
    /// Energy they lost (J).
    pub energy: f64,
    /// That energy per second of the window (W).
    pub power: f64,
    /// The period of the one harmonic excitation frequency, if there is exactly one.
    pub period: Option<f64>,
    /// Impacts per such period.
    pub per_period: Option<f64>,
}

/// [`ImpactSummary`] of a solution.
pub fn impacts(m: &Model, sol: &TransientSolution, skip: f64, t_end: f64) -> ImpactSummary {
    let window: Vec<_> = sol.impacts.iter().filter(|i| i.t >= skip).collect();
    let energy: f64 = window.iter().map(|i| i.energy_lost).sum();
    let power = energy / (t_end - skip);
    let mut freqs: Vec<f64> =
        m.excitations.iter().filter_map(|e| e.law.harmonics()).flatten().map(|h| h.1).filter(|w| *w > 0.0).collect();
    freqs.dedup();
    let period = (freqs.len() == 1 && m.excitations.iter().all(|e| !e.law.is_random()))
        .then(|| 2.0 * std::f64::consts::PI / freqs[0]);
    let per_period = period.map(|p| window.len() as f64 / ((t_end - skip) / p));
    ImpactSummary { in_window: window.len(), energy, power, period, per_period }
}

/// A transient (`imita simulate --json`): the kept samples `t`, `q` and `v` by coordinate,
/// the switches, every output's statistics over `[skip, t_end]` and the impacts.
pub fn transient(m: &Model, sol: &TransientSolution, stats: &[(String, OutputStats)], skip: f64, t_end: f64) -> Value {
    let coords = m.coordinates();
    let series = |x: &Vec<nalgebra::DVector<f64>>| -> Map<String, Value> {
        coords.iter().enumerate().map(|(i, c)| (c.clone(), json!(x.iter().map(|v| v[i]).collect::<Vec<_>>()))).collect()
    };
    let outs: Map<String, Value> = stats.iter().map(|(n, s)| (n.clone(), json!(s))).collect();
    let i = impacts(m, sol, skip, t_end);
    json!({"method": sol.method, "t": sol.t, "q": series(&sol.q), "v": series(&sol.v),
        "switches": sol.switches, "outputs": outs,
        "impacts": {"count": sol.impacts.len(), "in_window": i.in_window, "energy_lost": i.energy,
                    "power_lost": i.power, "excitation_period": i.period, "per_period": i.per_period,
                    "list": sol.impacts}})
}

/// Every registered method (`imita methods --json`).
pub fn methods(r: &Registry) -> Value {
    let list: Vec<_> = r
        .methods()
        .iter()
        .map(|m| {
            json!({"name": m.name, "kind": m.kind.as_str(), "origin": m.origin.to_string(),
            "version": m.version, "description": m.description, "handles": m.handles})
        })
        .collect();
    json!({ "methods": list })
}

/// Every run in the results database (`imita runs --json`): its task, evaluations, series,
/// step, state, start (seconds since the epoch), binding intervals, best stored F and
/// whether any stored design satisfies every pure constraint (F1 = 0).
pub fn runs(store: &imita_registry::Results) -> Result<Value, imita_registry::ResultsError> {
    let mut list = Vec::new();
    for m in store.runs()? {
        let (f, feasible) = best_stored(store, &m.id)?;
        list.push(json!({"run": m.id, "task": m.task_file, "evaluations": m.evaluations, "series": m.series,
               "step": m.step, "status": m.status, "created": m.created, "bindings": m.bindings,
               "best_f": f, "feasible": feasible}));
    }
    Ok(json!({ "runs": list }))
}

/// A run's best stored F (under the intervals it was stored with) and whether any stored
/// design satisfies every pure constraint (F1 = 0).
pub fn best_stored(
    store: &imita_registry::Results,
    run: &str,
) -> Result<(Option<f64>, bool), imita_registry::ResultsError> {
    let (_, pts) = store.points_raw(run)?;
    let f = pts.iter().map(|p| p.f1 + p.f2 + p.f3).filter(|f| f.is_finite()).min_by(f64::total_cmp);
    Ok((f, pts.iter().any(|p| p.failure.is_none() && p.f1 == 0.0)))
}

/// Every stored point of a run as columns (`imita export`'s table): `seq`, `series`, each
/// design variable as `x.<name>`, `F`, `F1`, `F2`, `F3` scored under the binding intervals
/// now in force, `failure` (`null` where the point simulated) and each state variable
/// (`null` where it failed); `order` lists the columns in that order.
pub fn points(task: &crate::task::Task, rows: &[imita_registry::PointRow]) -> Value {
    let mut cols: BTreeMap<String, Vec<Value>> = BTreeMap::new();
    let mut order: Vec<String> = vec!["seq".into(), "series".into()];
    order.extend(task.variables.iter().map(|v| format!("x.{}", v.name)));
    order.extend(["F", "F1", "F2", "F3", "failure"].map(String::from));
    order.extend(task.states.iter().cloned());
    for r in rows {
        let mut push = |k: &str, v: Value| cols.entry(k.to_string()).or_default().push(v);
        push("seq", json!(r.seq));
        push("series", json!(r.series));
        for (v, x) in task.variables.iter().zip(&r.x) {
            push(&format!("x.{}", v.name), json!(x));
        }
        push("F", json!(r.f1 + r.f2 + r.f3));
        push("F1", json!(r.f1));
        push("F2", json!(r.f2));
        push("F3", json!(r.f3));
        push("failure", json!(r.failure));
        for s in &task.states {
            let v = r.state.get(s).filter(|_| r.failure.is_none());
            push(s, json!(v));
        }
    }
    let columns: Map<String, Value> =
        order.iter().map(|k| (k.clone(), Value::Array(cols.remove(k).unwrap_or_default()))).collect();
    // (an object's keys come out sorted: `order` keeps the table's)
    json!({ "columns": columns, "order": order, "points": rows.len() })
}

/// A search's outcome (`imita search --json`): the searcher, the best extreme, every
/// distinct extreme found (best first), the evaluations and series made, and why it stopped.
pub fn search(searcher: &str, out: &imita_core::search::Outcome) -> Value {
    json!({"searcher": searcher, "best": out.extremes.first(), "extremes": out.extremes,
           "evaluations": out.evaluations, "series": out.series, "stop": format!("{:?}", out.stop).to_lowercase()})
}

/// One candidate of a choice (`selector explain --json`): its accuracy class, the predicted
/// seconds of a problem of `work` units and where the prediction comes from, or why it is
/// refused; whether auto may choose it and `train` times it.
pub fn candidate(c: &Candidate, work: f64) -> Value {
    let mut v = candidate_prediction(c, work);
    v["automatic"] = json!(c.automatic);
    v["trained"] = json!(c.trained);
    v
}

/// [`candidate`] without the selection contract.
pub fn candidate_prediction(c: &Candidate, work: f64) -> Value {
    match &c.prediction {
        Ok(p) => {
            let (source, records) = match p.source {
                CostSource::Fitted(k) => ("fitted", k),
                CostSource::Prior => ("prior", 0),
            };
            if !(p.seconds * work).is_finite() {
                return json!({"name": c.name, "accuracy": c.accuracy.to_string(), "not_chosen_automatically":
                    "no finite cost: it runs only when named (--method)"});
            }
            json!({"name": c.name, "accuracy": c.accuracy.to_string(), "predicted_seconds": p.seconds * work,
                   "source": source, "records": records})
        }
        Err(r) => json!({"name": c.name, "accuracy": c.accuracy.to_string(), "refused": r}),
    }
}

/// What `selector explain` shows: for each kind of analysis its candidates best first with
/// the work of the problem in the prediction's units, and each linear-algebra operation's.
pub struct Explained {
    /// `(kind, candidates, work)`.
    pub kinds: Vec<(String, Vec<Candidate>, f64)>,
    /// `(operation at its order, candidates)`.
    pub linalg: Vec<(String, Vec<Candidate>)>,
}

/// The selector's candidates for every kind of analysis of `m` (the transient with `settings`).
pub fn explain_candidates(
    engine: &crate::Engine,
    m: &Model,
    settings: crate::TransientSettings,
) -> Result<Explained, imita_core::AnalysisError> {
    let f = m.features();
    let mut kinds: Vec<(String, Vec<Candidate>, f64)> = Vec::new();
    let system = engine.assemble(m)?;
    let eigen = EigenProblem { system: system.clone(), features: f, shapes: false };
    kinds.push(("eigen".into(), engine.registry().candidates(&eigen), 1.0));
    match imita::RandomProblem::new(m, system, 1e-10) {
        Ok(p) => kinds.push(("random".into(), engine.registry().candidates(&p), 1.0)),
        Err(e) => {
            let all = Candidate {
                name: "(all)".into(),
                prediction: Err(e.to_string()),
                accuracy: imita::core::Accuracy::Unstated,
                automatic: true,
                trained: true,
            };
            kinds.push(("random".into(), vec![all], 1.0))
        }
    }
    let tp = engine.transient_problem(m, settings)?;
    let work = imita::core::Problem::work(&tp);
    kinds.push(("transient".into(), engine.registry().candidates(&tp), work));
    let linalg: Vec<_> = imita::registry::selector::LINALG_OPS
        .iter()
        .map(|op| {
            let order = if op.ends_with("spd") { f.n } else { 2 * f.n };
            let f = imita::core::Features { n: order, ..Default::default() };
            let mut c: Vec<Candidate> = engine
                .registry()
                .of_kind(imita::core::MethodKind::Linalg)
                .filter(|m| {
                    let has =
                        |b: Box<dyn imita::core::DenseLinalg>| imita::registry::selector::backend_has(b.as_ref(), op);
                    engine.registry().linalg(&m.name).map(has).unwrap_or(false)
                })
                .map(|m| Candidate {
                    name: m.name.clone(),
                    prediction: Ok(engine.registry().selector().predict(op, m, &f)),
                    accuracy: imita::core::Accuracy::Exact,
                    automatic: true,
                    trained: true,
                })
                .collect();
            c.sort_by(|a, b| {
                let s = |c: &Candidate| c.prediction.as_ref().map(|p| p.seconds).unwrap_or(f64::INFINITY);
                s(a).total_cmp(&s(b))
            });
            (format!("{op} (order {order})"), c)
        })
        .collect();
    Ok(Explained { kinds, linalg })
}

/// [`Explained`] as `selector explain --json` prints it: the model, its features, the
/// machine, and each kind's choice and candidates.
pub fn explain(m: &Model, e: &Explained) -> Value {
    let mut out = Map::new();
    for (k, c, w) in e.kinds.iter() {
        let choice = c.iter().find(|c| c.prediction.is_ok()).map(|c| c.name.clone());
        let list: Vec<_> = c.iter().map(|c| candidate(c, *w)).collect();
        out.insert(k.clone(), json!({"choice": choice, "candidates": list}));
    }
    for (k, c) in &e.linalg {
        let list: Vec<_> = c.iter().map(|c| candidate(c, 1.0)).collect();
        out.insert(k.clone(), json!({"choice": c.first().map(|c| c.name.clone()), "candidates": list}));
    }
    json!({"model": m.name, "features": m.features(), "machine": imita_registry::store::machine_fingerprint(), "kinds": out})
}

/// Non-finite numbers as `null` (JSON has no NaN).
fn finite_or_null(v: f64) -> Value {
    if v.is_finite() {
        json!(v)
    } else {
        Value::Null
    }
}

/// What the dashboard's run page is built on: the run's state, its task's variables, constraints and
/// minimized quantities with their intervals in force, and the report `show --json` prints.
pub fn run_page(
    stored: &crate::task::run::Stored,
    points: &crate::task::rebind::StoredPoints,
    parts: &[crate::task::Parts],
    report: &crate::task::RunReport,
) -> Value {
    let t = &stored.task;
    let m = &stored.meta;
    let in_force: BTreeMap<String, ([f64; 2], bool)> =
        t.bindings_in_force(&m.bindings).into_iter().map(|(n, b, set)| (n, (b, set))).collect();
    let minimized: Vec<Value> = t
        .minimized()
        .iter()
        .map(|q| {
            let (b, set) = in_force.get(&q.name).copied().unwrap_or((q.binding, false));
            json!({ "name": q.name, "state": q.side.state, "side": [finite_or_null(q.side.min), finite_or_null(q.side.max)],
                "unit": q.side.unit, "task_binding": q.binding, "binding": b, "rebound": set,
                "normalize": format!("{:?}", q.normalize).to_lowercase() })
        })
        .collect();
    let best = parts.iter().copied().min_by(|a, b| a.total().total_cmp(&b.total()));
    json!({
        "run": m.id, "status": m.status, "task_file": m.task_file, "task": t.name, "created": m.created,
        "evaluations": m.evaluations, "series": m.series, "step": m.step, "rebinds": m.rebinds,
        "bindings": m.bindings, "max_evals": t.max_evals,
        "best_parts": best.map(|p| json!({"F": p.total(), "F1": p.f1, "F2": p.f2, "F3": p.f3})),
        "variables": t.variables.iter().map(|x| json!({"name": x.name, "min": x.min, "max": x.max})).collect::<Vec<_>>(),
        "constraints": t.constraints.iter().map(|c| json!({"state": c.state, "min": finite_or_null(c.min), "max": finite_or_null(c.max), "unit": c.unit})).collect::<Vec<_>>(),
        "minimized": minimized,
        "criterion": matches!(t.goal, crate::task::spec::Goal::Criterion { .. }),
        "states": points.names,
        "report": report,
    })
}

/// Every stored point from `from` on: sequence number, F and step under the intervals in
/// force, and the design vector by variable (columns).
pub fn point_columns(
    task: &crate::task::Task,
    points: &crate::task::rebind::StoredPoints,
    parts: &[crate::task::Parts],
    from: usize,
) -> Value {
    let from = from.min(points.len());
    let raw = &points.raw[from..];
    let parts = &parts[from..];
    let dims = task.variables.len();
    let x: Vec<Vec<Value>> = (0..dims)
        .map(|k| raw.iter().map(|p| finite_or_null(p.x.get(k).copied().unwrap_or(f64::NAN))).collect())
        .collect();
    json!({
        "from": from,
        "seq": raw.iter().map(|p| p.seq).collect::<Vec<_>>(),
        "F": parts.iter().map(|p| finite_or_null(p.total())).collect::<Vec<_>>(),
        "step": parts.iter().map(|p| p.step()).collect::<Vec<_>>(),
        "x": x,
    })
}

/// One state variable over every stored point (`null` where a point failed).
pub fn state_column(points: &crate::task::rebind::StoredPoints, name: &str) -> Option<Value> {
    if !points.names.iter().any(|n| n == name) {
        return None;
    }
    Some(
        json!({ "name": name, "values": (0..points.len()).map(|i| finite_or_null(points.get(i, name))).collect::<Vec<_>>() }),
    )
}

/// The dashboard's preview of new binding intervals: the report `resume --binding ...
/// --max-evals 0` gives (`Engine::rebound`), every stored point's F and step under them, and
/// the server's time in milliseconds.
/// With `arrays` false, F and step are left out (the dashboard takes them as binary arrays).
pub fn preview(report: &crate::task::RunReport, parts: &[crate::task::Parts], ms: f64, arrays: bool) -> Value {
    let mut v = json!({ "report": report, "server_ms": ms, "points": parts.len() });
    if arrays {
        v["F"] = parts.iter().map(|p| finite_or_null(p.total())).collect();
        v["step"] = parts.iter().map(|p| p.step()).collect();
    }
    v
}

/// `YYYY-MM-DD HH:MM` (UTC) of seconds since the Unix epoch, as the fronts show a run's start.
pub fn utc_minute(secs: u64) -> String {
    let days = (secs / 86_400) as i64;
    let (h, m) = ((secs % 86_400) / 3600, (secs % 3600) / 60);
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let mo = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(mo <= 2);
    format!("{y:04}-{mo:02}-{d:02} {h:02}:{m:02}")
}

#[cfg(test)]
mod tests {
    use super::*;
    use imita_core::eigen::Mode;
    use imita_core::C64;
    use nalgebra::DVector;

    /// The parallel writer prints what serde_json's pretty printer prints for the whole
    /// document: with shapes, without them, with `nu / omega`, and with no modes at all.
    #[test]
    fn parallel_eigen_json_is_serde_jsons_pretty_text() {
        let coords: Vec<String> = ["b0.x", "b1.x", "b\"2\".x"].iter().map(|s| s.to_string()).collect();
        let shape = DVector::from_vec(vec![C64::new(1.0, 0.0), C64::new(-0.25, 1e-17), C64::new(3.5e-9, -2.0)]);
        let modes = vec![
            Mode::from_eigenvalue(C64::new(-0.5, 12.0), Some(&shape)),
            Mode::from_eigenvalue(C64::new(0.0, 0.0), Some(&shape)),
            Mode::from_eigenvalue(C64::new(-3.0, 0.0), None),
        ];
        for (modes, omega) in [(modes.clone(), None), (modes, Some(7.0)), (vec![], None)] {
            let sol = EigenSolution { method: "state-space".into(), modes };
            let doc = EigenJson::new(&coords, &sol, omega);
            let mut ours = Vec::new();
            doc.write_pretty(&mut ours).unwrap();
            let theirs = serde_json::to_vec_pretty(&doc).unwrap();
            assert_eq!(String::from_utf8(ours).unwrap(), String::from_utf8(theirs).unwrap());
        }
    }
}
