//! Contact materials and the rule used when two of them meet.
//!
//! A material carries the *contact* properties of the linear spring–dashpot law (the stiffness
//! of a contact between two bodies of this material, not a per-particle stiffness), plus the
//! density that gives a body its mass.
//!
//! **Mixing rule** (two different materials `a`, `b` in contact):
//! - stiffness: harmonic mean, `k = 2·ka·kb / (ka + kb)`, i.e. two springs of stiffness `2·ka`
//!   and `2·kb` in series, each body taking its share of the deformation. Like meets like gives
//!   exactly `k`, so a single-material problem uses its stated contact stiffness (as LAMMPS'
//!   `gran/hooke/history` does).
//! - friction: the smaller coefficient, `μ = min(μa, μb)` (the weaker surface slips first, as in
//!   PFC).
//! - damping ratios: arithmetic mean, `β = (βa + βb) / 2`.
//! - rolling friction: the smaller coefficient, `μr = min(μra, μrb)`; its damping ratio the
//!   mean.
//!
//! The damping coefficient itself is set per contact from the effective mass of the two bodies,
//! `c = 2·β·sqrt(m_eff·k)`, `m_eff = m1·m2/(m1 + m2)` (a wall or prescribed body counts as
//! infinitely heavy, so `m_eff` is the free body's mass).

use serde::{Deserialize, Serialize};

use super::error::{DemError, DemResult, require_non_negative, require_positive};

/// A contact material. All quantities SI. Read from a configuration, a missing field takes its
/// [`Material::default`] value and a missing name is empty (the configuration names it).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Material {
    /// Name used in messages and configs.
    #[serde(default)]
    pub name: String,
    /// Grain density ρ, kg/m³ (used for clump masses; ignored for walls).
    pub density_kg_per_m3: f64,
    /// Normal contact stiffness kn, N/m.
    pub normal_stiffness_n_per_m: f64,
    /// Tangential contact stiffness ks, N/m.
    pub tangential_stiffness_n_per_m: f64,
    /// Coulomb friction coefficient μ (|Fs| ≤ μ·Fn).
    pub friction_coefficient: f64,
    /// Normal critical damping ratio βn, in [0, 1).
    pub normal_damping_ratio: f64,
    /// Tangential critical damping ratio βs, in [0, 1).
    pub tangential_damping_ratio: f64,
    /// Rolling friction coefficient μr of the elastic-plastic rolling resistance (type C of Ai
    /// et al. 2011, [`crate::dem::contact::rolling_resistance`]): the rolling torque is capped
    /// at `μr·R*·Fn`. 0 (the default): no rolling resistance, the law of the paper.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub rolling_friction_coefficient: f64,
    /// Critical damping ratio of the rolling spring, in [0, 1) (Ai et al. 2011 use 0.3); used
    /// only with rolling friction.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub rolling_damping_ratio: f64,
}

/// Left out of a configuration's JSON when zero, so that configurations without rolling
/// resistance keep their hashes (and their cached beds).
fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

impl Default for Material {
    /// The paper's lunar dust (Lu et al. 2011): 2770 kg/m³, kn = ks = 1e5 N/m, μ = 0.3,
    /// βn = βs = 0.7, named `dust`.
    fn default() -> Self {
        Material {
            name: "dust".into(),
            density_kg_per_m3: 2770.0,
            normal_stiffness_n_per_m: 1e5,
            tangential_stiffness_n_per_m: 1e5,
            friction_coefficient: 0.3,
            normal_damping_ratio: 0.7,
            tangential_damping_ratio: 0.7,
            rolling_friction_coefficient: 0.0,
            rolling_damping_ratio: 0.0,
        }
    }
}

impl Material {
    /// Checks every field; the error names the field, prefixed by `material[<name>]`.
    pub fn validate(&self) -> DemResult<()> {
        self.validate_at(&format!("material[{}]", self.name))
    }

    /// Checks every field; the error names the field, prefixed by `at` (say, a configuration
    /// key such as `dust`).
    pub fn validate_at(&self, at: &str) -> DemResult<()> {
        let p = |f: &str| format!("{at}.{f}");
        require_positive(p("density_kg_per_m3"), self.density_kg_per_m3)?;
        require_positive(p("normal_stiffness_n_per_m"), self.normal_stiffness_n_per_m)?;
        require_positive(
            p("tangential_stiffness_n_per_m"),
            self.tangential_stiffness_n_per_m,
        )?;
        require_non_negative(p("friction_coefficient"), self.friction_coefficient)?;
        require_non_negative(
            p("rolling_friction_coefficient"),
            self.rolling_friction_coefficient,
        )?;
        for (f, b) in [
            ("normal_damping_ratio", self.normal_damping_ratio),
            ("tangential_damping_ratio", self.tangential_damping_ratio),
            ("rolling_damping_ratio", self.rolling_damping_ratio),
        ] {
            if !(b.is_finite() && (0.0..1.0).contains(&b)) {
                return Err(DemError::InvalidParameter {
                    name: p(f),
                    value: b,
                    requirement: "damping ratio must lie in [0, 1)".into(),
                });
            }
        }
        Ok(())
    }
}

