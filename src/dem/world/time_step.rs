//! The step bound of a world's model and the choice of its step: the world's side of
//! [`crate::dem::timestep`], which holds the estimate's rules.

use super::World;
use crate::dem::timestep::*;
use crate::dem::{DemError, DemResult, MaterialId, Motion};

/// The step bound of a world's model and the choice of its step.
impl World {
    /// The stable bound, critical step and default step for the current model.
    pub fn estimate_time_step(&self) -> StepEstimate {
        let nm = self.materials.len();
        // Materials that grains and walls present can meet.
        let mut present = vec![false; nm];
        for &m in &self.spheres.material {
            present[m as usize] = true;
        }
        for w in &self.walls {
            present[w.material as usize] = true;
        }
        // The most mobile make of each material among free bodies, and whether a wall or a
        // body of prescribed motion (immovable for a contact) carries it.
        let mut inv_mass = vec![0.0f64; nm];
        let mut rot_inv = vec![0.0f64; nm];
        let mut fixed = vec![false; nm];
        for w in &self.walls {
            fixed[w.material as usize] = true;
        }
        for b in 0..self.bodies.len() {
            let bd = &self.bodies;
            let body_rot_inv = (0..3)
                .map(|a| bd.axis_lever[b][a].powi(2) / bd.inertia[b][a])
                .fold(0.0, f64::max);
            for s in bd.spheres(b) {
                let m = self.spheres.material[s] as usize;
                if bd.motion[b] == Motion::Free {
                    inv_mass[m] = inv_mass[m].max(bd.inv_mass[b]);
                    rot_inv[m] = rot_inv[m].max(body_rot_inv);
                } else {
                    fixed[m] = true;
                }
            }
        }
        let partners_of = |a: usize| -> Vec<Partner> {
            let mut out = Vec::new();
            for c in (0..nm).filter(|&c| present[c]) {
                let p = self.materials.pair(a as MaterialId, c as MaterialId);
                let mut kinds = Vec::new();
                if inv_mass[c] > 0.0 {
                    kinds.push((
                        format!("a free body of material {c}"),
                        inv_mass[c],
                        rot_inv[c],
                    ));
                }
                if fixed[c] {
                    kinds.push((format!("a fixed body or wall of material {c}"), 0.0, 0.0));
                }
                for (label, im, ri) in kinds {
                    out.push(Partner {
                        label,
                        kn: p.kn,
                        ks: p.ks,
                        beta_n: p.beta_n,
                        beta_s: p.beta_s,
                        inv_mass: im,
                        rot_inv: ri,
                        rolling_stiffness_coef: p.rolling_stiffness_coef,
                        rolling_dashpot_coef: p.rolling_dashpot_coef,
                    });
                }
            }
            out
        };
        let partners: Vec<Vec<Partner>> = (0..nm).map(partners_of).collect();
        let mut est = StepEstimator::new(self.params.design_contacts, self.params.safety);
        // Bodies of identical make give identical estimates: evaluate each make once.
        let mut seen: Vec<(u64, u64, MaterialId)> = Vec::new();
        let mut mine: Vec<Partner> = Vec::new();
        for b in 0..self.bodies.len() {
            if self.bodies.motion[b] != Motion::Free {
                continue;
            }
            let first_mat = self.spheres.material[self.bodies.sphere_start[b] as usize];
            let make = (
                self.bodies.mass[b].to_bits(),
                self.bodies.inertia[b].x.to_bits() ^ self.bodies.axis_lever[b].x.to_bits(),
                first_mat,
            );
            if seen.contains(&make) {
                continue;
            }
            if seen.len() < 64 {
                seen.push(make);
            }
            // The partners of all of the body's materials.
            mine.clear();
            let mut mats: Vec<MaterialId> = self
                .bodies
                .spheres(b)
                .map(|s| self.spheres.material[s])
                .collect();
            mats.sort_unstable();
            mats.dedup();
            for m in mats {
                mine.extend(partners[m as usize].iter().cloned());
            }
            let inertia = BodyInertia {
                mass_kg: self.bodies.mass[b],
                principal_inertia: self.bodies.inertia[b],
                axis_lever_m: self.bodies.axis_lever[b],
            };
            est.add_body(&format!("body {}", self.bodies.id[b].0), &inertia, &mine);
        }
        let mut est = est.finish();
        self.add_bond_modes(&mut est);
        est
    }

