//! The eroded soil as Lagrangian parcels of real dust sizes, carried by the gas and gravity.
//!
//! Each eroding cell of the steady surface field emits, per size class of the soil, a parcel
//! that carries that class's share of the cell's eroded mass (so the parcels carry all of it).
//! A parcel is a number of identical spheres; it starts at rest at one of
//! `ejecta.launch_heights` heights spread through the wall jet's boundary layer, from
//! Metzger's mean lift height `1.5 D84` ([`super::soil::Soil::lift_height_m`]) up (the
//! turbulent layer mixes the grains it lifts across its thickness; `docs/plume.md` says why
//! and what starting all at the lift height gives), and moves under the drag of the gas
//! ([`super::drag::drag_force_n`], Loth 2008, through the [`WallJet`]) and gravity. It leaves
//! the gas where the grid of the wall jet ends (its outer radius); from there it flies
//! ballistically in vacuum over a flat Moon until it lands. A parcel that falls back to the
//! surface inside the gas is redeposited.
//!
//! - **Launch angle and speed** are the elevation and speed of the velocity where the parcel
//!   leaves the gas: the ejecta angle observers measure far from the lander.
//! - **Range** is the distance from the point under the nozzle to where the parcel lands, flat
//!   Moon (beyond about the circular orbital speed `sqrt(g R_moon)` = 1.68 km/s the flat range
//!   means nothing: those parcels are counted apart).
//! - **The cloud**: in the steady state the number of grains aloft in a height band within the
//!   capture radius is the sum over parcels of grains emitted per second times the seconds each
//!   spends in that band inside the radius.
//!
//! The step is exponential in the drag's relaxation time `tau = m |du| / |F|`: over a step the
//! gas velocity, `tau` and gravity are frozen and the velocity relaxes exactly,
//! `v = w + (v0 - w) exp(-dt / tau)`, `w = u_gas + g tau`, so the stiff drag of the finest grains
//! near the surface is stable at any step. The step is bounded by a fraction of `tau` and of
//! the distance to the stagnation point.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::config::PlumeConfig;
use super::drag::{DragError, DragLaw, Sphere, drag_force_n};
use super::gas::GasField;
use super::steady::{SteadyError, SurfaceField, SurfaceGrid};
use super::wall_jet::WallJet;
use crate::dem::Vec3;

/// The Moon's mean radius, m (IAU 2015: 1737.4 km).
pub const MOON_RADIUS_M: f64 = 1.7374e6;

/// How the ejecta are followed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EjectaNumerics {
    /// Launch sites per sector: the eroding rings are grouped in this many bands of equal mass,
    /// each launching from its mass-weighted mean radius.
    pub launch_sites: usize,
    /// The cloud is counted within this distance of the point under the nozzle, m.
    pub capture_radius_m: f64,
    /// Edges of the height bands the cloud is counted in, m (increasing, from 0).
    pub height_bands_m: Vec<f64>,
    /// Surface temperature of a grain, K (enters only the free-molecular drag).
    pub grain_temperature_k: f64,
    /// Steps a parcel may take in the gas before it is let go ballistically.
    pub max_steps: usize,
    /// Launch heights per parcel, spread evenly through the wall jet's boundary layer (each
    /// carries an equal share of the parcel's mass): the turbulent layer mixes the grains it
    /// lifts across its thickness.
    pub launch_heights: usize,
}

impl Default for EjectaNumerics {
    fn default() -> Self {
        Self {
            launch_sites: 12,
            capture_radius_m: 100.0,
            height_bands_m: vec![0.0, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0],
            grain_temperature_k: 300.0,
            max_steps: 20_000,
            launch_heights: 8,
        }
    }
}

