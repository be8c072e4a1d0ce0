//! The fixed time step: its stable bound and its default.
//!
//! The scheme is velocity Verlet with dashpots evaluated at the half-step velocity. For one
//! damped linear mode of natural frequency ω and damping ratio β this scheme is stable iff
//! `ω·dt ≤ 2·(sqrt(1+β²) − β)` (from the trace and determinant of its amplification matrix);
//! at β = 0.7 the bound is ω·dt ≤ 1.041, so the naive `0.8·sqrt(m/kn)` (ω·dt = 1.13 for a
//! binary collision, ω = sqrt(2·kn/m)) gains energy.
//!
//! - **Stable bound** (a user-given step above it is refused): the tightest *binary* contact
//!   mode of any free body, against a twin of itself or against a wall. Normal mode:
//!   `ω² = kn·(1/m1 + 1/m2)`, β = βn. Tangential mode, where the contact point moves by
//!   translation and rotation: `ω² = ks·(1/m1 + 1/m2 + R1²/I1 + R2²/I2)`, with effective
//!   damping `β = βs·sqrt(m_eff·(1/m1 + 1/m2 + R1²/I1 + R2²/I2))`.
//! - **Critical step** (as PFC: per body `sqrt(m / Σk)` and `sqrt(I / Σk·R²)`, here with the
//!   damping correction): a body with `Z` contacts (the design coordination number,
//!   [`DEFAULT_DESIGN_CONTACTS`]), each of stiffness `k` and normal dashpot `c = 2βn·sqrt(m·k)`,
//!   has translation `ω² = Z·k/m`, `β_eff = βn·sqrt(Z)`, and a rotation about principal axis `a`
//!   in which every neighbour turns the same way (each contact slips at twice the lever speed)
//!   `ω² = 2·Z·ks·Ra²/Ia`, `Ra` the largest distance of a sphere surface from that axis. The
//!   tangential dashpots are left out of the rotation mode: they act only while a contact
//!   sticks, their force is capped by Coulomb slip (during which they are off), so they cannot
//!   run away. Measured here (800 clumps of the four shapes, R1 0.8–1.2 mm, kn = ks, μ = 0.3,
//!   βn = 0.7, `t0 = sqrt(m_min/kn)`): with βs = 0.7 the bed settles (kinetic energy below 1e-8 of
//!   the energy released after 1 s) at every step tried up to the stable bound, 0.19·t0, where
//!   counting the tangential dashpots (β_eff ≈ 4.9) would have demanded 0.03·t0; with βs = 0
//!   the same bed settles at 0.3·t0 and blows up at 0.5·t0, although its binary bound is
//!   0.69·t0: the multi-contact estimate (0.22·t0) is the one that matters.
//! - **Default step** = [`DEFAULT_SAFETY`] × the smaller of the critical step and the stable
//!   bound.

use super::Vec3;

/// Contacts per body assumed by the critical-step estimate.
pub const DEFAULT_DESIGN_CONTACTS: f64 = 6.0;
/// Safety fraction of the critical step used by default (the paper's own 0.8).
pub const DEFAULT_SAFETY: f64 = 0.8;

/// Largest `ω·dt` at which a damped linear mode integrated by the half-step scheme is stable.
pub fn stable_omega_dt(beta: f64) -> f64 {
    2.0 * ((1.0 + beta * beta).sqrt() - beta)
}

/// Stable step of one mode.
pub fn mode_step(omega: f64, beta: f64) -> f64 {
    if omega <= 0.0 {
        f64::INFINITY
    } else {
        stable_omega_dt(beta) / omega
    }
}

/// The parts of a body that the estimate needs.
#[derive(Clone, Copy, Debug)]
pub struct BodyInertia {
    /// Mass, kg.
    pub mass_kg: f64,
    /// Principal moments, kg·m².
    pub principal_inertia: Vec3,
    /// Largest distance of a sphere surface point from each principal axis, m.
    pub axis_lever_m: Vec3,
}

