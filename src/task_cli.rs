//! The optimization commands: `optimize`, `resume`, `runs`, `show`, `export`.

use std::io::Write as _;

use anyhow::{Context as _, Result};
use imita::farm::Farm;
use imita::task::{RunOptions, RunReport, Task};
use imita::Engine;
use serde_json::json;

use crate::BadArgument;

/// Parse `NAME=LO:HI` items.
pub fn bindings(items: &[String]) -> Result<Vec<(String, [f64; 2])>> {
    items
        .iter()
        .map(|it| {
            let bad = || BadArgument(format!("--binding `{it}`: expected NAME=LO:HI"));
            let (name, range) = it.rsplit_once('=').ok_or_else(bad)?;
            let (lo, hi) = range.split_once(':').ok_or_else(bad)?;
            let num = |s: &str| {
                s.trim().parse::<f64>().map_err(|_| BadArgument(format!("--binding `{it}`: `{s}` is not a number")))
            };
            Ok((name.trim().to_string(), [num(lo)?, num(hi)?]))
        })
        .collect()
}

fn step_name(step: u8) -> &'static str {
    match step {
        1 => "entering the pure-constraint region",
        2 => "entering the side-constraint region",
        _ => "compromise search",
    }
}

/// Print a run's report.
pub fn print_report(task: &Task, r: &RunReport, json: bool) {
    if json {
        println!("{}", serde_json::to_string_pretty(r).unwrap_or_default());
        return;
    }
    println!(
        "run {}: {} evaluations stored, {} simulated now, stopped: {}; step {} ({})",
        r.run,
        r.evaluations,
        r.simulations,
        r.stop,
        r.step,
        step_name(r.step)
    );
    println!("best designs, F ascending ({} distinct extremes):", r.best.len());
    for (k, b) in r.best.iter().enumerate() {
        println!("{:>3}. F = {:.6e}  (F1 {:.3e}, F2 {:.3e}, F3 {:.6})", k + 1, b.f, b.f1, b.f2, b.f3);
        let xs: Vec<String> = task.variables.iter().map(|v| format!("{} = {:.6e}", v.name, b.x[&v.name])).collect();
        println!("     {}", xs.join(", "));
        if !b.normalized.is_empty() {
            let binds = b.normalized.iter().max_by(|a, b| a.1.abs().total_cmp(&b.1.abs())).map(|(n, _)| n.clone());
            let q: Vec<String> = task
                .minimized()
                .iter()
                .map(|m| {
                    let v = b.state.get(&m.side.state).copied().unwrap_or(f64::NAN);
                    let n = b.normalized.get(&m.name).copied().unwrap_or(f64::NAN);
                    let mark = if binds.as_deref() == Some(m.name.as_str()) { " (binds)" } else { "" };
                    format!("{} = {:.4e} [MQN {:+.3}]{mark}", m.name, v, n)
                })
                .collect();
            println!("     {}", q.join(", "));
        }
        let pcs: Vec<String> = task
            .constraints
            .iter()
            .map(|c| format!("{} = {:.4}", c.state, b.state.get(&c.state).copied().unwrap_or(f64::NAN)))
            .collect();
        if !pcs.is_empty() {
            println!("     {}", pcs.join(", "));
        }
    }
}

/// `imita optimize` (`farm`: the ranks of an MPI job).
pub fn optimize(engine: &Engine, task: &str, o: &RunOptions, json: bool, farm: Option<&dyn Farm>) -> Result<()> {
    let r = engine.optimize_with(task, o, farm)?;
    let stored = engine.stored_run(&r.run)?;
    print_report(&stored.task, &r, json);
    Ok(())
}

/// `imita resume`.
pub fn resume(
    engine: &Engine,
    run: &str,
    binding: &[String],
    o: &RunOptions,
    json: bool,
    farm: Option<&dyn Farm>,
) -> Result<()> {
    let b = bindings(binding)?;
    let r = engine.resume_with(run, &b, o, farm)?;
    let stored = engine.stored_run(&r.run)?;
    print_report(&stored.task, &r, json);
    Ok(())
}

/// `imita runs`.
pub fn runs(engine: &Engine, json: bool) -> Result<()> {
    let store = engine.store().ok_or_else(|| BadArgument("runs are kept in the database: drop --no-db".into()))?;
    let runs = store.runs()?;
    if json {
        let list: Vec<_> = runs
            .iter()
            .map(|m| {
                json!({"run": m.id, "task": m.task_file, "evaluations": m.evaluations, "series": m.series,
                       "step": m.step, "status": m.status, "created": m.created, "bindings": m.bindings})
            })
            .collect();
        println!("{}", serde_json::to_string_pretty(&json!({ "runs": list }))?);
        return Ok(());
    }
    if runs.is_empty() {
        println!("no runs in {}", store.path().display());
    }
    for m in runs {
        println!("{:<24} {:>8} evaluations  step {}  {:<12} {}", m.id, m.evaluations, m.step, m.status, m.task_file);
    }
    Ok(())
}

/// `imita show`.
pub fn show(engine: &Engine, run: &str, json: bool, plot: Option<&str>) -> Result<()> {
    let stored = engine.stored_run(run)?;
    let extremes: Vec<imita::core::Extreme> = serde_json::from_str(&stored.meta.extremes).unwrap_or_default();
    let report = engine.report(&stored.task, &stored.meta, &extremes)?;
    if let Some(dir) = plot {
        let rows = engine.store().map(|s| s.points(run)).transpose()?.unwrap_or_default();
        crate::plot::run(dir, &stored.task, &stored.meta, &rows, &report)
            .with_context(|| format!("writing the plots into {dir}"))?;
        if !json {
            println!("wrote {dir}/objective.svg, {dir}/compromise.svg, {dir}/projections.svg");
        }
    }
    print_report(&stored.task, &report, json);
    Ok(())
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// `imita export`.
pub fn export(engine: &Engine, run: &str, file: &str) -> Result<()> {
    let stored = engine.stored_run(run)?;
    let store = engine.store().ok_or_else(|| BadArgument("runs are kept in the database: drop --no-db".into()))?;
    let rows = store.points(run)?;
    let task = &stored.task;
    let mut out = std::io::BufWriter::new(std::fs::File::create(file).with_context(|| format!("creating {file}"))?);
    let mut head: Vec<String> = vec!["seq".into(), "series".into()];
    // design variables as `x.<name>` (a variable may be called F)
    head.extend(task.variables.iter().map(|v| format!("x.{}", v.name)));
    head.extend(["F", "F1", "F2", "F3", "failure"].map(String::from));
    head.extend(task.states.iter().cloned());
    writeln!(out, "{}", head.iter().map(|h| csv_field(h)).collect::<Vec<_>>().join(","))?;
    for r in &rows {
        let mut f: Vec<String> = vec![r.seq.to_string(), r.series.to_string()];
        f.extend(r.x.iter().map(|x| format!("{x:e}")));
        f.extend([r.f1 + r.f2 + r.f3, r.f1, r.f2, r.f3].map(|v| format!("{v:e}")));
        f.push(csv_field(r.failure.as_deref().unwrap_or("")));
        f.extend(task.states.iter().map(|s| r.state.get(s).map(|v| format!("{v:e}")).unwrap_or_default()));
        writeln!(out, "{}", f.join(","))?;
    }
    out.flush()?;
    println!("wrote {} points of run {run} to {file}", rows.len());
    Ok(())
}