impl EjectaNumerics {
    /// Checks the ranges; the error is `(key, value, requirement)`.
    pub fn check(&self) -> Result<(), (String, String, &'static str)> {
        if self.launch_sites == 0 {
            return Err(("ejecta.launch_sites".into(), "0".into(), "must be >= 1"));
        }
        let c = self.capture_radius_m;
        if !(c.is_finite() && c > 0.0) {
            return Err((
                "ejecta.capture_radius_m".into(),
                c.to_string(),
                "must be finite and > 0",
            ));
        }
        let h = &self.height_bands_m;
        if h.len() < 2 || h[0] != 0.0 || h.windows(2).any(|w| !(w[1] > w[0] && w[1].is_finite())) {
            return Err((
                "ejecta.height_bands_m".into(),
                format!("{h:?}"),
                "needs at least two finite edges, increasing from 0",
            ));
        }
        let t = self.grain_temperature_k;
        if !(t.is_finite() && t > 0.0) {
            return Err((
                "ejecta.grain_temperature_k".into(),
                t.to_string(),
                "must be finite and > 0",
            ));
        }
        if self.launch_heights == 0 {
            return Err(("ejecta.launch_heights".into(), "0".into(), "must be >= 1"));
        }
        if self.max_steps < 10 {
            return Err((
                "ejecta.max_steps".into(),
                self.max_steps.to_string(),
                "must be >= 10",
            ));
        }
        Ok(())
    }
}

/// One parcel as launched.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Parcel {
    /// Grain diameter, m.
    pub diameter_m: f64,
    /// Mass it carries per second of erosion, kg/s.
    pub mass_rate_kg_per_s: f64,
    /// Where it starts (at rest), m.
    pub launch_m: Vec3,
}

/// What became of a parcel.
#[derive(Debug, Clone, PartialEq)]
pub struct Flight {
    /// The parcel.
    pub parcel: Parcel,
    /// Whether it left the gas (false: it fell back inside it, redeposited).
    pub escaped: bool,
    /// Elevation of its velocity where it left the gas (or landed), degrees above the horizon.
    pub launch_angle_deg: f64,
    /// Its speed there, m/s.
    pub launch_speed_mps: f64,
    /// The fastest it moved, m/s.
    pub max_speed_mps: f64,
    /// Where it lands, as the distance from the point under the nozzle, m (flat Moon).
    pub range_m: f64,
    /// Highest point, m.
    pub peak_height_m: f64,
    /// Seconds spent in each height band within the capture radius.
    pub band_time_s: Vec<f64>,
    /// Whether the step limit cut its flight in the gas short.
    pub truncated: bool,
}

/// The ejecta of one steady state.
#[derive(Debug, Clone, PartialEq)]
pub struct Ejecta {
    /// Every parcel's flight.
    pub flights: Vec<Flight>,
    /// The gas's limiting speed (the fastest engine's), m/s.
    pub limiting_speed_mps: f64,
}

fn gas_error(e: DragError) -> SteadyError {
    SteadyError::Gas(format!("drag: {e}"))
}

/// The parcels of `field` on `grid`: per sector, `launch_sites` bands of equal eroded mass, and
/// per band one parcel per size class.
pub fn parcels(
    cfg: &PlumeConfig,
    grid: &SurfaceGrid,
    field: &SurfaceField,
    jet: &WallJet,
) -> Vec<Parcel> {
    let classes = cfg.soil.size_classes_covering_all();
    let sites = cfg.ejecta.launch_sites;
    let heights = cfg.ejecta.launch_heights;
    let lift = cfg.soil.lift_height_m();
    let s = grid.sectors;
    let mut out = Vec::new();
    for j in 0..s {
        let rates: Vec<f64> = (0..grid.rings())
            .map(|i| field.erosion_rate_kg_per_m2_s[i * s + j] * field.area_m2[i * s + j])
            .collect();
        let total: f64 = rates.iter().sum();
        if total <= 0.0 {
            continue;
        }
        let phi = grid.azimuth_rad(j);
        let mut band = 0usize;
        let (mut mass, mut moment, mut done) = (0.0, 0.0, 0.0);
        let emit = |mass: f64, moment: f64, out: &mut Vec<Parcel>| {
            if mass <= 0.0 {
                return;
            }
            let r = moment / mass;
            let foot = grid.centre_m + Vec3::new(r * phi.cos(), r * phi.sin(), 0.0);
            let top = jet.layer_thickness_m(foot.x, foot.y).max(lift);
            for k in 0..heights {
                let z = lift + (top - lift) * k as f64 / heights as f64;
                for c in &classes {
                    out.push(Parcel {
                        diameter_m: c.diameter_m,
                        mass_rate_kg_per_s: mass * c.mass_fraction / heights as f64,
                        launch_m: foot + Vec3::new(0.0, 0.0, z),
                    });
                }
            }
        };
        for (i, &m) in rates.iter().enumerate() {
            if m <= 0.0 {
                continue;
            }
            mass += m;
            moment += m * grid.radius_m(i);
            done += m;
            if done >= total * (band + 1) as f64 / sites as f64 * (1.0 - 1e-12) {
                emit(mass, moment, &mut out);
                (mass, moment) = (0.0, 0.0);
                band += 1;
            }
        }
        emit(mass, moment, &mut out);
    }
    out
}

