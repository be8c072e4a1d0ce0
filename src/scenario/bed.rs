//! The regolith bed: a square trough holding a coarse lower layer of clumps (grains `size_ratio`
//! times the fine ones) under a fine upper layer of the four clump shapes in equal proportion,
//! placed without overlap and settled under gravity until at rest.
//!
//! **At rest** means: the kinetic energy (translation and rotation) is below
//! `bed.settle.kinetic_energy_ratio` times the potential energy the grains have released since
//! they were placed. Grains that have come to rest sleep meanwhile (the landing's sleep
//! thresholds), so the slow creep at the end of settling costs little; they wake if anything
//! strikes them.
//!
//! Settling is the costly part, so a settled bed is cached on disk as an engine checkpoint,
//! keyed by a hash of everything that shapes it (gravity, dust, bed, the lander's disc diameter
//! that sets the trough's width, the shape library, the format); a changed configuration
//! never reuses a stale bed.

use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::config::{BedConfig, LandingConfig};
use crate::dem::shape::{ShapeLibrary, UnitShape};
use crate::dem::{
    DemError, DemResult, Material, MaterialId, TimeStep, Vec3, Wall, WallShape, World, WorldParams,
};
use crate::scenario::packing::{PackingSpec, add_to_world, place};

/// Solid fraction assumed to turn a layer's depth into a grain count (a loose random pack of
/// clumps; the engine's settling test measures 0.53).
pub const PACKING_FRACTION: f64 = 0.55;
/// Thickness of the trough's side walls, m.
const WALL_THICKNESS_M: f64 = 0.02;
/// Material id of the dust in a bed world.
pub const DUST: MaterialId = 0;
/// Bumped whenever the way a bed is built changes.
const BED_FORMAT: u32 = 3;

/// Everything that shapes a settled bed, hashed for the cache key.
#[derive(Serialize)]
struct BedKey<'a> {
    format: u32,
    gravity_mps2: f64,
    time_step_s: Option<f64>,
    dust: MaterialKey<'a>,
    bed: &'a BedConfig,
    disc_diameter_m: f64,
    shapes: &'a [UnitShape],
}

/// A material as the cache keys hash it: its numbers in their declared order, without the name
/// (a label, which shapes nothing).
#[derive(Serialize)]
pub(crate) struct MaterialKey<'a> {
    density_kg_per_m3: &'a f64,
    normal_stiffness_n_per_m: &'a f64,
    tangential_stiffness_n_per_m: &'a f64,
    friction_coefficient: &'a f64,
    normal_damping_ratio: &'a f64,
    tangential_damping_ratio: &'a f64,
    /// Left out when zero, so that the keys of beds without rolling resistance do not change.
    #[serde(skip_serializing_if = "is_zero")]
    rolling_friction_coefficient: &'a f64,
    #[serde(skip_serializing_if = "is_zero")]
    rolling_damping_ratio: &'a f64,
}

fn is_zero(x: &&f64) -> bool {
    **x == 0.0
}

impl<'a> From<&'a Material> for MaterialKey<'a> {
    fn from(m: &'a Material) -> Self {
        MaterialKey {
            density_kg_per_m3: &m.density_kg_per_m3,
            normal_stiffness_n_per_m: &m.normal_stiffness_n_per_m,
            tangential_stiffness_n_per_m: &m.tangential_stiffness_n_per_m,
            friction_coefficient: &m.friction_coefficient,
            normal_damping_ratio: &m.normal_damping_ratio,
            tangential_damping_ratio: &m.tangential_damping_ratio,
            rolling_friction_coefficient: &m.rolling_friction_coefficient,
            rolling_damping_ratio: &m.rolling_damping_ratio,
        }
    }
}

/// FNV-1a, 64 bit: a stable hash (unlike `std`'s, it does not change between builds).
pub fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= *b as u64;
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

