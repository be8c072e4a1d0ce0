//! The triaxial compression test (Lu et al. 2011; `docs/method.md#triaxial-test`): a cylinder
//! of clumps inside a flexible membrane of bonded spheres that presses on it with the confining
//! stress σ2, between two rigid platens; the bottom platen rises at constant speed and the top
//! one measures the axial force.
//!
//! **Preparation** (once per specimen, cached): grains are placed without overlap in layers of
//! similar size (each layer a hexagonal lattice of cells one grain of that layer wide; the
//! layers' order is shuffled so sizes are mixed along the height) inside a rigid cylindrical
//! mould of the specimen's diameter; the grain count gives the target porosity at the target
//! height, then the top platen is servo-controlled to σ2 (the compaction overshoots it). With friction `preparation.compaction_friction` (0: frictionless grains slide into a
//! dense packing) they settle under gravity while the top platen descends (ten times faster
//! while it meets almost nothing, at `compaction_speed_mps` once it pushes) to the target
//! height.
//!
//! **Consolidation** (per run): the grains take the run's kn = ks, μ and μr, the mould is
//! removed and the membrane put in its place: `layers` rings of spheres of radius rb whose
//! inner surface is the mould's, more spheres in the middle rings than at the ends, each
//! sphere bonded to its ring neighbours and to the nearest spheres of the rings above and
//! below (bonds of the membrane's physical stiffness, [`physical_bond_stiffness`]), all in one
//! collision group (they overlap by design). The end rings are clamped to their platens (as
//! the lab's O-rings); every other sphere carries a horizontal force towards the axis
//! `Fb = σ2·2π·(Ri − rb)·hi / Ni`, re-evaluated every `update_every_steps` from the ring's
//! current mean radius `Ri` (so `Ri − rb` is the specimen's surface), its height share `hi`
//! and its count `Ni`: the membrane applies σ2 to the grains as the specimen bulges and
//! shortens. The top platen is servo-controlled until σ1 = σ2 and the grains are at rest;
//! then the bonds are set at rest where they are (the membrane fitted to the consolidated
//! specimen) and, for the `stiff` model, re-made with its stiffness.
//!
//! **Shearing**: the bottom platen (and the bottom ring) rise at `rate·H0`; each output row
//! averages over its strain interval σ1 = Fz/(π·R²) (Fz the grains' force on the top platen,
//! R the specimen's volume-equivalent radius `sqrt(V/(π·H))`, V the volume the membrane
//! encloses, from the rings' profile), the membrane's measured pressure (the grains' radial
//! contact forces on the free rings over their area), the applied confining stress (the
//! forces set, over the current lateral area) and the grains' Love–Weber average stress (from
//! their contact forces, over V), and reports ε = platen travel / H0 and εv = (V0 − V)/V0
//! (contraction positive).

use std::path::PathBuf;
use std::time::Instant;

use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::config::TriaxialConfig;
use crate::config::triaxial::{MembraneModel, PreparationConfig};
use crate::dem::shape::UnitShape;
use crate::dem::{
    BodyId, BodyInit, BondParams, DemError, DemResult, Material, MaterialId, Motion, Vec3, Wall,
    WallShape, World, WorldParams,
};
use crate::scenario::bed::{MaterialKey, fnv1a, load_library, pick_shapes};
use crate::scenario::packing::{Placement, random_orientation};

/// Bumped whenever the way a specimen is prepared changes.
const SPECIMEN_FORMAT: u32 = 2;
const GRAINS: MaterialId = 0;
const PLATEN: MaterialId = 1;
const MEMBRANE: MaterialId = 2;
const MEMBRANE_GROUP: u32 = 1;
/// Wall indices in a specimen world.
const BOTTOM: usize = 0;
const TOP: usize = 1;
const MOULD: usize = 2;

/// One output row.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TriaxialSample {
    /// Axial strain ε (platen travel / H0), mean over the row's interval.
    pub axial_strain: f64,
    /// Deviator stress σ1 − σ2, kPa.
    pub deviator_kpa: f64,
    /// Volumetric strain (V0 − V)/V0, contraction positive.
    pub volumetric_strain: f64,
    /// The membrane's measured confining stress (the grains' push on it over its area), kPa:
    /// the applied stress plus what the membrane's own tension adds.
    pub confining_kpa: f64,
    /// The applied confining forces over the current lateral area, kPa (σ2 by design).
    pub applied_confining_kpa: f64,
    /// The specimen's volume-equivalent radius, m.
    pub mean_radius_m: f64,
    /// The grains' average (Love–Weber) axial stress σzz over the membrane's enclosed
    /// volume, kPa: σ1 read from the contact forces inside.
    pub love_axial_kpa: f64,
    /// Their average lateral stress (σxx + σyy)/2, kPa.
    pub love_lateral_kpa: f64,
}

/// What a run measured besides its curve.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TriaxialSummary {
    /// Grain contact stiffness kn = ks, N/m.
    pub kn_n_per_m: f64,
    /// Grain friction μ.
    pub mu: f64,
    /// Grain rolling friction μr.
    pub mu_r: f64,
    /// The membrane's model: "physical" or "stiff".
    pub membrane: String,
    /// Its bonds' stiffness while shearing, N/m.
    pub membrane_bond_stiffness_n_per_m: f64,
    /// The tensile stiffness E·t those bonds stand for, N/m.
    pub membrane_tensile_stiffness_n_per_m: f64,
    /// Confining stress σ2, kPa.
    pub confining_kpa: f64,
    /// Grains.
    pub grains: usize,
    /// Spheres in grains.
    pub grain_spheres: usize,
    /// Membrane spheres.
    pub membrane_spheres: usize,
    /// Membrane bonds.
    pub bonds: usize,
    /// Time step, s.
    pub dt_s: f64,
    /// Porosity after compaction, in the mould.
    pub porosity_compacted: f64,
    /// Porosity after consolidation, when shearing starts.
    pub porosity_initial: f64,
    /// Specimen height when shearing starts, m.
    pub height_initial_m: f64,
    /// Bottom platen speed, m/s.
    pub platen_speed_mps: f64,
    /// Inertial number `I = ε̇·d·sqrt(ρ/σ2)`, d the mean grain diameter 2·R1.
    pub inertial_number: f64,
    /// Deviator at 4 % strain (interpolated), kPa.
    pub deviator_at_4pct_kpa: f64,
    /// Largest deviator of the smoothed curve, kPa.
    pub peak_kpa: f64,
    /// Its strain.
    pub peak_strain: f64,
    /// Largest drop of the smoothed curve after its peak, as a fraction of the peak.
    pub drop_after_peak: f64,
    /// True if that drop exceeds 5 % (a peak followed by softening); else hardening.
    pub softening: bool,
    /// Largest |σ_membrane − σ2|/σ2 over the rows (the measured push: with the membrane's
    /// own tension).
    pub confining_max_deviation: f64,
    /// Largest |σ_applied − σ2|/σ2 at any update while shearing (applied forces over the
    /// current lateral area).
    pub applied_confining_max_deviation: f64,
    /// The measured confining stress at 4 % strain (interpolated), kPa.
    pub confining_at_4pct_kpa: f64,
    /// Largest relative difference, over the rows from 1 % strain on, between the deviator
    /// read inside the specimen, `σzz(Love) − σ2 − W/(2A)` (W/(2A) half the grains' weight
    /// over the mean section: the inside carries on average half of it on top of the top
    /// platen's load), and the platens' `deviator_kpa`.
    pub love_deviator_max_deviation: f64,
    /// Grains found outside the membrane or the platens at the end.
    pub escaped_grains: usize,
    /// Consolidation steps.
    pub consolidation_steps: u64,
    /// Wall time of the consolidation, s.
    pub consolidation_wall_s: f64,
    /// Shearing steps.
    pub steps: u64,
    /// Wall time of the shearing, s.
    pub shear_wall_s: f64,
    /// Wall time of consolidation and shearing, s.
    pub wall_s: f64,
}

