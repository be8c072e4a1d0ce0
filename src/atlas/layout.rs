//! How a prediction's JSON becomes one vector of numbers and back, so that every output is
//! averaged and interpolated alike, and outputs a later predictor adds are carried without
//! code here.
//!
//! - **Scalars**: every numeric leaf (nested objects' too, by dotted key), except the wall
//!   times (`wall_time_s`, `phases`), which describe the machine, not the landing. A `null`
//!   (a fit that did not exist) counts as 0.
//! - **Series**: every array of numbers as long as `time_s`, resampled by linear
//!   interpolation in time onto the common grid `t_k = k·Δ`, `k = 1..K`, with `Δ` the
//!   configuration's `prediction.sample_interval_s` and `K·Δ` its horizon. Each run's samples
//!   sit at multiples of its own time step, which depends on its bed's smallest grain, so the
//!   grids of two realizations differ slightly. After a run's last sample the value is 0: the
//!   run ended because the dust was down.
//! - **Histograms** (`snapshots`): one per requested time (0 counts if the run ended before
//!   it), then the one at peak count, each as its time and its counts per band on bands of
//!   `prediction.height_band_m` from 0 (as many as the tallest of all runs).
//! - **Strings** (`end_reason`): not averaged; a node holds the most common value.

use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

/// Keys that are not part of the physics and are left out (wall-clock times).
pub const EXCLUDED: [&str; 2] = ["wall_time_s", "phases"];

/// The layout of the flattened vector.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Layout {
    /// Dotted keys of the scalars, in vector order.
    pub scalars: Vec<String>,
    /// Of those, the ones that are integer counts in a prediction.
    pub integer_scalars: Vec<String>,
    /// Dotted keys of the string leaves.
    pub strings: Vec<String>,
    /// Key of the sample times (`time_s`).
    pub time_key: String,
    /// Keys of the series, in vector order.
    pub series: Vec<String>,
    /// Of those, the integer ones.
    pub integer_series: Vec<String>,
    /// Spacing of the common time grid, s.
    pub time_step_s: f64,
    /// Samples of the common time grid (`t_k = k·time_step_s`, `k = 1..=samples`).
    pub time_samples: usize,
    /// Key of the histograms (`snapshots`).
    pub histogram_key: String,
    /// Requested snapshot times, s (the histogram at peak count follows them).
    pub snapshot_times_s: Vec<f64>,
    /// Band height, m.
    pub band_m: f64,
    /// Bands per histogram.
    pub bands: usize,
}

/// Dotted path of `key` under `prefix`.
fn dotted(prefix: &str, key: &str) -> String {
    if prefix.is_empty() {
        key.to_string()
    } else {
        format!("{prefix}.{key}")
    }
}

/// The leaf at a dotted path.
pub fn get<'a>(v: &'a Value, path: &str) -> Option<&'a Value> {
    path.split('.').try_fold(v, |v, k| v.get(k))
}

fn number(v: Option<&Value>) -> f64 {
    v.and_then(Value::as_f64).unwrap_or(0.0)
}

