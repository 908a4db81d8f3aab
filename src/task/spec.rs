//! The task file (TOML) -> a validated [`Task`]: design variables resolved to
//! places in the model text, analyses with the state variables they produce,
//! pure constraints, minimized quantities or a criterion, the searcher.
//! The schema is in `docs/task-format.md`; errors name file, line, key and
//! what was expected, like the model parser's.

use std::collections::BTreeSet;
use std::path::Path;

use imita_core::model::Model;
use imita_core::reader::{Document, Table, Value};
use imita_core::transient::TransientSettings;
use imita_core::ModelError;

use super::design::{nearby, Slot, Template};

/// A design variable.
#[derive(Debug, Clone)]
pub struct Variable {
    /// Its name.
    pub name: String,
    /// Where it writes in the model (`None`: it only enters derived quantities).
    pub slot: Option<Slot>,
    /// Lower bound.
    pub min: f64,
    /// Upper bound.
    pub max: f64,
}

/// A model number computed from the design variables (`m3 = ratio * m2`, `gap = -delta`).
#[derive(Debug, Clone)]
pub struct Derived {
    /// Where it writes in the model.
    pub slot: Slot,
    /// The expression as written.
    pub text: String,
    /// The compiled expression.
    pub expr: exmex::FlatEx<f64>,
    /// Index of each of its variables (in exmex's order) among the design variables.
    pub vars: Vec<usize>,
}

/// What an analysis computes.
#[derive(Debug, Clone)]
pub enum AnalysisKind {
    /// Eigen analysis: `<name>.f<k>` (natural frequencies in Hz, ascending), `<name>.zeta<k>`.
    Eigen,
    /// Transient over `[skip, t_end]`: `<name>.<output>.min|max|swing|rms`, `<name>.impacts`, `<name>.impact_power`.
    Transient {
        /// Method (`None`: the selector's choice).
        method: Option<String>,
        /// Time settings.
        settings: TransientSettings,
    },
    /// Stationary random response: `<name>.<output or coordinate>.rms`.
    Random {
        /// Method (`None`: the selector's choice).
        method: Option<String>,
    },
}

/// An analysis made at every trial point.
#[derive(Debug, Clone)]
pub struct Analysis {
    /// Its name (the prefix of its state variables).
    pub name: String,
    /// What it computes.
    pub kind: AnalysisKind,
    /// Fixed values written into the model for this analysis only (a load case).
    pub sets: Vec<(Slot, f64)>,
}

/// A two-sided bound on a state variable (either side may be open).
#[derive(Debug, Clone, PartialEq)]
pub struct Bound {
    /// The state variable.
    pub state: String,
    /// Lower limit.
    pub min: f64,
    /// Upper limit.
    pub max: f64,
    /// The unit the report prints beside the value (`unit = "mm"`; empty: none).
    pub unit: String,
}

/// How a minimized quantity is normalized.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Normalize {
    /// The binding interval maps to [-1, 1] (the seed's eq. 59): for a quantity that
    /// should sit inside an interval (a frequency about a target), not one made small.
    Interval,
    /// Zero stays zero and the binding interval's larger magnitude maps to 1 (the default:
    /// a minimized quantity's ideal value is zero).
    Zero,
}

/// A minimized quantity with side constraints and a binding interval.
#[derive(Debug, Clone, PartialEq)]
pub struct Minimized {
    /// Its name (the state variable unless given).
    pub name: String,
    /// Side constraints.
    pub side: Bound,
    /// Binding interval.
    pub binding: [f64; 2],
    /// Normalization.
    pub normalize: Normalize,
}

impl Minimized {
    /// `MQN = A + B MQ`.
    pub fn normalized(&self, mq: f64, binding: [f64; 2]) -> f64 {
        let [lo, hi] = binding;
        match self.normalize {
            Normalize::Interval => {
                let b = 2.0 / (hi - lo);
                -1.0 - b * lo + b * mq
            }
            Normalize::Zero => mq / lo.abs().max(hi.abs()),
        }
    }
}

