//! # imita-registry
//!
//! Where every method of the engine is registered and chosen. Plugin crates
//! submit an [`Entry`] with `inventory`; [`Registry::builtin`] collects them,
//! refusing duplicate names with both origins. The registry implements
//! [`Catalog`], so the model parser finds link and excitation laws here, and
//! it chooses among applicable methods of a kind by predicted cost
//! ([`Registry::choose_eigen`], [`Registry::linalg_auto`]).
//!
//! A plugin registers a method with one declaration:
//!
//! ```ignore
//! imita_registry::submit! {
//!     imita_registry::Entry {
//!         name: "cubic",
//!         version: env!("CARGO_PKG_VERSION"),
//!         origin: env!("CARGO_PKG_NAME"),
//!         description: "force c z + e z^3",
//!         handles: "smooth elastic law",
//!         prior_cost: imita_registry::no_cost,
//!         factory: imita_registry::Factory::LinkLaw(build_cubic),
//!     }
//! }
//! ```
//!
//! Methods come from two places: crates linked into the binary (the
//! [`submit!`] above) and shared libraries loaded at run time
//! ([`dynamic::load`], declared with [`export_plugin!`]). For each problem
//! the registry predicts every applicable method's time with the cost models
//! of [`selector`], fitted to the timing records kept by [`store`], and runs
//! the fastest.
//!
//! Invariants: only this crate decides which method runs (core knows none),
//! and only this crate reads the timing database.

pub mod dynamic;
pub mod journal;
pub mod results;
pub mod runs;
pub mod selector;
pub mod store;

use std::fmt;
use std::sync::Arc;

pub use results::{RawPoint, Results, ResultsError, RunSize, SectionRow};
pub use runs::{PointRow, RunMeta};
pub use selector::{CostSource, Prediction, Selector};
pub use store::{Opened, Record, Store, StoreError};

use imita_core::eigen::EigenProblem;
use imita_core::random::RandomProblem;
use imita_core::reader::Table;
use imita_core::transient::TransientProblem;
use imita_core::{
    AnalysisError, BasisFamily, Catalog, DenseLinalg, Excitation, Features, Link, MethodKind, ModelError, Problem,
    Searcher, Solver,
};

#[doc(hidden)]
pub use inventory;

