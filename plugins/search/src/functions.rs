//! A catalogue of standard multimodal test functions with their boxes and
//! global minima, for `imita search --function` and `imita bench-search`.
//!
//! The seed's function (001, section 2.1) is
//! $f(X) = \sum_i (X_i^2 - i X_i) + 40 \prod_j \sin X_j$: the printed formula
//! shows $+ i X_i$, but its stated global extreme
//! ($X^* = [-1.47, 1.54, 1.57, 1.59]$, $f = -42.93$, $m = 4$) belongs to $- i X_i$,
//! which is what `paper` computes.

use std::f64::consts::{E, PI};

use imita_core::Bounds;

/// A test function.
#[derive(Debug, Clone, Copy)]
pub struct TestFunction {
    /// Its name in the catalogue.
    pub name: &'static str,
    /// The dimension, if fixed.
    pub fixed_dim: Option<usize>,
    /// The dimension used when none is given.
    pub default_dim: usize,
    /// Box of dimension m.
    pub bounds: fn(usize) -> Bounds,
    /// The global minimum in dimension m.
    pub f_star: fn(usize) -> f64,
    /// The function.
    pub f: fn(&[f64]) -> f64,
}

impl TestFunction {
    /// The dimension to use for `asked` (None: the default); an error if the function's is fixed and differs.
    pub fn dim(&self, asked: Option<usize>) -> Result<usize, String> {
        match (self.fixed_dim, asked) {
            (Some(d), Some(a)) if a != d => {
                Err(format!("function {} is defined for m = {d} only, asked m = {a}", self.name))
            }
            (Some(d), _) => Ok(d),
            (None, Some(0)) => Err("--dim must be at least 1".into()),
            (None, Some(a)) => Ok(a),
            (None, None) => Ok(self.default_dim),
        }
    }
}

fn cube(lo: f64, hi: f64) -> impl Fn(usize) -> Bounds {
    move |m| Bounds { lower: vec![lo; m], upper: vec![hi; m] }
}

/// The seed's function, with `- i X_i`.
pub fn paper(x: &[f64]) -> f64 {
    let s: f64 = x.iter().enumerate().map(|(i, v)| v * v - (i + 1) as f64 * v).sum();
    s + 40.0 * x.iter().map(|v| v.sin()).product::<f64>()
}

const SHEKEL_A: [[f64; 4]; 10] = [
    [4.0, 4.0, 4.0, 4.0],
    [1.0, 1.0, 1.0, 1.0],
    [8.0, 8.0, 8.0, 8.0],
    [6.0, 6.0, 6.0, 6.0],
    [3.0, 7.0, 3.0, 7.0],
    [2.0, 9.0, 2.0, 9.0],
    [5.0, 5.0, 3.0, 3.0],
    [8.0, 1.0, 8.0, 1.0],
    [6.0, 2.0, 6.0, 2.0],
    [7.0, 3.6, 7.0, 3.6],
];
const SHEKEL_C: [f64; 10] = [0.1, 0.2, 0.2, 0.4, 0.4, 0.6, 0.3, 0.7, 0.5, 0.5];

fn shekel(x: &[f64], k: usize) -> f64 {
    -(0..k).map(|i| 1.0 / ((0..4).map(|j| (x[j] - SHEKEL_A[i][j]).powi(2)).sum::<f64>() + SHEKEL_C[i])).sum::<f64>()
}

const H_ALPHA: [f64; 4] = [1.0, 1.2, 3.0, 3.2];
const H3_A: [[f64; 3]; 4] = [[3.0, 10.0, 30.0], [0.1, 10.0, 35.0], [3.0, 10.0, 30.0], [0.1, 10.0, 35.0]];
const H3_P: [[f64; 3]; 4] =
    [[0.3689, 0.1170, 0.2673], [0.4699, 0.4387, 0.7470], [0.1091, 0.8732, 0.5547], [0.0381, 0.5743, 0.8828]];