/// One grain's path through a gas field.
pub struct Tracker<'a, F: GasField> {
    /// The gas.
    pub gas: &'a F,
    /// The drag law.
    pub law: DragLaw,
    /// Gravity, m/s^2 (downward).
    pub gravity_mps2: f64,
    /// Grain density, kg/m^3.
    pub grain_density_kg_per_m3: f64,
    /// Grain temperature, K.
    pub grain_temperature_k: f64,
}

/// A grain's state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GrainState {
    /// Position, m.
    pub position_m: Vec3,
    /// Velocity, m/s.
    pub velocity_mps: Vec3,
}

/// The mass of a sphere of `diameter_m` and `density_kg_per_m3`, kg.
pub fn sphere_mass_kg(diameter_m: f64, density_kg_per_m3: f64) -> f64 {
    density_kg_per_m3 * std::f64::consts::PI / 6.0 * diameter_m.powi(3)
}

impl<F: GasField> Tracker<'_, F> {
    /// The grain's mass, kg.
    pub fn mass_kg(&self, diameter_m: f64) -> f64 {
        sphere_mass_kg(diameter_m, self.grain_density_kg_per_m3)
    }

    /// One exponential step of at most `dt_max` s (also bounded by `tau_fraction` of the
    /// drag's relaxation time and by `length_m` of travel); returns the new state and the
    /// step taken.
    pub fn step(
        &self,
        diameter_m: f64,
        state: &GrainState,
        dt_max: f64,
        tau_fraction: f64,
        length_m: f64,
    ) -> Result<(GrainState, f64), SteadyError> {
        let sphere = Sphere {
            diameter_m,
            temperature_k: self.grain_temperature_k,
        };
        let gas = self.gas.gas(&state.position_m);
        let g = Vec3::new(0.0, 0.0, -self.gravity_mps2);
        let force = drag_force_n(self.law, &gas, &sphere, state.velocity_mps).map_err(gas_error)?;
        let rel = gas.velocity_m_per_s - state.velocity_mps;
        let f = force.norm();
        let v = state.velocity_mps;
        let speed = v.norm().max(rel.norm() * 1e-3).max(1e-3);
        let mut dt = dt_max.min(length_m / speed);
        if f <= 0.0 {
            // Vacuum (or no slip): a ballistic step.
            let p = state.position_m + v * dt + g * (0.5 * dt * dt);
            return Ok((
                GrainState {
                    position_m: p,
                    velocity_mps: v + g * dt,
                },
                dt,
            ));
        }
        let tau = self.mass_kg(diameter_m) * rel.norm() / f;
        dt = dt.min(tau_fraction * tau);
        let w = gas.velocity_m_per_s + g * tau;
        let e = (-dt / tau).exp();
        let one_minus = -(-dt / tau).exp_m1();
        Ok((
            GrainState {
                position_m: state.position_m + w * dt + (v - w) * (tau * one_minus),
                velocity_mps: w + (v - w) * e,
            },
            dt,
        ))
    }
}

/// Whether a grain is exposed to the gas: its top stands above the local free surface of the
/// bed, `centre_z + d / 2 > surface_z`. A grain under the surface is shielded by the grains
/// above it (the gas does not flow through the bed in this model).
pub fn exposed(centre_m: &Vec3, diameter_m: f64, surface_height_m: f64) -> bool {
    centre_m.z + 0.5 * diameter_m > surface_height_m
}

