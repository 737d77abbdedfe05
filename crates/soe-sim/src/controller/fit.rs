//! The devkit's velocity and curvature least-squares fits
//! (`tracker_utils.py::get_velocity_curvature_profiles_with_derivatives_from_poses`), solved
//! as banded systems in O(M) instead of the devkit's dense `pinv` in O(M^3).
//!
//! **Velocity fit.** The devkit's unknowns are `x = [v0, a_0 .. a_{M-2}]` with the model
//! `d_k ~ dt * c_k * s_k`, `s_k = v0 + dt * sum_{j<k} a_j`, `c_k = (cos th_k, sin th_k)`, and
//! the regulariser `jerk_penalty * ||D a||^2`. The map `x -> s` is a bijection
//! (`a_j = (s_{j+1} - s_j) / dt`), so the minimiser over `s` of the same objective,
//! `sum_k ||d_k - dt c_k s_k||^2 + (jerk_penalty / dt^2) ||D2 s||^2`, is the devkit's
//! velocity profile. Its normal equations `(diag(dt^2 |c_k|^2) + (jp/dt^2) D2^T D2) s =
//! dt * (c_k . d_k)` are pentadiagonal and symmetric positive definite (banded LDL^T).
//!
//! **Curvature fit.** Unknowns `[kappa0, kdot_0 .. kdot_{M-2}]`, model
//! `dtheta_k ~ v_k dt K_k`, `K_k = kappa0 + dt sum_{j<k} kdot_j`, regulariser
//! `diag(initial_curvature_penalty, curvature_rate_penalty, ...)`. In `K` it reads
//! `sum_k (w_k K_k - dtheta_k)^2 + icp K_0^2 + (crp/dt^2) sum_j (K_{j+1} - K_j)^2` with
//! `w_k = v_k dt`: tridiagonal SPD (Thomas algorithm).
//!
//! The devkit's `A^T A + lambda R^T R` is nonsingular (positive definite), so its `pinv` is
//! the inverse and both give the unique minimiser; the test module checks this against a
//! dense normal-equations solve.

use soe_scenario::geometry::{Pose, wrap_angle};

/// Fits the velocity profile (length `poses.len() - 1`, aligned with the first M sample
/// times) to poses sampled every `dt` seconds, as the devkit's
/// `_fit_initial_velocity_and_acceleration_profile` followed by the profile integration.
/// Needs at least 2 poses; returns an empty profile otherwise.
pub fn fit_velocity_profile(poses: &[Pose], dt: f64, jerk_penalty: f64) -> Vec<f64> {
    let m = poses.len().saturating_sub(1);
    let mut diag = Vec::with_capacity(m);
    let mut rhs = Vec::with_capacity(m);
    for k in 0..m {
        let (s, c) = poses[k].heading.sin_cos();
        let dx = poses[k + 1].x - poses[k].x;
        let dy = poses[k + 1].y - poses[k].y;
        diag.push(dt * dt * (c * c + s * s));
        rhs.push(dt * (c * dx + s * dy));
    }
    let mu = jerk_penalty / (dt * dt);
    let mut off1 = vec![0.0; m.saturating_sub(1)];
    let mut off2 = vec![0.0; m.saturating_sub(2)];
    // mu * D2^T D2: each second difference (s_j - 2 s_{j+1} + s_{j+2}) adds the outer
    // product of [1, -2, 1] at rows/columns j..j+2.
    for j in 0..m.saturating_sub(2) {
        diag[j] += mu;
        diag[j + 1] += 4.0 * mu;
        diag[j + 2] += mu;
        off1[j] += -2.0 * mu;
        off1[j + 1] += -2.0 * mu;
        off2[j] += mu;
    }
    solve_pentadiagonal_spd(&mut diag, &mut off1, &mut off2, &mut rhs);
    rhs
}