impl TriaxialSummary {
    /// "hardening" or "softening".
    pub fn behaviour(&self) -> &'static str {
        if self.softening {
            "softening"
        } else {
            "hardening"
        }
    }
}

/// A finished run.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct TriaxialRun {
    /// Rows, ε ascending (the first is the consolidated state).
    pub samples: Vec<TriaxialSample>,
    /// Figures.
    pub summary: TriaxialSummary,
}

/// What a run reports as it goes.
#[derive(Clone, Debug)]
pub enum TriaxialProgress {
    /// The compacted specimen was found in the cache.
    Cached(PathBuf),
    /// A calibration point's finished run was found in its store.
    Stored(PathBuf),
    /// Compacting in the mould: current height over the target.
    Compacting {
        /// Top platen height, m.
        height_m: f64,
        /// Target, m.
        target_m: f64,
    },
    /// Consolidating at σ2: σ1 so far.
    Consolidating {
        /// σ1, kPa.
        sigma1_kpa: f64,
    },
    /// Shearing: strain reached and the end strain.
    Shearing {
        /// ε so far.
        strain: f64,
        /// ε at the end.
        max_strain: f64,
    },
}

/// The compacted specimen (grains in the mould between the platens), as a checkpoint.
pub struct CompactedSpecimen {
    /// The world.
    pub checkpoint: Vec<u8>,
    /// Its porosity.
    pub porosity: f64,
    /// Total grain volume, m³.
    pub solid_volume_m3: f64,
    /// Mean circumscribed diameter 2·R1 of the grains, m.
    pub mean_diameter_m: f64,
    /// The checkpoint's key ([`specimen_fingerprint`] of the configuration that made it).
    pub fingerprint: u64,
    /// Wall time the compaction took when it was computed, s.
    pub compaction_wall_s: f64,
    /// Its steps.
    pub compaction_steps: u64,
}

fn model_err(msg: impl Into<String>) -> DemError {
    DemError::InvalidModel(msg.into())
}

/// Cache directory: the config's, else the one beds use by default.
fn cache_dir(cfg: &TriaxialConfig) -> PathBuf {
    cfg.cache_dir
        .clone()
        .unwrap_or_else(crate::scenario::bed::default_cache_dir)
}

#[derive(Serialize)]
struct SpecimenKey<'a> {
    format: u32,
    gravity_mps2: f64,
    specimen: &'a crate::config::triaxial::SpecimenConfig,
    grains: MaterialKey<'a>,
    platen: MaterialKey<'a>,
    preparation: &'a PreparationConfig,
    /// σ2 and the servo's update interval of the relief in the mould.
    confining_kpa: f64,
    update_every_steps: u64,
    shapes: &'a [UnitShape],
    threads_independent: bool,
}

fn shapes(cfg: &TriaxialConfig) -> DemResult<Vec<UnitShape>> {
    let lib = load_library(cfg.specimen.shapes_file.as_deref())?;
    pick_shapes(&lib, &cfg.specimen.shapes, "specimen.shapes")
}

/// The compacted specimen's cache key: everything that shapes it (not the run's kn, μ, σ2).
pub fn specimen_fingerprint(cfg: &TriaxialConfig) -> DemResult<u64> {
    let shapes = shapes(cfg)?;
    let preparation = PreparationConfig::default();
    let key = SpecimenKey {
        format: SPECIMEN_FORMAT,
        gravity_mps2: cfg.gravity_mps2,
        specimen: &crate::config::triaxial::SpecimenConfig {
            shapes_file: None,
            ..cfg.specimen.clone()
        },
        grains: (&cfg.grains).into(),
        platen: (&cfg.platen).into(),
        // The consolidation's keys do not shape the compacted specimen: at their defaults in
        // the key, so a run may change them and keep the cached specimen.
        preparation: &PreparationConfig {
            rest_strain_rate_per_s: preparation.rest_strain_rate_per_s,
            stress_tolerance: preparation.stress_tolerance,
            ..cfg.preparation.clone()
        },
        confining_kpa: cfg.loading.confining_kpa,
        update_every_steps: cfg.loading.update_every_steps,
        shapes: &shapes,
        threads_independent: true,
    };
    Ok(fnv1a(&serde_json::to_vec(&key).expect("key serialises")))
}

fn new_world(cfg: &TriaxialConfig) -> DemResult<World> {
    let mut world = World::new(WorldParams {
        gravity_mps2: Vec3::new(0.0, 0.0, -cfg.gravity_mps2),
        ..WorldParams::default()
    })?;
    if cfg.threads > 0 {
        world.set_threads(cfg.threads)?;
    }
    world.add_material(cfg.grains.clone())?;
    world.add_material(cfg.platen.clone())?;
    world.add_material(cfg.membrane.material.clone())?;
    Ok(world)
}

/// The points of a hexagonal lattice of spacing `cell` whose cell lies within a circle of
/// radius `radius` about the axis, (x, y) in m.
fn lattice_sites(radius: f64, cell: f64) -> Vec<(f64, f64)> {
    let reach = radius - 0.5 * cell;
    let n = (reach / cell).ceil() as i64 + 1;
    let mut sites = Vec::new();
    for a in -2 * n..=2 * n {
        for b in -n..=n {
            let p = (
                (a as f64 + 0.5 * b as f64) * cell,
                b as f64 * 0.75f64.sqrt() * cell,
            );
            if (p.0 * p.0 + p.1 * p.1).sqrt() <= reach {
                sites.push(p);
            }
        }
    }
    sites
}

/// Places grains inside the mould from z = 0 up.
fn place_grains(cfg: &TriaxialConfig, shapes: &[UnitShape]) -> DemResult<Vec<Placement>> {
    let s = &cfg.specimen;
    let radius = 0.5 * s.diameter_m;
    let solid = (1.0 - s.target_porosity) * std::f64::consts::PI * radius * radius * s.height_m;
    let mut rng = ChaCha8Rng::seed_from_u64(s.seed);
    // Draw grains until their volume reaches the solid volume.
    let mut grains: Vec<(usize, f64)> = Vec::new();
    let mut volume = 0.0;
    while volume < solid {
        let shape = grains.len() % shapes.len();
        let r1 = if s.r1_max_m > s.r1_min_m {
            rng.random_range(s.r1_min_m..=s.r1_max_m)
        } else {
            s.r1_min_m
        };
        volume += shapes[shape].volume * r1.powi(3);
        grains.push((shape, r1));
        if grains.len() > 5_000_000 {
            return Err(model_err(
                "specimen: more than 5 million grains (check r1_min_m against the size)",
            ));
        }
    }
    grains.shuffle(&mut rng);
    // Largest first; layers of similar size; then the layers in random order.
    let bound = |g: &(usize, f64)| shapes[g.0].bounding_radius * g.1;
    grains.sort_by(|a, b| bound(b).total_cmp(&bound(a)));
    let gap = 1.02;
    let mut layers: Vec<(f64, Vec<(usize, f64)>)> = Vec::new();
    let mut k = 0;
    while k < grains.len() {
        let cell = 2.0 * bound(&grains[k]) * gap;
        let sites = lattice_sites(radius, cell).len();
        if sites == 0 {
            return Err(model_err(format!(
                "specimen: a grain of R1 {:.4} m does not fit in the mould",
                grains[k].1
            )));
        }
        let end = (k + sites).min(grains.len());
        layers.push((cell, grains[k..end].to_vec()));
        k = end;
    }
    layers.shuffle(&mut rng);
    let mut out = Vec::with_capacity(grains.len());
    let mut z = 0.0;
    for (cell, members) in layers {
        let mut sites = lattice_sites(radius, cell);
        sites.shuffle(&mut rng);
        for ((shape, r1), p) in members.into_iter().zip(sites) {
            out.push(Placement {
                shape,
                r1_m: r1,
                position_m: Vec3::new(p.0, p.1, z + 0.5 * cell),
                orientation: random_orientation(&mut rng),
            });
        }
        z += cell;
    }
    Ok(out)
}

