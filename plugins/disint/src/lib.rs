//! # imita-disint
//!
//! Identification of link characteristics from measured time realizations:
//! the Disint of the original toolset. A link's force is synthesised as a sum
//! of elementary functions picked from a bank (every registered
//! [`imita_core::BasisFamily`]: this crate registers `powers`, `abs`, `sign`,
//! `deadzone`, `saturation`, `pwl` and `products`, see [`bank`]) by a
//! self-organising procedure judged on realizations each fit has not seen
//! ([`select::identify`]); [`tabulate`] turns the result into the
//! piecewise-linear `table` laws the model format accepts.
//!
//! ```
//! use imita_disint::select::{identify, Realization, SelectParams};
//! use imita_core::BasisFamily;
//! // a cubic spring with viscous damping, two realizations
//! let make = |a: f64, name: &str| {
//!     let t: Vec<f64> = (0..400).map(|i| i as f64 * 0.01).collect();
//!     let z: Vec<f64> = t.iter().map(|t| a * (1.3 * t).sin() + 0.3 * a * (3.1 * t).cos()).collect();
//!     let v: Vec<f64> = t.iter().map(|t| a * 1.3 * (1.3 * t).cos() - 0.93 * a * (3.1 * t).sin()).collect();
//!     let f = z.iter().zip(&v).map(|(z, v)| 2.0 * z + 5.0 * z * z * z + 0.4 * v).collect();
//!     Realization { name: name.into(), z, v, f }
//! };
//! let data = [make(1.0, "a"), make(0.6, "b"), make(0.8, "c")];
//! let bank = imita_disint::bank::Powers.members(1.0, 1.0);
//! let m = identify(bank, &data, &SelectParams::default()).unwrap();
//! let mut names: Vec<String> = m.terms.iter().map(|t| t.basis.name()).collect();
//! names.sort();
//! assert_eq!(names, ["z", "z'", "z^3"]);
//! ```

pub mod bank;
pub mod select;
pub mod smooth;

use imita_core::{Basis, BasisFamily, Reads};
use imita_registry::{no_cost, submit, Entry, Factory};

fn powers() -> Box<dyn BasisFamily> {
    Box::new(bank::Powers)
}
fn abs() -> Box<dyn BasisFamily> {
    Box::new(bank::Abs)
}
fn sign() -> Box<dyn BasisFamily> {
    Box::new(bank::Sign)
}
fn products() -> Box<dyn BasisFamily> {
    Box::new(bank::Products)
}
fn deadzone() -> Box<dyn BasisFamily> {
    Box::new(bank::Grid { name: "deadzone", shape: bank::Shape::DeadZone })
}
fn saturation() -> Box<dyn BasisFamily> {
    Box::new(bank::Grid { name: "saturation", shape: bank::Shape::Saturation })
}
fn pwl() -> Box<dyn BasisFamily> {
    Box::new(bank::Grid { name: "pwl", shape: bank::Shape::Kink })
}

submit! { Entry { name: "powers", version: env!("CARGO_PKG_VERSION"), origin: env!("CARGO_PKG_NAME"),
description: "z, z|z|, z^3, z', z'|z'|, z'^3", handles: "smooth elastic and dissipative laws", prior_cost: no_cost, factory: Factory::Basis(powers) } }
submit! { Entry { name: "abs", version: env!("CARGO_PKG_VERSION"), origin: env!("CARGO_PKG_NAME"),
description: "|z|, |z'|", handles: "asymmetric laws", prior_cost: no_cost, factory: Factory::Basis(abs) } }
submit! { Entry { name: "sign", version: env!("CARGO_PKG_VERSION"), origin: env!("CARGO_PKG_NAME"),
description: "sign(z') (Coulomb friction), sign(z)", handles: "dry friction, preload", prior_cost: no_cost, factory: Factory::Basis(sign) } }
submit! { Entry { name: "deadzone", version: env!("CARGO_PKG_VERSION"), origin: env!("CARGO_PKG_NAME"),
description: "sign(z) max(|z| - s, 0), s on a grid of the range", handles: "clearances", prior_cost: no_cost, factory: Factory::Basis(deadzone) } }
submit! { Entry { name: "saturation", version: env!("CARGO_PKG_VERSION"), origin: env!("CARGO_PKG_NAME"),
description: "clamp(z, -s, s), s on a grid of the range", handles: "limited forces", prior_cost: no_cost, factory: Factory::Basis(saturation) } }
submit! { Entry { name: "pwl", version: env!("CARGO_PKG_VERSION"), origin: env!("CARGO_PKG_NAME"),
description: "max(z - s, 0) / min(z - s, 0): one switch of slope, s on a grid of the range", handles: "stops, progressive springs", prior_cost: no_cost, factory: Factory::Basis(pwl) } }
submit! { Entry { name: "products", version: env!("CARGO_PKG_VERSION"), origin: env!("CARGO_PKG_NAME"),
description: "z z', |z| z', z^2 z'", handles: "amplitude-dependent damping (not expressible as one law)", prior_cost: no_cost, factory: Factory::Basis(products) } }

/// Referenced by the binary so the linker keeps this crate's registrations.
pub fn linked() {}

/// The part of a model reading only `reads`, as `(argument, force)` points of
/// a piecewise-linear table over `[-range, range]`: every breakpoint, both
/// sides of every jump (at `1e-4 range`), and `samples` points in between.
pub fn tabulate(terms: &[(&dyn Basis, f64)], reads: Reads, range: f64, samples: usize) -> Vec<(f64, f64)> {
    let part: Vec<&(&dyn Basis, f64)> = terms.iter().filter(|(b, _)| b.reads() == reads).collect();
    let eval = |x: f64| -> f64 {
        part.iter().map(|(b, c)| c * if reads == Reads::Rate { b.eval(0.0, x) } else { b.eval(x, 0.0) }).sum()
    };
    let eps = 1e-4 * range;
    let mut xs: Vec<f64> = (0..=samples).map(|i| -range + 2.0 * range * i as f64 / samples as f64).collect();
    for (b, _) in &part {
        for bp in b.breakpoints() {
            if b.jumps() {
                xs.push(bp - eps);
                xs.push(bp + eps);
            } else {
                xs.push(bp);
            }
        }
    }
    xs.retain(|x| x.abs() <= range && x.is_finite());
    xs.sort_by(f64::total_cmp);
    xs.dedup_by(|a, b| (*a - *b).abs() <= 1e-12 * range);
    // a jump's own point (e.g. sign(0) = 0) is dropped between its two sides
    let jumps: Vec<f64> = part.iter().filter(|(b, _)| b.jumps()).flat_map(|(b, _)| b.breakpoints()).collect();
    xs.retain(|x| !jumps.iter().any(|j| (x - j).abs() < 0.5 * eps));
    xs.into_iter().map(|x| (x, eval(x))).collect()
}
