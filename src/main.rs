//! The `imita` command line: a thin layer over the `imita` library.
//! Exit status: 0 success, 1 failed analysis, 2 bad input.

mod identify_cli;
#[cfg(feature = "mpi")]
mod mpi_cli;
mod plot;
mod search_cli;
mod selector_cli;
mod task_cli;

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context as _, Result};
use clap::{Parser, Subcommand};
use imita::core::model::{End, Model, OutputOf, Target};
use imita::core::MethodKind;
use imita::{EigenOptions, Engine, ModelError};
use serde_json::json;

#[derive(Parser)]
#[command(name = "imita", version, about = "Dynamics of rigid bodies joined by nonlinear massless links")]
pub(crate) struct Cli {
    /// Load a shared-library plugin (repeatable); the directories in IMITA_PLUGIN_PATH are searched too.
    #[arg(long = "plugin", global = true, value_name = "PATH")]
    plugins: Vec<PathBuf>,
    /// The timing database (default: $IMITA_HOME, else $XDG_DATA_HOME/imita, else ~/.local/share/imita).
    #[arg(long, global = true, value_name = "PATH")]
    db: Option<PathBuf>,
    /// Use no timing database: choose methods by the built-in priors and record nothing.
    #[arg(long, global = true)]
    no_db: bool,
    /// Evaluate trial points on the ranks of an MPI job (`mpirun -n N imita optimize TASK --mpi`;
    /// optimize, resume and search; needs a build with `--features mpi`).
    #[arg(long, global = true)]
    mpi: bool,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
pub(crate) enum Command {
    /// Validate a model and print a summary.
    Check {
        /// The model file (TOML).
        model: String,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Eigenvalues lambda = -mu +- i nu of the linear part.
    #[command(allow_negative_numbers = true)]
    Eigen {
        /// The model file (TOML).
        model: String,
        /// Print JSON.
        #[arg(long)]
        json: bool,
        /// An excitation frequency (rad/s): also print nu / omega.
        #[arg(long)]
        omega: Option<f64>,
        /// Print mode shapes.
        #[arg(long)]
        shapes: bool,
        /// Eigen solver: auto, or a registered name (see `imita methods`).
        #[arg(long, default_value = "auto")]
        method: String,
        /// Linear algebra backend: auto, nalgebra or faer.
        #[arg(long, default_value = "auto")]
        linalg: String,
        /// Run a dense analysis above state order 4000 (see `dense_size_guard`).
        #[arg(long)]
        large: bool,
    },
    /// Time history from rest (or the model's [initial] values) to --t-end.
    #[command(allow_negative_numbers = true)]
    Simulate {
        /// The model file (TOML).
        model: String,
        /// Transient method: auto, stitching, rk45, newmark (see `imita methods`).
        #[arg(long, default_value = "auto")]
        method: String,
        /// End time (s).
        #[arg(long)]
        t_end: f64,
        /// Output interval (s); also newmark's step.
        #[arg(long)]
        dt: f64,
        /// Relative tolerance of adaptive methods.
        #[arg(long, default_value_t = 1e-8)]
        tolerance: f64,
        /// Seed of every random choice.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Statistics over [skip, t_end] (skip the start-up).
        #[arg(long, default_value_t = 0.0)]
        skip: f64,
        /// Harmonics of each random excitation's realization.
        #[arg(value_parser = count, long, default_value_t = 16)]
        terms: usize,
        /// Limit on switches and impacts (more is an error).
        #[arg(value_parser = count, long, default_value_t = 1_000_000)]
        max_events: usize,
        /// Print JSON.
        #[arg(long)]
        json: bool,
        /// Write the history as CSV (t, q:<coord>, v:<coord>).
        #[arg(long)]
        out: Option<String>,
        /// Draw the displacements against time (SVG).
        #[arg(long)]
        plot: Option<String>,
        /// Keep every K-th sample for --out, --plot and --json (statistics see every sample).
        #[arg(value_parser = count, long, default_value_t = 1, value_name = "K")]
        every: usize,
        /// Memory the kept samples may take (bytes); a run that would need more is refused up front.
        #[arg(long, default_value_t = 1e9, value_name = "BYTES")]
        max_memory: f64,
        /// A body that starts inside a stop is moved onto it (default: an error naming the link).
        #[arg(long)]
        push_out: bool,
        /// Allow --dt below 1e-12 of --t-end.
        #[arg(long)]
        fine_dt: bool,
    },
    /// Draw a link's characteristic (elastic and dissipative force) as SVG.
    PlotLink {
        /// The model file (TOML).
        model: String,
        /// The link's name.
        link: String,
        /// The SVG file to write.
        file: String,
    },
    /// Side by side: stitching against rk45 at equal accuracy on one model (timings in-process).
    #[command(allow_negative_numbers = true)]
    CompareTransient {
        /// The model file (TOML); its laws must be piecewise linear.
        model: String,
        /// End time (s).
        #[arg(long)]
        t_end: f64,
        /// Output interval (s).
        #[arg(long)]
        dt: f64,
        /// Accuracy both must reach: max |q - q_ref| / max |q_ref|.
        #[arg(long, default_value_t = 1e-8)]
        accuracy: f64,
        /// Timing repeats (the median is reported).
        #[arg(value_parser = count, long, default_value_t = 5)]
        repeats: usize,
    },
    /// Stationary random response: dispersion of the coordinates, rms of outputs.
    #[command(allow_negative_numbers = true)]
    Random {
        /// The model file (TOML).
        model: String,
        /// Run a dense analysis above state order 4000.
        #[arg(long)]
        large: bool,
        /// Random-response method: auto, lyapunov, spectral (see `imita methods`).
        #[arg(long, default_value = "auto")]
        method: String,
        /// Relative tolerance of the method's quadrature.
        #[arg(long, default_value_t = 1e-10)]
        tolerance: f64,
        /// statlin stops when no dispersion changes by more than this (percent).
        #[arg(long, default_value_t = 0.1)]
        tolerance_percent: f64,
        /// monte-carlo: realizations.
        #[arg(value_parser = count, long, default_value_t = 16)]
        samples: usize,
        /// monte-carlo: harmonics per random source and realization.
        #[arg(value_parser = count, long, default_value_t = 128)]
        terms: usize,
        /// Seed of every random choice.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Lags (s) of the correlation functions K_qq(tau), comma-separated.
        #[arg(long, value_delimiter = ',')]
        tau: Vec<f64>,
        /// Draw the correlation functions of the coordinates (SVG), up to the largest --tau
        /// (default: 8 decay times of the slowest mode).
        #[arg(long)]
        plot: Option<String>,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// List every registered method.
    Methods {
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Time every applicable method on a planned experiment (Sobol points over the features)
    /// and store the records, which teach the method selector.
    #[command(allow_negative_numbers = true)]
    Train {
        /// Kinds to train, comma-separated: linalg, eigen, random, transient (default all).
        #[arg(long, value_delimiter = ',')]
        kinds: Vec<String>,
        /// Wall-clock budget (s).
        #[arg(long, default_value_t = 120.0)]
        budget: f64,
        /// Seed of the synthetic problems.
        #[arg(long, default_value_t = 1)]
        seed: u64,
    },
    /// Global or local search for the extremes of an expression or a test function.
    #[command(allow_negative_numbers = true)]
    Search {
        /// The objective in x1..xm (exmex syntax: ^ for powers, sin, cos, exp, ln, sqrt, abs, PI, E).
        #[arg(long, allow_hyphen_values = true)]
        expr: Option<String>,
        /// The box: LO:HI per variable, comma-separated.
        #[arg(long, allow_hyphen_values = true)]
        bounds: Option<String>,
        /// A test function of the catalogue (paper, shekel5, hartmann6, rastrigin, branin, ...).
        #[arg(long)]
        function: Option<String>,
        /// Its dimension (functions of any dimension).
        #[arg(value_parser = count, long)]
        dim: Option<usize>,
        /// The searcher: globex, supex, random, lptau.
        #[arg(long, default_value = "globex")]
        searcher: String,
        /// Evaluation budget.
        #[arg(value_parser = count, long, default_value_t = 5000)]
        max_evals: usize,
        /// Distinct extremes wanted.
        #[arg(value_parser = count, long, default_value_t = 1)]
        extremes: usize,
        /// Seed of every random choice.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Worker threads for trial points (default: all cores); results do not depend on it.
        #[arg(value_parser = count, long)]
        threads: Option<usize>,
        /// Print JSON.
        #[arg(long)]
        json: bool,
        /// Draw trial points, subregions and penalty boxes by series (2-D only; SVG).
        #[arg(long)]
        plot: Option<String>,
        /// A searcher setting KEY=VALUE (repeatable); globex: subregions, points, a, b, side,
        /// precision, penalty, initial_per_dim, restart_per_dim, max_series, polish_per_dim, ...
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// CPU work added to every evaluation (ms): a stand-in for a costly simulation in benchmarks.
        #[arg(long, default_value_t = 0.0)]
        busy_ms: f64,
    },
    /// Success rate and evaluations of searchers on the catalogue of test functions over many seeds.
    #[command(allow_negative_numbers = true)]
    BenchSearch {
        /// Searchers, comma-separated.
        #[arg(long, value_delimiter = ',', default_value = "globex,lptau,random,supex")]
        searchers: Vec<String>,
        /// Functions, comma-separated (default: the whole catalogue).
        #[arg(long, value_delimiter = ',')]
        functions: Vec<String>,
        /// Dimension of the functions defined for any (default: each function's own; the
        /// catalogue's functions of another fixed dimension are left out).
        #[arg(value_parser = count, long)]
        dim: Option<usize>,
        /// Seeds 0..N per searcher and function.
        #[arg(long, default_value_t = 50)]
        seeds: u64,
        /// Evaluation budget per run.
        #[arg(value_parser = count, long, default_value_t = 5000)]
        max_evals: usize,
        /// A searcher setting KEY=VALUE (repeatable), applied to every searcher of the bench.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Run an optimization task: search for the best compromise designs (stored in the database).
    #[command(allow_negative_numbers = true)]
    Optimize {
        /// The task file (TOML).
        task: String,
        /// The run's name (default: the task's directory and a number).
        #[arg(long)]
        run: Option<String>,
        /// Evaluation budget (default: the task's max_evals).
        #[arg(value_parser = count, long)]
        max_evals: Option<usize>,
        /// Seed (default: the task's).
        #[arg(long)]
        seed: Option<u64>,
        /// Worker threads for trial points (default: all cores); results do not depend on it.
        #[arg(value_parser = count, long)]
        threads: Option<usize>,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Continue a stored run, optionally with new binding intervals (re-scored without simulating).
    #[command(allow_negative_numbers = true)]
    Resume {
        /// The run's name.
        run: String,
        /// A new binding interval NAME=LO:HI of a minimized quantity (repeatable).
        #[arg(long = "binding", value_name = "NAME=LO:HI", allow_hyphen_values = true)]
        binding: Vec<String>,
        /// More evaluations (default: up to the task's budget).
        #[arg(value_parser = count, long)]
        max_evals: Option<usize>,
        /// Worker threads.
        #[arg(value_parser = count, long)]
        threads: Option<usize>,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// The stored optimization runs.
    Runs {
        /// Print JSON.
        #[arg(long)]
        json: bool,
        /// Delete this run (its points, checkpoint and extremes); other runs are untouched.
        #[arg(long, value_name = "RUN")]
        delete: Option<String>,
    },
    /// The results database: `check` (SQLite's integrity check), `vacuum` (reclaim space), `info` (sizes).
    Db {
        #[command(subcommand)]
        what: DbCommand,
    },
    /// A stored run's best designs.
    Show {
        /// The run's name.
        run: String,
        /// Print JSON.
        #[arg(long)]
        json: bool,
        /// Draw objective.svg, compromise.svg and projections.svg into this directory.
        #[arg(long)]
        plot: Option<String>,
    },
    /// Write every trial point of a run to CSV.
    Export {
        /// The run's name.
        run: String,
        /// The CSV file (`-`: standard output).
        #[arg(long)]
        csv: String,
    },
    /// Identify a link characteristic from measured realizations (Disint).
    #[command(allow_negative_numbers = true)]
    Identify {
        /// Realizations (CSV with a header row).
        files: Vec<String>,
        /// Columns: z=COL,v=COL,force=COL (names or 1-based indices); or a=COL[,external=COL] with --mass.
        #[arg(long)]
        signals: String,
        /// The body's mass when the force follows from its acceleration: F = external - mass a.
        #[arg(long)]
        mass: Option<f64>,
        /// Basis families, comma-separated (default: every registered one: powers, abs, sign, deadzone, saturation, pwl, products).
        #[arg(long, value_delimiter = ',')]
        bank: Vec<String>,
        /// A realization held out of the identification, to report the fit on.
        #[arg(long)]
        validate: Option<String>,
        /// Savitzky-Golay half-width (samples) for smoothing z and z' (0: none).
        #[arg(value_parser = count, long, default_value_t = 0)]
        smooth: usize,
        /// Drop samples whose rate is within this many noise levels of zero (0: keep all).
        #[arg(long, default_value_t = 3.0)]
        slow_band: f64,
        /// A term is kept if it lowers the external criterion by more than this fraction.
        #[arg(long, default_value_t = 0.05)]
        min_gain: f64,
        /// Print JSON.
        #[arg(long)]
        json: bool,
        /// Draw measured against modelled force (SVG).
        #[arg(long)]
        plot: Option<String>,
    },
    /// Identification of known characteristics from seeded noisy simulations: Disint against plain least squares.
    #[command(allow_negative_numbers = true)]
    BenchIdentify {
        /// Seeded trials per case.
        #[arg(long, default_value_t = 40)]
        trials: u64,
        /// Measurement noise, a fraction of each signal's rms.
        #[arg(long, default_value_t = 0.02)]
        noise: f64,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// What the learned method selector predicts, knows and achieves.
    Selector {
        #[command(subcommand)]
        command: SelectorCommand,
    },
}

#[derive(Subcommand)]
enum SelectorCommand {
    /// Each candidate method's predicted time on a model, and the choice.
    Explain {
        /// The model file (TOML).
        model: String,
        /// End time of the transient run considered (s).
        #[arg(long, default_value_t = 1.0)]
        t_end: f64,
        /// Output interval of the transient run considered (s).
        #[arg(long, default_value_t = 1e-3)]
        dt: f64,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Summarise the timing records.
    Stats {
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// On held-out problems (sizes not in the training design), measure every method and
    /// report how often the selector picked one within 1.25x of the fastest.
    Evaluate {
        /// Held-out problems per kind.
        #[arg(value_parser = count, long, default_value_t = 12)]
        cases: usize,
        /// Kinds, comma-separated (default all).
        #[arg(long, value_delimiter = ',')]
        kinds: Vec<String>,
        /// Wall-clock budget (s).
        #[arg(long, default_value_t = 600.0)]
        budget: f64,
        /// Seed of the held-out problems.
        #[arg(long, default_value_t = 2)]
        seed: u64,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Remove every timing record.
    Reset,
}

/// A method or searcher name that is not registered: bad input (exit status 2).
fn unknown_name(e: &imita::AnalysisError) -> bool {
    matches!(e, imita::AnalysisError::UnknownMethod { .. })
}

fn main() -> ExitCode {
    // output into a closed pipe (`imita methods | head -1`) ends the process quietly, as for
    // any command-line tool, instead of a panic in println!
    #[cfg(unix)]
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = Cli::parse();
    let result = run(cli);
    // each plugin method that panicked, once, with its count (every call was an error)
    for p in imita::registry::dynamic::panics() {
        eprintln!(
            "warning: plugin `{}`: method `{}` panicked {} time{} (each a failed analysis): {}",
            p.plugin,
            p.method,
            p.count,
            if p.count == 1 { "" } else { "s" },
            p.first
        );
    }
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            if e.chain().any(|c| {
                c.downcast_ref::<ModelError>().is_some()
                    || c.downcast_ref::<BadArgument>().is_some()
                    || c.downcast_ref::<imita::EngineError>().is_some()
                    || c.downcast_ref::<imita::AnalysisError>().is_some_and(unknown_name)
                    || c.downcast_ref::<imita::task::TaskError>().is_some_and(|t| match t {
                        imita::task::TaskError::Analysis(a) => unknown_name(a),
                        imita::task::TaskError::Store(_) | imita::task::TaskError::Results(_) => false,
                        _ => true,
                    })
            }) {
                ExitCode::from(2)
            } else {
                ExitCode::from(1)
            }
        }
    }
}

/// A flag set by the first SIGINT or SIGTERM (the run in progress commits its series and
/// stops, `interrupted`); the second exits at once (status 130).
pub(crate) fn stop_on_signals() -> std::sync::Arc<std::sync::atomic::AtomicBool> {
    use std::sync::atomic::{AtomicBool, Ordering};
    use std::sync::{Arc, OnceLock};
    static FLAG: OnceLock<Arc<AtomicBool>> = OnceLock::new();
    FLAG.get_or_init(|| {
        let flag = Arc::new(AtomicBool::new(false));
        let f = flag.clone();
        let installed = ctrlc::set_handler(move || {
            if f.swap(true, Ordering::SeqCst) {
                eprintln!("\nstopped at once: the series in progress is lost, every committed one is kept");
                std::process::exit(130);
            }
            eprintln!("\nstopping after the series in progress (again to stop at once)");
        });
        if let Err(e) = installed {
            eprintln!("warning: no signal handler ({e}): an interrupted run keeps its committed series only");
        }
        flag
    })
    .clone()
}

/// What `imita db` does.
#[derive(Subcommand)]
pub(crate) enum DbCommand {
    /// SQLite's integrity check of the results database.
    Check,
    /// Reclaim the space of deleted runs.
    Vacuum,
    /// The file's size, and each run's points and bytes.
    Info {
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
}

/// A whole number of things (evaluations, samples, harmonics...), also written as `1e6`.
fn count(s: &str) -> std::result::Result<usize, String> {
    if let Ok(n) = s.trim().parse::<usize>() {
        return Ok(n);
    }
    match s.trim().parse::<f64>() {
        Ok(x) if x.is_finite() && x >= 0.0 && x.fract() == 0.0 && x <= 9.007_199_254_740_992e15 => Ok(x as usize),
        Ok(x) => Err(format!("expected a whole number >= 0, found {x}")),
        Err(_) => Err(format!("expected a whole number >= 0 (such as 5000 or 1e6), found `{s}`")),
    }
}

/// A command-line argument with a bad value (exit status 2).
#[derive(Debug)]
pub(crate) struct BadArgument(pub(crate) String);

impl std::fmt::Display for BadArgument {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for BadArgument {}

fn auto(s: &str) -> Option<String> {
    (s != "auto").then(|| s.to_string())
}

fn run(cli: Cli) -> Result<()> {
    if cli.mpi {
        #[cfg(feature = "mpi")]
        return mpi_cli::run(cli);
        #[cfg(not(feature = "mpi"))]
        return Err(BadArgument(
            "--mpi: this imita was built without MPI; build it with `cargo build --release --features mpi` \
             (needs OpenMPI and libclang: Debian libopenmpi-dev openmpi-bin libclang-dev)"
                .into(),
        )
        .into());
    }
    // only the commands that choose methods use the timing database
    // (a named method and backend choose nothing and record nothing: no database for them)
    let chooses = match &cli.command {
        Command::Eigen { method, linalg, .. } => method == "auto" || linalg == "auto",
        Command::Simulate { method, .. } => method == "auto",
        // a random analysis checks stability with an automatic eigen analysis, whatever its method
        Command::Random { .. }
        | Command::Train { .. }
        | Command::Selector { .. }
        | Command::Optimize { .. }
        | Command::Resume { .. } => true,
        _ => false,
    };
    // the commands that keep or read optimization runs use the results database (SQLite)
    let keeps_runs = matches!(
        cli.command,
        Command::Optimize { .. }
            | Command::Resume { .. }
            | Command::Runs { .. }
            | Command::Show { .. }
            | Command::Export { .. }
            | Command::Db { .. }
    );
    let opts = imita::EngineOptions {
        plugins: cli.plugins.clone(),
        plugin_path_env: true,
        use_db: chooses && !cli.no_db,
        db: cli.db.clone(),
        use_results: keeps_runs && !cli.no_db,
    };
    let engine = Engine::with_options(&opts).context("setting up the engine")?;
    for w in engine.take_warnings() {
        eprintln!("{w}");
    }
    let result = command(&engine, cli.command);
    for w in engine.take_warnings() {
        eprintln!("{w}");
    }
    result
}

/// The arguments of `imita search` (an error for any other command).
pub(crate) fn search_args(command: Command) -> Result<search_cli::SearchArgs> {
    let Command::Search {
        expr,
        bounds,
        function,
        dim,
        searcher,
        max_evals,
        extremes,
        seed,
        threads,
        json,
        plot,
        set,
        busy_ms,
    } = command
    else {
        return Err(BadArgument("not a search command".into()).into());
    };
    Ok(search_cli::SearchArgs {
        expr,
        bounds,
        function,
        dim,
        searcher,
        max_evals,
        extremes,
        seed,
        threads,
        json,
        plot,
        settings: search_cli::settings(&set)?,
        busy_ms,
    })
}

fn command(engine: &Engine, command: Command) -> Result<()> {
    match command {
        Command::Optimize { task, run, max_evals, seed, threads, json } => {
            let o = imita::task::RunOptions {
                run,
                max_evals,
                seed,
                threads,
                progress: None,
                stop: Some(crate::stop_on_signals()),
            };
            task_cli::optimize(engine, &task, &o, json, None)
        }
        Command::Resume { run, binding, max_evals, threads, json } => {
            let o = imita::task::RunOptions {
                run: None,
                max_evals,
                seed: None,
                threads,
                progress: None,
                stop: Some(crate::stop_on_signals()),
            };
            task_cli::resume(engine, &run, &binding, &o, json, None)
        }
        Command::Runs { json, delete: None } => task_cli::runs(engine, json),
        Command::Runs { delete: Some(run), .. } => task_cli::delete(engine, &run),
        Command::Db { what } => task_cli::db(engine, what),
        Command::Identify { files, signals, mass, bank, validate, smooth, slow_band, min_gain, json, plot } => {
            let a = identify_cli::IdentifyArgs {
                files,
                signals,
                mass,
                bank,
                validate,
                smooth,
                slow_band,
                min_gain,
                json,
                plot,
            };
            identify_cli::run(engine, a)
        }
        Command::BenchIdentify { trials, noise, json } => identify_cli::bench(engine, trials, noise, json),
        Command::Show { run, json, plot } => task_cli::show(engine, &run, json, plot.as_deref()),
        Command::Export { run, csv } => task_cli::export(engine, &run, &csv),
        Command::Check { model, json } => {
            let m = engine.load_model(&model)?;
            check(&m, json)
        }
        Command::Eigen { model, json, omega, shapes, method, linalg, large } => {
            if let Some(w) = omega {
                if !(w.is_finite() && w > 0.0) {
                    return Err(BadArgument(format!(
                        "--omega: expected a positive angular frequency (rad/s), found {w}"
                    ))
                    .into());
                }
            }
            let m = engine.load_model(&model)?;
            dense_size_guard("eigen", m.n(), large)?;
            let opts = EigenOptions { method: auto(&method), linalg: auto(&linalg), shapes };
            let sol = engine.eigen(&m, &opts).with_context(|| format!("eigen analysis of {model}"))?;
            print_eigen(&m, &sol, omega, json);
            Ok(())
        }
        Command::PlotLink { model, link, file } => {
            let m = engine.load_model(&model)?;
            let l = m.links.iter().find(|l| l.name == link).ok_or_else(|| {
                BadArgument(format!(
                    "no link \"{link}\" in {model}; links: {}",
                    m.links.iter().map(|l| l.name.as_str()).collect::<Vec<_>>().join(", ")
                ))
            })?;
            plot::link(&file, l).with_context(|| format!("writing {file}"))?;
            println!("wrote {file}");
            Ok(())
        }
        Command::Simulate {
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
        } => {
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
        Command::CompareTransient { model, t_end, dt, accuracy, repeats } => {
            let m = engine.load_model(&model)?;
            compare_transient(&engine, &m, t_end, dt, accuracy, repeats.max(1))
        }
        Command::Random {
            model,
            large,
            method,
            tolerance,
            tolerance_percent,
            samples,
            terms,
            seed,
            tau,
            plot,
            json,
        } => {
            if let Some(t) = tau.iter().find(|t| !(t.is_finite() && **t >= 0.0)) {
                return Err(BadArgument(format!("--tau: expected lags >= 0, found {t}")).into());
            }
            if samples < 2 || terms == 0 || terms > imita::core::transient::MAX_TERMS {
                return Err(BadArgument(format!(
                    "--samples must be at least 2 and --terms between 1 and {}",
                    imita::core::transient::MAX_TERMS
                ))
                .into());
            }
            if !(tolerance_percent.is_finite() && tolerance_percent > 0.0) {
                return Err(BadArgument(format!(
                    "--tolerance-percent: expected a positive number, found {tolerance_percent}"
                ))
                .into());
            }
            if !(tolerance.is_finite() && tolerance > 0.0 && tolerance < 1.0) {
                return Err(BadArgument(format!("--tolerance: expected a number in (0, 1), found {tolerance}")).into());
            }
            let m = engine.load_model(&model)?;
            dense_size_guard("random", m.n(), large)?;
            let (problem, sol) = engine
                .random_opts(
                    &m,
                    &imita::RandomOptions {
                        method: auto(&method),
                        tolerance,
                        tolerance_percent,
                        samples,
                        terms,
                        seed,
                        tau: tau.clone(),
                        progress: Some(progress_reporter("random", None)),
                    },
                )
                .with_context(|| format!("random analysis of {model}"))?;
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
                let opts = imita::RandomOptions {
                    method: Some(sol.method.clone()),
                    tolerance,
                    tolerance_percent,
                    samples,
                    terms,
                    seed,
                    tau: grid.clone(),
                    progress: Some(progress_reporter("random", None)),
                };
                let (_, curves) =
                    engine.random_opts(&m, &opts).with_context(|| format!("correlation functions of {model}"))?;
                plot::correlations(path, &m, &grid, &curves.correlation).with_context(|| format!("writing {path}"))?;
            }
            Ok(())
        }
        Command::Methods { json } => {
            methods(engine.registry(), json);
            Ok(())
        }
        Command::Train { kinds, budget, seed } => {
            selector_cli::train(engine, &selector_cli::options(&kinds, budget, seed)?)
        }
        cmd @ Command::Search { .. } => search_cli::run(engine, search_args(cmd)?, None),
        Command::BenchSearch { searchers, functions, dim, seeds, max_evals, set, json } => {
            if seeds == 0 || max_evals == 0 || dim == Some(0) {
                return Err(BadArgument("--seeds, --max-evals and --dim must be at least 1".into()).into());
            }
            let settings = search_cli::settings(&set)?;
            search_cli::bench(engine, &searchers, &functions, dim, seeds, max_evals, &settings, json)
        }
        Command::Selector { command } => match command {
            SelectorCommand::Explain { model, t_end, dt, json } => {
                let m = engine.load_model(&model)?;
                let settings = imita::TransientSettings { t_end, dt, ..Default::default() };
                selector_cli::explain(engine, &m, settings, json)
            }
            SelectorCommand::Stats { json } => selector_cli::stats(engine, json),
            SelectorCommand::Evaluate { cases, kinds, budget, seed, json } => {
                selector_cli::evaluate(engine, &selector_cli::options(&kinds, budget, seed)?, cases, json)
            }
            SelectorCommand::Reset => match engine.store() {
                Some(s) => {
                    s.clear()?;
                    println!("removed every timing record from {}", s.path().display());
                    Ok(())
                }
                None => Err(BadArgument("no timing database is open".into()).into()),
            },
        },
    }
}

fn end_name(m: &Model, e: End) -> String {
    match e {
        End::Body(b) => m.bodies[b].name.clone(),
        End::Ground => "ground".into(),
    }
}

fn check(m: &Model, json: bool) -> Result<()> {
    let f = m.features();
    let coords = m.coordinates();
    let free = m.unattached_bodies();
    if json {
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
        let v = json!({"model": m.name, "structure": m.structure.as_str(), "coordinates": coords,
            "links": links, "excitations": exc, "outputs": outs,
            "features": {"n": f.n, "n_h": f.n_h, "n_p": f.n_p, "n_nonlinear": f.n_nonlinear},
            "unattached_bodies": free});
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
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

fn print_eigen(m: &Model, sol: &imita::EigenSolution, omega: Option<f64>, json: bool) {
    let coords = m.coordinates();
    if json {
        let modes: Vec<_> = sol
            .modes
            .iter()
            .map(|md| {
                let mut v = json!({"mu": md.mu, "nu": md.nu, "frequency_hz": md.frequency_hz,
                    "natural_frequency_hz": md.natural_frequency_hz, "damping_ratio": md.damping_ratio});
                if let Some(w) = omega {
                    v["nu_over_omega"] = json!(md.nu / w);
                }
                if let Some(s) = &md.shape {
                    let shape: serde_json::Map<String, serde_json::Value> =
                        coords.iter().zip(s).map(|(c, z)| (c.clone(), json!([z.re, z.im]))).collect();
                    v["shape"] = serde_json::Value::Object(shape);
                }
                v
            })
            .collect();
        println!("{}", serde_json::to_string_pretty(&json!({"method": sol.method, "modes": modes})).unwrap());
        return;
    }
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

fn compare_transient(engine: &Engine, m: &Model, t_end: f64, dt: f64, accuracy: f64, repeats: usize) -> Result<()> {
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
        let mut rms = serde_json::Map::new();
        for (i, c) in coords.iter().enumerate() {
            rms.insert(c.clone(), json!(sol.dispersion[(i, i)].max(0.0).sqrt()));
        }
        for (name, r) in &outs {
            if let Some(r) = r {
                rms.insert(name.clone(), json!(r));
            }
        }
        let disp: Vec<Vec<f64>> = (0..n).map(|i| (0..n).map(|j| sol.dispersion[(i, j)]).collect()).collect();
        let mut v = json!({"method": sol.method, "coordinates": coords, "dispersion": disp, "rms": rms,
            "iterations": sol.iterations, "ignored": p.ignored});
        if !p.tau.is_empty() {
            let k: Vec<Vec<Vec<f64>>> =
                sol.correlation.iter().map(|m| (0..n).map(|i| (0..n).map(|j| m[(i, j)]).collect()).collect()).collect();
            v["correlation"] = json!({"tau": p.tau, "kqq": k});
        }
        if let Some(c) = &sol.confidence {
            let half: Vec<Vec<f64>> = (0..n).map(|i| (0..n).map(|j| c[(i, j)]).collect()).collect();
            v["confidence_95"] = json!(half);
        }
        println!("{}", serde_json::to_string_pretty(&v).unwrap());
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
        println!("  {c:<16} rms {:.6e}{vel}{ci}", sol.dispersion[(i, i)].max(0.0).sqrt());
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

/// How often progress lines are written when standard error is not a terminal:
/// `IMITA_PROGRESS_EVERY` seconds (a log's taste), 10 by default.
pub(crate) fn progress_every() -> std::time::Duration {
    const DEFAULT: f64 = 10.0;
    let secs = match std::env::var("IMITA_PROGRESS_EVERY") {
        Err(_) => DEFAULT,
        Ok(v) => match v.trim().parse::<f64>() {
            Ok(s) if s > 0.0 && s <= 1e6 => s,
            _ => {
                eprintln!("warning: IMITA_PROGRESS_EVERY={v}: expected seconds in (0, 1e6]; using {DEFAULT}");
                DEFAULT
            }
        },
    };
    std::time::Duration::from_secs_f64(secs)
}

/// Progress of a long analysis on standard error: a bar on a terminal, else a line every
/// [`progress_every`]. Nothing shows for runs shorter than a second (or that interval).
fn progress_reporter(what: &'static str, t_end: Option<f64>) -> imita::core::transient::Progress {
    use std::io::IsTerminal;
    use std::time::{Duration, Instant};
    let terminal = std::io::stderr().is_terminal();
    let every = progress_every();
    let start = Instant::now();
    let state = std::sync::Mutex::new((None::<indicatif::ProgressBar>, start));
    imita::core::transient::Progress(std::sync::Arc::new(move |fraction: f64| {
        let Ok(mut st) = state.lock() else { return };
        let elapsed = start.elapsed();
        if elapsed < Duration::from_secs(1).min(every) {
            return;
        }
        if terminal {
            let bar = st.0.get_or_insert_with(|| {
                let b = indicatif::ProgressBar::new(1000);
                b.set_style(
                    indicatif::ProgressStyle::with_template("{msg} [{bar:40}] {percent}% eta {eta}")
                        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
                );
                b.set_message(what);
                b
            });
            bar.set_position((fraction * 1000.0) as u64);
        } else if st.1.elapsed() >= every {
            st.1 = Instant::now();
            let rate = fraction / elapsed.as_secs_f64();
            let eta = if rate > 0.0 { (1.0 - fraction) / rate } else { f64::INFINITY };
            let at = t_end.map(|t| format!("t = {:.6e} of {t:.6e} s, ", fraction * t)).unwrap_or_default();
            eprintln!(
                "{what}: {at}{:.2}% done, {:.0} s elapsed, about {:.0} s to go",
                100.0 * fraction,
                elapsed.as_secs_f64(),
                eta
            );
        }
    }))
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
    let coords = m.coordinates();
    let window: Vec<_> = sol.impacts.iter().filter(|i| i.t >= skip).collect();
    let energy: f64 = window.iter().map(|i| i.energy_lost).sum();
    let power = energy / (t_end - skip);
    // one excitation frequency: impacts per period of it
    let mut freqs: Vec<f64> =
        m.excitations.iter().filter_map(|e| e.law.harmonics()).flatten().map(|h| h.1).filter(|w| *w > 0.0).collect();
    freqs.dedup();
    let period = (freqs.len() == 1 && m.excitations.iter().all(|e| !e.law.is_random()))
        .then(|| 2.0 * std::f64::consts::PI / freqs[0]);
    let per_period = period.map(|p| window.len() as f64 / ((t_end - skip) / p));
    if json {
        let series = |x: &Vec<nalgebra::DVector<f64>>| -> serde_json::Map<String, serde_json::Value> {
            coords
                .iter()
                .enumerate()
                .map(|(i, c)| (c.clone(), json!(x.iter().map(|v| v[i]).collect::<Vec<_>>())))
                .collect()
        };
        let outs: serde_json::Map<String, serde_json::Value> =
            stats.iter().map(|(n, s)| (n.clone(), json!(s))).collect();
        let v = json!({"method": sol.method, "t": sol.t, "q": series(&sol.q), "v": series(&sol.v),
            "switches": sol.switches, "outputs": outs,
            "impacts": {"count": sol.impacts.len(), "in_window": window.len(), "energy_lost": energy, "power_lost": power,
                        "excitation_period": period, "per_period": per_period,
                        "list": sol.impacts}});
        println!("{}", serde_json::to_string(&v).unwrap());
        return;
    }
    println!(
        "transient of \"{}\" by {}: {} samples, {} switches, {} impacts",
        m.name,
        sol.method,
        sol.samples,
        sol.switches,
        sol.impacts.len()
    );
    if !sol.impacts.is_empty() {
        println!(
            "impacts in [{skip}, {t_end}] s: {}, energy lost {energy:.6e} J, power lost {power:.6e} W",
            window.len()
        );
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

fn methods(r: &imita::Registry, json: bool) {
    if json {
        let list: Vec<_> = r
            .methods()
            .iter()
            .map(|m| {
                json!({"name": m.name, "kind": m.kind.as_str(), "origin": m.origin.to_string(),
                "version": m.version, "description": m.description, "handles": m.handles})
            })
            .collect();
        println!("{}", serde_json::to_string_pretty(&json!({"methods": list})).unwrap());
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