fn top_z(world: &World) -> f64 {
    match &world.walls()[TOP].shape {
        WallShape::Plane { point_m, .. } => point_m.z,
        _ => unreachable!("the top platen is a plane"),
    }
}

fn bottom_z(world: &World) -> f64 {
    match &world.walls()[BOTTOM].shape {
        WallShape::Plane { point_m, .. } => point_m.z,
        _ => unreachable!("the bottom platen is a plane"),
    }
}

/// Root-mean-square speed of the free bodies (mass-weighted), m/s.
fn rms_speed(world: &World, free_mass_kg: f64) -> f64 {
    let (t, _) = world.kinetic_energy();
    (2.0 * t / free_mass_kg.max(f64::MIN_POSITIVE)).sqrt()
}

/// Total mass of the free bodies, kg (the denominator of [`rms_speed`]).
fn free_mass_kg(world: &World) -> f64 {
    let b = world.bodies();
    (0..b.len())
        .filter(|&i| b.motion[i] == Motion::Free)
        .map(|i| b.mass[i])
        .sum()
}

/// The rms speed below which a phase counts as at rest, m/s.
fn rest_speed(cfg: &TriaxialConfig) -> f64 {
    cfg.preparation.rest_strain_rate_per_s * cfg.specimen.height_m
}

/// Stiffness at which the platen servo's gain was tuned, N/m.
const SERVO_REFERENCE_STIFFNESS_N_PER_M: f64 = 1e5;

/// Velocity of a servo-controlled top platen for the relative stress error `e = (σ − σt)/σt`,
/// m/s (up when over-stressed): proportional, at most the compaction speed, and inversely
/// proportional to the grains' stiffness above the one it was tuned at, so that the stress
/// change per update stays the same (a stiffer specimen answers a given platen travel with
/// proportionally more stress: at a fixed gain the servo overshoots and oscillates).
fn servo_velocity(cfg: &TriaxialConfig, e: f64) -> f64 {
    let soften = (SERVO_REFERENCE_STIFFNESS_N_PER_M / cfg.grains.normal_stiffness_n_per_m).min(1.0);
    0.5 * cfg.preparation.compaction_speed_mps * soften * e.clamp(-2.0, 2.0)
}

/// Builds and compacts a specimen in its mould (no cache).
pub fn compact(
    cfg: &TriaxialConfig,
    progress: &mut dyn FnMut(TriaxialProgress),
) -> DemResult<CompactedSpecimen> {
    let shapes = shapes(cfg)?;
    let s = &cfg.specimen;
    let radius = 0.5 * s.diameter_m;
    let t_compact = Instant::now();
    let placed = place_grains(cfg, &shapes)?;
    let mut world = new_world(cfg)?;
    world.set_material(
        GRAINS,
        Material {
            friction_coefficient: cfg.preparation.compaction_friction,
            ..cfg.grains.clone()
        },
    )?;
    let column_top = placed
        .iter()
        .map(|p| p.position_m.z + shapes[p.shape].bounding_radius * p.r1_m)
        .fold(0.0, f64::max);
    world.add_wall(Wall::plane(
        "bottom platen",
        Vec3::zeros(),
        Vec3::z(),
        PLATEN,
    ))?;
    world.add_wall(Wall::plane(
        "top platen",
        Vec3::new(0.0, 0.0, column_top + 1e-4),
        -Vec3::z(),
        PLATEN,
    ))?;
    world.add_wall(Wall::z_cylinder("mould", Vec3::zeros(), radius, PLATEN))?;
    let rho = cfg.grains.density_kg_per_m3;
    let mut solid = 0.0;
    let mut diameter = 0.0;
    for p in &placed {
        let clump = shapes[p.shape].scaled(p.r1_m, rho);
        solid += clump.mass_kg / rho;
        diameter += 2.0 * p.r1_m;
        let mut init = BodyInit::at(p.position_m);
        init.orientation = p.orientation;
        world.add_body(&clump, GRAINS, init)?;
    }
    let grains = placed.len();
    world.sort_bodies_spatially();
    world.prepare()?;
    let dt = world.dt_s();
    let pc = &cfg.preparation;
    let area = std::f64::consts::PI * radius * radius;
    let sigma2 = cfg.loading.confining_kpa * 1e3;
    let every = cfg.loading.update_every_steps;
    let max_steps = (pc.max_phase_time_s / dt).ceil() as u64;
    let mut steps = 0u64;
    // Descend: fast while the platen meets (almost) nothing, slowly while it pushes.
    loop {
        let h = top_z(&world);
        let left = h - s.height_m;
        if left <= 0.0 {
            break;
        }
        let pushing = world.wall_force(TOP).z / area > 0.01 * sigma2;
        let speed = if pushing {
            pc.compaction_speed_mps
        } else {
            10.0 * pc.compaction_speed_mps
        };
        let n = every.min(((left / (speed * dt)).ceil() as u64).max(1));
        let v = (left / (n as f64 * dt)).min(speed);
        world.set_wall_velocity(TOP, Vec3::new(0.0, 0.0, -v))?;
        world.run(n)?;
        steps += n;
        if steps % (50 * every) < every {
            progress(TriaxialProgress::Compacting {
                height_m: top_z(&world),
                target_m: s.height_m,
            });
        }
        if steps > max_steps {
            return Err(model_err(format!(
                "compaction did not reach the height {} m within preparation.max_phase_time_s",
                s.height_m
            )));
        }
    }
    // Relieve the compaction's overshoot in the mould: servo the top platen to σ2 (cached
    // with the specimen, so each run's consolidation starts near equilibrium).
    let mut calm = 0u32;
    let mut relieved = 0u64;
    while calm < 10 {
        world.run(every)?;
        relieved += every;
        let e = (world.wall_force(TOP).z / area - sigma2) / sigma2;
        world.set_wall_velocity(TOP, Vec3::new(0.0, 0.0, servo_velocity(cfg, e)))?;
        calm = if e.abs() < 0.05 { calm + 1 } else { 0 };
        if relieved > max_steps {
            return Err(model_err(format!(
                "the compacted specimen did not relax to {} kPa in the mould within \
                 preparation.max_phase_time_s",
                cfg.loading.confining_kpa
            )));
        }
    }
    steps += relieved;
    world.set_wall_velocity(TOP, Vec3::zeros())?;
    let h = top_z(&world) - bottom_z(&world);
    tracing::info!(
        "compaction: descended in {steps} steps, {:.1} s wall",
        t_compact.elapsed().as_secs_f64()
    );
    tracing::info!(
        "compacted {grains} grains to {:.2} mm in {:.3} s simulated ({} steps, dt {dt:.3e} s): porosity {:.4}, platen stress {:.1} kPa",
        1e3 * h,
        world.time_s(),
        world.steps(),
        1.0 - solid / (area * h),
        world.wall_force(TOP).z / area / 1e3
    );
    let fingerprint = specimen_fingerprint(cfg)?;
    Ok(CompactedSpecimen {
        compaction_wall_s: t_compact.elapsed().as_secs_f64(),
        compaction_steps: steps,
        fingerprint,
        checkpoint: world.checkpoint_bytes(fingerprint)?,
        porosity: 1.0 - solid / (area * h),
        solid_volume_m3: solid,
        mean_diameter_m: diameter / grains as f64,
    })
}