impl Layout {
    /// The layout of `outputs` (predictions as JSON; at least one): their keys, the common
    /// time grid of `time_step_s` up to `horizon_s`, the snapshot times and band height of
    /// the configuration, and as many bands as the tallest histogram needs.
    pub fn infer(
        outputs: &[&Value],
        time_step_s: f64,
        horizon_s: f64,
        snapshot_times_s: &[f64],
        band_m: f64,
    ) -> Result<Self, String> {
        let first = outputs.first().ok_or("no outputs")?;
        let top = first.as_object().ok_or("an output is not a JSON object")?;
        let time_key = "time_s".to_string();
        let histogram_key = "snapshots".to_string();
        let n_time = top
            .get(&time_key)
            .and_then(Value::as_array)
            .map(Vec::len)
            .ok_or("an output has no time_s series")?;
        let mut layout = Layout {
            scalars: Vec::new(),
            integer_scalars: Vec::new(),
            strings: Vec::new(),
            time_key: time_key.clone(),
            series: Vec::new(),
            integer_series: Vec::new(),
            time_step_s,
            time_samples: ((horizon_s / time_step_s) + 1e-9).floor() as usize,
            histogram_key: histogram_key.clone(),
            snapshot_times_s: snapshot_times_s.to_vec(),
            band_m,
            bands: 1,
        };
        fn walk(l: &mut Layout, prefix: &str, m: &Map<String, Value>, n_time: usize) {
            for (k, v) in m {
                let key = dotted(prefix, k);
                if prefix.is_empty() && (EXCLUDED.contains(&k.as_str()) || *k == l.time_key) {
                    continue;
                }
                if prefix.is_empty() && *k == l.histogram_key {
                    continue;
                }
                match v {
                    Value::Number(n) => {
                        if n.is_u64() || n.is_i64() {
                            l.integer_scalars.push(key.clone());
                        }
                        l.scalars.push(key);
                    }
                    Value::Null => l.scalars.push(key),
                    Value::String(_) => l.strings.push(key),
                    Value::Object(o) => walk(l, &key, o, n_time),
                    Value::Array(a) if prefix.is_empty() && a.len() == n_time => {
                        if a.iter().all(|x| x.is_u64() || x.is_i64()) && !a.is_empty() {
                            l.integer_series.push(key.clone());
                        }
                        l.series.push(key);
                    }
                    _ => {}
                }
            }
        }
        walk(&mut layout, "", top, n_time);
        for o in outputs {
            for h in o
                .get(&histogram_key)
                .and_then(Value::as_array)
                .into_iter()
                .flatten()
            {
                let n = h.get("count").and_then(Value::as_array).map_or(0, Vec::len);
                layout.bands = layout.bands.max(n);
            }
        }
        Ok(layout)
    }

    /// Length of the flattened vector.
    pub fn len(&self) -> usize {
        self.scalars.len()
            + self.series.len() * self.time_samples
            + self.histogram_count() * (1 + self.bands)
    }

    /// Whether the vector is empty (never, for a prediction).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Histograms: one per requested time, then the one at peak count.
    pub fn histogram_count(&self) -> usize {
        self.snapshot_times_s.len() + 1
    }

    /// The common time grid, s.
    pub fn times(&self) -> Vec<f64> {
        (1..=self.time_samples)
            .map(|k| k as f64 * self.time_step_s)
            .collect()
    }

    /// Index of series `s`'s first sample in the vector.
    pub fn series_start(&self, s: usize) -> usize {
        self.scalars.len() + s * self.time_samples
    }

    /// Index of histogram `h`'s time in the vector (its counts follow).
    pub fn histogram_start(&self, h: usize) -> usize {
        self.scalars.len() + self.series.len() * self.time_samples + h * (1 + self.bands)
    }

    /// The flattened vector of one output.
    pub fn flatten(&self, out: &Value) -> Vec<f64> {
        let mut v = Vec::with_capacity(self.len());
        for k in &self.scalars {
            v.push(number(get(out, k)));
        }
        let times: Vec<f64> = out
            .get(&self.time_key)
            .and_then(Value::as_array)
            .map(|a| a.iter().map(|x| x.as_f64().unwrap_or(0.0)).collect())
            .unwrap_or_default();
        let grid = self.times();
        for k in &self.series {
            let ys: Vec<f64> = out
                .get(k)
                .and_then(Value::as_array)
                .map(|a| a.iter().map(|x| x.as_f64().unwrap_or(0.0)).collect())
                .unwrap_or_default();
            v.extend(grid.iter().map(|&t| resample(&times, &ys, t)));
        }
        let hists: Vec<&Value> = out
            .get(&self.histogram_key)
            .and_then(Value::as_array)
            .map(|a| a.iter().collect())
            .unwrap_or_default();
        let dt = 0.5 * self.time_step_s;
        let (peak, requested) = hists
            .split_last()
            .map_or((None, &[][..]), |(p, r)| (Some(*p), r));
        for &t_req in &self.snapshot_times_s {
            // The snapshot taken for t_req is the first sample at or after it.
            let h = requested.iter().find(|h| {
                let t = number(h.get("time_s"));
                t >= t_req - dt && t < t_req + 2.0 * self.time_step_s
            });
            self.push_histogram(&mut v, h.copied(), t_req);
        }
        self.push_histogram(&mut v, peak, 0.0);
        debug_assert_eq!(v.len(), self.len());
        v
    }