/// The shape library a configuration uses.
pub fn shape_library(cfg: &BedConfig) -> DemResult<ShapeLibrary> {
    load_library(cfg.shapes_file.as_deref())
}

/// The built-in shapes, or those of a shape-library file.
pub(crate) fn load_library(file: Option<&Path>) -> DemResult<ShapeLibrary> {
    match file {
        None => Ok(ShapeLibrary::paper()),
        Some(p) => {
            let text = std::fs::read_to_string(p).map_err(|e| DemError::Io {
                path: p.display().to_string(),
                source: e,
            })?;
            ShapeLibrary::from_yaml(&text)
        }
    }
}

pub(crate) fn pick_shapes(
    lib: &ShapeLibrary,
    names: &[String],
    key: &str,
) -> DemResult<Vec<UnitShape>> {
    names
        .iter()
        .map(|n| {
            lib.get(n)
                .ok_or_else(|| {
                    DemError::InvalidModel(format!(
                        "{key}: unknown shape `{n}` (the library has {})",
                        lib.shapes
                            .iter()
                            .map(|s| s.name.as_str())
                            .collect::<Vec<_>>()
                            .join(", ")
                    ))
                })
                .and_then(|t| t.unit_shape())
        })
        .collect()
}

/// A settled bed and what the landing needs to know about it.
pub struct SettledBed {
    /// The settled world (grains, floor, trough walls), as a checkpoint.
    pub checkpoint: Vec<u8>,
    /// Hash of everything that shaped it.
    pub fingerprint: u64,
    /// Height of the undisturbed surface, m: the median over columns (one fine grain wide) of
    /// the highest grain top in the column.
    pub surface_z_m: f64,
    /// Inner side of the trough, m.
    pub width_m: f64,
    /// Fine grains.
    pub fine_grains: usize,
    /// Coarse grains.
    pub coarse_grains: usize,
    /// Spheres in all grains.
    pub spheres: usize,
    /// Simulated settling time, s.
    pub settle_time_s: f64,
}

/// What the bed builder reports as it goes.
#[derive(Clone, Debug)]
pub enum BedProgress {
    /// Found in the cache.
    Cached(PathBuf),
    /// Not cached: building (spheres to settle).
    Building {
        /// Grains placed.
        grains: usize,
        /// Spheres.
        spheres: usize,
    },
    /// Settling: simulated time, and how far the kinetic energy is from the rest criterion
    /// (KE / (ratio × PE released); 1 means at rest).
    Settling {
        /// Simulated time, s.
        time_s: f64,
        /// KE over the rest threshold.
        over_threshold: f64,
        /// Grains not yet asleep.
        awake: usize,
        /// Time limit, s.
        max_time_s: f64,
    },
    /// Saved to the cache.
    Saved(PathBuf),
}

/// The cache directory: the config's, else [`default_cache_dir`].
pub fn cache_dir(cfg: &LandingConfig) -> PathBuf {
    cfg.cache_dir.clone().unwrap_or_else(default_cache_dir)
}

/// The cache directory of a configuration that names none: `$LUNAR_DUST_CACHE`, else the
/// user cache (`$XDG_CACHE_HOME/lunar-dust`, `~/.cache/lunar-dust`).
pub fn default_cache_dir() -> PathBuf {
    if let Some(d) = std::env::var_os("LUNAR_DUST_CACHE") {
        return PathBuf::from(d);
    }
    let base = std::env::var_os("XDG_CACHE_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cache")))
        .unwrap_or_else(std::env::temp_dir);
    base.join("lunar-dust")
}

