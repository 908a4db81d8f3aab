//! `globex`: global search by competing subregions (seed 001, section 2.1;
//! seed 000, section 2), in the unit cube.
//!
//! 1. A planned experiment (Sobol / LP-tau points) covers the region. For
//!    $m \le 8$ its response surface follows: a quadratic fitted by least
//!    squares to every planned point so far ([`crate::quad::surface_minimizer`]);
//!    its minimizer is evaluated and polished into an extreme first (a bowl
//!    under ripples, as in Rastrigin's or Griewank's function, points to its
//!    centre). Then the best $K$ points at least a subregion's half-side apart
//!    become support points, each the centre of a cubic subregion of side $s_0$.
//! 2. A series fills every subregion uniformly with $P$ trial points. From the
//!    series' points and the current supports the best $K$ (distinct) become
//!    the new supports. Each new support belongs to the old subregion whose
//!    centre is nearest among those holding it; a subregion left without a
//!    support is discarded, and around each support a new subregion forms with
//!    the side of its parent divided by
//!    $$k_{div} = \max\left(1.05,\; a^{d-1} m^{b/m}\right),$$
//!    $d$ the number of supports in the parent and $m$ the dimension, so a
//!    subregion holding several supports shrinks less.
//! 3. When every side is below the precision $\varepsilon$ the subregions have
//!    converged to a point: the best support is polished (by the quadratic
//!    model of [`crate::quad`] for $m \le 8$, handing over to `supex`'s simplex
//!    if the function proves rough to it; above $m = 8$ by the simplex), recorded
//!    as an extreme (or, if polishing slid into a known extreme's box, kept in
//!    its place when better) and isolated by a penalty box (half-side $r_p$), in which no
//!    further trial point is placed; the search restarts from fresh LP-tau
//!    points and every earlier trial point outside the penalty boxes, for the
//!    next extreme, until the number wanted is found.
//! 4. Each new best extreme is swept along the axes ([`crate::sweep`]: $L$
//!    points per axis through it, the lines' minima refined by parabolic
//!    steps); the best line point that beats it, one coordinate changed, is
//!    polished into an extreme, which is swept in turn if it is the new best.
//!    The sweep's points stay out of the archive the rounds start from (as
//!    supports they would crowd the extreme's axes). This moves the one or
//!    two coordinates a polished extreme has in a wrong basin, as on
//!    Schwefel's and Rastrigin's functions.
//!
//! 5. An extreme that would be returned (among the best wanted so far) is polished
//!    once more from a small step to the value spread `ftol` (default $10^{-13}$; the
//!    search's own polishes stop at `polish_ftol`, enough to tell basins apart) and
//!    checked by [`crate::supex::Probe`]: polls of the $2m$ points $x \pm h e_i$ from
//!    the final step $h$ = `polish_xtol`, following any descent, until a poll finds
//!    none (a converged minimum) or three polls have passed (returned with
//!    `converged: false` and the descent that remained). Trial points that stand in
//!    for extremes not yet isolated are returned flagged too, never as extremes.
//! 6. A round whose polish slides into a known extreme's penalty box started in that
//!    extreme's basin: the box grows along each axis to twice the start's distance, so
//!    the next round's subregions do not converge on the same slope again. So does a
//!    response surface's minimizer whose polish slid into a known box: the next restart's
//!    surface, fitted to nearly the same plan, would lead there again (on the seed's
//!    function it did at every restart, about 65 evaluations each).
//! 7. Once a round has slid so (the rounds have stopped finding new basins), each
//!    restart's plan points are screened by multi-level single linkage (Rinnooy Kan and
//!    Timmer): every plan point outside the penalty boxes with no better plan point or
//!    extreme within
//!    $$r = \tfrac12 \left(\sigma \frac{\ln k}{k}\right)^{1/m}$$
//!    ($k$ plan points so far, max-norm in the unit cube: a cube of side $2r$ holds
//!    $\sigma \ln k$ of them on average; $\sigma$ = `mlsl`, default 1) is polished
//!    directly from a step of $r/8$, best first, before the round's subregions compete,
//!    while fewer extremes than wanted are known or the point lies below the worst of
//!    them; where basins prove large (at least half of the rounds, starts and restarts so
//!    far ended in a known extreme's box, and a restart that does counts as a stall too),
//!    while fewer than wanted plus `extra_rounds` are known or the point lies below the
//!    worst of those (on Hartmann's 6-D function a round and a restart can both end in the
//!    basin of -3.20, and a plan point above it leads to -3.32), as long as such starts have
//!    taken no more evaluations than every other mechanism together (on a unimodal function
//!    every search ends in the one basin too, and the deep polishes need the budget; BIPOP
//!    balances its two regimes so). The rounds rank supports by value, so a basin that
//!    lies above the slopes of larger ones (the six-hump camel's two minima at 2.104) is
//!    never their support; a plan point that falls into it is. Extremes found so come on
//!    top of the rounds' quota.
//! 8. From the second round on that slides into a known box (and again at each later
//!    one), the best extreme is polished once more by the simplex, from a step of
//!    $10^{-3}$ down to `final_xtol` ($10^{-12}$), at most `deep_polish_per_dim`
//!    evaluations per dimension each time, then probed: the search's own polishes stop
//!    at `polish_xtol`, which in a valley of condition $10^6$ leaves the value $10^{-4}$
//!    above the minimum, and the quadratic model cannot go much further (its fit loses
//!    its digits where values differ by their rounding).
//!
//! 9. The rounds' subregions and polishes work near the axes and at the scale of one
//!    basin; on a rotated field of ripples (Rastrigin's, Schaffer's F7 turned off the
//!    axes) each round isolates one more local minimum. So the search also restarts an
//!    evolution strategy ([`crate::cma`], IPOP-CMA-ES's restarts: from a uniform point of
//!    the cube with step `evolve_sigma`, the population $4 + \lfloor 3 \ln m \rfloor$ doubled
//!    at each restart, at most `evolve` restarts), whose metric is learned from its points
//!    and whose population averages the ripples away. Each mechanism is tried once (with
//!    one extreme wanted the first restart follows the first round), then the one that paid
//!    goes on: after a round whose extreme is not the best, a restart; after
//!    a restart whose extreme is the best (new, or better than its box's), another. With several
//!    wanted the rounds and single-linkage starts isolate them (a restart converges into
//!    the best basin), so the restarts wait for the rounds to end. A restart's extreme is
//!    checked and recorded like a round's, on top of the rounds' quota; one that would be
//!    returned is its own final polish: the strategy, stopped at a tenth of `polish_xtol`,
//!    goes on to `evolve_xtol` and `evolve_ftol` before the probes (the simplex stalls on a
//!    cusp such as Schaffer's F7, whose value grows as the distance to the minimum, where
//!    the population does not).
//!
//! Spare budget buys safety: the search goes on for `extra_rounds` more
//! extremes than wanted and returns the best of all it isolated. No point is
//! evaluated twice: one asked again (a simplex vertex clamped onto a bound, a
//! model's design point) is answered from the record of evaluated points.
//!
//! Defaults ($K = \mathrm{clamp}(3m, 6, 24)$, $P = 5$ for $m \le 2$ else 4, $a = 0.9$, $b = 1.5$, $s_0 = 0.45$,
//! $\varepsilon = 3 \cdot 10^{-2}$, $r_p = 0.07$, 24 initial points and 8 per restart
//! per dimension, 16 extra rounds, $L = 24$ sweep points per axis, 9 restarts of the evolution strategy from a
//! step of 0.25 (IPOP-CMA-ES's usual settings, not tuned here); polishing stops when the simplex is below
//! $10^{-6}$ of the box or its values spread less than $10^{-7} (1 + |f|)$,
//! at most 250 evaluations per dimension, 25 for the response surface's
//! minimizer) were chosen by `imita bench-search` over the whole catalogue
//! (README "Global search" gives the measured effect of each step);
//! all are settable (`imita search --set a=0.8`).