/// What the search makes small.
#[derive(Debug, Clone)]
pub enum Goal {
    /// Minimized quantities (F3 = max |MQN|).
    Minimize(Vec<Minimized>),
    /// One criterion: an expression over state variables (F3 = its value).
    Criterion {
        /// The expression as written (state names may be written plainly).
        text: String,
        /// The state variables it reads, in exmex's variable order.
        vars: Vec<String>,
        /// The expression with every state name in braces.
        braced: String,
    },
}

/// The penalty constants of eqs. 55 and 58 and the level of a failed simulation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Penalties {
    /// PENALT1_0 (default 1e6).
    pub pure: f64,
    /// PENALT2_0 (default 1e4).
    pub side: f64,
    /// F1 of a point whose simulation failed (default 1e7: below every simulated point).
    pub failed: f64,
}

impl Penalties {
    /// The rooms `(F1, F2, F3)` of the bounded parts (see [`super::objective::bounded`]):
    /// |F3| below `side / 2`, so every step-2 point (F2 >= `side`) is above every step-3 point;
    /// F2 plus F3 below `pure - side / 2`, the least F of a step-1 point; F1 + F2 + F3 below `failed`.
    /// Each room takes half of the gap it may use.
    pub fn rooms(&self) -> (f64, f64, f64) {
        let room3 = self.side / 2.0;
        let room2 = (self.pure - self.side - 2.0 * room3) / 2.0;
        let room1 = (self.failed - self.pure - self.side - room2 - 2.0 * room3) / 2.0;
        (room1, room2, room3)
    }
}

impl Default for Penalties {
    fn default() -> Self {
        Penalties { pure: 1e6, side: 1e4, failed: 1e7 }
    }
}

/// A validated optimization task.
#[derive(Debug, Clone)]
pub struct Task {
    /// The task file as the user named it.
    pub file: String,
    /// The task text.
    pub text: String,
    /// Its name.
    pub name: String,
    /// The model text with its slots.
    pub template: Template,
    /// Design variables.
    pub variables: Vec<Variable>,
    /// Numbers derived from them.
    pub derived: Vec<Derived>,
    /// Analyses per trial point.
    pub analyses: Vec<Analysis>,
    /// Pure constraints.
    pub constraints: Vec<Bound>,
    /// Minimized quantities or criterion.
    pub goal: Goal,
    /// Penalty constants.
    pub penalties: Penalties,
    /// Searcher name.
    pub searcher: String,
    /// Searcher settings (`--set` keys).
    pub settings: Vec<(String, f64)>,
    /// Seed.
    pub seed: u64,
    /// Evaluation budget.
    pub max_evals: usize,
    /// Extremes wanted.
    pub extremes: usize,
    /// Every state variable the analyses produce.
    pub states: Vec<String>,
}

/// The state variables an analysis produces on a model.
pub fn state_names(a: &Analysis, model: &Model) -> Vec<String> {
    let p = &a.name;
    match &a.kind {
        AnalysisKind::Eigen => {
            let n = model.n();
            (1..=n).map(|k| format!("{p}.f{k}")).chain((1..=n).map(|k| format!("{p}.zeta{k}"))).collect()
        }
        AnalysisKind::Transient { .. } => {
            let mut v: Vec<String> = model
                .outputs
                .iter()
                .flat_map(|o| ["min", "max", "swing", "rms"].map(|s| format!("{p}.{}.{s}", o.name)))
                .collect();
            v.push(format!("{p}.impacts"));
            v.push(format!("{p}.impact_power"));
            v
        }
        AnalysisKind::Random { .. } => model
            .outputs
            .iter()
            .map(|o| o.name.clone())
            .chain(model.coordinates())
            .map(|n| format!("{p}.{n}.rms"))
            .collect(),
    }
}

fn bad(v: &Value<'_>, msg: impl Into<String>) -> ModelError {
    v.error(msg)
}

