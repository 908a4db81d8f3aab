//! # imita-links
//!
//! The built-in link laws, registered as methods of kind `link-law`:
//!
//! | name | force | parameters |
//! |---|---|---|
//! | `piecewise` | $k_{in} z$ on the side of the switch $s$ that holds zero, slope $k_{out}$ beyond; continuous | `switch`, `stiffness = [k_in, k_out]` (elastic) or `damping = [b_in, b_out]` (in relative velocity) |
//! | `cubic` | $c z + e z^3$ | `linear`, `cubic` |
//! | `table` | piecewise linear through `points = [[z, F], ...]`, end slopes extended | `points` |
//! | `impact` | no force; an instantaneous impact when the deformation reaches the gap (less a layer) | `gap`, `restitution`, `layer` (default 0), `random` (default false: +-50% per impact, restitution triangular, layer rectangular) |
//!
//! `switch = 0` puts the change at zero: the slope changes for $z > 0$;
//! write `switch = -0.0` for $z < 0$. A law's slope at zero joins the linear part.
//!
//! ```
//! use imita_links::Piecewise;
//! use imita_core::Link;
//! let clearance = Piecewise { switch: 0.01, inner: 0.0, outer: 1e6 };
//! assert_eq!(clearance.force(0.005), 0.0);
//! assert!((clearance.force(0.02) - 1e4).abs() < 1e-9);
//! ```

use std::sync::Arc;

use imita_core::reader::Table;
use imita_core::{Impact, Link, ModelError};
use imita_registry::{no_cost, submit, Entry, Factory};

/// One switch: slope `inner` on the side of `switch` holding zero, `outer` beyond.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Piecewise {
    /// The switch point.
    pub switch: f64,
    /// Slope on the side of the switch that holds zero.
    pub inner: f64,
    /// Slope beyond the switch.
    pub outer: f64,
}

impl Piecewise {
    fn beyond(&self, z: f64) -> bool {
        if self.switch.is_sign_negative() {
            z < self.switch
        } else {
            z > self.switch
        }
    }
}

impl Link for Piecewise {
    fn kind(&self) -> &str {
        "piecewise"
    }
    fn force(&self, z: f64) -> f64 {
        if self.beyond(z) {
            self.inner * self.switch + self.outer * (z - self.switch)
        } else {
            self.inner * z
        }
    }
    fn slope(&self, z: f64) -> f64 {
        if self.beyond(z) || (z == self.switch && self.switch.is_sign_positive()) {
            self.outer
        } else {
            self.inner
        }
    }
    fn slope_at_zero(&self) -> f64 {
        self.inner
    }
    fn breakpoints(&self) -> Vec<f64> {
        vec![self.switch]
    }
    fn is_piecewise_linear(&self) -> bool {
        true
    }
}

/// `c z + e z^3`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cubic {
    /// Linear coefficient `c`.
    pub linear: f64,
    /// Cubic coefficient `e`.
    pub cubic: f64,
}

impl Link for Cubic {
    fn kind(&self) -> &str {
        "cubic"
    }
    fn force(&self, z: f64) -> f64 {
        self.linear * z + self.cubic * z * z * z
    }
    fn slope(&self, z: f64) -> f64 {
        self.linear + 3.0 * self.cubic * z * z
    }
    fn breakpoints(&self) -> Vec<f64> {
        vec![]
    }
    fn is_piecewise_linear(&self) -> bool {
        self.cubic == 0.0
    }
    fn gaussian_slope(&self, sigma: f64) -> Option<f64> {
        // Isserlis: E[z^4] = 3 sigma^4
        Some(self.linear + 3.0 * self.cubic * sigma * sigma)
    }
}

/// Piecewise linear through points with strictly increasing `z`.
#[derive(Debug, Clone, PartialEq)]
pub struct Tabulated {
    /// `(z, F)` points.
    pub points: Vec<(f64, f64)>,
}

