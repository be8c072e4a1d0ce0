//! Erosion over a whole powered descent: the steady state at each step of a descent (a
//! constant-speed profile, or the samples of a recorded descent), integrated on a fixed grid
//! of the ground, with the soil's density rising as it is dug out.

use nalgebra::UnitQuaternion;
use serde::Serialize;

use super::config::PlumeConfig;
use super::ejecta::{ANGLE_HISTOGRAM_BINS, EjectaSummary, weighted_quantile};
use super::steady::{PlumeInput, SteadyError, SurfaceGrid, ejecta_of, plume_of, steady_grid};
use crate::dem::Vec3;

/// A vertical descent at constant speed and thrust, engine on from `start` to `cutoff`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConstantSpeedDescent {
    /// Nozzle-exit altitude where the integration starts (above the onset), m.
    pub start_altitude_m: f64,
    /// Nozzle-exit altitude at engine cut-off, m.
    pub cutoff_altitude_m: f64,
    /// Descent speed, m/s.
    pub speed_mps: f64,
    /// Thrust, N.
    pub thrust_n: f64,
    /// Time step, s.
    pub step_s: f64,
}

/// One step of the descent.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct DescentStep {
    /// Time since the start, s.
    pub time_s: f64,
    /// Nozzle-exit altitude, m.
    pub altitude_m: f64,
    /// Erosion rate, kg/s.
    pub erosion_rate_kg_per_s: f64,
    /// Mass eroded so far, kg.
    pub eroded_mass_kg: f64,
}

/// What the descent did to the ground.
#[derive(Debug, Clone, Serialize)]
pub struct DescentErosion {
    /// The steps.
    pub steps: Vec<DescentStep>,
    /// Ring mid-radii about the point under the nozzle, m.
    pub radius_m: Vec<f64>,
    /// Ring areas, m^2.
    pub ring_area_m2: Vec<f64>,
    /// Eroded depth per ring at cut-off (azimuthal mean), m.
    pub depth_m: Vec<f64>,
    /// Total eroded mass, kg.
    pub eroded_mass_kg: f64,
}

impl DescentErosion {
    /// The area-weighted mean eroded depth of the rings whose mid-radius lies between two
    /// radii, m.
    pub fn mean_depth_m(&self, inner_m: f64, outer_m: f64) -> f64 {
        let (mut a, mut d) = (0.0, 0.0);
        for ((r, depth), area) in self
            .radius_m
            .iter()
            .zip(&self.depth_m)
            .zip(&self.ring_area_m2)
        {
            if *r >= inner_m && *r <= outer_m {
                a += area;
                d += area * depth;
            }
        }
        if a > 0.0 { d / a } else { 0.0 }
    }
}

/// One instant of a descent: the engine's state over a step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DescentSample {
    /// Time since the start, s.
    pub time_s: f64,
    /// How long this state lasts, s.
    pub duration_s: f64,
    /// Nozzle-exit altitude, m.
    pub altitude_m: f64,
    /// Thrust, N (zero: the engine is off, nothing erodes).
    pub thrust_n: f64,
    /// The lander's attitude, body to surface frame.
    pub attitude: UnitQuaternion<f64>,
}

/// One instant of a recorded descent as it arrived: when (s, on any clock), the nozzle-exit
/// altitude, the thrust and the attitude.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DescentInstant {
    /// When, s.
    pub time_s: f64,
    /// Nozzle-exit altitude, m.
    pub altitude_m: f64,
    /// Thrust, N (zero: the engine is off).
    pub thrust_n: f64,
    /// The lander's attitude, body to surface frame.
    pub attitude: UnitQuaternion<f64>,
}

/// The samples of recorded `instants` (in time order): each held until the next, the last for
/// no time, times counted from the first. The bag's descent and the node's are both built
/// here, so a descent gives the same samples whichever way it arrives.
pub fn held_samples(instants: &[DescentInstant]) -> Vec<DescentSample> {
    let Some(t0) = instants.first().map(|i| i.time_s) else {
        return Vec::new();
    };
    instants
        .iter()
        .enumerate()
        .map(|(k, i)| DescentSample {
            time_s: i.time_s - t0,
            duration_s: instants.get(k + 1).map_or(0.0, |n| n.time_s - i.time_s),
            altitude_m: i.altitude_m,
            thrust_n: i.thrust_n,
            attitude: i.attitude,
        })
        .collect()
}

