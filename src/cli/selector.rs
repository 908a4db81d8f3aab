//! The `train` and `selector` commands: the planned experiment, and what the
//! learned selector predicts, knows and achieves.

use std::collections::BTreeMap;

use anyhow::{bail, Result};
use imita::core::model::Model;
use imita::registry::store::machine_fingerprint;
use imita::registry::{Candidate, CostSource};
use imita::train::{TrainKind, TrainOptions};
use imita::{Engine, TransientSettings};
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::json;

use super::BadArgument;

/// Parse `--kinds`; empty means all.
pub fn kinds(names: &[String]) -> Result<Vec<TrainKind>> {
    if names.is_empty() {
        return Ok(TrainKind::ALL.to_vec());
    }
    names
        .iter()
        .map(|n| {
            TrainKind::parse(n).ok_or_else(|| {
                BadArgument(format!("--kinds: unknown kind `{n}`; expected linalg, eigen, random or transient")).into()
            })
        })
        .collect()
}

/// Training or evaluation settings from `--kinds`, `--budget` and `--seed`.
pub fn options(kinds_arg: &[String], budget: f64, seed: u64) -> Result<TrainOptions> {
    if !(budget.is_finite() && budget > 0.0) {
        bail!(BadArgument(format!("--budget: expected a positive number of seconds, found {budget}")));
    }
    Ok(TrainOptions { kinds: kinds(kinds_arg)?, budget, seed, ..Default::default() })
}

fn need_store(engine: &Engine) -> Result<()> {
    if engine.store()?.is_none() {
        bail!(BadArgument("this command needs the timing database (remove --no-db, or free the database)".into()));
    }
    Ok(())
}

/// `imita train`.
pub fn train(engine: &Engine, o: &TrainOptions) -> Result<()> {
    need_store(engine)?;
    let bar = ProgressBar::new((o.budget * 10.0) as u64);
    bar.set_style(
        ProgressStyle::with_template("{elapsed_precise} [{bar:40}] {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    let stored = engine.train(o, &mut |p| {
        bar.set_position(((p.elapsed * 10.0) as u64).min((o.budget * 10.0) as u64));
        bar.set_message(format!("{} points, {} records; {}", p.points, p.records, p.last));
    })?;
    bar.finish_and_clear();
    let path = engine.store()?.map(|s| s.path().display().to_string()).unwrap_or_default();
    println!("stored {stored} timing records in {path}");
    Ok(())
}

fn print_candidates(title: &str, cands: &[Candidate], work: f64) {
    println!("{title}:");
    let chosen = cands.iter().position(|c| c.prediction.is_ok());
    for (i, c) in cands.iter().enumerate() {
        let mark = if Some(i) == chosen { "->" } else { "  " };
        match &c.prediction {
            Ok(p) => {
                let source = match p.source {
                    CostSource::Fitted(k) => format!("fitted to {k} records"),
                    CostSource::Prior => "built-in prior".into(),
                };
                let untrained = if c.trained { "" } else { "; not timed by train" };
                if (p.seconds * work).is_finite() {
                    let (name, s) = (&c.name, p.seconds * work);
                    println!("  {mark} {name:<14} {s:>11.3e} s  ({source}; {}{untrained})", c.accuracy);
                } else {
                    println!("     {:<14} not chosen automatically: it runs only when named (--method)", c.name);
                }
            }
            Err(r) if r.starts_with(imita::registry::NOT_AUTOMATIC) => {
                println!("     {:<14} {r} ({})", c.name, c.accuracy)
            }
            Err(r) => println!("     {:<14} refused: {r}", c.name),
        }
    }
}