/// The bed's cache key.
pub fn fingerprint(cfg: &LandingConfig) -> DemResult<u64> {
    let lib = shape_library(&cfg.bed)?;
    let mut shapes = pick_shapes(&lib, &cfg.bed.fine.shapes, "bed.fine.shapes")?;
    shapes.extend(pick_shapes(
        &lib,
        &cfg.bed.coarse.shapes,
        "bed.coarse.shapes",
    )?);
    let key = BedKey {
        format: BED_FORMAT,
        gravity_mps2: cfg.gravity_mps2,
        time_step_s: cfg.numerics.time_step_s,
        dust: (&cfg.dust).into(),
        bed: &BedConfig {
            shapes_file: None,
            ..cfg.bed.clone()
        },
        disc_diameter_m: cfg.lander.disc_diameter_m,
        shapes: &shapes,
    };
    let json = serde_json::to_vec(&key).expect("bed key serialises");
    Ok(fnv1a(&json))
}

/// Loads the settled bed from the cache, or builds, settles and caches it.
pub fn load_or_build(
    cfg: &LandingConfig,
    progress: &mut dyn FnMut(BedProgress),
) -> DemResult<SettledBed> {
    let fp = fingerprint(cfg)?;
    let dir = cache_dir(cfg);
    let path = dir.join(format!("bed-{fp:016x}.ckpt"));
    if path.exists() {
        match World::load_checkpoint(&path, Some(fp)) {
            Ok(world) => {
                progress(BedProgress::Cached(path.clone()));
                let bytes = std::fs::read(&path).map_err(|e| DemError::Io {
                    path: path.display().to_string(),
                    source: e,
                })?;
                return Ok(describe(cfg, &world, bytes, fp));
            }
            Err(e) => {
                // A damaged cache entry is rebuilt, not trusted.
                tracing::warn!("ignoring cached bed {}: {e}", path.display());
            }
        }
    }
    let world = build(cfg, progress)?;
    let bytes = world.checkpoint_bytes(fp)?;
    match world.save_checkpoint(&path, fp) {
        Ok(()) => progress(BedProgress::Saved(path)),
        Err(e) => tracing::warn!("could not cache the bed at {}: {e}", path.display()),
    }
    Ok(describe(cfg, &world, bytes, fp))
}

fn width(cfg: &LandingConfig) -> f64 {
    cfg.bed.width_lander_diameters * cfg.lander.disc_diameter_m
}

/// Mean volume of a clump drawn uniformly from the shapes and from R1 in [a, b], m³.
pub(crate) fn mean_volume(shapes: &[UnitShape], a: f64, b: f64) -> f64 {
    let mean_unit = shapes.iter().map(|s| s.volume).sum::<f64>() / shapes.len() as f64;
    let mean_r3 = if b > a {
        (b.powi(4) - a.powi(4)) / (4.0 * (b - a))
    } else {
        a.powi(3)
    };
    mean_unit * mean_r3
}

