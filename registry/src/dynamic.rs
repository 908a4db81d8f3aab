//! Plugins in shared libraries, loaded at run time with `libloading`.
//!
//! A plugin is a `cdylib` crate that registers methods with [`crate::submit!`]
//! like a built-in one and adds one line, [`crate::export_plugin!`], which
//! exports the symbol `IMITA_PLUGIN`: a [`Declaration`] with the plugin ABI
//! version, the imita-core version, the `rustc --version` and the panic
//! strategy it was built with, the build fingerprint of what crosses the
//! boundary ([`fingerprint`]: the exact versions and the layouts of the
//! dependencies' types that imita-core carries, the profile, the features and
//! the sources of imita-core and imita-registry), and its register
//! function. The host reads the ABI version first and refuses any mismatch
//! with a message showing both sides and the fix: the Rust ABI is not stable,
//! so host and plugin must come from the same compiler, the same imita and the
//! same builds of the shared dependencies (the engine's `Cargo.lock`, features
//! and profile).
//!
//! A plugin links its own copy of the standard library, so a panic in it
//! cannot unwind into the host: the register function and every call into a
//! plugin's methods (`supports`, `solve`, linear algebra operations, cost
//! priors) catch panics on the plugin's side and return them as errors.
//! Libraries are never unloaded (their code backs the registered methods for
//! the life of the process). Dynamic plugins may register solvers (eigen,
//! transient, random) and linear algebra backends; link and excitation laws
//! and searchers are evaluated in tight loops without a `Result` to carry a
//! caught panic, and are accepted from linked crates only.

use std::collections::BTreeMap;
use std::ffi::{c_char, CStr};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use imita_core::eigen::EigenProblem;
use imita_core::linalg::Eigen;
use imita_core::random::RandomProblem;
use imita_core::transient::TransientProblem;
use imita_core::{AnalysisError, Context, DenseLinalg, Features, MethodKind, Problem, Solver, Unsupported, C64};
use nalgebra::DMatrix;

use crate::{Entry, Factory, Make, Origin, Registered};

/// The plugin ABI version: the layout of [`Declaration`] and [`Registered`].
pub const ABI_VERSION: u32 = 3;

/// The exported name of a plugin's declaration.
pub const SYMBOL: &[u8] = b"IMITA_PLUGIN\0";

/// What a plugin exports as `IMITA_PLUGIN`. The first three fields are
/// C-compatible so a host can read them before trusting anything else.
#[repr(C)]
pub struct Declaration {
    /// [`ABI_VERSION`] of the plugin's build.
    pub abi_version: u32,
    /// The imita-core version, NUL-terminated.
    pub core_version: *const c_char,
    /// `rustc --version`, NUL-terminated.
    pub rustc_version: *const c_char,
    /// The panic strategy the plugin crate was compiled with, `unwind` or `abort`, NUL-terminated.
    pub panic_strategy: *const c_char,
    /// The plugin's [`fingerprint`], NUL-terminated.
    pub fingerprint: extern "C" fn() -> *const c_char,
    /// The plugin crate's name, NUL-terminated.
    pub crate_name: *const c_char,
    /// Hands each of the plugin's methods to `sink`; a panic is returned as `Err`.
    pub register: fn(crate_name: &str, sink: &mut dyn FnMut(Registered)) -> Result<(), String>,
}

// SAFETY: the pointers are to immutable static strings.
unsafe impl Sync for Declaration {}

/// Export a plugin's declaration; put this once in a `cdylib` plugin crate.
#[macro_export]
macro_rules! export_plugin {
    () => {
        #[no_mangle]
        pub static IMITA_PLUGIN: $crate::dynamic::Declaration = $crate::dynamic::Declaration {
            abi_version: $crate::dynamic::ABI_VERSION,
            core_version: $crate::dynamic::core_version_nul().as_ptr() as *const ::std::ffi::c_char,
            rustc_version: $crate::dynamic::rustc_version_nul().as_ptr() as *const ::std::ffi::c_char,
            // evaluated in the plugin crate: its own profile's strategy
            panic_strategy: if cfg!(panic = "unwind") { "unwind\0" } else { "abort\0" }.as_ptr()
                as *const ::std::ffi::c_char,
            fingerprint: $crate::dynamic::fingerprint_nul,
            crate_name: concat!(env!("CARGO_PKG_NAME"), "\0").as_ptr() as *const ::std::ffi::c_char,
            register: $crate::dynamic::register_linked,
        };
    };
}