const H6_A: [[f64; 6]; 4] = [
    [10.0, 3.0, 17.0, 3.5, 1.7, 8.0],
    [0.05, 10.0, 17.0, 0.1, 8.0, 14.0],
    [3.0, 3.5, 1.7, 10.0, 17.0, 8.0],
    [17.0, 8.0, 0.05, 10.0, 0.1, 14.0],
];
const H6_P: [[f64; 6]; 4] = [
    [0.1312, 0.1696, 0.5569, 0.0124, 0.8283, 0.5886],
    [0.2329, 0.4135, 0.8307, 0.3736, 0.1004, 0.9991],
    [0.2348, 0.1451, 0.3522, 0.2883, 0.3047, 0.6650],
    [0.4047, 0.8828, 0.8732, 0.5743, 0.1091, 0.0381],
];

fn hartmann3(x: &[f64]) -> f64 {
    -(0..4)
        .map(|i| H_ALPHA[i] * (-(0..3).map(|j| H3_A[i][j] * (x[j] - H3_P[i][j]).powi(2)).sum::<f64>()).exp())
        .sum::<f64>()
}

fn hartmann6(x: &[f64]) -> f64 {
    -(0..4)
        .map(|i| H_ALPHA[i] * (-(0..6).map(|j| H6_A[i][j] * (x[j] - H6_P[i][j]).powi(2)).sum::<f64>()).exp())
        .sum::<f64>()
}

fn rastrigin(x: &[f64]) -> f64 {
    10.0 * x.len() as f64 + x.iter().map(|v| v * v - 10.0 * (2.0 * PI * v).cos()).sum::<f64>()
}

const SCHWEFEL_X: f64 = 420.968_746_359_982;

fn schwefel(x: &[f64]) -> f64 {
    418.982_887_272_433_8 * x.len() as f64 - x.iter().map(|v| v * v.abs().sqrt().sin()).sum::<f64>()
}

fn griewank(x: &[f64]) -> f64 {
    let s: f64 = x.iter().map(|v| v * v).sum::<f64>() / 4000.0;
    let p: f64 = x.iter().enumerate().map(|(i, v)| (v / ((i + 1) as f64).sqrt()).cos()).product();
    1.0 + s - p
}

fn branin(x: &[f64]) -> f64 {
    let (b, c, t) = (5.1 / (4.0 * PI * PI), 5.0 / PI, 1.0 / (8.0 * PI));
    (x[1] - b * x[0] * x[0] + c * x[0] - 6.0).powi(2) + 10.0 * (1.0 - t) * x[0].cos() + 10.0
}

fn camel(x: &[f64]) -> f64 {
    let (a, b) = (x[0], x[1]);
    (4.0 - 2.1 * a * a + a.powi(4) / 3.0) * a * a + a * b + (-4.0 + 4.0 * b * b) * b * b
}

fn goldstein_price(x: &[f64]) -> f64 {
    let (a, b) = (x[0], x[1]);
    (1.0 + (a + b + 1.0).powi(2) * (19.0 - 14.0 * a + 3.0 * a * a - 14.0 * b + 6.0 * a * b + 3.0 * b * b))
        * (30.0
            + (2.0 * a - 3.0 * b).powi(2) * (18.0 - 32.0 * a + 12.0 * a * a + 48.0 * b - 36.0 * a * b + 27.0 * b * b))
}

fn ackley(x: &[f64]) -> f64 {
    let m = x.len() as f64;
    let s = (x.iter().map(|v| v * v).sum::<f64>() / m).sqrt();
    let c = x.iter().map(|v| (2.0 * PI * v).cos()).sum::<f64>() / m;
    -20.0 * (-0.2 * s).exp() - c.exp() + 20.0 + E
}

fn rosenbrock(x: &[f64]) -> f64 {
    x.windows(2).map(|w| 100.0 * (w[1] - w[0] * w[0]).powi(2) + (1.0 - w[0]).powi(2)).sum()
}

/// Ellipsoid of condition $10^6$: $\sum_i 10^{6 (i-1)/(m-1)} x_i^2$.
fn ellipsoid(x: &[f64]) -> f64 {
    let m = x.len();
    x.iter()
        .enumerate()
        .map(|(i, v)| if m > 1 { 10f64.powf(6.0 * i as f64 / (m - 1) as f64) * v * v } else { v * v })
        .sum()
}

/// Bent cigar: $x_1^2 + 10^6 \sum_{i > 1} x_i^2$.
fn bent_cigar(x: &[f64]) -> f64 {
    x[0] * x[0] + 1e6 * x[1..].iter().map(|v| v * v).sum::<f64>()
}

