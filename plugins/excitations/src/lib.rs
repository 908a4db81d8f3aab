//! # imita-excitations
//!
//! The built-in excitation laws, registered as methods of kind `excitation-law`:
//!
//! - `polyharmonic`: $f(t) = \sum_k a_k \cos(\omega_k t + \varphi_k)$;
//! - `correlation`: a stationary process with
//!   $K(\tau) = D e^{-\alpha|\tau|}(\cos\beta\tau + \frac{\alpha}{\beta}\sin\beta|\tau|)$
//!   (for $\beta = 0$ the limit $D e^{-\alpha|\tau|}(1 + \alpha|\tau|)$) and two-sided density
//!   $S(\omega) = \frac{2\alpha D(\alpha^2+\beta^2)/\pi}{(\omega^2-\alpha^2-\beta^2)^2 + 4\alpha^2\omega^2}$;
//! - `white`: two-sided density $S_0$ on $(-\infty, \infty)$, $K(\tau) = 2\pi S_0 \delta(\tau)$;
//! - `road`: a road profile $S(\Omega) = D\,\Omega^{-u}$ for $\Omega \ge 2\pi/L$, seen at
//!   speed $V$ ($\Omega = \omega / V$). The catalogued density is taken as one-sided in
//!   $\Omega$ (the ISO 8608 convention), so the two-sided density in $\omega$ is
//!   $S(|\omega|/V) / (2V)$.
//!
//! ```
//! use imita_excitations::Correlated;
//! use imita_core::Excitation;
//! let k = Correlated { variance: 2.0, alpha: 1.0, beta: 3.0 };
//! assert_eq!(k.correlation(0.0), Some(2.0));
//! ```

use std::f64::consts::PI;
use std::sync::Arc;

use imita_core::reader::Table;
use imita_core::{Excitation, ModelError, Shaping};
use imita_registry::{no_cost, submit, Entry, Factory};

/// One harmonic `amplitude cos(frequency t + phase)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Harmonic {
    /// Amplitude (N, N m or m).
    pub amplitude: f64,
    /// Angular frequency (rad/s).
    pub frequency: f64,
    /// Phase (rad).
    pub phase: f64,
}

/// A sum of harmonics.
#[derive(Debug, Clone, PartialEq)]
pub struct Polyharmonic {
    /// The harmonics.
    pub harmonics: Vec<Harmonic>,
}

impl Excitation for Polyharmonic {
    fn kind(&self) -> &str {
        "polyharmonic"
    }
    fn is_random(&self) -> bool {
        false
    }
    fn value(&self, t: f64) -> Option<f64> {
        Some(self.harmonics.iter().map(|h| h.amplitude * (h.frequency * t + h.phase).cos()).sum())
    }
    fn harmonics(&self) -> Option<Vec<(f64, f64, f64)>> {
        Some(self.harmonics.iter().map(|h| (h.amplitude, h.frequency, h.phase)).collect())
    }
    fn spectral_density(&self, _omega: f64) -> Option<f64> {
        None
    }
    fn correlation(&self, _tau: f64) -> Option<f64> {
        None
    }
}

/// The correlation-type process.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Correlated {
    /// Variance `D`.
    pub variance: f64,
    /// Decay `alpha > 0`.
    pub alpha: f64,
    /// Frequency `beta >= 0`.
    pub beta: f64,
}

impl Excitation for Correlated {
    fn kind(&self) -> &str {
        "correlation"
    }
    fn is_random(&self) -> bool {
        true
    }
    fn value(&self, _t: f64) -> Option<f64> {
        None
    }
    fn spectral_density(&self, omega: f64) -> Option<f64> {
        let (a, b, d) = (self.alpha, self.beta, self.variance);
        let w2 = a * a + b * b;
        let den = (omega * omega - w2).powi(2) + 4.0 * a * a * omega * omega;
        Some(2.0 * a * d * w2 / PI / den)
    }
    fn correlation(&self, tau: f64) -> Option<f64> {
        let (a, b, d) = (self.alpha, self.beta, self.variance);
        let t = tau.abs();
        let osc = if b == 0.0 { 1.0 + a * t } else { (b * t).cos() + a / b * (b * t).sin() };
        Some(d * (-a * t).exp() * osc)
    }
    fn shaping(&self) -> Option<Shaping> {
        let w2 = self.alpha * self.alpha + self.beta * self.beta;
        Some(Shaping::SecondOrder { a1: 2.0 * self.alpha, a0: w2, intensity: 4.0 * self.alpha * self.variance * w2 })
    }
    fn band(&self) -> Option<(f64, f64)> {
        // the density decays as omega^-4: beyond 20 |alpha + i beta| lies < 1e-4 of the variance
        Some((0.0, 20.0 * self.alpha.hypot(self.beta)))
    }
}

/// White noise of two-sided density `intensity`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct White {
    /// Two-sided spectral density S0.
    pub intensity: f64,
}

impl Excitation for White {
    fn kind(&self) -> &str {
        "white"
    }
    fn is_random(&self) -> bool {
        true
    }
    fn value(&self, _t: f64) -> Option<f64> {
        None
    }
    fn spectral_density(&self, _omega: f64) -> Option<f64> {
        Some(self.intensity)
    }
    fn shaping(&self) -> Option<Shaping> {
        Some(Shaping::White { intensity: 2.0 * PI * self.intensity })
    }
    fn correlation(&self, _tau: f64) -> Option<f64> {
        None
    }
}

/// A road profile seen at constant speed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Road {
    /// Coefficient D (m^3/rad).
    pub d: f64,
    /// Exponent u.
    pub u: f64,
    /// Speed V (m/s).
    pub velocity: f64,
    /// Longest wavelength L (m): the density is zero below Omega = 2 pi / L.
    pub wavelength: f64,
}