/// The imita-core version this copy was built against, NUL-terminated.
pub const fn core_version_nul() -> &'static str {
    imita_core::VERSION_NUL
}

/// The compiler of this copy, NUL-terminated.
pub const fn rustc_version_nul() -> &'static str {
    imita_core::RUSTC_VERSION_NUL
}

/// The build fingerprint of this copy of the engine's shared crates, one `name=value`
/// per component, joined by `;`, most specific first: the exact versions of the
/// dependencies whose types cross the boundary ([`imita_core::shared_versions`]), the
/// layouts of those types ([`imita_core::dependency_layouts`]), the profile and the
/// features of imita-core and imita-registry, and their source hashes
/// ([`imita_core::SOURCE_HASH`]). Host and plugin must agree on each.
pub fn fingerprint() -> Vec<(String, String)> {
    let mut parts: Vec<(String, String)> =
        imita_core::shared_versions().into_iter().map(|(n, v)| (format!("{n} version"), v.to_string())).collect();
    parts.extend(imita_core::dependency_layouts().into_iter().map(|(n, h)| (format!("{n} layout"), h)));
    parts.push(("profile".into(), imita_core::PROFILE.into()));
    parts.push(("imita-core features".into(), imita_core::FEATURES.into()));
    parts.push(("imita-registry features".into(), env!("IMITA_REGISTRY_FEATURES").into()));
    parts.push(("imita-core source".into(), imita_core::SOURCE_HASH.into()));
    parts.push(("imita-registry source".into(), env!("IMITA_REGISTRY_SOURCE").into()));
    parts
}

/// [`fingerprint`] as one NUL-terminated string, for a plugin's [`Declaration`].
pub extern "C" fn fingerprint_nul() -> *const c_char {
    static TEXT: std::sync::OnceLock<std::ffi::CString> = std::sync::OnceLock::new();
    TEXT.get_or_init(|| {
        let text = fingerprint().iter().map(|(k, v)| format!("{k}={v}")).collect::<Vec<_>>().join(";");
        std::ffi::CString::new(text).unwrap_or_default()
    })
    .as_ptr()
}

/// The fix for a mismatch of the fingerprint's component `what`.
fn fix_for(what: &str) -> &'static str {
    if what.ends_with(" version") {
        "build the plugin against the same imita checkout as the host with its Cargo.lock: the \
         shared dependencies are pinned exactly in its workspace Cargo.toml"
    } else if what.ends_with(" layout") {
        "build the plugin with the engine's Cargo.lock (copy it beside the plugin's Cargo.toml), \
         without other features of the shared dependencies, and with the engine's profile (`--release`)"
    } else if what == "profile" {
        "build the plugin with the host's profile (`cargo build --release` for a release host)"
    } else if what.ends_with(" features") {
        "build the plugin with the same features of imita-core and imita-registry as the host"
    } else {
        "rebuild the plugin against this imita's sources"
    }
}

/// Errors of loading a plugin.
#[non_exhaustive]
#[derive(Debug, thiserror::Error)]
pub enum PluginError {
    /// The library could not be opened.
    #[error("plugin {path}: cannot load: {message}")]
    Load {
        /// The library.
        path: PathBuf,
        /// The loader's message.
        message: String,
    },
    /// No `IMITA_PLUGIN` symbol.
    #[error("plugin {path}: no IMITA_PLUGIN declaration (is it built with imita_registry::export_plugin!()?)")]
    NoDeclaration {
        /// The library.
        path: PathBuf,
    },
    /// Built against another ABI, imita, compiler, panic strategy or build of a shared dependency.
    #[error("plugin {path}: {what} mismatch: plugin has {plugin}, host has {host}; {fix}")]
    Mismatch {
        /// The library.
        path: PathBuf,
        /// `ABI version`, `imita-core version`, `rustc version`, `panic strategy` or a
        /// component of the [`fingerprint`] (`imita-core source`, `nalgebra layout`, ...).
        what: String,
        /// The plugin's side.
        plugin: String,
        /// The host's side.
        host: String,
        /// What to do about it.
        fix: &'static str,
    },
    /// Its register function failed or panicked.
    #[error("plugin {path}: registration failed: {message}")]
    Register {
        /// The library.
        path: PathBuf,
        /// What happened.
        message: String,
    },
    /// It registered no method under its own package name.
    #[error(
        "plugin {path}: registered no method{detail}; every `imita_registry::submit!` in it must give \
         `origin: env!(\"CARGO_PKG_NAME\")` (here `{crate_name}`), and a plugin needs at least one"
    )]
    NoMethods {
        /// The library.
        path: PathBuf,
        /// The package name the declaration carries.
        crate_name: String,
        /// What the plugin's registry held instead, if anything.
        detail: String,
    },
    /// It registered a kind of method that dynamic plugins may not provide.
    #[error("plugin {path}: method `{name}` is of kind {kind}, which only linked crates may provide (see imita_registry::dynamic)")]
    Kind {
        /// The library.
        path: PathBuf,
        /// The method.
        name: String,
        /// Its kind.
        kind: MethodKind,
    },
}

