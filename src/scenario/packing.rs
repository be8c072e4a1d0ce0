//! Placing grains without overlap: a loose lattice of cells, each a little wider than the
//! largest grain's circumscribed sphere, filled from the bottom up with randomly oriented
//! clumps, each jittered inside its cell. The grains then settle under gravity. The placement is
//! a pure function of its inputs and seed.

use nalgebra::UnitQuaternion;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::dem::shape::UnitShape;
use crate::dem::{BodyId, BodyInit, DemError, DemResult, MaterialId, Vec3, World};

/// One placed grain.
#[derive(Clone, Debug)]
pub struct Placement {
    /// Index into the shape list.
    pub shape: usize,
    /// Circumscribed radius R1, m.
    pub r1_m: f64,
    /// Centre of mass, m.
    pub position_m: Vec3,
    /// Orientation of the template.
    pub orientation: UnitQuaternion<f64>,
}

/// What to place.
#[derive(Clone, Debug)]
pub struct PackingSpec<'a> {
    /// Shapes, used in equal proportion (round-robin, then shuffled by the seed).
    pub shapes: &'a [UnitShape],
    /// Smallest and largest circumscribed radius R1, m (uniform in between).
    pub r1_range_m: (f64, f64),
    /// Grains to place.
    pub count: usize,
    /// Region to fill, m: `lo` is the bottom corner; cells are stacked upwards from `lo.z`
    /// until `count` are placed (the region's top is not a limit).
    pub lo_m: Vec3,
    /// Opposite corner (its z is ignored).
    pub hi_m: Vec3,
    /// Free space around each grain's bounding sphere, as a fraction of its diameter.
    pub gap_fraction: f64,
    /// Random seed.
    pub seed: u64,
}

/// Computes placements; fails if not one cell fits across the region.
pub fn place(spec: &PackingSpec) -> DemResult<Vec<Placement>> {
    if spec.shapes.is_empty() {
        return Err(DemError::InvalidModel("packing: no shapes".into()));
    }
    let (r_lo, r_hi) = spec.r1_range_m;
    if !(r_lo > 0.0 && r_hi >= r_lo && r_hi.is_finite()) {
        return Err(DemError::InvalidParameter {
            name: "packing.r1_range_m".into(),
            value: r_lo,
            requirement: "0 < min <= max".into(),
        });
    }
    let bound = spec
        .shapes
        .iter()
        .map(|s| s.bounding_radius)
        .fold(0.0, f64::max)
        * r_hi;
    let cell = 2.0 * bound * (1.0 + spec.gap_fraction.max(0.0));
    let span = spec.hi_m - spec.lo_m;
    let (nx, ny) = (
        (span.x / cell).floor() as usize,
        (span.y / cell).floor() as usize,
    );
    if nx == 0 || ny == 0 {
        return Err(DemError::InvalidModel(format!(
            "packing: a {cell:.4} m cell does not fit in a {:.4} m x {:.4} m region",
            span.x, span.y
        )));
    }
    let mut rng = ChaCha8Rng::seed_from_u64(spec.seed);
    let mut shapes: Vec<usize> = (0..spec.count).map(|i| i % spec.shapes.len()).collect();
    // Fisher–Yates, so equal proportions are mixed through the bed.
    for i in (1..shapes.len()).rev() {
        let j = rng.random_range(0..=i);
        shapes.swap(i, j);
    }
    let mut out = Vec::with_capacity(spec.count);
    for (k, &shape) in shapes.iter().enumerate() {
        let (ix, iy, iz) = (k % nx, (k / nx) % ny, k / (nx * ny));
        let r1 = if r_hi > r_lo {
            rng.random_range(r_lo..=r_hi)
        } else {
            r_lo
        };
        let slack = 0.5 * cell - spec.shapes[shape].bounding_radius * r1;
        let jitter = |rng: &mut ChaCha8Rng| {
            if slack > 0.0 {
                rng.random_range(-slack..slack)
            } else {
                0.0
            }
        };
        let centre = spec.lo_m
            + Vec3::new(
                (ix as f64 + 0.5) * cell + jitter(&mut rng),
                (iy as f64 + 0.5) * cell + jitter(&mut rng),
                (iz as f64 + 0.5) * cell + jitter(&mut rng),
            );
        out.push(Placement {
            shape,
            r1_m: r1,
            position_m: centre,
            orientation: random_orientation(&mut rng),
        });
    }
    Ok(out)
}

/// A uniformly random rotation (Shoemake's method), from three draws of `rng`.
pub fn random_orientation(rng: &mut ChaCha8Rng) -> UnitQuaternion<f64> {
    let (u1, u2, u3): (f64, f64, f64) = (rng.random(), rng.random(), rng.random());
    let tau = std::f64::consts::TAU;
    UnitQuaternion::new_normalize(nalgebra::Quaternion::new(
        u1.sqrt() * (tau * u3).cos(),
        (1.0 - u1).sqrt() * (tau * u2).sin(),
        (1.0 - u1).sqrt() * (tau * u2).cos(),
        u1.sqrt() * (tau * u3).sin(),
    ))
}

/// Adds placed grains to a world as free clumps of `material` at rest; returns their ids.
pub fn add_to_world(
    world: &mut World,
    shapes: &[UnitShape],
    placements: &[Placement],
    material: MaterialId,
) -> DemResult<Vec<BodyId>> {
    let rho = world.materials().get(material).density_kg_per_m3;
    placements
        .iter()
        .map(|p| {
            let clump = shapes[p.shape].scaled(p.r1_m, rho);
            let mut init = BodyInit::at(p.position_m);
            init.orientation = p.orientation;
            world.add_body(&clump, material, init)
        })
        .collect()
}
