//! Savitzky-Golay smoothing and derivatives exactly as `scipy.signal.savgol_filter` computes
//! them with `mode='interp'` (scipy 1.9, the version the devkit pins), plus numpy's rounding.
//!
//! The comfort metrics are defined through this filter (window 8 and 15 for accelerations and
//! jerks, 5 for yaw), so a different smoother would give different pass/fail decisions near
//! the bounds. Rules reproduced:
//! - interior output `i` is the least-squares polynomial over samples `i - (w-1)/2 ..` (w of
//!   them) evaluated at local position `(w-1)/2`; for an even window that is `i + 0.5`;
//! - the first and last `w/2` outputs come from one polynomial fitted to the first / last `w`
//!   samples (`np.polyfit`), evaluated (or differentiated) at their positions;
//! - derivatives are divided by `delta^deriv`.
//!
//! The coefficients are computed here by least squares on centred positions (normal
//! equations of a Vandermonde matrix), which equals scipy's `lstsq` solution up to rounding.

use crate::error::MetricError;

/// The least-squares fit of a degree-`polyorder` polynomial to `window` samples at positions
/// `0..window`, as a linear map from the samples to any derivative at any position.
#[derive(Debug, Clone)]
pub struct LsFit {
    window: usize,
    polyorder: usize,
    /// Centred positions (they keep the normal matrix well conditioned).
    u: Vec<f64>,
    centre: f64,
    normal: Vec<f64>,
}

impl LsFit {
    /// Builds the normal matrix of the fit.
    pub fn new(window: usize, polyorder: usize) -> Result<Self, MetricError> {
        if polyorder >= window {
            return Err(MetricError::WindowTooShort { window, polyorder });
        }
        let m = polyorder + 1;
        let centre = (window as f64 - 1.0) / 2.0;
        let u: Vec<f64> = (0..window).map(|j| j as f64 - centre).collect();
        let mut normal = vec![0.0; m * m];
        let mut pw = vec![1.0; 2 * m - 1];
        for &uj in &u {
            for k in 1..pw.len() {
                pw[k] = pw[k - 1] * uj;
            }
            for a in 0..m {
                for b in 0..m {
                    normal[a * m + b] += pw[a + b];
                }
            }
        }
        Ok(Self { window, polyorder, u, centre, normal })
    }

    /// The weights `c` such that `sum_j c[j] * y[j]` is the `deriv`-th derivative (in sample
    /// units) of the fitted polynomial at local position `t`.
    pub fn weights(&self, deriv: usize, t: f64) -> Result<Vec<f64>, MetricError> {
        if deriv > self.polyorder {
            return Ok(vec![0.0; self.window]);
        }
        let m = self.polyorder + 1;
        // Right-hand side: d^deriv/du^deriv of u^k at the evaluation point.
        let ue = t - self.centre;
        let mut rhs = vec![0.0; m];
        for (k, r) in rhs.iter_mut().enumerate().skip(deriv) {
            let falling: f64 = ((k - deriv + 1)..=k).map(|v| v as f64).product();
            *r = falling * ue.powi((k - deriv) as i32);
        }
        let z = solve(&mut self.normal.clone(), &mut rhs, m)?;
        Ok(self
            .u
            .iter()
            .map(|&uj| {
                let mut acc = 0.0;
                let mut p = 1.0;
                for zk in &z {
                    acc += zk * p;
                    p *= uj;
                }
                acc
            })
            .collect())
    }
}

/// The weights `c` such that `sum_j c[j] * y[j]` is the `deriv`-th derivative (in sample units)
/// at local position `t` of the degree-`polyorder` least-squares polynomial through the
/// samples `y[0..window]` placed at positions `0..window`.
pub fn fit_weights(
    window: usize,
    polyorder: usize,
    deriv: usize,
    t: f64,
) -> Result<Vec<f64>, MetricError> {
    LsFit::new(window, polyorder)?.weights(deriv, t)
}

/// Gaussian elimination with partial pivoting on an `m x m` row-major system.
fn solve(a: &mut [f64], b: &mut [f64], m: usize) -> Result<Vec<f64>, MetricError> {
    for col in 0..m {
        let piv = (col..m)
            .max_by(|&i, &j| a[i * m + col].abs().total_cmp(&a[j * m + col].abs()))
            .unwrap_or(col);
        if a[piv * m + col].abs() < 1e-300 {
            return Err(MetricError::Singular);
        }
        if piv != col {
            for k in 0..m {
                a.swap(piv * m + k, col * m + k);
            }
            b.swap(piv, col);
        }
        for row in col + 1..m {
            let f = a[row * m + col] / a[col * m + col];
            for k in col..m {
                a[row * m + k] -= f * a[col * m + k];
            }
            b[row] -= f * b[col];
        }
    }
    let mut x = vec![0.0; m];
    for row in (0..m).rev() {
        let mut acc = b[row];
        for k in row + 1..m {
            acc -= a[row * m + k] * x[k];
        }
        x[row] = acc / a[row * m + row];
    }
    Ok(x)
}