/// The contact parameters of one material pair, after mixing.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PairParams {
    /// kn, N/m.
    pub kn: f64,
    /// ks, N/m.
    pub ks: f64,
    /// μ.
    pub mu: f64,
    /// βn.
    pub beta_n: f64,
    /// βs.
    pub beta_s: f64,
    /// `2·βn·sqrt(kn)`: the normal dashpot is this times `sqrt(m_eff)`.
    pub normal_dashpot_coef: f64,
    /// `2·βs·sqrt(ks)`: the tangential dashpot is this times `sqrt(m_eff)`.
    pub tangential_dashpot_coef: f64,
    /// `−1/ks`, m/N: a slipping contact's spring is `ξ = −Fs/ks`, and the law multiplies by
    /// this instead of dividing per contact. Derived, so not stored: a loaded table mixes its
    /// pairs afresh (the stored layout is the one saved before this field existed).
    #[serde(skip)]
    pub neg_inv_ks: f64,
    /// μr (0: no rolling resistance). Derived from the materials, not stored.
    #[serde(skip)]
    pub mu_r: f64,
    /// `2.25·kn·μr²`: the rolling spring is this times `R*²`, N·m/rad (Ai et al. 2011, eq. 25).
    #[serde(skip)]
    pub rolling_stiffness_coef: f64,
    /// `2·βr·sqrt(2.25·kn·μr²)`: the rolling dashpot is this times `R*²·sqrt(m_eff)`, N·m·s/rad
    /// (`2·βr·sqrt(kr·I)`, `I = m_eff·R*²`).
    #[serde(skip)]
    pub rolling_dashpot_coef: f64,
}

impl PairParams {
    /// Mixes two materials by the rule in the module docs.
    pub fn mix(a: &Material, b: &Material) -> Self {
        let h = |x: f64, y: f64| 2.0 * x * y / (x + y);
        let kn = h(a.normal_stiffness_n_per_m, b.normal_stiffness_n_per_m);
        let ks = h(
            a.tangential_stiffness_n_per_m,
            b.tangential_stiffness_n_per_m,
        );
        let beta_n = 0.5 * (a.normal_damping_ratio + b.normal_damping_ratio);
        let beta_s = 0.5 * (a.tangential_damping_ratio + b.tangential_damping_ratio);
        let mu_r = a
            .rolling_friction_coefficient
            .min(b.rolling_friction_coefficient);
        let beta_r = 0.5 * (a.rolling_damping_ratio + b.rolling_damping_ratio);
        let kr_coef = 2.25 * kn * mu_r * mu_r;
        PairParams {
            kn,
            ks,
            mu: a.friction_coefficient.min(b.friction_coefficient),
            beta_n,
            beta_s,
            normal_dashpot_coef: 2.0 * beta_n * kn.sqrt(),
            tangential_dashpot_coef: 2.0 * beta_s * ks.sqrt(),
            neg_inv_ks: -1.0 / ks,
            mu_r,
            rolling_stiffness_coef: kr_coef,
            rolling_dashpot_coef: 2.0 * beta_r * kr_coef.sqrt(),
        }
    }
}

/// Identifies a material inside a [`MaterialTable`].
pub type MaterialId = u16;

/// All materials of a world with the mixed parameters of every pair, looked up in O(1).
/// The pairs are derived from the materials: a loaded table mixes them afresh.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(from = "StoredMaterialTable", into = "StoredMaterialTable")]
pub struct MaterialTable {
    materials: Vec<Material>,
    pairs: Vec<PairParams>,
}

/// A material as a checkpoint stores it: every field, always (postcard names no fields, so a
/// field left out when zero, as configurations leave the rolling ones, would shift the rest).
#[derive(Clone, Serialize, Deserialize)]
struct StoredMaterial {
    name: String,
    density_kg_per_m3: f64,
    normal_stiffness_n_per_m: f64,
    tangential_stiffness_n_per_m: f64,
    friction_coefficient: f64,
    normal_damping_ratio: f64,
    tangential_damping_ratio: f64,
    rolling_friction_coefficient: f64,
    rolling_damping_ratio: f64,
}