/// The gas's drag on a grain of a bed whose free surface is at `surface_height_m` above its
/// column: the drag of `law` in `field`, taken at the middle of the grain's part above the
/// surface, if the grain is [`exposed`]; zero if it is buried. This is the call a DEM force
/// pass makes per grain.
pub fn gas_force_on_grain_n<F: GasField>(
    field: &F,
    law: DragLaw,
    sphere: &Sphere,
    centre_m: &Vec3,
    velocity_mps: Vec3,
    surface_height_m: f64,
) -> Result<Vec3, DragError> {
    if !exposed(centre_m, sphere.diameter_m, surface_height_m) {
        return Ok(Vec3::zeros());
    }
    // The gas at the middle of the part above the surface (at the centre if that is above).
    let top = centre_m.z + 0.5 * sphere.diameter_m;
    let z = centre_m.z.max(0.5 * (top + surface_height_m)).max(0.0);
    let gas = field.gas(&Vec3::new(centre_m.x, centre_m.y, z));
    drag_force_n(law, &gas, sphere, velocity_mps)
}

/// The band of `z` among `edges` (None above the last edge).
fn band_of(edges: &[f64], z: f64) -> Option<usize> {
    if z < edges[0] {
        return Some(0);
    }
    edges.windows(2).position(|w| z >= w[0] && z < w[1])
}

/// The flights of `parcels` through `jet` (in parallel, in the parcels' order).
pub fn fly(cfg: &PlumeConfig, jet: &WallJet, parcels: &[Parcel]) -> Result<Ejecta, SteadyError> {
    let flights = parcels
        .par_iter()
        .map(|p| fly_one(cfg, jet, p))
        .collect::<Result<Vec<_>, _>>()?;
    let limiting = jet
        .plume()
        .engines()
        .iter()
        .map(|e| e.limiting_speed_m_per_s())
        .fold(0.0, f64::max);
    Ok(Ejecta {
        flights,
        limiting_speed_mps: limiting,
    })
}

fn fly_one(cfg: &PlumeConfig, jet: &WallJet, parcel: &Parcel) -> Result<Flight, SteadyError> {
    let start = GrainState {
        position_m: parcel.launch_m,
        velocity_mps: Vec3::zeros(),
    };
    fly_from(cfg, jet, parcel, start, cfg.soil.grain_density_kg_per_m3)
}

/// The flight through `jet` of one grain of `diameter_m` and `density_kg_per_m3` from `start`
/// (a grain a DEM bed hands over when it leaves its domain), followed as a parcel is: in the
/// gas until it leaves the wall jet's grid or lands, then ballistically.
pub fn fly_grain(
    cfg: &PlumeConfig,
    jet: &WallJet,
    diameter_m: f64,
    density_kg_per_m3: f64,
    start: GrainState,
) -> Result<Flight, SteadyError> {
    let parcel = Parcel {
        diameter_m,
        mass_rate_kg_per_s: 0.0,
        launch_m: start.position_m,
    };
    fly_from(cfg, jet, &parcel, start, density_kg_per_m3)
}

fn fly_from(
    cfg: &PlumeConfig,
    jet: &WallJet,
    parcel: &Parcel,
    start: GrainState,
    density_kg_per_m3: f64,
) -> Result<Flight, SteadyError> {
    let n = &cfg.ejecta;
    let edges = &n.height_bands_m;
    let tracker = Tracker {
        gas: jet,
        law: DragLaw::Loth2008,
        gravity_mps2: cfg.gravity_mps2,
        grain_density_kg_per_m3: density_kg_per_m3,
        grain_temperature_k: n.grain_temperature_k,
    };
    let centre = jet.centre_m();
    let outer = jet.outer_radius_m();
    let horizontal = |p: &Vec3| (p.x - centre.x).hypot(p.y - centre.y);
    let mut band_time = vec![0.0; edges.len() - 1];
    let mut s = start;
    let (mut peak, mut vmax) = (s.position_m.z, s.velocity_mps.norm());
    let mut steps = 0usize;
    let launch_z = parcel.launch_m.z.max(1e-6);
    let (escaped, truncated) = loop {
        let r = horizontal(&s.position_m);
        if r >= outer {
            break (true, false);
        }
        if steps >= n.max_steps {
            break (true, true);
        }
        let length = 0.02 * r.max(20.0 * s.position_m.z).max(50.0 * launch_z);
        let (next, dt) = tracker.step(parcel.diameter_m, &s, f64::INFINITY, 0.5, length)?;
        steps += 1;
        if r <= n.capture_radius_m
            && let Some(b) = band_of(edges, s.position_m.z)
        {
            band_time[b] += dt;
        }
        if next.position_m.z <= 0.0 && steps > 1 {
            s = next;
            break (false, false);
        }
        s = GrainState {
            position_m: Vec3::new(
                next.position_m.x,
                next.position_m.y,
                next.position_m.z.max(0.0),
            ),
            velocity_mps: next.velocity_mps,
        };
        peak = peak.max(s.position_m.z);
        vmax = vmax.max(s.velocity_mps.norm());
    };
    let v = s.velocity_mps;
    let vh = v.x.hypot(v.y);
    let angle = v.z.atan2(vh).to_degrees();
    let speed = v.norm();
    let mut range = horizontal(&s.position_m);
    if escaped {
        let (r, apex) = ballistic_tail(cfg, centre, &s, &mut band_time);
        range = r;
        peak = peak.max(apex);
    }
    Ok(Flight {
        parcel: *parcel,
        escaped,
        launch_angle_deg: angle,
        launch_speed_mps: speed,
        max_speed_mps: vmax.max(speed),
        range_m: range,
        peak_height_m: peak,
        band_time_s: band_time,
        truncated,
    })
}