/// Loads the compacted specimen from the cache, or compacts and caches it.
pub fn load_or_compact(
    cfg: &TriaxialConfig,
    progress: &mut dyn FnMut(TriaxialProgress),
) -> DemResult<CompactedSpecimen> {
    let fp = specimen_fingerprint(cfg)?;
    let dir = cache_dir(cfg);
    let path = dir.join(format!("triaxial-{fp:016x}.ckpt"));
    let meta = dir.join(format!("triaxial-{fp:016x}.json"));
    if let (Ok(bytes), Ok(text)) = (std::fs::read(&path), std::fs::read_to_string(&meta)) {
        let parsed: Option<(f64, f64, f64, f64, u64)> = serde_json::from_str(&text).ok();
        match (
            World::from_checkpoint_bytes(&bytes, Some(fp), &path.display().to_string()),
            parsed,
        ) {
            (Ok(_), Some((porosity, solid, d, wall, steps))) => {
                progress(TriaxialProgress::Cached(path));
                return Ok(CompactedSpecimen {
                    compaction_wall_s: wall,
                    compaction_steps: steps,
                    fingerprint: fp,
                    checkpoint: bytes,
                    porosity,
                    solid_volume_m3: solid,
                    mean_diameter_m: d,
                });
            }
            (Err(e), _) => tracing::warn!("ignoring cached specimen {}: {e}", path.display()),
            _ => tracing::warn!("ignoring cached specimen {}: bad metadata", meta.display()),
        }
    }
    let spec = compact(cfg, progress)?;
    let saved = std::fs::create_dir_all(&dir)
        .and_then(|_| crate::fsutil::write_atomic(&path, &spec.checkpoint))
        .and_then(|_| {
            crate::fsutil::write_atomic(
                &meta,
                serde_json::to_string(&(
                    spec.porosity,
                    spec.solid_volume_m3,
                    spec.mean_diameter_m,
                    spec.compaction_wall_s,
                    spec.compaction_steps,
                ))
                .expect("serialises")
                .as_bytes(),
            )
        });
    if let Err(e) = saved {
        tracing::warn!("could not cache the specimen at {}: {e}", path.display());
    }
    Ok(spec)
}

/// One ring of the membrane.
struct Ring {
    bodies: Vec<BodyId>,
    free: bool,
}

/// The membrane's current shape.
struct Profile {
    /// Per ring: mean z, mean centre distance from the axis.
    rings: Vec<(f64, f64)>,
}

struct Membrane {
    rings: Vec<Ring>,
    rb: f64,
    /// The physical model's bonds, N/m.
    physical: BondParams,
    /// The stiff model's bonds.
    stiff: BondParams,
    /// E·t of the stiff model's bonds by the same rule, N/m.
    stiff_tensile_n_per_m: f64,
}

/// Bond stiffness k (normal = shear) of a bonded-sphere sheet of tensile stiffness `e_t`
/// (E·t, N/m), by strain energy: under a uniform hoop strain ε a bond of length L whose hoop
/// component is L·c stretches by ε·L·c² and shears by ε·L·c·s (s its axial share), storing
/// `½k·ε²·L²·c²` with ks = kn; the sheet of area A stores `½·E·t·ε²·A` (uniaxial hoop
/// stress, axial stress free). Equal energies give `k = E·t·A / Σ L²·c²`
/// (`hoop_moment_m2` = Σ L²·c², the strain-energy equivalence of Qu et al. 2019).
pub fn physical_bond_stiffness(e_t_n_per_m: f64, sheet_area_m2: f64, hoop_moment_m2: f64) -> f64 {
    e_t_n_per_m * sheet_area_m2 / hoop_moment_m2
}

impl Membrane {
    fn build(world: &mut World, cfg: &TriaxialConfig, z_bot: f64, z_top: f64) -> DemResult<Self> {
        let m = &cfg.membrane;
        let rb = m.sphere_radius_m;
        let ring_r = 0.5 * cfg.specimen.diameter_m + rb;
        let layers = m.layers;
        let pitch = (z_top - z_bot - 2.0 * rb * (1.0 + 1e-6)) / (layers - 1) as f64;
        let rho = m.material.density_kg_per_m3;
        let mut rings = Vec::with_capacity(layers);
        for i in 0..layers {
            let x = i as f64 / (layers - 1) as f64;
            let spacing = m.end_spacing
                + (m.middle_spacing - m.end_spacing) * (std::f64::consts::PI * x).sin();
            let n = ((std::f64::consts::TAU * ring_r) / (spacing * 2.0 * rb)).ceil() as usize;
            let z = z_bot + rb * (1.0 + 1e-6) + i as f64 * pitch;
            let free = i != 0 && i + 1 != layers;
            let phase = if i % 2 == 0 { 0.0 } else { 0.5 };
            let mut bodies = Vec::with_capacity(n);
            for j in 0..n {
                let a = std::f64::consts::TAU * (j as f64 + phase) / n as f64;
                let mut init = BodyInit::at(Vec3::new(ring_r * a.cos(), ring_r * a.sin(), z));
                init.collision_group = MEMBRANE_GROUP;
                if !free {
                    init.motion = Motion::Prescribed;
                }
                let clump = crate::dem::ScaledClump::sphere(rb, rho);
                bodies.push(world.add_body(&clump, MEMBRANE, init)?);
            }
            rings.push(Ring { bodies, free });
        }
        let angle = |j: usize, n: usize, i: usize| {
            std::f64::consts::TAU * (j as f64 + if i % 2 == 0 { 0.0 } else { 0.5 }) / n as f64
        };
        // Every bond first (each sphere to its ring neighbour; each sphere to the nearest, by
        // angle, of the next ring and each sphere of the next ring to the nearest of this one,
        // once per pair), so that the physical stiffness can be read off their geometry.
        let mut pairs: Vec<(BodyId, BodyId)> = Vec::new();
        for i in 0..layers {
            let n = rings[i].bodies.len();
            for j in 0..n {
                pairs.push((rings[i].bodies[j], rings[i].bodies[(j + 1) % n]));
            }
            if i + 1 == layers {
                continue;
            }
            let up = rings[i + 1].bodies.len();
            let nearest = |a: f64, count: usize, ring: usize| -> usize {
                let phase = if ring % 2 == 0 { 0.0 } else { 0.5 };
                let t = a / std::f64::consts::TAU * count as f64 - phase;
                (t.round() as i64).rem_euclid(count as i64) as usize
            };
            let mut between: Vec<(usize, usize)> = (0..n)
                .map(|j| (j, nearest(angle(j, n, i), up, i + 1)))
                .chain((0..up).map(|k| (nearest(angle(k, up, i + 1), n, i), k)))
                .collect();
            between.sort_unstable();
            between.dedup();
            pairs.extend(
                between
                    .into_iter()
                    .map(|(j, k)| (rings[i].bodies[j], rings[i + 1].bodies[k])),
            );
        }
        let sheet_area_m2 = std::f64::consts::TAU * ring_r * (layers - 1) as f64 * pitch;
        let hoop_moment_m2: f64 = pairs
            .iter()
            .map(|&(a, b)| {
                let d = world.position(b) - world.position(a);
                d.norm_squared() - d.z * d.z
            })
            .sum();
        let physical =
            physical_bond_stiffness(m.tensile_stiffness_n_per_m, sheet_area_m2, hoop_moment_m2);
        let params = BondParams {
            normal_stiffness_n_per_m: physical,
            shear_stiffness_n_per_m: physical,
            damping_ratio: m.bond_damping_ratio,
        };
        for &(a, b) in &pairs {
            world.add_bond(a, b, params)?;
        }
        let stiff = BondParams {
            normal_stiffness_n_per_m: m.stiff_bond_stiffness_n_per_m,
            shear_stiffness_n_per_m: m.stiff_bond_stiffness_n_per_m,
            damping_ratio: m.bond_damping_ratio,
        };
        let stiff_tensile = stiff.normal_stiffness_n_per_m * hoop_moment_m2 / sheet_area_m2;
        Ok(Membrane {
            rings,
            rb,
            physical: params,
            stiff,
            stiff_tensile_n_per_m: stiff_tensile,
        })
    }