fn c_str(p: *const c_char) -> String {
    if p.is_null() {
        return "(none)".into();
    }
    // SAFETY: the declaration's strings are NUL-terminated statics of the loaded library.
    unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
}

/// Load the plugin at `path` and return its methods, checked and with their origin set.
pub fn load(path: &Path) -> Result<Vec<Registered>, PluginError> {
    let shown = path.to_path_buf();
    if !path.exists() {
        return Err(PluginError::Load { path: shown, message: "no such file".into() });
    }
    // SAFETY: loading runs the library's initializers; a plugin is trusted code the user named.
    let lib = unsafe { libloading::Library::new(path) }.map_err(|e| {
        // libloading's own text is "dlopen failed": the loader's reason is its source
        let reason = std::error::Error::source(&e).map(|s| s.to_string()).unwrap_or_default();
        let message = if reason.is_empty() { e.to_string() } else { format!("{e}: {reason}") };
        PluginError::Load { path: shown.clone(), message }
    })?;
    // never unloaded: the registered methods' code lives in it
    let lib: &'static libloading::Library = Box::leak(Box::new(lib));
    // SAFETY: the symbol is a static `Declaration`; only its C-compatible head is read before the checks.
    let decl: &'static Declaration = unsafe {
        let sym =
            lib.get::<*const Declaration>(SYMBOL).map_err(|_| PluginError::NoDeclaration { path: shown.clone() })?;
        &**sym
    };
    let rebuild = "rebuild the plugin against this imita";
    let mismatch = |what: &str, plugin: String, host: String, fix| PluginError::Mismatch {
        path: shown.clone(),
        what: what.to_string(),
        plugin,
        host,
        fix,
    };
    if decl.abi_version != ABI_VERSION {
        return Err(mismatch("ABI version", decl.abi_version.to_string(), ABI_VERSION.to_string(), rebuild));
    }
    let core = c_str(decl.core_version);
    if core != imita_core::VERSION {
        return Err(mismatch("imita-core version", core, imita_core::VERSION.to_string(), rebuild));
    }
    let rustc = c_str(decl.rustc_version);
    if rustc != imita_core::RUSTC_VERSION {
        let fix = "build the plugin with the host's compiler (a rust-toolchain file pins it)";
        return Err(mismatch("rustc version", rustc, imita_core::RUSTC_VERSION.to_string(), fix));
    }
    let panic = c_str(decl.panic_strategy);
    if panic != "unwind" {
        let fix = "set `panic = \"unwind\"` in the plugin's profile: the host contains a plugin's panics by unwinding";
        return Err(mismatch("panic strategy", panic, "unwind".into(), fix));
    }
    // only now, with the compiler and the strategy agreed, is calling into the library safe
    let theirs = c_str((decl.fingerprint)());
    let theirs: BTreeMap<&str, &str> = theirs.split(';').filter_map(|kv| kv.split_once('=')).collect();
    for (what, host) in fingerprint() {
        let plugin = theirs.get(what.as_str()).copied().unwrap_or("(none)");
        if plugin != host {
            return Err(mismatch(&what, plugin.to_string(), host, fix_for(&what)));
        }
    }
    let crate_name = c_str(decl.crate_name);
    let mut got: Vec<Registered> = Vec::new();
    let registered = (decl.register)(&crate_name, &mut |m| got.push(m));
    if let Err(message) = registered {
        // the plugin's side names what it found under other origins
        return Err(match message.strip_prefix(NO_METHODS) {
            Some(detail) => PluginError::NoMethods { path: shown, crate_name, detail: detail.to_string() },
            None => PluginError::Register { path: shown, message },
        });
    }
    if got.is_empty() {
        return Err(PluginError::NoMethods { path: shown, crate_name, detail: String::new() });
    }
    for m in &mut got {
        if matches!(m.kind, MethodKind::LinkLaw | MethodKind::ExcitationLaw | MethodKind::Searcher | MethodKind::Basis)
        {
            return Err(PluginError::Kind { path: shown.clone(), name: m.name.clone(), kind: m.kind });
        }
        m.origin = Origin::Plugin(shown.display().to_string());
        m.make = counted(m.make.clone());
    }
    Ok(got)
}