/// The ballistic rest of a flight from `s` over a flat Moon, in vacuum: `z(t) = z0 + vz·t −
/// g·t²/2` until `z = 0`. Returns where it lands (its horizontal distance from `centre`, the
/// point under the nozzle) and its highest point, and adds to `band_time` the time it spends in
/// each height band within the capture radius (sampled along the arc).
fn ballistic_tail(
    cfg: &PlumeConfig,
    centre: Vec3,
    s: &GrainState,
    band_time: &mut [f64],
) -> (f64, f64) {
    let n = &cfg.ejecta;
    let horizontal = |p: &Vec3| (p.x - centre.x).hypot(p.y - centre.y);
    let v = s.velocity_mps;
    let g = cfg.gravity_mps2;
    let z0 = s.position_m.z;
    let t_land = (v.z + (v.z * v.z + 2.0 * g * z0).sqrt()) / g;
    let land = s.position_m + Vec3::new(v.x, v.y, 0.0) * t_land;
    let apex = z0
        + if v.z > 0.0 {
            v.z * v.z / (2.0 * g)
        } else {
            0.0
        };
    let samples = 400;
    let dt = t_land / samples as f64;
    for k in 0..samples {
        let t = (k as f64 + 0.5) * dt;
        let p = s.position_m + v * t + Vec3::new(0.0, 0.0, -0.5 * g * t * t);
        if horizontal(&p) > n.capture_radius_m {
            if v.x * (p.x - centre.x) + v.y * (p.y - centre.y) > 0.0 {
                break;
            }
            continue;
        }
        if let Some(b) = band_of(&n.height_bands_m, p.z) {
            band_time[b] += dt;
        }
    }
    (horizontal(&land), apex)
}

/// A grain of `diameter_m` flown from `start` in vacuum (the engine off) over a flat Moon: its
/// launch is `start`'s velocity, its range measured from `centre`, the point under the nozzle.
pub fn fly_ballistic(
    cfg: &PlumeConfig,
    diameter_m: f64,
    start: GrainState,
    centre: Vec3,
) -> Flight {
    let v = start.velocity_mps;
    let mut band_time = vec![0.0; cfg.ejecta.height_bands_m.len() - 1];
    let (range_m, peak_height_m) = ballistic_tail(cfg, centre, &start, &mut band_time);
    let g = cfg.gravity_mps2;
    // Energy: the landing speed is the fastest of the arc.
    let landing_speed =
        v.x.hypot(v.y)
            .hypot((v.z * v.z + 2.0 * g * start.position_m.z).sqrt());
    Flight {
        parcel: Parcel {
            diameter_m,
            mass_rate_kg_per_s: 0.0,
            launch_m: start.position_m,
        },
        escaped: true,
        launch_angle_deg: v.z.atan2(v.x.hypot(v.y)).to_degrees(),
        launch_speed_mps: v.norm(),
        max_speed_mps: v.norm().max(landing_speed),
        range_m,
        peak_height_m,
        band_time_s: band_time,
        truncated: false,
    }
}