    fn sphere_count(&self) -> usize {
        self.rings.iter().map(|r| r.bodies.len()).sum()
    }

    fn profile(&self, world: &World) -> Profile {
        Profile {
            rings: self
                .rings
                .iter()
                .map(|r| {
                    let (mut z, mut rho) = (0.0, 0.0);
                    for &b in &r.bodies {
                        let p = world.position(b);
                        z += p.z;
                        rho += (p.x * p.x + p.y * p.y).sqrt();
                    }
                    let n = r.bodies.len() as f64;
                    (z / n, rho / n)
                })
                .collect(),
        }
    }

    /// Height share of ring i: half the distance between its neighbours.
    fn share(p: &Profile, i: usize) -> f64 {
        0.5 * (p.rings[i + 1].0 - p.rings[i - 1].0)
    }

    /// Sets every free sphere's inward force for confining stress `sigma2_pa`.
    fn apply_pressure(&self, world: &mut World, p: &Profile, sigma2_pa: f64) -> DemResult<()> {
        for (i, r) in self.rings.iter().enumerate() {
            if !r.free {
                continue;
            }
            let f =
                sigma2_pa * std::f64::consts::TAU * (p.rings[i].1 - self.rb) * Self::share(p, i)
                    / r.bodies.len() as f64;
            for &b in &r.bodies {
                let x = world.position(b);
                let rho = (x.x * x.x + x.y * x.y).sqrt().max(f64::MIN_POSITIVE);
                world.set_applied_force(b, Vec3::new(-x.x / rho, -x.y / rho, 0.0) * f)?;
            }
        }
        Ok(())
    }

    /// The confining forces the free rings carry now (read back from the world), their
    /// components along the surface's inward normal summed, over the current lateral area of
    /// the specimen's surface: the surface of revolution through the rings' inner profile
    /// between the free rings' outer share bounds (frusta), Pa. The check on
    /// [`Membrane::apply_pressure`]: it equals σ2 while the shares stand for the surface.
    fn applied_pressure(&self, world: &World, p: &Profile) -> f64 {
        let r = |i: usize| p.rings[i].1 - self.rb;
        let last = p.rings.len() - 1;
        let mut force = 0.0;
        for (i, ring) in self.rings.iter().enumerate() {
            if !ring.free {
                continue;
            }
            // The surface's slope dr/dz at the ring, from its neighbours.
            let slope = (r(i + 1) - r(i - 1)) / (p.rings[i + 1].0 - p.rings[i - 1].0);
            let cos = 1.0 / (1.0 + slope * slope).sqrt();
            for &b in &ring.bodies {
                let x = world.position(b);
                let rho = (x.x * x.x + x.y * x.y).sqrt().max(f64::MIN_POSITIVE);
                let f = world.bodies().applied_force[world.index(b)];
                force -= cos * (f.x * x.x + f.y * x.y) / rho;
            }
        }
        let mid = |a: usize, b: usize| (0.5 * (p.rings[a].0 + p.rings[b].0), 0.5 * (r(a) + r(b)));
        let mut pts = vec![mid(0, 1)];
        pts.extend((1..last).map(|i| (p.rings[i].0, r(i))));
        pts.push(mid(last - 1, last));
        let area: f64 = pts
            .windows(2)
            .map(|w| {
                std::f64::consts::PI * (w[0].1 + w[1].1) * (w[1].0 - w[0].0).hypot(w[1].1 - w[0].1)
            })
            .sum();
        force / area
    }

    /// The grains' radial push on the free rings over their area, Pa.
    fn measured_pressure(&self, world: &World, p: &Profile) -> f64 {
        let (mut force, mut area) = (0.0, 0.0);
        for (i, r) in self.rings.iter().enumerate() {
            if !r.free {
                continue;
            }
            for &b in &r.bodies {
                let x = world.position(b);
                let rho = (x.x * x.x + x.y * x.y).sqrt().max(f64::MIN_POSITIVE);
                let f = world.contact_force(b);
                force += (f.x * x.x + f.y * x.y) / rho;
            }
            area += std::f64::consts::TAU * (p.rings[i].1 - self.rb) * Self::share(p, i);
        }
        force / area
    }

    /// Specimen volume from the rings' profile (inner surface, trapezoids of π·r²), m³.
    fn volume(&self, p: &Profile, z_bot: f64, z_top: f64) -> f64 {
        let mut pts: Vec<(f64, f64)> = Vec::with_capacity(p.rings.len() + 2);
        pts.push((z_bot, p.rings[0].1 - self.rb));
        pts.extend(p.rings.iter().map(|&(z, r)| (z, r - self.rb)));
        pts.push((z_top, p.rings.last().expect("rings").1 - self.rb));
        pts.windows(2)
            .map(|w| {
                0.5 * std::f64::consts::PI * (w[0].1.powi(2) + w[1].1.powi(2)) * (w[1].0 - w[0].0)
            })
            .sum()
    }

    fn set_ring_velocity(&self, world: &mut World, ring: usize, v: Vec3) -> DemResult<()> {
        for &b in &self.rings[ring].bodies {
            world.set_velocity(b, v)?;
        }
        Ok(())
    }
}

/// The grains' average (Love–Weber) stress over `volume_m3` (the membrane's enclosed
/// volume), compression positive, Pa: the sum of their contact stress moments
/// ([`World::contact_stress_moments`]) divided by the volume, symmetrised, negated (the
/// moments are tension positive). In equilibrium its σzz is the platens' load over the
/// specimen's mean section plus half the grains' weight over it: an independent reading of
/// σ1 from the contact forces inside.
fn love_stress(world: &World, grains: usize, volume_m3: f64) -> nalgebra::Matrix3<f64> {
    let moments = world.contact_stress_moments();
    let sum: nalgebra::Matrix3<f64> = moments.iter().take(grains).sum();
    -0.5 * (sum + sum.transpose()) / volume_m3
}

/// The run's state at one update.
struct Measure {
    /// The membrane's shape it was measured on (the pressure update uses it too).
    profile: Profile,
    sigma1_pa: f64,
    membrane_pa: f64,
    /// [`Membrane::applied_pressure`] of the forces last set, Pa.
    applied_pa: f64,
    radius_m: f64,
    volume_m3: f64,
}