/// Panics caught in plugins' methods, by `(plugin, method)`: how many, and the first message.
static PANICS: Mutex<BTreeMap<(String, String), (usize, String)>> = Mutex::new(BTreeMap::new());

/// One plugin method's caught panics (see [`panics`]).
#[derive(Debug, Clone, PartialEq)]
pub struct PanicCount {
    /// The plugin.
    pub plugin: String,
    /// The method.
    pub method: String,
    /// Calls that panicked (each returned as an error).
    pub count: usize,
    /// The first panic's message.
    pub first: String,
}

/// Every plugin method that panicked in this process, with how often: a caller that
/// makes many calls (an optimization's trial points) reports each method once with its
/// count instead of every panic (the plugins' own panic messages are silenced).
pub fn panics() -> Vec<PanicCount> {
    let g = PANICS.lock().unwrap_or_else(|e| e.into_inner());
    g.iter()
        .map(|((plugin, method), (count, first))| PanicCount {
            plugin: plugin.clone(),
            method: method.clone(),
            count: *count,
            first: first.clone(),
        })
        .collect()
}

fn note_panic(method: &str, e: &AnalysisError) {
    if let AnalysisError::Plugin { plugin, message } = e {
        if let Some(m) = message.strip_prefix("panicked: ") {
            let mut g = PANICS.lock().unwrap_or_else(|e| e.into_inner());
            let slot = g.entry((plugin.clone(), method.to_string())).or_insert_with(|| (0, m.to_string()));
            slot.0 += 1;
        }
    }
}

/// The host's side of a plugin's solver: its caught panics are counted.
struct Counted<P: Problem> {
    inner: Box<dyn Solver<P>>,
}

impl<P: Problem> Solver<P> for Counted<P> {
    fn name(&self) -> &'static str {
        self.inner.name()
    }
    fn supports(&self, problem: &P) -> Result<(), Unsupported> {
        self.inner.supports(problem)
    }
    fn accuracy(&self) -> imita_core::Accuracy {
        self.inner.accuracy()
    }
    fn meets(&self, problem: &P) -> Result<(), Unsupported> {
        self.inner.meets(problem)
    }
    fn automatic(&self) -> bool {
        self.inner.automatic()
    }
    fn trained(&self) -> bool {
        self.inner.trained()
    }
    fn solve(&self, problem: &P, ctx: &Context<'_>) -> Result<P::Solution, AnalysisError> {
        // the host's callbacks the plugin may make (linear algebra, the inner choice) catch
        // their own panics: an unwind must not cross into the plugin's copy of std
        let linalg = HostLinalg(ctx.linalg);
        let inner = ctx.inner.map(HostInner);
        let guarded = Context { linalg: &linalg, inner: inner.as_ref().map(|i| i as &dyn imita_core::Inner) };
        let r = self.inner.solve(problem, &guarded);
        if let Err(e) = &r {
            note_panic(self.inner.name(), e);
        }
        r
    }
}

/// A host panic in a call a plugin made, as the error the plugin gets back.
fn host_guard<T>(what: &str, f: impl FnOnce() -> Result<T, AnalysisError>) -> Result<T, AnalysisError> {
    catch_unwind(AssertUnwindSafe(f)).unwrap_or_else(|p| {
        Err(AnalysisError::Numerical(format!(
            "the host panicked in `{what}` called from a plugin: {}",
            panic_message(p)
        )))
    })
}

/// The host's linear algebra as a plugin sees it: every call catches the host's panics.
struct HostLinalg<'a>(&'a dyn DenseLinalg);

