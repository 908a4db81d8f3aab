//! Sobol (LP-tau) low-discrepancy points in the unit cube, for planned
//! experiments: the method-selector's training design and the searchers'
//! initial coverage.
//!
//! Point $k$ in dimension $j$ is $x_{kj} = \bigoplus_i b_i(g_k) v_{ji} / 2^{32}$
//! with $g_k = k \oplus (k \gg 1)$ the Gray code of $k$ (Antonov-Saleev), so
//! each point costs one XOR per dimension. Direction numbers $v_{ji}$ follow
//! from the primitive polynomials and initial numbers of Joe and Kuo
//! (`new-joe-kuo-6.21201`), dimensions 2..=32; dimension 1 is van der Corput.
//! Every dimension's first $2^k$ points put exactly one point in each interval
//! $[i/2^k, (i+1)/2^k)$.

/// `(s, a, m_1..m_s)` of Joe and Kuo for dimensions 2, 3, ...
const JOE_KUO: [(u32, u32, &[u32]); 31] = [
    (1, 0, &[1]),
    (2, 1, &[1, 3]),
    (3, 1, &[1, 3, 1]),
    (3, 2, &[1, 1, 1]),
    (4, 1, &[1, 1, 3, 3]),
    (4, 4, &[1, 3, 5, 13]),
    (5, 2, &[1, 1, 5, 5, 17]),
    (5, 4, &[1, 1, 5, 5, 5]),
    (5, 7, &[1, 1, 7, 11, 19]),
    (5, 11, &[1, 1, 5, 1, 1]),
    (5, 13, &[1, 1, 1, 3, 11]),
    (5, 14, &[1, 3, 5, 5, 31]),
    (6, 1, &[1, 3, 3, 9, 7, 49]),
    (6, 13, &[1, 1, 1, 15, 21, 21]),
    (6, 16, &[1, 3, 1, 13, 27, 49]),
    (6, 19, &[1, 1, 1, 15, 7, 5]),
    (6, 22, &[1, 3, 1, 15, 13, 25]),
    (6, 25, &[1, 1, 5, 5, 19, 61]),
    (7, 1, &[1, 3, 7, 11, 23, 15, 103]),
    (7, 4, &[1, 3, 7, 13, 13, 15, 69]),
    (7, 7, &[1, 1, 3, 13, 7, 35, 63]),
    (7, 8, &[1, 3, 5, 9, 1, 25, 53]),
    (7, 14, &[1, 3, 1, 13, 9, 35, 107]),
    (7, 19, &[1, 3, 1, 5, 27, 61, 31]),
    (7, 21, &[1, 1, 5, 11, 19, 41, 61]),
    (7, 28, &[1, 3, 5, 3, 3, 13, 69]),
    (7, 31, &[1, 1, 7, 13, 1, 19, 1]),
    (7, 32, &[1, 3, 7, 5, 13, 19, 59]),
    (7, 37, &[1, 1, 3, 9, 25, 29, 41]),
    (7, 41, &[1, 3, 5, 13, 23, 1, 55]),
    (7, 42, &[1, 3, 7, 3, 13, 59, 17]),
];

/// The largest dimension supported.
pub const MAX_DIM: usize = JOE_KUO.len() + 1;

const BITS: usize = 32;

/// A Sobol sequence generator in `dim` dimensions (skips the all-zero first point).
#[derive(Debug, Clone)]
pub struct Sobol {
    v: Vec<[u32; BITS]>,
    x: Vec<u32>,
    k: u64,
}

impl Sobol {
    /// A generator in `dim` dimensions; `None` if `dim` is 0 or above [`MAX_DIM`].
    pub fn new(dim: usize) -> Option<Sobol> {
        if dim == 0 || dim > MAX_DIM {
            return None;
        }
        let mut v = Vec::with_capacity(dim);
        let mut first = [0u32; BITS];
        for (i, vi) in first.iter_mut().enumerate() {
            *vi = 1 << (BITS - 1 - i);
        }
        v.push(first);
        for &(s, a, m) in JOE_KUO.iter().take(dim - 1) {
            let s = s as usize;
            let mut d = [0u32; BITS];
            for i in 0..BITS.min(s) {
                d[i] = m[i] << (BITS - 1 - i);
            }
            for i in s..BITS {
                let mut x = d[i - s] ^ (d[i - s] >> s);
                for k in 1..s {
                    if (a >> (s - 1 - k)) & 1 == 1 {
                        x ^= d[i - k];
                    }
                }
                d[i] = x;
            }
            v.push(d);
        }
        Some(Sobol { v, x: vec![0; dim], k: 0 })
    }

    /// The dimension.
    pub fn dim(&self) -> usize {
        self.x.len()
    }

    /// The next point in `[0, 1)^dim`.
    pub fn next_point(&mut self) -> Vec<f64> {
        // the rightmost zero bit of k selects the direction number (Gray code order)
        let c = (!self.k).trailing_zeros() as usize;
        self.k += 1;
        let c = c.min(BITS - 1);
        for (x, v) in self.x.iter_mut().zip(&self.v) {
            *x ^= v[c];
        }
        self.x.iter().map(|&x| x as f64 / (1u64 << BITS) as f64).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_dimension_is_stratified_in_dyadic_intervals() {
        for k in [1u32, 4, 7, 10] {
            let count = 1usize << k;
            let mut s = Sobol::new(MAX_DIM).unwrap();
            // the all-zero point is skipped, so check points 1..2^k together with the origin
            let mut pts = vec![vec![0.0; MAX_DIM]];
            pts.extend((1..count).map(|_| s.next_point()));
            for j in 0..MAX_DIM {
                let mut seen = vec![false; count];
                for p in &pts {
                    let cell = (p[j] * count as f64) as usize;
                    assert!(!seen[cell], "dimension {j}, 2^{k} points: cell {cell} twice");
                    seen[cell] = true;
                }
            }
        }
    }

    #[test]
    fn the_first_points_are_the_published_ones() {
        // Joe and Kuo's sequence (dimension 1..3) starts 0.5,0.5,0.5; 0.75,0.25,0.25; 0.25,0.75,0.75; 0.375,0.375,0.625
        let mut s = Sobol::new(3).unwrap();
        let want = [[0.5, 0.5, 0.5], [0.75, 0.25, 0.25], [0.25, 0.75, 0.75], [0.375, 0.375, 0.625]];
        for w in want {
            assert_eq!(s.next_point(), w.to_vec());
        }
    }

    #[test]
    fn two_dimensional_projections_are_nets_of_quality_zero_for_the_first_pair() {
        // dimensions 1 and 2 form a (0, m, 2)-net in base 2: each elementary box of area 2^-m holds one point
        let m = 8;
        let count = 1usize << m;
        let mut s = Sobol::new(2).unwrap();
        let mut pts = vec![vec![0.0, 0.0]];
        pts.extend((1..count).map(|_| s.next_point()));
        for a in 0..=m {
            let (nx, ny) = (1usize << a, 1usize << (m - a));
            let mut seen = vec![false; count];
            for p in &pts {
                let cell = (p[0] * nx as f64) as usize * ny + (p[1] * ny as f64) as usize;
                assert!(!seen[cell], "box {a}: cell {cell} twice");
                seen[cell] = true;
            }
        }
    }
}