/// Fits the curvature profile (same length as `velocity`, i.e. `poses.len() - 1`) from the
/// wrapped heading increments and the fitted velocity, as the devkit's
/// `_fit_initial_curvature_and_curvature_rate_profile` followed by the profile integration.
pub fn fit_curvature_profile(
    poses: &[Pose],
    velocity: &[f64],
    dt: f64,
    curvature_rate_penalty: f64,
    initial_curvature_penalty: f64,
) -> Vec<f64> {
    let m = velocity.len().min(poses.len().saturating_sub(1));
    let lambda = curvature_rate_penalty / (dt * dt);
    let mut diag = Vec::with_capacity(m);
    let mut rhs = Vec::with_capacity(m);
    for k in 0..m {
        let w = velocity[k] * dt;
        let dtheta = wrap_angle(poses[k + 1].heading - poses[k].heading);
        diag.push(w * w);
        rhs.push(w * dtheta);
    }
    let mut off = vec![0.0; m.saturating_sub(1)];
    for j in 0..m.saturating_sub(1) {
        diag[j] += lambda;
        diag[j + 1] += lambda;
        off[j] = -lambda;
    }
    if let Some(d0) = diag.first_mut() {
        *d0 += initial_curvature_penalty;
    }
    solve_tridiagonal_spd(&mut diag, &mut off, &mut rhs);
    rhs
}

/// Solves a symmetric positive definite tridiagonal system in place (Thomas algorithm, i.e.
/// LDL^T without pivoting, stable for SPD matrices). `diag` has n entries, `off` n-1 (the
/// super- and sub-diagonal); the solution replaces `rhs`; `diag` and `off` are overwritten.
pub(crate) fn solve_tridiagonal_spd(diag: &mut [f64], off: &mut [f64], rhs: &mut [f64]) {
    let n = diag.len();
    if n == 0 {
        return;
    }
    // Factor: l_i = off_{i-1} / d_{i-1}; d_i -= l_i * off_{i-1}. Forward substitution.
    for i in 1..n {
        let l = off[i - 1] / diag[i - 1];
        diag[i] -= l * off[i - 1];
        rhs[i] -= l * rhs[i - 1];
        off[i - 1] = l;
    }
    rhs[n - 1] /= diag[n - 1];
    for i in (0..n - 1).rev() {
        rhs[i] = rhs[i] / diag[i] - off[i] * rhs[i + 1];
    }
}