impl Tabulated {
    fn segment(&self, z: f64) -> usize {
        // index i of the segment [z_i, z_{i+1}] used at z (ends extended)
        let p = &self.points;
        match p.iter().position(|&(zi, _)| zi > z) {
            None => p.len() - 2,
            Some(0) => 0,
            Some(i) => (i - 1).min(p.len() - 2),
        }
    }
}

impl Link for Tabulated {
    fn kind(&self) -> &str {
        "table"
    }
    fn force(&self, z: f64) -> f64 {
        let i = self.segment(z);
        let (z0, f0) = self.points[i];
        f0 + self.slope(z) * (z - z0)
    }
    fn slope(&self, z: f64) -> f64 {
        let i = self.segment(z);
        let (z0, f0) = self.points[i];
        let (z1, f1) = self.points[i + 1];
        (f1 - f0) / (z1 - z0)
    }
    fn breakpoints(&self) -> Vec<f64> {
        self.points[1..self.points.len() - 1].iter().map(|p| p.0).collect()
    }
    fn is_piecewise_linear(&self) -> bool {
        true
    }
}

/// An impact when the deformation reaches the gap.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImpactLaw(pub Impact);

impl Link for ImpactLaw {
    fn kind(&self) -> &str {
        "impact"
    }
    fn force(&self, _z: f64) -> f64 {
        0.0
    }
    fn slope(&self, _z: f64) -> f64 {
        0.0
    }
    fn breakpoints(&self) -> Vec<f64> {
        vec![self.0.gap]
    }
    fn is_piecewise_linear(&self) -> bool {
        true
    }
    fn impact(&self) -> Option<Impact> {
        Some(self.0)
    }
}

fn pair(t: &Table<'_>, key: &str) -> Result<(f64, f64), ModelError> {
    let v = t.get(key).expect("checked");
    let p = v.as_f64_vec(Some(2))?;
    if p.iter().any(|x| *x < 0.0) {
        return Err(v.error(format!("expected two non-negative slopes [inside, beyond], found {p:?}")));
    }
    for &x in &p {
        v.check_magnitude(x, true)?;
    }
    Ok((p[0], p[1]))
}

fn build_piecewise(t: &Table<'_>) -> Result<Arc<dyn Link>, ModelError> {
    t.finish(&["kind", "axis", "switch", "stiffness", "damping"])?;
    let switch = t.req("switch", "the switch point (m, or m/s for damping)")?.as_f64()?;
    let (inner, outer) = match (t.has("stiffness"), t.has("damping")) {
        (true, false) => pair(t, "stiffness")?,
        (false, true) => pair(t, "damping")?,
        _ => {
            return Err(t.error(
                "stiffness",
                "expected exactly one of `stiffness = [k_in, k_out]` (elastic) or `damping = [b_in, b_out]`",
            ))
        }
    };
    Ok(Arc::new(Piecewise { switch, inner, outer }))
}

fn build_cubic(t: &Table<'_>) -> Result<Arc<dyn Link>, ModelError> {
    t.finish(&["kind", "axis", "linear", "cubic"])?;
    let linear = t.opt_f64("linear")?.unwrap_or(0.0);
    let cubic = t.f64("cubic")?;
    Ok(Arc::new(Cubic { linear, cubic }))
}

fn build_table(t: &Table<'_>) -> Result<Arc<dyn Link>, ModelError> {
    t.finish(&["kind", "axis", "points"])?;
    let pv = t.req("points", "[[z, F], ...] with increasing z")?;
    let mut points = Vec::new();
    for p in pv.as_array()? {
        let xy = p.as_f64_vec(Some(2))?;
        if let Some(&(z_prev, _)) = points.last() {
            if xy[0] <= z_prev {
                return Err(p.error(format!("z must increase strictly: {} after {z_prev}", xy[0])));
            }
        }
        points.push((xy[0], xy[1]));
    }
    if points.len() < 2 {
        return Err(pv.error("expected at least two points"));
    }
    Ok(Arc::new(Tabulated { points }))
}

