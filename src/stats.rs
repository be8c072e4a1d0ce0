//! Levitation statistics.
//!
//! **Levitated**: a grain whose lowest point is above the undisturbed bed surface and that
//! touches neither the bed nor the lander (no contact with any sphere or wall). Its **height**
//! is that of its lowest point above the surface.

use serde::{Deserialize, Serialize};

use crate::dem::{BodyId, Vec3, World};

/// One sample of the levitated set.
#[derive(Clone, Debug, Default)]
pub struct Sample {
    /// Time after first contact, s.
    pub time_s: f64,
    /// Levitated grains.
    pub count: usize,
    /// Mean vertical velocity of the levitated grains (0 if none), m/s.
    pub mean_vz_mps: f64,
    /// Height of the highest levitated grain (0 if none), m.
    pub max_height_m: f64,
    /// Heights of all levitated grains, ascending, m.
    pub heights_m: Vec<f64>,
}

impl Sample {
    /// Height below which the fraction `q` of the levitated grains lie (0 if none), m: the top
    /// of the dust cloud for q = 0.95, insensitive to a single grain thrown far.
    pub fn quantile_height_m(&self, q: f64) -> f64 {
        if self.heights_m.is_empty() {
            return 0.0;
        }
        let k = ((q * self.heights_m.len() as f64).ceil() as usize).clamp(1, self.heights_m.len());
        self.heights_m[k - 1]
    }
}

/// Samples the levitated grains of `world` (contact counts from its last force pass must be
/// on), skipping `exclude` (the lander).
pub fn sample(world: &World, surface_z_m: f64, exclude: BodyId, time_s: f64) -> Sample {
    let counts = world.sphere_contact_counts();
    let bd = world.bodies();
    let sp = world.spheres();
    let skip = world.index(exclude);
    let mut s = Sample {
        time_s,
        ..Sample::default()
    };
    let mut vz_sum = 0.0;
    for b in 0..bd.len() {
        if b == skip || bd.asleep[b] {
            continue;
        }
        let range = bd.spheres(b);
        let low = range
            .clone()
            .map(|i| sp.kin[i].pos.z - sp.kin[i].radius)
            .fold(f64::INFINITY, f64::min);
        if low <= surface_z_m
            || range
                .clone()
                .any(|i| counts.get(i).copied().unwrap_or(0) > 0)
        {
            continue;
        }
        let h = low - surface_z_m;
        s.count += 1;
        vz_sum += bd.vel[b].z;
        s.max_height_m = s.max_height_m.max(h);
        s.heights_m.push(h);
    }
    if s.count > 0 {
        s.mean_vz_mps = vz_sum / s.count as f64;
    }
    s.heights_m.sort_by(f64::total_cmp);
    s
}

/// Levitated count per height band.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Histogram {
    /// Time of the snapshot, s.
    pub time_s: f64,
    /// Lower edge of each band, m.
    pub band_bottom_m: Vec<f64>,
    /// Band width, m.
    pub band_m: f64,
    /// Levitated grains per band.
    pub count: Vec<usize>,
}

impl Histogram {
    /// Bins `heights` (m) into bands of `band_m` from 0.
    pub fn of(time_s: f64, heights: &[f64], band_m: f64) -> Self {
        let top = heights.iter().copied().fold(0.0, f64::max);
        let n = ((top / band_m).floor() as usize + 1).max(1);
        let mut count = vec![0usize; n];
        for h in heights {
            count[((h / band_m).floor() as usize).min(n - 1)] += 1;
        }
        Histogram {
            time_s,
            band_bottom_m: (0..n).map(|i| i as f64 * band_m).collect(),
            band_m,
            count,
        }
    }
}

/// `N(h) ≈ N0·exp(−h/H)` fitted to a histogram.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ExponentialFit {
    /// Scale height H, m (None if the counts do not decrease with height).
    pub scale_height_m: Option<f64>,
    /// N0, the fitted count at h = 0 per band.
    pub n0: f64,
    /// Coefficient of determination of ln N against h, weighted by N (1 = perfect).
    pub r2: f64,
    /// Bands used (those with at least one grain).
    pub bands: usize,
}

/// Weighted least squares of ln N on band centre over the non-empty bands (weight N: the
/// Poisson variance of ln N is 1/N).
pub fn fit_exponential(h: &Histogram) -> ExponentialFit {
    let pts: Vec<(f64, f64, f64)> = h
        .count
        .iter()
        .enumerate()
        .filter(|(_, c)| **c > 0)
        .map(|(i, c)| {
            (
                h.band_bottom_m[i] + 0.5 * h.band_m,
                (*c as f64).ln(),
                *c as f64,
            )
        })
        .collect();
    if pts.len() < 2 {
        return ExponentialFit {
            scale_height_m: None,
            n0: pts.first().map_or(0.0, |p| p.2),
            r2: 0.0,
            bands: pts.len(),
        };
    }
    let sw: f64 = pts.iter().map(|p| p.2).sum();
    let mx = pts.iter().map(|p| p.2 * p.0).sum::<f64>() / sw;
    let my = pts.iter().map(|p| p.2 * p.1).sum::<f64>() / sw;
    let sxx: f64 = pts.iter().map(|p| p.2 * (p.0 - mx).powi(2)).sum();
    let sxy: f64 = pts.iter().map(|p| p.2 * (p.0 - mx) * (p.1 - my)).sum();
    let syy: f64 = pts.iter().map(|p| p.2 * (p.1 - my).powi(2)).sum();
    let slope = sxy / sxx;
    let intercept = my - slope * mx;
    let r2 = if syy > 0.0 {
        (sxy * sxy) / (sxx * syy)
    } else {
        1.0
    };
    ExponentialFit {
        scale_height_m: (slope < 0.0).then(|| -1.0 / slope),
        n0: intercept.exp(),
        r2,
        bands: pts.len(),
    }
}

/// Index of the first maximum of `v`.
pub fn argmax<T: PartialOrd + Copy>(v: &[T]) -> Option<usize> {
    let mut best: Option<usize> = None;
    for (i, x) in v.iter().enumerate() {
        if best.is_none_or(|b| *x > v[b]) {
            best = Some(i);
        }
    }
    best
}

/// Horizontal velocity direction helpers for reports.
pub fn horizontal(v: &Vec3) -> f64 {
    (v.x * v.x + v.y * v.y).sqrt()
}
