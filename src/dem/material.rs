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
        for (f, b) in [
            ("normal_damping_ratio", self.normal_damping_ratio),
            ("tangential_damping_ratio", self.tangential_damping_ratio),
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
        PairParams {
            kn,
            ks,
            mu: a.friction_coefficient.min(b.friction_coefficient),
            beta_n,
            beta_s,
            normal_dashpot_coef: 2.0 * beta_n * kn.sqrt(),
            tangential_dashpot_coef: 2.0 * beta_s * ks.sqrt(),
            neg_inv_ks: -1.0 / ks,
        }
    }
}

/// Identifies a material inside a [`MaterialTable`].
pub type MaterialId = u16;

/// All materials of a world with the mixed parameters of every pair, looked up in O(1).
/// The pairs are derived from the materials: a loaded table mixes them afresh.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(from = "StoredMaterialTable")]
pub struct MaterialTable {
    materials: Vec<Material>,
    pairs: Vec<PairParams>,
}

/// A [`MaterialTable`] as it is stored (checkpoints keep the pairs' layout of earlier
/// versions); only its materials are read back.
#[derive(Deserialize)]
struct StoredMaterialTable {
    materials: Vec<Material>,
    #[allow(dead_code)]
    pairs: Vec<PairParams>,
}

impl From<StoredMaterialTable> for MaterialTable {
    fn from(stored: StoredMaterialTable) -> Self {
        let mut table = MaterialTable {
            materials: stored.materials,
            pairs: Vec::new(),
        };
        table.rebuild_pairs();
        table
    }
}

impl MaterialTable {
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
}
