//! Helpers shared by the integration tests.
#![allow(dead_code)]

use lunar_dust::config::Touchdown;
use lunar_dust::dem::{Material, NormalDashpot, TimeStep, Vec3, World, WorldParams};

/// The identity attitude `[w, x, y, z]`: the disc horizontal.
pub const LEVEL: [f64; 4] = [1.0, 0.0, 0.0, 0.0];

/// The paper's base touchdown: 2 m/s straight down, the disc level.
pub fn vertical_2mps() -> Touchdown {
    Touchdown {
        velocity_mps: Vec3::new(0.0, 0.0, -2.0),
        attitude_wxyz: LEVEL,
    }
}

/// The paper's dust (2770 kg/m³, kn = ks = 1e5 N/m, μ = 0.3, βn = βs = 0.7).
pub fn dust() -> Material {
    Material::default()
}

/// Sphere radius of the two-body tests, m.
pub const R: f64 = 1e-3;
/// Density, kg/m³.
pub const RHO: f64 = 2770.0;
/// Stiffness, N/m.
pub const KN: f64 = 1e5;

/// Mass of one test sphere, kg.
pub fn sphere_mass() -> f64 {
    RHO * 4.0 / 3.0 * std::f64::consts::PI * R.powi(3)
}

/// A material with the given damping ratios and friction.
pub fn material(beta_n: f64, beta_s: f64, mu: f64) -> Material {
    Material {
        name: "test".into(),
        density_kg_per_m3: RHO,
        normal_stiffness_n_per_m: KN,
        tangential_stiffness_n_per_m: KN,
        friction_coefficient: mu,
        normal_damping_ratio: beta_n,
        tangential_damping_ratio: beta_s,
    }
}

/// A world with a fixed step `dt_over_t0 · sqrt(m/kn)` (m: one test sphere).
pub fn world(dt_over_t0: f64, gravity: Vec3, law: NormalDashpot) -> World {
    let t0 = (sphere_mass() / KN).sqrt();
    World::new(WorldParams {
        gravity_mps2: gravity,
        time_step: TimeStep::Fixed(dt_over_t0 * t0),
        normal_dashpot: law,
        ..WorldParams::default()
    })
    .unwrap()
}

/// The settling box of the engine tests: `count` clumps of the paper's four shapes (equal
/// proportions, R1 0.8–1.2 mm, density 2770 kg/m³) in a 24 mm × 24 mm open box under lunar
/// gravity, βn = βs = 0.7, μ = 0.3, at the default step. The contact stiffness is 1e3 N/m
/// rather than the landing's 1e5 N/m so that the run fits in CI: the grains stay rigid (the
/// static overlap under the whole column's weight is below 0.1 % of a radius), and the step,
/// set from sqrt(m/k), is ten times longer.
pub fn settling_box(count: usize) -> World {
    use lunar_dust::dem::Wall;
    use lunar_dust::dem::shape::ShapeLibrary;
    use lunar_dust::scenario::packing::{PackingSpec, add_to_world, place};
    let mut w = World::new(WorldParams::default()).unwrap();
    let mat = w
        .add_material(Material {
            normal_stiffness_n_per_m: 1e3,
            tangential_stiffness_n_per_m: 1e3,
            ..dust()
        })
        .unwrap();
    for wall in Wall::container(Vec3::zeros(), Vec3::new(BOX, BOX, 1.0), true, mat) {
        w.add_wall(wall).unwrap();
    }
    let lib = ShapeLibrary::paper();
    let shapes: Vec<_> = lib.shapes.iter().map(|t| t.unit_shape().unwrap()).collect();
    let placements = place(&PackingSpec {
        shapes: &shapes,
        r1_range_m: (0.8e-3, 1.2e-3),
        count,
        lo_m: Vec3::zeros(),
        hi_m: Vec3::new(BOX, BOX, 0.0),
        gap_fraction: 0.02,
        seed: 11,
    })
    .unwrap();
    add_to_world(&mut w, &shapes, &placements, mat).unwrap();
    w.sort_bodies_spatially();
    w.prepare().unwrap();
    w
}

/// Side of the settling box, m.
pub const BOX: f64 = 0.024;

/// Copies the bag `src` to `dst` with the thrust (`/lander/thrust`'s `force.z`) of its `k`-th
/// thrust message (1-based) replaced by `fz`, for each `(k, fz)` of `bad`.
pub fn with_bad_thrusts(src: &std::path::Path, dst: &std::path::Path, bad: &[(usize, f64)]) {
    use lunar_dust::bag::{cdr, read::Bag, write::BagWriter, write::OfferedQos};
    use lunar_dust::ros::msgs::WrenchStamped;
    let src = Bag::open(src).unwrap();
    let mut w = BagWriter::create(dst).unwrap();
    let ids: Vec<_> = src
        .topics
        .iter()
        .map(|t| {
            w.add_topic_with_schema(&t.name, &t.ty, &t.schema_text, OfferedQos::DEFAULT, None)
                .unwrap()
        })
        .collect();
    let (thrust, _) = src.topic("/lander/thrust").unwrap();
    let mut n = 0;
    for m in &src.messages {
        let mut data = m.data.clone();
        if m.topic == thrust {
            n += 1;
            if let Some((_, fz)) = bad.iter().find(|(k, _)| *k == n) {
                let mut f: WrenchStamped = cdr::decode(&m.data).unwrap();
                f.wrench.force.z = *fz;
                data = cdr::encode(&f).unwrap();
            }
        }
        w.write(ids[m.topic], m.log_time_ns, m.publish_time_ns, &data)
            .unwrap();
    }
    w.finish().unwrap();
}
