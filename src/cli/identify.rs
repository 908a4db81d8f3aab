//! The `identify` and `bench-identify` commands.

use anyhow::{Context as _, Result};
use imita::identify::{self, IdentifyOptions, Signals};
use imita::Engine;
use serde_json::json;

use super::BadArgument;

/// Options of `imita identify`.
pub struct IdentifyArgs {
    pub files: Vec<String>,
    pub signals: String,
    pub mass: Option<f64>,
    pub bank: Vec<String>,
    pub validate: Option<String>,
    pub smooth: usize,
    pub slow_band: f64,
    pub min_gain: f64,
    pub json: bool,
    pub plot: Option<String>,
}

/// `imita identify`.
pub fn run(engine: &Engine, a: IdentifyArgs) -> Result<()> {
    if a.files.is_empty() {
        return Err(BadArgument("identify: give at least one realization (CSV)".into()).into());
    }
    if !(a.min_gain.is_finite() && a.min_gain > 0.0 && a.min_gain < 1.0) {
        return Err(BadArgument(format!("--min-gain: expected a fraction in (0, 1), found {}", a.min_gain)).into());
    }
    if !(a.slow_band.is_finite() && a.slow_band >= 0.0) {
        return Err(BadArgument(format!("--slow-band: expected a non-negative number, found {}", a.slow_band)).into());
    }
    let signals = Signals::parse(&a.signals).map_err(BadArgument)?;
    let data = a
        .files
        .iter()
        .map(|f| identify::realization(f, &signals, a.mass).map_err(BadArgument))
        .collect::<Result<Vec<_>, _>>()?;
    let held = match &a.validate {
        Some(f) => Some(identify::realization(f, &signals, a.mass).map_err(BadArgument)?),
        None => None,
    };
    let mut o =
        IdentifyOptions { bank: a.bank.clone(), smooth: a.smooth, slow_band: a.slow_band, ..Default::default() };
    o.params.min_gain = a.min_gain;
    let (model, report) = engine.identify(&data, held.as_ref(), &o).map_err(BadArgument)?;
    if let Some(p) = &a.plot {
        super::plot::identification(p, &data, &|z, v| model.force(z, v)).with_context(|| format!("writing {p}"))?;
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(());
    }
    let plural = |n: usize, one: &str, many: &str| format!("{n} {}", if n == 1 { one } else { many });
    println!(
        "identified {} from {}:",
        plural(report.terms.len(), "term", "terms"),
        plural(data.len(), "realization", "realizations")
    );
    for t in &report.terms {
        println!("  {:<32} {:>14.6e} +- {:.2e}", t.name, t.coefficient, t.std_error);
    }
    for f in &report.fit {
        println!("fit {}: rms error {:.4e}, relative {:.4}", f.file, f.rms_error, f.relative_error);
    }
    if let Some(v) = &report.validation {
        println!("validation {}: rms error {:.4e}, relative {:.4}", v.file, v.rms_error, v.relative_error);
    }
    println!("link keys for the model file:\n{}", report.toml);
    if let Some(p) = &a.plot {
        println!("wrote {p}");
    }
    Ok(())
}

/// `imita bench-identify`.
pub fn bench(engine: &Engine, trials: u64, noise: f64, json: bool) -> Result<()> {
    if !(noise.is_finite() && noise >= 0.0) {
        return Err(BadArgument(format!("--noise: expected a non-negative fraction, found {noise}")).into());
    }
    let rows = engine.bench_identify(trials, noise).map_err(anyhow::Error::msg)?;
    if json {
        println!("{}", serde_json::to_string_pretty(&json!({ "noise": noise, "rows": rows }))?);
        return Ok(());
    }
    println!(
        "{:<18} {:<14} {:>6} {:>8} {:>16} {:>7} {:>16}",
        "case", "method", "trials", "right", "worst coef err", "terms", "validation err"
    );
    let pct = |x: f64| if x.is_finite() { format!("{:.2}%", 100.0 * x) } else { "-".into() };
    for r in rows {
        println!(
            "{:<18} {:<14} {:>6} {:>7.0}% {:>16} {:>7.0} {:>16}",
            r.case,
            r.method,
            r.trials,
            100.0 * r.right,
            pct(r.median_worst_error),
            r.median_terms,
            pct(r.median_validation)
        );
    }
    println!("right: the true terms and no others, each coefficient within 5%; errors are medians over the trials");
    Ok(())
}