fn tables<'a>(root: &Table<'a>, key: &str) -> Result<Vec<Table<'a>>, ModelError> {
    match root.get(key) {
        None => Ok(vec![]),
        Some(v) => v.as_array()?.iter().map(|t| t.as_table()).collect(),
    }
}

fn pair(v: &Value<'_>) -> Result<[f64; 2], ModelError> {
    let x = v.as_f64_vec(Some(2))?;
    if x[0] > x[1] {
        return Err(bad(v, format!("expected [min, max] with min <= max, found [{}, {}]", x[0], x[1])));
    }
    Ok([x[0], x[1]])
}

/// Split a criterion into state names and brace them for exmex: every maximal
/// run of `[A-Za-z0-9_.]` starting with a letter that is a state name or holds a dot.
fn brace_states(text: &str, states: &BTreeSet<String>) -> (String, Vec<String>) {
    let mut out = String::new();
    let mut used = Vec::new();
    let chars: Vec<char> = text.chars().collect();
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        if c == '{' {
            // already braced: copy through
            while i < chars.len() && chars[i] != '}' {
                out.push(chars[i]);
                i += 1;
            }
            continue;
        }
        if c.is_ascii_alphabetic() || c == '_' {
            let start = i;
            while i < chars.len() && (chars[i].is_ascii_alphanumeric() || chars[i] == '_' || chars[i] == '.') {
                i += 1;
            }
            let word: String = chars[start..i].iter().collect();
            // a dotted word is a state name (known or not: exmex then names the unknown one)
            if states.contains(&word) || word.contains('.') {
                out.push('{');
                out.push_str(&word);
                out.push('}');
                used.push(word);
            } else {
                out.push_str(&word);
            }
            continue;
        }
        // exmex reads one line: line breaks of a multi-line criterion are blanks
        out.push(if c.is_whitespace() { ' ' } else { c });
        i += 1;
    }
    (out, used)
}

impl Task {
    /// Read a task file and its model; `parse` validates the model text.
    pub fn read(file: &str, parse: &dyn Fn(&str, &str) -> Result<Model, ModelError>) -> Result<Task, ModelError> {
        let text = std::fs::read_to_string(file)
            .map_err(|e| ModelError::Read { file: file.to_string(), message: e.to_string() })?;
        let doc = Document::parse(file, &text)?;
        let task = doc.root().req("task", "a [task] table with the model file")?.as_table()?;
        let mv = task.req("model", "the model file, relative to the task file")?;
        let rel = mv.as_str()?;
        let model_file = Path::new(file).parent().unwrap_or(Path::new("")).join(rel);
        let model_file = model_file.to_string_lossy().into_owned();
        let template = Template::read(&model_file).map_err(|e| bad(&mv, e.to_string()))?;
        Task::parse(file, &text, template, parse)
    }

