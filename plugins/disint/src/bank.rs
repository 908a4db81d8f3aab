//! The built-in bank of elementary functions, one [`BasisFamily`] each:
//!
//! | family | members |
//! |---|---|
//! | `powers` | $z$, $z\,|z|$, $z^3$, $z'$, $z'|z'|$, $z'^3$ |
//! | `abs` | $|z|$, $|z'|$ |
//! | `sign` | $\operatorname{sign} z'$ (Coulomb friction), $\operatorname{sign} z$ |
//! | `deadzone` | $\operatorname{sign}(z)\max(|z| - s, 0)$, $s$ on the grid |
//! | `saturation` | $\max(-s, \min(z, s))$, $s$ on the grid |
//! | `pwl` | $\max(z - s, 0)$ for $s > 0$, $\min(z - s, 0)$ for $s < 0$: one switch of slope |
//! | `products` | $z z'$, $|z| z'$, $z^2 z'$ |
//!
//! The grid of switch points is $s = k\,z_{\max}/10$, $k = 1..9$.

use imita_core::{Basis, BasisFamily, Reads};

/// Grid fractions of the measured range for switch points.
pub const GRID: [f64; 9] = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9];

fn sign(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// A smooth function of `z` or of `z'` (or both) without parameter.
#[derive(Debug, Clone, Copy)]
pub struct Plain {
    /// Its name.
    pub name: &'static str,
    /// The function.
    pub f: fn(f64, f64) -> f64,
    /// What it reads.
    pub reads: Reads,
    /// A jump at zero of its argument.
    pub jump: bool,
    /// A kink at zero of its argument.
    pub kink: bool,
}

impl Basis for Plain {
    fn name(&self) -> String {
        self.name.to_string()
    }
    fn eval(&self, z: f64, v: f64) -> f64 {
        (self.f)(z, v)
    }
    fn reads(&self) -> Reads {
        self.reads
    }
    fn breakpoints(&self) -> Vec<f64> {
        if self.jump || self.kink {
            vec![0.0]
        } else {
            vec![]
        }
    }
    fn jumps(&self) -> bool {
        self.jump
    }
}

/// The shape of a switched function of `z`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Shape {
    /// `sign(z) max(|z| - s, 0)`.
    DeadZone,
    /// `clamp(z, -s, s)`.
    Saturation,
    /// `max(z - s, 0)` (`s > 0`) or `min(z - s, 0)` (`s < 0`).
    Kink,
}

/// A function of `z` with a switch point `s`.
#[derive(Debug, Clone, Copy)]
pub struct Switched {
    /// Its shape.
    pub shape: Shape,
    /// The switch point.
    pub s: f64,
}

impl Basis for Switched {
    fn name(&self) -> String {
        let s = self.s;
        match self.shape {
            Shape::DeadZone => format!("deadzone(z; {s:.6e})"),
            Shape::Saturation => format!("saturation(z; {s:.6e})"),
            Shape::Kink => format!("kink(z; {s:.6e})"),
        }
    }
    fn eval(&self, z: f64, _v: f64) -> f64 {
        let s = self.s;
        match self.shape {
            Shape::DeadZone => sign(z) * (z.abs() - s).max(0.0),
            Shape::Saturation => z.clamp(-s, s),
            Shape::Kink if s >= 0.0 => (z - s).max(0.0),
            Shape::Kink => (z - s).min(0.0),
        }
    }
    fn reads(&self) -> Reads {
        Reads::Deformation
    }
    fn switch(&self) -> Option<f64> {
        Some(self.s)
    }
    fn with_switch(&self, s: f64) -> Option<Box<dyn Basis>> {
        // a switch keeps its side (and a dead zone or saturation stays positive)
        let ok = match self.shape {
            Shape::DeadZone | Shape::Saturation => s > 0.0,
            Shape::Kink => s != 0.0 && s.signum() == self.s.signum(),
        };
        ok.then(|| Box::new(Switched { shape: self.shape, s }) as Box<dyn Basis>)
    }
    fn breakpoints(&self) -> Vec<f64> {
        match self.shape {
            Shape::Kink => vec![self.s],
            _ => vec![-self.s, self.s],
        }
    }
}

