//! The engine alone: a handful of the paper's clumps poured into a box under lunar gravity,
//! with a checkpoint that continues bit for bit. No configuration, no predictor.
//!
//! `cargo run --release --example engine_scene`

use lunar_dust::dem::shape::ShapeLibrary;
use lunar_dust::dem::{BodyInit, Material, Vec3, Wall, World, WorldParams};

fn main() -> anyhow::Result<()> {
    let mut world = World::new(WorldParams {
        gravity_mps2: Vec3::new(0.0, 0.0, -1.62),
        ..WorldParams::default()
    })?;
    // The paper's dust: kn = ks = 1e5 N/m, μ = 0.3, βn = βs = 0.7, 2770 kg/m³.
    let dust = world.add_material(Material::default())?;
    // An open box 30 mm on a side.
    let side_m = 0.03;
    for wall in Wall::container(Vec3::zeros(), Vec3::new(side_m, side_m, 1.0), true, dust) {
        world.add_wall(wall)?;
    }
    // Clumps of the paper's four templates (R1 = 2 mm) on a loose lattice, one shape after the
    // other; mass and inertia are those of the union of each clump's spheres.
    let shapes = ShapeLibrary::paper()
        .shapes
        .iter()
        .map(|t| t.unit_shape())
        .collect::<Result<Vec<_>, _>>()?;
    let r1_m = 2e-3;
    let mut ids = Vec::new();
    for k in 0..4 {
        for j in 0..4 {
            for i in 0..4 {
                let clump = shapes[ids.len() % shapes.len()].scaled(r1_m, 2770.0);
                let at = Vec3::new(
                    5e-3 + 6.5e-3 * i as f64,
                    5e-3 + 6.5e-3 * j as f64,
                    5e-3 + 7e-3 * k as f64,
                );
                ids.push(world.add_body(&clump, dust, BodyInit::at(at))?);
            }
        }
    }
    let n = ids.len();
    world.prepare()?;
    println!(
        "{n} clumps, {} spheres, dt = {:.3e} s",
        world.sphere_count(),
        world.dt_s()
    );

    // Let them fall and settle for 0.3 s, reporting the kinetic energy as they come to rest.
    let steps_per_report = (0.05 / world.dt_s()) as u64;
    for _ in 0..6 {
        world.run(steps_per_report)?;
        let (translation_j, rotation_j) = world.kinetic_energy();
        println!(
            "t = {:.2} s: kinetic energy {:.3e} J ({:.3e} J of it rotation), {} bodies awake",
            world.time_s(),
            translation_j + rotation_j,
            rotation_j,
            world.awake_count()
        );
    }

    // A checkpoint holds the whole state with contact history: the copy continues exactly.
    let bytes = world.checkpoint_bytes(0)?;
    let mut copy = World::from_checkpoint_bytes(&bytes, Some(0), "example")?;
    world.run(100)?;
    copy.run(100)?;
    for &id in &ids {
        assert_eq!(
            world.position(id).map(f64::to_bits),
            copy.position(id).map(f64::to_bits)
        );
    }
    println!("checkpoint restored and continued bit for bit");
    Ok(())
}