impl From<&Material> for StoredMaterial {
    fn from(m: &Material) -> Self {
        StoredMaterial {
            name: m.name.clone(),
            density_kg_per_m3: m.density_kg_per_m3,
            normal_stiffness_n_per_m: m.normal_stiffness_n_per_m,
            tangential_stiffness_n_per_m: m.tangential_stiffness_n_per_m,
            friction_coefficient: m.friction_coefficient,
            normal_damping_ratio: m.normal_damping_ratio,
            tangential_damping_ratio: m.tangential_damping_ratio,
            rolling_friction_coefficient: m.rolling_friction_coefficient,
            rolling_damping_ratio: m.rolling_damping_ratio,
        }
    }
}

impl From<StoredMaterial> for Material {
    fn from(m: StoredMaterial) -> Self {
        Material {
            name: m.name,
            density_kg_per_m3: m.density_kg_per_m3,
            normal_stiffness_n_per_m: m.normal_stiffness_n_per_m,
            tangential_stiffness_n_per_m: m.tangential_stiffness_n_per_m,
            friction_coefficient: m.friction_coefficient,
            normal_damping_ratio: m.normal_damping_ratio,
            tangential_damping_ratio: m.tangential_damping_ratio,
            rolling_friction_coefficient: m.rolling_friction_coefficient,
            rolling_damping_ratio: m.rolling_damping_ratio,
        }
    }
}

/// A [`MaterialTable`] as it is stored (checkpoints keep the pairs' layout of earlier
/// versions); only its materials are read back.
#[derive(Serialize, Deserialize)]
struct StoredMaterialTable {
    materials: Vec<StoredMaterial>,
    pairs: Vec<PairParams>,
}

impl From<StoredMaterialTable> for MaterialTable {
    fn from(stored: StoredMaterialTable) -> Self {
        MaterialTable::of(stored.materials.into_iter().map(Material::from).collect())
    }
}

impl From<MaterialTable> for StoredMaterialTable {
    fn from(t: MaterialTable) -> Self {
        StoredMaterialTable {
            materials: t.materials.iter().map(StoredMaterial::from).collect(),
            pairs: t.pairs,
        }
    }
}

/// A material as checkpoints of format 3 and earlier stored it (no rolling resistance).
#[derive(Deserialize)]
struct StoredMaterialV3 {
    name: String,
    density_kg_per_m3: f64,
    normal_stiffness_n_per_m: f64,
    tangential_stiffness_n_per_m: f64,
    friction_coefficient: f64,
    normal_damping_ratio: f64,
    tangential_damping_ratio: f64,
}

/// A [`MaterialTable`] as checkpoints of format 3 and earlier stored it.
#[derive(Deserialize)]
pub(crate) struct MaterialTableV3 {
    materials: Vec<StoredMaterialV3>,
    #[allow(dead_code)]
    pairs: Vec<PairParams>,
}

impl From<MaterialTableV3> for MaterialTable {
    fn from(stored: MaterialTableV3) -> Self {
        MaterialTable::of(
            stored
                .materials
                .into_iter()
                .map(|m| Material {
                    name: m.name,
                    density_kg_per_m3: m.density_kg_per_m3,
                    normal_stiffness_n_per_m: m.normal_stiffness_n_per_m,
                    tangential_stiffness_n_per_m: m.tangential_stiffness_n_per_m,
                    friction_coefficient: m.friction_coefficient,
                    normal_damping_ratio: m.normal_damping_ratio,
                    tangential_damping_ratio: m.tangential_damping_ratio,
                    rolling_friction_coefficient: 0.0,
                    rolling_damping_ratio: 0.0,
                })
                .collect(),
        )
    }
}

impl MaterialTable {
    /// The table of `materials` (as stored: already validated), its pairs mixed.
    fn of(materials: Vec<Material>) -> Self {
        let mut table = MaterialTable {
            materials,
            pairs: Vec::new(),
        };
        table.rebuild_pairs();
        table
    }

    /// Adds (or, by name, finds) a material; returns its id.
    pub fn add(&mut self, m: Material) -> DemResult<MaterialId> {
        m.validate()?;
        if let Some(i) = self.materials.iter().position(|x| x.name == m.name) {
            if self.materials[i] != m {
                return Err(DemError::InvalidModel(format!(
                    "two different materials are both named `{}`",
                    m.name
                )));
            }
            return Ok(i as MaterialId);
        }
        if self.materials.len() >= MaterialId::MAX as usize {
            return Err(DemError::InvalidModel("too many materials".into()));
        }
        self.materials.push(m);
        self.rebuild_pairs();
        Ok((self.materials.len() - 1) as MaterialId)
    }

    /// Replaces the properties of material `id` (keeping its name and id).
    pub fn replace(&mut self, id: MaterialId, mut m: Material) -> DemResult<()> {
        let Some(slot) = self.materials.get(id as usize) else {
            return Err(DemError::InvalidModel(format!("unknown material id {id}")));
        };
        m.name = slot.name.clone();
        m.validate()?;
        self.materials[id as usize] = m;
        self.rebuild_pairs();
        Ok(())
    }