    /// Tightens the step estimate by the bonds. A bond's normal spring moves the two bond
    /// points along the line of centres: inverse mass `g = 1/ma + 1/mb`; its shear spring
    /// moves them apart sideways by translation *and* rotation of both spheres (the bond
    /// point sits at the radius r): `g = 1/ma + r_a²/Ia + 1/mb + r_b²/Ib`, 3.5 times the
    /// normal mode's for equal spheres. Each mode has `ω² = k·g` and a damping rate `c·g`;
    /// the dashpot `c = 2β·sqrt(m_eff·k)` is set with the translational `m_eff`, so a shear
    /// mode is damped at `β·sqrt(3.5)` (1.3 at β 0.7): over-damped, and the half-step
    /// scheme's limit for it is then set by the dashpot, `dt < 2/(c·g)` in the limit.
    /// The step of one mode is `stable_omega_dt(β_mode)/ω` with `β_mode = c·g/(2ω)`.
    /// Per bond, the smaller of its two modes' steps bounds a user's step. In a network the
    /// modes add: the default step takes, for each body, the sums over its bonds of `ω²` and
    /// of the damping rate (a row-sum bound of the network, tight both for one bond and for
    /// a sheet whose neighbours move in opposition), and adds the worst body's `ω²`-equivalent
    /// to the contact mode's.
    fn add_bond_modes(&self, est: &mut StepEstimate) {
        if self.bonds.is_empty() {
            return;
        }
        let (bd, sp) = (&self.bodies, &self.spheres);
        // A bonded body's inverse mass and its rotational mobility at the bond point r²/I
        // (bonds join one-sphere bodies: r is that sphere's radius); zero if it is not free.
        let mobility = |b: usize| -> (f64, f64) {
            if bd.motion[b] != Motion::Free {
                return (0.0, 0.0);
            }
            let r = sp.kin[bd.sphere_start[b] as usize].radius;
            (bd.inv_mass[b], r * r * bd.inv_inertia[b].max())
        };
        // Stable step of a mode of squared frequency `omega2` and damping rate `rate` (2βω).
        let step_of = |omega2: f64, rate: f64| -> f64 {
            if omega2 <= 0.0 {
                return f64::INFINITY;
            }
            let omega = omega2.sqrt();
            mode_step(omega, 0.5 * rate / omega)
        };
        // Per body: sums of its bonds' ω² and damping rates.
        let mut body_modes = vec![(0.0f64, 0.0f64); bd.len()];
        let mut worst_bound = (f64::INFINITY, 0usize);
        for k in 0..self.bonds.len() {
            let (ia, ib) = (self.index(self.bonds.a[k]), self.index(self.bonds.b[k]));
            let p = &self.bonds.params[k];
            let ((ma, ra), (mb, rb)) = (mobility(ia), mobility(ib));
            let m_eff = if ma + mb > 0.0 { 1.0 / (ma + mb) } else { 0.0 };
            let mode = |stiffness: f64, g: f64| (stiffness * g, p.dashpot(m_eff, stiffness) * g);
            let normal = mode(p.normal_stiffness_n_per_m, ma + mb);
            let shear = mode(p.shear_stiffness_n_per_m, ma + ra + mb + rb);
            let step = step_of(normal.0, normal.1).min(step_of(shear.0, shear.1));
            if step < worst_bound.0 {
                worst_bound = (step, k);
            }
            let (omega2, rate) = (normal.0.max(shear.0), normal.1.max(shear.1));
            for b in [ia, ib] {
                body_modes[b].0 += omega2;
                body_modes[b].1 += rate;
            }
        }
        if worst_bound.0 < est.stable_bound_s {
            est.stable_bound_s = worst_bound.0;
            est.bound_mode = format!("bond {}", worst_bound.1);
        }
        let bond_step = body_modes
            .iter()
            .map(|&(omega2, rate)| step_of(omega2, rate))
            .fold(f64::INFINITY, f64::min);
        if bond_step.is_finite() {
            est.critical_s = 1.0 / (est.critical_s.powi(-2) + bond_step.powi(-2)).sqrt();
        }
        est.default_s = est.safety * est.critical_s.min(est.stable_bound_s);
    }

    /// Sets the step from the estimate of the current model: the default for
    /// [`TimeStep::Auto`], the given one for [`TimeStep::Fixed`], refused if above the stable
    /// bound.
    pub(in crate::dem) fn choose_time_step(&mut self) -> DemResult<()> {
        let est = self.estimate_time_step();
        self.dt_s = match self.params.time_step {
            TimeStep::Auto => est.default_s,
            TimeStep::Fixed(dt) => {
                if dt > est.stable_bound_s {
                    return Err(DemError::TimeStepTooLarge {
                        dt_s: dt,
                        bound_s: est.stable_bound_s,
                        default_s: est.default_s,
                        limiting: est.bound_mode.clone(),
                    });
                }
                dt
            }
        };
        if !self.dt_s.is_finite() {
            // No free body: any step is stable; pick the default of a world with nothing moving.
            self.dt_s = match self.params.time_step {
                TimeStep::Fixed(dt) => dt,
                TimeStep::Auto => 1e-5,
            };
        }
        self.estimate = Some(est);
        Ok(())
    }
}
