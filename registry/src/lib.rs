//! # imita-registry
//!
//! Where every method of the engine is registered and chosen. Plugin crates
//! submit an [`Entry`] with `inventory`; [`Registry::builtin`] collects them,
//! refusing duplicate names with both origins. The registry implements
//! [`Catalog`], so the model parser finds link and excitation laws here, and
//! it chooses among applicable methods of a kind by predicted cost
//! ([`Registry::choose_eigen`], [`Registry::linalg_for`]).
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
//! Invariant: only this crate decides which method runs; core knows none.

use std::fmt;
use std::sync::Arc;

use imita_core::eigen::EigenProblem;
use imita_core::random::RandomProblem;
use imita_core::reader::Table;
use imita_core::transient::TransientProblem;
use imita_core::{
    AnalysisError, Catalog, DenseLinalg, Excitation, Features, Link, MethodKind, ModelError, Problem, Searcher, Solver,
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
    /// The built-in prior: predicted seconds for a problem of these features,
    /// used where no timing records exist.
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
    /// Built-in cost prior.
    pub prior_cost: fn(&Features) -> f64,
    /// Constructor.
    pub factory: Factory,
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
}

/// All registered methods.
#[derive(Clone, Default)]
pub struct Registry {
    methods: Vec<Registered>,
}

impl Registry {
    /// The methods linked into this binary.
    pub fn builtin() -> Result<Registry, RegistryError> {
        let mut r = Registry::default();
        let mut entries: Vec<&Entry> = inventory::iter::<Entry>.into_iter().collect();
        entries.sort_by_key(|e| (e.factory.kind(), e.name, e.origin));
        for e in entries {
            r.add(Registered {
                name: e.name.to_string(),
                kind: e.factory.kind(),
                version: e.version.to_string(),
                origin: Origin::Builtin(e.origin),
                description: e.description.to_string(),
                handles: e.handles.to_string(),
                prior_cost: e.prior_cost,
                factory: e.factory,
            })?;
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

    /// Every method.
    pub fn methods(&self) -> &[Registered] {
        &self.methods
    }

    /// The methods of one kind.
    pub fn of_kind(&self, kind: MethodKind) -> impl Iterator<Item = &Registered> {
        self.methods.iter().filter(move |m| m.kind == kind)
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
        match self.find(MethodKind::Linalg, name).map(|m| m.factory) {
            Some(Factory::Linalg(f)) => Ok(f()),
            _ => Err(self.unknown(MethodKind::Linalg, name)),
        }
    }

    /// The backend with the lowest predicted cost for matrices of order `order`.
    pub fn linalg_for(&self, order: usize) -> Result<Box<dyn DenseLinalg>, AnalysisError> {
        let f = Features { n: order, ..Features::default() };
        let best = self
            .of_kind(MethodKind::Linalg)
            .min_by(|a, b| (a.prior_cost)(&f).total_cmp(&(b.prior_cost)(&f)))
            .ok_or_else(|| AnalysisError::NoMethod { kind: "linalg".into(), reasons: "none registered".into() })?;
        self.linalg(&best.name)
    }

    /// A searcher by name.
    pub fn searcher(&self, name: &str) -> Result<Box<dyn Searcher>, AnalysisError> {
        match self.find(MethodKind::Searcher, name).map(|m| m.factory) {
            Some(Factory::Searcher(f)) => Ok(f()),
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
        let build = |m: &Registered| match m.factory {
            Factory::Eigen(f) => Some(f()),
            _ => None,
        };
        self.choose(MethodKind::Eigen, name, problem, build)
    }

    /// The transient method `name` (checked to support the problem), or with
    /// `None` the applicable one of lowest predicted cost.
    pub fn choose_transient(
        &self,
        name: Option<&str>,
        problem: &TransientProblem,
    ) -> Result<Box<dyn Solver<TransientProblem>>, AnalysisError> {
        let build = |m: &Registered| match m.factory {
            Factory::Transient(f) => Some(f()),
            _ => None,
        };
        self.choose(MethodKind::Transient, name, problem, build)
    }

    /// The random-response method `name` (checked to support the problem), or with
    /// `None` the applicable one of lowest predicted cost.
    pub fn choose_random(
        &self,
        name: Option<&str>,
        problem: &RandomProblem,
    ) -> Result<Box<dyn Solver<RandomProblem>>, AnalysisError> {
        let build = |m: &Registered| match m.factory {
            Factory::Random(f) => Some(f()),
            _ => None,
        };
        self.choose(MethodKind::Random, name, problem, build)
    }

    fn choose<P: Problem>(
        &self,
        kind: MethodKind,
        name: Option<&str>,
        problem: &P,
        build: impl Fn(&Registered) -> Option<Box<dyn Solver<P>>>,
    ) -> Result<Box<dyn Solver<P>>, AnalysisError> {
        if let Some(name) = name {
            let m = self.find(kind, name).ok_or_else(|| self.unknown(kind, name))?;
            let s = build(m).ok_or_else(|| self.unknown(kind, name))?;
            s.supports(problem).map_err(|r| AnalysisError::Unsupported { method: name.to_string(), reason: r.0 })?;
            return Ok(s);
        }
        let features = problem.features();
        let mut reasons = Vec::new();
        let mut best: Option<(f64, Box<dyn Solver<P>>)> = None;
        for m in self.of_kind(kind) {
            let Some(s) = build(m) else { continue };
            match s.supports(problem) {
                Ok(()) => {
                    let cost = (m.prior_cost)(&features);
                    if best.as_ref().is_none_or(|(c, _)| cost < *c) {
                        best = Some((cost, s));
                    }
                }
                Err(r) => reasons.push(format!("{}: {}", m.name, r.0)),
            }
        }
        best.map(|(_, s)| s)
            .ok_or_else(|| AnalysisError::NoMethod { kind: kind.to_string(), reasons: reasons.join("; ") })
    }
}

impl Catalog for Registry {
    fn link_law(&self, kind: &str, params: &Table<'_>) -> Option<Result<Arc<dyn Link>, ModelError>> {
        match self.find(MethodKind::LinkLaw, kind)?.factory {
            Factory::LinkLaw(f) => Some(f(params)),
            _ => None,
        }
    }

    fn excitation_law(&self, kind: &str, params: &Table<'_>) -> Option<Result<Arc<dyn Excitation>, ModelError>> {
        match self.find(MethodKind::ExcitationLaw, kind)?.factory {
            Factory::ExcitationLaw(f) => Some(f(params)),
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
            prior_cost: no_cost,
            factory: Factory::Linalg(linalg_stub),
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
