//! The lander: the paper's disc, a free rigid body made of spheres laid on a hexagonal lattice
//! inside the disc's outline, placed resting on the bed surface (touching, not overlapping) at
//! the trough's centre (upstream of it for an oblique touchdown, see [`start_xy`]), with the
//! touchdown velocity and attitude.

use nalgebra::UnitQuaternion;

use crate::config::LanderConfig;
use crate::dem::{BodyId, BodyInit, DemResult, MaterialId, ScaledClump, Vec3, World};

/// Sphere centres of the disc in its own frame (disc in the xy-plane, centred at the origin):
/// the points of a hexagonal lattice within radius `(D − d)/2`, its spacing the largest not
/// below `d` that puts a ring of points on that radius.
pub fn disc_spheres(cfg: &LanderConfig) -> Vec<(Vec3, f64)> {
    let r = 0.5 * cfg.sphere_diameter_m;
    let reach = 0.5 * cfg.disc_diameter_m - r;
    let rings = (reach / cfg.sphere_diameter_m).floor().max(0.0);
    let spacing = if rings >= 1.0 {
        reach / rings
    } else {
        cfg.sphere_diameter_m
    };
    let n = rings as i64;
    let mut out = Vec::new();
    for a in -2 * n..=2 * n {
        for b in -2 * n..=2 * n {
            let p = Vec3::new(
                (a as f64 + 0.5 * b as f64) * spacing,
                (b as f64 * 3f64.sqrt() / 2.0) * spacing,
                0.0,
            );
            if p.norm() <= reach + 1e-9 * spacing {
                out.push((p, r));
            }
        }
    }
    out
}

/// Where the disc's centre starts, (x, y) in m, on a trough `width_m` wide: at the centre for
/// a vertical touchdown; for an oblique one, moved upstream (against the velocity's horizontal
/// part) by as much as the trough allows while keeping `clearance_m` between the disc and the
/// upstream rim, so that the disc slides downstream without reaching the far rim (on a trough
/// 1.5 diameters wide, a 2 m/s touchdown 30° from vertical slides about 54 mm, more than the
/// 37 mm between a centred disc and the rim).
pub fn start_xy(
    width_m: f64,
    disc_diameter_m: f64,
    clearance_m: f64,
    velocity_mps: Vec3,
) -> (f64, f64) {
    let c = 0.5 * width_m;
    let horizontal = Vec3::new(velocity_mps.x, velocity_mps.y, 0.0);
    let h = horizontal.norm();
    if h <= 1e-9 * velocity_mps.norm().max(f64::MIN_POSITIVE) {
        return (c, c);
    }
    let u = horizontal / h;
    // The largest shift keeping the disc (radius D/2) within [clearance, W - clearance] along
    // both axes.
    let room = (0.5 * width_m - 0.5 * disc_diameter_m - clearance_m).max(0.0);
    let shift = room / u.x.abs().max(u.y.abs());
    (c - shift * u.x, c - shift * u.y)
}

/// Adds the disc to `world`: attitude `attitude` (disc frame → world), centre above
/// `(x, y)` lowered until its lowest sphere just touches a grain whose top lies below
/// `below_z_m` (or the floor), velocity `velocity_mps`. Returns its id.
pub fn add_disc(
    world: &mut World,
    cfg: &LanderConfig,
    material: MaterialId,
    centre_xy: (f64, f64),
    attitude: UnitQuaternion<f64>,
    velocity_mps: Vec3,
    below_z_m: f64,
) -> DemResult<BodyId> {
    let spheres = disc_spheres(cfg);
    let (clump, com) = ScaledClump::from_spheres(&spheres, cfg.material.density_kg_per_m3);
    // Height of the disc centre at which each disc sphere would first touch a bed sphere.
    let mut z_centre = f64::NEG_INFINITY;
    let kin = &world.spheres().kin;
    for (p, r) in &spheres {
        let off = attitude.transform_vector(p);
        let (x, y) = (centre_xy.0 + off.x, centre_xy.1 + off.y);
        // The floor.
        z_centre = z_centre.max(*r - off.z);
        for k in kin.iter().filter(|k| k.pos.z + k.radius < below_z_m) {
            let rho2 = (k.pos.x - x).powi(2) + (k.pos.y - y).powi(2);
            let reach = r + k.radius;
            if rho2 < reach * reach {
                let touch = k.pos.z + (reach * reach - rho2).sqrt();
                z_centre = z_centre.max(touch - off.z);
            }
        }
    }
    let centre = Vec3::new(centre_xy.0, centre_xy.1, z_centre + 1e-9);
    let mut init = BodyInit::at(centre + attitude.transform_vector(&com));
    init.orientation = attitude;
    init.velocity_mps = velocity_mps;
    world.add_body(&clump, material, init)
}