use imita_core::{AnalysisError, Bounds, Extreme, Regions, SearchState, Searcher};
use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

use serde::{Deserialize, Serialize};

use crate::cma::{default_population, Cma};
use crate::quad::Quad;
use crate::space::{dist, distinct_of, from_json, key, to_json, ShiftedSobol, Space, Stream};
use crate::supex::{Compass, Probe, Simplex, SupexParams};
use crate::sweep::{Sweep, SweepParams};

/// How far a penalty box grows over the start of a polish that slid into it, in
/// multiples of the start's distance.
const GROWTH: f64 = 2.0;
/// Polls of the probes that check an extreme: beyond them a point that still descends
/// is returned flagged as not converged.
const PROBE_POLLS: usize = 3;
/// Why an extreme from an earlier version's checkpoint is not flagged converged.
const UNCHECKED: &str = "found by an earlier version: not checked by probes";
/// The first step (unit cube) of the final polish of an extreme.
const FINAL_STEP: f64 = 1e-3;
/// Line minima refined per axis in a coordinate sweep.
const SWEEP_BRACKETS: usize = 4;
/// Refinement rounds of a coordinate sweep.
const SWEEP_ROUNDS: usize = 6;

/// Settings of Globex.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GlobexParams {
    /// Subregions (support points) K; 0: by dimension, `clamp(3 m, 6, 24)`.
    pub subregions: usize,
    /// Trial points per subregion and series P; 0: by dimension, 5 for m <= 2, else 4.
    pub points: usize,
    /// Contraction constant a (< 1: several supports shrink a subregion less).
    pub a: f64,
    /// Contraction constant b.
    pub b: f64,
    /// Initial side of a subregion (unit cube).
    pub side: f64,
    /// Precision: sides below it have converged.
    pub precision: f64,
    /// Half-side of the penalty box around each extreme (unit cube).
    pub penalty: f64,
    /// Initial LP-tau points per dimension (0: 24).
    pub initial_per_dim: usize,
    /// LP-tau points per dimension at each restart (0: 8).
    pub restart_per_dim: usize,
    /// Series cap per extreme.
    pub max_series: usize,
    /// Polishing budget per extreme, per dimension.
    pub polish_per_dim: usize,
    /// Simplex size at which polishing stops (unit cube).
    pub polish_xtol: f64,
    /// Least distance between support points (unit cube, max-norm): each
    /// subregion holds its own neighbourhood, so several basins converge at once.
    pub separation: f64,
    /// How fast the separation shrinks with the widest subregion: `sep = separation (side / s0)^decay`.
    pub niche_decay: f64,
    /// Converged supports polished into extremes per round.
    pub polish_per_round: usize,
    /// Rounds beyond the extremes wanted (each isolates one more extreme); the
    /// best `extremes` of all found are returned, so spare budget buys safety.
    pub extra_rounds: usize,
    /// The polisher: 0 automatic (the quadratic model for m <= 8, else
    /// Nelder-Mead), 1 compass search (2m points per series: parallel, for
    /// costly objectives on many ranks), 2 the quadratic model ([`crate::quad`]:
    /// design batches of (m+1)(m+2)/2 - 1 points, then two per series), 3 Nelder-Mead
    /// (one or two points per series).
    #[serde(default)]
    pub polisher: usize,
    /// Relative spread of the simplex's values at which polishing stops.
    #[serde(default = "polish_ftol")]
    pub polish_ftol: f64,
    /// The response surface: every round's planned experiment is followed by
    /// a quadratic fitted to all planned points so far, whose minimizer is
    /// polished into an extreme before the subregions compete. 0 automatic
    /// (on for m <= 8, where the quadratic's (m+1)(m+2)/2 terms are few
    /// against the plan), 1 on, 2 off.
    #[serde(default)]
    pub surface: usize,
    /// Polishing budget of the response surface's minimizer, per dimension.
    #[serde(default = "surface_polish_per_dim")]
    pub surface_polish_per_dim: usize,
    /// Points per axis of the coordinate sweep ([`crate::sweep`]) through
    /// every new best extreme, whose best improving line point is polished
    /// into an extreme; 0: no sweeps.
    #[serde(default = "sweep_points")]
    pub sweep: usize,
    /// The relative value spread to which an extreme that would be returned is polished
    /// once more before the probes check it (the search's own polishes stop at
    /// `polish_ftol`, looser: they only need to tell basins apart).
    #[serde(default = "final_ftol")]
    pub ftol: f64,
    /// The step (unit cube) at which the deep polish of the best extreme stops (step 8 of
    /// the module's documentation), far below `polish_xtol`, so that the value spread
    /// `ftol` decides: in a valley of condition $10^6$ a step of $10^{-6}$ leaves the value
    /// $10^{-4}$ above the minimum (COCO's targets go to $10^{-8}$).
    #[serde(default = "final_xtol")]
    pub final_xtol: f64,
    /// The budget of that deep polish, per dimension (it only refines an extreme already
    /// found, so it must not eat the budget the rounds need to find the others).
    #[serde(default = "deep_polish_per_dim")]
    pub deep_polish_per_dim: usize,
    /// Multi-level single linkage (Rinnooy Kan and Timmer) from the planned experiments'
    /// points at each restart: every plan point outside the penalty boxes with no better
    /// plan point or extreme within the critical distance
    /// $r = \tfrac12 (\sigma \ln k / k)^{1/m}$ ($k$ plan points; max-norm in the unit cube,
    /// so that a cube of side $2r$ holds $\sigma \ln k$ of them on average) is polished
    /// directly (first step $r/8$), best first, before the round's subregions; this setting
    /// is $\sigma$ (0: none). A basin too small or too high for the rounds' value-ranked
    /// supports is found once a plan point falls into it.
    #[serde(default)]
    pub mlsl: f64,
    /// Restarts of an evolution strategy ([`crate::cma`], step 9 of the module's
    /// documentation): with one extreme wanted, after the first round, after a round whose
    /// extreme is not the best and after a restart whose extreme is; with several, once the
    /// rounds have ended. Each restart doubles the population, as IPOP-CMA-ES does (0: none,
    /// the search ends with its rounds).
    #[serde(default = "evolve")]
    pub evolve: usize,
    /// The first restart's population (0: $4 + \lfloor 3 \ln m \rfloor$).
    #[serde(default)]
    pub evolve_population: usize,
    /// The restarts' initial step (unit cube).
    #[serde(default = "evolve_sigma")]
    pub evolve_sigma: f64,
    /// The step (unit cube) and the relative value spread down to which a restart whose
    /// extreme would be returned goes on, as its own final polish (the restarts stop at a
    /// tenth of `polish_xtol` otherwise). Measured (COCO's bbob at d = 2-10 against the
    /// moved catalogue at a budget of 2500 m): at $10^{-12}$ / $10^{-13}$ the restarts'
    /// extra generations cost Schaffer's F7 at m = 4 five runs of 50, at $10^{-8}$ /
    /// $10^{-10}$ COCO's multimodal functions miss their $10^{-8}$ targets again.
    #[serde(default = "evolve_xtol")]
    pub evolve_xtol: f64,
    /// See `evolve_xtol`.
    #[serde(default = "evolve_ftol")]
    pub evolve_ftol: f64,
}

fn evolve_xtol() -> f64 {
    1e-9
}

fn evolve_ftol() -> f64 {
    1e-11
}

fn evolve() -> usize {
    9
}

fn evolve_sigma() -> f64 {
    0.25
}

fn final_ftol() -> f64 {
    1e-13
}

fn final_xtol() -> f64 {
    1e-12
}

fn deep_polish_per_dim() -> usize {
    100
}

fn sweep_points() -> usize {
    24
}

fn surface_polish_per_dim() -> usize {
    25
}

fn polish_ftol() -> f64 {
    1e-7
}

/// The largest dimension for which the automatic settings use quadratic
/// models (the polisher and the response surface; a fit costs of the order of
/// m^6, and needs (m+1)(m+2)/2 points; above it the simplex polishes and no
/// response surface is fitted).
pub const QUAD_MAX_DIM: usize = 8;

