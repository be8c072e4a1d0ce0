//! The time of an atlas query (`bench --atlas`): random touchdowns inside the grid, each
//! answered by interpolation alone and as `atlas query --json` answers it.

use std::path::Path;
use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::atlas::landing::case_touchdown;
use crate::atlas::{Atlas, AtlasError};

/// Query times, s.
#[derive(Clone, Debug, Serialize)]
pub struct QueryTiming {
    /// Loading the file.
    pub load_s: f64,
    /// Queries timed.
    pub queries: usize,
    /// Median of the interpolation alone.
    pub interpolate_s_p50: f64,
    /// Its 99th percentile.
    pub interpolate_s_p99: f64,
    /// Median of a whole answer: interpolation and the JSON in `prediction.json`'s shape.
    pub answer_s_p50: f64,
    /// Its 99th percentile.
    pub answer_s_p99: f64,
}

fn percentile(mut v: Vec<f64>, p: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    let k = ((p * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1;
    v[k]
}

/// Loads `file` and times `queries` (at least one) random touchdowns inside its grid (a fixed
/// seed, so two runs ask the same questions).
pub fn time_queries(file: &Path, queries: usize) -> Result<QueryTiming, AtlasError> {
    let t = Instant::now();
    let atlas = Atlas::load(file)?;
    let load_s = t.elapsed().as_secs_f64();
    let cfg = atlas.landing_config()?;
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let axes = atlas.header.axes.clone();
    let (mut interp, mut whole) = (Vec::new(), Vec::new());
    for _ in 0..queries.max(1) {
        let point: Vec<f64> = axes
            .iter()
            .map(|a| {
                let (lo, hi) = (a.values[0], a.values[a.values.len() - 1]);
                if hi > lo {
                    rng.random_range(lo..=hi)
                } else {
                    lo
                }
            })
            .collect();
        let (td, o) = case_touchdown(&cfg, &point);
        let t = Instant::now();
        let a = atlas.answer_touchdown(&cfg, &td, &o, None)?;
        interp.push(t.elapsed().as_secs_f64());
        let v = atlas.touchdown_json(&td, &a, 0.0);
        std::hint::black_box(&v);
        whole.push(t.elapsed().as_secs_f64());
    }
    Ok(QueryTiming {
        load_s,
        queries: interp.len(),
        interpolate_s_p50: percentile(interp.clone(), 0.5),
        interpolate_s_p99: percentile(interp, 0.99),
        answer_s_p50: percentile(whole.clone(), 0.5),
        answer_s_p99: percentile(whole, 0.99),
    })
}