/// How a method is constructed; the variant fixes its kind.
#[derive(Clone, Copy)]
pub enum Factory {
    /// A link law built from its parameter table.
    LinkLaw(fn(&Table<'_>) -> Result<Arc<dyn Link>, ModelError>),
    /// An excitation law built from its parameter table.
    ExcitationLaw(fn(&Table<'_>) -> Result<Arc<dyn Excitation>, ModelError>),
    /// A dense linear algebra backend.
    Linalg(fn() -> Box<dyn DenseLinalg>),
    /// An eigen solver.
    Eigen(fn() -> Box<dyn Solver<EigenProblem>>),
    /// A transient integration method.
    Transient(fn() -> Box<dyn Solver<TransientProblem>>),
    /// A stationary random response method.
    Random(fn() -> Box<dyn Solver<RandomProblem>>),
    /// A searcher.
    Searcher(fn() -> Box<dyn Searcher>),
    /// A family of elementary functions for identification.
    Basis(fn() -> Box<dyn BasisFamily>),
}

impl Factory {
    /// The kind of the method this factory builds.
    pub fn kind(&self) -> MethodKind {
        match self {
            Factory::LinkLaw(_) => MethodKind::LinkLaw,
            Factory::ExcitationLaw(_) => MethodKind::ExcitationLaw,
            Factory::Linalg(_) => MethodKind::Linalg,
            Factory::Eigen(_) => MethodKind::Eigen,
            Factory::Transient(_) => MethodKind::Transient,
            Factory::Random(_) => MethodKind::Random,
            Factory::Searcher(_) => MethodKind::Searcher,
            Factory::Basis(_) => MethodKind::Basis,
        }
    }
}

/// A static registration, submitted by a plugin crate with [`submit!`].
pub struct Entry {
    /// Unique name within its kind.
    pub name: &'static str,
    /// The plugin's version.
    pub version: &'static str,
    /// The crate that registers it (`env!("CARGO_PKG_NAME")`).
    pub origin: &'static str,
    /// One line on what it is.
    pub description: &'static str,
    /// What it can handle (shown by `imita methods`).
    pub handles: &'static str,
    /// The built-in prior, used where no timing records exist: predicted seconds **per
    /// unit of the problem's work** (`Problem::work`: per output sample for a transient,
    /// per problem for eigen and random analyses) for these features. (A method that must
    /// never be chosen automatically says so by `Solver::automatic`, not by its prior.)
    pub prior_cost: fn(&Features) -> f64,
    /// Its constructor.
    pub factory: Factory,
}

inventory::collect!(Entry);

/// Register an [`Entry`] from a plugin crate.
#[macro_export]
macro_rules! submit {
    ($($t:tt)*) => { $crate::inventory::submit! { $($t)* } };
}

/// A prior for methods that are not chosen by cost (laws).
pub fn no_cost(_: &Features) -> f64 {
    0.0
}

/// Where a registered method comes from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Origin {
    /// Linked into the binary, from this crate.
    Builtin(&'static str),
    /// Loaded from a shared library at this path.
    Plugin(String),
}

impl fmt::Display for Origin {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Origin::Builtin(c) => write!(f, "built-in ({c})"),
            Origin::Plugin(p) => write!(f, "{p}"),
        }
    }
}

/// A shared constructor.
pub type Ctor<T> = Arc<dyn Fn() -> T + Send + Sync>;

/// How a registered method is constructed. Unlike [`Factory`] these may be
/// closures: a dynamic plugin's constructors catch panics on its own side.
#[derive(Clone)]
pub enum Make {
    /// A link law (static plugins only).
    LinkLaw(fn(&Table<'_>) -> Result<Arc<dyn Link>, ModelError>),
    /// An excitation law (static plugins only).
    ExcitationLaw(fn(&Table<'_>) -> Result<Arc<dyn Excitation>, ModelError>),
    /// A dense linear algebra backend.
    Linalg(Ctor<Box<dyn DenseLinalg>>),
    /// An eigen solver.
    Eigen(Ctor<Box<dyn Solver<EigenProblem>>>),
    /// A transient method.
    Transient(Ctor<Box<dyn Solver<TransientProblem>>>),
    /// A random-response method.
    Random(Ctor<Box<dyn Solver<RandomProblem>>>),
    /// A searcher.
    Searcher(Ctor<Box<dyn Searcher>>),
    /// A basis family (static plugins only).
    Basis(fn() -> Box<dyn BasisFamily>),
}

impl From<Factory> for Make {
    fn from(f: Factory) -> Make {
        match f {
            Factory::LinkLaw(f) => Make::LinkLaw(f),
            Factory::ExcitationLaw(f) => Make::ExcitationLaw(f),
            Factory::Linalg(f) => Make::Linalg(Arc::new(f)),
            Factory::Eigen(f) => Make::Eigen(Arc::new(f)),
            Factory::Transient(f) => Make::Transient(Arc::new(f)),
            Factory::Random(f) => Make::Random(Arc::new(f)),
            Factory::Searcher(f) => Make::Searcher(Arc::new(f)),
            Factory::Basis(f) => Make::Basis(f),
        }
    }
}

/// The kind of problem a solver solves, for [`Registry::choose`].
pub trait Buildable: Problem + Sized + 'static {
    /// The constructor of a method of this problem's kind, if `make` is one.
    fn constructor(make: &Make) -> Option<&Ctor<Box<dyn Solver<Self>>>>;
}

impl Buildable for EigenProblem {
    fn constructor(make: &Make) -> Option<&Ctor<Box<dyn Solver<Self>>>> {
        match make {
            Make::Eigen(c) => Some(c),
            _ => None,
        }
    }
}
impl Buildable for TransientProblem {
    fn constructor(make: &Make) -> Option<&Ctor<Box<dyn Solver<Self>>>> {
        match make {
            Make::Transient(c) => Some(c),
            _ => None,
        }
    }
}
impl Buildable for RandomProblem {
    fn constructor(make: &Make) -> Option<&Ctor<Box<dyn Solver<Self>>>> {
        match make {
            Make::Random(c) => Some(c),
            _ => None,
        }
    }
}

/// A method in the registry.
#[derive(Clone)]
pub struct Registered {
    /// Unique name within its kind.
    pub name: String,
    /// Its kind.
    pub kind: MethodKind,
    /// Version.
    pub version: String,
    /// Origin.
    pub origin: Origin,
    /// Description.
    pub description: String,
    /// What it handles.
    pub handles: String,
    /// Built-in cost prior (seconds), used where no timing records exist.
    pub prior_cost: Arc<dyn Fn(&Features) -> f64 + Send + Sync>,
    /// Constructor.
    pub make: Make,
}

impl Registered {
    /// A static entry as a registered method.
    pub fn from_entry(e: &Entry) -> Registered {
        Registered {
            name: e.name.to_string(),
            kind: e.factory.kind(),
            version: e.version.to_string(),
            origin: Origin::Builtin(e.origin),
            description: e.description.to_string(),
            handles: e.handles.to_string(),
            prior_cost: Arc::new(e.prior_cost),
            make: e.factory.into(),
        }
    }
}

/// Errors of registration.
#[non_exhaustive]
#[derive(Debug, thiserror::Error)]
pub enum RegistryError {
    /// Two methods of one kind share a name.
    #[error("duplicate {kind} method `{name}`: registered by {first} and by {second}")]
    Duplicate {
        /// The kind.
        kind: MethodKind,
        /// The name.
        name: String,
        /// The first origin.
        first: String,
        /// The second origin.
        second: String,
    },
    /// A shared-library plugin could not be used.
    #[error(transparent)]
    Plugin(#[from] dynamic::PluginError),
}

/// One candidate in a method choice: its prediction, or why it does not apply.
#[derive(Debug, Clone)]
pub struct Candidate {
    /// The method's name.
    pub name: String,
    /// Predicted time, if the method applies and can meet the accuracy asked.
    pub prediction: Result<Prediction, String>,
    /// Its accuracy class (the selection contract).
    pub accuracy: imita_core::Accuracy,
    /// Whether the automatic choice may take it (the contract; [`Solver::automatic`]).
    pub automatic: bool,
    /// Whether `train` times it (the contract; [`Solver::trained`]).
    pub trained: bool,
}

/// How a candidate's reason begins when it applies but cannot meet the accuracy asked.
pub const NOT_AUTOMATIC: &str = "not chosen automatically: ";

/// All registered methods, and the cost models that choose among them.
#[derive(Clone, Default)]
pub struct Registry {
    methods: Vec<Registered>,
    selector: Selector,
}

impl Registry {
    /// The methods linked into this binary.
    pub fn builtin() -> Result<Registry, RegistryError> {
        let mut r = Registry::default();
        let mut entries: Vec<&Entry> = inventory::iter::<Entry>.into_iter().collect();
        entries.sort_by_key(|e| (e.factory.kind(), e.name, e.origin));
        for e in entries {
            r.add(Registered::from_entry(e))?;
        }
        Ok(r)
    }

    /// Add a method; a name already taken in its kind is refused with both origins.
    pub fn add(&mut self, m: Registered) -> Result<(), RegistryError> {
        if let Some(old) = self.methods.iter().find(|o| o.kind == m.kind && o.name == m.name) {
            return Err(RegistryError::Duplicate {
                kind: m.kind,
                name: m.name,
                first: old.origin.to_string(),
                second: m.origin.to_string(),
            });
        }
        self.methods.push(m);
        Ok(())
    }

    /// Load a shared-library plugin and add its methods: all of them or, on any error
    /// (a duplicate name included), none.
    pub fn load_plugin(&mut self, path: &std::path::Path) -> Result<Vec<String>, RegistryError> {
        let methods = dynamic::load(path)?;
        let names = methods.iter().map(|m| format!("{} {}", m.kind, m.name)).collect();
        let before = self.methods.len();
        for m in methods {
            if let Err(e) = self.add(m) {
                self.methods.truncate(before);
                return Err(e);
            }
        }
        Ok(names)
    }

    /// Every method.
    pub fn methods(&self) -> &[Registered] {
        &self.methods
    }

    /// The methods of one kind.
    pub fn of_kind(&self, kind: MethodKind) -> impl Iterator<Item = &Registered> {
        self.methods.iter().filter(move |m| m.kind == kind)
    }

    /// Use these cost models for choices from now on.
    pub fn set_selector(&mut self, selector: Selector) {
        self.selector = selector;
    }

    /// The cost models in use.
    pub fn selector(&self) -> &Selector {
        &self.selector
    }

    fn find(&self, kind: MethodKind, name: &str) -> Option<&Registered> {
        self.of_kind(kind).find(|m| m.name == name)
    }

    fn unknown(&self, kind: MethodKind, name: &str) -> AnalysisError {
        AnalysisError::UnknownMethod {
            kind: kind.to_string(),
            name: name.to_string(),
            known: self.names(kind).join(", "),
        }
    }

    /// A linear algebra backend by name.
    pub fn linalg(&self, name: &str) -> Result<Box<dyn DenseLinalg>, AnalysisError> {
        match self.find(MethodKind::Linalg, name).map(|m| &m.make) {
            Some(Make::Linalg(f)) => Ok(f()),
            _ => Err(self.unknown(MethodKind::Linalg, name)),
        }
    }

    /// Dense linear algebra that sends each operation to the backend predicted
    /// fastest for its operation and order (see [`selector::Selected`]).
    pub fn linalg_auto(&self) -> Result<Box<dyn DenseLinalg>, AnalysisError> {
        let backends = self.linalg_backends();
        if backends.is_empty() {
            return Err(AnalysisError::NoMethod { kind: "linalg".into(), reasons: "none registered".into() });
        }
        Ok(Box::new(self.selector.selected(backends)))
    }

    /// Every linear algebra backend, built.
    pub fn linalg_backends(&self) -> Vec<(Registered, Box<dyn DenseLinalg>)> {
        self.of_kind(MethodKind::Linalg)
            .filter_map(|m| match &m.make {
                Make::Linalg(f) => Some((m.clone(), f())),
                _ => None,
            })
            .collect()
    }

    /// A basis family (identification's bank) by name.
    pub fn basis_family(&self, name: &str) -> Result<Box<dyn BasisFamily>, AnalysisError> {
        match self.find(MethodKind::Basis, name).map(|m| &m.make) {
            Some(Make::Basis(f)) => Ok(f()),
            _ => Err(self.unknown(MethodKind::Basis, name)),
        }
    }

    /// A searcher by name.
    pub fn searcher(&self, name: &str) -> Result<Box<dyn Searcher>, AnalysisError> {
        match self.find(MethodKind::Searcher, name).map(|m| &m.make) {
            Some(Make::Searcher(f)) => Ok(f()),
            _ => Err(self.unknown(MethodKind::Searcher, name)),
        }
    }

    /// The eigen solver `name` (checked to support the problem), or with
    /// `None` the applicable one of lowest predicted cost.
    pub fn choose_eigen(
        &self,
        name: Option<&str>,
        problem: &EigenProblem,
    ) -> Result<Box<dyn Solver<EigenProblem>>, AnalysisError> {
        self.choose(name, problem)
    }

    /// The transient method `name` (checked to support the problem), or with
    /// `None` the applicable one of lowest predicted cost.
    pub fn choose_transient(
        &self,
        name: Option<&str>,
        problem: &TransientProblem,
    ) -> Result<Box<dyn Solver<TransientProblem>>, AnalysisError> {
        self.choose(name, problem)
    }

    /// The random-response method `name` (checked to support the problem), or with
    /// `None` the applicable one of lowest predicted cost.
    pub fn choose_random(
        &self,
        name: Option<&str>,
        problem: &RandomProblem,
    ) -> Result<Box<dyn Solver<RandomProblem>>, AnalysisError> {
        self.choose(name, problem)
    }

    /// The method `name` of the problem's kind, checked to support it, or with
    /// `None` the applicable one of lowest predicted time.
    pub fn choose<P: Buildable>(&self, name: Option<&str>, problem: &P) -> Result<Box<dyn Solver<P>>, AnalysisError> {
        let kind = P::KIND;
        if let Some(name) = name {
            let m = self.find(kind, name).ok_or_else(|| self.unknown(kind, name))?;
            let s = P::constructor(&m.make).ok_or_else(|| self.unknown(kind, name))?();
            s.supports(problem).map_err(|r| AnalysisError::Unsupported { method: name.to_string(), reason: r.0 })?;
            return Ok(s);
        }
        let mut best: Option<(f64, Box<dyn Solver<P>>)> = None;
        let mut reasons = Vec::new();
        for (m, s, c) in self.candidates_built(problem) {
            match c {
                Ok(p) => {
                    if best.as_ref().is_none_or(|(b, _)| p.seconds < *b) {
                        best = Some((p.seconds, s));
                    }
                }
                Err(r) => reasons.push(format!("{}: {r}", m.name)),
            }
        }
        best.map(|(_, s)| s)
            .ok_or_else(|| AnalysisError::NoMethod { kind: kind.to_string(), reasons: reasons.join("; ") })
    }

    /// The applicable methods that may be chosen automatically (a finite predicted time),
    /// fastest first: the automatic choice and, should it fail, the ones to fall back to.
    pub fn ranked<P: Buildable>(&self, problem: &P) -> Vec<(String, Box<dyn Solver<P>>)> {
        let mut out: Vec<(f64, String, Box<dyn Solver<P>>)> = self
            .candidates_built(problem)
            .into_iter()
            .filter_map(|(m, s, c)| c.ok().filter(|p| p.seconds.is_finite()).map(|p| (p.seconds, m.name.clone(), s)))
            .collect();
        out.sort_by(|a, b| a.0.total_cmp(&b.0));
        out.into_iter().map(|(_, n, s)| (n, s)).collect()
    }

    /// Every method of the problem's kind with its predicted time or refusal,
    /// fastest first (what `imita selector explain` prints).
    pub fn candidates<P: Buildable>(&self, problem: &P) -> Vec<Candidate> {
        Self::sorted(self.candidates_built(problem))
    }

    /// Every method that supports the problem with its predicted time, whether or not
    /// it can meet the tolerance asked: what `train` times (speed is measured for every
    /// method; accuracy decides only the automatic choice).
    pub fn applicable<P: Buildable>(&self, problem: &P) -> Vec<Candidate> {
        Self::sorted(self.candidates_checked(problem, false))
    }

    fn sorted<P: Buildable>(
        built: Vec<(&Registered, Box<dyn Solver<P>>, Result<Prediction, String>)>,
    ) -> Vec<Candidate> {
        let mut out: Vec<Candidate> = built
            .into_iter()
            .map(|(m, s, c)| Candidate {
                name: m.name.clone(),
                prediction: c,
                accuracy: s.accuracy(),
                automatic: s.automatic(),
                trained: s.trained(),
            })
            .collect();
        out.sort_by(|a, b| match (&a.prediction, &b.prediction) {
            (Ok(x), Ok(y)) => x.seconds.total_cmp(&y.seconds),
            (Ok(_), Err(_)) => std::cmp::Ordering::Less,
            (Err(_), Ok(_)) => std::cmp::Ordering::Greater,
            _ => std::cmp::Ordering::Equal,
        });
        out
    }

    #[allow(clippy::type_complexity)]
    fn candidates_built<P: Buildable>(
        &self,
        problem: &P,
    ) -> Vec<(&Registered, Box<dyn Solver<P>>, Result<Prediction, String>)> {
        self.candidates_checked(problem, true)
    }

    #[allow(clippy::type_complexity)]
    fn candidates_checked<P: Buildable>(
        &self,
        problem: &P,
        check_meets: bool,
    ) -> Vec<(&Registered, Box<dyn Solver<P>>, Result<Prediction, String>)> {
        let features = problem.features();
        let mut out = Vec::new();
        for m in self.of_kind(P::KIND) {
            let Some(ctor) = P::constructor(&m.make) else { continue };
            let s = ctor();
            // applicable, and able to meet the accuracy the problem asks (a fixed-order
            // method at too coarse a step is not chosen automatically; named, it runs)
            let c = s
                .supports(problem)
                .map_err(|r| r.0)
                .and_then(|()| match check_meets {
                    true if !s.automatic() => {
                        Err(format!("{NOT_AUTOMATIC}its contract keeps it to runs that name it (--method {})", m.name))
                    }
                    true => s.meets(problem).map_err(|r| format!("{NOT_AUTOMATIC}{}", r.0)),
                    false => Ok(()),
                })
                .map(|()| self.selector.predict(P::KIND.as_str(), m, &features));
            out.push((m, s, c));
        }
        out
    }
}

impl imita_core::Inner for Registry {
    fn random(
        &self,
        problem: &RandomProblem,
        except: &str,
        ctx: &imita_core::Context<'_>,
    ) -> Result<imita_core::random::RandomSolution, AnalysisError> {
        // the automatic choice among the others, fastest first; a failed one hands over to
        // the next, as `Engine::solve` does (its error is kept if none succeeds)
        let mut last = None;
        for (name, s) in self.ranked(problem) {
            if name == except {
                continue;
            }
            match s.solve(problem, ctx) {
                Ok(sol) => return Ok(sol),
                Err(e) => last = Some(e),
            }
        }
        Err(last.unwrap_or_else(|| AnalysisError::NoMethod {
            kind: "random".into(),
            reasons: format!("nothing but {except} applies"),
        }))
    }
}

impl Catalog for Registry {
    fn link_law(&self, kind: &str, params: &Table<'_>) -> Option<Result<Arc<dyn Link>, ModelError>> {
        match self.find(MethodKind::LinkLaw, kind)?.make {
            Make::LinkLaw(f) => Some(f(params)),
            _ => None,
        }
    }

    fn excitation_law(&self, kind: &str, params: &Table<'_>) -> Option<Result<Arc<dyn Excitation>, ModelError>> {
        match self.find(MethodKind::ExcitationLaw, kind)?.make {
            Make::ExcitationLaw(f) => Some(f(params)),
            _ => None,
        }
    }

    fn names(&self, kind: MethodKind) -> Vec<String> {
        self.of_kind(kind).map(|m| m.name.clone()).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn linalg_stub() -> Box<dyn DenseLinalg> {
        unreachable!("not built in this test")
    }

    fn entry(name: &str, origin: &'static str) -> Registered {
        Registered {
            name: name.into(),
            kind: MethodKind::Linalg,
            version: "0".into(),
            origin: Origin::Builtin(origin),
            description: String::new(),
            handles: String::new(),
            prior_cost: Arc::new(no_cost),
            make: Factory::Linalg(linalg_stub).into(),
        }
    }

    #[test]
    fn duplicate_registration_names_both_origins() {
        let mut r = Registry::default();
        r.add(entry("lu", "crate-a")).unwrap();
        let err = r.add(entry("lu", "crate-b")).unwrap_err().to_string();
        assert!(err.contains("crate-a") && err.contains("crate-b") && err.contains("`lu`"), "{err}");
    }
}