fn measure(world: &World, membrane: &Membrane) -> DemResult<Measure> {
    let p = membrane.profile(world);
    let (zb, zt) = (bottom_z(world), top_z(world));
    let volume = membrane.volume(&p, zb, zt);
    let radius = (volume / (std::f64::consts::PI * (zt - zb))).sqrt();
    let m = Measure {
        sigma1_pa: world.wall_force(TOP).z / (std::f64::consts::PI * radius * radius),
        membrane_pa: membrane.measured_pressure(world, &p),
        applied_pa: membrane.applied_pressure(world, &p),
        radius_m: radius,
        volume_m3: volume,
        profile: p,
    };
    // A run that went unstable shows here first (forces of 1e20 N are still finite numbers
    // to the engine): say so rather than pass a NaN on to the platen servo.
    if !(m.sigma1_pa.is_finite() && m.membrane_pa.is_finite() && radius.is_finite()) {
        return Err(model_err(format!(
            "the specimen's state became non-finite at t = {:.6} s (axial stress {:e} Pa, \
             membrane pressure {:e} Pa, mean radius {:e} m): the run went unstable; a smaller \
             time step (or softer membrane bonds) is needed",
            world.time_s(),
            m.sigma1_pa,
            m.membrane_pa,
            radius
        )));
    }
    Ok(m)
}

/// Runs one triaxial test on `specimen`: consolidation at σ2 and shearing to
/// `loading.max_axial_strain`, with the grain parameters of `cfg.grains` (one compacted
/// specimen serves every kn, μ and σ2 of a calibration; its geometry must be `cfg`'s).
pub fn run(
    cfg: &TriaxialConfig,
    specimen: &CompactedSpecimen,
    progress: &mut dyn FnMut(TriaxialProgress),
) -> DemResult<TriaxialRun> {
    let started = Instant::now();
    let mut world = World::from_checkpoint_bytes(
        &specimen.checkpoint,
        Some(specimen.fingerprint),
        "compacted specimen",
    )?;
    if cfg.threads > 0 {
        world.set_threads(cfg.threads)?;
    }
    world.set_material(GRAINS, cfg.grains.clone())?;
    world.set_material(MEMBRANE, cfg.membrane.material.clone())?;
    world.set_material(PLATEN, cfg.platen.clone())?;
    let grains = world.body_count();
    let grain_spheres = world.sphere_count();
    // The membrane replaces the mould.
    if let WallShape::ZCylinder { radius_m, .. } = &mut world.wall_mut(MOULD).shape {
        *radius_m = 1e3;
    }
    let (zb, zt) = (bottom_z(&world), top_z(&world));
    let membrane = Membrane::build(&mut world, cfg, zb, zt)?;
    let last = membrane.rings.len() - 1;
    let sigma2 = cfg.loading.confining_kpa * 1e3;
    let every = cfg.loading.update_every_steps;
    world.prepare()?;
    let dt = world.dt_s();
    let max_steps = (cfg.preparation.max_phase_time_s / dt).ceil() as u64;
    let initial = membrane.profile(&world);
    membrane.apply_pressure(&mut world, &initial, sigma2)?;
    // Consolidation: servo the top platen (and its ring) to σ1 = σ2.
    let tol = cfg.preparation.stress_tolerance;
    let mut steps = 0u64;
    let mut calm = 0u32;
    let free_mass = free_mass_kg(&world);
    loop {
        world.run(every)?;
        steps += every;
        let m = measure(&world, &membrane)?;
        membrane.apply_pressure(&mut world, &m.profile, sigma2)?;
        let e = (m.sigma1_pa - sigma2) / sigma2;
        let v = Vec3::new(0.0, 0.0, servo_velocity(cfg, e));
        world.set_wall_velocity(TOP, v)?;
        membrane.set_ring_velocity(&mut world, last, v)?;
        // The membrane's own push may differ from σ2 here: its bonds, made at the mould's
        // radius, are compressed as the specimen contracts (set at rest below).
        let settled = e.abs() < tol
            && ((m.applied_pa - sigma2) / sigma2).abs() < tol
            && rms_speed(&world, free_mass) < rest_speed(cfg);
        calm = if settled { calm + 1 } else { 0 };
        if steps % (50 * every) < every {
            tracing::debug!(
                "consolidating t={:.4}s sigma1={:.2} kPa membrane={:.2} kPa rms speed={:.2e} m/s",
                steps as f64 * dt,
                m.sigma1_pa / 1e3,
                m.membrane_pa / 1e3,
                rms_speed(&world, free_mass)
            );
            progress(TriaxialProgress::Consolidating {
                sigma1_kpa: m.sigma1_pa / 1e3,
            });
        }
        if calm >= 10 {
            break;
        }
        if steps > max_steps {
            return Err(model_err(format!(
                "consolidation at {} kPa did not settle within preparation.max_phase_time_s \
                 (sigma1 {:.2} kPa, membrane {:.2} kPa)",
                cfg.loading.confining_kpa,
                m.sigma1_pa / 1e3,
                m.membrane_pa / 1e3
            )));
        }
    }
    tracing::info!(
        "consolidated in {:.4} s simulated ({steps} steps, dt {dt:.3e} s, {:.1} s wall)",
        steps as f64 * dt,
        started.elapsed().as_secs_f64()
    );
    world.set_wall_velocity(TOP, Vec3::zeros())?;
    membrane.set_ring_velocity(&mut world, last, Vec3::zeros())?;
    // The membrane is fitted to the consolidated specimen: its bonds are set at rest where
    // they are, so that shearing starts without the hoop compression of the contraction (a
    // latex sleeve wrinkles rather than bear it), and its tension counts from here.
    world.relax_bonds()?;
    let bonds_in_use = match cfg.membrane.model {
        MembraneModel::Physical => (
            membrane.physical.normal_stiffness_n_per_m,
            cfg.membrane.tensile_stiffness_n_per_m,
        ),
        MembraneModel::Stiff => {
            world.remake_bonds(membrane.stiff)?;
            world.prepare()?;
            (
                membrane.stiff.normal_stiffness_n_per_m,
                membrane.stiff_tensile_n_per_m,
            )
        }
    };
    let dt = world.dt_s();
    let (consolidation_steps, consolidation_wall_s) = (steps, started.elapsed().as_secs_f64());
    // Shearing.
    let l = &cfg.loading;
    let start = measure(&world, &membrane)?;
    let z0 = bottom_z(&world);
    let h0 = top_z(&world) - z0;
    let speed = l.axial_strain_rate_per_s * h0;
    let up = Vec3::new(0.0, 0.0, speed);
    world.set_wall_velocity(BOTTOM, up)?;
    membrane.set_ring_velocity(&mut world, 0, up)?;
    let updates_per_row =
        ((l.sample_strain * h0 / (speed * dt * every as f64)).round() as u64).max(1);
    let rows = (l.max_axial_strain / l.sample_strain).round() as usize;
    let start_love = love_stress(&world, grains, start.volume_m3);
    let mut samples = vec![TriaxialSample {
        axial_strain: 0.0,
        deviator_kpa: (start.sigma1_pa - sigma2) / 1e3,
        volumetric_strain: 0.0,
        confining_kpa: start.membrane_pa / 1e3,
        applied_confining_kpa: start.applied_pa / 1e3,
        mean_radius_m: start.radius_m,
        love_axial_kpa: start_love[(2, 2)] / 1e3,
        love_lateral_kpa: 0.5 * (start_love[(0, 0)] + start_love[(1, 1)]) / 1e3,
    }];
    let mut shear_steps = 0u64;
    let mut applied_max_deviation = 0.0f64;
    for _ in 0..rows {
        let mut acc = [0.0f64; 6];
        let (mut love_axial, mut love_lateral, mut probes) = (0.0, 0.0, 0u32);
        let probe_every = (updates_per_row / 4).max(1);
        for u in 0..updates_per_row {
            world.run(every)?;
            shear_steps += every;
            let m = measure(&world, &membrane)?;
            membrane.apply_pressure(&mut world, &m.profile, sigma2)?;
            // The forces that acted over the last interval, against the area they now face.
            applied_max_deviation =
                applied_max_deviation.max(((m.applied_pa - sigma2) / sigma2).abs());
            let strain = (bottom_z(&world) - z0) / h0;
            if (u + 1) % probe_every == 0 {
                let sigma = love_stress(&world, grains, m.volume_m3);
                love_axial += sigma[(2, 2)];
                love_lateral += 0.5 * (sigma[(0, 0)] + sigma[(1, 1)]);
                probes += 1;
            }
            for (a, v) in acc.iter_mut().zip([
                strain,
                m.sigma1_pa - sigma2,
                (start.volume_m3 - m.volume_m3) / start.volume_m3,
                m.membrane_pa,
                m.applied_pa,
                m.radius_m,
            ]) {
                *a += v;
            }
        }
        let n = updates_per_row as f64;
        let row = TriaxialSample {
            axial_strain: acc[0] / n,
            deviator_kpa: acc[1] / n / 1e3,
            volumetric_strain: acc[2] / n,
            confining_kpa: acc[3] / n / 1e3,
            applied_confining_kpa: acc[4] / n / 1e3,
            mean_radius_m: acc[5] / n,
            love_axial_kpa: love_axial / probes as f64 / 1e3,
            love_lateral_kpa: love_lateral / probes as f64 / 1e3,
        };
        progress(TriaxialProgress::Shearing {
            strain: row.axial_strain,
            max_strain: l.max_axial_strain,
        });
        samples.push(row);
    }
    let end = measure(&world, &membrane)?;
    let escaped = {
        let (zb, zt) = (bottom_z(&world), top_z(&world));
        let reach = end.radius_m * 1.5;
        (0..grains)
            .filter(|&i| {
                let p = world.position(BodyId(i as u32));
                (p.x * p.x + p.y * p.y).sqrt() > reach || p.z < zb || p.z > zt
            })
            .count()
    };
    let area0 = std::f64::consts::PI * start.radius_m.powi(2);
    let summary = summarise(
        cfg,
        &samples,
        SummaryInputs {
            grains,
            grain_spheres,
            membrane_spheres: membrane.sphere_count(),
            bonds: world.bonds().len(),
            dt_s: dt,
            porosity_compacted: specimen.porosity,
            porosity_initial: 1.0 - specimen.solid_volume_m3 / (area0 * h0),
            height_initial_m: h0,
            platen_speed_mps: speed,
            inertial_number: l.axial_strain_rate_per_s
                * specimen.mean_diameter_m
                * (cfg.grains.density_kg_per_m3 / sigma2).sqrt(),
            escaped_grains: escaped,
            membrane_bond_stiffness_n_per_m: bonds_in_use.0,
            membrane_tensile_stiffness_n_per_m: bonds_in_use.1,
            applied_confining_max_deviation: applied_max_deviation,
            half_weight_kpa: specimen.solid_volume_m3
                * cfg.grains.density_kg_per_m3
                * cfg.gravity_mps2
                * h0
                / (2.0 * start.volume_m3)
                / 1e3,
            consolidation_steps,
            consolidation_wall_s,
            steps: shear_steps,
            shear_wall_s: started.elapsed().as_secs_f64() - consolidation_wall_s,
            wall_s: started.elapsed().as_secs_f64(),
        },
    );
    Ok(TriaxialRun { samples, summary })
}

