//! Global search from the engine: objectives from expressions (`exmex`) or
//! the catalogue of test functions, a run of any registered searcher through
//! the driver, and the bench that measures searchers over many seeds.

use std::collections::BTreeMap;
use std::ops::ControlFlow;

use exmex::prelude::*;
use imita_core::search::{drive, drive_series, DriveOptions, Outcome, SeriesReport};
use imita_core::{AnalysisError, Bounds};
use imita_search::functions::{self, TestFunction};
use rayon::prelude::*;
use serde::Serialize;

use crate::Engine;

/// An objective the driver can evaluate in parallel.
pub type BoxedObjective = Box<dyn Fn(&[f64]) -> Result<f64, String> + Sync + Send>;

/// Scientific literals (`2e3`, `1.5E-7`) written out in plain decimals, which the
/// expression parser reads; a literal is a number not glued to a name (`x1e3` stays).
fn expand_literals(text: &str) -> String {
    let b = text.as_bytes();
    let mut out = String::with_capacity(text.len());
    let mut i = 0;
    while i < b.len() {
        let glued = i > 0 && (b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_' || b[i - 1] == b'.');
        if (b[i].is_ascii_digit() || (b[i] == b'.' && b.get(i + 1).is_some_and(u8::is_ascii_digit))) && !glued {
            let start = i;
            while i < b.len() && (b[i].is_ascii_digit() || b[i] == b'.') {
                i += 1;
            }
            let mut end = i;
            if i < b.len() && (b[i] == b'e' || b[i] == b'E') {
                let mut j = i + 1;
                if j < b.len() && (b[j] == b'+' || b[j] == b'-') {
                    j += 1;
                }
                let digits = j;
                while j < b.len() && b[j].is_ascii_digit() {
                    j += 1;
                }
                let name_follows = j < b.len() && (b[j].is_ascii_alphabetic() || b[j] == b'_');
                if j > digits && !name_follows {
                    end = j;
                }
            }
            let lit = &text[start..end];
            match lit.parse::<f64>() {
                Ok(v) if end > i && v.is_finite() => out.push_str(&format!("{v}")),
                _ => out.push_str(lit),
            }
            i = end;
        } else {
            out.push(b[i] as char);
            i += 1;
        }
    }
    out
}

/// A located syntax error of an expression, before the parser's own (whose
/// messages show its internals): unbalanced parentheses, two binary operators in a
/// row, an operator at the end.
fn syntax_check(text: &str) -> Result<(), String> {
    let mut depth = 0i64;
    let mut last_op: Option<(usize, char)> = None;
    let mut seen_operand = false;
    for (col, c) in text.chars().enumerate().map(|(i, c)| (i + 1, c)) {
        match c {
            '(' => {
                depth += 1;
                last_op = None;
                seen_operand = false;
            }
            ')' => {
                depth -= 1;
                if depth < 0 {
                    return Err(format!("column {col}: `)` closes no `(`"));
                }
                if let Some((at, op)) = last_op {
                    return Err(format!("column {at}: `{op}` has no right operand before `)`"));
                }
                seen_operand = true;
            }
            '*' | '/' | '^' => {
                if let Some((at, op)) = last_op {
                    return Err(format!("column {col}: `{c}` follows the operator `{op}` at column {at}; expected a number, a variable or `(`"));
                }
                if !seen_operand {
                    return Err(format!("column {col}: `{c}` has no left operand"));
                }
                last_op = Some((col, c));
            }
            '+' | '-' => last_op = Some((col, c)),
            c if c.is_whitespace() => {}
            _ => {
                last_op = None;
                seen_operand = true;
            }
        }
    }
    if depth > 0 {
        return Err(format!("{depth} `(` not closed; expected `)` before the end"));
    }
    if let Some((at, op)) = last_op {
        return Err(format!("column {at}: `{op}` at the end has no right operand"));
    }
    Ok(())
}

/// An objective from an expression in the variables `x1..xm`
/// (`^` is the power; `sin`, `cos`, `exp`, `ln`, `sqrt`, `abs`, ... and `PI`, `E`;
/// scientific literals such as `2e3`). Every one of `x1..xm` must appear: a bound
/// of a variable the expression does not use is refused with its name.
pub fn expression(text: &str, m: usize) -> Result<BoxedObjective, String> {
    syntax_check(text).map_err(|e| format!("--expr `{text}`: {e}"))?;
    let expr = exmex::parse::<f64>(&expand_literals(text)).map_err(|e| {
        // the parser's message up to where it starts printing its own structures
        let msg = e.to_string();
        let short = msg.split(", Operator {").next().unwrap_or(&msg).trim_end_matches(',').to_string();
        format!("--expr `{text}`: cannot parse: {short}")
    })?;
    let mut index = Vec::new();
    for name in expr.var_names() {
        let k = name
            .strip_prefix('x')
            .and_then(|d| d.parse::<usize>().ok())
            .filter(|k| (1..=m).contains(k))
            .ok_or_else(|| format!("--expr: unknown variable `{name}`; expected x1..x{m} (one per bound)"))?;
        index.push(k - 1);
    }
    let unused: Vec<String> = (0..m).filter(|k| !index.contains(k)).map(|k| format!("x{}", k + 1)).collect();
    if !unused.is_empty() {
        return Err(format!(
            "--bounds gives {m} intervals but the expression does not use {}: drop their intervals or use them",
            unused.join(", ")
        ));
    }
    Ok(Box::new(move |x: &[f64]| {
        let vals: Vec<f64> = index.iter().map(|&k| x[k]).collect();
        expr.eval(&vals).map_err(|e| e.to_string())
    }))
}

/// An objective from the catalogue.
pub fn test_function(f: &TestFunction) -> BoxedObjective {
    let g = f.f;
    Box::new(move |x: &[f64]| Ok(g(x)))
}

/// Parse `LO:HI,LO:HI,..`.
pub fn parse_bounds(text: &str) -> Result<Bounds, String> {
    let mut b = Bounds { lower: vec![], upper: vec![] };
    for (i, part) in text.split(',').enumerate() {
        let (lo, hi) =
            part.split_once(':').ok_or_else(|| format!("--bounds: item {} `{part}`: expected LO:HI", i + 1))?;
        let num = |s: &str| {
            s.trim().parse::<f64>().map_err(|_| format!("--bounds: item {} `{part}`: `{s}` is not a number", i + 1))
        };
        let (l, h) = (num(lo)?, num(hi)?);
        if !(l.is_finite() && h.is_finite() && l < h) {
            return Err(format!("--bounds: item {} `{part}`: need finite LO < HI", i + 1));
        }
        b.lower.push(l);
        b.upper.push(h);
    }
    Ok(b)
}

/// A search to run.
#[derive(Debug, Clone)]
pub struct SearchSpec {
    /// The registered searcher.
    pub searcher: String,
    /// The box.
    pub bounds: Bounds,
    /// Evaluation budget.
    pub max_evals: usize,
    /// Extremes wanted.
    pub extremes: usize,
    /// Seed.
    pub seed: u64,
    /// Worker threads (`None`: all cores).
    pub threads: Option<usize>,
    /// Searcher settings (`key`, value), e.g. Globex's `a`, `b`, `points`, `precision`.
    pub settings: Vec<(String, f64)>,
}

impl Default for SearchSpec {
    /// Globex, an empty box (set `bounds`), 5000 evaluations, one extreme, seed 0, every core.
    fn default() -> Self {
        SearchSpec {
            searcher: "globex".into(),
            bounds: Bounds { lower: vec![], upper: vec![] },
            max_evals: 5000,
            extremes: 1,
            seed: 0,
            threads: None,
            settings: vec![],
        }
    }
}

impl Engine {
    /// Run a search; `observer` sees every series.
    pub fn search(
        &self,
        spec: &SearchSpec,
        objective: &(dyn Fn(&[f64]) -> Result<f64, String> + Sync),
        observer: &mut dyn FnMut(&SeriesReport<'_>) -> ControlFlow<()>,
    ) -> Result<Outcome, AnalysisError> {
        self.search_with(spec, objective, observer, None)
    }

    /// [`Engine::search`] with the trial points of every series evaluated by `farm`
    /// (whose work is [`crate::farm::value_work`] of the same objective).
    pub fn search_with(
        &self,
        spec: &SearchSpec,
        objective: &(dyn Fn(&[f64]) -> Result<f64, String> + Sync),
        observer: &mut dyn FnMut(&SeriesReport<'_>) -> ControlFlow<()>,
        farm: Option<&dyn crate::farm::Farm>,
    ) -> Result<Outcome, AnalysisError> {
        match farm {
            None => {
                let (searcher, mut state) = self.search_start(spec)?;
                let opts = DriveOptions { max_evals: spec.max_evals, threads: spec.threads };
                let mut out = drive(searcher.name(), state.as_mut(), objective, &opts, (0, 0), observer, None)?;
                out.extremes.truncate(spec.extremes.max(1));
                Ok(out)
            }
            Some(farm) => {
                let mut farmed =
                    |points: &[Vec<f64>]| farm.map(points).iter().map(|t| crate::farm::value_result(t)).collect();
                self.search_series(spec, &mut farmed, observer)
            }
        }
    }

    /// [`Engine::search`] with the trial points of each series evaluated in one call of
    /// `evaluate`, which returns one value per point (NaN: undefined there): a vectorised
    /// objective, or one that hands the series to other processes.
    pub fn search_series(
        &self,
        spec: &SearchSpec,
        evaluate: &mut dyn FnMut(&[Vec<f64>]) -> Vec<f64>,
        observer: &mut dyn FnMut(&SeriesReport<'_>) -> ControlFlow<()>,
    ) -> Result<Outcome, AnalysisError> {
        let (searcher, mut state) = self.search_start(spec)?;
        let mut out = drive_series(searcher.name(), state.as_mut(), evaluate, spec.max_evals, (0, 0), observer, None)?;
        out.extremes.truncate(spec.extremes.max(1));
        Ok(out)
    }

    /// The spec's searcher with its settings, started on the box.
    fn search_start(
        &self,
        spec: &SearchSpec,
    ) -> Result<(Box<dyn imita_core::Searcher>, Box<dyn imita_core::SearchState>), AnalysisError> {
        let mut searcher = self.registry.searcher(&spec.searcher)?;
        for (k, v) in &spec.settings {
            searcher.set(k, *v).map_err(|e| AnalysisError::Numerical(format!("--set {k}={v}: {e}")))?;
        }
        let state = searcher.start(&spec.bounds, spec.extremes, spec.seed)?;
        Ok((searcher, state))
    }
}

/// One row of the search bench: a searcher on a function over many seeds.
#[derive(Debug, Clone, Serialize)]
pub struct BenchRow {
    /// The function.
    pub function: String,
    /// Its dimension.
    pub dim: usize,
    /// The searcher.
    pub searcher: String,
    /// Runs (seeds).
    pub runs: usize,
    /// Fraction of runs whose best is within the tolerance of the global minimum.
    pub success: f64,
    /// Median evaluations until the best first came within the tolerance (successful runs).
    pub median_evals_to_success: Option<f64>,
    /// Median evaluations per run.
    pub median_evals: f64,
    /// For `paper`: fraction of runs returning all four best extremes (-42.93, -39.93, -39.09, -36.94).
    pub four_best: Option<f64>,
}

/// The paper's four best extremes of its function (seed 001, section 2.1), to the printed digits.
pub const PAPER_FOUR_BEST: [f64; 4] = [-42.93, -39.93, -39.09, -36.94];

fn median(mut v: Vec<f64>) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    Some(if n % 2 == 1 { v[n / 2] } else { 0.5 * (v[n / 2 - 1] + v[n / 2]) })
}

/// Success tolerance: `|f - f*| <= 1e-4 (1 + |f*|)`.
pub fn tolerance(f_star: f64) -> f64 {
    1e-4 * (1.0 + f_star.abs())
}

impl Engine {
    /// Run `searcher` on `function` in `m` dimensions for seeds `0..seeds` with a budget each.
    #[allow(clippy::too_many_arguments)]
    pub fn bench_search(
        &self,
        searcher: &str,
        function: &TestFunction,
        m: usize,
        seeds: u64,
        transformed: bool,
        max_evals: usize,
        extremes: usize,
        settings: &[(String, f64)],
    ) -> Result<BenchRow, AnalysisError> {
        let f_star = (function.f_star)(m);
        let tol = tolerance(f_star);
        // seeds run in parallel, each search on one thread: the same results as one by one
        let runs: Vec<(Option<f64>, f64, bool)> = (0..seeds)
            .into_par_iter()
            .map(|seed| -> Result<(Option<f64>, f64, bool), AnalysisError> {
                // each run its own instance when transformed: rotated and shifted with its seed
                let objective: BoxedObjective = if transformed {
                    let t = functions::Transformed::new(*function, m, Some(seed), Some(seed))
                        .map_err(AnalysisError::Numerical)?;
                    Box::new(move |x: &[f64]| Ok(t.eval(x)))
                } else {
                    test_function(function)
                };
                let spec = SearchSpec {
                    searcher: searcher.into(),
                    bounds: (function.bounds)(m),
                    max_evals,
                    extremes,
                    seed,
                    threads: Some(1),
                    settings: settings.to_vec(),
                };
                let mut first_hit: Option<usize> = None;
                let out = self.search(&spec, &objective, &mut |r| {
                    if first_hit.is_none() && r.best.as_ref().is_some_and(|b| (b.f - f_star).abs() <= tol) {
                        first_hit = Some(r.evaluations);
                    }
                    ControlFlow::Continue(())
                })?;
                let best = out.extremes.first().map(|e| e.f).unwrap_or(f64::NAN);
                let hit = ((best - f_star).abs() <= tol).then(|| first_hit.unwrap_or(out.evaluations) as f64);
                let four = function.name == "paper"
                    && !transformed
                    && PAPER_FOUR_BEST.iter().all(|p| out.extremes.iter().any(|e| (e.f - p).abs() <= 0.006));
                Ok((hit, out.evaluations as f64, four))
            })
            .collect::<Result<_, _>>()?;
        let hits: Vec<f64> = runs.iter().filter_map(|r| r.0).collect();
        let totals: Vec<f64> = runs.iter().map(|r| r.1).collect();
        let four = runs.iter().filter(|r| r.2).count();
        Ok(BenchRow {
            function: function.name.into(),
            dim: m,
            searcher: searcher.into(),
            runs: seeds as usize,
            success: hits.len() as f64 / seeds as f64,
            median_evals_to_success: median(hits),
            median_evals: median(totals).unwrap_or(0.0),
            four_best: (function.name == "paper" && !transformed).then(|| four as f64 / seeds as f64),
        })
    }
}

/// The bench suite: every catalogue function.
pub fn suite() -> Vec<TestFunction> {
    functions::catalogue().into_iter().filter(|f| !functions::LANDSCAPES.contains(&f.name)).collect()
}

/// Group rows by function for printing.
pub fn by_function(rows: &[BenchRow]) -> BTreeMap<String, Vec<&BenchRow>> {
    let mut out: BTreeMap<String, Vec<&BenchRow>> = BTreeMap::new();
    for r in rows {
        out.entry(r.function.clone()).or_default().push(r);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn expressions_map_x1_to_xm_whatever_their_alphabetical_order() {
        let f = expression("x10 - 2*x2 + x1^2 + 0*(x3+x4+x5+x6+x7+x8+x9)", 10).unwrap();
        let mut x = vec![0.0; 10];
        x[0] = 3.0;
        x[1] = 1.0;
        x[9] = 5.0;
        assert_eq!(f(&x).unwrap(), 5.0 - 2.0 + 9.0);
        assert!(expression("x1 + y", 2).err().unwrap().contains("unknown variable `y`"));
        assert!(expression("x3", 2).err().unwrap().contains("x1..x2"));
        assert!(expression("x1 +* 2", 1).is_err());
    }

    #[test]
    fn scientific_literals_are_read_and_names_are_left_alone() {
        assert_eq!(expand_literals("2e3*x1^2"), "2000*x1^2");
        assert_eq!(expand_literals("1.5E-2+x1e3"), "0.015+x1e3");
        assert_eq!(expand_literals("exp(x2)+3e"), "exp(x2)+3e");
        let f = expression("2e3*x1^2 + 1e-3", 1).unwrap();
        assert!((f(&[0.5]).unwrap() - 500.001).abs() < 1e-12);
    }

    #[test]
    fn syntax_errors_name_their_column_and_unused_bounds_are_refused() {
        let e = expression("x1^2 +* 3", 1).err().unwrap();
        assert!(e.contains("column 7") && !e.contains("Operator {"), "{e}");
        assert!(expression("(x1 + 2", 1).err().unwrap().contains("not closed"));
        assert!(expression("x1 +", 1).err().unwrap().contains("at the end"));
        let e = expression("x1^2", 2).err().unwrap();
        assert!(e.contains("does not use x2"), "{e}");
    }

    #[test]
    fn bounds_are_parsed_with_located_errors() {
        assert_eq!(parse_bounds("-1:2,0:5").unwrap(), Bounds { lower: vec![-1.0, 0.0], upper: vec![2.0, 5.0] });
        assert!(parse_bounds("1:0").unwrap_err().contains("item 1"));
        assert!(parse_bounds("0:1,a:2").unwrap_err().contains("`a` is not a number"));
        assert!(parse_bounds("0:1,2").unwrap_err().contains("expected LO:HI"));
    }
}