    /// Parse task text against a model template.
    pub fn parse(
        file: &str,
        text: &str,
        template: Template,
        parse: &dyn Fn(&str, &str) -> Result<Model, ModelError>,
    ) -> Result<Task, ModelError> {
        let doc = Document::parse(file, text)?;
        let root = doc.root();
        root.finish(&[
            "task",
            "variables",
            "derived",
            "analyses",
            "constraints",
            "minimize",
            "criterion",
            "penalties",
        ])?;
        let task = root.req("task", "a [task] table with the model file")?.as_table()?;
        task.finish(&["name", "model", "searcher", "seed", "max_evals", "extremes", "settings"])?;
        let name = task.opt_str("name")?.unwrap_or_default();
        let model = parse(&template.file, &template.text)?;
        let count = |key: &str, default: usize| -> Result<usize, ModelError> {
            match task.get(key) {
                None => Ok(default),
                Some(v) => {
                    let x = v.as_f64()?;
                    if x >= 0.0 && x.fract() == 0.0 && x < 1e15 {
                        Ok(x as usize)
                    } else {
                        Err(bad(&v, format!("expected a non-negative integer, found {x}")))
                    }
                }
            }
        };
        let seed = count("seed", 1)? as u64;
        let max_evals = count("max_evals", 2000)?;
        let extremes = count("extremes", 3)?.max(1);
        let searcher = task.opt_str("searcher")?.unwrap_or_else(|| "globex".into());
        let mut settings = Vec::new();
        if let Some(s) = task.get("settings") {
            let t = s.as_table()?;
            for k in t.keys() {
                settings.push((k.clone(), t.f64(&k)?));
            }
        }

        // design variables
        let vt = tables(&root, "variables")?;
        if vt.is_empty() {
            return Err(root.error("variables", "expected at least one [[variables]] entry"));
        }
        let mut variables = Vec::new();
        let mut seen = BTreeSet::new();
        for t in &vt {
            t.finish(&["name", "path", "bounds"])?;
            let nv = t.req("name", "a unique variable name")?;
            let vname = nv.as_str()?.to_string();
            if !seen.insert(vname.clone()) {
                return Err(bad(&nv, format!("variable `{vname}` is defined twice")));
            }
            let slot = match t.get("path") {
                Some(pv) => {
                    let slot = resolve_one(&template, &pv)?;
                    if taken(&variables, &[], &slot) {
                        return Err(bad(&pv, format!("`{}` is already a design variable", slot.path)));
                    }
                    Some(slot)
                }
                None => None,
            };
            let bv = t.req("bounds", "[min, max]")?;
            let [min, max] = pair(&bv)?;
            if min == max {
                return Err(bad(&bv, "expected min < max"));
            }
            if !(max - min).is_finite() {
                return Err(bad(
                    &bv,
                    format!("the width max - min of [{min:e}, {max:e}] overflows double precision: choose units that bring it in range"),
                ));
            }
            variables.push(Variable { name: vname, slot, min, max });
        }

        // derived model numbers
        let mut derived = Vec::new();
        for t in tables(&root, "derived")? {
            t.finish(&["path", "expression"])?;
            let pv = t.req("path", "a path into the model")?;
            let slot = resolve_one(&template, &pv)?;
            if taken(&variables, &derived, &slot) {
                return Err(bad(
                    &pv,
                    format!("`{}` is already written by a design variable or a derived number", slot.path),
                ));
            }
            let ev = t.req("expression", "an expression over design-variable names")?;
            let text = ev.as_str()?.to_string();
            let expr = exmex::parse::<f64>(&text).map_err(|e| bad(&ev, format!("expression: {e}")))?;
            let mut vars = Vec::new();
            for n in exmex::Express::var_names(&expr) {
                let k = variables.iter().position(|v| v.name == *n).ok_or_else(|| {
                    bad(
                        &ev,
                        format!(
                            "unknown design variable `{n}`; the variables are: {}",
                            variables.iter().map(|v| v.name.as_str()).collect::<Vec<_>>().join(", ")
                        ),
                    )
                })?;
                vars.push(k);
            }
            derived.push(Derived { slot, text, expr, vars });
        }

        // analyses
        let at = tables(&root, "analyses")?;
        if at.is_empty() {
            return Err(root.error("analyses", "expected at least one [[analyses]] entry (eigen, transient or random)"));
        }
        let mut analyses = Vec::new();
        let mut states = Vec::new();
        for t in &at {
            t.finish(&["name", "kind", "method", "t_end", "dt", "skip", "tolerance", "seed", "set"])?;
            let aname = t.str("name")?;
            if analyses.iter().any(|a: &Analysis| a.name == aname) {
                return Err(t.error("name", format!("analysis `{aname}` is defined twice")));
            }
            let kv = t.req("kind", "\"eigen\", \"transient\" or \"random\"")?;
            let method = t.opt_str("method")?.filter(|m| m != "auto");
            let kind = match kv.as_str()? {
                "eigen" => AnalysisKind::Eigen,
                "random" => AnalysisKind::Random { method },
                "transient" => {
                    let d = TransientSettings::default();
                    let t_end = t.req("t_end", "the simulated time (s)")?.as_positive()?;
                    let dt = t.req("dt", "the output step (s)")?.as_positive()?;
                    let skip = t.opt_f64("skip")?.unwrap_or(0.0);
                    if !(0.0..t_end).contains(&skip) {
                        return Err(t.error("skip", format!("expected 0 <= skip < t_end = {t_end}, found {skip}")));
                    }
                    let settings = TransientSettings {
                        t_end,
                        dt,
                        skip,
                        tolerance: t.opt_f64("tolerance")?.unwrap_or(d.tolerance),
                        seed: t.opt_f64("seed")?.map(|s| s as u64).unwrap_or(d.seed),
                        ..d
                    };
                    if let Err(e) = settings.validate() {
                        let msg = e.to_string();
                        let msg = msg.strip_prefix("numerical failure: ").unwrap_or(&msg);
                        let key = msg.split(':').next().filter(|k| ["t_end", "dt", "tolerance", "skip"].contains(k));
                        return Err(t.error(key.unwrap_or("dt"), msg.to_string()));
                    }
                    AnalysisKind::Transient { method, settings }
                }
                other => {
                    return Err(bad(&kv, format!("expected \"eigen\", \"transient\" or \"random\", found \"{other}\"")))
                }
            };
            let mut sets = Vec::new();
            if let Some(sv) = t.get("set") {
                let st = sv.as_table()?;
                for k in st.keys() {
                    let v = st.req(&k, "a number")?;
                    let x = v.as_f64()?;
                    let slot = resolve_path(&template, &k, &v)?;
                    if taken(&variables, &derived, &slot) {
                        return Err(bad(
                            &v,
                            format!("`{k}` is a design variable or derived; an analysis cannot fix it"),
                        ));
                    }
                    sets.push((slot, x));
                }
            }
            let a = Analysis { name: aname, kind, sets };
            states.extend(state_names(&a, &model));
            analyses.push(a);
        }
        let known: BTreeSet<String> = states.iter().cloned().collect();
        let state_of = |v: &Value<'_>| -> Result<String, ModelError> {
            let s = v.as_str()?.to_string();
            if known.contains(&s) {
                Ok(s)
            } else {
                Err(bad(
                    v,
                    format!(
                        "unknown state variable `{s}`; the analyses produce, nearest first: {}",
                        nearby(&states, &s, 6).join(", ")
                    ),
                ))
            }
        };
        let open_bound = |t: &Table<'_>, v: &Value<'_>| -> Result<(f64, f64), ModelError> {
            let min = t.opt_f64("min")?.unwrap_or(f64::NEG_INFINITY);
            let max = t.opt_f64("max")?.unwrap_or(f64::INFINITY);
            if min > max {
                return Err(bad(v, format!("min = {min} > max = {max}")));
            }
            Ok((min, max))
        };