/// Solves a symmetric positive definite pentadiagonal system in place by banded LDL^T.
/// `diag` has n entries, `off1` n-1 (first off-diagonal), `off2` n-2 (second); the solution
/// replaces `rhs`; the bands are overwritten with the factors.
pub(crate) fn solve_pentadiagonal_spd(
    diag: &mut [f64],
    off1: &mut [f64],
    off2: &mut [f64],
    rhs: &mut [f64],
) {
    let n = diag.len();
    if n == 0 {
        return;
    }
    // L unit lower triangular with l1_i = L[i][i-1], l2_i = L[i][i-2] (stored in place of
    // off1[i-1], off2[i-2]); D stored in diag.
    for i in 0..n {
        let mut d = diag[i];
        let mut y = rhs[i];
        let mut l2 = 0.0;
        if i >= 2 {
            l2 = off2[i - 2] / diag[i - 2];
            d -= l2 * l2 * diag[i - 2];
            y -= l2 * rhs[i - 2];
        }
        if i >= 1 {
            let mut a = off1[i - 1];
            if i >= 2 {
                a -= l2 * diag[i - 2] * off1[i - 2];
            }
            let l1 = a / diag[i - 1];
            d -= l1 * l1 * diag[i - 1];
            y -= l1 * rhs[i - 1];
            off1[i - 1] = l1;
        }
        if i >= 2 {
            off2[i - 2] = l2;
        }
        diag[i] = d;
        rhs[i] = y;
    }
    for i in 0..n {
        rhs[i] /= diag[i];
    }
    for i in (0..n).rev() {
        let mut x = rhs[i];
        if i + 1 < n {
            x -= off1[i] * rhs[i + 1];
        }
        if i + 2 < n {
            x -= off2[i] * rhs[i + 2];
        }
        rhs[i] = x;
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::needless_range_loop)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Dense Gaussian elimination with partial pivoting (test reference only).
    fn dense_solve(mut a: Vec<Vec<f64>>, mut b: Vec<f64>) -> Vec<f64> {
        let n = b.len();
        for col in 0..n {
            let piv =
                (col..n).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs())).unwrap();
            a.swap(col, piv);
            b.swap(col, piv);
            for r in col + 1..n {
                let f = a[r][col] / a[col][col];
                for c in col..n {
                    a[r][c] -= f * a[col][c];
                }
                b[r] -= f * b[col];
            }
        }
        let mut x = vec![0.0; n];
        for i in (0..n).rev() {
            let s: f64 = (i + 1..n).map(|j| a[i][j] * x[j]).sum();
            x[i] = (b[i] - s) / a[i][i];
        }
        x
    }

    /// `A^T A + R^T R` and `A^T y` for a design matrix A (rows) and a regulariser R (rows).
    fn normal_equations(a: &[Vec<f64>], y: &[f64], r: &[Vec<f64>]) -> (Vec<Vec<f64>>, Vec<f64>) {
        let n = a[0].len();
        let mut m = vec![vec![0.0; n]; n];
        let mut rhs = vec![0.0; n];
        for (row, &yi) in a.iter().zip(y) {
            for i in 0..n {
                rhs[i] += row[i] * yi;
                for j in 0..n {
                    m[i][j] += row[i] * row[j];
                }
            }
        }
        for row in r {
            for i in 0..n {
                for j in 0..n {
                    m[i][j] += row[i] * row[j];
                }
            }
        }
        (m, rhs)
    }

    fn integrate(x: &[f64], dt: f64) -> Vec<f64> {
        let mut out = vec![x[0]];
        let mut acc = 0.0;
        for d in &x[1..] {
            acc += d * dt;
            out.push(x[0] + acc);
        }
        out
    }

    /// The devkit's fits, literally: dense A, R as in `tracker_utils.py`, normal equations.
    fn devkit_fit(poses: &[Pose], dt: f64, jp: f64, crp: f64, icp: f64) -> (Vec<f64>, Vec<f64>) {
        let m = poses.len() - 1;
        let mut a = Vec::new();
        let mut y = Vec::new();
        for k in 0..m {
            let (s, c) = poses[k].heading.sin_cos();
            let mut rx = vec![0.0; m];
            let mut ry = vec![0.0; m];
            rx[0] = c * dt;
            ry[0] = s * dt;
            for j in 1..=k {
                rx[j] = c * dt * dt;
                ry[j] = s * dt * dt;
            }
            a.push(rx);
            a.push(ry);
            y.push(poses[k + 1].x - poses[k].x);
            y.push(poses[k + 1].y - poses[k].y);
        }
        let sj = jp.sqrt();
        let r: Vec<Vec<f64>> = (0..m.saturating_sub(2))
            .map(|j| {
                let mut row = vec![0.0; m];
                row[1 + j] = -sj;
                row[2 + j] = sj;
                row
            })
            .collect();
        let (mm, rhs) = normal_equations(&a, &y, &r);
        let v = integrate(&dense_solve(mm, rhs), dt);

        let mut a = Vec::new();
        let mut y = Vec::new();
        for k in 0..m {
            let mut row = vec![0.0; m];
            row[0] = v[k] * dt;
            for j in 1..=k {
                row[j] = v[k] * dt * dt;
            }
            a.push(row);
            y.push(wrap_angle(poses[k + 1].heading - poses[k].heading));
        }
        let r: Vec<Vec<f64>> = (0..m)
            .map(|j| {
                let mut row = vec![0.0; m];
                row[j] = if j == 0 { icp.sqrt() } else { crp.sqrt() };
                row
            })
            .collect();
        let (mm, rhs) = normal_equations(&a, &y, &r);
        let kappa = integrate(&dense_solve(mm, rhs), dt);
        (v, kappa)
    }

    /// A noisy curved, accelerating pose sequence sampled every `dt`.
    fn curved_poses(seed: u64, n: usize, dt: f64) -> Vec<Pose> {
        let mut state = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        let mut rnd = move || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((state >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        };
        let (mut x, mut y, mut h, mut v, mut kappa) =
            (rnd() * 100.0, rnd() * 100.0, rnd() * 3.0, 5.0 + 5.0 * rnd(), 0.0);
        let mut out = Vec::with_capacity(n);
        for _ in 0..n {
            out.push(Pose::new(x + 0.02 * rnd(), y + 0.02 * rnd(), wrap_angle(h + 0.01 * rnd())));
            kappa = (kappa + 0.01 * rnd()).clamp(-0.1, 0.1);
            v = (v + 0.3 * rnd()).max(0.5);
            x += v * h.cos() * dt;
            y += v * h.sin() * dt;
            h += v * kappa * dt;
        }
        out
    }

    fn check_against_dense(seed: u64, n: usize) {
        let dt = 0.1;
        let poses = curved_poses(seed, n, dt);
        let v = fit_velocity_profile(&poses, dt, 1e-4);
        let k = fit_curvature_profile(&poses, &v, dt, 1e-2, 1e-10);
        let (vd, kd) = devkit_fit(&poses, dt, 1e-4, 1e-2, 1e-10);
        assert_eq!(v.len(), n - 1);
        assert_eq!(k.len(), n - 1);
        for i in 0..n - 1 {
            assert!((v[i] - vd[i]).abs() < 1e-8, "seed {seed} v[{i}]: {} vs {}", v[i], vd[i]);
            assert!((k[i] - kd[i]).abs() < 1e-8, "seed {seed} kappa[{i}]: {} vs {}", k[i], kd[i]);
        }
    }

    #[test]
    fn banded_fits_match_the_dense_devkit_solution() {
        // 81 resampled poses: an 8 s trajectory.
        check_against_dense(7, 81);
        // Degenerate sizes the devkit also accepts (M = 1, 2, 3).
        for n in 2..=4 {
            check_against_dense(11, n);
        }
    }

    #[test]
    fn banded_solvers_solve() {
        let mut d = vec![4.0, 5.0, 6.0, 7.0, 8.0];
        let mut o1 = vec![1.0, -1.0, 0.5, 2.0];
        let mut o2 = vec![0.3, 0.2, -0.4];
        let x_true = [1.0, -2.0, 3.0, 0.5, -1.5];
        let dense = |i: usize, j: usize| -> f64 {
            let (a, b) = (i.min(j), i.max(j));
            match b - a {
                0 => d[a],
                1 => o1[a],
                2 => o2[a],
                _ => 0.0,
            }
        };
        let mut b: Vec<f64> =
            (0..5).map(|i| (0..5).map(|j| dense(i, j) * x_true[j]).sum()).collect();
        solve_pentadiagonal_spd(&mut d, &mut o1, &mut o2, &mut b);
        for i in 0..5 {
            assert!((b[i] - x_true[i]).abs() < 1e-12);
        }
        let mut d = vec![4.0, 5.0, 6.0];
        let mut o = vec![1.0, -2.0];
        let mut b =
            vec![4.0 * 1.0 + 1.0 * 2.0, 1.0 + 5.0 * 2.0 - 2.0 * 3.0, -2.0 * 2.0 + 6.0 * 3.0];
        solve_tridiagonal_spd(&mut d, &mut o, &mut b);
        for (got, want) in b.iter().zip([1.0, 2.0, 3.0]) {
            assert!((got - want).abs() < 1e-12);
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(16))]
        #[test]
        fn banded_fits_match_dense_on_random_trajectories(seed in any::<u64>(), n in 2usize..90) {
            check_against_dense(seed, n);
        }
    }
}
