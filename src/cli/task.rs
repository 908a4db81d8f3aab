//! The optimization commands: `optimize`, `resume`, `runs`, `show`, `export`, `db`.

use std::io::Write as _;

use anyhow::{Context as _, Result};
use imita::farm::Farm;
use imita::task::{RunOptions, RunReport, Task};
use imita::Engine;
use serde_json::json;

use super::BadArgument;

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

/// Print a run's report: where it stopped, the intervals and what F means, the best
/// designs, and plainly what has not been reached yet.
pub fn print_report(task: &Task, bindings: &std::collections::BTreeMap<String, [f64; 2]>, r: &RunReport, json: bool) {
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
    let line = task.bindings_line(bindings);
    if line.is_empty() {
        println!("F = F1 + F2 + F3: F1 > 0 while a pure constraint is violated, F2 > 0 while a side constraint is, F3 the criterion");
    } else {
        println!("binding intervals: {line}");
        println!(
            "F = F1 + F2 + F3: F1 > 0 while a pure constraint is violated, F2 > 0 while a side constraint is, \
             F3 = max |MQN|; MQN: a minimized quantity scaled by its binding interval (|MQN| <= 1 inside it); \
             (binds): the quantity that sets F3"
        );
    }
    let extra = if r.best.len() > r.extremes { " and the best stored point" } else { "" };
    let converged = r.best.iter().filter(|b| b.converged).count();
    println!("best designs, F ascending ({} distinct, {converged} converged extremes{extra}):", r.extremes);
    for (k, b) in r.best.iter().enumerate() {
        println!("{:>3}. F = {:.6e}  (F1 {:.3e}, F2 {:.3e}, F3 {:.6})", k + 1, b.f, b.f1, b.f2, b.f3);
        if !b.converged {
            println!("     (not a converged extreme: {})", b.note.as_deref().unwrap_or("no reason given"));
        }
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
                    format!("{} = {:.4e}{} [MQN {:+.3}]{mark}", m.name, v, unit(&m.side.unit), n)
                })
                .collect();
            println!("     {}", q.join(", "));
        }
        let pcs: Vec<String> = task
            .constraints
            .iter()
            .map(|c| {
                format!("{} = {:.4}{}", c.state, b.state.get(&c.state).copied().unwrap_or(f64::NAN), unit(&c.unit))
            })
            .collect();
        if !pcs.is_empty() {
            println!("     {}", pcs.join(", "));
        }
    }
    for l in unmet(task, bindings, r) {
        println!("{l}");
    }
}

/// ` unit` after a value, or nothing.
fn unit(u: &str) -> String {
    if u.is_empty() {
        String::new()
    } else {
        format!(" {u}")
    }
}

/// How far `v` is outside `[min, max]`, as words (`None` inside).
fn outside_words(v: f64, min: f64, max: f64) -> Option<String> {
    if v.is_nan() {
        Some("undefined".into())
    } else if v < min {
        Some(format!("{:.4e} below its min {min}", min - v))
    } else if v > max {
        Some(format!("{:.4e} above its max {max}", v - max))
    } else {
        None
    }
}

/// What the best design has not reached: the pure constraints (no feasible design), the side
/// constraints, or binding intervals that no stored design enters.
fn unmet(task: &Task, bindings: &std::collections::BTreeMap<String, [f64; 2]>, r: &RunReport) -> Vec<String> {
    let Some(b) = r.best.first() else {
        return vec![format!("no design was evaluated in {} evaluations", r.evaluations)];
    };
    let get = |s: &str| b.state.get(s).copied().unwrap_or(f64::NAN);
    let mut out = Vec::new();
    if b.f1 >= task.penalties.failed {
        out.push(format!(
            "no design could be simulated in {} evaluations: every stored point failed (see `imita export {}`)",
            r.evaluations, r.run
        ));
    } else if b.f1 > 0.0 {
        out.push(format!(
            "no feasible design: none of the {} evaluations satisfies every pure constraint; the closest (design 1) misses:",
            r.evaluations
        ));
        for c in &task.constraints {
            if let Some(w) = outside_words(get(&c.state), c.min, c.max) {
                out.push(format!("     {} = {:.6e}{}, {w}", c.state, get(&c.state), unit(&c.unit)));
            }
        }
        out.push("     more evaluations (--max-evals), wider bounds or a relaxed constraint may reach them".into());
    } else if b.f2 > 0.0 {
        out.push("no design satisfies every side constraint yet; the closest (design 1) misses:".into());
        for m in task.minimized() {
            if let Some(w) = outside_words(get(&m.side.state), m.side.min, m.side.max) {
                out.push(format!("     {} = {:.6e}{}, {w}", m.name, get(&m.side.state), unit(&m.side.unit)));
            }
        }
    } else if task.minimized().is_empty() && b.f3.abs() > task.penalties.side / 4.0 {
        out.push(format!(
            "warning: the criterion's value is beyond the range where F3 is the criterion itself \
             (|F3| <= side / 4 = {}): F3 is shown compressed (the order is kept); raise [penalties] \
             (side above 4 |criterion|, pure above 2 side, failed above 1.5 pure + side)",
            task.penalties.side / 4.0
        ));
    } else {
        let far: Vec<String> = task
            .bindings_in_force(bindings)
            .iter()
            .filter_map(|(name, [lo, hi], _)| {
                let n = b.normalized.get(name).copied()?;
                (n.abs() > 1.0).then(|| {
                    let m = task.minimized().iter().find(|m| &m.name == name)?;
                    Some(format!("{name} = {:.4e} is outside [{lo}, {hi}] (MQN {n:+.3})", get(&m.side.state)))
                })?
            })
            .collect();
        if !far.is_empty() {
            out.push(format!(
                "no stored design brings every minimized quantity into its binding interval: {}; \
                 widen the interval (resume --binding) or search on",
                far.join(", ")
            ));
        }
    }
    out
}