impl GlobexParams {
    /// The settings for `m` arguments, the automatic ones resolved.
    pub fn resolved(mut self, m: usize) -> GlobexParams {
        if self.subregions == 0 {
            self.subregions = (3 * m).clamp(6, 24);
        }
        if self.points == 0 {
            self.points = if m <= 2 { 5 } else { 4 };
        }
        if self.polisher == 0 {
            self.polisher = if m <= QUAD_MAX_DIM { 2 } else { 3 };
        }
        if self.surface == 0 {
            self.surface = if m <= QUAD_MAX_DIM { 1 } else { 2 };
        }
        self
    }

    /// The polishing simplex's settings for a first edge `step`.
    fn simplex(&self, step: f64) -> SupexParams {
        SupexParams { step, restarts: 1, xtol: self.polish_xtol, ftol: self.polish_ftol }
    }
}

impl crate::space::Settings for GlobexParams {
    fn check(&self) -> Result<(), String> {
        use crate::space::in_range;
        let whole = |k: &str, v: usize, lo: usize, hi: usize| in_range(k, v as f64, lo as f64, false, hi as f64);
        // 0 is "automatic" where the docs say so
        whole("subregions", self.subregions, 0, 10_000)?;
        if self.subregions == 1 {
            return Err(
                "setting `subregions` must be 0 (automatic) or at least 2: one subregion has nothing to compete with"
                    .into(),
            );
        }
        whole("points", self.points, 0, 10_000)?;
        in_range("a", self.a, 0.0, true, 10.0)?;
        in_range("b", self.b, 0.0, true, 10.0)?;
        in_range("side", self.side, 0.0, true, 1.0)?;
        in_range("precision", self.precision, 0.0, true, 1.0)?;
        in_range("penalty", self.penalty, 0.0, false, 0.5)?;
        whole("initial_per_dim", self.initial_per_dim, 0, 1_000_000)?;
        whole("restart_per_dim", self.restart_per_dim, 0, 1_000_000)?;
        whole("max_series", self.max_series, 1, 1_000_000)?;
        whole("polish_per_dim", self.polish_per_dim, 0, 1_000_000)?;
        in_range("polish_xtol", self.polish_xtol, 0.0, true, 1.0)?;
        in_range("separation", self.separation, 0.0, false, 1.0)?;
        in_range("niche_decay", self.niche_decay, 0.0, false, 10.0)?;
        whole("polish_per_round", self.polish_per_round, 1, 10_000)?;
        whole("extra_rounds", self.extra_rounds, 0, 100_000)?;
        whole("polisher", self.polisher, 0, 3)?;
        in_range("polish_ftol", self.polish_ftol, 0.0, false, 1.0)?;
        whole("surface", self.surface, 0, 2)?;
        whole("surface_polish_per_dim", self.surface_polish_per_dim, 0, 1_000_000)?;
        whole("sweep", self.sweep, 0, 100_000)?;
        in_range("ftol", self.ftol, 0.0, false, 1.0)?;
        in_range("final_xtol", self.final_xtol, 0.0, false, 1.0)?;
        whole("deep_polish_per_dim", self.deep_polish_per_dim, 0, 1_000_000)?;
        in_range("mlsl", self.mlsl, 0.0, false, 10.0)?;
        whole("evolve", self.evolve, 0, 30)?;
        whole("evolve_population", self.evolve_population, 0, 1_000_000)?;
        in_range("evolve_sigma", self.evolve_sigma, 0.0, true, 1.0)?;
        in_range("evolve_xtol", self.evolve_xtol, 0.0, false, 1.0)?;
        in_range("evolve_ftol", self.evolve_ftol, 0.0, false, 1.0)?;
        if self.sweep == 1 {
            return Err("setting `sweep` must be 0 (no sweeps) or at least 2 points per axis".into());
        }
        Ok(())
    }
}

impl Default for GlobexParams {
    fn default() -> Self {
        GlobexParams {
            subregions: 0,
            points: 0,
            a: 0.9,
            b: 1.5,
            side: 0.45,
            precision: 3e-2,
            penalty: 0.07,
            initial_per_dim: 24,
            restart_per_dim: 8,
            max_series: 60,
            polish_per_dim: 250,
            polish_xtol: 1e-6,
            separation: 0.0,
            niche_decay: 1.0,
            polish_per_round: 1,
            extra_rounds: 16,
            polisher: 0,
            polish_ftol: 1e-7,
            surface: 0,
            surface_polish_per_dim: 25,
            sweep: 24,
            ftol: 1e-13,
            final_xtol: 1e-12,
            deep_polish_per_dim: 100,
            mlsl: 1.0,
            evolve: evolve(),
            evolve_population: 0,
            evolve_sigma: evolve_sigma(),
            evolve_xtol: evolve_xtol(),
            evolve_ftol: evolve_ftol(),
        }
    }
}

#[derive(Debug, Clone, Serialize, Deserialize)]
struct Sub {
    centre: Vec<f64>,
    f: f64,
    side: f64,
}

/// The local method that polishes a converged support.
#[derive(Debug, Clone, Serialize, Deserialize)]
enum Polisher {
    /// Nelder-Mead (one or two points per series).
    Simplex(Simplex),
    /// Compass search (2m points per series: parallel).
    Compass(Compass),
    /// Quadratic-model trust region (two points per series, design batches between).
    Quad(Quad),
    /// An evolution strategy (one generation per series): the restarts of step 9.
    Cma(Cma),
}

impl Polisher {
    /// Whether a quadratic model finds the function rough ([`Quad::rough`]).
    fn rough(&self) -> bool {
        matches!(self, Polisher::Quad(q) if q.rough())
    }

    /// An evolution strategy's stopping tolerances tightened ([`Cma::tighten`]): whether it
    /// goes on; a local polisher never does.
    fn tighten(&mut self, xtol: f64, ftol: f64) -> bool {
        match self {
            Polisher::Cma(c) => c.tighten(xtol, ftol),
            _ => false,
        }
    }

    /// A quadratic model on a function rough at its scale hands over to the simplex.
    fn settle(&mut self, params: SupexParams) {
        if let Polisher::Quad(q) = self {
            if q.rough() {
                let (x, f) = q.best().map(|(x, f)| (x.to_vec(), f)).expect("a point");
                *self = Polisher::Simplex(Simplex::new(x, f, params));
            }
        }
    }

    fn ask(&mut self) -> Vec<Vec<f64>> {
        match self {
            Polisher::Simplex(s) => s.ask(),
            Polisher::Compass(c) => c.ask(),
            Polisher::Quad(q) => q.ask(),
            Polisher::Cma(c) => c.ask(),
        }
    }
    fn tell(&mut self, points: &[Vec<f64>], values: &[f64]) {
        match self {
            Polisher::Simplex(s) => s.tell(points, values),
            Polisher::Compass(c) => c.tell(points, values),
            Polisher::Quad(q) => q.tell(points, values),
            Polisher::Cma(c) => c.tell(points, values),
        }
    }
    fn best(&self) -> Option<(&[f64], f64)> {
        match self {
            Polisher::Simplex(s) => s.best(),
            Polisher::Compass(c) => c.best(),
            Polisher::Quad(q) => q.best(),
            Polisher::Cma(c) => c.best(),
        }
    }
}

