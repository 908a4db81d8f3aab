//! The `search` and `bench-search` commands.

use std::ops::ControlFlow;

use anyhow::{Context as _, Result};
use imita::search::{self, SearchSpec};
use imita::Engine;
use serde_json::json;

use super::BadArgument;

/// Options of `imita search`.
pub struct SearchArgs {
    pub expr: Option<String>,
    pub bounds: Option<String>,
    pub function: Option<String>,
    pub dim: Option<usize>,
    /// Rotation seed of a catalogue function.
    pub rotate: Option<u64>,
    /// Shift seed of a catalogue function.
    pub shift: Option<u64>,
    pub searcher: String,
    pub max_evals: usize,
    pub extremes: usize,
    pub seed: u64,
    pub threads: Option<usize>,
    pub json: bool,
    pub plot: Option<String>,
    pub settings: Vec<(String, f64)>,
    /// CPU work added to every evaluation (ms), for benchmarks of parallel evaluation.
    pub busy_ms: f64,
}

/// Parse `--set key=value` items.
pub fn settings(items: &[String]) -> Result<Vec<(String, f64)>> {
    items
        .iter()
        .map(|it| {
            let (k, v) = it.split_once('=').ok_or_else(|| BadArgument(format!("--set `{it}`: expected KEY=VALUE")))?;
            let v: f64 = v.trim().parse().map_err(|_| BadArgument(format!("--set `{it}`: `{v}` is not a number")))?;
            Ok((k.trim().to_string(), v))
        })
        .collect()
}

/// The objective, box and label of `imita search`'s arguments.
pub fn objective(a: &SearchArgs) -> Result<(search::BoxedObjective, imita::core::Bounds, String)> {
    if !(a.busy_ms.is_finite() && a.busy_ms >= 0.0) {
        return Err(BadArgument(format!("--busy-ms: expected a non-negative number, found {}", a.busy_ms)).into());
    }
    let (objective, bounds, label) = match (&a.expr, &a.function) {
        (Some(_), None) if a.rotate.is_some() || a.shift.is_some() => {
            return Err(BadArgument("--rotate and --shift move a catalogue --function, not an --expr".into()).into())
        }
        (Some(e), None) => {
            let text = a.bounds.as_deref().ok_or_else(|| BadArgument("--expr needs --bounds LO:HI,..".into()))?;
            let b = search::parse_bounds(text).map_err(BadArgument)?;
            let f = search::expression(e, b.lower.len()).map_err(BadArgument)?;
            (f, b, e.clone())
        }
        (None, Some(name)) => {
            let tf = imita_search_function(name)?;
            let m = tf.dim(a.dim).map_err(BadArgument)?;
            let b = match &a.bounds {
                Some(t) => search::parse_bounds(t).map_err(BadArgument)?,
                None => (tf.bounds)(m),
            };
            if b.lower.len() != m {
                return Err(
                    BadArgument(format!("--bounds gives {} dimensions, the function has {m}", b.lower.len())).into()
                );
            }
            if a.rotate.is_none() && a.shift.is_none() {
                (search::test_function(&tf), b, name.clone())
            } else {
                let t = imita_search::functions::Transformed::new(tf, m, a.rotate, a.shift).map_err(BadArgument)?;
                let label = format!("{name} (rotated {:?}, shifted {:?})", a.rotate, a.shift);
                (Box::new(move |x: &[f64]| Ok(t.eval(x))) as search::BoxedObjective, b, label)
            }
        }
        _ => return Err(BadArgument("give either --expr EXPR --bounds .. or --function NAME [--dim M]".into()).into()),
    };
    if a.busy_ms > 0.0 {
        let busy = std::time::Duration::from_secs_f64(a.busy_ms / 1000.0);
        let inner = objective;
        let objective: search::BoxedObjective = Box::new(move |x: &[f64]| {
            // spin (not sleep): the cost of a simulation occupies a core
            let t = std::time::Instant::now();
            let mut acc = 0.0f64;
            while t.elapsed() < busy {
                acc = std::hint::black_box(acc + 1.0);
            }
            inner(x)
        });
        return Ok((objective, bounds, label));
    }
    Ok((objective, bounds, label))
}

