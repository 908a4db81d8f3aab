//! The four extension points of the engine, plus the [`Catalog`] through which
//! the model parser finds link and excitation laws.
//!
//! Core defines these traits and knows no implementation: every concrete law,
//! solver and searcher lives in a plugin crate and is found through the registry.

use std::fmt;
use std::sync::Arc;

use crate::error::{AnalysisError, ModelError, Unsupported};
use crate::linalg::DenseLinalg;
use crate::reader::Table;

/// The kinds of registered method.
#[non_exhaustive]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum MethodKind {
    /// A nonlinear link characteristic ([`Link`]).
    LinkLaw,
    /// An excitation law ([`Excitation`]).
    ExcitationLaw,
    /// Dense linear algebra ([`DenseLinalg`]).
    Linalg,
    /// Eigen analysis of the linear part ([`Solver`] of [`crate::eigen::EigenProblem`]).
    Eigen,
    /// Transient integration.
    Transient,
    /// Stationary random response.
    Random,
    /// Global or local search ([`Searcher`]).
    Searcher,
    /// A family of elementary functions for identification ([`BasisFamily`]).
    Basis,
}

impl MethodKind {
    /// Every kind, in display order.
    pub const ALL: [MethodKind; 8] = [
        MethodKind::LinkLaw,
        MethodKind::ExcitationLaw,
        MethodKind::Linalg,
        MethodKind::Eigen,
        MethodKind::Transient,
        MethodKind::Random,
        MethodKind::Searcher,
        MethodKind::Basis,
    ];

    /// The name used on the command line and in JSON.
    pub fn as_str(self) -> &'static str {
        match self {
            MethodKind::LinkLaw => "link-law",
            MethodKind::ExcitationLaw => "excitation-law",
            MethodKind::Linalg => "linalg",
            MethodKind::Eigen => "eigen",
            MethodKind::Transient => "transient",
            MethodKind::Random => "random",
            MethodKind::Searcher => "searcher",
            MethodKind::Basis => "basis",
        }
    }

    /// Parse a kind name.
    pub fn parse(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|k| k.as_str() == s)
    }
}

impl fmt::Display for MethodKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// An instantaneous impact across a closing gap.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Impact {
    /// The gap (m) at zero deformation; contact when the deformation reaches it
    /// (less the layer). Its sign gives the side.
    pub gap: f64,
    /// Coefficient of restitution in [0, 1] (nominal when random).
    pub restitution: f64,
    /// Thickness of a layer of material on the stop (m, >= 0, nominal when random):
    /// contact occurs at `|gap| - layer`.
    pub layer: f64,
    /// Whether restitution and layer vary from impact to impact: restitution by a
    /// triangular law, layer by a rectangular law, both over +-50% of nominal (seeded).
    pub random: bool,
}

/// A nonlinear characteristic of a link, in deformation `z` (elastic) or relative
/// velocity (dissipative). Its force is added to the link's linear part.
pub trait Link: Send + Sync + fmt::Debug {
    /// The registered law name (`piecewise`, `cubic`, ...).
    fn kind(&self) -> &str;
    /// Force of the law at `z`.
    fn force(&self, z: f64) -> f64;
    /// Slope dF/dz at `z` (the right-hand slope at a breakpoint).
    fn slope(&self, z: f64) -> f64;
    /// The slope that the linear part takes for this law at zero deformation.
    fn slope_at_zero(&self) -> f64 {
        self.slope(0.0)
    }
    /// The values of `z` where the slope jumps, ascending.
    fn breakpoints(&self) -> Vec<f64>;
    /// Whether the law is linear between its breakpoints.
    fn is_piecewise_linear(&self) -> bool;
    /// The impact law, for laws that act by impact rather than by force.
    fn impact(&self) -> Option<Impact> {
        None
    }
    /// The equivalent (statistically linearized) slope `E[F(z) z] / sigma^2` for a
    /// zero-mean Gaussian `z` of standard deviation `sigma`, where the law knows it
    /// in closed form (polynomial laws, by Isserlis' theorem); `None` lets the
    /// caller integrate numerically.
    fn gaussian_slope(&self, _sigma: f64) -> Option<f64> {
        None
    }
}