/// What a polish is for.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
enum Purpose {
    /// A round's converged support.
    Round,
    /// The response surface's minimizer (capped, abandoned when the surface misleads).
    Surface,
    /// A coordinate sweep's best line point.
    Sweep,
    /// The final polish of an extreme that would be returned (to `ftol`).
    Refine,
    /// The deep polish of the best extreme once the rounds stall (to `final_xtol`,
    /// at most `deep_polish_per_dim` evaluations per dimension).
    Deep,
    /// A plan point isolated by the single-linkage rule ([`GlobexParams::mlsl`]).
    Start,
    /// A restart of the evolution strategy ([`GlobexParams::evolve`]).
    Evolve,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
enum Phase {
    /// Waiting for planned-experiment points.
    Plan,
    /// Waiting for the response surface's minimizer.
    Surface(Vec<f64>),
    /// Competing subregions.
    Series { subs: Vec<Sub>, count: usize },
    /// Polishing the converged supports, best first (the rest wait in `queue`).
    Polish {
        simplex: Box<Polisher>,
        evals: usize,
        queue: Vec<Sub>,
        purpose: Purpose,
        /// Where the polish started.
        #[serde(default)]
        start: Vec<f64>,
        /// A final polish's own purpose, resumed after it.
        #[serde(default)]
        then: Option<Purpose>,
    },
    /// Checking that a polished point is a local minimum (probes around it).
    Verify { probe: Box<Probe>, queue: Vec<Sub>, purpose: Purpose, start: Vec<f64> },
    /// Sweeping the axes through the best extreme.
    Sweep(Box<Sweep>),
    /// Finished.
    Done,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
struct GlobexState {
    params: GlobexParams,
    space: Space,
    wanted: usize,
    rng: Stream,
    /// The plan's LP-tau points.
    sobol: ShiftedSobol,
    /// Every trial point (unit cube) and value.
    archive: Vec<(Vec<f64>, f64)>,
    /// The best trial point so far.
    #[serde(default)]
    best: Option<(Vec<f64>, f64)>,
    /// The planned experiments' points (uniform over the region): the response surface's data.
    #[serde(default)]
    plan: Vec<(Vec<f64>, f64)>,
    /// The competing subregions start once the polishing under way ends.
    #[serde(default)]
    series_after_polish: bool,
    /// A round has just slid into a known box: the best extreme's deep polish is due
    /// (see [`GlobexState::chain_end`]).
    #[serde(default)]
    deep_due: bool,
    /// Rounds slid into known boxes since the last new basin.
    #[serde(default)]
    stalls: usize,
    /// The extremes swept through.
    #[serde(default)]
    swept: Vec<Vec<f64>>,
    /// The plan points polished from by the single-linkage rule.
    #[serde(default)]
    started: Vec<Vec<f64>>,
    /// A restart's plan has been evaluated and its single-linkage start not taken yet.
    #[serde(default)]
    linkage_due: bool,
    /// Extremes of `found` isolated from single-linkage starts.
    #[serde(default)]
    linked: usize,
    /// Extremes of `found` isolated by the evolution strategy's restarts.
    #[serde(default)]
    evolved: usize,
    /// The evolution strategy's restarts so far.
    #[serde(default)]
    evolutions: usize,
    /// A restart of the evolution strategy is due (step 9: the first round has ended, a
    /// round has not paid, or a restart has).
    #[serde(default)]
    evolve_due: bool,
    /// The last round's polish slid into a known extreme's box: the rounds are not finding
    /// new basins, and the single-linkage starts are due.
    #[serde(default)]
    stalled: bool,
    /// Local searches recorded (rounds, single-linkage starts, restarts of the evolution
    /// strategy), and how many of them ended in a known extreme's box: the evidence of
    /// large basins that lets single-linkage starts above the best extreme go on.
    #[serde(default)]
    searches: (usize, usize),
    /// Evaluations spent by single-linkage starts above the best extremes wanted (which
    /// may take at most as many as every other mechanism together), and where the
    /// evaluation count stood when the one under way began.
    #[serde(default)]
    beyond: (usize, Option<usize>),
    found: Vec<(Vec<f64>, f64)>,
    /// Why each extreme of `found` is not a converged minimum (`None`: it is; an extreme
    /// without an entry, from an earlier version's checkpoint, was not checked).
    #[serde(default)]
    notes: Vec<Option<String>>,
    /// Each extreme's penalty box, as how far it reaches below and above the extreme
    /// along each axis (unit cube; an extreme without an entry has the cube of half-side
    /// `penalty`). A box grows over the start of a round's polish that slid into it: the
    /// start lay in its basin.
    #[serde(default)]
    reach: Vec<Vec<[f64; 2]>>,
    phase: Phase,
    /// The coordinate sweeps' points (kept out of the archive).
    #[serde(default)]
    lines: Vec<(Vec<f64>, f64)>,
    /// The last batch, and the values of its points already evaluated.
    asked: Vec<Vec<f64>>,
    #[serde(default)]
    known: Vec<Option<f64>>,
    /// Every point evaluated (archive and lines), by the bits of its user
    /// coordinates (what the objective sees); rebuilt after a resume.
    #[serde(skip)]
    index: Evaluated,
}

/// The points evaluated so far, looked up by their exact coordinates: a
/// polisher that asks a point again (a simplex vertex clamped onto a bound, a
/// model's design point) is answered from here, not evaluated twice.
#[derive(Debug, Clone, Default)]
struct Evaluated {
    values: HashMap<Vec<u64>, f64, BuildHasherDefault<Mix>>,
    /// Entries of the archive and of the lines already indexed.
    counts: (usize, usize),
}

/// A fast hash of coordinate bits (a multiply-rotate mix; the keys are
/// compared whole, so a collision costs a comparison, never a wrong value).
#[derive(Debug, Default)]
struct Mix(u64);

impl Hasher for Mix {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        let mut chunks = bytes.chunks_exact(8);
        for c in &mut chunks {
            self.write_u64(u64::from_le_bytes(c.try_into().expect("8 bytes")));
        }
        for b in chunks.remainder() {
            self.write_u64(u64::from(*b));
        }
    }
    fn write_u64(&mut self, x: u64) {
        self.0 = (self.0.rotate_left(5) ^ x).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }
    fn write_usize(&mut self, x: usize) {
        self.write_u64(x as u64);
    }
}

fn bits(x: &[f64]) -> Vec<u64> {
    x.iter().map(|v| v.to_bits()).collect()
}

/// The penalty box holding `u` among the extremes `found` (boxes `reach`, else cubes of
/// half-side `penalty`), if any.
fn box_of(found: &[(Vec<f64>, f64)], reach: &[Vec<[f64; 2]>], penalty: f64, u: &[f64]) -> Option<usize> {
    found.iter().enumerate().position(|(i, (c, _))| match reach.get(i) {
        Some(reach) => c.iter().zip(u).zip(reach).all(|((c, u), [lo, hi])| u - c <= *hi && c - u <= *lo),
        None => dist(c, u) <= penalty,
    })
}

/// [`GlobexState::returned`] on the state's parts.
fn returned(
    found: &[(Vec<f64>, f64)],
    reach: &[Vec<[f64; 2]>],
    penalty: f64,
    wanted: usize,
    u: &[f64],
    f: f64,
) -> bool {
    let own = box_of(found, reach, penalty, u);
    let discarded = own.is_some_and(|i| !(f < found[i].1)) || !f.is_finite();
    let better = found.iter().enumerate().filter(|(i, (_, g))| Some(*i) != own && key(*g) < key(f)).count();
    !discarded && better < wanted.max(1)
}

impl GlobexState {
    /// Index the archive's and the lines' entries added since the last look.
    fn refresh_index(&mut self) {
        let (a, l) = self.index.counts;
        for (u, f) in self.archive[a..].iter().chain(&self.lines[l..]) {
            self.index.values.entry(bits(&self.space.user(u))).or_insert(*f);
        }
        self.index.counts = (self.archive.len(), self.lines.len());
    }

    /// The penalty box holding `u`, if any.
    fn box_of(&self, u: &[f64]) -> Option<usize> {
        box_of(&self.found, &self.reach, self.params.penalty, u)
    }

    /// Grow extreme `i`'s box over `start`, a point whose polish slid into it: along each
    /// axis to twice the start's distance (the basin reaches at least that far; the next
    /// round's subregions would otherwise converge on the same slope, just outside).
    fn grow(&mut self, i: usize, start: &[f64]) {
        let r = self.params.penalty;
        while self.reach.len() < self.found.len() {
            self.reach.push(vec![[r, r]; self.space.dim()]);
        }
        let c = &self.found[i].0;
        for ((s, c), [lo, hi]) in start.iter().zip(c).zip(self.reach[i].iter_mut()) {
            let d = s - c;
            if d > 0.0 {
                *hi = hi.max(GROWTH * d).min(1.0);
            } else {
                *lo = lo.max(-GROWTH * d).min(1.0);
            }
        }
    }