struct SummaryInputs {
    grains: usize,
    grain_spheres: usize,
    membrane_spheres: usize,
    bonds: usize,
    dt_s: f64,
    porosity_compacted: f64,
    porosity_initial: f64,
    height_initial_m: f64,
    platen_speed_mps: f64,
    inertial_number: f64,
    escaped_grains: usize,
    membrane_bond_stiffness_n_per_m: f64,
    membrane_tensile_stiffness_n_per_m: f64,
    applied_confining_max_deviation: f64,
    half_weight_kpa: f64,
    consolidation_steps: u64,
    consolidation_wall_s: f64,
    steps: u64,
    shear_wall_s: f64,
    wall_s: f64,
}

/// Deviator at strain `e` by linear interpolation between rows.
pub fn deviator_at(samples: &[TriaxialSample], e: f64) -> f64 {
    interpolate_at(samples, e, |r| r.deviator_kpa)
}

/// A row's quantity `q` at strain `e` by linear interpolation between rows (the last row's
/// beyond the curve's end).
pub fn interpolate_at(
    samples: &[TriaxialSample],
    e: f64,
    q: impl Fn(&TriaxialSample) -> f64,
) -> f64 {
    for w in samples.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        if e >= a.axial_strain && e <= b.axial_strain {
            let t = (e - a.axial_strain) / (b.axial_strain - a.axial_strain).max(f64::MIN_POSITIVE);
            return q(a) + t * (q(b) - q(a));
        }
    }
    samples.last().map_or(f64::NAN, q)
}

/// The curve smoothed by a running mean over ±`half` rows (the first row, the consolidated
/// state, is kept as it is).
pub fn smoothed(samples: &[TriaxialSample], half: usize) -> Vec<(f64, f64)> {
    (0..samples.len())
        .map(|i| {
            if i == 0 {
                return (samples[0].axial_strain, samples[0].deviator_kpa);
            }
            let lo = i.saturating_sub(half).max(1);
            let hi = (i + half).min(samples.len() - 1);
            let n = (hi - lo + 1) as f64;
            let d = samples[lo..=hi].iter().map(|s| s.deviator_kpa).sum::<f64>() / n;
            (samples[i].axial_strain, d)
        })
        .collect()
}

