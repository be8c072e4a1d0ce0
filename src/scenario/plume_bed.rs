//! The exhaust plume on the DEM bed: the gas of [`crate::plume`] pushes the exposed grains of
//! a settled bed during the last metres of a powered descent, so that the bed the footpad then
//! lands on is the one the exhaust cratered (`docs/plume.md`, "The plume on the DEM bed").
//!
//! - **Frame.** The gas's frame has its origin on the undisturbed surface under the nozzle's
//!   reference point; the bed's centre lies `offset_m` from it along x.
//! - **Exposure.** The free surface is mapped on square cells one fine grain wide (the top of
//!   the highest sphere in each cell). A grain is exposed when its top lies above the local free
//!   surface, the highest top in its cell and the eight around it less one fine-grain diameter
//!   (the top layer is one grain thick); the buried ones feel nothing
//!   ([`crate::plume::ejecta::exposed`]).
//! - **Load.** An exposed grain, as the sphere of its volume, takes the drag of the gas
//!   ([`crate::plume::ejecta::gas_force_on_grain_n`], Loth 2008) at the middle of its part
//!   above the free surface, the gas's profile following the local surface (the crater does not
//!   change the gas: one-way coupling); and the force of the surface pressure's horizontal
//!   gradient on its volume, `-V grad p`. The load acts at the grain's centre of mass and is
//!   held between updates.
//! - **Leaving.** A grain whose centre leaves the bed's domain (the trough's footprint, from
//!   the floor up to `ceiling_m` above the undisturbed surface) is taken out of the DEM and
//!   handed to the plume's tracers with its own size and velocity
//!   ([`crate::plume::ejecta::fly_grain`]), so that its flight is still counted.

use crate::dem::{BodyId, DemError, Motion, Vec3, World};
use crate::plume::config::PlumeConfig;
use crate::plume::drag::{DragError, DragLaw, Sphere};
use crate::plume::ejecta::{Flight, GrainState, fly_ballistic, fly_grain, gas_force_on_grain_n};
use crate::plume::gas::{GasField, Plume};
use crate::plume::steady::SteadyError;
use crate::plume::wall_jet::WallJet;

/// Where the bed lies in the gas's frame, and its domain.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BedFrame {
    /// The bed point that is the gas frame's origin (on the undisturbed surface, under the
    /// nozzle), m.
    pub origin_m: Vec3,
    /// Inner side of the trough, m (the domain's footprint is `[0, width]^2`).
    pub width_m: f64,
    /// Height of the undisturbed surface, m.
    pub surface_z_m: f64,
    /// The domain's top, above the undisturbed surface, m.
    pub ceiling_m: f64,
}

impl BedFrame {
    /// The frame of a bed `width_m` wide whose undisturbed surface is at `surface_z_m`, its
    /// centre `offset_m` along x from the point under the nozzle.
    pub fn new(width_m: f64, surface_z_m: f64, offset_m: f64, ceiling_m: f64) -> Self {
        Self {
            origin_m: Vec3::new(0.5 * width_m - offset_m, 0.5 * width_m, surface_z_m),
            width_m,
            surface_z_m,
            ceiling_m,
        }
    }

    /// A bed point in the gas's frame.
    pub fn to_gas(&self, p: &Vec3) -> Vec3 {
        p - self.origin_m
    }

    /// Whether a grain centred at `p` is inside the domain.
    pub fn inside(&self, p: &Vec3) -> bool {
        p.x >= 0.0
            && p.y >= 0.0
            && p.x <= self.width_m
            && p.y <= self.width_m
            && p.z >= 0.0
            && p.z <= self.surface_z_m + self.ceiling_m
    }
}

/// The bed's free surface on square cells: the top of the highest sphere whose centre lies in
/// each cell (the floor, 0, where none does).
#[derive(Debug, Clone, PartialEq)]
pub struct SurfaceMap {
    cell_m: f64,
    cells: usize,
    top_m: Vec<f64>,
}