impl DenseLinalg for HostLinalg<'_> {
    fn name(&self) -> &'static str {
        self.0.name()
    }
    fn solve(&self, a: &DMatrix<f64>, b: &DMatrix<f64>) -> Result<DMatrix<f64>, AnalysisError> {
        host_guard("linalg.solve", || self.0.solve(a, b))
    }
    fn solve_spd(&self, a: &DMatrix<f64>, b: &DMatrix<f64>) -> Result<DMatrix<f64>, AnalysisError> {
        host_guard("linalg.solve_spd", || self.0.solve_spd(a, b))
    }
    fn eigen(&self, a: &DMatrix<f64>) -> Result<Eigen, AnalysisError> {
        host_guard("linalg.eigen", || self.0.eigen(a))
    }
    fn eigenvalues(&self, a: &DMatrix<f64>) -> Result<Vec<C64>, AnalysisError> {
        host_guard("linalg.eigenvalues", || self.0.eigenvalues(a))
    }
    fn schur(&self, a: &DMatrix<f64>) -> Result<(DMatrix<f64>, DMatrix<f64>), AnalysisError> {
        host_guard("linalg.schur", || self.0.schur(a))
    }
    fn eigen_symmetric(&self, a: &DMatrix<f64>) -> Result<(Vec<f64>, DMatrix<f64>), AnalysisError> {
        host_guard("linalg.eigen_symmetric", || self.0.eigen_symmetric(a))
    }
    fn inverse(&self, a: &DMatrix<f64>) -> Result<DMatrix<f64>, AnalysisError> {
        host_guard("linalg.inverse", || self.0.inverse(a))
    }
    fn congruence(&self, a: &DMatrix<f64>, q: &DMatrix<f64>) -> Result<DMatrix<f64>, AnalysisError> {
        host_guard("linalg.congruence", || self.0.congruence(a, q))
    }
}

/// The registry's inner choice as a plugin sees it, likewise guarded.
struct HostInner<'a>(&'a dyn imita_core::Inner);

impl imita_core::Inner for HostInner<'_> {
    fn random(
        &self,
        problem: &RandomProblem,
        except: &str,
        ctx: &Context<'_>,
    ) -> Result<imita_core::random::RandomSolution, AnalysisError> {
        host_guard("inner.random", || self.0.random(problem, except, ctx))
    }
}

fn counted_solver<P: Problem + 'static>(make: crate::Ctor<Box<dyn Solver<P>>>) -> crate::Ctor<Box<dyn Solver<P>>> {
    Arc::new(move || Box::new(Counted { inner: make() }) as Box<dyn Solver<P>>)
}

fn counted(make: Make) -> Make {
    match make {
        Make::Eigen(f) => Make::Eigen(counted_solver(f)),
        Make::Transient(f) => Make::Transient(counted_solver(f)),
        Make::Random(f) => Make::Random(counted_solver(f)),
        other => other,
    }
}

/// The `.so` (`.dylib`, `.dll`) files in the directories of `IMITA_PLUGIN_PATH`, sorted.
pub fn from_env() -> Vec<PathBuf> {
    let Some(var) = std::env::var_os("IMITA_PLUGIN_PATH") else { return vec![] };
    let mut out = Vec::new();
    for dir in std::env::split_paths(&var) {
        let Ok(rd) = std::fs::read_dir(&dir) else { continue };
        let mut files: Vec<PathBuf> = rd
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == std::env::consts::DLL_EXTENSION))
            .collect();
        files.sort();
        out.extend(files);
    }
    out
}

fn panic_message(p: Box<dyn std::any::Any + Send>) -> String {
    match p.downcast::<String>() {
        Ok(s) => *s,
        Err(p) => match p.downcast::<&'static str>() {
            Ok(s) => s.to_string(),
            Err(_) => "a panic without a message".into(),
        },
    }
}

fn guard<T>(plugin: &str, f: impl FnOnce() -> Result<T, AnalysisError>) -> Result<T, AnalysisError> {
    catch_unwind(AssertUnwindSafe(f)).unwrap_or_else(|p| {
        Err(AnalysisError::Plugin { plugin: plugin.to_string(), message: format!("panicked: {}", panic_message(p)) })
    })
}