/// Schaffer's F7: $\left(\frac{1}{m-1} \sum_i \sqrt{s_i} (1 + \sin^2(50 s_i^{0.2}))\right)^2$,
/// $s_i = \sqrt{x_i^2 + x_{i+1}^2}$.
fn schaffer_f7(x: &[f64]) -> f64 {
    if x.len() < 2 {
        return x[0].abs();
    }
    let t: f64 = x
        .windows(2)
        .map(|w| {
            let s = (w[0] * w[0] + w[1] * w[1]).sqrt();
            s.sqrt() * (1.0 + (50.0 * s.powf(0.2)).sin().powi(2))
        })
        .sum::<f64>()
        / (x.len() - 1) as f64;
    t * t
}

/// Weierstrass: $\sum_i \sum_{k=0}^{20} a^k \cos(2\pi b^k (x_i + 1/2)) - m \sum_k a^k \cos(\pi b^k)$,
/// $a = 1/2$, $b = 3$: continuous, nowhere differentiable, minimum 0 at 0.
fn weierstrass(x: &[f64]) -> f64 {
    let (mut s, mut c) = (0.0, 0.0);
    let (mut ak, mut bk) = (1.0, 1.0);
    for _ in 0..=20 {
        s += ak * x.iter().map(|v| (2.0 * PI * bk * (v + 0.5)).cos()).sum::<f64>();
        c += ak * (PI * bk).cos();
        ak *= 0.5;
        bk *= 3.0;
    }
    s - x.len() as f64 * c
}

/// The functions of the catalogue that are not in the default bench suite (they serve the
/// transformed bench: ill-conditioned and non-separable landscapes).
pub const LANDSCAPES: [&str; 4] = ["ellipsoid", "bent-cigar", "schaffer-f7", "weierstrass"];

/// Where a function of the catalogue attains its minimum in dimension `m`, where known and
/// where the function may be moved: Schwefel's is left out, since beyond its box it falls
/// below its minimum (a moved copy would have no minimum of value f*).
pub fn x_star(name: &str, m: usize) -> Option<Vec<f64>> {
    match name {
        "rastrigin" | "griewank" | "ackley" | "ellipsoid" | "bent-cigar" | "schaffer-f7" | "weierstrass" => {
            Some(vec![0.0; m])
        }
        "rosenbrock" => Some(vec![1.0; m]),
        "paper" if m == 4 => Some(PAPER_X_STAR_4.to_vec()),
        _ => None,
    }
}

/// A catalogue function moved as BBOB moves its functions: $f_T(x) = f(x^* + R (x - x_{opt}))$,
/// $R$ a seeded random rotation (Gram-Schmidt on a Gaussian matrix) and $x_{opt}$ uniform
/// in $[-0.8, 0.8]$ of each half-side about the box's centre (seeded), so that the
/// minimum, of the same value, lies at $x_{opt}$ and its valleys run across the axes.
#[derive(Debug, Clone)]
pub struct Transformed {
    /// The function moved.
    pub base: TestFunction,
    /// Its dimension.
    pub m: usize,
    /// `None`: not moved (the base function as it is).
    r: Option<Vec<Vec<f64>>>,
    x_opt: Vec<f64>,
    z_star: Vec<f64>,
}

impl Transformed {
    /// `base` in dimension `m`, not moved (also a function whose minimizer is not known).
    pub fn identity(base: TestFunction, m: usize) -> Transformed {
        let x = x_star(base.name, m).unwrap_or_default();
        Transformed { base, m, r: None, x_opt: x.clone(), z_star: x }
    }

    /// Where the minimum is, if known.
    pub fn x_opt_known(&self) -> Option<&[f64]> {
        (!self.x_opt.is_empty()).then_some(self.x_opt.as_slice())
    }

