//! Save and load the full state of a world: bodies, spheres, walls, materials, time, forces
//! of the last pass and every contact's tangential history, so that a loaded world continues
//! bit-for-bit as the saved one would have.
//!
//! File layout (little-endian): magic `LDCHKPT\0`, format version (u32), a caller's
//! fingerprint (u64; say, a hash of the configuration that built the state), payload length
//! (u64), payload (postcard), CRC-32 of the payload (u32). A file whose magic, version,
//! length, checksum, contents or fingerprint do not match is refused with the reason. Files
//! are written to a temporary name and renamed, so an interrupted save never leaves a torn
//! checkpoint in place of a good one.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::Vec3;
use super::body::{Bodies, Spheres};
use super::bond::Bonds;
use super::error::{DemError, DemResult};
use super::material::{MaterialTable, MaterialTableV3};
use super::neighbor::{HistoryEntry, LevelSet};
use super::wall::Wall;
use super::world::{World, WorldParams};

const MAGIC: &[u8; 8] = b"LDCHKPT\0";
/// Format version; bump on any change to the stored world state (`WorldState`).
pub const FORMAT_VERSION: u32 = 4;
/// The previous version (materials without rolling resistance), still read: cached beds
/// survive.
const FORMAT_VERSION_3: u32 = 3;
/// The version before (no bonds, no collision groups), still read.
const FORMAT_VERSION_2: u32 = 2;

/// A contact's history as versions 2 and 3 stored it: (owner or sphere, partner or wall, ξ).
type HistoryEntryV3 = (u32, u32, Vec3);

/// Histories of format 3 and earlier, their rolling rotation zero (they had none).
fn with_no_rolling(h: Vec<HistoryEntryV3>) -> Vec<HistoryEntry> {
    h.into_iter()
        .map(|(a, b, xi)| (a, b, xi, Vec3::zeros()))
        .collect()
}

/// The world as version 3 stored it: materials without rolling resistance.
#[derive(Deserialize)]
struct WorldStateV3 {
    params: WorldParams,
    materials: MaterialTableV3,
    walls: Vec<Wall>,
    wall_force: Vec<Vec3>,
    bodies: Bodies,
    spheres: Spheres,
    index_of: Vec<u32>,
    bonds: Bonds,
    pair_history: Vec<HistoryEntryV3>,
    wall_history: Vec<HistoryEntryV3>,
    time_s: f64,
    steps: u64,
    forces_valid: bool,
}

impl From<WorldStateV3> for WorldState {
    fn from(v: WorldStateV3) -> Self {
        WorldState {
            params: v.params,
            materials: v.materials.into(),
            walls: v.walls,
            wall_force: v.wall_force,
            bodies: v.bodies,
            spheres: v.spheres,
            index_of: v.index_of,
            bonds: v.bonds,
            pair_history: with_no_rolling(v.pair_history),
            wall_history: with_no_rolling(v.wall_history),
            time_s: v.time_s,
            steps: v.steps,
            forces_valid: v.forces_valid,
        }
    }
}

/// Sphere arrays as version 2 stored them.
#[derive(Deserialize)]
struct SpheresV2 {
    kin: Vec<super::body::SphereKin>,
    body: Vec<u32>,
    offset: Vec<Vec3>,
    material: Vec<super::material::MaterialId>,
}

/// The world as version 2 stored it.
#[derive(Deserialize)]
struct WorldStateV2 {
    params: WorldParams,
    materials: MaterialTableV3,
    walls: Vec<Wall>,
    wall_force: Vec<Vec3>,
    bodies: Bodies,
    spheres: SpheresV2,
    index_of: Vec<u32>,
    pair_history: Vec<HistoryEntryV3>,
    wall_history: Vec<HistoryEntryV3>,
    time_s: f64,
    steps: u64,
    forces_valid: bool,
}

impl From<WorldStateV2> for WorldState {
    fn from(v: WorldStateV2) -> Self {
        let n = v.spheres.kin.len();
        WorldState {
            params: v.params,
            materials: v.materials.into(),
            walls: v.walls,
            wall_force: v.wall_force,
            bodies: v.bodies,
            spheres: Spheres {
                kin: v.spheres.kin,
                body: v.spheres.body,
                offset: v.spheres.offset,
                material: v.spheres.material,
                collision_group: vec![0; n],
            },
            index_of: v.index_of,
            bonds: Bonds::default(),
            pair_history: with_no_rolling(v.pair_history),
            wall_history: with_no_rolling(v.wall_history),
            time_s: v.time_s,
            steps: v.steps,
            forces_valid: v.forces_valid,
        }
    }
}

#[derive(Serialize, Deserialize)]
struct WorldState {
    params: WorldParams,
    materials: MaterialTable,
    walls: Vec<Wall>,
    wall_force: Vec<Vec3>,
    bodies: Bodies,
    spheres: Spheres,
    index_of: Vec<u32>,
    bonds: Bonds,
    pair_history: Vec<HistoryEntry>,
    wall_history: Vec<HistoryEntry>,
    time_s: f64,
    steps: u64,
    forces_valid: bool,
}