/// A run's progress on standard error: a bar on a terminal (not with `--json`), otherwise a
/// line every [`super::progress::progress_every`]; the same extremes count as the final report.
struct RunDisplay {
    bar: std::sync::Arc<std::sync::Mutex<Option<indicatif::ProgressBar>>>,
    observer: imita::task::RunObserver,
}

impl RunDisplay {
    fn new(json: bool) -> RunDisplay {
        use std::io::IsTerminal;
        use std::time::Instant;
        let terminal = std::io::stderr().is_terminal();
        let bar = std::sync::Arc::new(std::sync::Mutex::new(None::<indicatif::ProgressBar>));
        let every = super::progress::progress_every();
        let start = Instant::now();
        let last = std::sync::Mutex::new(start);
        let b = bar.clone();
        let observer = imita::task::RunObserver(std::sync::Arc::new(move |p: &imita::task::RunProgress| {
            let best = p
                .best
                .map(|b| {
                    format!(
                        "step {}  F = {:.6e} (F1 {:.3e}, F2 {:.3e}, F3 {:.4})  ",
                        b.step(),
                        b.total(),
                        b.f1,
                        b.f2,
                        b.f3
                    )
                })
                .unwrap_or_default();
            let msg = format!("{best}{} distinct extremes", p.extremes);
            if terminal {
                if json {
                    return;
                }
                let Ok(mut g) = b.lock() else { return };
                let bar = g.get_or_insert_with(|| {
                    let bar = indicatif::ProgressBar::new(p.budget as u64);
                    bar.set_style(
                        indicatif::ProgressStyle::with_template("{bar:30} {pos}/{len} evaluations  {msg}")
                            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
                    );
                    bar
                });
                bar.set_position(p.evaluations as u64);
                bar.set_message(msg);
            } else if let Ok(mut l) = last.lock() {
                if l.elapsed() >= every {
                    *l = Instant::now();
                    eprintln!(
                        "optimize: {}/{} evaluations, {:.0} s elapsed; {msg}",
                        p.evaluations,
                        p.budget,
                        start.elapsed().as_secs_f64()
                    );
                }
            }
        }));
        RunDisplay { bar, observer }
    }

    fn finish(&self) {
        if let Some(b) = self.bar.lock().ok().and_then(|mut g| g.take()) {
            b.finish_and_clear();
        }
    }
}

fn interrupted_hint(r: &RunReport) {
    if r.stop == "interrupted" {
        eprintln!("run {} interrupted after {} evaluations; resume with: imita resume {}", r.run, r.evaluations, r.run);
    }
}

/// `imita optimize` (`farm`: the ranks of an MPI job).
pub fn optimize(engine: &Engine, task: &str, o: &RunOptions, json: bool, farm: Option<&dyn Farm>) -> Result<()> {
    shown(engine, o, json, |o| engine.optimize_with(task, o, farm))
}

/// Run `go` with the progress display, then print its report.
fn shown(
    engine: &Engine,
    o: &RunOptions,
    json: bool,
    go: impl FnOnce(&RunOptions) -> Result<RunReport, imita::task::TaskError>,
) -> Result<()> {
    let display = RunDisplay::new(json);
    let o = RunOptions { progress: Some(display.observer.clone()), ..o.clone() };
    let r = go(&o);
    display.finish();
    let r = r?;
    let stored = engine.stored_run(&r.run)?;
    print_report(&stored.task, &stored.meta.bindings, &r, json);
    interrupted_hint(&r);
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
    shown(engine, o, json, |o| engine.resume_with(run, &b, o, farm))
}