impl SurfaceMap {
    /// The map of `world`'s bodies that `counts(body index)` admits, on cells `cell_m` wide
    /// over `[0, width_m]^2`.
    pub fn of(world: &World, width_m: f64, cell_m: f64, counts: impl Fn(usize) -> bool) -> Self {
        let cells = ((width_m / cell_m).ceil() as usize).max(1);
        let mut top = vec![0.0f64; cells * cells];
        let bd = world.bodies();
        let kin = &world.spheres().kin;
        for b in (0..bd.len()).filter(|&b| counts(b)) {
            for s in bd.spheres(b) {
                let k = &kin[s];
                if let Some(c) = cell_of(cells, cell_m, k.pos.x, k.pos.y) {
                    top[c] = top[c].max(k.pos.z + k.radius);
                }
            }
        }
        Self {
            cell_m,
            cells,
            top_m: top,
        }
    }

    /// The cell width, m.
    pub fn cell_m(&self) -> f64 {
        self.cell_m
    }

    /// The local free surface at `(x, y)`: the highest top in its cell and the eight around
    /// it, less `layer_m`, m.
    pub fn free_surface_m(&self, x: f64, y: f64, layer_m: f64) -> f64 {
        let n = self.cells as i64;
        let i = ((x / self.cell_m).floor() as i64).clamp(0, n - 1);
        let j = ((y / self.cell_m).floor() as i64).clamp(0, n - 1);
        let mut top = 0.0f64;
        for dj in -1..=1 {
            for di in -1..=1 {
                let (a, b) = (i + di, j + dj);
                if a >= 0 && b >= 0 && a < n && b < n {
                    top = top.max(self.top_m[(b * n + a) as usize]);
                }
            }
        }
        top - layer_m
    }

    /// The mean cell top in rings `ring_m` wide about `(cx, cy)`, the innermost a disc: one
    /// value per ring out to `rings` (NaN for a ring with no cell centre in it), m.
    pub fn ring_means(&self, cx: f64, cy: f64, ring_m: f64, rings: usize) -> Vec<f64> {
        let mut sum = vec![0.0; rings];
        let mut n = vec![0usize; rings];
        for j in 0..self.cells {
            for i in 0..self.cells {
                let x = (i as f64 + 0.5) * self.cell_m - cx;
                let y = (j as f64 + 0.5) * self.cell_m - cy;
                let k = (x.hypot(y) / ring_m) as usize;
                if k < rings {
                    sum[k] += self.top_m[j * self.cells + i];
                    n[k] += 1;
                }
            }
        }
        sum.iter()
            .zip(&n)
            .map(|(s, &c)| if c > 0 { s / c as f64 } else { f64::NAN })
            .collect()
    }
}

fn cell_of(cells: usize, cell_m: f64, x: f64, y: f64) -> Option<usize> {
    let (i, j) = (x / cell_m, y / cell_m);
    if i < 0.0 || j < 0.0 || i >= cells as f64 || j >= cells as f64 {
        return None;
    }
    Some(j as usize * cells + i as usize)
}

/// The position and velocity of body `b` (a one-sphere body's live state is its sphere's).
pub fn body_state(world: &World, b: usize) -> (Vec3, Vec3) {
    let bd = world.bodies();
    if bd.single[b] {
        let k = &world.spheres().kin[bd.sphere_start[b] as usize];
        (k.pos, k.vel)
    } else {
        (bd.com[b], bd.vel[b])
    }
}

/// The gas's load on the grains of a bed.
pub struct GasOnBed<'a, F: GasField> {
    /// The gas.
    pub field: &'a F,
    /// The plume whose surface pressure's gradient pushes the grains (None: no pressure load).
    pub pressure: Option<&'a Plume>,
    /// Where the bed lies.
    pub frame: BedFrame,
    /// Depth of the exposed layer below the highest local top, m (one fine-grain diameter).
    pub layer_m: f64,
    /// Grain density, kg/m^3.
    pub grain_density_kg_per_m3: f64,
    /// Grain temperature, K (free-molecular drag only).
    pub grain_temperature_k: f64,
}