fn refuse(path: &str, reason: impl Into<String>) -> DemError {
    DemError::Checkpoint {
        path: path.to_string(),
        reason: reason.into(),
    }
}

impl World {
    /// Serialises the state into bytes (see the module docs for the layout).
    pub fn checkpoint_bytes(&self, fingerprint: u64) -> DemResult<Vec<u8>> {
        let (pair_history, wall_history) = self.lists.export_history();
        let state = WorldState {
            params: self.params.clone(),
            materials: self.materials.clone(),
            walls: self.walls.clone(),
            wall_force: self.wall_force.clone(),
            bodies: self.bodies.clone(),
            spheres: self.spheres.clone(),
            index_of: self.index_of.clone(),
            bonds: self.bonds.clone(),
            pair_history,
            wall_history,
            time_s: self.time_s,
            steps: self.steps,
            forces_valid: self.forces_valid,
        };
        let payload = postcard::to_stdvec(&state)
            .map_err(|e| refuse("<memory>", format!("cannot encode: {e}")))?;
        let mut out = Vec::with_capacity(payload.len() + 32);
        out.extend_from_slice(MAGIC);
        out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
        out.extend_from_slice(&fingerprint.to_le_bytes());
        out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
        out.extend_from_slice(&payload);
        out.extend_from_slice(&crc32fast::hash(&payload).to_le_bytes());
        Ok(out)
    }

