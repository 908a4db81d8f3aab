//! # imita-core
//!
//! The model and the contracts of the imita engine for the dynamics of
//! mechanical systems made of rigid bodies joined by massless elastic and
//! damping links with nonlinear characteristics.
//!
//! A model flows **parse -> validate -> assemble -> registry picks a method ->
//! solve -> outputs**. This crate holds the first three rooms and the contracts
//! of the rest:
//!
//! - [`reader`]: a located view of TOML, so every input error names file, line,
//!   column and key;
//! - [`parse`]: model file -> validated [`model::Model`];
//! - [`assemble`]: the linear part $A \ddot q + B \dot q + C q = f$ and its
//!   per-link [`assemble::Element`]s;
//! - [`traits`]: the extension points [`Solver`], [`Excitation`], [`Link`],
//!   [`Searcher`] (and the [`Catalog`] the parser uses to find laws);
//! - [`linalg`]: the small dense linear algebra interface [`DenseLinalg`] that
//!   methods call, so one method runs on nalgebra or faer;
//! - [`eigen`]: the eigen analysis problem and its modes;
//! - [`dynamics`]: the equations of motion with nonlinear laws and excitations;
//! - [`transient`]: the transient problem, its solution and output statistics;
//! - [`random`]: the stationary random problem and its dispersions;
//! - [`sobol`]: Sobol (LP-tau) points for planned experiments;
//! - [`search`]: the driver of searches (budget, parallel evaluation, observers, checkpoints);
//! - [`error`]: [`ModelError`] (bad input) and [`AnalysisError`] (failed analysis).
//!
//! Core knows no concrete method: laws, solvers, backends and searchers are
//! plugins, found through `imita-registry`.
//!
//! ```
//! use imita_core::{model::Structure, Features};
//! assert_eq!(Structure::Planar.dofs(), &["x", "y", "phi"]);
//! let f = Features { n: 3, n_h: 1, n_p: 2, n_nonlinear: 0 };
//! assert_eq!(f.n, 3);
//! ```

#![warn(missing_docs)]

pub mod assemble;
pub mod dynamics;
pub mod eigen;
pub mod error;
pub mod linalg;
pub mod model;
pub mod parse;
pub mod random;
pub mod reader;
pub mod search;
pub mod sobol;
pub mod traits;
pub mod transient;

pub use error::{AnalysisError, Location, ModelError, Unsupported};
pub use linalg::{DenseLinalg, Eigen, C64};
pub use traits::{
    Accuracy, Basis, BasisFamily, Bounds, Catalog, Context, Excitation, Extreme, Features, Impact, Inner, Link,
    MethodKind, Problem, Reads, Regions, SearchState, Searcher, Shaping, Solver,
};

/// The engine version, which plugins compare against.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
/// [`VERSION`], NUL-terminated, for a dynamic plugin's declaration.
pub const VERSION_NUL: &str = concat!(env!("CARGO_PKG_VERSION"), "\0");
/// The `rustc --version` this crate was built with (a plugin must match the host's).
pub const RUSTC_VERSION: &str = env!("IMITA_RUSTC_VERSION");
/// [`RUSTC_VERSION`], NUL-terminated.
pub const RUSTC_VERSION_NUL: &str = concat!(env!("IMITA_RUSTC_VERSION"), "\0");
