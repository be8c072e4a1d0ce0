//! Bonds: elastic links between two one-sphere bodies that carry tension as well as
//! compression (the flexible membrane of a triaxial test is a sheet of bonded spheres).
//!
//! The law is a linear parallel bond without a moment: at the point `ra` from body a's centre
//! along the line of centres `n`,
//! - normal: `Fn = kn·(L − L0) + cn·vn`, tension positive (pulls the two together), `L0` the
//!   distance when the bond was made, `vn` the rate of separation;
//! - shear: `Ft = ks·ξ + cs·vt`, `ξ` the accumulated tangential displacement of b's bond point
//!   relative to a's (kept in the current tangent plane, as a contact's history), `vt` its rate;
//! - dashpots `c = 2β·sqrt(m_eff·k)`, `m_eff = ma·mb/(ma + mb)`.
//!
//! The bond never breaks. Bonds are evaluated one after another in the order they were made,
//! so the forces do not depend on the thread count.

use serde::{Deserialize, Serialize};

use super::Vec3;
use super::body::{BodyId, SphereKin};
use super::error::{DemError, DemResult, require_finite};

/// Stiffness and damping of a bond.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct BondParams {
    /// Normal stiffness kn, N/m.
    pub normal_stiffness_n_per_m: f64,
    /// Shear stiffness ks, N/m.
    pub shear_stiffness_n_per_m: f64,
    /// Critical damping ratio of both dashpots, in [0, 1).
    pub damping_ratio: f64,
}

impl BondParams {
    /// Dashpot coefficient of the spring of `stiffness` between bodies of effective mass
    /// `m_eff`, N·s/m: `c = 2β·sqrt(m_eff·k)` (the law and the step estimate use this one).
    pub fn dashpot(&self, m_eff_kg: f64, stiffness: f64) -> f64 {
        2.0 * self.damping_ratio * (m_eff_kg * stiffness).sqrt()
    }

    /// Checks every field; `what` names the bond in the error.
    pub fn validate(&self, what: &str) -> DemResult<()> {
        for (name, v) in [
            ("normal_stiffness_n_per_m", self.normal_stiffness_n_per_m),
            ("shear_stiffness_n_per_m", self.shear_stiffness_n_per_m),
        ] {
            require_finite(format!("{what}.{name}"), v)?;
            if v <= 0.0 {
                return Err(DemError::InvalidParameter {
                    name: format!("{what}.{name}"),
                    value: v,
                    requirement: "must be > 0".into(),
                });
            }
        }
        let b = self.damping_ratio;
        if !(b.is_finite() && (0.0..1.0).contains(&b)) {
            return Err(DemError::InvalidParameter {
                name: format!("{what}.damping_ratio"),
                value: b,
                requirement: "must lie in [0, 1)".into(),
            });
        }
        Ok(())
    }
}

/// All bonds of a world, as parallel arrays.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Bonds {
    /// First body.
    pub a: Vec<BodyId>,
    /// Second body.
    pub b: Vec<BodyId>,
    /// Rest length L0, m.
    pub rest_length_m: Vec<f64>,
    /// Parameters.
    pub params: Vec<BondParams>,
    /// Accumulated tangential displacement ξ of b relative to a, m.
    pub shear_m: Vec<Vec3>,
}

impl Bonds {
    /// Number of bonds.
    pub fn len(&self) -> usize {
        self.a.len()
    }

    /// True if there are none.
    pub fn is_empty(&self) -> bool {
        self.a.is_empty()
    }

    pub(crate) fn push(&mut self, a: BodyId, b: BodyId, rest_length_m: f64, p: BondParams) {
        self.a.push(a);
        self.b.push(b);
        self.rest_length_m.push(rest_length_m);
        self.params.push(p);
        self.shear_m.push(Vec3::zeros());
    }
}

/// Adds every bond's force and torque into the per-body sums (`force`, `torque`, indexed by
/// body index, zeroed here). `sphere_of(id)` gives a bonded body's index and its sphere's
/// kinematics. `dt_s` advances the shear displacement (0 for a set-up pass).
pub(crate) fn bond_pass(
    bonds: &mut Bonds,
    sphere_of: impl Fn(BodyId) -> (usize, SphereKin),
    dt_s: f64,
    force: &mut [Vec3],
    torque: &mut [Vec3],
) {
    force.iter_mut().for_each(|f| *f = Vec3::zeros());
    torque.iter_mut().for_each(|t| *t = Vec3::zeros());
    for k in 0..bonds.len() {
        let (ia, a) = sphere_of(bonds.a[k]);
        let (ib, b) = sphere_of(bonds.b[k]);
        let p = &bonds.params[k];
        let d = b.pos - a.pos;
        let len = d.norm();
        if len <= 0.0 {
            continue;
        }
        let n = d / len;
        let inv = a.inv_mass + b.inv_mass;
        let m_eff = if inv > 0.0 { 1.0 / inv } else { 0.0 };
        // Velocity of b's bond point relative to a's.
        let v_rel =
            (b.vel + b.omega.cross(&(-b.radius * n))) - (a.vel + a.omega.cross(&(a.radius * n)));
        let vn = v_rel.dot(&n);
        let vt = v_rel - n * vn;
        // Keep ξ in the current tangent plane, its length unchanged.
        let xi = &mut bonds.shear_m[k];
        let along = xi.dot(&n);
        if along != 0.0 {
            let before = xi.norm();
            *xi -= n * along;
            let after = xi.norm();
            if after > 0.0 {
                *xi *= before / after;
            }
        }
        *xi += vt * dt_s;
        let cn = p.dashpot(m_eff, p.normal_stiffness_n_per_m);
        let cs = p.dashpot(m_eff, p.shear_stiffness_n_per_m);
        let f_normal = n * (p.normal_stiffness_n_per_m * (len - bonds.rest_length_m[k]) + cn * vn);
        let f_shear = *xi * p.shear_stiffness_n_per_m + vt * cs;
        // Force on a; b takes the opposite.
        let f = f_normal + f_shear;
        force[ia] += f;
        force[ib] -= f;
        torque[ia] += (n * a.radius).cross(&f_shear);
        torque[ib] += (n * b.radius).cross(&f_shear);
    }
}