/// The diameter of the sphere of a grain's volume, m.
pub fn volume_diameter_m(mass_kg: f64, density_kg_per_m3: f64) -> f64 {
    (6.0 * mass_kg / (std::f64::consts::PI * density_kg_per_m3)).cbrt()
}

impl<F: GasField> GasOnBed<'_, F> {
    /// The load on body `b` of `world` under the free surface `map`, N (zero if buried).
    pub fn force_on(&self, world: &World, map: &SurfaceMap, b: usize) -> Result<Vec3, DragError> {
        let bd = world.bodies();
        let kin = &world.spheres().kin;
        let top = bd
            .spheres(b)
            .map(|s| kin[s].pos.z + kin[s].radius)
            .fold(f64::NEG_INFINITY, f64::max);
        let (pos, vel) = body_state(world, b);
        let surface = map.free_surface_m(pos.x, pos.y, self.layer_m);
        let d = volume_diameter_m(bd.mass[b], self.grain_density_kg_per_m3);
        self.force_on_grain(&pos, vel, top, d, surface)
    }

    /// The load on a grain of volume diameter `d_m` centred at `pos` (bed frame) with its top
    /// at `top_m`, moving at `vel`, where the local free surface is at `surface_m`, N.
    pub fn force_on_grain(
        &self,
        pos: &Vec3,
        vel: Vec3,
        top_m: f64,
        d_m: f64,
        surface_m: f64,
    ) -> Result<Vec3, DragError> {
        if top_m <= surface_m {
            return Ok(Vec3::zeros());
        }
        // The gas frame, its surface at the local free surface: the equivalent sphere shares
        // the grain's top.
        let g = self.frame.to_gas(pos);
        let centre = Vec3::new(g.x, g.y, top_m - 0.5 * d_m - surface_m);
        let sphere = Sphere {
            diameter_m: d_m,
            temperature_k: self.grain_temperature_k,
        };
        let mut f =
            gas_force_on_grain_n(self.field, DragLaw::Loth2008, &sphere, &centre, vel, 0.0)?;
        if let Some(plume) = self.pressure {
            let h = 0.5 * d_m;
            let p = |x: f64, y: f64| plume.surface_at(x, y).map_or(0.0, |s| s.pressure_pa);
            let grad = Vec3::new(
                (p(g.x + h, g.y) - p(g.x - h, g.y)) / (2.0 * h),
                (p(g.x, g.y + h) - p(g.x, g.y - h)) / (2.0 * h),
                0.0,
            );
            f -= grad * (std::f64::consts::PI / 6.0 * d_m.powi(3));
        }
        Ok(f)
    }

    /// The largest load on a grain of diameter `d_m` at rest on the undisturbed surface, fully
    /// exposed, over the bed's footprint (its centre line along x and its corners), N.
    pub fn probe_max_force_n(&self, d_m: f64) -> Result<f64, DragError> {
        let w = self.frame.width_m;
        let z = self.frame.surface_z_m;
        let mut best = 0.0f64;
        let n = 64;
        for k in 0..=n {
            let x = w * k as f64 / n as f64;
            for y in [0.5 * w, 0.0, w] {
                let pos = Vec3::new(x, y, z + 0.5 * d_m);
                let f = self.force_on_grain(&pos, Vec3::zeros(), z + d_m, d_m, z)?;
                best = best.max(f.norm());
            }
        }
        Ok(best)
    }
}

/// What one update of the load did.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct LoadUpdate {
    /// Grains exposed to the gas.
    pub exposed: usize,
    /// Sleeping grains woken.
    pub woken: usize,
}

