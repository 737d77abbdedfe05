//! nuPlan's open-loop score (OLS, reference section 4) of predicted plans against the expert
//! on validation samples: at 1 Hz over 8 s, ADE / FDE / AHE / FHE averaged over the 3, 5 and
//! 8 s horizons, scored max(0, 1 - x / thr) with thresholds 8 m, 8 m, 0.8 rad, 0.8 rad, gated
//! by the miss rate (a frame misses a horizon when its largest error passes 6 / 8 / 16 m; the
//! gate is 1 when at most 30 % of frames miss, for every horizon), weighted 1, 1, 2, 2 / 6.
//! Each validation sample is one frame; the score is over all of them (soe-metrics scores the
//! same formula per scenario from SimLogs).

/// Horizons, s.
const HORIZONS: [usize; 3] = [3, 5, 8];
/// Miss thresholds per horizon, m.
const MISS: [f64; 3] = [6.0, 8.0, 16.0];

/// The open-loop score and its parts.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct OpenLoop {
    /// Mean ADE over horizons and frames, m.
    pub ade: f64,
    /// Mean FDE, m.
    pub fde: f64,
    /// Mean AHE, rad.
    pub ahe: f64,
    /// Mean FHE, rad.
    pub fhe: f64,
    /// Largest miss rate over the horizons.
    pub miss_rate: f64,
    /// The OLS in [0, 1].
    pub score: f64,
}

/// Frames of 8 poses `(x, y, heading)` at 1, 2, ..., 8 s, predicted and expert.
pub fn open_loop(pred: &[[[f64; 3]; 8]], expert: &[[[f64; 3]; 8]]) -> OpenLoop {
    let n = pred.len().min(expert.len());
    if n == 0 {
        return OpenLoop::default();
    }
    let (mut ade, mut fde, mut ahe, mut fhe) = (0.0, 0.0, 0.0, 0.0);
    let mut misses = [0usize; 3];
    for (p, e) in pred.iter().zip(expert).take(n) {
        let d: Vec<f64> = (0..8).map(|k| (p[k][0] - e[k][0]).hypot(p[k][1] - e[k][1])).collect();
        let h: Vec<f64> =
            (0..8).map(|k| soe_scenario::angle_diff(p[k][2], e[k][2]).abs()).collect();
        for (hi, &hz) in HORIZONS.iter().enumerate() {
            ade += d[..hz].iter().sum::<f64>() / hz as f64;
            fde += d[hz - 1];
            ahe += h[..hz].iter().sum::<f64>() / hz as f64;
            fhe += h[hz - 1];
            if d[..hz].iter().copied().fold(0.0, f64::max) > MISS[hi] {
                misses[hi] += 1;
            }
        }
    }
    let m = (n * HORIZONS.len()) as f64;
    let (ade, fde, ahe, fhe) = (ade / m, fde / m, ahe / m, fhe / m);
    let miss_rate = misses.iter().map(|&k| k as f64 / n as f64).fold(0.0, f64::max);
    let s = |x: f64, thr: f64| (1.0 - x / thr).max(0.0);
    let gate = if miss_rate <= 0.3 { 1.0 } else { 0.0 };
    let score = gate * (s(ade, 8.0) + s(fde, 8.0) + 2.0 * s(ahe, 0.8) + 2.0 * s(fhe, 0.8)) / 6.0;
    OpenLoop { ade, fde, ahe, fhe, miss_rate, score }
}

/// Frames at 1 Hz from `[B, S, C]` data (C = 3: x, y, heading; C = 4: x, y, cos, sin) whose S
/// steps span 8 s.
pub fn frames(data: &[f32], b: usize, s: usize, c: usize) -> Vec<[[f64; 3]; 8]> {
    let per = (s / 8).max(1);
    (0..b)
        .map(|i| {
            let mut f = [[0.0; 3]; 8];
            for (k, slot) in f.iter_mut().enumerate() {
                let j = ((k + 1) * per - 1).min(s - 1);
                let o = (i * s + j) * c;
                let h = if c >= 4 {
                    (data[o + 3] as f64).atan2(data[o + 2] as f64)
                } else {
                    data[o + 2] as f64
                };
                *slot = [data[o] as f64, data[o + 1] as f64, h];
            }
            f
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn perfect_plans_score_one_and_errors_score_by_the_formula() {
        let e: Vec<[[f64; 3]; 8]> = vec![[[1.0, 0.0, 0.0]; 8]; 4];
        assert_eq!(open_loop(&e, &e).score, 1.0);
        // Every point 2 m off, heading 0.2 rad off: ADE = FDE = 2, AHE = FHE = 0.2.
        let p: Vec<[[f64; 3]; 8]> = vec![[[1.0, 2.0, 0.2]; 8]; 4];
        let r = open_loop(&p, &e);
        assert!((r.ade - 2.0).abs() < 1e-12 && (r.fhe - 0.2).abs() < 1e-12 && r.miss_rate == 0.0);
        let want = (0.75 + 0.75 + 2.0 * 0.75 + 2.0 * 0.75) / 6.0;
        assert!((r.score - want).abs() < 1e-12);
        // 7 m off misses the 3 s horizon (6 m) in every frame: the gate closes.
        let far: Vec<[[f64; 3]; 8]> = vec![[[1.0, 7.0, 0.0]; 8]; 4];
        assert_eq!(open_loop(&far, &e).score, 0.0);
    }
}