fn build_impact(t: &Table<'_>) -> Result<Arc<dyn Link>, ModelError> {
    t.finish(&["kind", "axis", "gap", "restitution", "layer", "random"])?;
    let gv = t.req("gap", "the gap (m) at which the impact occurs")?;
    let gap = gv.as_f64()?;
    if gap == 0.0 {
        return Err(gv.error("expected a non-zero gap; its sign says on which side contact occurs"));
    }
    let rv = t.req("restitution", "the coefficient of restitution in [0, 1]")?;
    let restitution = rv.as_f64()?;
    if !(0.0..=1.0).contains(&restitution) {
        return Err(rv.error(format!("expected a coefficient of restitution in [0, 1], found {restitution}")));
    }
    let layer = match t.get("layer") {
        Some(v) => {
            let x = v.as_nonnegative()?;
            if 1.5 * x >= gap.abs() {
                return Err(v.error(format!("expected a layer thinner than 2/3 of the gap ({}), found {x}", gap.abs())));
            }
            x
        }
        None => 0.0,
    };
    let random = match t.get("random") {
        Some(v) => v.as_bool()?,
        None => false,
    };
    if random && 1.5 * restitution > 1.0 {
        return Err(t.error(
            "restitution",
            format!("a random restitution spans +-50%: the nominal must be <= 2/3, found {restitution}"),
        ));
    }
    Ok(Arc::new(ImpactLaw(Impact { gap, restitution, layer, random })))
}

submit! { Entry { name: "piecewise", version: env!("CARGO_PKG_VERSION"), origin: env!("CARGO_PKG_NAME"),
description: "one switch: slope k_in inside, k_out beyond, continuous",
handles: "elastic or dissipative; piecewise linear", prior_cost: no_cost, factory: Factory::LinkLaw(build_piecewise) } }
submit! { Entry { name: "cubic", version: env!("CARGO_PKG_VERSION"), origin: env!("CARGO_PKG_NAME"),
description: "force c z + e z^3", handles: "elastic or dissipative; smooth",
prior_cost: no_cost, factory: Factory::LinkLaw(build_cubic) } }
submit! { Entry { name: "table", version: env!("CARGO_PKG_VERSION"), origin: env!("CARGO_PKG_NAME"),
description: "piecewise linear through points (several switches)", handles: "elastic or dissipative; piecewise linear",
prior_cost: no_cost, factory: Factory::LinkLaw(build_table) } }
submit! { Entry { name: "impact", version: env!("CARGO_PKG_VERSION"), origin: env!("CARGO_PKG_NAME"),
description: "instantaneous impact when the gap closes (restitution)", handles: "elastic only",
prior_cost: no_cost, factory: Factory::LinkLaw(build_impact) } }

/// Referenced by the binary so the linker keeps this crate's registrations.
pub fn linked() {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn piecewise_is_continuous_at_its_switch_on_both_sides() {
        for law in [
            Piecewise { switch: 0.01, inner: 100.0, outer: 1e4 },
            Piecewise { switch: -0.01, inner: 100.0, outer: 1e4 },
            Piecewise { switch: -0.0, inner: 1.0, outer: 4.0 },
        ] {
            let s = law.switch;
            let (a, b) = (law.force(s - 1e-12), law.force(s + 1e-12));
            assert!((a - b).abs() <= 3e-12 * law.outer.max(law.inner), "{law:?}");
        }
        let neg = Piecewise { switch: -0.01, inner: 100.0, outer: 1e4 };
        assert!((neg.force(-0.02) - (-1.0 - 100.0)).abs() < 1e-12);
        assert_eq!(neg.force(0.5), 50.0);
    }

    #[test]
    fn table_extends_its_end_slopes_and_reports_inner_breakpoints() {
        let t = Tabulated { points: vec![(-1.0, -2.0), (0.0, 0.0), (1.0, 1.0)] };
        assert_eq!(t.force(-2.0), -4.0);
        assert_eq!(t.force(0.5), 0.5);
        assert_eq!(t.force(3.0), 3.0);
        assert_eq!(t.breakpoints(), vec![0.0]);
        assert_eq!(t.slope_at_zero(), 1.0);
    }
}