    fn rebuild_pairs(&mut self) {
        let n = self.materials.len();
        self.pairs.clear();
        for a in 0..n {
            for b in 0..n {
                self.pairs
                    .push(PairParams::mix(&self.materials[a], &self.materials[b]));
            }
        }
    }

    /// Mixed parameters of a pair.
    #[inline(always)]
    pub fn pair(&self, a: MaterialId, b: MaterialId) -> &PairParams {
        &self.pairs[a as usize * self.materials.len() + b as usize]
    }

    /// A material by id.
    pub fn get(&self, id: MaterialId) -> &Material {
        &self.materials[id as usize]
    }

    /// Looks a material up by name.
    pub fn id_of(&self, name: &str) -> Option<MaterialId> {
        self.materials
            .iter()
            .position(|m| m.name == name)
            .map(|i| i as MaterialId)
    }

    /// Number of materials.
    pub fn len(&self) -> usize {
        self.materials.len()
    }

    /// True if there are no materials.
    pub fn is_empty(&self) -> bool {
        self.materials.is_empty()
    }

    /// All materials, in id order.
    pub fn iter(&self) -> impl Iterator<Item = &Material> {
        self.materials.iter()
    }

    /// Whether some pair has rolling resistance (else the force pass leaves it out entirely,
    /// so a world without it runs exactly the law of the paper).
    pub fn any_rolling(&self) -> bool {
        self.pairs.iter().any(|p| p.mu_r > 0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn material(name: &str, k: f64, mu: f64) -> Material {
        Material {
            name: name.into(),
            density_kg_per_m3: 2770.0,
            normal_stiffness_n_per_m: k,
            tangential_stiffness_n_per_m: 0.8 * k,
            friction_coefficient: mu,
            normal_damping_ratio: 0.7,
            tangential_damping_ratio: 0.3,
            ..Material::default()
        }
    }

    /// A table saved and loaded (as checkpoints do) has the same mixed pairs, `−1/ks`
    /// included, though that is not stored: a stored pair is still seven numbers, the layout
    /// of the checkpoints saved before it existed.
    #[test]
    fn loaded_table_mixes_its_pairs_afresh() {
        let mut table = MaterialTable::default();
        table.add(material("regolith", 1e5, 0.3)).unwrap();
        table.add(material("lander", 4e6, 0.5)).unwrap();
        let bytes = postcard::to_stdvec(&table).unwrap();
        let loaded: MaterialTable = postcard::from_bytes(&bytes).unwrap();
        for a in 0..2 {
            for b in 0..2 {
                let p = loaded.pair(a, b);
                assert_eq!(p, table.pair(a, b));
                assert_eq!(p.neg_inv_ks.to_bits(), (-1.0 / p.ks).to_bits());
            }
        }
        assert_eq!(postcard::to_stdvec(table.pair(0, 1)).unwrap().len(), 7 * 8);
    }

    /// Rolling friction survives a checkpoint's round trip, mixes as the smaller coefficient,
    /// and a configuration without it serialises as before (its hash, and its cached beds,
    /// unchanged).
    #[test]
    fn rolling_friction_is_stored_and_left_out_of_configurations_when_zero() {
        let plain = serde_json::to_value(Material::default()).unwrap();
        assert!(
            plain.get("rolling_friction_coefficient").is_none(),
            "{plain}"
        );
        let mut table = MaterialTable::default();
        let rolling = Material {
            rolling_friction_coefficient: 0.3,
            rolling_damping_ratio: 0.3,
            ..material("regolith", 1e5, 0.5)
        };
        table.add(rolling.clone()).unwrap();
        table.add(material("lander", 4e6, 0.5)).unwrap();
        assert!(table.any_rolling());
        let loaded: MaterialTable =
            postcard::from_bytes(&postcard::to_stdvec(&table).unwrap()).unwrap();
        assert_eq!(loaded.get(0), &rolling);
        let p = loaded.pair(0, 0);
        assert_eq!(p.mu_r, 0.3);
        assert_eq!(p.rolling_stiffness_coef, 2.25 * 1e5 * 0.09);
        assert_eq!(loaded.pair(0, 1).mu_r, 0.0, "the smaller coefficient");
        let json = serde_json::to_value(&rolling).unwrap();
        assert_eq!(json["rolling_friction_coefficient"], 0.3);
        let mut bad = rolling;
        bad.rolling_damping_ratio = 1.0;
        assert!(
            bad.validate()
                .unwrap_err()
                .to_string()
                .contains("rolling_damping_ratio")
        );
    }
}
