//! `--mpi`: the commands that evaluate trial points (optimize, resume,
//! search) on the ranks of an MPI job. Rank 0 is the ordinary command with a
//! farm of the other ranks; every other rank opens no database, prints
//! nothing, and evaluates what rank 0 sends until it says stop.

use anyhow::{Context as _, Result};
use imita::farm::{self, Farm};
use imita::mpi::{Cluster, Setup};
use imita::task::{RunOptions, Task};
use imita::Engine;

use super::{search as search_cli, task as task_cli};
use super::{search_args, BadArgument, Cli, Command};

/// Run `cli` as one rank of the job.
pub fn run(cli: Cli) -> Result<()> {
    let cluster = Cluster::init().map_err(anyhow::Error::msg)?;
    let root = cluster.rank() == 0;
    let opts = imita::EngineOptions {
        plugins: cli.plugins.clone(),
        plugin_path_env: true,
        // only rank 0 touches the database
        use_db: root && !cli.no_db,
        db: cli.db.clone(),
        use_results: root && !cli.no_db,
    };
    let engine = Engine::with_options(&opts).context("setting up the engine")?;
    if !root {
        worker(&engine, &cluster, cli.command);
        return Ok(());
    }
    for w in engine.take_warnings() {
        eprintln!("{w}");
    }
    let workers: Option<&dyn Farm> = if cluster.size() > 1 { Some(&cluster) } else { None };
    let started = |setup: Setup| {
        cluster.setup(&setup);
        !matches!(setup, Setup::Abort)
    };
    let task_setup = |t: &Task| Setup::Task {
        task_file: t.file.clone(),
        task_text: t.text.clone(),
        model_file: t.template.file.clone(),
        model_text: t.template.text.clone(),
    };
    let (result, running) = match cli.command {
        Command::Optimize { task, run, max_evals, seed, threads, json } => match engine.load_task(&task) {
            Ok(t) => {
                let running = started(task_setup(&t));
                let o = RunOptions {
                    run,
                    max_evals,
                    seed,
                    threads,
                    progress: None,
                    stop: Some(super::progress::stop_on_signals()),
                };
                (task_cli::optimize(&engine, &task, &o, json, workers), running)
            }
            Err(e) => (Err(e.into()), started(Setup::Abort)),
        },
        Command::Resume { run, binding, max_evals, threads, json } => match engine.stored_run(&run) {
            Ok(stored) => {
                let running = started(task_setup(&stored.task));
                let o = RunOptions {
                    run: None,
                    max_evals,
                    seed: None,
                    threads,
                    progress: None,
                    stop: Some(super::progress::stop_on_signals()),
                };
                (task_cli::resume(&engine, &run, &binding, &o, json, workers), running)
            }
            Err(e) => (Err(e.into()), started(Setup::Abort)),
        },
        cmd @ Command::Search { .. } => match search_args(cmd).and_then(|a| search_cli::objective(&a).map(|_| a)) {
            Ok(a) => {
                let running = started(Setup::Search);
                (search_cli::run(&engine, a, workers), running)
            }
            Err(e) => (Err(e), started(Setup::Abort)),
        },
        _ => (Err(BadArgument("--mpi works with optimize, resume and search".into()).into()), started(Setup::Abort)),
    };
    if running {
        cluster.stop();
    }
    for w in engine.take_warnings() {
        eprintln!("{w}");
    }
    result
}

/// A worker: learn what to evaluate, then serve points until stopped.
fn worker(engine: &Engine, cluster: &Cluster, command: Command) {
    match cluster.receive_setup() {
        Setup::Abort => {}
        Setup::Task { task_file, task_text, model_file, model_text } => {
            let template = imita::task::design::Template { file: model_file, text: model_text };
            match Task::parse(&task_file, &task_text, template, &|f, t| engine.parse_model(f, t)) {
                Ok(task) => cluster.serve(&|x| farm::task_work(engine, &task, x)),
                Err(e) => {
                    let why =
                        serde_json::to_string(&Err::<(), String>(format!("a worker could not read the task: {e}")))
                            .unwrap_or_default();
                    cluster.serve(&|_| why.clone())
                }
            }
        }
        Setup::Search => match search_args(command).and_then(|a| search_cli::objective(&a)) {
            Ok((objective, _, _)) => cluster.serve(&|x| farm::value_work(&objective, x)),
            Err(_) => cluster.serve(&|_| "null".into()),
        },
    }
}