fn results(engine: &Engine) -> Result<&imita::registry::Results> {
    match engine.results() {
        Some(r) => Ok(r?),
        None => Err(BadArgument("optimization runs are kept in the results database: drop --no-db".into()).into()),
    }
}

/// `imita runs`: every run with its state, start, evaluations and best F.
pub fn runs(engine: &Engine, json: bool) -> Result<()> {
    let store = results(engine)?;
    if json {
        println!("{}", serde_json::to_string_pretty(&imita::json::runs(store)?)?);
        return Ok(());
    }
    let runs = store.runs()?;
    let best = |id: &str| imita::json::best_stored(store, id);
    if runs.is_empty() {
        println!("no runs in {}", store.path().display());
        return Ok(());
    }
    println!(
        "{:<24} {:<12} {:<17} {:>11} {:>4} {:>14} {:>8}  task",
        "run", "state", "started (UTC)", "evaluations", "step", "best F", "feasible"
    );
    for m in &runs {
        let (f, feasible) = best(&m.id)?;
        let b = f.map(|f| format!("{f:.6e}")).unwrap_or_else(|| "-".into());
        println!(
            "{:<24} {:<12} {:<17} {:>11} {:>4} {:>14} {:>8}  {}",
            m.id,
            m.status,
            imita::json::utc_minute(m.created),
            m.evaluations,
            m.step,
            b,
            if feasible { "yes" } else { "no" },
            m.task_file
        );
    }
    Ok(())
}

/// `imita runs --delete RUN`.
pub fn delete(engine: &Engine, run: &str) -> Result<()> {
    let store = results(engine)?;
    if let Some(m) = store.run(run)? {
        if m.status == "running" {
            return Err(BadArgument(format!("run {run} is being written by a running process; stop it first")).into());
        }
    }
    if !store.remove_run(run)? {
        let known: Vec<String> = store.runs()?.into_iter().map(|m| m.id).collect();
        return Err(BadArgument(format!(
            "no run `{run}` in {}; runs: {}",
            store.path().display(),
            if known.is_empty() { "none".into() } else { known.join(", ") }
        ))
        .into());
    }
    println!("deleted run {run} from {} (`imita db vacuum` reclaims its space)", store.path().display());
    Ok(())
}

/// `imita db check | vacuum | info`.
pub fn db(engine: &Engine, what: super::DbCommand) -> Result<()> {
    let store = results(engine)?;
    match what {
        super::DbCommand::Check => {
            let found = store.check()?;
            if found == ["ok"] {
                println!("{}: ok", store.path().display());
                Ok(())
            } else {
                for f in &found {
                    println!("{f}");
                }
                anyhow::bail!(
                    "{}: {} problem(s) found; keep a copy of the file; `imita runs` shows which runs still read",
                    store.path().display(),
                    found.len()
                )
            }
        }
        super::DbCommand::Vacuum => {
            let before = store.info()?.0;
            store.vacuum()?;
            let after = store.info()?.0;
            println!("{}: {before} -> {after} bytes", store.path().display());
            Ok(())
        }
        super::DbCommand::Info { json } => {
            let (file, runs) = store.info()?;
            if json {
                let list: Vec<_> =
                    runs.iter().map(|r| json!({"run": r.id, "points": r.points, "bytes": r.bytes})).collect();
                println!(
                    "{}",
                    serde_json::to_string_pretty(&json!({"path": store.path(), "bytes": file, "runs": list}))?
                );
                return Ok(());
            }
            println!("{}: {file} bytes, {} runs", store.path().display(), runs.len());
            println!("{:<24} {:>10} {:>14}", "run", "points", "bytes");
            for r in runs {
                println!("{:<24} {:>10} {:>14}", r.id, r.points, r.bytes);
            }
            Ok(())
        }
    }
}