    /// `base` in dimension `m`, rotated with seed `rotate` and shifted with seed `shift`
    /// (`None`: not rotated, not shifted).
    pub fn new(base: TestFunction, m: usize, rotate: Option<u64>, shift: Option<u64>) -> Result<Transformed, String> {
        use rand::{Rng, SeedableRng};
        let z_star = x_star(base.name, m).ok_or_else(|| {
            format!("function {} cannot be rotated or shifted: its minimizer is not known in closed form", base.name)
        })?;
        let mut r: Vec<Vec<f64>> = (0..m).map(|i| (0..m).map(|j| f64::from(u8::from(i == j))).collect()).collect();
        if let Some(seed) = rotate {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0x0726_0fa7_e5ee_d000);
            let mut rows: Vec<Vec<f64>> = Vec::with_capacity(m);
            while rows.len() < m {
                // Box-Muller Gaussians, then Gram-Schmidt against the rows so far
                let mut v: Vec<f64> = (0..m)
                    .map(|_| {
                        let (u1, u2): (f64, f64) = (rng.random::<f64>().max(1e-300), rng.random());
                        (-2.0 * u1.ln()).sqrt() * (2.0 * PI * u2).cos()
                    })
                    .collect();
                for q in &rows {
                    let d: f64 = v.iter().zip(q).map(|(a, b)| a * b).sum();
                    v.iter_mut().zip(q).for_each(|(a, b)| *a -= d * b);
                }
                let n = v.iter().map(|a| a * a).sum::<f64>().sqrt();
                if n > 1e-8 {
                    rows.push(v.into_iter().map(|a| a / n).collect());
                }
            }
            r = rows;
        }
        let b = (base.bounds)(m);
        let mut x_opt = z_star.clone();
        if let Some(seed) = shift {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0x5a1f_7ed0_0c0f_fee5);
            x_opt = (0..m)
                .map(|i| {
                    let (c, h) = (0.5 * (b.lower[i] + b.upper[i]), 0.5 * (b.upper[i] - b.lower[i]));
                    c + rng.random_range(-0.8..0.8) * h
                })
                .collect();
        }
        Ok(Transformed { base, m, r: Some(r), x_opt, z_star })
    }

    /// The moved function's value at `x`.
    pub fn eval(&self, x: &[f64]) -> f64 {
        let Some(r) = &self.r else { return (self.base.f)(x) };
        let d: Vec<f64> = x.iter().zip(&self.x_opt).map(|(a, b)| a - b).collect();
        let z: Vec<f64> = r
            .iter()
            .zip(&self.z_star)
            .map(|(row, zs)| zs + row.iter().zip(&d).map(|(a, b)| a * b).sum::<f64>())
            .collect();
        (self.base.f)(&z)
    }

    /// Its box (the base function's).
    pub fn bounds(&self) -> Bounds {
        (self.base.bounds)(self.m)
    }

    /// Its minimum (the base function's), attained at [`Transformed::x_opt`].
    pub fn f_star(&self) -> f64 {
        (self.base.f_star)(self.m)
    }

    /// Where the minimum is (empty for an unmoved function whose minimizer is not known).
    pub fn x_opt(&self) -> &[f64] {
        &self.x_opt
    }
}

/// The paper function's global minimum for m = 4, at [`PAPER_X_STAR_4`] (the
/// printed X* polished; the tests check it is a stationary point of value -42.93).
pub const PAPER_F_STAR_4: f64 = -42.925_768_556_253_33;
/// Where it is attained.
pub const PAPER_X_STAR_4: [f64; 4] =
    [-1.471_978_474_752_713_6, 1.543_479_805_036_888_3, 1.567_407_435_100_179_2, 1.591_338_784_154_782_4];

