//! Re-ordering the bodies (and their spheres) along a Morton curve of their positions, so that
//! neighbours sit close in memory and most contact partners share their owner's force block.

use super::World;
use crate::dem::Vec3;
use crate::dem::body::{Bodies, Spheres};
use crate::dem::neighbor::LevelSet;

impl World {
    /// Re-orders bodies (and their spheres) along a Morton curve of their positions so that
    /// neighbours sit close in memory. Body ids, contact history and forces are kept.
    pub fn sort_bodies_spatially(&mut self) {
        let nb = self.bodies.len();
        if nb < 2 {
            return;
        }
        let (pairs, walls) = self.lists.export_history();
        let cell = 2.0
            * self
                .spheres
                .kin
                .iter()
                .map(|k| k.radius)
                .fold(f64::INFINITY, f64::min);
        let lo = self
            .bodies
            .com
            .iter()
            .fold(Vec3::repeat(f64::INFINITY), |a, x| a.inf(x));
        let morton = |x: &Vec3| -> u64 {
            let spread = |v: u64| {
                let mut v = v & 0x1F_FFFF;
                v = (v | (v << 32)) & 0x1F_0000_0000_FFFF;
                v = (v | (v << 16)) & 0x1F_0000_FF00_00FF;
                v = (v | (v << 8)) & 0x100F_00F0_0F00_F00F;
                v = (v | (v << 4)) & 0x10C3_0C30_C30C_30C3;
                v = (v | (v << 2)) & 0x1249_2492_4924_9249;
                v
            };
            let c = |a: f64| (a / cell).clamp(0.0, 2_097_151.0) as u64;
            let d = x - lo;
            spread(c(d.x)) | (spread(c(d.y)) << 1) | (spread(c(d.z)) << 2)
        };
        let mut order: Vec<usize> = (0..nb).collect();
        order.sort_by_key(|&b| (morton(&self.bodies.com[b]), b));
        let old = std::mem::take(&mut self.bodies);
        let old_sp = std::mem::take(&mut self.spheres);
        let mut sphere_map = vec![0u32; old_sp.len()];
        let old_bond = (
            std::mem::take(&mut self.bond_force),
            std::mem::take(&mut self.bond_torque),
        );
        let mut bd = Bodies::default();
        let mut sp = Spheres::default();
        bd.sphere_start.push(0);
        for (new_b, &b) in order.iter().enumerate() {
            bd.com.push(old.com[b]);
            bd.vel.push(old.vel[b]);
            bd.ang_mom.push(old.ang_mom[b]);
            bd.omega.push(old.omega[b]);
            bd.orient.push(old.orient[b]);
            bd.mass.push(old.mass[b]);
            bd.inv_mass.push(old.inv_mass[b]);
            bd.inertia.push(old.inertia[b]);
            bd.inv_inertia.push(old.inv_inertia[b]);
            bd.force.push(old.force[b]);
            bd.torque.push(old.torque[b]);
            bd.applied_force.push(old.applied_force[b]);
            bd.single.push(old.single[b]);
            bd.motion.push(old.motion[b]);
            bd.bounding_radius.push(old.bounding_radius[b]);
            bd.axis_lever.push(old.axis_lever[b]);
            bd.id.push(old.id[b]);
            bd.asleep.push(old.asleep[b]);
            bd.rest_s.push(old.rest_s[b]);
            self.index_of[old.id[b].0 as usize] = new_b as u32;
            if let (Some(f), Some(t)) = (old_bond.0.get(b), old_bond.1.get(b)) {
                self.bond_force.push(*f);
                self.bond_torque.push(*t);
            }
            for s in old.spheres(b) {
                sphere_map[s] = sp.len() as u32;
                sp.kin.push(old_sp.kin[s]);
                sp.body.push(new_b as u32);
                sp.offset.push(old_sp.offset[s]);
                sp.material.push(old_sp.material[s]);
                sp.collision_group.push(old_sp.collision_group[s]);
            }
            bd.sphere_start.push(sp.len() as u32);
        }
        self.bodies = bd;
        self.spheres = sp;
        let pairs: Vec<_> = pairs
            .iter()
            .map(|&(a, b, xi, r)| (sphere_map[a as usize], sphere_map[b as usize], xi, r))
            .collect();
        let walls: Vec<_> = walls
            .iter()
            .map(|&(s, w, xi, r)| (sphere_map[s as usize], w, xi, r))
            .collect();
        self.levels = LevelSet::new(&self.spheres.kin);
        self.lists
            .install_history(self.spheres.len(), &self.levels, &pairs, &walls);
        self.needs_rebuild = true;
        self.pos_at_build.clear();
        self.sums.set_blocks(&self.bodies.sphere_start);
    }
}