    fn push_histogram(&self, v: &mut Vec<f64>, h: Option<&Value>, t_absent: f64) {
        v.push(h.map_or(t_absent, |h| number(h.get("time_s"))));
        let counts: Vec<f64> = h
            .and_then(|h| h.get("count"))
            .and_then(Value::as_array)
            .map(|a| a.iter().map(|c| c.as_f64().unwrap_or(0.0)).collect())
            .unwrap_or_default();
        for b in 0..self.bands {
            v.push(counts.get(b).copied().unwrap_or(0.0));
        }
    }
}

/// `ys` (at `times`, increasing) at time `t`: linear between samples, the first value before
/// the first sample, the last one up to half a sample interval after it, then 0.
fn resample(times: &[f64], ys: &[f64], t: f64) -> f64 {
    let n = times.len().min(ys.len());
    if n == 0 {
        return 0.0;
    }
    if t >= times[n - 1] {
        let step = if n > 1 {
            times[n - 1] - times[n - 2]
        } else {
            times[0]
        };
        return if t <= times[n - 1] + 0.5 * step {
            ys[n - 1]
        } else {
            0.0
        };
    }
    if t <= times[0] {
        return ys[0];
    }
    let i = times[..n].partition_point(|&u| u <= t).clamp(1, n - 1);
    let (t0, t1) = (times[i - 1], times[i]);
    let w = if t1 > t0 { (t - t0) / (t1 - t0) } else { 0.0 };
    ys[i - 1] + w * (ys[i] - ys[i - 1])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn output(times: &[f64], counts: &[u64]) -> Value {
        serde_json::json!({
            "peak_levitated_count": 7,
            "scale_height_m": 0.03,
            "end_reason": "dust_settled",
            "wall_time_s": 12.0,
            "phases": {"bed_s": 1.0},
            "fit": {"scale_height_m": null, "r2": 0.9},
            "time_s": times,
            "levitated_count": counts,
            "mean_vz_mps": times.iter().map(|t| -t).collect::<Vec<_>>(),
            "snapshots": [
                {"time_s": 0.1, "band_m": 0.01, "band_bottom_m": [0.0, 0.01], "count": [3, 1]},
                {"time_s": 0.2, "band_m": 0.01, "band_bottom_m": [0.0, 0.01, 0.02], "count": [5, 2, 1]}
            ]
        })
    }

    #[test]
    fn flattens_every_output_but_the_wall_times() {
        let a = output(&[0.1, 0.2, 0.3], &[1, 5, 2]);
        let b = output(&[0.1005, 0.201], &[2, 4]);
        let l = Layout::infer(&[&a, &b], 0.1, 0.4, &[0.1, 0.3], 0.01).unwrap();
        assert_eq!(
            l.scalars,
            [
                "fit.r2",
                "fit.scale_height_m",
                "peak_levitated_count",
                "scale_height_m"
            ]
        );
        assert_eq!(l.integer_scalars, ["peak_levitated_count"]);
        assert_eq!(l.series, ["levitated_count", "mean_vz_mps"]);
        assert_eq!(l.integer_series, ["levitated_count"]);
        assert_eq!(l.strings, ["end_reason"]);
        assert_eq!((l.time_samples, l.bands), (4, 3));
        let v = l.flatten(&a);
        assert_eq!(v.len(), l.len());
        assert_eq!(&v[..4], &[0.9, 0.0, 7.0, 0.03]);
        // Series on the common grid 0.1..0.4: the last sample is past the run (0).
        assert_eq!(&v[4..8], &[1.0, 5.0, 2.0, 0.0]);
        // The snapshot at 0.1 found, the one at 0.3 absent (zeros), the peak padded to 3 bands.
        let h0 = l.histogram_start(0);
        assert_eq!(&v[h0..h0 + 4], &[0.1, 3.0, 1.0, 0.0]);
        let h1 = l.histogram_start(1);
        assert_eq!(&v[h1..h1 + 4], &[0.3, 0.0, 0.0, 0.0]);
        let hp = l.histogram_start(2);
        assert_eq!(&v[hp..hp + 4], &[0.2, 5.0, 2.0, 1.0]);
        // A slightly different time grid is resampled linearly.
        let w = l.flatten(&b);
        assert!((w[4] - 2.0).abs() < 1e-12);
        assert!((w[5] - (2.0 + (0.2 - 0.1005) / (0.201 - 0.1005) * 2.0)).abs() < 1e-12);
    }
}