    fn in_penalty(&self, u: &[f64]) -> bool {
        self.box_of(u).is_some()
    }

    /// A uniform point of the subregion, outside the penalty boxes (a few tries).
    fn sample(&mut self, c: &[f64], side: f64) -> Vec<f64> {
        let mut u = Vec::new();
        for _ in 0..20 {
            u = c.iter().map(|ci| (ci + side * (self.rng.uniform() - 0.5)).clamp(0.0, 1.0)).collect();
            if !self.in_penalty(&u) {
                break;
            }
        }
        u
    }

    fn plan_count(&self) -> usize {
        let m = self.space.dim();
        let per = if self.found.is_empty() {
            if self.params.initial_per_dim == 0 {
                24
            } else {
                self.params.initial_per_dim
            }
        } else if self.params.restart_per_dim == 0 {
            8
        } else {
            self.params.restart_per_dim
        };
        per * m
    }

    /// Supports for a new round: the best distinct archive points outside the penalty boxes.
    fn seed_subregions(&mut self) -> Vec<Sub> {
        let zone = 2.0 * self.params.penalty;
        let cands: Vec<(Vec<f64>, f64)> = self
            .archive
            .iter()
            .filter(|(u, f)| f.is_finite() && !self.in_penalty(u) && self.found.iter().all(|(c, _)| dist(c, u) > zone))
            .cloned()
            .collect();
        let mut idx: Vec<usize> = (0..cands.len()).collect();
        idx.sort_by(|&a, &b| cands[a].1.total_cmp(&cands[b].1));
        let mut subs: Vec<Sub> = Vec::new();
        for i in idx {
            if subs.len() == self.params.subregions {
                break;
            }
            if subs.iter().all(|s| dist(&s.centre, &cands[i].0) >= 0.5 * self.params.side) {
                subs.push(Sub { centre: cands[i].0.clone(), f: cands[i].1, side: self.params.side });
            }
        }
        subs
    }

    fn after_plan(&mut self) -> Phase {
        let due = std::mem::take(&mut self.linkage_due);
        if let Some((start, beyond)) = self.single_linkage_start().filter(|_| due) {
            self.started.push(start.centre.clone());
            self.beyond.1 = beyond.then(|| self.evaluated());
            // every isolated plan point is polished from before the round's subregions
            self.linkage_due = true;
            self.series_after_polish = true;
            self.polish_next(vec![start], Purpose::Start);
            return std::mem::replace(&mut self.phase, Phase::Done);
        }
        let subs = self.seed_subregions();
        if subs.is_empty() {
            Phase::Plan
        } else {
            Phase::Series { subs, count: 0 }
        }
    }

    /// The single-linkage start of a restart ([`GlobexParams::mlsl`]): the best plan point
    /// outside the penalty boxes, not started from yet, with no better plan point within
    /// the critical distance, and, once `wanted` extremes are known, better than the worst
    /// of them (of the best `wanted + extra_rounds` where basins prove large); none while
    /// the rounds find new extremes (until one slides into a known extreme's box), or with
    /// `mlsl = 0`. With it, whether it lies above the best `wanted` (its evaluations count
    /// against the budget balance).
    fn single_linkage_start(&self) -> Option<(Sub, bool)> {
        let k = self.plan.len();
        if self.params.mlsl <= 0.0 || !self.stalled || k < 2 || self.isolated() >= self.rounds() {
            return None;
        }
        let m = self.space.dim() as f64;
        let kf = k as f64;
        let r = 0.5 * (self.params.mlsl * kf.ln() / kf).powf(1.0 / m);
        // once as many extremes as wanted are known, a start from a plan point above the
        // worst of them changes the answer only if its basin reaches below them: worth its
        // polish where basins are large, as where at least half of the local searches so far
        // ended in a basin already known (on a field of small ripples nearly every search
        // finds a new, worse one, and the evolution strategy's restarts pay instead); else
        // only a start below the worst of them is taken. Such starts take at most as many
        // evaluations as every other mechanism together, as BIPOP balances its two regimes:
        // on a unimodal function every search ends in the one basin too
        let (searches, repeats) = self.searches;
        let large = searches >= 2 && 2 * repeats >= searches && 2 * self.beyond.0 <= self.evaluated();
        let mut known: Vec<f64> = self.found.iter().map(|(_, f)| key(*f)).collect();
        known.sort_by(f64::total_cmp);
        let strict = known.get(self.wanted - 1).copied().unwrap_or(f64::INFINITY);
        let quota = if large { self.rounds() } else { self.wanted };
        let bar = known.get(quota - 1).copied().unwrap_or(f64::INFINITY);
        let mut order: Vec<usize> = (0..k).filter(|&i| self.plan[i].1.is_finite()).collect();
        order.sort_by(|&a, &b| self.plan[a].1.total_cmp(&self.plan[b].1));
        for (rank, &i) in order.iter().enumerate() {
            let (u, f) = &self.plan[i];
            if !(key(*f) < bar) {
                break;
            }
            if self.in_penalty(u) || self.started.iter().any(|s| s == u) {
                continue;
            }
            if order[..rank].iter().any(|&j| dist(&self.plan[j].0, u) < r)
                || self.found.iter().any(|(c, g)| *g < *f && dist(c, u) < r)
            {
                continue;
            }
            return Some((Sub { centre: u.clone(), f: *f, side: 0.125 * r }, !(key(*f) < strict)));
        }
        None
    }

    /// Points evaluated so far (the archive and the sweeps' lines).
    fn evaluated(&self) -> usize {
        self.archive.len() + self.lines.len()
    }

    /// The extremes isolated by the rounds, the response surface and the sweeps (those
    /// of the single-linkage starts come on top: the quota of [`Self::rounds`] is theirs).
    fn isolated(&self) -> usize {
        self.found.len().saturating_sub(self.linked + self.evolved)
    }

    /// Every subregion has converged: polish the best supports, as many as extremes are still wanted.
    fn rounds(&self) -> usize {
        self.wanted + self.params.extra_rounds
    }

    fn converge(&mut self, subs: &[Sub]) {
        let mut queue: Vec<Sub> = subs.iter().filter(|s| s.f.is_finite()).cloned().collect();
        queue.sort_by(|a, b| b.f.total_cmp(&a.f)); // best last, popped first
        let keep = self.params.polish_per_round.min(self.rounds().saturating_sub(self.isolated())).max(1);
        let skip = queue.len().saturating_sub(keep);
        queue.drain(..skip);
        self.polish_next(queue, Purpose::Round);
    }

    /// The polisher the settings choose, from unit point `centre` of value `f` with first
    /// step `step`, stopping at a value spread of `ftol` (or a step of `polish_xtol`).
    fn polisher(&self, centre: &[f64], f: f64, step: f64, ftol: f64) -> Box<Polisher> {
        let xtol = self.params.polish_xtol;
        Box::new(match self.params.polisher {
            1 => Polisher::Compass(Compass::new(centre.to_vec(), f, step, xtol)),
            2 => {
                let near: Vec<(Vec<f64>, f64)> =
                    self.archive.iter().filter(|(u, _)| dist(u, centre) <= 2.0 * step).cloned().collect();
                Polisher::Quad(Quad::new(centre.to_vec(), f, step, xtol, ftol, near))
            }
            _ => Polisher::Simplex(Simplex::new(centre.to_vec(), f, SupexParams { ftol, ..self.params.simplex(step) })),
        })
    }

