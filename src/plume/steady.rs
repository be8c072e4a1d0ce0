//! The plume's steady state at one altitude and thrust: the surface loading and erosion on a
//! polar grid about the stagnation point, and the onset altitude of erosion.

use std::f64::consts::PI;

use nalgebra::UnitQuaternion;
use serde::Serialize;

use std::collections::BTreeMap;

use super::config::PlumeConfig;
use super::ejecta::{self, EjectaSummary, SizeSummary};
use super::erosion::erosion_at;
use super::gas::Plume;
use super::wall_jet::WallJet;
use crate::dem::Vec3;

/// Why a steady state cannot be computed; the message names the input.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SteadyError {
    /// An input out of its range.
    #[error("{input} = {value}: {requirement}")]
    Input {
        /// Which.
        input: &'static str,
        /// Its value.
        value: f64,
        /// What it must be.
        requirement: String,
    },
    /// The gas model refused the engines (e.g. an engine pointing up).
    #[error("the plume: {0}")]
    Gas(String),
}

/// One instant of the descent, as the plume needs it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlumeInput {
    /// Height of the plume reference point (the nozzle exit) above the surface, m.
    pub altitude_m: f64,
    /// Total thrust, N.
    pub thrust_n: f64,
    /// The lander's attitude, body to surface frame.
    pub attitude: UnitQuaternion<f64>,
}

impl PlumeInput {
    /// Checks the input against `cfg`; the error names what is wrong.
    pub fn validate(&self, cfg: &PlumeConfig) -> Result<(), SteadyError> {
        if !(self.altitude_m.is_finite() && self.altitude_m > 0.0) {
            return Err(SteadyError::Input {
                input: "altitude_m",
                value: self.altitude_m,
                requirement: "must be finite and above the surface (> 0)".into(),
            });
        }
        if !(self.thrust_n.is_finite() && self.thrust_n > 0.0) {
            return Err(SteadyError::Input {
                input: "thrust_n",
                value: self.thrust_n,
                requirement: "must be finite and > 0 (an engine that is off blows no dust)".into(),
            });
        }
        if self.thrust_n > cfg.lander.max_thrust_n {
            return Err(SteadyError::Input {
                input: "thrust_n",
                value: self.thrust_n,
                requirement: format!(
                    "exceeds the configured maximum {} N (lander.max_thrust_n)",
                    cfg.lander.max_thrust_n
                ),
            });
        }
        for (i, e) in cfg
            .engines(self.altitude_m, self.thrust_n, &self.attitude)
            .iter()
            .enumerate()
        {
            if e.axis.z >= 0.0 {
                return Err(SteadyError::Input {
                    input: "attitude",
                    value: e.axis.z.acos().to_degrees(),
                    requirement: format!(
                        "points engine {i} up or sideways (its axis is this many degrees from \
                         straight down; it must be under 90)"
                    ),
                });
            }
            if e.position_m.z <= 0.0 {
                return Err(SteadyError::Input {
                    input: "altitude_m",
                    value: self.altitude_m,
                    requirement: format!("puts engine {i}'s exit at or below the surface"),
                });
            }
        }
        Ok(())
    }
}

/// The azimuthal mean of the surface at one radius.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SurfaceRow {
    /// Distance from the grid's centre, m.
    pub radius_m: f64,
    /// Wall pressure, Pa.
    pub pressure_pa: f64,
    /// Wall shear stress, Pa.
    pub shear_stress_pa: f64,
    /// Kinetic-energy flux at the bottom of the sublayer, W/m^2.
    pub energy_flux_w_per_m2: f64,
    /// Erosion rate, kg/(m^2 s).
    pub erosion_rate_kg_per_m2_s: f64,
}

