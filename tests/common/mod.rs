//! Helpers shared by the tests that drive the `imita` binary.
#![allow(dead_code)]

use imita::core::C64;
use nalgebra::DMatrix;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::OnceLock;

static CALLS: AtomicUsize = AtomicUsize::new(0);

/// A fresh directory under the temp dir, unique to this process and call.
pub fn fresh_dir(what: &str) -> PathBuf {
    let k = CALLS.fetch_add(1, Ordering::SeqCst);
    let d = std::env::temp_dir().join(format!("imita-test-{what}-{}-{k}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The binary, ready to run: with an `IMITA_HOME` of its own (an empty timing
/// database, so choices come from the built-in priors) and no plugin path.
pub fn command() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_imita"));
    c.env("IMITA_HOME", fresh_dir("home")).env_remove("IMITA_PLUGIN_PATH");
    c
}

/// Smallest singular value of Q(l) = l^2 A + l B + C relative to the size of its terms.
pub fn relative_singularity(a: &DMatrix<f64>, b: &DMatrix<f64>, c: &DMatrix<f64>, l: C64) -> f64 {
    let to_c = |m: &DMatrix<f64>| m.map(|x| C64::new(x, 0.0));
    let q = to_c(a) * (l * l) + to_c(b) * l + to_c(c);
    let sv = q.singular_values();
    let size = l.norm_sqr() * a.norm() + l.norm() * b.norm() + c.norm();
    sv.min() / size
}

/// Run the binary with `args`.
pub fn imita(args: &[&str]) -> Output {
    command().args(args).output().expect("run imita")
}

/// Its standard output.
pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Its standard error.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A file `name` with `text` in a temp directory of this process.
pub fn temp_file(name: &str, text: &str) -> String {
    let dir = std::env::temp_dir().join(format!("imita-test-files-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.to_string_lossy().into_owned()
}

/// A fresh directory holding `model.toml` and `task.toml` (whose `model` key
/// names `model.toml`); the task file's path.
#[allow(dead_code)]
pub fn task_dir(what: &str, model: &str, task: &str) -> String {
    let d = fresh_dir(what);
    std::fs::write(d.join("model.toml"), model).unwrap();
    std::fs::write(d.join("task.toml"), task).unwrap();
    d.join("task.toml").to_string_lossy().into_owned()
}

/// imita with the database at `db`.
#[allow(dead_code)]
pub fn with_db(db: &Path, args: &[&str]) -> Output {
    command().arg("--db").arg(db).args(args).output().expect("run imita")
}

/// A path under the shipped examples.
pub fn example(p: &str) -> String {
    format!("{}/examples/{p}", env!("CARGO_MANIFEST_DIR"))
}

/// The cargo target directory the binary was built in.
fn target_dir() -> PathBuf {
    // <target>/<profile>/imita
    Path::new(env!("CARGO_BIN_EXE_imita")).parent().and_then(Path::parent).expect("target dir").to_path_buf()
}

/// Build the shared-library plugins (the example and the test fixtures) with the same
/// cargo and profile as the binary, once; returns the directory holding them.
///
/// They are built as the workspace's libraries (`--workspace --lib`): cargo unifies the
/// dependencies' features over the packages a command selects, so this resolves them as
/// `cargo test --workspace` did and finds every dependency built, where `-p` per fixture
/// resolved a second feature set and compiled the dependency tree again (about 100 s on two
/// cores). `--examples` (there are none) makes cargo count the dev-dependencies, as a test
/// run does, without building the binary: `--tests` would rebuild it with the default
/// features under a test built with others (`mpi`). The panic-abort fixture, rebuilt by
/// its own test with other flags, is left out.
pub fn plugin_dir() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let exe_dir = Path::new(env!("CARGO_BIN_EXE_imita")).parent().unwrap().to_path_buf();
        let release = exe_dir.file_name().is_some_and(|n| n == "release");
        let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
        let mut c = Command::new(cargo);
        c.args(["build", "--workspace", "--exclude", "imita-plugin-panic-abort", "--lib", "--examples"])
            .arg("--target-dir")
            .arg(target_dir())
            .current_dir(env!("CARGO_MANIFEST_DIR"));
        if release {
            c.arg("--release");
        }
        let o = c.output().expect("run cargo build for the plugins");
        assert!(o.status.success(), "building the plugins failed:\n{}", String::from_utf8_lossy(&o.stderr));
        exe_dir
    })
}

/// The path of plugin library `crate_name` (with dashes).
pub fn plugin(crate_name: &str) -> String {
    let file =
        format!("{}{}{}", std::env::consts::DLL_PREFIX, crate_name.replace('-', "_"), std::env::consts::DLL_SUFFIX);
    plugin_dir().join(file).to_string_lossy().into_owned()
}

/// A body on a spring with a tuned absorber: the model of the optimization tests
/// (outputs `x1`, the body's displacement, and `f2`, the absorber spring's force).
/// A task on [`TWO_MASS_MODEL`]: the absorber's stiffness and mass, a frequency window,
/// two minimized swings (400 evaluations, seed 3).
pub const ABSORBER_TASK: &str = r#"
[task]
name = "absorber"
model = "model.toml"
seed = 3
max_evals = 400
extremes = 2

[[variables]]
name = "k2"
path = "links.k2.stiffness"
bounds = [1.0e3, 2.0e4]

[[variables]]
name = "m2"
path = "bodies.m2.mass"
bounds = [0.5, 4.0]

[[analyses]]
name = "modes"
kind = "eigen"

[[analyses]]
name = "run"
kind = "transient"
t_end = 3.0
dt = 0.002
skip = 2.0

[[constraints]]
state = "modes.f1"
min = 3.0
max = 12.0

[[minimize]]
name = "x1"
state = "run.x1.swing"
max = 1e-2
normalize = "zero"
binding = [0.0, 1e-2]

[[minimize]]
name = "f2"
state = "run.f2.swing"
max = 300.0
normalize = "zero"
binding = [0.0, 300.0]
"#;

pub const TWO_MASS_MODEL: &str = r#"
[model]
name = "two masses"
structure = "chain"

[[bodies]]
name = "m1"
mass = 10.0

[[bodies]]
name = "m2"
mass = 2.0

[[links]]
name = "k1"
bodies = ["m1", "ground"]
stiffness = 4.0e4
damping = 40.0

[[links]]
name = "k2"
bodies = ["m2", "m1"]
stiffness = 2.0e3
damping = 8.0

[[excitations]]
name = "drive"
kind = "polyharmonic"
body = "m1"
harmonics = [{ amplitude = 100.0, frequency = 60.0 }]

[[outputs]]
name = "x1"
kind = "displacement"
body = "m1"

[[outputs]]
name = "f2"
kind = "force"
link = "k2"
"#;