/// A plugin's solver whose every call catches panics (on the plugin's side).
struct GuardedSolver<P: Problem> {
    inner: Box<dyn Solver<P>>,
    plugin: Arc<str>,
}

impl<P: Problem> Solver<P> for GuardedSolver<P> {
    fn name(&self) -> &'static str {
        self.inner.name()
    }
    fn supports(&self, problem: &P) -> Result<(), Unsupported> {
        catch_unwind(AssertUnwindSafe(|| self.inner.supports(problem))).unwrap_or_else(|p| {
            Err(Unsupported(format!("plugin {} panicked in `supports`: {}", self.plugin, panic_message(p))))
        })
    }
    fn accuracy(&self) -> imita_core::Accuracy {
        catch_unwind(AssertUnwindSafe(|| self.inner.accuracy())).unwrap_or(imita_core::Accuracy::Unstated)
    }
    fn meets(&self, problem: &P) -> Result<(), Unsupported> {
        catch_unwind(AssertUnwindSafe(|| self.inner.meets(problem))).unwrap_or_else(|p| {
            Err(Unsupported(format!("plugin {} panicked in `meets`: {}", self.plugin, panic_message(p))))
        })
    }
    fn automatic(&self) -> bool {
        catch_unwind(AssertUnwindSafe(|| self.inner.automatic())).unwrap_or(false)
    }
    fn trained(&self) -> bool {
        catch_unwind(AssertUnwindSafe(|| self.inner.trained())).unwrap_or(false)
    }
    fn solve(&self, problem: &P, ctx: &Context<'_>) -> Result<P::Solution, AnalysisError> {
        guard(&self.plugin, || self.inner.solve(problem, ctx))
    }
}

struct GuardedLinalg {
    inner: Box<dyn DenseLinalg>,
    plugin: Arc<str>,
}

impl DenseLinalg for GuardedLinalg {
    fn name(&self) -> &'static str {
        self.inner.name()
    }
    fn solve(&self, a: &DMatrix<f64>, b: &DMatrix<f64>) -> Result<DMatrix<f64>, AnalysisError> {
        guard(&self.plugin, || self.inner.solve(a, b))
    }
    fn solve_spd(&self, a: &DMatrix<f64>, b: &DMatrix<f64>) -> Result<DMatrix<f64>, AnalysisError> {
        guard(&self.plugin, || self.inner.solve_spd(a, b))
    }
    fn eigen(&self, a: &DMatrix<f64>) -> Result<Eigen, AnalysisError> {
        guard(&self.plugin, || self.inner.eigen(a))
    }
    fn eigenvalues(&self, a: &DMatrix<f64>) -> Result<Vec<C64>, AnalysisError> {
        guard(&self.plugin, || self.inner.eigenvalues(a))
    }
    fn schur(&self, a: &DMatrix<f64>) -> Result<(DMatrix<f64>, DMatrix<f64>), AnalysisError> {
        guard(&self.plugin, || self.inner.schur(a))
    }
    fn eigen_symmetric(&self, a: &DMatrix<f64>) -> Result<(Vec<f64>, DMatrix<f64>), AnalysisError> {
        guard(&self.plugin, || self.inner.eigen_symmetric(a))
    }
    fn inverse(&self, a: &DMatrix<f64>) -> Result<DMatrix<f64>, AnalysisError> {
        guard(&self.plugin, || self.inner.inverse(a))
    }
    fn congruence(&self, a: &DMatrix<f64>, q: &DMatrix<f64>) -> Result<DMatrix<f64>, AnalysisError> {
        guard(&self.plugin, || self.inner.congruence(a, q))
    }
}

/// Constructors that panic yield a method that reports the panic on every call.
struct Failed(Arc<str>, String);

impl<P: Problem> Solver<P> for Failed {
    fn name(&self) -> &'static str {
        "failed-plugin-method"
    }
    fn supports(&self, _: &P) -> Result<(), Unsupported> {
        Err(Unsupported(format!("plugin {} failed to construct the method: {}", self.0, self.1)))
    }
    fn solve(&self, _: &P, _: &Context<'_>) -> Result<P::Solution, AnalysisError> {
        Err(self.error())
    }
}

