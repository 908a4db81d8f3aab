//! The analysis commands: `check`, `eigen`, `simulate`, `plot-link`, `compare-transient`,
//! `random` and `methods`, and how they print.

use anyhow::{Context as _, Result};
use imita::core::model::{End, Model, OutputOf, Target};
use imita::core::MethodKind;
use imita::{EigenOptions, Engine};

use super::plot;
use super::progress::progress_reporter;
use super::{auto, count, BadArgument};

/// The options of `imita simulate`, as parsed.
#[derive(clap::Args)]
pub struct SimulateArgs {
    /// The model file (TOML).
    pub model: String,
    /// Transient method: auto, stitching, rk45, newmark (see `imita methods`).
    #[arg(long, default_value = "auto")]
    pub method: String,
    /// End time (s).
    #[arg(long)]
    pub t_end: f64,
    /// Output interval (s); also newmark's step.
    #[arg(long)]
    pub dt: f64,
    /// Relative tolerance of adaptive methods.
    #[arg(long, default_value_t = 1e-8)]
    pub tolerance: f64,
    /// Seed of every random choice.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Statistics over [skip, t_end] (skip the start-up).
    #[arg(long, default_value_t = 0.0)]
    pub skip: f64,
    /// Harmonics of each random excitation's realization.
    #[arg(value_parser = count, long, default_value_t = 16)]
    pub terms: usize,
    /// Limit on switches and impacts (more is an error).
    #[arg(value_parser = count, long, default_value_t = 1_000_000)]
    pub max_events: usize,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
    /// Write the history as CSV (t, q:<coord>, v:<coord>).
    #[arg(long)]
    pub out: Option<String>,
    /// Draw the displacements against time (SVG).
    #[arg(long)]
    pub plot: Option<String>,
    /// Keep every K-th sample for --out, --plot and --json (statistics see every sample).
    #[arg(value_parser = count, long, default_value_t = 1, value_name = "K")]
    pub every: usize,
    /// Memory the kept samples may take (bytes); a run that would need more is refused up front.
    #[arg(long, default_value_t = 1e9, value_name = "BYTES")]
    pub max_memory: f64,
    /// A body that starts inside a stop is moved onto it (default: an error naming the link).
    #[arg(long)]
    pub push_out: bool,
    /// Allow --dt below 1e-12 of --t-end.
    #[arg(long)]
    pub fine_dt: bool,
}