    fn polish_next(&mut self, mut queue: Vec<Sub>, purpose: Purpose) {
        match queue.pop() {
            Some(best) => {
                let step =
                    if purpose == Purpose::Start { best.side } else { (4.0 * self.params.precision).max(best.side) };
                let simplex = self.polisher(&best.centre, best.f, step, self.params.polish_ftol);
                self.phase =
                    Phase::Polish { simplex, evals: 0, queue, purpose, start: best.centre.clone(), then: None };
            }
            None => self.chain_end(),
        }
    }

    /// The polishing under way has ended: sweep the axes through a new best
    /// extreme, else go on with the round's subregions or the next round.
    fn chain_end(&mut self) {
        let best = self.found.iter().min_by(|a, b| key(a.1).total_cmp(&key(b.1))).cloned();
        // each time a round slides into a known box (the rounds are not finding new basins),
        // the best extreme is polished once more, deeply: by the simplex down to a step of
        // `final_xtol`, at most `deep_polish_per_dim` evaluations each time (the quadratic
        // model's fit loses its digits at such steps, where values differ by their rounding;
        // on COCO's conditioned valleys it stalled 1e-6 above the minimum), then probed
        if let Some((u, f)) =
            best.as_ref().filter(|_| self.deep_due && self.params.final_xtol < self.params.polish_xtol)
        {
            self.deep_due = false;
            let (ftol, xtol) = (self.params.ftol, self.params.final_xtol);
            let params = SupexParams { ftol, xtol, ..self.params.simplex(FINAL_STEP) };
            let simplex = Box::new(Polisher::Simplex(Simplex::new(u.clone(), *f, params)));
            self.phase = Phase::Polish {
                simplex,
                evals: 0,
                queue: vec![],
                purpose: Purpose::Deep,
                start: vec![],
                then: Some(Purpose::Deep),
            };
            return;
        }
        match best {
            // once per extreme: a re-polished extreme has moved within its box
            Some((u, f)) if self.params.sweep > 0 && self.swept.iter().all(|s| dist(s, &u) > self.params.penalty) => {
                self.swept.push(u.clone());
                let params = SweepParams {
                    points: self.params.sweep,
                    brackets: SWEEP_BRACKETS,
                    rounds: SWEEP_ROUNDS,
                    exclude: self.params.penalty,
                };
                self.phase = Phase::Sweep(Box::new(Sweep::new(u, f, params, &mut self.rng)));
            }
            _ if self.series_after_polish => {
                self.series_after_polish = false;
                self.phase = self.after_plan();
            }
            _ if (self.evolve_due || self.isolated() >= self.rounds()) && self.evolutions < self.params.evolve => {
                self.evolve_due = false;
                self.evolve();
            }
            _ => self.phase = if self.isolated() >= self.rounds() { Phase::Done } else { Phase::Plan },
        }
    }

    /// A restart of the evolution strategy (step 9): from a uniform point of the cube,
    /// with the population doubled at each restart.
    fn evolve(&mut self) {
        let m = self.space.dim();
        let base =
            if self.params.evolve_population == 0 { default_population(m) } else { self.params.evolve_population };
        // a population of at most 2^16 (a generation is one batch, held in memory)
        let lambda = (base << self.evolutions.min(16)).min(1 << 16);
        self.evolutions += 1;
        let x0: Vec<f64> = (0..m).map(|_| self.rng.uniform()).collect();
        let seed = (self.rng.uniform() * 2f64.powi(53)) as u64;
        let cma = Cma::new(
            x0.clone(),
            self.params.evolve_sigma,
            lambda,
            0.1 * self.params.polish_xtol,
            self.params.polish_ftol * 1e-3,
            seed,
        );
        self.phase = Phase::Polish {
            simplex: Box::new(Polisher::Cma(cma)),
            evals: 0,
            queue: vec![],
            purpose: Purpose::Evolve,
            start: x0,
            then: None,
        };
    }

    /// Whether a polish ending at `u` of value `f` would be among the extremes returned:
    /// recorded (new, or better than the known extreme whose box holds it) and among the
    /// best `wanted` so far.
    fn returned(&self, u: &[f64], f: f64) -> bool {
        returned(&self.found, &self.reach, self.params.penalty, self.wanted, u, f)
    }

    /// A polish has ended at `u`: if it would be among the extremes returned (one that is
    /// not never becomes one, since later extremes only add better ones), polish it once
    /// more to `ftol` and then check it by probes; else record it as it is.
    fn verify(&mut self, u: Vec<f64>, f: f64, queue: Vec<Sub>, purpose: Purpose, start: Vec<f64>) {
        if !self.returned(&u, f) {
            let note = Some("not among the best extremes when found: not checked by probes".to_string());
            self.record(u, f, note, queue, purpose, &start);
        } else {
            // polished once more, to `ftol`, then probed
            let simplex = self.polisher(&u, f, FINAL_STEP, self.params.ftol);
            self.phase =
                Phase::Polish { simplex, evals: 0, queue, purpose: Purpose::Refine, start, then: Some(purpose) };
        }
    }

    /// Check the finally polished `u` by probes, then record it.
    fn probe(&mut self, u: Vec<f64>, f: f64, queue: Vec<Sub>, purpose: Purpose, start: Vec<f64>) {
        let probe = Probe::new(u, f, self.params.polish_xtol, PROBE_POLLS);
        self.phase = Phase::Verify { probe: Box::new(probe), queue, purpose, start };
    }

    fn record(&mut self, u: Vec<f64>, f: f64, note: Option<String>, queue: Vec<Sub>, purpose: Purpose, start: &[f64]) {
        if self.notes.len() < self.found.len() {
            self.notes.resize(self.found.len(), Some(UNCHECKED.into()));
        }
        // each mechanism is tried once (the first restart follows the first round), then the
        // one that paid goes on: a round whose extreme is not the best has not, a restart of
        // the evolution strategy whose extreme is the best (new, or better than the known one
        // of its box) has
        match purpose {
            // with several wanted, the rounds and the single-linkage starts isolate them; a
            // restart converges into the best basin, and comes once the rounds have ended
            Purpose::Round if self.wanted > 1 => self.evolve_due = false,
            Purpose::Round => self.evolve_due = self.evolutions == 0 || !self.returned(&u, f),
            Purpose::Evolve => self.evolve_due = self.returned(&u, f),
            _ => {}
        }
        if let Some(began) = self.beyond.1.take().filter(|_| purpose == Purpose::Start) {
            self.beyond.0 += self.evaluated().saturating_sub(began);
        }
        let own = self.box_of(&u);
        if matches!(purpose, Purpose::Round | Purpose::Start | Purpose::Evolve) {
            self.searches.0 += 1;
            self.searches.1 += usize::from(own.is_some());
        }
        match own {
            // polishing left the round's basin for a known one: keep the better of the two
            Some(i) => {
                if purpose == Purpose::Evolve {
                    // a restart converged into a known basin: as telling a stall as a round's
                    self.stalled = true;
                }
                if f < self.found[i].1 {
                    self.found[i] = (u, f);
                    self.notes[i] = note;
                }
                if purpose == Purpose::Surface && start.len() == self.space.dim() {
                    // the response surface's minimizer lay in this basin: the next restart's
                    // surface (fitted to nearly the same plan) would slide into it again
                    self.grow(i, start);
                }
                if purpose == Purpose::Round && start.len() == self.space.dim() {
                    self.grow(i, start);
                    self.stalled = true;
                    self.stalls += 1;
                    // from the second stall on: a first one is common while basins remain
                    self.deep_due = self.stalls >= 2;
                }
            }
            None if f.is_finite()
                && (matches!(purpose, Purpose::Start | Purpose::Evolve) || self.isolated() < self.rounds()) =>
            {
                self.found.push((u, f));
                self.notes.push(note);
                if purpose == Purpose::Start {
                    self.linked += 1;
                }
                if purpose == Purpose::Round {
                    self.stalled = false;
                    self.stalls = 0;
                }
                if purpose == Purpose::Evolve {
                    self.evolved += 1;
                }
            }
            None => {}
        }
        self.polish_next(queue, purpose);
    }
}

impl SearchState for GlobexState {
    fn ask(&mut self) -> Vec<Vec<f64>> {
        loop {
            let units = self.batch();
            if units.is_empty() {
                return vec![];
            }
            self.refresh_index();
            let users: Vec<Vec<f64>> = units.iter().map(|u| self.space.user(u)).collect();
            let known: Vec<Option<f64>> = users.iter().map(|x| self.index.values.get(&bits(x)).copied()).collect();
            if known.iter().all(Option::is_some) {
                // nothing new in it: answered at once, the next batch is asked
                let fresh = vec![false; units.len()];
                self.take(units, known.into_iter().flatten().collect(), &fresh);
                continue;
            }
            let new = users.into_iter().zip(&known).filter(|(_, k)| k.is_none()).map(|(x, _)| x).collect();
            (self.asked, self.known) = (units, known);
            return new;
        }
    }