/// Builds and settles a bed (no cache).
pub fn build(cfg: &LandingConfig, progress: &mut dyn FnMut(BedProgress)) -> DemResult<World> {
    let lib = shape_library(&cfg.bed)?;
    let fine_shapes = pick_shapes(&lib, &cfg.bed.fine.shapes, "bed.fine.shapes")?;
    let coarse_shapes = pick_shapes(&lib, &cfg.bed.coarse.shapes, "bed.coarse.shapes")?;
    let w = width(cfg);
    let b = &cfg.bed;
    let (f_lo, f_hi) = (b.fine.r1_min_m, b.fine.r1_max_m);
    let (c_lo, c_hi) = (f_lo * b.coarse.size_ratio, f_hi * b.coarse.size_ratio);
    let area = w * w;
    let n_coarse = (area * b.coarse.depth_m * PACKING_FRACTION
        / mean_volume(&coarse_shapes, c_lo, c_hi))
    .round()
    .max(1.0) as usize;
    let n_fine = (area * b.fine.depth_m * PACKING_FRACTION / mean_volume(&fine_shapes, f_lo, f_hi))
        .round()
        .max(1.0) as usize;
    let params = WorldParams {
        gravity_mps2: Vec3::new(0.0, 0.0, -cfg.gravity_mps2),
        time_step: cfg
            .numerics
            .time_step_s
            .map_or(TimeStep::Auto, TimeStep::Fixed),
        // Settling always lets resting grains sleep (the default thresholds), whatever the
        // landing's own choice, so one bed serves both.
        sleep: crate::dem::SleepParams {
            enabled: true,
            ..crate::dem::SleepParams::default()
        },
        ..WorldParams::default()
    };
    let mut world = World::new(params)?;
    if let Some(t) = cfg.numerics.threads {
        world.set_threads(t)?;
    }
    let dust = world.add_material(cfg.dust.clone())?;
    debug_assert_eq!(dust, DUST);
    let coarse = place(&PackingSpec {
        shapes: &coarse_shapes,
        r1_range_m: (c_lo, c_hi),
        count: n_coarse,
        lo_m: Vec3::zeros(),
        hi_m: Vec3::new(w, w, 0.0),
        gap_fraction: 0.01,
        seed: b.seed,
    })?;
    let coarse_top = coarse
        .iter()
        .map(|p| p.position_m.z + coarse_shapes[p.shape].bounding_radius * p.r1_m)
        .fold(0.0, f64::max);
    let fine = place(&PackingSpec {
        shapes: &fine_shapes,
        r1_range_m: (f_lo, f_hi),
        count: n_fine,
        lo_m: Vec3::new(0.0, 0.0, coarse_top),
        hi_m: Vec3::new(w, w, 0.0),
        gap_fraction: 0.01,
        seed: b.seed.wrapping_add(1),
    })?;
    let top = fine
        .iter()
        .map(|p| p.position_m.z + fine_shapes[p.shape].bounding_radius * p.r1_m)
        .fold(coarse_top, f64::max);
    world.add_wall(Wall::plane("floor", Vec3::zeros(), Vec3::z(), dust))?;
    for wall in trough_walls(w, top + 0.01, dust) {
        world.add_wall(wall)?;
    }
    add_to_world(&mut world, &coarse_shapes, &coarse, dust)?;
    add_to_world(&mut world, &fine_shapes, &fine, dust)?;
    world.sort_bodies_spatially();
    world.prepare()?;
    progress(BedProgress::Building {
        grains: world.body_count(),
        spheres: world.sphere_count(),
    });
    let pe0 = world.potential_energy();
    let ratio = b.settle.kinetic_energy_ratio;
    let max_steps = (b.settle.max_time_s / world.dt_s()).ceil() as u64;
    let every = ((0.01 / world.dt_s()).ceil() as u64).max(1);
    let mut at_rest = false;
    world.run_until(max_steps, every, |w| {
        let (t, r) = w.kinetic_energy();
        let released = (pe0 - w.potential_energy()).max(f64::MIN_POSITIVE);
        let over = (t + r) / (ratio * released);
        progress(BedProgress::Settling {
            time_s: w.time_s(),
            over_threshold: over,
            awake: w.awake_count(),
            max_time_s: b.settle.max_time_s,
        });
        at_rest = (over < 1.0 || w.awake_count() == 0) && w.time_s() > 0.05;
        at_rest
    })?;
    if !at_rest {
        return Err(DemError::InvalidModel(format!(
            "the bed did not come to rest within bed.settle.max_time_s = {} s",
            b.settle.max_time_s
        )));
    }
    Ok(world)
}

/// The four side walls of a trough `[0, w]²`, as solid boxes outside it, up to `height_m`.
pub fn trough_walls(w: f64, height_m: f64, material: MaterialId) -> Vec<Wall> {
    let t = WALL_THICKNESS_M;
    let h = 0.5 * (height_m + t);
    let zc = height_m - h;
    let long = 0.5 * w + t;
    vec![
        Wall::cuboid(
            "side_x_min",
            Vec3::new(-0.5 * t, 0.5 * w, zc),
            Vec3::new(0.5 * t, long, h),
            material,
        ),
        Wall::cuboid(
            "side_x_max",
            Vec3::new(w + 0.5 * t, 0.5 * w, zc),
            Vec3::new(0.5 * t, long, h),
            material,
        ),
        Wall::cuboid(
            "side_y_min",
            Vec3::new(0.5 * w, -0.5 * t, zc),
            Vec3::new(long, 0.5 * t, h),
            material,
        ),
        Wall::cuboid(
            "side_y_max",
            Vec3::new(0.5 * w, w + 0.5 * t, zc),
            Vec3::new(long, 0.5 * t, h),
            material,
        ),
    ]
}