/// `imita search` (`farm`: the ranks of an MPI job).
pub fn run(engine: &Engine, a: SearchArgs, farm: Option<&dyn imita::farm::Farm>) -> Result<()> {
    let (objective, bounds, label) = objective(&a)?;
    // settings are checked here so a bad one is bad input (exit 2)
    let mut probe = engine.registry().searcher(&a.searcher)?;
    for (k, v) in &a.settings {
        probe.set(k, *v).map_err(|e| BadArgument(format!("--set {k}={v}: {e}")))?;
    }
    if a.max_evals == 0 || a.extremes == 0 {
        return Err(BadArgument("--max-evals and --extremes must be at least 1".into()).into());
    }
    let spec = SearchSpec {
        searcher: a.searcher.clone(),
        bounds: bounds.clone(),
        max_evals: a.max_evals,
        extremes: a.extremes,
        seed: a.seed,
        threads: a.threads,
        settings: a.settings.clone(),
    };
    let mut history = Vec::new();
    let out = engine
        .search_with(
            &spec,
            &objective,
            &mut |r| {
                if a.plot.is_some() {
                    history.push((r.points.to_vec(), r.regions.clone()));
                }
                ControlFlow::Continue(())
            },
            farm,
        )
        .with_context(|| format!("search of {label}"))?;
    if let Some(path) = &a.plot {
        super::plot::search(path, &bounds, &history, &out.extremes).with_context(|| format!("writing {path}"))?;
    }
    if out.extremes.is_empty() {
        anyhow::bail!(
            "search of {label}: every one of the {} points tried was undefined (an error, NaN or an infinity): \
             check the objective over the bounds (a division by zero?)",
            out.evaluations
        );
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&imita::json::search(&a.searcher, &out))?);
        return Ok(());
    }
    println!("{} on {label}: {} evaluations in {} series ({:?})", a.searcher, out.evaluations, out.series, out.stop);
    for (i, e) in out.extremes.iter().enumerate() {
        let x: Vec<String> = e.x.iter().map(|v| format!("{v:.6}")).collect();
        println!("  {}. f = {:.10}  at [{}]", i + 1, e.f, x.join(", "));
        if !e.converged {
            println!("     (not converged: {})", e.note.as_deref().unwrap_or("no reason given"));
        }
    }
    Ok(())
}

fn imita_search_function(name: &str) -> Result<imita_search::functions::TestFunction> {
    imita_search::functions::by_name(name).ok_or_else(|| {
        let names: Vec<&str> = imita_search::functions::catalogue().iter().map(|f| f.name).collect();
        BadArgument(format!("--function: unknown `{name}`; catalogue: {}", names.join(", "))).into()
    })
}

/// `imita bench-search`: every function of the suite (or those named) at its
/// default dimension, or at `dim` (the whole catalogue then leaves out the
/// functions defined for another dimension only; a named one is an error).
#[allow(clippy::too_many_arguments)]
pub fn bench(
    engine: &Engine,
    searchers: &[String],
    functions: &[String],
    dim: Option<usize>,
    seeds: u64,
    transformed: bool,
    max_evals: usize,
    settings: &[(String, f64)],
    json_out: bool,
) -> Result<()> {
    let movable = |f: &imita_search::functions::TestFunction, m: usize| {
        !transformed || imita_search::functions::x_star(f.name, m).is_some()
    };
    let suite: Vec<(imita_search::functions::TestFunction, usize)> = if functions.is_empty() {
        let all = if transformed { imita_search::functions::catalogue() } else { search::suite() };
        all.into_iter().filter_map(|f| f.dim(dim).ok().map(|m| (f, m))).filter(|(f, m)| movable(f, *m)).collect()
    } else {
        functions
            .iter()
            .map(|n| {
                let f = imita_search_function(n)?;
                let m = f.dim(dim).map_err(|e| BadArgument(format!("--dim: {e}")))?;
                if !movable(&f, m) {
                    return Err(BadArgument(format!(
                        "--transformed: function {} cannot be moved, its minimizer is not known in closed form",
                        f.name
                    ))
                    .into());
                }
                Ok((f, m))
            })
            .collect::<Result<_>>()?
    };
    let mut rows = Vec::new();
    for (f, m) in &suite {
        for s in searchers {
            let extremes = if f.name == "paper" { 4 } else { 1 };
            let row = engine.bench_search(s, f, *m, seeds, transformed, max_evals, extremes, settings)?;
            if !json_out {
                println!(
                    "{:<21}{} {:<8} success {:>5.1}%  median evals to success {:>8}  median evals {:>8.0}{}",
                    format!("{} ({})", row.function, row.dim),
                    if transformed { " rotated+shifted" } else { "" },
                    row.searcher,
                    100.0 * row.success,
                    row.median_evals_to_success.map(|v| format!("{v:.0}")).unwrap_or_else(|| "-".into()),
                    row.median_evals,
                    row.four_best.map(|v| format!("  four best {:.0}%", 100.0 * v)).unwrap_or_default()
                );
            }
            rows.push(row);
        }
    }
    if json_out {
        println!(
            "{}",
            serde_json::to_string_pretty(
                &json!({"seeds": seeds, "max_evals": max_evals, "transformed": transformed, "rows": rows})
            )?
        );
    }
    Ok(())
}
