//! Leave-one-out validation of an atlas: each node interior along some axis is predicted
//! from its neighbours alone and compared with its own DEM realizations.
//!
//! For node `i` and value `K`: the prediction `p_i` is the mean over the axes along which `i`
//! is interior of the linear interpolation between its two neighbours ([`super::grid`]); the
//! residual is `p_i − m_i`, `m_i` the node's DEM mean. It counts as covered when
//! `|p_i − m_i| ≤ 2·σ_i` with `σ_i² = s_i² + e_i²`: `s_i` the realization spread
//! interpolated the same way, `e_i` the RMS residual over the *other* interior nodes (so no
//! node vouches for its own error). The table also gives the coverage by the spread alone.

use serde::Serialize;

use super::Atlas;
use super::grid::{loo_along, node_count};

/// One row of the validation table.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ValidationRow {
    /// The value's key.
    pub key: String,
    /// Interior nodes compared.
    pub nodes: usize,
    /// RMS of the residuals.
    pub rms_error: f64,
    /// Largest residual.
    pub max_error: f64,
    /// Mean realization spread over those nodes.
    pub mean_spread: f64,
    /// Mean of the DEM means (for scale).
    pub mean_value: f64,
    /// Share of nodes with |residual| ≤ 2·sqrt(spread² + e²).
    pub within_2_sigma: f64,
    /// Share of nodes with |residual| ≤ 2·spread.
    pub within_2_spread: f64,
}

/// The scalars a table shows by default: the paper's statistics and the lander's response.
pub const MAIN_KEYS: [&str; 7] = [
    "cloud_top_at_peak_m",
    "peak_levitated_count",
    "scale_height_m",
    "max_height_m",
    "flight_time_s",
    "lander_penetration_m",
    "lander_slide_m",
];

/// Leave-one-out over every scalar of the atlas (in layout order).
pub fn validate(atlas: &Atlas) -> Vec<ValidationRow> {
    let axes = &atlas.header.axes;
    let body = &atlas.body;
    let mean = |n: usize| -> &[f64] { &body.mean[n] };
    let spread = |n: usize| -> &[f64] { &body.spread[n] };
    type Values<'b> = dyn Fn(usize) -> &'b [f64] + 'b;
    // Per interior node: its DEM mean, the LOO prediction of the mean and of the spread.
    let mut rows: Vec<(usize, Vec<f64>, Vec<f64>)> = Vec::new();
    for node in 0..node_count(axes) {
        let along: Vec<usize> = (0..axes.len())
            .filter(|&a| loo_along(axes, node, a, &mean).is_some())
            .collect();
        if along.is_empty() {
            continue;
        }
        let avg = |f: &Values| -> Vec<f64> {
            let preds: Vec<Vec<f64>> = along
                .iter()
                .map(|&a| loo_along(axes, node, a, f).expect("interior"))
                .collect();
            (0..preds[0].len())
                .map(|j| preds.iter().map(|p| p[j]).sum::<f64>() / preds.len() as f64)
                .collect()
        };
        rows.push((node, avg(&mean), avg(&spread)));
    }
    let l = &atlas.header.layout;
    l.scalars
        .iter()
        .enumerate()
        .map(|(j, key)| {
            let res: Vec<f64> = rows
                .iter()
                .map(|(n, p, _)| p[j] - body.mean[*n][j])
                .collect();
            let n = res.len();
            let sq: f64 = res.iter().map(|r| r * r).sum();
            let mut within = 0;
            let mut within_spread = 0;
            for (k, (_, _, s)) in rows.iter().enumerate() {
                let others = if n > 1 {
                    ((sq - res[k] * res[k]) / (n - 1) as f64).max(0.0).sqrt()
                } else {
                    0.0
                };
                let sigma = s[j].hypot(others);
                if res[k].abs() <= 2.0 * sigma {
                    within += 1;
                }
                if res[k].abs() <= 2.0 * s[j] {
                    within_spread += 1;
                }
            }
            let share = |c: usize| {
                if n == 0 {
                    f64::NAN
                } else {
                    c as f64 / n as f64
                }
            };
            ValidationRow {
                key: key.clone(),
                nodes: n,
                rms_error: if n == 0 {
                    f64::NAN
                } else {
                    (sq / n as f64).sqrt()
                },
                max_error: res.iter().fold(0.0, |m: f64, r| m.max(r.abs())),
                mean_spread: if n == 0 {
                    f64::NAN
                } else {
                    rows.iter().map(|(_, _, s)| s[j]).sum::<f64>() / n as f64
                },
                mean_value: if n == 0 {
                    f64::NAN
                } else {
                    rows.iter().map(|(nd, _, _)| body.mean[*nd][j]).sum::<f64>() / n as f64
                },
                within_2_sigma: share(within),
                within_2_spread: share(within_spread),
            }
        })
        .collect()
}

/// The table as text (`keys` only, or the main ones).
pub fn table(rows: &[ValidationRow], keys: Option<&[&str]>) -> String {
    let keys = keys.unwrap_or(&MAIN_KEYS);
    let mut s = format!(
        "{:<24} {:>5} {:>12} {:>12} {:>12} {:>12} {:>9} {:>9}\n",
        "value", "nodes", "mean", "rms error", "max error", "spread", "in 2σ", "in 2s"
    );
    for r in rows.iter().filter(|r| keys.contains(&r.key.as_str())) {
        s += &format!(
            "{:<24} {:>5} {:>12.4e} {:>12.4e} {:>12.4e} {:>12.4e} {:>8.0}% {:>8.0}%\n",
            r.key,
            r.nodes,
            r.mean_value,
            r.rms_error,
            r.max_error,
            r.mean_spread,
            100.0 * r.within_2_sigma,
            100.0 * r.within_2_spread
        );
    }
    s
}