impl DenseLinalg for Failed {
    fn name(&self) -> &'static str {
        "failed-plugin-method"
    }
    fn solve(&self, _: &DMatrix<f64>, _: &DMatrix<f64>) -> Result<DMatrix<f64>, AnalysisError> {
        Err(self.error())
    }
    fn solve_spd(&self, _: &DMatrix<f64>, _: &DMatrix<f64>) -> Result<DMatrix<f64>, AnalysisError> {
        Err(self.error())
    }
    fn eigen(&self, _: &DMatrix<f64>) -> Result<Eigen, AnalysisError> {
        Err(self.error())
    }
    fn eigenvalues(&self, _: &DMatrix<f64>) -> Result<Vec<C64>, AnalysisError> {
        Err(self.error())
    }
    fn schur(&self, _: &DMatrix<f64>) -> Result<(DMatrix<f64>, DMatrix<f64>), AnalysisError> {
        Err(self.error())
    }
    fn eigen_symmetric(&self, _: &DMatrix<f64>) -> Result<(Vec<f64>, DMatrix<f64>), AnalysisError> {
        Err(self.error())
    }
    fn inverse(&self, _: &DMatrix<f64>) -> Result<DMatrix<f64>, AnalysisError> {
        Err(self.error())
    }
    fn congruence(&self, _: &DMatrix<f64>, _: &DMatrix<f64>) -> Result<DMatrix<f64>, AnalysisError> {
        Err(self.error())
    }
}

impl Failed {
    fn error(&self) -> AnalysisError {
        AnalysisError::Plugin { plugin: self.0.to_string(), message: self.1.clone() }
    }
}

fn guarded_solver<P: Problem + 'static>(
    make: fn() -> Box<dyn Solver<P>>,
    plugin: Arc<str>,
) -> crate::Ctor<Box<dyn Solver<P>>> {
    Arc::new(move || match catch_unwind(make) {
        Ok(inner) => Box::new(GuardedSolver { inner, plugin: plugin.clone() }) as Box<dyn Solver<P>>,
        Err(p) => Box::new(Failed(plugin.clone(), format!("panicked: {}", panic_message(p)))),
    })
}

/// How `register_linked` reports that nothing carried the plugin's origin (the rest of
/// the message says what did).
const NO_METHODS: &str = "no methods:";

/// Registers the methods this copy of the registry collected from crate
/// `crate_name` (a plugin's own, not those of crates it links), each
/// constructor and call wrapped to catch panics. Exported by [`crate::export_plugin!`].
pub fn register_linked(crate_name: &str, sink: &mut dyn FnMut(Registered)) -> Result<(), String> {
    // this runs in the plugin's own copy of the standard library: its panic hook would print
    // every caught panic; the guards return each as an error and the host counts them
    std::panic::set_hook(Box::new(|_| {}));
    let plugin: Arc<str> = Arc::from(crate_name);
    let mut out = Vec::new();
    let mut others: Vec<String> = Vec::new();
    catch_unwind(AssertUnwindSafe(|| {
        for e in inventory::iter::<Entry> {
            if e.origin != crate_name {
                others.push(format!("`{}` under origin `{}`", e.name, e.origin));
                continue;
            }
            let mut m = Registered::from_entry(e);
            let p = plugin.clone();
            let prior = e.prior_cost;
            m.prior_cost = Arc::new(move |f: &Features| catch_unwind(|| prior(f)).unwrap_or(f64::INFINITY));
            m.make = match e.factory {
                Factory::Eigen(f) => Make::Eigen(guarded_solver::<EigenProblem>(f, p)),
                Factory::Transient(f) => Make::Transient(guarded_solver::<TransientProblem>(f, p)),
                Factory::Random(f) => Make::Random(guarded_solver::<RandomProblem>(f, p)),
                Factory::Linalg(f) => Make::Linalg(Arc::new(move || match catch_unwind(f) {
                    Ok(inner) => Box::new(GuardedLinalg { inner, plugin: p.clone() }) as Box<dyn DenseLinalg>,
                    Err(e) => Box::new(Failed(p.clone(), format!("panicked: {}", panic_message(e)))),
                })),
                other => other.into(),
            };
            out.push(m);
        }
    }))
    .map_err(|p| format!("panicked: {}", panic_message(p)))?;
    if out.is_empty() {
        let detail = if others.is_empty() { String::new() } else { format!(" (it holds {})", others.join(", ")) };
        return Err(format!("{NO_METHODS}{detail}"));
    }
    for m in out {
        sink(m);
    }
    Ok(())
}