/// The catalogue.
pub fn catalogue() -> Vec<TestFunction> {
    fn zero(_: usize) -> f64 {
        0.0
    }
    vec![
        TestFunction {
            name: "paper",
            fixed_dim: Some(4),
            default_dim: 4,
            bounds: |m| cube(-10.0, 10.0)(m),
            f_star: |_| PAPER_F_STAR_4,
            f: paper,
        },
        TestFunction {
            name: "shekel5",
            fixed_dim: Some(4),
            default_dim: 4,
            bounds: |m| cube(0.0, 10.0)(m),
            f_star: |_| -10.153_199_679_058_23,
            f: |x| shekel(x, 5),
        },
        TestFunction {
            name: "shekel7",
            fixed_dim: Some(4),
            default_dim: 4,
            bounds: |m| cube(0.0, 10.0)(m),
            f_star: |_| -10.402_940_566_818_65,
            f: |x| shekel(x, 7),
        },
        TestFunction {
            name: "shekel10",
            fixed_dim: Some(4),
            default_dim: 4,
            bounds: |m| cube(0.0, 10.0)(m),
            f_star: |_| -10.536_409_816_692_04,
            f: |x| shekel(x, 10),
        },
        TestFunction {
            name: "hartmann3",
            fixed_dim: Some(3),
            default_dim: 3,
            bounds: |m| cube(0.0, 1.0)(m),
            f_star: |_| -3.862_779_787_332_663,
            f: hartmann3,
        },
        TestFunction {
            name: "hartmann6",
            fixed_dim: Some(6),
            default_dim: 6,
            bounds: |m| cube(0.0, 1.0)(m),
            f_star: |_| -3.322_368_011_415_515,
            f: hartmann6,
        },
        TestFunction {
            name: "rastrigin",
            fixed_dim: None,
            default_dim: 4,
            bounds: |m| cube(-5.12, 5.12)(m),
            f_star: zero,
            f: rastrigin,
        },
        TestFunction {
            name: "schwefel",
            fixed_dim: None,
            default_dim: 4,
            bounds: |m| cube(-500.0, 500.0)(m),
            f_star: |m| schwefel(&vec![SCHWEFEL_X; m]),
            f: schwefel,
        },
        TestFunction {
            name: "griewank",
            fixed_dim: None,
            default_dim: 4,
            bounds: |m| cube(-600.0, 600.0)(m),
            f_star: zero,
            f: griewank,
        },
        TestFunction {
            name: "branin",
            fixed_dim: Some(2),
            default_dim: 2,
            bounds: |_| Bounds { lower: vec![-5.0, 0.0], upper: vec![10.0, 15.0] },
            f_star: |_| 0.397_887_357_729_738_1,
            f: branin,
        },
        TestFunction {
            name: "camel",
            fixed_dim: Some(2),
            default_dim: 2,
            bounds: |_| Bounds { lower: vec![-3.0, -2.0], upper: vec![3.0, 2.0] },
            f_star: |_| -1.031_628_453_489_877,
            f: camel,
        },
        TestFunction {
            name: "goldstein-price",
            fixed_dim: Some(2),
            default_dim: 2,
            bounds: |m| cube(-2.0, 2.0)(m),
            f_star: |_| 3.0,
            f: goldstein_price,
        },
        TestFunction {
            name: "ackley",
            fixed_dim: None,
            default_dim: 4,
            bounds: |m| cube(-32.768, 32.768)(m),
            f_star: zero,
            f: ackley,
        },
        TestFunction {
            name: "rosenbrock",
            fixed_dim: None,
            default_dim: 4,
            bounds: |m| cube(-5.0, 10.0)(m),
            f_star: zero,
            f: rosenbrock,
        },
        TestFunction {
            name: "ellipsoid",
            fixed_dim: None,
            default_dim: 4,
            bounds: |m| cube(-5.0, 5.0)(m),
            f_star: zero,
            f: ellipsoid,
        },
        TestFunction {
            name: "bent-cigar",
            fixed_dim: None,
            default_dim: 4,
            bounds: |m| cube(-5.0, 5.0)(m),
            f_star: zero,
            f: bent_cigar,
        },
        TestFunction {
            name: "schaffer-f7",
            fixed_dim: None,
            default_dim: 4,
            bounds: |m| cube(-100.0, 100.0)(m),
            f_star: zero,
            f: schaffer_f7,
        },
        TestFunction {
            name: "weierstrass",
            fixed_dim: None,
            default_dim: 4,
            bounds: |m| cube(-0.5, 0.5)(m),
            f_star: zero,
            f: weierstrass,
        },
    ]
}