/// The steady state at one instant.
#[derive(Debug, Clone, Serialize)]
pub struct SteadyState {
    /// Height of the nozzle exit above the surface, m.
    pub altitude_m: f64,
    /// Total thrust, N.
    pub thrust_n: f64,
    /// Integral of the wall pressure over the surface, N.
    pub surface_force_n: f64,
    /// Peak wall pressure, Pa.
    pub stagnation_pressure_pa: f64,
    /// Peak wall shear stress, Pa.
    pub peak_shear_stress_pa: f64,
    /// Eroded mass per second, kg/s.
    pub erosion_rate_kg_per_s: f64,
    /// Highest altitude of the nozzle exit at which this thrust (and attitude) erodes, m; None
    /// if not asked for, or if it does not erode even at 0.1 m (erosion falls with altitude:
    /// [`onset_altitude_m`]).
    pub onset_altitude_m: Option<f64>,
    /// Mass-weighted median launch angle of the ejecta that leave the gas, degrees above the
    /// horizon (None: nothing erodes, or nothing leaves the gas).
    pub ejecta_angle_median_deg: Option<f64>,
    /// Its 90th percentile, degrees.
    pub ejecta_angle_p90_deg: Option<f64>,
    /// Grain diameter (micrometres, the size class's geometric mean) to the mass-weighted median
    /// launch speed of what leaves the gas, m/s.
    pub ejecta_speed_by_diameter: BTreeMap<String, f64>,
    /// Grain diameter (micrometres) to the mass-weighted median range, where the grains land
    /// measured from the point under the nozzle (flat Moon), m.
    pub ejecta_range_by_diameter_m: BTreeMap<String, f64>,
    /// The ejecta in full (None: nothing erodes).
    pub ejecta: Option<EjectaSummary>,
    /// The surface against radius (azimuthal means).
    pub surface: Vec<SurfaceRow>,
    /// Wall time of the computation, s.
    pub wall_time_s: f64,
}

/// A polar grid of the surface: ring edges about a centre, in sectors.
#[derive(Debug, Clone)]
pub struct SurfaceGrid {
    /// The centre, m (`z = 0`).
    pub centre_m: Vec3,
    /// Ring edges, m (increasing; the disc inside the first edge carries the centre's load).
    pub edges_m: Vec<f64>,
    /// Sectors.
    pub sectors: usize,
}

/// The surface's state on a [`SurfaceGrid`], cell by cell (`ring * sectors + sector`), and the
/// inner disc.
#[derive(Debug, Clone)]
pub struct SurfaceField {
    /// Wall pressure per cell, Pa.
    pub pressure_pa: Vec<f64>,
    /// Shear per cell, Pa.
    pub shear_stress_pa: Vec<f64>,
    /// Energy flux per cell, W/m^2.
    pub energy_flux_w_per_m2: Vec<f64>,
    /// Erosion rate per cell, kg/(m^2 s).
    pub erosion_rate_kg_per_m2_s: Vec<f64>,
    /// Cell areas, m^2.
    pub area_m2: Vec<f64>,
    /// The inner disc: pressure, Pa, and area, m^2.
    pub inner: (f64, f64),
    /// Sectors per ring (the cells are `ring * sectors + sector`).
    pub sectors: usize,
}

impl SurfaceGrid {
    /// Geometric rings from `inner_m` to `outer_m`.
    pub fn geometric(
        centre_m: Vec3,
        inner_m: f64,
        outer_m: f64,
        rings: usize,
        sectors: usize,
    ) -> Self {
        let q = (outer_m / inner_m).powf(1.0 / rings as f64);
        Self {
            centre_m,
            edges_m: (0..=rings).map(|i| inner_m * q.powi(i as i32)).collect(),
            sectors,
        }
    }

    /// Rings.
    pub fn rings(&self) -> usize {
        self.edges_m.len() - 1
    }

    /// The mid-radius of ring `i` (geometric mean of its edges), m.
    pub fn radius_m(&self, i: usize) -> f64 {
        (self.edges_m[i] * self.edges_m[i + 1]).sqrt()
    }

    /// The centre of sector `j`, rad.
    pub fn azimuth_rad(&self, j: usize) -> f64 {
        2.0 * PI * (j as f64 + 0.5) / self.sectors as f64
    }

    /// The surface under `plume`, with the soil eroded to `depth_m` per ring (None: none).
    pub fn field(
        &self,
        cfg: &PlumeConfig,
        plume: &Plume,
        depth_m: Option<&[f64]>,
    ) -> Result<SurfaceField, SteadyError> {
        let n = self.rings() * self.sectors;
        let mut out = SurfaceField {
            pressure_pa: vec![0.0; n],
            shear_stress_pa: vec![0.0; n],
            energy_flux_w_per_m2: vec![0.0; n],
            erosion_rate_kg_per_m2_s: vec![0.0; n],
            area_m2: vec![0.0; n],
            inner: (0.0, 0.0),
            sectors: self.sectors,
        };
        let gas = |e: super::gas::GasError| SteadyError::Gas(e.to_string());
        let c = self.centre_m;
        out.inner = (
            plume.surface_at(c.x, c.y).map_err(gas)?.pressure_pa,
            PI * self.edges_m[0] * self.edges_m[0],
        );
        let dphi = 2.0 * PI / self.sectors as f64;
        for i in 0..self.rings() {
            let r = self.radius_m(i);
            let area = 0.5 * dphi * (self.edges_m[i + 1].powi(2) - self.edges_m[i].powi(2));
            let depth = depth_m.map_or(0.0, |d| d[i]);
            for j in 0..self.sectors {
                let phi = self.azimuth_rad(j);
                let load = plume
                    .surface_at(c.x + r * phi.cos(), c.y + r * phi.sin())
                    .map_err(gas)?;
                let e = erosion_at(&cfg.soil, &load, depth, cfg.gravity_mps2);
                let k = i * self.sectors + j;
                out.pressure_pa[k] = load.pressure_pa;
                out.shear_stress_pa[k] = load.shear_stress_pa.norm();
                out.energy_flux_w_per_m2[k] = e.energy_flux_w_per_m2;
                out.erosion_rate_kg_per_m2_s[k] = e.rate_kg_per_m2_s;
                out.area_m2[k] = area;
            }
        }
        Ok(out)
    }
}