/// The options of `imita random`, as parsed.
#[derive(clap::Args)]
pub struct RandomArgs {
    /// The model file (TOML).
    pub model: String,
    /// Run a dense analysis above state order 4000.
    #[arg(long)]
    pub large: bool,
    /// Random-response method: auto, lyapunov, spectral (see `imita methods`).
    #[arg(long, default_value = "auto")]
    pub method: String,
    /// Relative tolerance of the method's quadrature.
    #[arg(long, default_value_t = 1e-10)]
    pub tolerance: f64,
    /// statlin stops when no dispersion changes by more than this (percent).
    #[arg(long, default_value_t = 0.1)]
    pub tolerance_percent: f64,
    /// monte-carlo: realizations (the least number; more run until --confidence-percent holds).
    #[arg(value_parser = count, long, default_value_t = 16)]
    pub samples: usize,
    /// monte-carlo: realizations go on until every variance's 95% interval is within this
    /// percentage of it (0: exactly --samples realizations).
    #[arg(long, default_value_t = 2.0)]
    pub confidence_percent: f64,
    /// monte-carlo: harmonics per random source and realization.
    #[arg(value_parser = count, long, default_value_t = 128)]
    pub terms: usize,
    /// Seed of every random choice.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Lags (s) of the correlation functions K_qq(tau), comma-separated.
    #[arg(long, value_delimiter = ',')]
    pub tau: Vec<f64>,
    /// Draw the correlation functions of the coordinates (SVG), up to the largest --tau
    /// (default: 8 decay times of the slowest mode).
    #[arg(long)]
    pub plot: Option<String>,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

fn end_name(m: &Model, e: End) -> String {
    match e {
        End::Body(b) => m.bodies[b].name.clone(),
        End::Ground => "ground".into(),
    }
}

pub fn check(m: &Model, json: bool) -> Result<()> {
    if json {
        println!("{}", serde_json::to_string_pretty(&imita::json::check(m))?);
        return Ok(());
    }
    let f = m.features();
    let coords = m.coordinates();
    let free = m.unattached_bodies();
    println!("model \"{}\" ({}): valid", m.name, m.structure.as_str());
    println!("coordinates ({}): {}", coords.len(), coords.join(", "));
    println!("links ({}):", m.links.len());
    for l in &m.links {
        let mut laws = Vec::new();
        if let Some(c) = &l.characteristic {
            laws.push(format!("elastic law {}", c.law.kind()));
        }
        if let Some(c) = &l.damping_characteristic {
            laws.push(format!("dissipative law {}", c.law.kind()));
        }
        let laws = if laws.is_empty() { "linear".to_string() } else { laws.join(", ") };
        println!("  {}: {} - {} ({laws})", l.name, m.bodies[l.first].name, end_name(m, l.second));
    }
    println!("excitations ({}):", m.excitations.len());
    for e in &m.excitations {
        let at = match e.target {
            Target::Body { body, dof } => format!("{}.{}", m.bodies[body].name, m.structure.dofs()[dof]),
            Target::Ground { link, axis } => {
                format!("ground end of {} along {}", m.links[link].name, m.structure.axes()[axis])
            }
        };
        println!("  {}: {} on {at}", e.name, e.law.kind());
    }
    println!("outputs ({}):", m.outputs.len());
    for o in &m.outputs {
        let of = match o.of {
            OutputOf::Body { body, dof, .. } => format!("{}.{}", m.bodies[body].name, m.structure.dofs()[dof]),
            OutputOf::Link { link, axis } => format!("link {} along {}", m.links[link].name, m.structure.axes()[axis]),
        };
        println!("  {}: {} of {of}", o.name, o.kind.as_str());
    }
    println!("features: n = {}, n_h = {}, n_p = {}, nonlinear links = {}", f.n, f.n_h, f.n_p, f.n_nonlinear);
    for b in free {
        println!("warning: body \"{b}\" is attached to nothing: it has free rigid-body modes (random analyses will refuse them)");
    }
    Ok(())
}

fn print_eigen(m: &Model, sol: &imita::EigenSolution, omega: Option<f64>, json: bool) -> Result<()> {
    if json {
        use std::io::Write;
        let coords = m.coordinates();
        // written as it serializes: the shapes of a large model are half a million numbers
        let mut out = std::io::BufWriter::with_capacity(1 << 16, std::io::stdout().lock());
        imita::json::EigenJson::new(&coords, sol, omega)
            .write_pretty(&mut out)
            .context("writing the eigen analysis")?;
        writeln!(out).and_then(|()| out.flush()).context("writing the eigen analysis")?;
        return Ok(());
    }
    let coords = m.coordinates();
    println!("eigenvalues lambda = -mu +- i nu of \"{}\" (method {})", m.name, sol.method);
    let ratio = if omega.is_some() { "   nu/omega" } else { "" };
    println!("{:>4} {:>14} {:>14} {:>12} {:>12}{ratio}", "mode", "mu [1/s]", "nu [rad/s]", "f [Hz]", "zeta");
    for (i, md) in sol.modes.iter().enumerate() {
        let zeta = md.damping_ratio.map(|z| format!("{z:12.6}")).unwrap_or_else(|| format!("{:>12}", "rigid"));
        let r = omega.map(|w| format!(" {:10.4}", md.nu / w)).unwrap_or_default();
        println!("{:>4} {:>14.6} {:>14.6} {:>12.6} {zeta}{r}", i + 1, md.mu, md.nu, md.frequency_hz);
    }
    for (i, md) in sol.modes.iter().enumerate() {
        if let Some(s) = &md.shape {
            let parts: Vec<String> =
                coords.iter().zip(s).map(|(c, z)| format!("{c} = {:.6}{:+.6}i", z.re, z.im)).collect();
            println!("shape {}: {}", i + 1, parts.join(", "));
        }
    }
    Ok(())
}

fn deviation(a: &imita::TransientSolution, b: &imita::TransientSolution) -> f64 {
    let scale = b.q.iter().map(|q| q.amax()).fold(0.0, f64::max).max(f64::MIN_POSITIVE);
    a.q.iter().zip(&b.q).map(|(x, y)| (x - y).amax()).fold(0.0, f64::max) / scale
}

fn timed(
    engine: &Engine,
    m: &Model,
    method: &str,
    settings: imita::TransientSettings,
    repeats: usize,
) -> Result<(f64, imita::TransientSolution)> {
    let opts = imita::TransientOptions { method: Some(method.into()), settings, progress: None };
    let mut times = Vec::new();
    let mut last = None;
    for _ in 0..repeats {
        let start = std::time::Instant::now();
        let (sol, _) = engine.simulate(m, &opts)?;
        times.push(start.elapsed().as_secs_f64());
        last = Some(sol);
    }
    times.sort_by(f64::total_cmp);
    Ok((times[times.len() / 2], last.expect("repeats >= 1")))
}

pub fn compare_transient(engine: &Engine, m: &Model, t_end: f64, dt: f64, accuracy: f64, repeats: usize) -> Result<()> {
    let base = imita::TransientSettings { t_end, dt, ..Default::default() };
    let (t_st, st) = timed(engine, m, "stitching", base, repeats)?;
    let (_, tight) = timed(engine, m, "rk45", imita::TransientSettings { tolerance: 1e-13, ..base }, 1)?;
    let st_err = deviation(&st, &tight);
    println!(
        "model \"{}\": n = {}, t_end = {t_end} s, dt = {dt} s, {} switches, {} impacts",
        m.name,
        m.n(),
        st.switches,
        st.impacts.len()
    );
    println!("stitching: {:.3e} s (median of {repeats}), deviation from rk45 at tol 1e-13: {st_err:.2e}", t_st);
    let mut tol = 1e-5;
    while tol >= 1e-13 {
        let (t_rk, rk) = timed(engine, m, "rk45", imita::TransientSettings { tolerance: tol, ..base }, repeats)?;
        let err = deviation(&rk, &st);
        println!("rk45 tol {tol:.0e}: {t_rk:.3e} s, deviation from stitching {err:.2e}");
        if err <= accuracy {
            println!("at accuracy {accuracy:.0e}: stitching is {:.1}x faster than rk45", t_rk / t_st);
            return Ok(());
        }
        tol /= 10.0;
    }
    anyhow::bail!("rk45 did not reach accuracy {accuracy:e} down to tolerance 1e-13")
}

fn print_random(m: &Model, p: &imita::RandomProblem, sol: &imita::RandomSolution, json: bool) {
    let coords = m.coordinates();
    let n = coords.len();
    let outs = imita::core::random::output_rms(p, sol);
    if json {
        println!("{}", serde_json::to_string_pretty(&imita::json::random(m, p, sol)).unwrap());
        return;
    }
    println!(
        "stationary random response of \"{}\" by {} ({} iteration{})",
        m.name,
        sol.method,
        sol.iterations,
        if sol.iterations == 1 { "" } else { "s" }
    );
    for (i, c) in coords.iter().enumerate() {
        let vel = sol
            .velocity_dispersion
            .as_ref()
            .map(|d| format!("   rms velocity {:.6e}", d[(i, i)].max(0.0).sqrt()))
            .unwrap_or_default();
        let ci = sol
            .confidence
            .as_ref()
            .map(|h| format!("   variance {:.6e} +- {:.2e} (95%)", sol.dispersion[(i, i)], h[(i, i)]))
            .unwrap_or_default();
        let mean = sol.mean.as_ref().map_or(0.0, |m| m[i]);
        let shown = if mean != 0.0 { format!("   mean {mean:.6e}") } else { String::new() };
        let rms = (sol.dispersion[(i, i)].max(0.0) + mean * mean).sqrt();
        println!("  {c:<16} rms {rms:.6e}{shown}{vel}{ci}");
    }
    for (name, r) in outs {
        match r {
            Some(r) => println!("  output {name:<16} rms {r:.6e}"),
            None => println!("  output {name:<16} (not a linear function of coordinates or velocities: not computed)"),
        }
    }
    for (t, k) in p.tau.iter().zip(&sol.correlation) {
        let diag: Vec<String> = (0..n).map(|i| format!("{:.6e}", k[(i, i)])).collect();
        println!("  K_qq({t}) diagonal: {}", diag.join(", "));
    }
    if let Some(r) = sol.residual {
        println!("  relative residual of the Lyapunov equation (estimated): {r:.1e}");
    }
    if !p.ignored.is_empty() {
        println!("deterministic excitations left out (they add a mean response): {}", p.ignored.join(", "));
    }
}

/// The largest state order (twice the coordinates) a dense analysis (eigen, the linear random
/// methods) takes without `--large`: about 75 s and 1.5 GB on two cores. Its cost grows with
/// the cube of the order and its memory with the square, so a 5000-body chain (order 10 000)
/// would take some 20 minutes and 10 GB with no output.
pub(crate) const DENSE_ORDER_LIMIT: usize = 4000;

/// Refuse a dense analysis above [`DENSE_ORDER_LIMIT`] unless `--large`, with what it would cost.
fn dense_size_guard(what: &str, n: usize, large: bool) -> Result<()> {
    let order = 2 * n;
    if order <= DENSE_ORDER_LIMIT || large {
        return Ok(());
    }
    // measured: state order 1000 in 1.2 s (eigen, 2 cores); about 6 dense complex matrices of the order
    let secs = 1.2 * (order as f64 / 1000.0).powi(3);
    let gb = 6.0 * 16.0 * (order as f64).powi(2) / 1e9;
    Err(BadArgument(format!(
        "{what}: the model has {n} coordinates, a dense state matrix of order {order}: about {gb:.1} GB and \
         {:.0} minutes on two cores (the limit without --large is order {DENSE_ORDER_LIMIT}); give --large to run it",
        secs / 60.0
    ))
    .into())
}

fn write_csv(path: &str, m: &Model, sol: &imita::TransientSolution) -> Result<()> {
    use std::io::Write;
    let coords = m.coordinates();
    let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
    let mut head = vec!["t".to_string()];
    head.extend(coords.iter().map(|c| format!("q:{c}")));
    head.extend(coords.iter().map(|c| format!("v:{c}")));
    // the model's outputs (accelerations, link forces, deformations), so a record feeds `identify`
    head.extend(m.outputs.iter().map(|o| o.name.clone()));
    writeln!(f, "{}", head.join(","))?;
    for k in 0..sol.t.len() {
        write!(f, "{:e}", sol.t[k])?;
        for x in sol.q[k].iter().chain(sol.v[k].iter()).chain(sol.outputs.get(k).into_iter().flatten()) {
            write!(f, ",{x:e}")?;
        }
        writeln!(f)?;
    }
    f.flush()?;
    Ok(())
}

fn print_transient(
    m: &Model,
    sol: &imita::TransientSolution,
    stats: &[(String, imita::OutputStats)],
    skip: f64,
    t_end: f64,
    json: bool,
) {
    if json {
        println!("{}", serde_json::to_string(&imita::json::transient(m, sol, stats, skip, t_end)).unwrap());
        return;
    }
    let coords = m.coordinates();
    let imita::json::ImpactSummary { in_window, energy, power, period, per_period } =
        imita::json::impacts(m, sol, skip, t_end);
    println!(
        "transient of \"{}\" by {}: {} samples, {} switches, {} impacts",
        m.name,
        sol.method,
        sol.samples,
        sol.switches,
        sol.impacts.len()
    );
    if !sol.impacts.is_empty() {
        println!("impacts in [{skip}, {t_end}] s: {}, energy lost {energy:.6e} J, power lost {power:.6e} W", in_window);
        if let (Some(p), Some(k)) = (period, per_period) {
            println!("excitation period {p:.6e} s: {k:.3} impacts per period");
        }
    }
    println!("{:<24} {:>14} {:>14} {:>14} {:>14}", "output", "min", "max", "swing", "rms");
    for (name, s) in stats {
        println!("{name:<24} {:>14.6e} {:>14.6e} {:>14.6e} {:>14.6e}", s.min, s.max, s.swing, s.rms);
    }
    if let Some((t, q, _)) = &sol.last {
        let parts: Vec<String> = coords.iter().zip(q.iter()).map(|(c, x)| format!("{c} = {x:.6e}")).collect();
        println!("at t = {t}: {}", parts.join(", "));
    }
}

pub fn methods(r: &imita::Registry, json: bool) {
    if json {
        println!("{}", serde_json::to_string_pretty(&imita::json::methods(r)).unwrap());
        return;
    }
    for kind in MethodKind::ALL {
        let of: Vec<_> = r.of_kind(kind).collect();
        if of.is_empty() {
            continue;
        }
        println!("{kind}:");
        for m in of {
            println!("  {:<14} {} [{}; {}]", m.name, m.description, m.handles, m.origin);
        }
    }
}

/// `imita eigen`.
#[allow(clippy::too_many_arguments)]
pub fn eigen(
    engine: &Engine,
    model: &str,
    json: bool,
    omega: Option<f64>,
    shapes: bool,
    method: &str,
    linalg: &str,
    large: bool,
) -> Result<()> {
    if let Some(w) = omega {
        if !(w.is_finite() && w > 0.0) {
            return Err(
                BadArgument(format!("--omega: expected a positive angular frequency (rad/s), found {w}")).into()
            );
        }
    }
    let m = engine.load_model(model)?;
    dense_size_guard("eigen", m.n(), large)?;
    let opts = EigenOptions { method: auto(method), linalg: auto(linalg), shapes };
    let sol = engine.eigen(&m, &opts).with_context(|| format!("eigen analysis of {model}"))?;
    print_eigen(&m, &sol, omega, json)?;
    Ok(())
}

/// `imita plot-link`.
pub fn plot_link(engine: &Engine, model: &str, link: &str, file: &str) -> Result<()> {
    let m = engine.load_model(model)?;
    let l = m.links.iter().find(|l| l.name == link).ok_or_else(|| {
        BadArgument(format!(
            "no link \"{link}\" in {model}; links: {}",
            m.links.iter().map(|l| l.name.as_str()).collect::<Vec<_>>().join(", ")
        ))
    })?;
    plot::link(file, l).with_context(|| format!("writing {file}"))?;
    println!("wrote {file}");
    Ok(())
}

/// `imita simulate`.
pub fn simulate(engine: &Engine, a: SimulateArgs) -> Result<()> {
    let SimulateArgs {
        model,
        method,
        t_end,
        dt,
        tolerance,
        seed,
        skip,
        terms,
        max_events,
        json,
        out,
        plot,
        every,
        max_memory,
        push_out,
        fine_dt,
    } = a;
    if every == 0 {
        return Err(BadArgument("--every: expected a whole number >= 1".into()).into());
    }
    // samples are kept only for what prints or writes them
    let keep = if json || out.is_some() || plot.is_some() { every } else { 0 };
    let settings = imita::TransientSettings {
        t_end,
        dt,
        tolerance,
        seed,
        skip,
        terms,
        max_events,
        every: keep,
        max_memory,
        push_out,
        fine_dt,
    };
    settings.validate().map_err(|e| {
        let msg = e.to_string();
        let msg = msg.strip_prefix("numerical failure: ").unwrap_or(&msg).to_string();
        BadArgument(format!("--{}", msg.replacen('_', "-", 1).replacen("fine-dt option", "--fine-dt", 1)))
    })?;
    let m = engine.load_model(&model)?;
    let opts = imita::TransientOptions {
        method: auto(&method),
        settings,
        progress: Some(progress_reporter("simulate", Some(t_end))),
    };
    let (sol, stats) = engine.simulate(&m, &opts).with_context(|| format!("transient analysis of {model}"))?;
    if let Some(path) = &out {
        write_csv(path, &m, &sol).with_context(|| format!("writing {path}"))?;
    }
    if let Some(path) = &plot {
        plot::history(path, &m, &sol, skip).with_context(|| format!("writing {path}"))?;
    }
    print_transient(&m, &sol, &stats, skip, t_end, json);
    // (on standard error with --json, whose standard output is one JSON document)
    for path in out.iter().chain(plot.iter()) {
        if json {
            eprintln!("wrote {path}");
        } else {
            println!("wrote {path}");
        }
    }
    Ok(())
}

/// `imita random`.
pub fn random(engine: &Engine, a: RandomArgs) -> Result<()> {
    let RandomArgs {
        model,
        large,
        method,
        tolerance,
        tolerance_percent,
        samples,
        confidence_percent,
        terms,
        seed,
        tau,
        plot,
        json,
    } = a;
    if !(confidence_percent.is_finite() && confidence_percent >= 0.0) {
        return Err(BadArgument(format!(
            "--confidence-percent: expected a number >= 0 (0: exactly --samples realizations), found {confidence_percent}"
        ))
        .into());
    }
    let confidence_percent = (confidence_percent > 0.0).then_some(confidence_percent);
    let opts = imita::RandomOptions {
        method: auto(&method),
        tolerance,
        tolerance_percent,
        samples,
        confidence_percent,
        terms,
        seed,
        tau: tau.clone(),
        progress: Some(progress_reporter("random", None)),
    };
    opts.validate().map_err(|e| BadArgument(format!("--{e}")))?;
    let m = engine.load_model(&model)?;
    dense_size_guard("random", m.n(), large)?;
    let (problem, sol) = engine.random_opts(&m, &opts).with_context(|| format!("random analysis of {model}"))?;
    print_random(&m, &problem, &sol, json);
    if let Some(path) = &plot {
        let modes = engine.eigen(&m, &imita::EigenOptions::default())?;
        let top = match tau.iter().copied().fold(0.0, f64::max) {
            t if t > 0.0 => t,
            _ => 8.0 / modes.modes.iter().map(|md| md.mu).fold(f64::INFINITY, f64::min),
        };
        // 20 points per period of the fastest mode, 200 to 2000 in all
        let nu = modes.modes.iter().map(|md| md.nu).fold(0.0, f64::max);
        let points = ((20.0 * nu * top / (2.0 * std::f64::consts::PI)).ceil() as usize).clamp(200, 2000);
        let grid: Vec<f64> = (0..=points).map(|i| top * i as f64 / points as f64).collect();
        let opts = imita::RandomOptions { method: Some(sol.method.clone()), tau: grid.clone(), ..opts };
        let (_, curves) = engine.random_opts(&m, &opts).with_context(|| format!("correlation functions of {model}"))?;
        plot::correlations(path, &m, &grid, &curves.correlation).with_context(|| format!("writing {path}"))?;
    }
    Ok(())
}