/// An excitation law: a deterministic time history or a stationary random process.
pub trait Excitation: Send + Sync + fmt::Debug {
    /// The registered law name (`polyharmonic`, `correlation`, `white`, `road`, ...).
    fn kind(&self) -> &str;
    /// Whether the law is a stationary random process.
    fn is_random(&self) -> bool;
    /// The value at time `t` for a deterministic law.
    fn value(&self, t: f64) -> Option<f64>;
    /// The two-sided spectral density S(omega) over (-inf, inf) of a random law.
    fn spectral_density(&self, omega: f64) -> Option<f64>;
    /// The correlation function K(tau) of a random law, where it is an ordinary function.
    fn correlation(&self, tau: f64) -> Option<f64>;
    /// A deterministic law's harmonics `(amplitude, frequency, phase)`, when it is polyharmonic.
    fn harmonics(&self) -> Option<Vec<(f64, f64, f64)>> {
        None
    }
    /// A finite-dimensional description of a random law (for state-space methods).
    fn shaping(&self) -> Option<Shaping> {
        None
    }
    /// The band `(omega_lo, omega_hi)` (rad/s) that holds practically all of a random
    /// law's variance, for realizations as polyharmonic series; `None` if it has none
    /// (white noise).
    fn band(&self) -> Option<(f64, f64)> {
        None
    }
}

/// A random law as the output of a linear filter driven by white noise
/// `w` with `K_w(tau) = intensity delta(tau)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shaping {
    /// The law is the white noise itself.
    White {
        /// `K(tau) = intensity delta(tau)` (for two-sided density S0: 2 pi S0).
        intensity: f64,
    },
    /// `y'' + a1 y' + a0 y = w`.
    SecondOrder {
        /// Damping coefficient of the filter.
        a1: f64,
        /// Stiffness coefficient of the filter.
        a0: f64,
        /// Intensity of the driving white noise.
        intensity: f64,
    },
}

/// How the model parser finds laws by name. The registry implements it.
pub trait Catalog {
    /// Build the link law `kind` from its parameter table; `None` if no such law is registered.
    fn link_law(&self, kind: &str, params: &Table<'_>) -> Option<Result<Arc<dyn Link>, ModelError>>;
    /// Build the excitation law `kind` from its parameter table; `None` if not registered.
    fn excitation_law(&self, kind: &str, params: &Table<'_>) -> Option<Result<Arc<dyn Excitation>, ModelError>>;
    /// Registered names of a kind, for error messages.
    fn names(&self, kind: MethodKind) -> Vec<String>;
}

/// The problem features on which methods are chosen: `(n, n_h, n_p)` and more.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Serialize, serde::Deserialize)]
pub struct Features {
    /// Degrees of freedom.
    pub n: usize,
    /// Excitation count.
    pub n_h: usize,
    /// Output count.
    pub n_p: usize,
    /// Links with a nonlinear characteristic.
    pub n_nonlinear: usize,
}

/// A problem a [`Solver`] solves: it names its kind and its solution type.
pub trait Problem {
    /// What a solver returns.
    type Solution;
    /// The method kind that solves it.
    const KIND: MethodKind;
    /// Features for method choice.
    fn features(&self) -> Features;
    /// Units of work the problem asks for (a transient's output samples; 1
    /// otherwise): method costs are modelled per unit, so runs of different
    /// lengths teach the same model.
    fn work(&self) -> f64 {
        1.0
    }
}

/// What a solver may use besides the problem: the chosen linear algebra
/// backend, and the registry's choice for sub-problems.
pub struct Context<'a> {
    /// Dense linear algebra, chosen by the registry for the problem's size.
    pub linalg: &'a dyn DenseLinalg,
    /// The registry's automatic choice, for methods that solve sub-problems
    /// (statistical linearization's linear steps); `None` outside an engine.
    pub inner: Option<&'a dyn Inner>,
}

impl<'a> Context<'a> {
    /// A context with a backend and no sub-problem chooser.
    pub fn new(linalg: &'a dyn DenseLinalg) -> Context<'a> {
        Context { linalg, inner: None }
    }
}

/// Solves sub-problems with the method the registry would choose automatically.
pub trait Inner: Send + Sync {
    /// Solve a stationary random problem with the applicable method predicted
    /// fastest, other than `except` (the caller, to avoid recursion).
    fn random(
        &self,
        problem: &crate::random::RandomProblem,
        except: &str,
        ctx: &Context<'_>,
    ) -> Result<crate::random::RandomSolution, AnalysisError>;
}

/// How accurate a method is: part of its selection contract (`imita selector explain`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[non_exhaustive]
pub enum Accuracy {
    /// Exact up to rounding (closed-form propagation, direct linear algebra).
    Exact,
    /// Adaptive: its own error control meets the tolerance asked.
    Adaptive,
    /// A fixed order with the user's step: it meets a tolerance only when the step is
    /// small enough (see [`Solver::meets`]).
    FixedOrder(u8),
    /// A statistical estimate with a confidence interval (Monte Carlo).
    Statistical,
    /// An approximation of known bias (equivalent linearization).
    Approximate,
    /// Not stated by the method.
    Unstated,
}

impl std::fmt::Display for Accuracy {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Accuracy::Exact => f.write_str("exact"),
            Accuracy::Adaptive => f.write_str("adaptive to the tolerance"),
            Accuracy::FixedOrder(p) => write!(f, "fixed order {p}"),
            Accuracy::Statistical => f.write_str("statistical (confidence interval)"),
            Accuracy::Approximate => f.write_str("approximate (known bias)"),
            Accuracy::Unstated => f.write_str("unstated"),
        }
    }
}