impl SurfaceField {
    /// Integral of the wall pressure, N.
    pub fn force_n(&self) -> f64 {
        self.inner.0 * self.inner.1
            + self
                .pressure_pa
                .iter()
                .zip(&self.area_m2)
                .map(|(p, a)| p * a)
                .sum::<f64>()
    }

    /// Eroded mass per second, kg/s.
    pub fn erosion_rate_kg_per_s(&self) -> f64 {
        self.erosion_rate_kg_per_m2_s
            .iter()
            .zip(&self.area_m2)
            .map(|(m, a)| m * a)
            .sum()
    }

    /// The azimuthal mean of a per-cell `column` over ring `i`.
    pub fn ring_mean(&self, column: &[f64], i: usize) -> f64 {
        let s = self.sectors;
        column[i * s..(i + 1) * s].iter().sum::<f64>() / s as f64
    }

    /// Whether any cell erodes.
    pub fn erodes(&self) -> bool {
        self.erosion_rate_kg_per_m2_s.iter().any(|&m| m > 0.0)
    }
}

/// The plume of `input` under `cfg`, validated.
pub fn plume_of(cfg: &PlumeConfig, input: &PlumeInput) -> Result<Plume, SteadyError> {
    input.validate(cfg)?;
    Plume::new(&cfg.engines(input.altitude_m, input.thrust_n, &input.attitude))
        .map_err(|e| SteadyError::Gas(e.to_string()))
}

/// The grid of the steady state at `input`: about the stagnation point, scaled by the altitude.
pub fn steady_grid(cfg: &PlumeConfig, plume: &Plume, altitude_m: f64) -> SurfaceGrid {
    let n = &cfg.numerics;
    let mut centre = Vec3::zeros();
    let mut w = 0.0;
    for e in plume.engines() {
        centre += e.stagnation_point_m() * e.stagnation_pressure_pa();
        w += e.stagnation_pressure_pa();
    }
    SurfaceGrid::geometric(
        centre / w,
        n.inner_radius_altitudes * altitude_m,
        n.outer_radius_altitudes * altitude_m,
        n.radial_cells,
        n.sectors,
    )
}

/// Whether the plume of `input` erodes the undisturbed surface anywhere.
pub fn erodes(cfg: &PlumeConfig, input: &PlumeInput) -> Result<bool, SteadyError> {
    let plume = plume_of(cfg, input)?;
    Ok(steady_grid(cfg, &plume, input.altitude_m)
        .field(cfg, &plume, None)?
        .erodes())
}