/// scipy's `savgol_coeffs(window, polyorder, deriv, delta, use='dot')`: weights over one
/// window for its centre position (`(w-1)/2`, i.e. `w/2 - 0.5` for even windows).
pub fn savgol_coeffs(
    window: usize,
    polyorder: usize,
    deriv: usize,
    delta: f64,
) -> Result<Vec<f64>, MetricError> {
    let scale = delta.powi(deriv as i32);
    Ok(fit_weights(window, polyorder, deriv, (window as f64 - 1.0) / 2.0)?
        .into_iter()
        .map(|c| c / scale)
        .collect())
}

/// `scipy.signal.savgol_filter(x, window, polyorder, deriv, delta, mode='interp')`.
pub fn savgol_filter(
    x: &[f64],
    window: usize,
    polyorder: usize,
    deriv: usize,
    delta: f64,
) -> Result<Vec<f64>, MetricError> {
    let n = x.len();
    if polyorder >= window {
        return Err(MetricError::WindowTooShort { window, polyorder });
    }
    if window > n {
        return Err(MetricError::WindowLongerThanSignal { window, len: n });
    }
    let scale = delta.powi(deriv as i32);
    let half = window / 2;
    let back = (window - 1) / 2;
    let mut y = vec![0.0; n];
    let fit = LsFit::new(window, polyorder)?;
    let centre: Vec<f64> =
        fit.weights(deriv, (window as f64 - 1.0) / 2.0)?.into_iter().map(|c| c / scale).collect();
    for (i, yi) in y.iter_mut().enumerate().take(n - half).skip(half) {
        let s = i - back;
        *yi = centre.iter().zip(&x[s..s + window]).map(|(c, v)| c * v).sum();
    }
    // Edges: one polynomial over the first (last) `window` samples.
    for (i, yi) in y.iter_mut().enumerate().take(half) {
        let w = fit.weights(deriv, i as f64)?;
        *yi = w.iter().zip(&x[..window]).map(|(c, v)| c * v).sum::<f64>() / scale;
    }
    let s = n - window;
    for (i, yi) in y.iter_mut().enumerate().skip(n - half) {
        let w = fit.weights(deriv, (i - s) as f64)?;
        *yi = w.iter().zip(&x[s..]).map(|(c, v)| c * v).sum::<f64>() / scale;
    }
    Ok(y)
}

/// `np.round(x, decimals)`: scale, round half to even, unscale.
pub fn round_decimals(x: f64, decimals: i32) -> f64 {
    let f = 10f64.powi(decimals);
    (x * f).round_ties_even() / f
}

/// Rounds every element (see [`round_decimals`]).
pub fn round_all(v: &mut [f64], decimals: i32) {
    for x in v {
        *x = round_decimals(*x, decimals);
    }
}

/// The devkit's `phase_unwrap`: `h - 2*pi*cumsum(round(diff(h) / 2*pi))`, with numpy's
/// half-to-even rounding.
pub fn phase_unwrap(h: &[f64]) -> Vec<f64> {
    let two_pi = 2.0 * std::f64::consts::PI;
    let mut adj = 0.0;
    let mut out = Vec::with_capacity(h.len());
    for (i, &v) in h.iter().enumerate() {
        if i > 0 {
            adj += ((v - h[i - 1]) / two_pi).round_ties_even();
        }
        out.push(v - two_pi * adj);
    }
    out
}

/// The devkit's `approximate_derivatives`: `savgol_filter(y, min(w, n), p, deriv,
/// delta = mean(diff(x)))`, refusing time stamps that do not increase.
pub fn approximate_derivatives(
    y: &[f64],
    x: &[f64],
    window: usize,
    polyorder: usize,
    deriv: usize,
) -> Result<Vec<f64>, MetricError> {
    let w = window.min(x.len());
    if polyorder >= w {
        return Err(MetricError::WindowTooShort { window: w, polyorder });
    }
    if x.windows(2).any(|p| p[1] - p[0] <= 0.0) {
        return Err(MetricError::NonIncreasingTime);
    }
    // `np.mean` of an empty diff is NaN; unreachable here since w > polyorder >= 1 samples.
    let dx = mean_diff(x).unwrap_or(f64::NAN);
    savgol_filter(y, w, polyorder, deriv, dx)
}