/// An analysis method of one kind.
pub trait Solver<P: Problem>: Send + Sync {
    /// The registered name.
    fn name(&self) -> &'static str;
    /// Whether the method can solve `problem`; the reason if not.
    fn supports(&self, problem: &P) -> Result<(), Unsupported>;
    /// Its accuracy class (the selection contract).
    fn accuracy(&self) -> Accuracy {
        Accuracy::Unstated
    }
    /// Whether it can meet the accuracy `problem` asks for (its tolerance) as the problem
    /// is posed: the automatic choice skips a method that cannot, with this reason; a
    /// method named by the user runs anyway. A fixed-order method estimates its error
    /// from its step here.
    fn meets(&self, problem: &P) -> Result<(), Unsupported> {
        let _ = problem;
        Ok(())
    }
    /// Whether the automatic choice may take it at all (where it supports and meets the
    /// problem). A reference or diagnostic method returns `false`: it runs only when named.
    fn automatic(&self) -> bool {
        true
    }
    /// Whether `imita train` times it (the selector's records then cover it).
    fn trained(&self) -> bool {
        true
    }
    /// Solve.
    fn solve(&self, problem: &P, ctx: &Context<'_>) -> Result<P::Solution, AnalysisError>;
}

/// A box in parameter space.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Bounds {
    /// Lower bounds.
    pub lower: Vec<f64>,
    /// Upper bounds.
    pub upper: Vec<f64>,
}

/// An extreme found by a search.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Extreme {
    /// The point.
    pub x: Vec<f64>,
    /// The objective there.
    pub f: f64,
    /// Whether it is a local minimum within the searcher's stated precision (polished, and
    /// no descent among the probes around it at the final step); `false` with `note`
    /// saying why not (a trial point standing in for an extreme not found, a check the
    /// budget cut short, descent that remained).
    #[serde(default = "converged_by_default")]
    pub converged: bool,
    /// Why it is not `converged`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
}

/// Extremes stored before the flag existed were presented as converged.
fn converged_by_default() -> bool {
    true
}

impl Extreme {
    /// A converged extreme.
    pub fn converged(x: Vec<f64>, f: f64) -> Extreme {
        Extreme { x, f, converged: true, note: None }
    }

    /// An extreme that is not (or not known to be) a local minimum, and why.
    pub fn unconverged(x: Vec<f64>, f: f64, note: impl Into<String>) -> Extreme {
        Extreme { x, f, converged: false, note: Some(note.into()) }
    }
}

/// Boxes a search works in, for plots: its current subregions and the
/// penalty boxes that isolate extremes already found.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Regions {
    /// Subregions being searched.
    pub subregions: Vec<Bounds>,
    /// Penalty boxes around the extremes found.
    pub penalties: Vec<Bounds>,
}