/// A mass-weighted quantile of `(value, weight)` pairs (`q` in `[0, 1]`); None if no weight.
pub fn weighted_quantile(mut pairs: Vec<(f64, f64)>, q: f64) -> Option<f64> {
    pairs.retain(|(v, w)| *w > 0.0 && v.is_finite());
    let total: f64 = pairs.iter().map(|p| p.1).sum();
    if total <= 0.0 {
        return None;
    }
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut acc = 0.0;
    for (v, w) in &pairs {
        acc += w;
        if acc >= q * total {
            return Some(*v);
        }
    }
    pairs.last().map(|p| p.0)
}

/// One size class of the ejecta.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SizeSummary {
    /// Grain diameter, micrometres.
    pub diameter_um: f64,
    /// Mass per second in this class, kg/s.
    pub mass_rate_kg_per_s: f64,
    /// Share of its mass that leaves the gas.
    pub escaped_fraction: f64,
    /// Mass-weighted median launch speed of what leaves the gas, m/s.
    pub median_speed_mps: Option<f64>,
    /// Mass-weighted median launch angle of what leaves the gas, degrees.
    pub median_angle_deg: Option<f64>,
    /// Mass-weighted median range (where it lands), m.
    pub median_range_m: Option<f64>,
}

/// The ejecta's statistics.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EjectaSummary {
    /// Parcels followed.
    pub parcels: usize,
    /// Mass per second carried by all parcels, kg/s (the erosion rate).
    pub mass_rate_kg_per_s: f64,
    /// Share of that mass that leaves the gas (the rest is redeposited inside it).
    pub escaped_fraction: f64,
    /// Mass-weighted median launch angle of what leaves the gas, degrees above the horizon.
    pub angle_median_deg: Option<f64>,
    /// Its 90th percentile, degrees.
    pub angle_p90_deg: Option<f64>,
    /// Mass per second leaving the gas per 1-degree launch-angle bin from -5 to 45 degrees,
    /// kg/s (the last bin takes everything steeper, the first everything shallower).
    pub angle_histogram_kg_per_s: Vec<f64>,
    /// Fastest parcel, m/s.
    pub max_speed_mps: f64,
    /// The gas's limiting speed, m/s.
    pub limiting_speed_mps: f64,
    /// Mass per second leaving faster than the circular orbital speed `sqrt(g R_moon)`, kg/s.
    pub orbital_mass_rate_kg_per_s: f64,
    /// Parcels whose flight in the gas was cut short by the step limit.
    pub truncated_parcels: usize,
    /// Per size class.
    pub by_size: Vec<SizeSummary>,
    /// Edges of the cloud's height bands, m.
    pub height_band_edges_m: Vec<f64>,
    /// Grains aloft in each height band within the capture radius (steady state).
    pub grains_per_height_band: Vec<f64>,
}

/// The lowest edge of the angle histogram, degrees.
pub const ANGLE_HISTOGRAM_FROM_DEG: f64 = -5.0;
/// The angle histogram's bins (1 degree each).
pub const ANGLE_HISTOGRAM_BINS: usize = 50;