        // pure constraints
        let mut constraints = Vec::new();
        for t in tables(&root, "constraints")? {
            t.finish(&["state", "min", "max", "unit"])?;
            let sv = t.req("state", "a state variable or an array of them")?;
            let (min, max) = open_bound(&t, &sv)?;
            let unit = t.opt_str("unit")?.unwrap_or_default();
            let list = if sv.is_array() { sv.as_array()? } else { vec![sv.clone()] };
            for v in &list {
                constraints.push(Bound { state: state_of(v)?, min, max, unit: unit.clone() });
            }
        }

        // goal
        let mt = tables(&root, "minimize")?;
        let goal = match (mt.is_empty(), root.get("criterion")) {
            (false, Some(_)) => {
                return Err(root.error("criterion", "give either [[minimize]] entries or a [criterion], not both"))
            }
            (true, None) => {
                return Err(root.error("minimize", "expected [[minimize]] entries or a [criterion] with an expression"))
            }
            (true, Some(ct)) => {
                let ct = ct.as_table()?;
                ct.finish(&["expression"])?;
                let cv = ct.req("expression", "an expression over state variables")?;
                let text = cv.as_str()?.to_string();
                let (braced, _) = brace_states(&text, &known);
                let expr = exmex::parse::<f64>(&braced).map_err(|e| bad(&cv, format!("criterion: {e}")))?;
                let mut vars = Vec::new();
                for n in exmex::Express::var_names(&expr) {
                    if !known.contains(n.as_str()) {
                        return Err(bad(
                            &cv,
                            format!(
                                "criterion: unknown state variable `{n}`; nearest: {}",
                                nearby(&states, n, 6).join(", ")
                            ),
                        ));
                    }
                    vars.push(n.to_string());
                }
                Goal::Criterion { text, vars, braced }
            }
            (false, None) => {
                let mut mqs = Vec::new();
                for t in &mt {
                    t.finish(&["name", "state", "min", "max", "binding", "normalize", "unit"])?;
                    let sv = t.req("state", "a state variable")?;
                    let state = state_of(&sv)?;
                    let (min, max) = open_bound(t, &sv)?;
                    let unit = t.opt_str("unit")?.unwrap_or_default();
                    let normalize = match t.opt_str("normalize")?.as_deref() {
                        None | Some("zero") => Normalize::Zero,
                        Some("interval") => Normalize::Interval,
                        Some(o) => {
                            return Err(
                                t.error("normalize", format!("expected \"zero\" or \"interval\", found \"{o}\""))
                            )
                        }
                    };
                    // default: the side constraints; with "zero" an open lower side is 0 (a magnitude)
                    let lo = if normalize == Normalize::Zero && !min.is_finite() { 0.0 } else { min };
                    let binding = match t.get("binding") {
                        Some(b) => pair(&b)?,
                        None if lo.is_finite() && max.is_finite() && lo < max => [lo, max],
                        None => {
                            return Err(t.error(
                                "binding",
                                match normalize {
                                    Normalize::Zero => {
                                        "expected a binding interval [lo, hi]: the side constraints \
                                                        give no upper limit to default to"
                                    }
                                    Normalize::Interval => {
                                        "expected a binding interval [lo, hi]: with normalize = \
                                                            \"interval\" the default [min, max] needs both sides"
                                    }
                                },
                            ))
                        }
                    };
                    if binding[0] >= binding[1] {
                        return Err(t.error("binding", "expected lo < hi"));
                    }
                    let name = t.opt_str("name")?.unwrap_or_else(|| state.clone());
                    if mqs.iter().any(|m: &Minimized| m.name == name) {
                        return Err(t.error("name", format!("minimized quantity `{name}` is defined twice")));
                    }
                    mqs.push(Minimized { name, side: Bound { state, min, max, unit }, binding, normalize });
                }
                Goal::Minimize(mqs)
            }
        };

