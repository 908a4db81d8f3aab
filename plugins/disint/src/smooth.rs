//! Savitzky-Golay smoothing of measured regressors: the value at each sample
//! is that of the least-squares cubic through the `2h + 1` samples around it.
//! Smoothing `z` and `z'` (not the force) removes most of the measurement
//! noise from the regressors, whose errors otherwise bias the coefficients
//! (errors in variables: `sign(z')` of a noisy rate flips near every reversal).

use nalgebra::{DMatrix, DVector};

/// The convolution weights of a cubic Savitzky-Golay filter of half-width `h`.
pub fn weights(h: usize) -> Vec<f64> {
    let n = 2 * h + 1;
    let order = 3.min(n - 1);
    let a = DMatrix::from_fn(n, order + 1, |i, k| (i as f64 - h as f64).powi(k as i32));
    let ata = a.transpose() * &a;
    let inv = ata.try_inverse().expect("a Vandermonde normal matrix of distinct points");
    // the value at the centre: first row of (A^T A)^-1 A^T
    let e0 = DVector::from_fn(order + 1, |k, _| if k == 0 { 1.0 } else { 0.0 });
    let w = a * (inv * e0);
    w.iter().copied().collect()
}

/// Smooth `x` with half-width `h`; the first and last `h` samples are dropped.
pub fn smooth(x: &[f64], h: usize) -> Vec<f64> {
    if h == 0 || x.len() <= 2 * h {
        return x.to_vec();
    }
    let w = weights(h);
    (h..x.len() - h).map(|i| w.iter().enumerate().map(|(k, wk)| wk * x[i + k - h]).sum()).collect()
}

/// A realization with smoothed `z` and `z'` (and the force cut to the same samples).
pub fn smooth_realization(r: &crate::select::Realization, h: usize) -> crate::select::Realization {
    if h == 0 || r.f.len() <= 2 * h {
        return r.clone();
    }
    crate::select::Realization {
        name: r.name.clone(),
        z: smooth(&r.z, h),
        v: smooth(&r.v, h),
        f: r.f[h..r.f.len() - h].to_vec(),
    }
}

/// The rms of white measurement noise in `x`, from what a half-width-5 cubic
/// filter removes: for white noise the removed part has variance
/// `sigma^2 (1 - w_0)`, `w_0` the filter's centre weight.
pub fn noise_level(x: &[f64]) -> f64 {
    let h = 5;
    if x.len() <= 2 * h + 1 {
        return 0.0;
    }
    let w0 = weights(h)[h];
    let s = smooth(x, h);
    let r2: f64 = s.iter().enumerate().map(|(k, v)| (x[k + h] - v).powi(2)).sum::<f64>() / s.len() as f64;
    (r2 / (1.0 - w0)).sqrt()
}

/// Drop the samples whose rate is within `k` noise levels of zero: there the
/// sign of the measured rate is noise, and a dry-friction force is static
/// (sticking), not `F_c sign(z')`.
pub fn drop_slow(r: &crate::select::Realization, k: f64) -> (crate::select::Realization, usize) {
    let band = k * noise_level(&r.v);
    let keep: Vec<usize> = (0..r.f.len()).filter(|&i| r.v[i].abs() >= band).collect();
    let dropped = r.f.len() - keep.len();
    let pick = |x: &[f64]| keep.iter().map(|&i| x[i]).collect::<Vec<f64>>();
    (crate::select::Realization { name: r.name.clone(), z: pick(&r.z), v: pick(&r.v), f: pick(&r.f) }, dropped)
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_noise_level_of_white_noise_on_a_smooth_signal() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let x: Vec<f64> = (0..20000)
            .map(|i| {
                let t = i as f64 * 0.002;
                let g =
                    (-2.0 * (1.0 - rng.random::<f64>()).ln()).sqrt() * (6.283185307179586 * rng.random::<f64>()).cos();
                (13.0 * t).sin() + 0.01 * g
            })
            .collect();
        let s = super::noise_level(&x);
        assert!((s - 0.01).abs() < 0.0005, "{s}");
    }

    use super::*;

    #[test]
    fn cubics_pass_unchanged_and_weights_sum_to_one() {
        let w = weights(4);
        assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        let x: Vec<f64> =
            (0..30).map(|i| 0.5 + 0.1 * i as f64 - 0.02 * (i as f64).powi(2) + 0.001 * (i as f64).powi(3)).collect();
        let y = smooth(&x, 4);
        for (k, v) in y.iter().enumerate() {
            assert!((v - x[k + 4]).abs() < 1e-9);
        }
    }
}