    /// Saves to `path` atomically (temporary file, then rename).
    pub fn save_checkpoint(&self, path: &Path, fingerprint: u64) -> DemResult<()> {
        let bytes = self.checkpoint_bytes(fingerprint)?;
        let io = |e: std::io::Error| DemError::Io {
            path: path.display().to_string(),
            source: e,
        };
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(io)?;
        }
        crate::fsutil::write_atomic(path, &bytes).map_err(io)
    }

    /// Loads a checkpoint saved by [`World::save_checkpoint`]. With `expected_fingerprint`,
    /// a checkpoint made for anything else is refused.
    pub fn load_checkpoint(path: &Path, expected_fingerprint: Option<u64>) -> DemResult<World> {
        let bytes = std::fs::read(path).map_err(|e| DemError::Io {
            path: path.display().to_string(),
            source: e,
        })?;
        Self::from_checkpoint_bytes(&bytes, expected_fingerprint, &path.display().to_string())
    }

    /// Decodes checkpoint bytes; `origin` names them in errors.
    pub fn from_checkpoint_bytes(
        bytes: &[u8],
        expected_fingerprint: Option<u64>,
        origin: &str,
    ) -> DemResult<World> {
        const HEAD: usize = 8 + 4 + 8 + 8;
        if bytes.len() < HEAD + 4 {
            return Err(refuse(origin, format!("truncated: {} bytes", bytes.len())));
        }
        if &bytes[..8] != MAGIC {
            return Err(refuse(origin, "not a lunar-dust checkpoint (bad magic)"));
        }
        let u32_at = |o: usize| u32::from_le_bytes(bytes[o..o + 4].try_into().unwrap());
        let u64_at = |o: usize| u64::from_le_bytes(bytes[o..o + 8].try_into().unwrap());
        let version = u32_at(8);
        if ![FORMAT_VERSION, FORMAT_VERSION_3, FORMAT_VERSION_2].contains(&version) {
            return Err(refuse(
                origin,
                format!(
                    "format version {version}, this build reads {FORMAT_VERSION_2} to {FORMAT_VERSION}"
                ),
            ));
        }
        let fingerprint = u64_at(12);
        let len = u64_at(20) as usize;
        if bytes.len() != HEAD + len + 4 {
            return Err(refuse(
                origin,
                format!(
                    "truncated or padded: header says {} payload bytes, file holds {}",
                    len,
                    bytes.len().saturating_sub(HEAD + 4)
                ),
            ));
        }
        let payload = &bytes[HEAD..HEAD + len];
        if crc32fast::hash(payload) != u32_at(HEAD + len) {
            return Err(refuse(origin, "checksum mismatch: the file is corrupt"));
        }
        if let Some(want) = expected_fingerprint {
            if want != fingerprint {
                return Err(refuse(
                    origin,
                    format!(
                        "made for a different configuration (fingerprint {fingerprint:016x}, expected {want:016x})"
                    ),
                ));
            }
        }
        let decode_err = |e: postcard::Error| refuse(origin, format!("cannot decode: {e}"));
        let st: WorldState = match version {
            FORMAT_VERSION_2 => postcard::from_bytes::<WorldStateV2>(payload)
                .map_err(decode_err)?
                .into(),
            FORMAT_VERSION_3 => postcard::from_bytes::<WorldStateV3>(payload)
                .map_err(decode_err)?
                .into(),
            _ => postcard::from_bytes(payload).map_err(decode_err)?,
        };
        Self::from_state(st).map_err(|e| refuse(origin, format!("inconsistent state: {e}")))
    }

    fn from_state(st: WorldState) -> DemResult<World> {
        let nb = st.bodies.len();
        let ns = st.spheres.len();
        let b = &st.bodies;
        let lens = [
            b.vel.len(),
            b.ang_mom.len(),
            b.omega.len(),
            b.orient.len(),
            b.mass.len(),
            b.inv_mass.len(),
            b.inertia.len(),
            b.inv_inertia.len(),
            b.force.len(),
            b.torque.len(),
            b.applied_force.len(),
            b.single.len(),
            b.motion.len(),
            b.bounding_radius.len(),
            b.axis_lever.len(),
            b.id.len(),
            b.asleep.len(),
            b.rest_s.len(),
            st.index_of.len(),
        ];
        if lens.iter().any(|&l| l != nb) || b.sphere_start.len() != nb + 1 {
            return Err(DemError::InvalidModel(
                "body arrays differ in length".into(),
            ));
        }
        let s = &st.spheres;
        if [
            s.body.len(),
            s.offset.len(),
            s.material.len(),
            s.collision_group.len(),
        ]
        .iter()
        .any(|&l| l != ns)
        {
            return Err(DemError::InvalidModel(
                "sphere arrays differ in length".into(),
            ));
        }
        if b.sphere_start.first() != Some(&0)
            || b.sphere_start.windows(2).any(|w| w[0] >= w[1])
            || *b.sphere_start.last().unwrap() as usize != ns
        {
            return Err(DemError::InvalidModel(
                "body sphere ranges are broken".into(),
            ));
        }
        for (i, &bi) in s.body.iter().enumerate() {
            let bi = bi as usize;
            if bi >= nb
                || !(b.sphere_start[bi] as usize..b.sphere_start[bi + 1] as usize).contains(&i)
            {
                return Err(DemError::InvalidModel(format!(
                    "sphere {i} names a wrong body"
                )));
            }
        }
        if s.material.iter().any(|&m| m as usize >= st.materials.len())
            || st
                .walls
                .iter()
                .any(|w| w.material as usize >= st.materials.len())
        {
            return Err(DemError::InvalidModel("unknown material id".into()));
        }
        let mut seen = vec![false; nb];
        for (id, &ix) in st.index_of.iter().enumerate() {
            let ix = ix as usize;
            if ix >= nb || seen[ix] || b.id[ix].0 as usize != id {
                return Err(DemError::InvalidModel("body id table is broken".into()));
            }
            seen[ix] = true;
        }
        let finite = |v: &Vec3| v.iter().all(|c| c.is_finite());
        if s.kin
            .iter()
            .any(|k| !(k.radius.is_finite() && k.radius > 0.0))
        {
            return Err(DemError::InvalidModel(
                "sphere radius not finite and > 0".into(),
            ));
        }
        if !(b.com.iter().all(finite)
            && b.vel.iter().all(finite)
            && b.ang_mom.iter().all(finite)
            && st.time_s.is_finite())
        {
            return Err(DemError::InvalidModel("non-finite state".into()));
        }
        if st
            .pair_history
            .iter()
            .any(|h| h.0 as usize >= ns || h.1 as usize >= ns)
            || st
                .wall_history
                .iter()
                .any(|h| h.0 as usize >= ns || h.1 as usize >= st.walls.len())
        {
            return Err(DemError::InvalidModel(
                "contact history names unknown spheres".into(),
            ));
        }
        let bn = st.bonds.len();
        if [
            st.bonds.b.len(),
            st.bonds.rest_length_m.len(),
            st.bonds.params.len(),
            st.bonds.shear_m.len(),
        ]
        .iter()
        .any(|&l| l != bn)
            || st
                .bonds
                .a
                .iter()
                .chain(&st.bonds.b)
                .any(|id| id.0 as usize >= nb)
        {
            return Err(DemError::InvalidModel(
                "bond arrays are broken or name unknown bodies".into(),
            ));
        }
        for (k, p) in st.bonds.params.iter().enumerate() {
            p.validate(&format!("bond[{k}]"))?;
        }
        for m in st.materials.iter() {
            m.validate()?;
        }
        for w in &st.walls {
            w.validate()?;
        }
        let mut world = World::new(st.params)?;
        world.materials = st.materials;
        world.walls = st.walls;
        world.wall_force = st.wall_force;
        if world.wall_force.len() != world.walls.len() {
            world.wall_force = vec![Vec3::zeros(); world.walls.len()];
        }
        world.bodies = st.bodies;
        world.spheres = st.spheres;
        world.index_of = st.index_of;
        world.bonds = st.bonds;
        world.time_s = st.time_s;
        world.steps = st.steps;
        world.levels = LevelSet::new(&world.spheres.kin);
        world
            .lists
            .install_history(ns, &world.levels, &st.pair_history, &st.wall_history);
        world.prepare()?;
        world.forces_valid = st.forces_valid;
        Ok(world)
    }
}