/// Contact parameters the estimate needs (the stiffest and most damped the body can meet).
#[derive(Clone, Copy, Debug)]
pub struct ContactExtremes {
    /// Largest kn, N/m.
    pub kn: f64,
    /// Largest ks, N/m.
    pub ks: f64,
    /// Largest βn.
    pub beta_n: f64,
    /// Largest βs.
    pub beta_s: f64,
}

/// The result, with the mode that limits each figure.
#[derive(Clone, Debug, PartialEq)]
pub struct StepEstimate {
    /// Largest step a binary contact tolerates, s.
    pub stable_bound_s: f64,
    /// What sets the bound.
    pub bound_mode: String,
    /// Multi-contact critical step, s (may exceed the stable bound for lone contacts).
    pub critical_s: f64,
    /// What sets the critical step.
    pub critical_mode: String,
    /// Safety fraction applied.
    pub safety: f64,
    /// `safety × min(critical_s, stable_bound_s)`.
    pub default_s: f64,
}

/// Accumulates the estimate over bodies.
#[derive(Clone, Debug)]
pub struct StepEstimator {
    design_contacts: f64,
    safety: f64,
    bound: (f64, String),
    critical: (f64, String),
}

impl StepEstimator {
    /// A new estimator.
    pub fn new(design_contacts: f64, safety: f64) -> Self {
        StepEstimator {
            design_contacts,
            safety,
            bound: (f64::INFINITY, "no free body".into()),
            critical: (f64::INFINITY, "no free body".into()),
        }
    }

    fn offer(slot: &mut (f64, String), dt: f64, what: impl FnOnce() -> String) {
        if dt < slot.0 {
            *slot = (dt, what());
        }
    }

    /// Adds one free body with the extremes of the contacts it can have.
    pub fn add_body(&mut self, label: &str, b: &BodyInertia, c: &ContactExtremes) {
        let m = b.mass_kg;
        let z = self.design_contacts;
        // Rotational inverse mass of the tangential mode: the largest R²/I over axes.
        let rot_inv = (0..3)
            .map(|a| b.axis_lever_m[a].powi(2) / b.principal_inertia[a])
            .fold(0.0, f64::max);
        // Binary modes: against a twin (m_eff = m/2) and against a wall (m_eff = m).
        for (partner, inv_partner, rot_partner) in [("twin", 1.0 / m, rot_inv), ("wall", 0.0, 0.0)]
        {
            let inv_n = 1.0 / m + inv_partner;
            let m_eff = 1.0 / inv_n;
            Self::offer(
                &mut self.bound,
                mode_step((c.kn * inv_n).sqrt(), c.beta_n),
                || format!("normal contact of {label} with a {partner}"),
            );
            let inv_t = inv_n + rot_inv + rot_partner;
            let beta_t = c.beta_s * (m_eff * inv_t).sqrt();
            Self::offer(
                &mut self.bound,
                mode_step((c.ks * inv_t).sqrt(), beta_t),
                || format!("tangential contact of {label} with a {partner}"),
            );
        }
        let k = c.kn.max(c.ks);
        let beta = c.beta_n.max(c.beta_s);
        Self::offer(
            &mut self.critical,
            mode_step((z * k / m).sqrt(), beta * z.sqrt()),
            || format!("translation of {label} with {z} contacts"),
        );
        for a in 0..3 {
            let lever2 = b.axis_lever_m[a].powi(2);
            let inertia = b.principal_inertia[a];
            let omega = (2.0 * z * c.ks * lever2 / inertia).sqrt();
            Self::offer(&mut self.critical, mode_step(omega, 0.0), || {
                format!("rotation of {label} about principal axis {a} with {z} contacts")
            });
        }
    }

    /// The estimate.
    pub fn finish(self) -> StepEstimate {
        StepEstimate {
            stable_bound_s: self.bound.0,
            bound_mode: self.bound.1,
            critical_s: self.critical.0,
            critical_mode: self.critical.1,
            safety: self.safety,
            default_s: self.safety * self.critical.0.min(self.bound.0),
        }
    }
}
