//! # imita-search
//!
//! The searchers of imita, registered as methods of kind `searcher`, all
//! driven by `imita_core::search::drive` through the ask/tell
//! [`imita_core::SearchState`] interface:
//!
//! - [`globex::Globex`] (`globex`): global search by competing subregions,
//!   returning several distinct extremes, each polished (by the quadratic
//!   model of [`quad`] for m <= 8, else by supex's simplex) and isolated by a
//!   penalty box;
//! - [`supex::Supex`] (`supex`): bounded Nelder-Mead, standalone or polishing;
//! - [`baseline::RandomSearch`] (`random`) and [`baseline::LpTau`] (`lptau`):
//!   the baselines.
//!
//! [`functions`] holds the standard test functions with their global minima.
//!
//! ```
//! use imita_core::search::{drive, DriveOptions};
//! use imita_core::{Bounds, Searcher};
//! let f = |x: &[f64]| -> Result<f64, String> { Ok((x[0] - 1.0).powi(2) + (x[1] + 0.5).powi(2)) };
//! let bounds = Bounds { lower: vec![-3.0, -3.0], upper: vec![3.0, 3.0] };
//! let mut state = imita_search::supex::Supex::default().start(&bounds, 1, 0).unwrap();
//! let out = drive("supex", state.as_mut(), &f, &DriveOptions::default(), (0, 0), &mut |_| std::ops::ControlFlow::Continue(()), None).unwrap();
//! assert!((out.extremes[0].x[0] - 1.0).abs() < 1e-6);
//! ```

pub mod baseline;
pub mod cma;
pub mod functions;
pub mod globex;
pub mod quad;
pub mod space;
pub mod supex;
pub mod sweep;

use imita_core::Searcher;
use imita_registry::{no_cost, submit, Entry, Factory};

fn make_globex() -> Box<dyn Searcher> {
    Box::new(globex::Globex::default())
}
fn make_supex() -> Box<dyn Searcher> {
    Box::new(supex::Supex::default())
}
fn make_random() -> Box<dyn Searcher> {
    Box::new(baseline::RandomSearch)
}
fn make_lptau() -> Box<dyn Searcher> {
    Box::new(baseline::LpTau)
}

submit! { Entry { name: "globex", version: env!("CARGO_PKG_VERSION"), origin: env!("CARGO_PKG_NAME"),
description: "global search by competing subregions; several extremes, polished, isolated by penalty boxes",
handles: "multi-extremal, non-analytic, noisy objectives; undefined regions", prior_cost: no_cost, factory: Factory::Searcher(make_globex) } }
submit! { Entry { name: "supex", version: env!("CARGO_PKG_VERSION"), origin: env!("CARGO_PKG_NAME"),
description: "bounded Nelder-Mead simplex with restarts (local)",
handles: "one local extreme from the box centre", prior_cost: no_cost, factory: Factory::Searcher(make_supex) } }
submit! { Entry { name: "random", version: env!("CARGO_PKG_VERSION"), origin: env!("CARGO_PKG_NAME"),
description: "pure random search (baseline)", handles: "anything", prior_cost: no_cost, factory: Factory::Searcher(make_random) } }
submit! { Entry { name: "lptau", version: env!("CARGO_PKG_VERSION"), origin: env!("CARGO_PKG_NAME"),
description: "LP-tau sampling with a table of the best points (baseline)", handles: "anything", prior_cost: no_cost, factory: Factory::Searcher(make_lptau) } }

/// Referenced by the binary so the linker keeps this crate's registrations.
pub fn linked() {}
