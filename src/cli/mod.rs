//! The `imita` command line as a library function, [`run`]: the `imita` binary is one
//! call to it, and a static plugin's own binary can be the same (see `templates/plugin-static`).
//! This module parses the command line and dispatches to the command groups, one file
//! each. Each calls the library (`imita::Engine` and its modules) and prints; the rest of
//! the library prints nothing.
//!
//! - `analysis`: `check`, `eigen`, `simulate`, `plot-link`, `compare-transient`, `random`, `methods`.
//! - `task`: `optimize`, `resume`, `runs`, `show`, `export`, `db`.
//! - `search`: `search`, `bench-search`.
//! - `selector`: `train`, `selector explain|stats|evaluate|reset`.
//! - `identify`: `identify`, `bench-identify`.
//! - `mpi`: the same commands across MPI ranks (feature `mpi`).
//! - `plot`: the SVG plots; `progress`: progress bars and lines, the signal handler.

mod analysis;
mod identify;
#[cfg(feature = "mpi")]
mod mpi;
mod plot;
mod progress;
mod search;
mod selector;
mod task;

use std::ffi::OsString;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context as _, Result};
use clap::{Parser, Subcommand};

use imita::{Engine, ModelError};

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
        /// Run a dense analysis above state order 4000 (about 75 s and 1.5 GB).
        #[arg(long)]
        large: bool,
    },
    /// Time history from rest (or the model's [initial] values) to --t-end.
    #[command(allow_negative_numbers = true)]
    Simulate(self::analysis::SimulateArgs),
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
    Random(self::analysis::RandomArgs),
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
        /// Rotate the function (BBOB's y = R (x - x_opt)) by a random rotation of this seed.
        #[arg(long, value_name = "SEED")]
        rotate: Option<u64>,
        /// Move the function's minimum to a random point (of this seed) within 0.8 of each half-side.
        #[arg(long, value_name = "SEED")]
        shift: Option<u64>,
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
    /// A searcher on COCO's bbob suite (24 functions, rotated and shifted instances), COCO's
    /// observer writing the standard data folder for cocopp (needs the `coco` feature).
    BenchCoco {
        /// The searcher.
        #[arg(long, default_value = "globex")]
        searcher: String,
        /// Dimensions, comma-separated (bbob: 2, 3, 5, 10, 20, 40).
        #[arg(long, value_delimiter = ',', default_value = "2,5")]
        dims: Vec<usize>,
        /// Function indices in COCO's syntax.
        #[arg(long, default_value = "1-24")]
        functions: String,
        /// Instances in COCO's syntax.
        #[arg(long, default_value = "1-15")]
        instances: String,
        /// Evaluations per problem, times the dimension.
        #[arg(long, default_value_t = 1e4)]
        budget: f64,
        /// Seed of the first start (restart k: seed + k).
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// The data folder under exdata/.
        #[arg(long, default_value = "imita-globex")]
        folder: String,
        /// A searcher setting KEY=VALUE (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Each problem's run as JSON lines on stdout.
        #[arg(long)]
        json: bool,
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
        /// Each run's function rotated and shifted with its seed (BBOB's instances); the
        /// catalogue's functions without a known minimizer are left out.
        #[arg(long)]
        transformed: bool,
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
    /// A section of the criterion through a stored design: one or two design variables
    /// varied over a range, every grid point simulated, F, F1-F3 and every state variable
    /// along it; stored with the run.
    #[command(allow_negative_numbers = true)]
    Sections {
        /// The run's name.
        run: String,
        /// The design held: its place in the run's best list (`imita show RUN`), from 1.
        #[arg(long, default_value_t = 1)]
        design: usize,
        /// The design variables varied: NAME or NAME,NAME.
        #[arg(long, value_name = "NAME[,NAME]", required = true)]
        vary: String,
        /// Their ranges LO:HI[,LO:HI] (default: the task's bounds).
        #[arg(long, value_name = "LO:HI[,LO:HI]", allow_hyphen_values = true)]
        range: Option<String>,
        /// Grid points per varied variable.
        #[arg(value_parser = count, long, default_value_t = 21)]
        points: usize,
        /// Draw the section into this SVG file.
        #[arg(long, value_name = "FILE.svg")]
        plot: Option<String>,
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
    /// The dashboard: every run in the results database, live, with the binding-interval
    /// dialog and sections, in a browser (http://HOST:PORT/?token=...).
    Serve {
        /// The address to bind (another than loopback exposes the runs to the network).
        #[arg(long, default_value = "127.0.0.1")]
        host: String,
        /// The port (0: any free one).
        #[arg(long, default_value_t = 8765)]
        port: u16,
        /// The access token every request must carry (default: a random one, printed).
        #[arg(long, env = "IMITA_TOKEN", hide_env_values = true)]
        token: Option<String>,
        /// Worker threads of the jobs it starts.
        #[arg(value_parser = count, long)]
        threads: Option<usize>,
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
pub(crate) enum SelectorCommand {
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

/// Run the whole `imita` command line on `args` (the first is the program's name, as in
/// [`std::env::args_os`]) and return its exit status: 0 success, 1 a failed analysis, 2 bad
/// input. Messages go to stdout and stderr as from the `imita` binary, which is
/// `fn main() -> ExitCode { imita::cli::run(std::env::args_os()) }`.
///
/// A static plugin ships its own binary this way: its crate registers its methods with
/// [`crate::registry::submit!`], and its `main` calls this function; every command, its
/// methods among the built-in ones, is the engine's own (see `templates/plugin-static`).
///
/// ```no_run
/// fn main() -> std::process::ExitCode {
///     imita::cli::run(std::env::args_os())
/// }
/// ```
pub fn run<I, T>(args: I) -> ExitCode
where
    I: IntoIterator<Item = T>,
    T: Into<OsString> + Clone,
{
    // output into a closed pipe (`imita methods | head -1`) ends the process quietly, as for
    // any command-line tool, instead of a panic in println!
    #[cfg(unix)]
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = match Cli::try_parse_from(args) {
        Ok(cli) => cli,
        Err(e) => {
            // --help and --version print and succeed; a usage error exits 2, as clap's own exit
            let _ = e.print();
            return if e.use_stderr() { ExitCode::from(2) } else { ExitCode::SUCCESS };
        }
    };
    let result = execute(cli);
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

fn execute(cli: Cli) -> Result<()> {
    if cli.mpi {
        #[cfg(feature = "mpi")]
        return mpi::run(cli);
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
        Command::Simulate(a) => a.method == "auto",
        // a random analysis checks stability with an automatic eigen analysis, whatever its method
        Command::Random(_)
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
            | Command::Sections { .. }
            | Command::Serve { .. }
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
pub(crate) fn search_args(command: Command) -> Result<self::search::SearchArgs> {
    let Command::Search {
        expr,
        bounds,
        function,
        dim,
        rotate,
        shift,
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
    Ok(self::search::SearchArgs {
        expr,
        bounds,
        function,
        dim,
        rotate,
        shift,
        searcher,
        max_evals,
        extremes,
        seed,
        threads,
        json,
        plot,
        settings: self::search::settings(&set)?,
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
                stop: Some(self::progress::stop_on_signals()),
            };
            self::task::optimize(engine, &task, &o, json, None)
        }
        Command::Resume { run, binding, max_evals, threads, json } => {
            let o = imita::task::RunOptions {
                run: None,
                max_evals,
                seed: None,
                threads,
                progress: None,
                stop: Some(self::progress::stop_on_signals()),
            };
            self::task::resume(engine, &run, &binding, &o, json, None)
        }
        Command::Sections { run, design, vary, range, points, plot, threads, json } => {
            self::task::sections(engine, &run, design, &vary, range.as_deref(), points, plot.as_deref(), threads, json)
        }
        Command::Serve { host, port, token, threads } => {
            let opts = imita::serve::ServeOptions { host, port, token, threads, ..Default::default() };
            let ready = |l: &imita::serve::Listening| {
                if l.exposed {
                    eprintln!(
                        "warning: serving beyond the loopback address: anyone who can reach it and knows the \
                         token can read and change the runs"
                    );
                }
                println!("imita serve: {}", l.url);
                println!("(the results database {}; Ctrl-C stops)", l.db.display());
                use std::io::Write as _;
                let _ = std::io::stdout().flush();
            };
            imita::serve::serve(engine, &opts, &ready).map_err(Into::into)
        }
        Command::Runs { json, delete: None } => self::task::runs(engine, json),
        Command::Runs { delete: Some(run), .. } => self::task::delete(engine, &run),
        Command::Db { what } => self::task::db(engine, what),
        Command::Identify { files, signals, mass, bank, validate, smooth, slow_band, min_gain, json, plot } => {
            let a = self::identify::IdentifyArgs {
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
            self::identify::run(engine, a)
        }
        Command::BenchIdentify { trials, noise, json } => self::identify::bench(engine, trials, noise, json),
        Command::Show { run, json, plot } => self::task::show(engine, &run, json, plot.as_deref()),
        Command::Export { run, csv } => self::task::export(engine, &run, &csv),
        Command::Check { model, json } => {
            let m = engine.load_model(&model)?;
            self::analysis::check(&m, json)
        }
        Command::Eigen { model, json, omega, shapes, method, linalg, large } => {
            self::analysis::eigen(engine, &model, json, omega, shapes, &method, &linalg, large)
        }
        Command::PlotLink { model, link, file } => self::analysis::plot_link(engine, &model, &link, &file),
        Command::Simulate(a) => self::analysis::simulate(engine, a),
        Command::CompareTransient { model, t_end, dt, accuracy, repeats } => {
            let m = engine.load_model(&model)?;
            self::analysis::compare_transient(engine, &m, t_end, dt, accuracy, repeats.max(1))
        }
        Command::Random(a) => self::analysis::random(engine, a),
        Command::Methods { json } => {
            self::analysis::methods(engine.registry(), json);
            Ok(())
        }
        Command::Train { kinds, budget, seed } => {
            self::selector::train(engine, &self::selector::options(&kinds, budget, seed)?)
        }
        cmd @ Command::Search { .. } => self::search::run(engine, search_args(cmd)?, None),
        Command::BenchCoco { searcher, dims, functions, instances, budget, seed, folder, set, json } => {
            let settings = self::search::settings(&set)?;
            #[cfg(feature = "coco")]
            {
                let o = imita::coco::CocoOptions {
                    searcher,
                    settings,
                    dimensions: dims,
                    functions,
                    instances,
                    budget,
                    seed,
                    folder,
                };
                let (out, runs) = imita::coco::bench_coco(engine, &o, &mut |r| {
                    if json {
                        println!("{}", serde_json::to_string(r).unwrap_or_default());
                    } else {
                        let hit = if r.hit { "hit" } else { "not hit" };
                        let (id, e, s, p) = (&r.id, r.evaluations, r.starts, r.precision);
                        println!("{id}: {e} evaluations, {s} starts, f - f_opt = {p:.3e}, final target {hit}");
                    }
                })?;
                let hit = runs.iter().filter(|r| r.hit).count();
                eprintln!("{} problems, final target hit in {hit}; COCO's data in {out}", runs.len());
                Ok(())
            }
            #[cfg(not(feature = "coco"))]
            {
                let _ = (searcher, dims, functions, instances, budget, seed, folder, settings, json);
                Err(BadArgument(
                    "bench-coco: this imita was built without COCO; build it with `cargo build --release --features coco` \
                     (needs libclang: Debian libclang-dev)"
                        .into(),
                )
                .into())
            }
        }
        Command::BenchSearch { searchers, functions, dim, seeds, transformed, max_evals, set, json } => {
            if seeds == 0 || max_evals == 0 || dim == Some(0) {
                return Err(BadArgument("--seeds, --max-evals and --dim must be at least 1".into()).into());
            }
            let settings = self::search::settings(&set)?;
            self::search::bench(engine, &searchers, &functions, dim, seeds, transformed, max_evals, &settings, json)
        }
        Command::Selector { command } => match command {
            SelectorCommand::Explain { model, t_end, dt, json } => {
                let m = engine.load_model(&model)?;
                let settings = imita::TransientSettings { t_end, dt, ..Default::default() };
                self::selector::explain(engine, &m, settings, json)
            }
            SelectorCommand::Stats { json } => self::selector::stats(engine, json),
            SelectorCommand::Evaluate { cases, kinds, budget, seed, json } => {
                self::selector::evaluate(engine, &self::selector::options(&kinds, budget, seed)?, cases, json)
            }
            SelectorCommand::Reset => match engine.store()? {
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