fn summarise(
    cfg: &TriaxialConfig,
    samples: &[TriaxialSample],
    s: SummaryInputs,
) -> TriaxialSummary {
    // Smooth over ±0.5 % strain so that contact noise is not read as a peak.
    let half = ((0.005 / cfg.loading.sample_strain).round() as usize).max(1);
    let curve = smoothed(samples, half);
    let (mut peak, mut peak_strain, mut peak_i) = (f64::NEG_INFINITY, 0.0, 0);
    for (i, &(e, d)) in curve.iter().enumerate() {
        if d > peak {
            (peak, peak_strain, peak_i) = (d, e, i);
        }
    }
    let after = curve[peak_i..]
        .iter()
        .map(|&(_, d)| d)
        .fold(f64::INFINITY, f64::min);
    let drop = if peak > 0.0 {
        (peak - after) / peak
    } else {
        0.0
    };
    let sigma2 = cfg.loading.confining_kpa;
    TriaxialSummary {
        kn_n_per_m: cfg.grains.normal_stiffness_n_per_m,
        mu: cfg.grains.friction_coefficient,
        mu_r: cfg.grains.rolling_friction_coefficient,
        membrane: cfg.membrane.model.as_str().into(),
        membrane_bond_stiffness_n_per_m: s.membrane_bond_stiffness_n_per_m,
        membrane_tensile_stiffness_n_per_m: s.membrane_tensile_stiffness_n_per_m,
        confining_kpa: sigma2,
        grains: s.grains,
        grain_spheres: s.grain_spheres,
        membrane_spheres: s.membrane_spheres,
        bonds: s.bonds,
        dt_s: s.dt_s,
        porosity_compacted: s.porosity_compacted,
        porosity_initial: s.porosity_initial,
        height_initial_m: s.height_initial_m,
        platen_speed_mps: s.platen_speed_mps,
        inertial_number: s.inertial_number,
        deviator_at_4pct_kpa: deviator_at(samples, 0.04),
        peak_kpa: peak,
        peak_strain,
        drop_after_peak: drop,
        softening: drop > 0.05,
        confining_max_deviation: samples
            .iter()
            .map(|r| ((r.confining_kpa - sigma2) / sigma2).abs())
            .fold(0.0, f64::max),
        applied_confining_max_deviation: s.applied_confining_max_deviation,
        love_deviator_max_deviation: samples
            .iter()
            .filter(|r| r.axial_strain >= 0.01)
            .map(|r| {
                let q = r.love_axial_kpa - sigma2 - s.half_weight_kpa;
                ((q - r.deviator_kpa) / r.deviator_kpa).abs()
            })
            .fold(0.0, f64::max),
        confining_at_4pct_kpa: interpolate_at(samples, 0.04, |r| r.confining_kpa),
        escaped_grains: s.escaped_grains,
        consolidation_steps: s.consolidation_steps,
        consolidation_wall_s: s.consolidation_wall_s,
        steps: s.steps,
        shear_wall_s: s.shear_wall_s,
        wall_s: s.wall_s,
    }
}

/// The CSV header of [`to_csv`].
pub const CSV_HEADER: &str = "axial_strain,deviator_kpa,volumetric_strain,confining_kpa,\
    applied_confining_kpa,mean_radius_m,love_axial_kpa,love_lateral_kpa";

/// The run's curve as CSV ([`CSV_HEADER`]'s columns).
pub fn to_csv(samples: &[TriaxialSample]) -> String {
    let mut out = format!("{CSV_HEADER}\n");
    for s in samples {
        out.push_str(&format!(
            "{:.6},{:.4},{:.6},{:.4},{:.4},{:.7},{:.4},{:.4}\n",
            s.axial_strain,
            s.deviator_kpa,
            s.volumetric_strain,
            s.confining_kpa,
            s.applied_confining_kpa,
            s.mean_radius_m,
            s.love_axial_kpa,
            s.love_lateral_kpa
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_specimen_key_follows_the_compaction_not_the_run() {
        let base = TriaxialConfig::default();
        let key = specimen_fingerprint(&base).unwrap();
        // (A run's own kn, μ, μr and σ2 reach the key through `calibrate::specimen_config`,
        // which puts the base's in their place.)
        let mut run = base.clone();
        run.loading.axial_strain_rate_per_s = 0.5;
        run.loading.max_axial_strain = 0.05;
        run.preparation.rest_strain_rate_per_s = 0.2;
        run.preparation.stress_tolerance = 0.01;
        run.threads = 1;
        assert_eq!(specimen_fingerprint(&run).unwrap(), key);
        for change in [
            |c: &mut TriaxialConfig| c.preparation.compaction_friction = 0.15,
            |c: &mut TriaxialConfig| c.loading.confining_kpa = 50.0,
            |c: &mut TriaxialConfig| c.loading.update_every_steps = 10,
            |c: &mut TriaxialConfig| c.specimen.target_porosity = 0.38,
            |c: &mut TriaxialConfig| c.specimen.seed = 2,
        ] {
            let mut other = base.clone();
            change(&mut other);
            assert_ne!(specimen_fingerprint(&other).unwrap(), key);
        }
    }

    fn rows(points: &[(f64, f64)]) -> Vec<TriaxialSample> {
        points
            .iter()
            .map(|&(e, q)| TriaxialSample {
                axial_strain: e,
                deviator_kpa: q,
                volumetric_strain: 0.0,
                confining_kpa: 26.0,
                applied_confining_kpa: 26.0,
                mean_radius_m: 0.0195,
                love_axial_kpa: q + 26.0,
                love_lateral_kpa: 26.0,
            })
            .collect()
    }

    #[test]
    fn deviator_is_interpolated_between_rows() {
        let r = rows(&[(0.0, 0.0), (0.03, 60.0), (0.05, 100.0)]);
        assert!((deviator_at(&r, 0.04) - 80.0).abs() < 1e-12);
        assert!((deviator_at(&r, 0.015) - 30.0).abs() < 1e-12);
    }

    #[test]
    fn a_plateau_hardens_and_a_peak_softens() {
        let cfg = TriaxialConfig::default();
        let inputs = || SummaryInputs {
            grains: 1,
            grain_spheres: 1,
            membrane_spheres: 1,
            bonds: 1,
            dt_s: 1e-6,
            porosity_compacted: 0.4,
            porosity_initial: 0.35,
            height_initial_m: 0.08,
            platen_speed_mps: 0.08,
            inertial_number: 1e-3,
            escaped_grains: 0,
            membrane_bond_stiffness_n_per_m: 240.0,
            membrane_tensile_stiffness_n_per_m: 420.0,
            applied_confining_max_deviation: 0.0,
            half_weight_kpa: 0.0,
            consolidation_steps: 1,
            consolidation_wall_s: 1.0,
            steps: 1,
            shear_wall_s: 1.0,
            wall_s: 2.0,
        };
        // Rising to a plateau (with a 2 % wobble): hardening.
        let plateau: Vec<(f64, f64)> = (0..=40)
            .map(|i| {
                let e = 0.0025 * i as f64;
                (
                    e,
                    100.0 * (1.0 - (-e / 0.01).exp()) * (1.0 + 0.02 * (i as f64).sin()),
                )
            })
            .collect();
        let s = summarise(&cfg, &rows(&plateau), inputs());
        assert!(!s.softening, "drop {}", s.drop_after_peak);
        // A peak at 4 % then down by a fifth: softening, peak found near 4 %.
        let peak: Vec<(f64, f64)> = (0..=40)
            .map(|i| {
                let e = 0.0025 * i as f64;
                let q = if e <= 0.04 {
                    100.0 * e / 0.04
                } else {
                    100.0 - 20.0 * (e - 0.04) / 0.06
                };
                (e, q)
            })
            .collect();
        let s = summarise(&cfg, &rows(&peak), inputs());
        assert!(s.softening);
        assert!((s.peak_strain - 0.04).abs() < 0.006, "{}", s.peak_strain);
        assert!(
            (s.drop_after_peak - 0.2).abs() < 0.03,
            "{}",
            s.drop_after_peak
        );
        assert!((s.deviator_at_4pct_kpa - 100.0).abs() < 1e-9);
    }

    #[test]
    fn the_csv_has_the_documented_columns() {
        let csv = to_csv(&rows(&[(0.0, 0.5), (0.01, 40.0)]));
        let mut lines = csv.lines();
        assert_eq!(
            lines.next(),
            Some(
                "axial_strain,deviator_kpa,volumetric_strain,confining_kpa,\
                 applied_confining_kpa,mean_radius_m,love_axial_kpa,love_lateral_kpa"
            )
        );
        let row: Vec<f64> = lines
            .nth(1)
            .unwrap()
            .split(',')
            .map(|v| v.parse().unwrap())
            .collect();
        assert_eq!(row, vec![0.01, 40.0, 0.0, 26.0, 26.0, 0.0195, 66.0, 26.0]);
    }
}