/// `imita show`.
pub fn show(engine: &Engine, run: &str, json: bool, plot: Option<&str>) -> Result<()> {
    let stored = engine.stored_run(run)?;
    let report = engine.stored_report(&stored)?;
    if let Some(dir) = plot {
        let rows = engine.points_in_force(&stored)?;
        super::plot::run(dir, &stored.task, &stored.meta, &rows, &report)
            .with_context(|| format!("writing the plots into {dir}"))?;
        if !json {
            println!("wrote {dir}/objective.svg, {dir}/compromise.svg, {dir}/projections.svg");
        }
    }
    print_report(&stored.task, &stored.meta.bindings, &report, json);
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
    let (names, rows) = results(engine)?.points_raw(run)?;
    let task = &stored.task;
    let sink: Box<dyn std::io::Write> = if file == "-" {
        Box::new(std::io::stdout().lock())
    } else {
        Box::new(std::fs::File::create(file).with_context(|| format!("creating {file}"))?)
    };
    let mut out = std::io::BufWriter::with_capacity(1 << 20, sink);
    // F is scored under the intervals now in force, from the stored state variables
    let scorer = imita::task::Scorer::new(task).map_err(BadArgument)?;
    let bindings = &stored.meta.bindings;
    let line = task.bindings_line(bindings);
    if !line.is_empty() {
        writeln!(out, "# F scored under the binding intervals {line}")?;
    }
    let mut head: Vec<String> = vec!["seq".into(), "series".into()];
    // design variables as `x.<name>` (a variable may be called F)
    head.extend(task.variables.iter().map(|v| format!("x.{}", v.name)));
    head.extend(["F", "F1", "F2", "F3", "failure"].map(String::from));
    head.extend(task.states.iter().cloned());
    writeln!(out, "{}", head.iter().map(|h| csv_field(h)).collect::<Vec<_>>().join(","))?;
    // each state column's place among the stored values, found once
    let at: Vec<Option<usize>> = task.states.iter().map(|s| names.iter().position(|n| n == s)).collect();
    let points = imita::task::rebind::StoredPoints::new(names, rows);
    let parts = imita::task::rebind::rescore(task, &scorer, &points, bindings);
    for (r, p) in points.raw.iter().zip(&parts) {
        write!(out, "{},{}", r.seq, r.series)?;
        for x in &r.x {
            write!(out, ",{x:e}")?;
        }
        for v in [p.total(), p.f1, p.f2, p.f3] {
            write!(out, ",{v:e}")?;
        }
        write!(out, ",{}", csv_field(r.failure.as_deref().unwrap_or("")))?;
        for i in &at {
            match i.and_then(|i| r.state.get(i)).filter(|_| r.failure.is_none()) {
                Some(v) => write!(out, ",{v:e}")?,
                None => out.write_all(b",")?,
            }
        }
        out.write_all(b"\n")?;
    }
    out.flush()?;
    if file != "-" {
        println!("wrote {} points of run {run} to {file}", points.len());
        if !line.is_empty() {
            println!("F scored under the binding intervals {line}");
        }
    }
    Ok(())
}

/// `imita sections`.
#[allow(clippy::too_many_arguments)]
pub fn sections(
    engine: &Engine,
    run: &str,
    design: usize,
    vary: &str,
    range: Option<&str>,
    points: usize,
    plot: Option<&str>,
    threads: Option<usize>,
    json: bool,
) -> Result<()> {
    let vary: Vec<String> = vary.split(',').map(|s| s.trim().to_string()).filter(|s| !s.is_empty()).collect();
    let ranges = match range {
        None => vec![],
        Some(r) => r
            .split(',')
            .map(|it| {
                let bad = || BadArgument(format!("--range `{it}`: expected LO:HI"));
                let (lo, hi) = it.split_once(':').ok_or_else(bad)?;
                let num = |s: &str| s.trim().parse::<f64>().map_err(|_| bad());
                Ok([num(lo)?, num(hi)?])
            })
            .collect::<Result<Vec<_>>>()?,
    };
    let stored = engine.stored_run(run)?;
    let spec = imita::task::section::SectionSpec { design, vary, ranges, points };
    let report = super::progress::progress_reporter("section", None);
    let tell = |done: usize, total: usize| (report.0)(done as f64 / total.max(1) as f64);
    let control = imita::task::section::SectionControl { progress: Some(&tell), cancel: None, threads };
    let section = engine.section(&stored, &spec, &control, None)?;
    if let Some(file) = plot {
        super::plot::section(file, &stored.task, &section).with_context(|| format!("writing {file}"))?;
    }
    if json {
        println!("{}", serde_json::to_string_pretty(&section).unwrap_or_default());
        return Ok(());
    }
    let names: Vec<&str> = section.axes.iter().map(|a| a.name.as_str()).collect();
    println!(
        "section {} of run {} through design {} ({} points, stored; `imita sections` again adds another):",
        section.id,
        section.run,
        spec.design,
        section.points.len()
    );
    println!("{:>14} {:>14} {:>12} {:>12} {:>14}", names.join(" / "), "F", "F1", "F2", "F3");
    for p in &section.points {
        let at: Vec<String> = p.at.iter().map(|v| format!("{v:.6e}")).collect();
        let fail = p.failure.as_deref().map(|f| format!("  (failed: {f})")).unwrap_or_default();
        println!("{:>14} {:>14.6e} {:>12.3e} {:>12.3e} {:>14.6}{fail}", at.join(" / "), p.f, p.f1, p.f2, p.f3);
    }
    if let Some(file) = plot {
        println!("wrote {file}");
    }
    Ok(())
}