/// The running state of a search, driven in series by ask/tell.
///
/// The driver (not the searcher; see [`crate::search::drive`]) owns budgets,
/// parallel evaluation, observers and checkpoints; a state only proposes
/// points and learns values. Points are in the user's coordinates.
pub trait SearchState: Send {
    /// The next series of trial points; empty when the search has finished.
    fn ask(&mut self) -> Vec<Vec<f64>>;
    /// The objective values of the last series, possibly only of its first
    /// points when the budget ran out (NaN or infinite: undefined there).
    fn tell(&mut self, points: &[Vec<f64>], values: &[f64]);
    /// The distinct extremes found so far, best first.
    fn extremes(&self) -> Vec<Extreme>;
    /// The best point so far (called after every series: keep it cheap).
    fn best(&self) -> Option<Extreme> {
        self.extremes().into_iter().next()
    }
    /// The boxes it works in now (for plots).
    fn regions(&self) -> Regions {
        Regions::default()
    }
    /// The whole state as JSON, from which [`Searcher::resume`] continues exactly.
    fn checkpoint(&self) -> Result<String, AnalysisError>;
}

/// A search method (global or local) over a box.
pub trait Searcher: Send + Sync {
    /// The registered name.
    fn name(&self) -> &'static str;
    /// Start a search over `bounds` wanting `extremes` extremes; every random choice comes from `seed`.
    fn start(&self, bounds: &Bounds, extremes: usize, seed: u64) -> Result<Box<dyn SearchState>, AnalysisError>;
    /// Start again from points already evaluated (`(x, f)`, user coordinates),
    /// ranked by values that may differ from those of the search that made them
    /// (the dialog's new binding intervals). By default the history is ignored.
    fn start_from(
        &self,
        bounds: &Bounds,
        extremes: usize,
        seed: u64,
        history: &[(Vec<f64>, f64)],
    ) -> Result<Box<dyn SearchState>, AnalysisError> {
        let _ = history;
        self.start(bounds, extremes, seed)
    }
    /// Continue from a [`SearchState::checkpoint`].
    fn resume(&self, checkpoint: &str) -> Result<Box<dyn SearchState>, AnalysisError>;
    /// Change one of its settings (`imita search --set key=value`).
    fn set(&mut self, key: &str, value: f64) -> Result<(), String> {
        let _ = value;
        Err(format!("searcher {} has no setting `{key}`", self.name()))
    }
}

/// What an elementary function of identification reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reads {
    /// Only the deformation `z` (an elastic law).
    Deformation,
    /// Only the rate `z'` (a dissipative law).
    Rate,
    /// Both (not expressible as one law of the model format).
    Both,
}

/// One elementary function `phi(z, z')` of a bank.
pub trait Basis: Send + Sync + fmt::Debug {
    /// Its name with its parameter, e.g. `deadzone(z; 0.012)`.
    fn name(&self) -> String;
    /// Its value.
    fn eval(&self, z: f64, v: f64) -> f64;
    /// What it reads.
    fn reads(&self) -> Reads;
    /// Its switch point, if it has one that identification may refine.
    fn switch(&self) -> Option<f64> {
        None
    }
    /// The same function with another switch point.
    fn with_switch(&self, s: f64) -> Option<Box<dyn Basis>> {
        let _ = s;
        None
    }
    /// Arguments where it is not smooth (kinks, jumps), for tabulating it.
    fn breakpoints(&self) -> Vec<f64> {
        vec![]
    }
    /// Whether it jumps (is discontinuous) at its breakpoints.
    fn jumps(&self) -> bool {
        false
    }
}

/// A family of elementary functions (`powers`, `deadzone`, ...), registered
/// as a plugin of kind [`MethodKind::Basis`]: it spans the measured ranges
/// with its members (a grid of switch points where it has one).
pub trait BasisFamily: Send + Sync {
    /// The family's registered name.
    fn name(&self) -> &'static str;
    /// Its members for data with `max |z| = z_max` and `max |z'| = v_max`.
    fn members(&self, z_max: f64, v_max: f64) -> Vec<Box<dyn Basis>>;
}