/// `imita selector explain MODEL`.
pub fn explain(engine: &Engine, m: &Model, settings: TransientSettings, json_out: bool) -> Result<()> {
    let f = m.features();
    let imita::json::Explained { kinds, linalg } = imita::json::explain_candidates(engine, m, settings)?;
    if json_out {
        let v = imita::json::explain(m, &imita::json::Explained { kinds, linalg });
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    println!(
        "model \"{}\": n = {}, n_h = {}, n_p = {}, nonlinear links = {}; machine {}",
        m.name,
        f.n,
        f.n_h,
        f.n_p,
        f.n_nonlinear,
        machine_fingerprint()
    );
    for (k, c, w) in &kinds {
        let title = if k == "transient" {
            format!("transient (t_end {}, dt {}: {} output samples)", settings.t_end, settings.dt, w)
        } else {
            k.clone()
        };
        print_candidates(&title, c, *w);
    }
    for (k, c) in &linalg {
        print_candidates(k, c, 1.0);
    }
    Ok(())
}

/// `imita selector stats`.
pub fn stats(engine: &Engine, json_out: bool) -> Result<()> {
    need_store(engine)?;
    let store = engine.store()?.expect("checked");
    let records = store.records()?;
    let here = machine_fingerprint();
    let mut groups: BTreeMap<(String, String), Vec<&imita::registry::Record>> = BTreeMap::new();
    let mut machines: BTreeMap<String, usize> = BTreeMap::new();
    for r in &records {
        *machines.entry(r.machine.clone()).or_default() += 1;
        if r.machine == here {
            groups.entry((r.kind.clone(), r.method.clone())).or_default().push(r);
        }
    }
    let rows: Vec<_> = groups
        .iter()
        .map(|((kind, method), rs)| {
            let mut per: Vec<f64> = rs.iter().map(|r| r.seconds / r.work).collect();
            per.sort_by(f64::total_cmp);
            let nmin = rs.iter().map(|r| r.features.n).min().unwrap_or(0);
            let nmax = rs.iter().map(|r| r.features.n).max().unwrap_or(0);
            let runs = rs.iter().filter(|r| r.source == "run").count();
            json!({"kind": kind, "method": method, "records": rs.len(), "from_runs": runs,
                   "n_min": nmin, "n_max": nmax, "median_seconds_per_work": per[per.len() / 2],
                   "fitted": rs.len() >= imita::registry::selector::MIN_RECORDS})
        })
        .collect();
    if json_out {
        let v = json!({"path": store.path().display().to_string(), "records": records.len(),
                       "machine": here, "machines": machines, "methods": rows});
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    println!("timing database {}: {} records", store.path().display(), records.len());
    for (m, k) in &machines {
        println!("  {k:>6} from {m}{}", if *m == here { " (this machine)" } else { " (not used here)" });
    }
    // columns as wide as their widest entry (serde_json values ignore width in Display: as text first)
    let text = |r: &serde_json::Value, k: &str| r[k].as_str().map(str::to_string).unwrap_or_else(|| r[k].to_string());
    let wk = rows.iter().map(|r| text(r, "kind").len()).chain([4]).max().unwrap_or(4);
    let wm = rows.iter().map(|r| text(r, "method").len()).chain([6]).max().unwrap_or(6);
    let ns: Vec<String> = rows.iter().map(|r| format!("{}..{}", text(r, "n_min"), text(r, "n_max"))).collect();
    let wn = ns.iter().map(String::len).chain([1]).max().unwrap_or(1);
    println!(
        "{:<wk$}  {:<wm$}  {:>7}  {:>6}  {:>wn$}  {:>13}  model",
        "kind", "method", "records", "runs", "n", "median s/work"
    );
    for (r, n) in rows.iter().zip(&ns) {
        println!(
            "{:<wk$}  {:<wm$}  {:>7}  {:>6}  {:>wn$}  {:>13.3e}  {}",
            text(r, "kind"),
            text(r, "method"),
            text(r, "records"),
            text(r, "from_runs"),
            n,
            r["median_seconds_per_work"].as_f64().unwrap_or(0.0),
            if r["fitted"].as_bool() == Some(true) { "fitted" } else { "prior (too few records)" }
        );
    }
    Ok(())
}

/// `imita selector evaluate`.
pub fn evaluate(engine: &Engine, o: &TrainOptions, cases: usize, json_out: bool) -> Result<()> {
    let ev = engine.evaluate(o, cases)?;
    if json_out {
        let by_kind: serde_json::Map<String, serde_json::Value> =
            ev.by_kind.iter().map(|(k, s)| (k.clone(), serde_json::to_value(s).unwrap_or_default())).collect();
        let v = json!({"cases": ev.cases, "within_1_25": ev.within_1_25, "mean_regret": ev.mean_regret,
                       "by_kind": by_kind, "detail": ev.detail});
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    println!("{:<24} {:>6} {:>12} {:>12}", "kind", "cases", "within 1.25x", "mean regret");
    for (k, s) in &ev.by_kind {
        println!("{k:<24} {:>6} {:>11.1}% {:>11.1}%", s.cases, 100.0 * s.within_1_25, 100.0 * s.mean_regret);
    }
    println!("{:<24} {:>6} {:>11.1}% {:>11.1}%", "all", ev.cases, 100.0 * ev.within_1_25, 100.0 * ev.mean_regret);
    Ok(())
}