impl Ejecta {
    /// The statistics, with `cfg`'s grain density and height bands.
    pub fn summary(&self, cfg: &PlumeConfig) -> EjectaSummary {
        let f = &self.flights;
        let mass: f64 = f.iter().map(|x| x.parcel.mass_rate_kg_per_s).sum();
        let escaped: Vec<&Flight> = f.iter().filter(|x| x.escaped).collect();
        let esc_mass: f64 = escaped.iter().map(|x| x.parcel.mass_rate_kg_per_s).sum();
        let angles = || {
            escaped
                .iter()
                .map(|x| (x.launch_angle_deg, x.parcel.mass_rate_kg_per_s))
                .collect::<Vec<_>>()
        };
        let mut hist = vec![0.0; ANGLE_HISTOGRAM_BINS];
        for x in &escaped {
            let b = ((x.launch_angle_deg - ANGLE_HISTOGRAM_FROM_DEG)
                .floor()
                .max(0.0) as usize)
                .min(ANGLE_HISTOGRAM_BINS - 1);
            hist[b] += x.parcel.mass_rate_kg_per_s;
        }
        let orbital = (cfg.gravity_mps2 * MOON_RADIUS_M).sqrt();
        let mut sizes: Vec<f64> = f.iter().map(|x| x.parcel.diameter_m).collect();
        sizes.sort_by(f64::total_cmp);
        sizes.dedup();
        let by_size = sizes
            .iter()
            .map(|&d| {
                let of: Vec<&Flight> = f.iter().filter(|x| x.parcel.diameter_m == d).collect();
                let m: f64 = of.iter().map(|x| x.parcel.mass_rate_kg_per_s).sum();
                let esc: Vec<&&Flight> = of.iter().filter(|x| x.escaped).collect();
                let me: f64 = esc.iter().map(|x| x.parcel.mass_rate_kg_per_s).sum();
                let q = |key: fn(&Flight) -> f64, only_escaped: bool| {
                    let pairs = of
                        .iter()
                        .filter(|x| x.escaped || !only_escaped)
                        .map(|x| (key(x), x.parcel.mass_rate_kg_per_s))
                        .collect();
                    weighted_quantile(pairs, 0.5)
                };
                SizeSummary {
                    diameter_um: d * 1e6,
                    mass_rate_kg_per_s: m,
                    escaped_fraction: if m > 0.0 { me / m } else { 0.0 },
                    median_speed_mps: q(|x| x.launch_speed_mps, true),
                    median_angle_deg: q(|x| x.launch_angle_deg, true),
                    median_range_m: q(|x| x.range_m, false),
                }
            })
            .collect();
        let edges = cfg.ejecta.height_bands_m.clone();
        let mut grains = vec![0.0; edges.len() - 1];
        for x in f {
            let rate = x.parcel.mass_rate_kg_per_s
                / sphere_mass_kg(x.parcel.diameter_m, cfg.soil.grain_density_kg_per_m3);
            for (g, t) in grains.iter_mut().zip(&x.band_time_s) {
                *g += rate * t;
            }
        }
        EjectaSummary {
            parcels: f.len(),
            mass_rate_kg_per_s: mass,
            escaped_fraction: if mass > 0.0 { esc_mass / mass } else { 0.0 },
            angle_median_deg: weighted_quantile(angles(), 0.5),
            angle_p90_deg: weighted_quantile(angles(), 0.9),
            angle_histogram_kg_per_s: hist,
            max_speed_mps: f.iter().map(|x| x.max_speed_mps).fold(0.0, f64::max),
            limiting_speed_mps: self.limiting_speed_mps,
            orbital_mass_rate_kg_per_s: escaped
                .iter()
                .filter(|x| x.launch_speed_mps > orbital)
                .map(|x| x.parcel.mass_rate_kg_per_s)
                .sum(),
            truncated_parcels: f.iter().filter(|x| x.truncated).count(),
            by_size,
            height_band_edges_m: edges,
            grains_per_height_band: grains,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plume::config::CHANGE4_YAML;

    /// A grain thrown from the ground at 45 degrees in vacuum lands `v²/g` away, rises to
    /// `v²/(4g)`, lands as fast as it left, and is counted in the bands it crosses within the
    /// capture radius for as long as the parabola says.
    #[test]
    fn a_ballistic_grain_follows_the_parabola() {
        let cfg = PlumeConfig::from_yaml(CHANGE4_YAML, "change4").unwrap();
        let (v, g) = (3.0_f64, cfg.gravity_mps2);
        let c = std::f64::consts::FRAC_1_SQRT_2;
        let start = GrainState {
            position_m: Vec3::zeros(),
            velocity_mps: Vec3::new(v * c, 0.0, v * c),
        };
        let f = fly_ballistic(&cfg, 1e-2, start, Vec3::zeros());
        assert!(f.escaped && !f.truncated);
        assert!((f.range_m - v * v / g).abs() < 1e-12 * v * v / g);
        assert!((f.peak_height_m - v * v / (4.0 * g)).abs() < 1e-12);
        assert!((f.launch_angle_deg - 45.0).abs() < 1e-12);
        assert!((f.max_speed_mps - v).abs() < 1e-12);
        // The whole flight, 2 vz / g, lies inside the capture radius: the band times add up to it.
        let total: f64 = f.band_time_s.iter().sum();
        let flight_s = 2.0 * v * c / g;
        assert!(cfg.ejecta.capture_radius_m > f.range_m);
        assert!(
            (total - flight_s).abs() < 1e-9 * flight_s,
            "{total} against {flight_s}"
        );
    }
}