/// `np.mean(np.diff(x))`: the mean sample spacing (`None` for fewer than two samples).
pub fn mean_diff(x: &[f64]) -> Option<f64> {
    if x.len() < 2 {
        return None;
    }
    let d: Vec<f64> = x.windows(2).map(|p| p[1] - p[0]).collect();
    Some(crate::stats::mean(&d))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: &[f64], b: &[f64], tol: f64) {
        assert_eq!(a.len(), b.len());
        for (i, (x, y)) in a.iter().zip(b).enumerate() {
            assert!((x - y).abs() <= tol * (1.0 + y.abs()), "index {i}: {x} vs {y}");
        }
    }

    #[test]
    fn even_window_coefficients() {
        let c = savgol_coeffs(8, 2, 0, 1.0).unwrap();
        let expect: Vec<f64> =
            [-3.0, 3.0, 7.0, 9.0, 9.0, 7.0, 3.0, -3.0].iter().map(|v| v / 32.0).collect();
        close(&c, &expect, 1e-14);
    }

    #[test]
    fn odd_window_textbook_coefficients() {
        // The classic 5-point quadratic smoother (-3, 12, 17, 12, -3)/35 and first-derivative
        // stencil (-2, -1, 0, 1, 2)/10.
        let c = savgol_coeffs(5, 2, 0, 1.0).unwrap();
        let e: Vec<f64> = [-3.0, 12.0, 17.0, 12.0, -3.0].iter().map(|v| v / 35.0).collect();
        close(&c, &e, 1e-14);
        let d = savgol_coeffs(5, 2, 1, 0.5).unwrap();
        let e: Vec<f64> = [-2.0, -1.0, 0.0, 1.0, 2.0].iter().map(|v| v / 10.0 / 0.5).collect();
        close(&d, &e, 1e-13);
    }

    #[test]
    fn polynomials_are_reproduced_exactly() {
        // A quadratic lies in the span of every degree->=2 fit: the smoother returns it (for the
        // even window at the sample positions, edges included) and its derivatives exactly.
        let dt = 0.1;
        let f = |t: f64| 0.7 - 1.3 * t + 2.1 * t * t;
        let t: Vec<f64> = (0..20).map(|k| k as f64 * dt).collect();
        let y: Vec<f64> = t.iter().map(|&t| f(t)).collect();
        let s = savgol_filter(&y, 7, 2, 0, dt).unwrap();
        close(&s, &y, 1e-12);
        let d1 = savgol_filter(&y, 15, 2, 1, dt).unwrap();
        let e1: Vec<f64> = t.iter().map(|&t| -1.3 + 4.2 * t).collect();
        close(&d1, &e1, 1e-10);
        let d2 = savgol_filter(&y, 5, 3, 2, dt).unwrap();
        close(&d2, &[4.2; 20], 1e-9);
        // Even window: interior outputs are the fit at i + 0.5, edges at i.
        let e = savgol_filter(&y, 8, 2, 0, 1.0).unwrap();
        for (i, v) in e.iter().enumerate() {
            let pos = if (4..16).contains(&i) { i as f64 + 0.5 } else { i as f64 };
            assert!((v - f(pos * dt)).abs() < 1e-12, "i={i}");
        }
    }

    #[test]
    fn matches_scipy_1_9_on_a_rough_signal() {
        // Reference values printed by scipy 1.9.3 (numpy 1.23.4) for this input.
        let x = [0.3, -1.2, 2.5, 0.7, 1.1, -0.4, 3.3, 2.2, 0.0, -2.1, 1.4, 0.9];
        let s = savgol_filter(&x, 8, 2, 0, 1.0).unwrap();
        let e = [
            0.09583333333333349,
            0.2696428571428574,
            0.4946428571428575,
            0.7708333333333337,
            1.6249999999999991,
            1.5656249999999992,
            1.1687499999999993,
            0.7874999999999996,
            0.7238095238095236,
            0.5999999999999996,
            0.4809523809523806,
            0.36666666666666625,
        ];
        close(&s, &e, 1e-12);
        let d = savgol_filter(&x, 5, 3, 2, 0.1).unwrap();
        let e = [
            275.714285714287,
            125.71428571428613,
            -24.28571428571432,
            -117.1428571428572,
            130.0,
            31.428571428571402,
            -88.57142857142867,
            -181.4285714285715,
            132.8571428571429,
            128.57142857142858,
            -76.42857142857088,
            -281.42857142856957,
        ];
        close(&d, &e, 1e-11);
        let d = savgol_filter(&x, 12, 2, 1, 0.1).unwrap();
        assert!((d[0] - 3.8284215784215734).abs() < 1e-11);
        assert!((d[11] + 3.737512487512485).abs() < 1e-11);
    }

    #[test]
    fn refuses_what_scipy_refuses() {
        assert!(savgol_filter(&[1.0, 2.0], 2, 2, 0, 1.0).is_err());
        assert!(savgol_filter(&[1.0, 2.0, 3.0], 5, 2, 0, 1.0).is_err());
        assert!(approximate_derivatives(&[1.0, 2.0, 3.0], &[0.0, 1.0, 1.0], 5, 2, 1).is_err());
    }

    #[test]
    fn numpy_rounding_and_unwrap() {
        assert_eq!(round_decimals(0.125, 2), 0.12);
        assert_eq!(round_decimals(2.5, 0), 2.0);
        assert_eq!(round_decimals(-1.23456789123, 8), -1.23456789);
        let pi = std::f64::consts::PI;
        let u = phase_unwrap(&[3.0, -3.0, -2.9, 3.1]);
        assert!((u[1] - (-3.0 + 2.0 * pi)).abs() < 1e-12);
        assert!((u[3] - 3.1).abs() < 1e-12);
        // An exact half turn rounds to even: round(0.5) = 0, so no adjustment.
        let u = phase_unwrap(&[0.0, pi]);
        assert_eq!(u[1], pi);
    }
}
