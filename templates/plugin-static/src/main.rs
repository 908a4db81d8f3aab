//! `my-imita`: the whole `imita` command line with one more link law, `saturating`,
//! a spring whose force levels off at a limit:
//!
//! F(z) = F_max tanh(k z / F_max),  dF/dz = k / cosh^2(k z / F_max).
//!
//! The law is registered with `imita::registry::submit!` in this crate, which is linked
//! into this binary, so the engine's registry finds it as it finds the built-in laws; the
//! binary itself is one call to `imita::cli::run`. Use it in a model as
//! `characteristic = { kind = "saturating", stiffness = 2000.0, limit = 5.0 }`.

use std::sync::Arc;

use imita::core::reader::Table;
use imita::core::{Link, ModelError};
use imita::registry::{no_cost, Entry, Factory};

/// F_max tanh(k z / F_max).
#[derive(Debug)]
struct Saturating {
    /// The slope at zero deformation, k (N/m).
    stiffness: f64,
    /// The force it levels off at, F_max (N).
    limit: f64,
}

impl Link for Saturating {
    fn kind(&self) -> &str {
        "saturating"
    }
    fn force(&self, z: f64) -> f64 {
        self.limit * (self.stiffness * z / self.limit).tanh()
    }
    fn slope(&self, z: f64) -> f64 {
        let c = (self.stiffness * z / self.limit).cosh();
        self.stiffness / (c * c)
    }
    fn breakpoints(&self) -> Vec<f64> {
        vec![]
    }
    fn is_piecewise_linear(&self) -> bool {
        false
    }
}

/// Reads `stiffness` and `limit`; every other key is an error naming the key.
fn build(t: &Table<'_>) -> Result<Arc<dyn Link>, ModelError> {
    t.finish(&["kind", "axis", "stiffness", "limit"])?;
    let stiffness = t.f64("stiffness")?;
    let limit = t.req("limit", "the force it levels off at (N), > 0")?;
    let f_max = limit.as_f64()?;
    if !(f_max > 0.0 && f_max.is_finite()) {
        return Err(limit.error(format!("expected a force > 0, found {f_max}")));
    }
    Ok(Arc::new(Saturating { stiffness, limit: f_max }))
}

imita::registry::submit! { Entry { name: "saturating", version: env!("CARGO_PKG_VERSION"),
origin: env!("CARGO_PKG_NAME"), description: "F_max tanh(k z / F_max): a spring that levels off",
handles: "elastic or dissipative; smooth", prior_cost: no_cost, factory: Factory::LinkLaw(build) } }

fn main() -> std::process::ExitCode {
    imita::cli::run(std::env::args_os())
}