    fn tell(&mut self, points: &[Vec<f64>], values: &[f64]) {
        // the batch in its order, known values in their places (a batch cut
        // short by the budget ends at its last evaluated point)
        let mut told = values.iter().take(points.len());
        let (mut units, mut all, mut fresh) = (Vec::new(), Vec::new(), Vec::new());
        for (u, k) in self.asked.iter().zip(&self.known) {
            let Some(f) = k.or_else(|| told.next().copied()) else { break };
            units.push(u.clone());
            all.push(f);
            fresh.push(k.is_none());
        }
        self.take(units, all, &fresh);
    }

    fn extremes(&self) -> Vec<Extreme> {
        let mut cands: Vec<(&[f64], f64)> = self.found.iter().map(|(u, f)| (u.as_slice(), *f)).collect();
        let found = cands.len();
        if found < self.wanted {
            // the best trial points so far stand in for extremes not yet found
            cands.extend(self.archive.iter().filter(|(u, _)| !self.in_penalty(u)).map(|(u, f)| (u.as_slice(), *f)));
        }
        distinct_of(&cands, self.wanted.max(1), self.params.penalty)
            .into_iter()
            .map(|i| {
                let x = self.space.user(cands[i].0);
                match self.notes.get(i) {
                    _ if i >= found => Extreme::unconverged(
                        x,
                        cands[i].1,
                        "a trial point standing in for an extreme: the search has isolated fewer distinct \
                         extremes than asked so far",
                    ),
                    Some(None) => Extreme::converged(x, cands[i].1),
                    Some(Some(n)) => Extreme::unconverged(x, cands[i].1, n.clone()),
                    None => Extreme::unconverged(x, cands[i].1, UNCHECKED),
                }
            })
            .collect()
    }

    fn best(&self) -> Option<Extreme> {
        self.best.as_ref().map(|(u, f)| Extreme::unconverged(self.space.user(u), *f, "the best trial point so far"))
    }

    fn regions(&self) -> Regions {
        let half = |c: &[f64], h: f64| {
            let lo: Vec<f64> = c.iter().map(|x| (x - h).max(0.0)).collect();
            let hi: Vec<f64> = c.iter().map(|x| (x + h).min(1.0)).collect();
            self.space.user_box(&lo, &hi)
        };
        let subregions = match &self.phase {
            Phase::Series { subs, .. } => subs.iter().map(|s| half(&s.centre, 0.5 * s.side)).collect(),
            _ => vec![],
        };
        let penalties = self.found.iter().map(|(c, _)| half(c, self.params.penalty)).collect();
        Regions { subregions, penalties }
    }

    fn checkpoint(&self) -> Result<String, AnalysisError> {
        to_json(self)
    }
}

impl GlobexState {
    /// The next batch of the phase under way (unit cube); empty when done.
    fn batch(&mut self) -> Vec<Vec<f64>> {
        let units: Vec<Vec<f64>> = loop {
            match &mut self.phase {
                Phase::Done => return vec![],
                Phase::Plan => {
                    let n = self.plan_count();
                    let mut pts = Vec::with_capacity(n);
                    let mut tries = 0;
                    while pts.len() < n && tries < 50 * n {
                        let p = self.sobol.next_point();
                        tries += 1;
                        if !self.in_penalty(&p) {
                            pts.push(p);
                        }
                    }
                    if pts.is_empty() && !self.reach.is_empty() {
                        // the grown boxes leave no room: back to the cubes of half-side `penalty`
                        self.reach.clear();
                        continue;
                    }
                    if pts.is_empty() {
                        self.phase = Phase::Done;
                        return vec![];
                    }
                    break pts;
                }
                Phase::Surface(u) => break vec![u.clone()],
                Phase::Series { subs, .. } => {
                    let subs = subs.clone();
                    let per = self.params.points;
                    let mut pts = Vec::with_capacity(subs.len() * per);
                    let precision = self.params.precision;
                    for s in subs.iter().filter(|s| s.side >= precision) {
                        for _ in 0..per {
                            pts.push(self.sample(&s.centre, s.side));
                        }
                    }
                    break pts;
                }
                Phase::Sweep(sweep) => {
                    let pts = sweep.ask();
                    if pts.is_empty() {
                        match sweep.candidates().into_iter().next() {
                            Some((centre, f)) => self.polish_next(vec![Sub { centre, f, side: 0.0 }], Purpose::Sweep),
                            // nothing better along the axes (the origin is marked swept)
                            None => self.chain_end(),
                        }
                        continue;
                    }
                    break pts;
                }
                Phase::Polish { simplex, evals, queue, purpose, start, then } => {
                    let m = self.space.dim();
                    let surface = *purpose == Purpose::Surface;
                    let per = match purpose {
                        Purpose::Surface => self.params.surface_polish_per_dim,
                        Purpose::Deep => self.params.deep_polish_per_dim,
                        _ => self.params.polish_per_dim,
                    };
                    // the evolution strategy stops by its own criteria
                    let cap = if *purpose == Purpose::Evolve { usize::MAX } else { per * m };
                    let behind = || {
                        let plan_best = self.plan.iter().map(|p| key(p.1)).fold(f64::INFINITY, f64::min);
                        *evals >= 10 * m && simplex.best().is_some_and(|(_, f)| key(f) > plan_best)
                    };
                    if surface && (simplex.rough() || *evals >= cap || behind()) {
                        // the response surface presumed a smooth bowl: where its model proves
                        // rough, its minimizer stays behind the plan's best point after 10 m
                        // evaluations, or its budget ends before it converges, it is not worth
                        // more (and no penalty box may hide the basin it was heading for);
                        // the subregions compete now
                        self.series_after_polish = false;
                        self.phase = self.after_plan();
                        continue;
                    }
                    simplex.settle(self.params.simplex(4.0 * self.params.precision));
                    let pts = if *evals >= cap { vec![] } else { simplex.ask() };
                    if pts.is_empty() {
                        let (x, f) = simplex.best().map(|(x, f)| (x.to_vec(), f)).expect("a vertex");
                        if *purpose == Purpose::Evolve
                            && then.is_none()
                            && returned(&self.found, &self.reach, self.params.penalty, self.wanted, &x, f)
                            && simplex.tighten(self.params.evolve_xtol, self.params.evolve_ftol)
                        {
                            // a restart whose extreme would be returned is its own final
                            // polish: the strategy goes on down to `evolve_xtol` and
                            // `evolve_ftol` (on a cusp such as Schaffer's F7 the simplex
                            // stalls where the population does not), then its best point is
                            // probed
                            *then = Some(Purpose::Evolve);
                            continue;
                        }
                        if let Some(p) = *then {
                            let (queue, start) = (std::mem::take(queue), std::mem::take(start));
                            self.probe(x, f, queue, p, start);
                            continue;
                        }
                        let (queue, start, purpose) = (std::mem::take(queue), std::mem::take(start), *purpose);
                        self.verify(x, f, queue, purpose, start);
                        continue;
                    }
                    break pts;
                }
                Phase::Verify { probe, queue, purpose, start } => {
                    let pts = probe.ask();
                    if pts.is_empty() {
                        let (x, f) = probe.best();
                        let note = probe.outcome().and_then(Result::err);
                        let (x, queue, purpose, start) =
                            (x.to_vec(), std::mem::take(queue), *purpose, std::mem::take(start));
                        self.record(x, f, note, queue, purpose, &start);
                        continue;
                    }
                    break pts;
                }
            }
        };
        units
    }