impl Excitation for Road {
    fn kind(&self) -> &str {
        "road"
    }
    fn is_random(&self) -> bool {
        true
    }
    fn value(&self, _t: f64) -> Option<f64> {
        None
    }
    fn spectral_density(&self, omega: f64) -> Option<f64> {
        let big_omega = omega.abs() / self.velocity;
        if big_omega < 2.0 * PI / self.wavelength {
            return Some(0.0);
        }
        Some(self.d * big_omega.powf(-self.u) / (2.0 * self.velocity))
    }
    fn band(&self) -> Option<(f64, f64)> {
        // from the longest wavelength up to where the tail (omega_hi / omega_lo)^(1-u) holds 1% of the variance
        let lo = 2.0 * PI * self.velocity / self.wavelength;
        let hi = if self.u > 1.0 { lo * 100f64.powf(1.0 / (self.u - 1.0)) } else { lo * 1e3 };
        Some((lo, hi.min(lo * 1e3)))
    }
    fn correlation(&self, _tau: f64) -> Option<f64> {
        None
    }
}

fn positive(t: &Table<'_>, key: &str, what: &str) -> Result<f64, ModelError> {
    t.req(key, what)?.as_positive()
}

fn build_polyharmonic(t: &Table<'_>) -> Result<Arc<dyn Excitation>, ModelError> {
    let hv = t.req("harmonics", "[{ amplitude = .., frequency = .., phase = .. }, ...]")?;
    let mut harmonics = Vec::new();
    for h in hv.as_array()? {
        let h = h.as_table()?;
        h.finish(&["amplitude", "frequency", "phase"])?;
        let amplitude = h.f64("amplitude")?;
        let frequency = h.req("frequency", "an angular frequency (rad/s) >= 0")?.as_nonnegative()?;
        let phase = h.opt_f64("phase")?.unwrap_or(0.0);
        harmonics.push(Harmonic { amplitude, frequency, phase });
    }
    if harmonics.is_empty() {
        return Err(hv.error("expected at least one harmonic"));
    }
    Ok(Arc::new(Polyharmonic { harmonics }))
}

fn build_correlation(t: &Table<'_>) -> Result<Arc<dyn Excitation>, ModelError> {
    t.finish(&["variance", "alpha", "beta"])?;
    let variance = positive(t, "variance", "the variance D > 0")?;
    let alpha = positive(t, "alpha", "the decay alpha > 0")?;
    let beta = match t.get("beta") {
        Some(v) => v.as_nonnegative()?,
        None => 0.0,
    };
    Ok(Arc::new(Correlated { variance, alpha, beta }))
}

fn build_white(t: &Table<'_>) -> Result<Arc<dyn Excitation>, ModelError> {
    t.finish(&["intensity"])?;
    Ok(Arc::new(White { intensity: positive(t, "intensity", "the two-sided spectral density S0 > 0")? }))
}

fn build_road(t: &Table<'_>) -> Result<Arc<dyn Excitation>, ModelError> {
    t.finish(&["D", "u", "velocity", "wavelength"])?;
    Ok(Arc::new(Road {
        d: positive(t, "D", "the coefficient D > 0 (m^3/rad)")?,
        u: positive(t, "u", "the exponent u > 0")?,
        velocity: positive(t, "velocity", "the speed V > 0 (m/s)")?,
        wavelength: positive(t, "wavelength", "the longest wavelength L > 0 (m)")?,
    }))
}

submit! { Entry { name: "polyharmonic", version: env!("CARGO_PKG_VERSION"), origin: env!("CARGO_PKG_NAME"),
description: "sum of amplitude cos(frequency t + phase)", handles: "deterministic; force, moment or ground displacement",
prior_cost: no_cost, factory: Factory::ExcitationLaw(build_polyharmonic) } }
submit! { Entry { name: "correlation", version: env!("CARGO_PKG_VERSION"), origin: env!("CARGO_PKG_NAME"),
description: "K = D exp(-alpha|t|)(cos beta t + alpha/beta sin beta|t|)", handles: "stationary random",
prior_cost: no_cost, factory: Factory::ExcitationLaw(build_correlation) } }
submit! { Entry { name: "white", version: env!("CARGO_PKG_VERSION"), origin: env!("CARGO_PKG_NAME"),
description: "white noise of two-sided density S0", handles: "stationary random",
prior_cost: no_cost, factory: Factory::ExcitationLaw(build_white) } }
submit! { Entry { name: "road", version: env!("CARGO_PKG_VERSION"), origin: env!("CARGO_PKG_NAME"),
description: "road profile D Omega^-u seen at speed V", handles: "stationary random; kinematic (ground link)",
prior_cost: no_cost, factory: Factory::ExcitationLaw(build_road) } }

/// Referenced by the binary so the linker keeps this crate's registrations.
pub fn linked() {}

#[cfg(test)]
mod tests {
    use super::*;

    /// The density must integrate to the variance: int S = K(0) = D.
    #[test]
    fn correlation_density_integrates_to_the_variance() {
        for beta in [0.0, 0.5, 5.0] {
            let k = Correlated { variance: 1.7, alpha: 2.0, beta };
            // substitution omega = tan(theta) over (-pi/2, pi/2), midpoint rule
            let n = 200_000;
            let h = PI / n as f64;
            let mut s = 0.0;
            for i in 0..n {
                let th = -PI / 2.0 + (i as f64 + 0.5) * h;
                let w = th.tan();
                s += k.spectral_density(w).unwrap() * (1.0 + w * w) * h;
            }
            assert!((s - 1.7).abs() < 1e-6, "beta {beta}: {s}");
        }
    }
}
