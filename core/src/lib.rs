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
//! - [`envelope`]: the Cholesky factor of a sparse symmetric positive definite matrix
//!   within its envelope, for definiteness checks and mass-matrix solves;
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
pub mod envelope;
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
/// A hash of this crate's sources (its `Cargo.toml` and `src/`): an edited copy with the
/// same [`VERSION`] has another.
pub const SOURCE_HASH: &str = env!("IMITA_CORE_SOURCE");

/// The exact versions of the dependencies whose types cross a dynamic plugin's boundary,
/// as `(crate, version)`: those named in this crate's `package.metadata.imita.shared`,
/// each pinned `=x.y.z` (the build script refuses a looser requirement), so these are the
/// versions compiled into this copy.
pub fn shared_versions() -> Vec<(&'static str, &'static str)> {
    env!("IMITA_SHARED_VERSIONS").split(',').filter_map(|nv| nv.split_once(' ')).collect()
}

/// This crate's enabled cargo features, space-separated (`(none)` without any).
pub const FEATURES: &str = env!("IMITA_CORE_FEATURES");

/// The profile this crate was compiled with: its optimization level and whether debug
/// assertions are on.
pub const PROFILE: &str = env!("IMITA_PROFILE");

/// The layouts of the dependencies' types that this crate's public types carry across a
/// dynamic plugin's boundary (matrices, complex numbers, random generators), as
/// `(crate, layout)`: the size and alignment of each type and, for the generator, its first
/// output from a fixed seed. Host and plugin exchange these values in memory, each running
/// its own copy of the code, so they must agree on exactly this. (The exact build, a
/// `TypeId`, also changes with features that unification turns on elsewhere in a build,
/// which would refuse every plugin built outside the engine's own workspace.)
pub fn dependency_layouts() -> Vec<(&'static str, String)> {
    use rand::{RngCore, SeedableRng};
    fn layout<T>(name: &str) -> String {
        format!("{name} {}/{}", std::mem::size_of::<T>(), std::mem::align_of::<T>())
    }
    let nalgebra = [
        layout::<nalgebra::DMatrix<f64>>("DMatrix<f64>"),
        layout::<nalgebra::DVector<f64>>("DVector<f64>"),
        layout::<nalgebra::DMatrix<C64>>("DMatrix<Complex<f64>>"),
        layout::<C64>("Complex<f64>"),
    ]
    .join(", ");
    let first = rand_chacha::ChaCha8Rng::seed_from_u64(0).next_u64();
    let chacha = format!("{}, first {first:016x}", layout::<rand_chacha::ChaCha8Rng>("ChaCha8Rng"));
    vec![("nalgebra", nalgebra), ("rand_chacha", chacha)]
}