    /// The values of a batch (unit cube, in its order; a prefix if cut
    /// short), `fresh` marking the points evaluated now (the rest are on record).
    fn take(&mut self, units: Vec<Vec<f64>>, values: Vec<f64>, fresh: &[bool]) {
        let got: Vec<(Vec<f64>, f64)> = units.iter().cloned().zip(values.iter().copied()).collect();
        for (u, f) in &got {
            if f.is_finite() && self.best.as_ref().is_none_or(|b| *f < b.1) {
                self.best = Some((u.clone(), *f));
            }
        }
        let new = got.iter().zip(fresh).filter(|(_, &n)| n).map(|(p, _)| p.clone());
        if matches!(self.phase, Phase::Sweep(_)) {
            // a sweep's points lie on the axes through an extreme: as a round's
            // supports they would crowd its neighbourhood
            self.lines.extend(new);
        } else {
            self.archive.extend(new);
        }
        let phase = std::mem::replace(&mut self.phase, Phase::Done);
        self.phase = match phase {
            Phase::Plan => match {
                self.plan.extend(got.iter().cloned());
                self.linkage_due = true;
                (self.params.surface == 1).then(|| crate::quad::surface_minimizer(&self.plan)).flatten()
            } {
                Some(u) if !self.in_penalty(&u) => Phase::Surface(u),
                _ => self.after_plan(),
            },
            Phase::Surface(u) => match values.first() {
                Some(&f) if f.is_finite() => {
                    self.series_after_polish = true;
                    self.polish_next(vec![Sub { centre: u, f, side: 0.0 }], Purpose::Surface);
                    std::mem::replace(&mut self.phase, Phase::Done)
                }
                _ => self.after_plan(),
            },
            Phase::Series { subs, count } => {
                let m = self.space.dim() as f64;
                // candidates: this series' points and the current supports
                let mut cands: Vec<(Vec<f64>, f64)> =
                    got.iter().filter(|(u, f)| f.is_finite() && !self.in_penalty(u)).cloned().collect();
                cands.extend(subs.iter().map(|s| (s.centre.clone(), s.f)));
                cands.sort_by(|a, b| key(a.1).total_cmp(&key(b.1)));
                // niches early, competition late: the separation shrinks with the subregions
                let widest = subs.iter().map(|s| s.side).fold(0.0, f64::max);
                let sep = self.params.separation * (widest / self.params.side).powf(self.params.niche_decay);
                let mut chosen: Vec<(Vec<f64>, f64)> = Vec::new();
                for c in cands {
                    if chosen.len() == self.params.subregions {
                        break;
                    }
                    if chosen.iter().all(|(u, _)| u != &c.0 && dist(u, &c.0) >= sep) {
                        chosen.push(c);
                    }
                }
                // parents: the nearest old centre among the subregions holding the support
                let parent_of = |u: &[f64]| -> usize {
                    let holding = |s: &Sub| dist(&s.centre, u) <= 0.5 * s.side + 1e-12;
                    (0..subs.len())
                        .filter(|&i| holding(&subs[i]))
                        .min_by(|&a, &b| dist(&subs[a].centre, u).total_cmp(&dist(&subs[b].centre, u)))
                        .unwrap_or_else(|| {
                            (0..subs.len())
                                .min_by(|&a, &b| dist(&subs[a].centre, u).total_cmp(&dist(&subs[b].centre, u)))
                                .expect("non-empty")
                        })
                };
                let parents: Vec<usize> = chosen.iter().map(|(u, _)| parent_of(u)).collect();
                let new: Vec<Sub> = chosen
                    .into_iter()
                    .zip(&parents)
                    .map(|((u, f), &p)| {
                        let d = parents.iter().filter(|&&q| q == p).count() as f64;
                        let kdiv = (self.params.a.powf(d - 1.0) * m.powf(self.params.b / m)).max(1.05);
                        Sub { centre: u, f, side: (subs[p].side / kdiv).min(self.params.side) }
                    })
                    .collect();
                let converged = new.iter().all(|s| s.side < self.params.precision);
                if new.is_empty() {
                    Phase::Plan
                } else if converged || count + 1 >= self.params.max_series {
                    self.phase = Phase::Series { subs: new.clone(), count: count + 1 };
                    self.converge(&new);
                    std::mem::replace(&mut self.phase, Phase::Done)
                } else {
                    Phase::Series { subs: new, count: count + 1 }
                }
            }
            Phase::Polish { mut simplex, evals, queue, purpose, start, then } => {
                simplex.tell(&units, &values);
                Phase::Polish { simplex, evals: evals + units.len(), queue, purpose, start, then }
            }
            Phase::Verify { mut probe, queue, purpose, start } => {
                probe.tell(&units, &values);
                Phase::Verify { probe, queue, purpose, start }
            }
            Phase::Sweep(mut sweep) => {
                sweep.tell(&values);
                Phase::Sweep(sweep)
            }
            Phase::Done => Phase::Done,
        };
    }
}

/// The registered Globex searcher.
#[derive(Debug, Clone, Copy, Default)]
pub struct Globex {
    /// Its settings.
    pub params: GlobexParams,
}

impl Globex {
    /// A fresh state whose archive holds `history` (user coordinates).
    fn state(
        &self,
        bounds: &Bounds,
        extremes: usize,
        seed: u64,
        history: &[(Vec<f64>, f64)],
    ) -> Result<GlobexState, AnalysisError> {
        let space = Space::new(bounds)?;
        let mut rng = Stream::new(seed);
        let sobol = ShiftedSobol::new(space.dim(), &mut rng)?;
        let archive: Vec<(Vec<f64>, f64)> = history.iter().map(|(x, f)| (space.unit(x), *f)).collect();
        let best = archive.iter().filter(|(_, f)| f.is_finite()).min_by(|a, b| a.1.total_cmp(&b.1)).cloned();
        Ok(GlobexState {
            params: self.params.resolved(space.dim()),
            space,
            wanted: extremes.max(1),
            rng,
            sobol,
            archive,
            best,
            plan: vec![],
            series_after_polish: false,
            swept: vec![],
            deep_due: false,
            stalls: 0,
            started: vec![],
            linkage_due: false,
            linked: 0,
            evolved: 0,
            evolutions: 0,
            evolve_due: false,
            stalled: false,
            searches: (0, 0),
            beyond: (0, None),
            found: vec![],
            notes: vec![],
            reach: vec![],
            phase: Phase::Plan,
            lines: vec![],
            asked: vec![],
            known: vec![],
            index: Evaluated::default(),
        })
    }
}

impl Searcher for Globex {
    fn name(&self) -> &'static str {
        "globex"
    }
    fn start(&self, bounds: &Bounds, extremes: usize, seed: u64) -> Result<Box<dyn SearchState>, AnalysisError> {
        Ok(Box::new(self.state(bounds, extremes, seed, &[])?))
    }
    /// The history stands for the initial planned experiment: the competing
    /// subregions form around its best distinct points.
    fn start_from(
        &self,
        bounds: &Bounds,
        extremes: usize,
        seed: u64,
        history: &[(Vec<f64>, f64)],
    ) -> Result<Box<dyn SearchState>, AnalysisError> {
        let mut state = self.state(bounds, extremes, seed, history)?;
        let subs = state.seed_subregions();
        if !subs.is_empty() {
            state.phase = Phase::Series { subs, count: 0 };
        }
        Ok(Box::new(state))
    }
    fn resume(&self, checkpoint: &str) -> Result<Box<dyn SearchState>, AnalysisError> {
        Ok(Box::new(from_json::<GlobexState>(checkpoint)?))
    }
    fn set(&mut self, key: &str, value: f64) -> Result<(), String> {
        crate::space::set_field(&mut self.params, key, value)
    }
}