/// The highest altitude at which `input`'s thrust and attitude erode the undisturbed surface,
/// by bisection (to 1 mm) between 0.1 m and 1 km; None if it erodes nowhere in that range, and
/// 1 km if it erodes there too.
pub fn onset_altitude_m(cfg: &PlumeConfig, input: &PlumeInput) -> Result<Option<f64>, SteadyError> {
    let at = |h: f64| {
        erodes(
            cfg,
            &PlumeInput {
                altitude_m: h,
                ..*input
            },
        )
    };
    let (mut lo, mut hi) = (0.1, 1000.0);
    if !at(lo)? {
        return Ok(None);
    }
    if at(hi)? {
        return Ok(Some(hi));
    }
    while hi - lo > 1e-3 {
        let mid = 0.5 * (lo + hi);
        if at(mid)? {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Ok(Some(lo))
}

/// The steady state at `input`; `with_onset` also finds the onset altitude (a bisection: about
/// 22 more surface fields).
pub fn steady_state(
    cfg: &PlumeConfig,
    input: &PlumeInput,
    with_onset: bool,
) -> Result<SteadyState, SteadyError> {
    let t0 = std::time::Instant::now();
    let plume = plume_of(cfg, input)?;
    let grid = steady_grid(cfg, &plume, input.altitude_m);
    let field = grid.field(cfg, &plume, None)?;
    let ejecta = ejecta_of(cfg, &plume, &grid, &field)?;
    let onset = if with_onset {
        onset_altitude_m(cfg, input)?
    } else {
        None
    };
    let surface = (0..grid.rings())
        .map(|i| SurfaceRow {
            radius_m: grid.radius_m(i),
            pressure_pa: field.ring_mean(&field.pressure_pa, i),
            shear_stress_pa: field.ring_mean(&field.shear_stress_pa, i),
            energy_flux_w_per_m2: field.ring_mean(&field.energy_flux_w_per_m2, i),
            erosion_rate_kg_per_m2_s: field.ring_mean(&field.erosion_rate_kg_per_m2_s, i),
        })
        .collect();
    Ok(SteadyState {
        altitude_m: input.altitude_m,
        thrust_n: input.thrust_n,
        surface_force_n: field.force_n(),
        stagnation_pressure_pa: field
            .pressure_pa
            .iter()
            .copied()
            .fold(field.inner.0, f64::max),
        peak_shear_stress_pa: field.shear_stress_pa.iter().copied().fold(0.0, f64::max),
        erosion_rate_kg_per_s: field.erosion_rate_kg_per_s(),
        onset_altitude_m: onset,
        ejecta_angle_median_deg: ejecta.as_ref().and_then(|e| e.angle_median_deg),
        ejecta_angle_p90_deg: ejecta.as_ref().and_then(|e| e.angle_p90_deg),
        ejecta_speed_by_diameter: by_diameter(ejecta.as_ref(), |s| s.median_speed_mps),
        ejecta_range_by_diameter_m: by_diameter(ejecta.as_ref(), |s| s.median_range_m),
        ejecta,
        surface,
        wall_time_s: t0.elapsed().as_secs_f64(),
    })
}

/// The ejecta of `field` (None if nothing erodes): the parcels of every eroding cell flown
/// through the plume's wall jet.
pub fn ejecta_of(
    cfg: &PlumeConfig,
    plume: &Plume,
    grid: &SurfaceGrid,
    field: &SurfaceField,
) -> Result<Option<EjectaSummary>, SteadyError> {
    if !field.erodes() {
        return Ok(None);
    }
    let jet = WallJet::new(plume, grid)?;
    let parcels = ejecta::parcels(cfg, grid, field, &jet);
    Ok(Some(ejecta::fly(cfg, &jet, &parcels)?.summary(cfg)))
}

/// A per-size statistic keyed by the diameter in micrometres (3 significant digits).
fn by_diameter(
    e: Option<&EjectaSummary>,
    value: impl Fn(&SizeSummary) -> Option<f64>,
) -> BTreeMap<String, f64> {
    e.map(|e| {
        e.by_size
            .iter()
            .filter_map(|s| value(s).map(|v| (format!("{:.3}", s.diameter_um), v)))
            .collect()
    })
    .unwrap_or_default()
}

/// The [`crate::plume::soil::Soil::energy_flux_scale`] at which `thrust_n` (vertical) first
/// erodes with the nozzle exit at `nozzle_altitude_m`: Metzger's threshold over the peak energy
/// flux of this gas model there (computed with the scale at 1).
pub fn energy_flux_scale_for_onset(
    cfg: &PlumeConfig,
    thrust_n: f64,
    nozzle_altitude_m: f64,
) -> Result<f64, SteadyError> {
    let mut unscaled = cfg.clone();
    unscaled.soil.energy_flux_scale = 1.0;
    let input = PlumeInput {
        altitude_m: nozzle_altitude_m,
        thrust_n,
        attitude: UnitQuaternion::identity(),
    };
    let plume = plume_of(&unscaled, &input)?;
    let field = steady_grid(&unscaled, &plume, nozzle_altitude_m).field(&unscaled, &plume, None)?;
    let peak = field
        .energy_flux_w_per_m2
        .iter()
        .copied()
        .fold(0.0, f64::max);
    if peak <= 0.0 {
        return Err(SteadyError::Gas(format!(
            "no energy flux at {nozzle_altitude_m} m: nothing to calibrate on"
        )));
    }
    Ok(cfg.soil.threshold_energy_flux_w_per_m2 / peak)
}
