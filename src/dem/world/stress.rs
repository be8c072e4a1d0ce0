//! The contact stress moment of each body: `Σ_c (x_c − X)⊗f_c` over the contacts c that act
//! on it (spheres and walls; bonds are not contacts), the first moment of its contact forces
//! about its centre of mass X. Summed over the bodies of a region and divided by its volume it
//! is the region's average (Love–Weber) stress, `σ̄ = (1/V)·Σ_b Σ_c (x_c − X_b)⊗f_c` for a
//! quasi-static assembly (Christoffersen, Mehrabadi & Nemat-Nasser 1981): the stress measured
//! inside a specimen, independent of its boundary's readings.

use nalgebra::Matrix3;

use super::World;
use crate::dem::forces::pair_force_now;
use crate::dem::{BodyId, Vec3};

impl World {
    /// Each body's contact stress moment now, N·m, indexed by [`BodyId`]: the forces are the
    /// law's at the current state with the stored histories (not advanced), as the next
    /// force pass would begin with; wall contacts take their force of the last pass.
    pub fn contact_stress_moments(&self) -> Vec<Matrix3<f64>> {
        let mut by_index = vec![Matrix3::zeros(); self.bodies.len()];
        let kin = &self.spheres.kin;
        let body = &self.spheres.body;
        let centre = |i: usize| self.bodies.com[body[i] as usize];
        let l = &self.lists;
        for i in 0..l.start.len().saturating_sub(1) {
            for k in l.start[i] as usize..l.start[i + 1] as usize {
                let j = l.pairs.partner[k] as usize;
                let p = self
                    .materials
                    .pair(self.spheres.material[i], self.spheres.material[j]);
                let Some((f, arm)) = pair_force_now(
                    &kin[i],
                    &kin[j],
                    l.pairs.xi[k],
                    p,
                    self.params.normal_dashpot,
                ) else {
                    continue;
                };
                let x_c = kin[i].pos + arm;
                by_index[body[i] as usize] += (x_c - centre(i)) * f.transpose();
                by_index[body[j] as usize] -= (x_c - centre(j)) * f.transpose();
            }
        }
        for slot in &l.wall_slots {
            if slot.force == Vec3::zeros() {
                continue;
            }
            let i = slot.sphere as usize;
            let (d, n) = self.walls[slot.wall as usize].distance(&kin[i].pos);
            let overlap = kin[i].radius - d;
            let x_c = kin[i].pos - n * (kin[i].radius - 0.5 * overlap);
            by_index[body[i] as usize] += (x_c - centre(i)) * slot.force.transpose();
        }
        (0..self.index_of.len())
            .map(|id| by_index[self.index(BodyId(id as u32))])
            .collect()
    }
}