        let mut penalties = Penalties::default();
        if let Some(pv) = root.get("penalties") {
            let pt = pv.as_table()?;
            pt.finish(&["pure", "side", "failed"])?;
            penalties.pure = pt.opt_f64("pure")?.unwrap_or(penalties.pure);
            penalties.side = pt.opt_f64("side")?.unwrap_or(penalties.side);
            penalties.failed = pt.opt_f64("failed")?.unwrap_or(penalties.failed);
            let (room1, room2, _) = penalties.rooms();
            let Penalties { pure, side, failed } = penalties;
            if !(side > 0.0 && room2 > 0.0 && room1 > 0.0 && failed.is_finite()) {
                return Err(pv.error(format!(
                    "expected 0 < side, pure > 2 side and failed > 1.5 pure + side (so that the levels keep \
                     their order), found side = {side}, pure = {pure}, failed = {failed}"
                )));
            }
        }

        Ok(Task {
            file: file.to_string(),
            text: text.to_string(),
            name,
            template,
            variables,
            derived,
            analyses,
            constraints,
            goal,
            penalties,
            searcher,
            settings,
            seed,
            max_evals,
            extremes,
            states,
        })
    }

    /// The model numbers a trial point writes: every design variable with a
    /// path, and every derived number, for design vector `x`.
    pub fn writes(&self, x: &[f64]) -> Result<(Vec<&Slot>, Vec<f64>), String> {
        let mut slots = Vec::new();
        let mut values = Vec::new();
        for (v, xi) in self.variables.iter().zip(x) {
            if let Some(s) = &v.slot {
                slots.push(s);
                values.push(*xi);
            }
        }
        for d in &self.derived {
            let args: Vec<f64> = d.vars.iter().map(|&k| x[k]).collect();
            let y = exmex::Express::eval(&d.expr, &args).map_err(|e| format!("{}: {e}", d.text))?;
            if !y.is_finite() {
                return Err(format!("derived `{}` = {} is {y}", d.slot.path, d.text));
            }
            slots.push(&d.slot);
            values.push(y);
        }
        Ok((slots, values))
    }

    /// The minimized quantities (empty for a criterion).
    pub fn minimized(&self) -> &[Minimized] {
        match &self.goal {
            Goal::Minimize(m) => m,
            Goal::Criterion { .. } => &[],
        }
    }

    /// The binding intervals in force under `overrides` (a run's re-bindings):
    /// `(name, [lo, hi], whether an override set it)`, in the task's order.
    pub fn bindings_in_force(
        &self,
        overrides: &std::collections::BTreeMap<String, [f64; 2]>,
    ) -> Vec<(String, [f64; 2], bool)> {
        self.minimized()
            .iter()
            .map(|m| match overrides.get(&m.name) {
                Some(b) => (m.name.clone(), *b, true),
                None => (m.name.clone(), m.binding, false),
            })
            .collect()
    }

    /// [`Task::bindings_in_force`] as one line, `x1 = [0, 0.01] (re-bound), f2 = [0, 300]`.
    pub fn bindings_line(&self, overrides: &std::collections::BTreeMap<String, [f64; 2]>) -> String {
        self.bindings_in_force(overrides)
            .iter()
            .map(|(n, [lo, hi], set)| format!("{n} = [{lo}, {hi}]{}", if *set { " (re-bound)" } else { "" }))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// Whether a design variable or a derived number already writes at `slot`.
fn taken(variables: &[Variable], derived: &[Derived], slot: &Slot) -> bool {
    variables.iter().filter_map(|v| v.slot.as_ref()).chain(derived.iter().map(|d| &d.slot)).any(|s| s.span == slot.span)
}

fn resolve_path(template: &Template, path: &str, at: &Value<'_>) -> Result<Slot, ModelError> {
    match template.resolve(&[path])? {
        Ok(mut s) => Ok(s.remove(0)),
        Err((_, near)) => Err(bad(
            at,
            format!("no number at `{path}` in the model {}; valid paths nearby: {}", template.file, near.join(", ")),
        )),
    }
}

fn resolve_one(template: &Template, pv: &Value<'_>) -> Result<Slot, ModelError> {
    resolve_path(template, pv.as_str()?, pv)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn criterion_names_are_braced_whole() {
        let states: BTreeSet<String> = ["a.f1", "a.f10", "r.x.rms"].iter().map(|s| s.to_string()).collect();
        let (b, used) = brace_states("2*a.f10 + sqrt(r.x.rms) - a.f1^2 + {a.f1}", &states);
        assert_eq!(b, "2*{a.f10} + sqrt({r.x.rms}) - {a.f1}^2 + {a.f1}");
        assert_eq!(used, vec!["a.f10", "r.x.rms", "a.f1"]);
    }

    #[test]
    fn normalization_maps_the_binding_interval() {
        let m = |n| Minimized {
            name: "q".into(),
            side: Bound { state: "q".into(), min: 0.0, max: 4.0, unit: String::new() },
            binding: [1.0, 3.0],
            normalize: n,
        };
        let i = m(Normalize::Interval);
        assert_eq!(
            (i.normalized(1.0, i.binding), i.normalized(3.0, i.binding), i.normalized(2.0, i.binding)),
            (-1.0, 1.0, 0.0)
        );
        let z = m(Normalize::Zero);
        assert_eq!((z.normalized(0.0, z.binding), z.normalized(3.0, z.binding)), (0.0, 1.0));
    }
}