macro_rules! plain {
    ($name:expr, $reads:expr, $jump:expr, $kink:expr, |$z:ident, $v:ident| $body:expr) => {
        Box::new(Plain { name: $name, f: |$z: f64, $v: f64| $body, reads: $reads, jump: $jump, kink: $kink })
            as Box<dyn Basis>
    };
}

/// `powers`.
pub struct Powers;
impl BasisFamily for Powers {
    fn name(&self) -> &'static str {
        "powers"
    }
    fn members(&self, _z: f64, _v: f64) -> Vec<Box<dyn Basis>> {
        vec![
            plain!("z", Reads::Deformation, false, false, |z, _v| z),
            plain!("z|z|", Reads::Deformation, false, false, |z, _v| z * z.abs()),
            plain!("z^3", Reads::Deformation, false, false, |z, _v| z * z * z),
            plain!("z'", Reads::Rate, false, false, |_z, v| v),
            plain!("z'|z'|", Reads::Rate, false, false, |_z, v| v * v.abs()),
            plain!("z'^3", Reads::Rate, false, false, |_z, v| v * v * v),
        ]
    }
}

/// `abs`.
pub struct Abs;
impl BasisFamily for Abs {
    fn name(&self) -> &'static str {
        "abs"
    }
    fn members(&self, _z: f64, _v: f64) -> Vec<Box<dyn Basis>> {
        vec![
            plain!("|z|", Reads::Deformation, false, true, |z, _v| z.abs()),
            plain!("|z'|", Reads::Rate, false, true, |_z, v| v.abs()),
        ]
    }
}

/// `sign`.
pub struct Sign;
impl BasisFamily for Sign {
    fn name(&self) -> &'static str {
        "sign"
    }
    fn members(&self, _z: f64, _v: f64) -> Vec<Box<dyn Basis>> {
        vec![
            plain!("sign(z')", Reads::Rate, true, false, |_z, v| sign(v)),
            plain!("sign(z)", Reads::Deformation, true, false, |z, _v| sign(z)),
        ]
    }
}

/// `products`.
pub struct Products;
impl BasisFamily for Products {
    fn name(&self) -> &'static str {
        "products"
    }
    fn members(&self, _z: f64, _v: f64) -> Vec<Box<dyn Basis>> {
        vec![
            plain!("z z'", Reads::Both, false, false, |z, v| z * v),
            plain!("|z| z'", Reads::Both, false, false, |z, v| z.abs() * v),
            plain!("z^2 z'", Reads::Both, false, false, |z, v| z * z * v),
        ]
    }
}

/// A switched family over the grid.
pub struct Grid {
    /// Registered name.
    pub name: &'static str,
    /// Shape.
    pub shape: Shape,
}

impl BasisFamily for Grid {
    fn name(&self) -> &'static str {
        self.name
    }
    fn members(&self, z_max: f64, _v: f64) -> Vec<Box<dyn Basis>> {
        let mut out: Vec<Box<dyn Basis>> = Vec::new();
        for g in GRID {
            let s = g * z_max;
            out.push(Box::new(Switched { shape: self.shape, s }));
            if self.shape == Shape::Kink {
                out.push(Box::new(Switched { shape: self.shape, s: -s }));
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn switched_members_have_their_shapes() {
        let dz = Switched { shape: Shape::DeadZone, s: 0.5 };
        assert_eq!([dz.eval(0.3, 0.0), dz.eval(1.0, 0.0), dz.eval(-2.0, 0.0)], [0.0, 0.5, -1.5]);
        let sat = Switched { shape: Shape::Saturation, s: 0.5 };
        assert_eq!([sat.eval(0.3, 0.0), sat.eval(1.0, 0.0), sat.eval(-2.0, 0.0)], [0.3, 0.5, -0.5]);
        let k = Switched { shape: Shape::Kink, s: -0.5 };
        assert_eq!([k.eval(0.3, 0.0), k.eval(-1.0, 0.0)], [0.0, -0.5]);
        assert!(k.with_switch(0.2).is_none());
        assert_eq!(k.with_switch(-0.7).unwrap().eval(-1.0, 0.0), -0.30000000000000004);
        assert_eq!(Grid { name: "pwl", shape: Shape::Kink }.members(1.0, 1.0).len(), 18);
    }
}