/// Sets the gas's load on every free, not `retired` body of `world` (zero for the buried) and
/// wakes the sleeping ones it pushes with more than `wake_weight_fraction` of their weight.
pub fn apply_load<F: GasField>(
    world: &mut World,
    load: Option<&GasOnBed<'_, F>>,
    map: &SurfaceMap,
    retired: &[bool],
    wake_weight_fraction: f64,
    gravity_mps2: f64,
) -> Result<LoadUpdate, BedPlumeError> {
    let bd = world.bodies();
    let mut forces: Vec<(BodyId, Vec3)> = Vec::new();
    let mut wake = Vec::new();
    let mut exposed = 0;
    for b in 0..bd.len() {
        let id = bd.id[b];
        if bd.motion[b] != Motion::Free || retired[id.0 as usize] {
            continue;
        }
        let f = match load {
            Some(l) => l.force_on(world, map, b)?,
            None => Vec3::zeros(),
        };
        if f != Vec3::zeros() {
            exposed += 1;
            if bd.asleep[b] && f.norm() > wake_weight_fraction * bd.mass[b] * gravity_mps2 {
                wake.push(id);
            }
        }
        if f != bd.applied_force[b] {
            forces.push((id, f));
        }
    }
    for (id, f) in forces {
        world.set_applied_force(id, f)?;
    }
    world.wake(&wake);
    Ok(LoadUpdate {
        exposed,
        woken: wake.len(),
    })
}

/// A grain handed from the DEM to the tracers.
#[derive(Debug, Clone, PartialEq)]
pub struct Handoff {
    /// When, s (the descent's clock).
    pub time_s: f64,
    /// Nozzle-exit altitude then, m.
    pub altitude_m: f64,
    /// The grain's volume diameter, m.
    pub diameter_m: f64,
    /// Its velocity's elevation as it left the domain, degrees above the horizon.
    pub exit_angle_deg: f64,
    /// Its speed then, m/s.
    pub exit_speed_mps: f64,
    /// Where it left, in the gas's frame, m.
    pub exit_m: Vec3,
    /// Its flight from there (through the gas if the engine still fired, else ballistic).
    pub flight: Flight,
}