/// Lowers the trough's side walls of a bed world to `height_m` (at the landing, the rims stand
/// just above the surface, so that thrown grains fly over them and land outside).
pub fn set_rim_height(world: &mut World, height_m: f64) {
    let w = world.walls().len();
    for i in 0..w {
        if let WallShape::Cuboid {
            center_m,
            half_extents_m,
        } = &world.walls()[i].shape
        {
            let t = WALL_THICKNESS_M;
            let bottom = center_m.z - half_extents_m.z;
            let (c, e) = (*center_m, *half_extents_m);
            let new_h = 0.5 * (height_m - bottom);
            let wall = world.wall_mut(i);
            wall.shape = WallShape::Cuboid {
                center_m: Vec3::new(c.x, c.y, bottom + new_h),
                half_extents_m: Vec3::new(e.x, e.y, new_h.max(0.5 * t)),
            };
        }
    }
}

/// Height of the undisturbed surface of a bed world, m (see [`SettledBed::surface_z_m`]).
pub fn surface_height(world: &World, width_m: f64, column_m: f64) -> f64 {
    let n = ((width_m / column_m).floor() as usize).max(1);
    let mut top = vec![f64::NEG_INFINITY; n * n];
    let sp = world.spheres();
    for k in &sp.kin {
        let (x, y) = (k.pos.x / column_m, k.pos.y / column_m);
        if x < 0.0 || y < 0.0 || x >= n as f64 || y >= n as f64 {
            continue;
        }
        let c = (y as usize) * n + x as usize;
        top[c] = top[c].max(k.pos.z + k.radius);
    }
    // Columns next to the walls are shaped by them: use the interior.
    let mut inner: Vec<f64> = (0..n * n)
        .filter(|c| {
            let (i, j) = (c % n, c / n);
            n < 4 || (i > 0 && j > 0 && i + 1 < n && j + 1 < n)
        })
        .map(|c| top[c])
        .filter(|z| z.is_finite())
        .collect();
    inner.sort_by(f64::total_cmp);
    if inner.is_empty() {
        0.0
    } else {
        inner[inner.len() / 2]
    }
}

fn describe(cfg: &LandingConfig, world: &World, checkpoint: Vec<u8>, fp: u64) -> SettledBed {
    let w = width(cfg);
    let fine_r1 = cfg.bed.fine.r1_max_m;
    let coarse_threshold = 0.5 * (1.0 + cfg.bed.coarse.size_ratio) * fine_r1;
    let coarse_grains = world
        .bodies()
        .bounding_radius
        .iter()
        .filter(|r| **r > coarse_threshold)
        .count();
    SettledBed {
        surface_z_m: surface_height(world, w, 2.0 * fine_r1),
        width_m: w,
        fine_grains: world.body_count() - coarse_grains,
        coarse_grains,
        spheres: world.sphere_count(),
        settle_time_s: world.time_s(),
        checkpoint,
        fingerprint: fp,
    }
}

/// Default location of a cached bed (for messages).
pub fn cached_path(cfg: &LandingConfig) -> DemResult<PathBuf> {
    Ok(cache_dir(cfg).join(format!("bed-{:016x}.ckpt", fingerprint(cfg)?)))
}

/// True if `path` holds a bed checkpoint for `cfg`.
pub fn is_cached(cfg: &LandingConfig) -> bool {
    cached_path(cfg)
        .map(|p| Path::new(&p).exists())
        .unwrap_or(false)
}