impl ConstantSpeedDescent {
    /// The descent as samples at the middle of each step.
    pub fn samples(&self) -> Result<Vec<DescentSample>, SteadyError> {
        let d = self;
        for (input, value) in [
            ("start_altitude_m", d.start_altitude_m),
            ("cutoff_altitude_m", d.cutoff_altitude_m),
            ("speed_mps", d.speed_mps),
            ("thrust_n", d.thrust_n),
            ("step_s", d.step_s),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(SteadyError::Input {
                    input,
                    value,
                    requirement: "must be finite and > 0".into(),
                });
            }
        }
        if d.cutoff_altitude_m >= d.start_altitude_m {
            return Err(SteadyError::Input {
                input: "cutoff_altitude_m",
                value: d.cutoff_altitude_m,
                requirement: "must be below start_altitude_m".into(),
            });
        }
        let duration = (d.start_altitude_m - d.cutoff_altitude_m) / d.speed_mps;
        let n = (duration / d.step_s).ceil().max(1.0) as usize;
        let dt = duration / n as f64;
        Ok((0..n)
            .map(|k| {
                let t = (k as f64 + 0.5) * dt;
                DescentSample {
                    time_s: t,
                    duration_s: dt,
                    altitude_m: d.start_altitude_m - d.speed_mps * t,
                    thrust_n: d.thrust_n,
                    attitude: UnitQuaternion::identity(),
                }
            })
            .collect())
    }
}

/// Integrates the erosion of `descent` on rings from 1 cm to `outer_m` about the point under
/// the nozzle (each step's field at its mid-altitude).
pub fn erode(
    cfg: &PlumeConfig,
    descent: &ConstantSpeedDescent,
    outer_m: f64,
) -> Result<DescentErosion, SteadyError> {
    erode_samples(cfg, &descent.samples()?, outer_m, &mut |_, _| {})
}