/// An error of the plume on the bed.
#[derive(Debug, thiserror::Error)]
pub enum BedPlumeError {
    /// The engine refused.
    #[error(transparent)]
    Engine(#[from] DemError),
    /// The drag law refused a grain's state.
    #[error("the gas load on a grain: {0}")]
    Drag(#[from] DragError),
    /// The plume refused.
    #[error(transparent)]
    Plume(#[from] SteadyError),
}

/// Takes the bodies of `world` whose centre has left `frame`'s domain out of it (parked far
/// away, asleep: [`World::retire`]) and flies each from where it left, through `jet` if the
/// engine fires (else ballistically in vacuum over a flat Moon). `retired` marks them by id.
#[allow(clippy::too_many_arguments)]
pub fn hand_off(
    world: &mut World,
    frame: &BedFrame,
    retired: &mut [bool],
    jet: Option<&WallJet>,
    cfg: &PlumeConfig,
    grain_density_kg_per_m3: f64,
    time_s: f64,
    altitude_m: f64,
) -> Result<Vec<Handoff>, BedPlumeError> {
    let bd = world.bodies();
    let leaving: Vec<(usize, BodyId)> = (0..bd.len())
        .filter(|&b| bd.motion[b] == Motion::Free && !retired[bd.id[b].0 as usize])
        .filter(|&b| !frame.inside(&body_state(world, b).0))
        .map(|b| (b, bd.id[b]))
        .collect();
    let mut out = Vec::with_capacity(leaving.len());
    for (b, id) in leaving {
        let (pos, vel) = body_state(world, b);
        let d = volume_diameter_m(world.bodies().mass[b], grain_density_kg_per_m3);
        let g = frame.to_gas(&pos);
        let start = GrainState {
            position_m: Vec3::new(g.x, g.y, g.z.max(0.0)),
            velocity_mps: vel,
        };
        let flight = match jet {
            Some(jet) => fly_grain(cfg, jet, d, grain_density_kg_per_m3, start)?,
            None => fly_ballistic(cfg, d, start, Vec3::zeros()),
        };
        out.push(Handoff {
            time_s,
            altitude_m,
            diameter_m: d,
            exit_angle_deg: vel.z.atan2(vel.x.hypot(vel.y)).to_degrees(),
            exit_speed_mps: vel.norm(),
            exit_m: g,
            flight,
        });
        let parked = Vec3::new(-1.0e3 - 2.0 * id.0 as f64, -1.0e3, 1.0e3);
        world.retire(id, parked)?;
        retired[id.0 as usize] = true;
    }
    Ok(out)
}

/// The crater about the point under the nozzle: the bed's mean surface in rings against the
/// undisturbed bed's.
#[derive(Debug, Clone, PartialEq)]
pub struct CraterGauge {
    centre: (f64, f64),
    ring_m: f64,
    initial_m: Vec<f64>,
    threshold_m: f64,
}

/// One measure of the crater.
#[derive(Debug, Clone, PartialEq)]
pub struct Crater {
    /// Depth of the deepest ring, m: the exhaust scours hardest off the stagnation point, so
    /// the crater under a plume is a bowl or a trough ring.
    pub depth_m: f64,
    /// Mean depth over the innermost ring (a disc of one ring's width about the point under
    /// the nozzle), m.
    pub centre_depth_m: f64,
    /// Outer edge of the crater, m: from the deepest ring outwards, the inner edge of the
    /// first ring lowered by less than the threshold (0: no ring is).
    pub radius_m: f64,
    /// Whether the crater reaches the last ring inside the bed (its radius is then a lower
    /// bound).
    pub reaches_edge: bool,
    /// Depth in each ring, m (positive: lowered).
    pub depth_by_ring_m: Vec<f64>,
}

impl CraterGauge {
    /// Rings `ring_m` wide about the bed point under the nozzle, as many as fit inside the
    /// bed, measured against `undisturbed`; a ring is in the crater while it is lowered by more
    /// than `threshold_m`.
    pub fn new(undisturbed: &SurfaceMap, frame: &BedFrame, ring_m: f64, threshold_m: f64) -> Self {
        let (cx, cy) = (frame.origin_m.x, frame.origin_m.y);
        let w = frame.width_m;
        let room = cx.min(cy).min(w - cx).min(w - cy).max(ring_m);
        let rings = ((room / ring_m).floor() as usize).max(1);
        Self {
            centre: (cx, cy),
            ring_m,
            initial_m: undisturbed.ring_means(cx, cy, ring_m, rings),
            threshold_m,
        }
    }

    /// The rings' mid-radii, m (the first is the disc's centre, 0).
    pub fn radii_m(&self) -> Vec<f64> {
        (0..self.initial_m.len())
            .map(|k| {
                if k == 0 {
                    0.0
                } else {
                    (k as f64 + 0.5) * self.ring_m
                }
            })
            .collect()
    }

    /// The crater of the bed whose free surface is `map`.
    pub fn measure(&self, map: &SurfaceMap) -> Crater {
        let now = map.ring_means(
            self.centre.0,
            self.centre.1,
            self.ring_m,
            self.initial_m.len(),
        );
        let depth: Vec<f64> = self
            .initial_m
            .iter()
            .zip(&now)
            .map(|(a, b)| {
                if a.is_finite() && b.is_finite() {
                    a - b
                } else {
                    0.0
                }
            })
            .collect();
        let (deepest, max) =
            depth.iter().enumerate().fold(
                (0, f64::NEG_INFINITY),
                |a, (k, &d)| if d > a.1 { (k, d) } else { a },
            );
        let outer = if max > self.threshold_m {
            deepest
                + depth[deepest..]
                    .iter()
                    .take_while(|d| **d > self.threshold_m)
                    .count()
        } else {
            0
        };
        Crater {
            depth_m: max.max(0.0),
            centre_depth_m: depth[0],
            radius_m: outer as f64 * self.ring_m,
            reaches_edge: outer == depth.len(),
            depth_by_ring_m: depth,
        }
    }
}

/// What drives one blowing of a bed.
pub struct BlowSettings<'a> {
    /// The plume (its `bed` section says how it drives the bed).
    pub cfg: &'a PlumeConfig,
    /// The descent.
    pub profile: &'a crate::plume::descent::DescentProfile,
    /// Where the bed lies.
    pub frame: BedFrame,
    /// Fine-grain diameter, m: the surface map's cell, the exposed layer's depth and the
    /// probe of the start altitude.
    pub fine_diameter_m: f64,
    /// Grain density, kg/m^3.
    pub grain_density_kg_per_m3: f64,
}

/// One sample of the bed during the descent.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct BedSample {
    /// The descent's clock, s.
    pub time_s: f64,
    /// Nozzle-exit altitude, m.
    pub altitude_m: f64,
    /// Thrust, N (0: engine off).
    pub thrust_n: f64,
    /// Crater depth (its deepest ring), m.
    pub crater_depth_m: f64,
    /// Depth at the point under the nozzle, m.
    pub crater_centre_depth_m: f64,
    /// Crater radius, m.
    pub crater_radius_m: f64,
    /// Whether the crater reaches the bed's edge.
    pub crater_reaches_edge: bool,
    /// Grains whose centre lies in the domain (counted from their positions).
    pub grains_in_bed: usize,
    /// Grains handed to the tracers so far.
    pub grains_handed_off: usize,
    /// Grains handed off per second since the last sample.
    pub handed_off_per_s: f64,
    /// Grains the gas pushes.
    pub exposed: usize,
    /// Grains awake.
    pub awake: usize,
}

/// What the descent did to the bed.
#[derive(Debug, Clone)]
pub struct Blowing {
    /// Nozzle-exit altitude where the gas began to act on the bed, m.
    pub start_altitude_m: f64,
    /// When, s (the descent's clock).
    pub start_s: f64,
    /// When the footpads touch the ground, s.
    pub contact_s: f64,
    /// Their vertical velocity then, m/s (negative: down).
    pub contact_velocity_mps: f64,
    /// The samples.
    pub samples: Vec<BedSample>,
    /// The grains handed to the tracers.
    pub handoffs: Vec<Handoff>,
    /// The crater's rings' mid-radii, m.
    pub ring_radius_m: Vec<f64>,
    /// Depth by ring at each sample, m.
    pub crater_profiles_m: Vec<Vec<f64>>,
    /// The last crater (at contact).
    pub crater: Crater,
    /// DEM steps.
    pub steps: u64,
    /// DEM time step, s.
    pub time_step_s: f64,
    /// Grains in the bed at the start.
    pub grains: usize,
}

/// The altitude, thrust and attitude of the engine at `t` (None: off).
fn engine_at(
    profile: &crate::plume::descent::DescentProfile,
    t: f64,
) -> Option<crate::plume::steady::PlumeInput> {
    let s = profile.sample_at(t)?;
    Some(crate::plume::steady::PlumeInput {
        altitude_m: profile.altitude_at(t).0,
        thrust_n: s.thrust_n,
        attitude: s.attitude,
    })
}

/// The plume and its wall jet at `input`.
fn field_of(
    cfg: &PlumeConfig,
    input: &crate::plume::steady::PlumeInput,
) -> Result<(Plume, WallJet), SteadyError> {
    let plume = crate::plume::steady::plume_of(cfg, input)?;
    let grid = crate::plume::steady::steady_grid(cfg, &plume, input.altitude_m);
    let jet = WallJet::new(&plume, &grid)?;
    Ok((plume, jet))
}

/// When the gas begins to act: at `bed.start_altitude_m` if set, else at the start of the
/// first powered sample whose gas could wake a fine grain (the contact, if none could). Returns
/// the time and the altitude then.
pub fn start_of(s: &BlowSettings<'_>, contact_s: f64) -> Result<(f64, f64), BedPlumeError> {
    let p = s.profile;
    let t0 = p.start_s();
    if let Some(h) = s.cfg.bed.start_altitude_m {
        if p.altitude_at(t0).0 <= h {
            return Ok((t0, p.altitude_at(t0).0));
        }
        let (mut lo, mut hi) = (t0, contact_s);
        while hi - lo > 1e-6 {
            let mid = 0.5 * (lo + hi);
            if p.altitude_at(mid).0 > h {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        return Ok((hi, p.altitude_at(hi).0));
    }
    let d = s.fine_diameter_m;
    let weight =
        crate::plume::ejecta::sphere_mass_kg(d, s.grain_density_kg_per_m3) * s.cfg.gravity_mps2;
    let step = 0.1;
    let mut t = t0;
    while t < contact_s {
        if let Some(input) = engine_at(p, t) {
            let (plume, jet) = field_of(s.cfg, &input)?;
            let load = GasOnBed {
                field: &jet,
                pressure: Some(&plume),
                frame: s.frame,
                layer_m: d,
                grain_density_kg_per_m3: s.grain_density_kg_per_m3,
                grain_temperature_k: s.cfg.ejecta.grain_temperature_k,
            };
            if load.probe_max_force_n(d)? > s.cfg.bed.wake_weight_fraction * weight {
                let t = (t - step).max(t0);
                return Ok((t, p.altitude_at(t).0));
            }
        }
        t += step;
    }
    Ok((contact_s, p.altitude_at(contact_s).0))
}

/// Blows the bed of `world` (a settled bed, asleep) through the descent of `s` from the start
/// altitude to the footpads' contact: the gas acts while the engine fires, the bed goes on
/// under gravity after cut-off; grains that leave the domain go to the tracers.
/// `progress(done_s, total_s, awake)` after each load update.
pub fn blow(
    world: &mut World,
    s: &BlowSettings<'_>,
    progress: &mut dyn FnMut(f64, f64, usize),
) -> Result<Blowing, BedPlumeError> {
    let cfg = s.cfg;
    let c = &cfg.bed;
    let frame = s.frame;
    let d = s.fine_diameter_m;
    let (contact_s, contact_v) = s.profile.contact()?;
    let (start_s, start_altitude_m) = start_of(s, contact_s)?;
    world.prepare()?;
    let dt = world.dt_s();
    let per_update = ((c.force_update_s / dt).round() as u64).max(1);
    let ids = world.bodies().id.iter().map(|i| i.0 as usize + 1).max();
    let mut retired = vec![false; ids.unwrap_or(0)];
    let grains = (0..world.body_count())
        .filter(|&b| world.bodies().motion[b] == Motion::Free)
        .count();
    let map_of = |world: &World, retired: &[bool]| {
        SurfaceMap::of(world, frame.width_m, d, |b| {
            let bd = world.bodies();
            bd.motion[b] == Motion::Free && !retired[bd.id[b].0 as usize]
        })
    };
    let undisturbed = map_of(world, &retired);
    let gauge = CraterGauge::new(&undisturbed, &frame, 2.0 * d, 0.25 * d);
    let mut field: Option<(Plume, WallJet)> = None;
    let mut next_field = start_s;
    let mut next_sample = start_s;
    let mut t = start_s;
    let mut samples = Vec::new();
    let mut profiles = Vec::new();
    let mut handoffs: Vec<Handoff> = Vec::new();
    let mut last_sample = (start_s, 0usize);
    let mut update = LoadUpdate::default();
    let steps0 = world.steps();
    let sample = |world: &World,
                  map: &SurfaceMap,
                  t: f64,
                  handed: usize,
                  last: (f64, usize),
                  update: LoadUpdate|
     -> (BedSample, Crater) {
        let crater = gauge.measure(map);
        let bd = world.bodies();
        let in_bed = (0..bd.len())
            .filter(|&b| bd.motion[b] == Motion::Free && frame.inside(&body_state(world, b).0))
            .count();
        let engine = engine_at(s.profile, t);
        let rate = if t > last.0 {
            (handed - last.1) as f64 / (t - last.0)
        } else {
            0.0
        };
        (
            BedSample {
                time_s: t,
                altitude_m: s.profile.altitude_at(t).0,
                thrust_n: engine.map_or(0.0, |e| e.thrust_n),
                crater_depth_m: crater.depth_m,
                crater_centre_depth_m: crater.centre_depth_m,
                crater_radius_m: crater.radius_m,
                crater_reaches_edge: crater.reaches_edge,
                grains_in_bed: in_bed,
                grains_handed_off: handed,
                handed_off_per_s: rate,
                exposed: update.exposed,
                awake: world.awake_count(),
            },
            crater,
        )
    };
    let mut crater = gauge.measure(&undisturbed);
    while t < contact_s - 0.5 * dt {
        let engine = engine_at(s.profile, t);
        if t >= next_field - 0.5 * dt {
            field = match &engine {
                Some(input) => Some(field_of(cfg, input)?),
                None => None,
            };
            next_field += c.field_update_s;
        }
        if engine.is_none() {
            field = None;
        }
        let map = map_of(world, &retired);
        if t >= next_sample - 0.5 * dt {
            let (b, cr) = sample(world, &map, t, handoffs.len(), last_sample, update);
            tracing::debug!(
                "bed at {:.3} s, nozzle {:.3} m: crater {:.4} m deep, {:.3} m wide; {} exposed, {} awake, {} handed off",
                t,
                b.altitude_m,
                b.crater_depth_m,
                b.crater_radius_m,
                b.exposed,
                b.awake,
                b.grains_handed_off
            );
            last_sample = (t, handoffs.len());
            samples.push(b);
            profiles.push(cr.depth_by_ring_m.clone());
            crater = cr;
            next_sample += c.sample_s;
        }
        let load = field.as_ref().map(|(plume, jet)| GasOnBed {
            field: jet,
            pressure: Some(plume),
            frame,
            layer_m: d,
            grain_density_kg_per_m3: s.grain_density_kg_per_m3,
            grain_temperature_k: cfg.ejecta.grain_temperature_k,
        });
        update = apply_load(
            world,
            load.as_ref(),
            &map,
            &retired,
            c.wake_weight_fraction,
            cfg.gravity_mps2,
        )?;
        let left = ((contact_s - t) / dt).ceil().max(1.0) as u64;
        let n = per_update.min(left);
        world.run(n)?;
        t += n as f64 * dt;
        let altitude = s.profile.altitude_at(t).0;
        handoffs.extend(hand_off(
            world,
            &frame,
            &mut retired,
            field.as_ref().map(|f| &f.1),
            cfg,
            s.grain_density_kg_per_m3,
            t,
            altitude,
        )?);
        progress(t - start_s, contact_s - start_s, world.awake_count());
    }
    // The load ends with the engine: the bed goes to the touchdown without it.
    let map = map_of(world, &retired);
    apply_load::<WallJet>(world, None, &map, &retired, 1.0, cfg.gravity_mps2)?;
    let (b, cr) = sample(
        world,
        &map,
        t,
        handoffs.len(),
        last_sample,
        LoadUpdate::default(),
    );
    if samples.last().is_none_or(|l: &BedSample| l.time_s < t) {
        samples.push(b);
        profiles.push(cr.depth_by_ring_m.clone());
        crater = cr;
    }
    Ok(Blowing {
        start_altitude_m,
        start_s,
        contact_s,
        contact_velocity_mps: contact_v,
        samples,
        handoffs,
        ring_radius_m: gauge.radii_m(),
        crater_profiles_m: profiles,
        crater,
        steps: world.steps() - steps0,
        time_step_s: dt,
        grains,
    })
}