/// A function of the catalogue by name.
pub fn by_name(name: &str) -> Option<TestFunction> {
    catalogue().into_iter().find(|f| f.name == name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_rotated_and_shifted_function_keeps_its_minimum_at_the_moved_point() {
        for name in
            ["rastrigin", "griewank", "ackley", "rosenbrock", "ellipsoid", "bent-cigar", "schaffer-f7", "weierstrass"]
        {
            for m in [2, 4, 8] {
                for seed in 0..5 {
                    let base = by_name(name).unwrap();
                    let t = Transformed::new(base, m, Some(seed), Some(seed)).unwrap();
                    let b = t.bounds();
                    for i in 0..m {
                        let (c, h) = (0.5 * (b.lower[i] + b.upper[i]), 0.5 * (b.upper[i] - b.lower[i]));
                        assert!((t.x_opt()[i] - c).abs() <= 0.8 * h, "{name} {m} {seed}");
                    }
                    let at = t.eval(t.x_opt());
                    assert!((at - t.f_star()).abs() <= 1e-9 * (1.0 + t.f_star().abs()), "{name} {m} {seed}: {at}");
                    // the rotation is orthogonal: distances to the minimum are kept
                    let r = t.r.as_ref().unwrap();
                    for (i, a) in r.iter().enumerate() {
                        for (j, c) in r.iter().enumerate() {
                            let d: f64 = a.iter().zip(c).map(|(x, y)| x * y).sum();
                            assert!((d - f64::from(u8::from(i == j))).abs() < 1e-12);
                        }
                    }
                    // and it turns: not a permutation of the axes
                    assert!(r.iter().flatten().filter(|v| v.abs() > 1e-9).count() > m, "{name} {m} {seed}");
                }
            }
        }
        assert!(Transformed::new(by_name("shekel5").unwrap(), 4, Some(1), None).is_err());
    }

    #[test]
    fn the_papers_printed_extreme_belongs_to_minus_i_x_i() {
        let x = [-1.47, 1.54, 1.57, 1.59];
        assert!((paper(&x) - (-42.93)).abs() < 0.01, "{}", paper(&x));
        // with + i X_i the printed point is far from -42.93
        let plus: f64 = x.iter().enumerate().map(|(i, v)| v * v + (i + 1) as f64 * v).sum::<f64>()
            + 40.0 * x.iter().map(|v| v.sin()).product::<f64>();
        assert!((plus - (-42.93)).abs() > 10.0, "{plus}");
        // the stored minimum: its value there, a vanishing gradient (central differences), a positive curvature
        assert!((paper(&PAPER_X_STAR_4) - PAPER_F_STAR_4).abs() < 1e-12);
        for i in 0..4 {
            let h = 1e-6;
            let (mut a, mut b) = (PAPER_X_STAR_4, PAPER_X_STAR_4);
            a[i] += h;
            b[i] -= h;
            let g = (paper(&a) - paper(&b)) / (2.0 * h);
            assert!(g.abs() < 1e-6, "gradient {i}: {g}");
            assert!(paper(&a) + paper(&b) - 2.0 * PAPER_F_STAR_4 > 0.0);
        }
    }

    #[test]
    fn every_minimum_is_attained_at_its_known_point() {
        let at = |name: &str, x: &[f64]| (by_name(name).unwrap().f)(x) - (by_name(name).unwrap().f_star)(x.len());
        assert!(at("shekel5", &[4.00004, 4.00013, 4.00004, 4.00013]).abs() < 1e-4);
        assert!(at("hartmann3", &[0.114614, 0.555649, 0.852547]).abs() < 1e-5);
        assert!(at("hartmann6", &[0.20169, 0.150011, 0.476874, 0.275332, 0.311652, 0.6573]).abs() < 1e-5);
        assert!(at("branin", &[PI, 2.275]).abs() < 1e-6);
        assert!(at("camel", &[0.0898, -0.7126]).abs() < 1e-4);
        assert_eq!(at("goldstein-price", &[0.0, -1.0]), 0.0);
        assert!(at("rastrigin", &[0.0; 4]).abs() < 1e-12);
        assert!(at("ackley", &[0.0; 4]).abs() < 1e-12);
        assert!(at("rosenbrock", &[1.0; 4]).abs() < 1e-12);
        assert!(at("griewank", &[0.0; 4]).abs() < 1e-12);
        assert!((by_name("schwefel").unwrap().f_star)(4).abs() < 1e-3);
    }

    #[test]
    fn fixed_dimensions_are_enforced() {
        let f = by_name("branin").unwrap();
        assert_eq!(f.dim(None), Ok(2));
        assert!(f.dim(Some(3)).unwrap_err().contains("m = 2 only"));
        assert_eq!(by_name("rastrigin").unwrap().dim(Some(7)), Ok(7));
    }
}