/// Integrates the erosion of `samples` (each held for its duration) on rings from 1 cm to
/// `outer_m` about the ground point under the plume reference point; `progress(done, total)`
/// after each.
pub fn erode_samples(
    cfg: &PlumeConfig,
    samples: &[DescentSample],
    outer_m: f64,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<DescentErosion, SteadyError> {
    if !(outer_m.is_finite() && outer_m > 0.01) {
        return Err(SteadyError::Input {
            input: "outer_m",
            value: outer_m,
            requirement: "must be finite and above 0.01 m".into(),
        });
    }
    let grid = SurfaceGrid::geometric(
        Vec3::zeros(),
        0.01,
        outer_m,
        cfg.numerics.radial_cells,
        cfg.numerics.sectors,
    );
    let rings = grid.rings();
    let mut areal = vec![0.0; rings];
    let mut depth = vec![0.0; rings];
    let mut steps = Vec::new();
    let mut total = 0.0;
    for (k, sample) in samples.iter().enumerate() {
        let dt = sample.duration_s;
        let rate = if sample.thrust_n > 0.0 {
            let input = PlumeInput {
                altitude_m: sample.altitude_m,
                thrust_n: sample.thrust_n,
                attitude: sample.attitude,
            };
            let plume = plume_of(cfg, &input)?;
            let field = grid.field(cfg, &plume, Some(&depth))?;
            for (i, ring) in areal.iter_mut().enumerate() {
                *ring += field.ring_mean(&field.erosion_rate_kg_per_m2_s, i) * dt;
                depth[i] = cfg.soil.depth_of_areal_mass_m(*ring);
            }
            field.erosion_rate_kg_per_s()
        } else {
            0.0
        };
        total += rate * dt;
        steps.push(DescentStep {
            time_s: sample.time_s,
            altitude_m: sample.altitude_m,
            erosion_rate_kg_per_s: rate,
            eroded_mass_kg: total,
        });
        progress(k + 1, samples.len());
    }
    Ok(DescentErosion {
        steps,
        radius_m: (0..rings).map(|i| grid.radius_m(i)).collect(),
        ring_area_m2: (0..rings)
            .map(|i| std::f64::consts::PI * (grid.edges_m[i + 1].powi(2) - grid.edges_m[i].powi(2)))
            .collect(),
        depth_m: depth,
        eroded_mass_kg: total,
    })
}

/// The ejecta at one sampled instant of a descent.
#[derive(Debug, Clone, Serialize)]
pub struct EjectaStep {
    /// Time since the start, s.
    pub time_s: f64,
    /// Nozzle-exit altitude, m.
    pub altitude_m: f64,
    /// How long this sample stands for, s (the time to the next sample, or to the end).
    pub weight_s: f64,
    /// The ejecta of the steady state there (over the undisturbed surface).
    pub ejecta: EjectaSummary,
    /// The eroded mass flux against the distance from the stagnation point there: (radius, m;
    /// azimuthal mean, kg/(m^2 s)), the rings that erode.
    pub mass_flux_by_radius: Vec<(f64, f64)>,
}

/// The ejecta over a descent: the steady state's ejecta at powered samples at least `every_s`
/// apart (and the last powered sample); `progress(done, total)` after each sample.
pub fn ejecta_over(
    cfg: &PlumeConfig,
    samples: &[DescentSample],
    every_s: f64,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Vec<EjectaStep>, SteadyError> {
    if !(every_s.is_finite() && every_s > 0.0) {
        return Err(SteadyError::Input {
            input: "every_s",
            value: every_s,
            requirement: "must be finite and > 0".into(),
        });
    }
    let powered: Vec<&DescentSample> = samples.iter().filter(|s| s.thrust_n > 0.0).collect();
    let mut chosen: Vec<&DescentSample> = Vec::new();
    for (k, s) in powered.iter().enumerate() {
        let due = chosen
            .last()
            .is_none_or(|c| s.time_s - c.time_s >= every_s * (1.0 - 1e-9));
        if due || k + 1 == powered.len() {
            chosen.push(s);
        }
    }
    let mut out = Vec::new();
    for (k, s) in chosen.iter().enumerate() {
        let input = PlumeInput {
            altitude_m: s.altitude_m,
            thrust_n: s.thrust_n,
            attitude: s.attitude,
        };
        let plume = plume_of(cfg, &input)?;
        let grid = steady_grid(cfg, &plume, s.altitude_m);
        let field = grid.field(cfg, &plume, None)?;
        let end = chosen
            .get(k + 1)
            .map_or(s.time_s + s.duration_s, |n| n.time_s);
        if let Some(e) = ejecta_of(cfg, &plume, &grid, &field)? {
            let mass_flux_by_radius = (0..grid.rings())
                .map(|i| {
                    (
                        grid.radius_m(i),
                        field.ring_mean(&field.erosion_rate_kg_per_m2_s, i),
                    )
                })
                .filter(|(_, m)| *m > 0.0)
                .collect();
            out.push(EjectaStep {
                time_s: s.time_s,
                altitude_m: s.altitude_m,
                weight_s: (end - s.time_s).max(0.0),
                ejecta: e,
                mass_flux_by_radius,
            });
        }
        progress(k + 1, chosen.len());
    }
    Ok(out)
}

/// The ejecta of a whole descent, each sample weighted by the time it stands for.
#[derive(Debug, Clone, Serialize)]
pub struct DescentEjecta {
    /// Mass launched per 1-degree launch-angle bin (from
    /// [`super::ejecta::ANGLE_HISTOGRAM_FROM_DEG`]) that leaves the gas, kg.
    pub angle_histogram_kg: Vec<f64>,
    /// The median of the samples' median launch angles, each weighted by the mass it sends
    /// out of the gas over the time it stands for, degrees.
    pub angle_median_deg: Option<f64>,
    /// Per size class: diameter, micrometres, and the median of the samples' median launch
    /// speeds, weighted the same way, m/s.
    pub speed_by_diameter: Vec<(f64, f64)>,
}

/// The descent-wide statistics of `steps`.
pub fn descent_ejecta(steps: &[EjectaStep]) -> DescentEjecta {
    let mut hist = vec![0.0; ANGLE_HISTOGRAM_BINS];
    for s in steps {
        for (h, m) in hist.iter_mut().zip(&s.ejecta.angle_histogram_kg_per_s) {
            *h += m * s.weight_s;
        }
    }
    let angles = steps
        .iter()
        .filter_map(|s| {
            s.ejecta.angle_median_deg.map(|a| {
                (
                    a,
                    s.ejecta.mass_rate_kg_per_s * s.ejecta.escaped_fraction * s.weight_s,
                )
            })
        })
        .collect();
    let mut sizes: Vec<f64> = steps
        .iter()
        .flat_map(|s| s.ejecta.by_size.iter().map(|c| c.diameter_um))
        .collect();
    sizes.sort_by(f64::total_cmp);
    sizes.dedup();
    let speed_by_diameter = sizes
        .iter()
        .filter_map(|&d| {
            let pairs = steps
                .iter()
                .flat_map(|s| {
                    s.ejecta
                        .by_size
                        .iter()
                        .filter(move |c| c.diameter_um == d)
                        .filter_map(move |c| {
                            c.median_speed_mps.map(|v| {
                                (v, c.mass_rate_kg_per_s * c.escaped_fraction * s.weight_s)
                            })
                        })
                })
                .collect();
            weighted_quantile(pairs, 0.5).map(|v| (d, v))
        })
        .collect();
    DescentEjecta {
        angle_histogram_kg: hist,
        angle_median_deg: weighted_quantile(angles, 0.5),
        speed_by_diameter,
    }
}

/// A descent as a continuous profile through its samples: the nozzle-exit altitude linear
/// between the samples' mid-times; the thrust and attitude of the sample whose step covers
/// the instant (engine off outside them); after the last sample, free fall from its
/// altitude and speed, down to the footpads' contact.
#[derive(Debug, Clone)]
pub struct DescentProfile {
    samples: Vec<DescentSample>,
    gravity_mps2: f64,
    reference_above_footpads_m: f64,
}

impl DescentProfile {
    /// The profile of `samples` (at least one, in time order) for the lander of `cfg`.
    pub fn new(cfg: &PlumeConfig, samples: &[DescentSample]) -> Result<Self, SteadyError> {
        if samples.is_empty() {
            return Err(SteadyError::Input {
                input: "samples",
                value: 0.0,
                requirement: "a descent needs at least one sample".into(),
            });
        }
        if let Some(k) = samples.windows(2).position(|w| {
            w[1].time_s.partial_cmp(&w[0].time_s) != Some(std::cmp::Ordering::Greater)
        }) {
            return Err(SteadyError::Input {
                input: "samples.time_s",
                value: samples[k + 1].time_s,
                requirement: format!("must increase (sample {} after {})", k + 1, k),
            });
        }
        Ok(Self {
            samples: samples.to_vec(),
            gravity_mps2: cfg.gravity_mps2,
            reference_above_footpads_m: cfg.lander.reference_above_footpads_m,
        })
    }

    /// When the last sample's step ends, s: the engine is off from there.
    fn end_s(&self) -> f64 {
        let last = self.samples[self.samples.len() - 1];
        last.time_s + 0.5 * last.duration_s
    }

    /// The vertical speed between samples `k` and `k + 1` (or of the last step), m/s.
    fn slope(&self, k: usize) -> f64 {
        let s = &self.samples;
        if s.len() < 2 {
            return 0.0;
        }
        let k = k.min(s.len() - 2);
        (s[k + 1].altitude_m - s[k].altitude_m) / (s[k + 1].time_s - s[k].time_s)
    }

    /// Nozzle-exit altitude at `time_s`, m, and its rate, m/s.
    pub fn altitude_at(&self, time_s: f64) -> (f64, f64) {
        let s = &self.samples;
        let end = self.end_s();
        if time_s >= end {
            let last = s[s.len() - 1];
            let v0 = self.slope(s.len());
            let h0 = last.altitude_m + v0 * (end - last.time_s);
            let t = time_s - end;
            return (
                h0 + v0 * t - 0.5 * self.gravity_mps2 * t * t,
                v0 - self.gravity_mps2 * t,
            );
        }
        let k = s
            .partition_point(|x| x.time_s <= time_s)
            .saturating_sub(1)
            .min(s.len().saturating_sub(2));
        let v = self.slope(k);
        (s[k].altitude_m + v * (time_s - s[k].time_s), v)
    }

    /// The sample whose step covers `time_s` (None: the engine is off then).
    pub fn sample_at(&self, time_s: f64) -> Option<&DescentSample> {
        self.samples
            .iter()
            .find(|x| (time_s - x.time_s).abs() <= 0.5 * x.duration_s && x.thrust_n > 0.0)
    }

    /// Height of the footpads' soles at `time_s`, m.
    pub fn footpad_height_m(&self, time_s: f64) -> f64 {
        self.altitude_at(time_s).0 - self.reference_above_footpads_m
    }

    /// The first sample's time, s.
    pub fn start_s(&self) -> f64 {
        let first = self.samples[0];
        first.time_s - 0.5 * first.duration_s
    }

    /// When the footpads touch the ground, s, and their vertical velocity then, m/s (< 0
    /// falling): by bisection (to 1 us) on the first interval where their height crosses zero.
    pub fn contact(&self) -> Result<(f64, f64), SteadyError> {
        let h = |t: f64| self.footpad_height_m(t);
        let mut lo = self.start_s();
        if h(lo) <= 0.0 {
            return Err(SteadyError::Input {
                input: "altitude_m",
                value: self.altitude_at(lo).0,
                requirement: "the descent must start with the footpads above the ground".into(),
            });
        }
        let step = self
            .samples
            .iter()
            .map(|s| s.duration_s)
            .fold(f64::INFINITY, f64::min)
            .clamp(1e-3, 0.1);
        let limit = self.end_s() + 100.0;
        let mut hi = lo;
        while h(hi) > 0.0 {
            lo = hi;
            hi += step;
            if hi > limit {
                return Err(SteadyError::Input {
                    input: "altitude_m",
                    value: self.altitude_at(hi).0,
                    requirement: "the descent must reach the ground".into(),
                });
            }
        }
        while hi - lo > 1e-6 {
            let mid = 0.5 * (lo + hi);
            if h(mid) > 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        Ok((hi, self.altitude_at(hi).1))
    }
}
