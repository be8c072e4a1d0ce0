//! The fixed time step: its stable bound and its default.
//!
//! The scheme is velocity Verlet with dashpots evaluated at the half-step velocity. For one
//! damped linear mode of natural frequency ω and damping ratio β this scheme is stable iff
//! `ω·dt ≤ 2·(sqrt(1+β²) − β)` (from the trace and determinant of its amplification matrix);
//! at β = 0.7 the bound is ω·dt ≤ 1.041, so the naive `0.8·sqrt(m/kn)` (ω·dt = 1.13 for a
//! binary collision, ω = sqrt(2·kn/m)) gains energy.
//!
//! - **Stable bound** (a user-given step above it is refused): the tightest *binary* contact
//!   mode of any free body, against each kind of partner it can meet (the lightest, most
//!   easily turned body of each material, or a wall) with that pair's parameters. Normal mode:
//!   `ω² = kn·(1/m1 + 1/m2)`, β = βn. Tangential mode, where the contact point moves by
//!   translation and rotation: `ω² = ks·(1/m1 + 1/m2 + R1²/I1 + R2²/I2)`, with effective
//!   damping `β = βs·sqrt(m_eff·(1/m1 + 1/m2 + R1²/I1 + R2²/I2))`.
//! - **Critical step** (as PFC: per body `sqrt(m / Σk)` and `sqrt(I / Σk·R²)`, here with the
//!   damping correction): a body with `Z` contacts (the design coordination number,
//!   [`DEFAULT_DESIGN_CONTACTS`]), `Z − 1` at the softest partner's stiffness and one at the
//!   stiffest (`Σk`), each with normal dashpot `c = 2βn·sqrt(m·k)`, has translation
//!   `ω² = Σk/m`, `β_eff = βn·sqrt(Z)`, and a rotation about principal axis `a` in which every
//!   neighbour turns the same way (each contact slips at twice the lever speed)
//!   `ω² = 2·Σks·Ra²/Ia`, `Ra` the largest distance of a sphere surface from that axis. The
//!   tangential dashpots are left out of the rotation mode: they act only while a contact
//!   sticks, their force is capped by Coulomb slip (during which they are off), so they cannot
//!   run away. In a bed it is the multi-contact estimate, not the binary bound, that keeps a
//!   step stable.
//! - **Default step** = [`DEFAULT_SAFETY`] × the smaller of the critical step and the stable
//!   bound.
//!
//! Bonds add their own modes ([`World::estimate_time_step`](crate::dem::World::estimate_time_step) takes them into account). Here
//! too are the estimate of a world's model and the choice of its step ([`TimeStep`]).

use serde::{Deserialize, Serialize};

use super::Vec3;

/// Contacts per body assumed by the critical-step estimate.
pub const DEFAULT_DESIGN_CONTACTS: f64 = 6.0;
/// Safety fraction of the critical step used by default (the paper's own 0.8).
pub const DEFAULT_SAFETY: f64 = 0.8;

/// How the time step is chosen.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TimeStep {
    /// The default step: the safety fraction × the smaller of the critical step and the
    /// stable bound (see the module docs).
    #[default]
    Auto,
    /// A fixed step in seconds; refused if above the stable bound.
    Fixed(f64),
}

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

/// One kind of partner a body can touch: the mixed contact parameters of the pair and the
/// partner's most mobile make (its lightest mass and largest rotational lever; zero inverse
/// mass for walls and bodies of prescribed motion).
#[derive(Clone, Debug)]
pub struct Partner {
    /// What the partner is (for the report).
    pub label: String,
    /// kn of the pair, N/m.
    pub kn: f64,
    /// ks of the pair, N/m.
    pub ks: f64,
    /// βn of the pair.
    pub beta_n: f64,
    /// βs of the pair.
    pub beta_s: f64,
    /// Largest inverse mass of a partner of this kind, 1/kg.
    pub inv_mass: f64,
    /// Largest `R²/I` of a partner of this kind, 1/kg.
    pub rot_inv: f64,
    /// The pair's rolling stiffness over R*², `2.25·kn·μr²` (0: no rolling resistance), N/m.
    pub rolling_stiffness_coef: f64,
    /// Its dashpot over `R*²·sqrt(m_eff)`, `2βr·sqrt(coef)`.
    pub rolling_dashpot_coef: f64,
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

    /// Adds one free body with the partners it can touch.
    ///
    /// Binary modes are taken against each partner kind with its own pair stiffness and
    /// mass. The multi-contact mode counts `Z − 1` contacts at the softest partner's stiffness
    /// and one at the stiffest: a grain of a bed meets mostly its like, and a stiff lander or
    /// wall from one side (taking all `Z` at the stiffest pair, as a bed grain beside a stiff
    /// lander would otherwise be rated, shortens the step by `sqrt(k_stiff / k_like)` for
    /// contacts it does not have; the safety fraction covers a grain wedged against two).
    pub fn add_body(&mut self, label: &str, b: &BodyInertia, partners: &[Partner]) {
        if partners.is_empty() {
            return;
        }
        let m = b.mass_kg;
        let z = self.design_contacts;
        // Rotational inverse mass of the tangential mode: the largest R²/I over axes.
        let rot_inv = (0..3)
            .map(|a| b.axis_lever_m[a].powi(2) / b.principal_inertia[a])
            .fold(0.0, f64::max);
        for p in partners {
            let inv_n = 1.0 / m + p.inv_mass;
            let m_eff = 1.0 / inv_n;
            Self::offer(
                &mut self.bound,
                mode_step((p.kn * inv_n).sqrt(), p.beta_n),
                || format!("normal contact of {label} with {}", p.label),
            );
            let inv_t = inv_n + rot_inv + p.rot_inv;
            let beta_t = p.beta_s * (m_eff * inv_t).sqrt();
            Self::offer(
                &mut self.bound,
                mode_step((p.ks * inv_t).sqrt(), beta_t),
                || format!("tangential contact of {label} with {}", p.label),
            );
            if p.rolling_stiffness_coef > 0.0 {
                // The rolling spring kr = coef·R*² turns both bodies against each other:
                // ω² = kr·(1/Ia + 1/Ib) ≤ coef·(R²/Ia + R²/Ib), R* being at most either
                // sphere's radius and each lever at least it. Its dashpot
                // cr = 2βr·sqrt(kr·m_eff·R*²) gives the ratio βr·sqrt(m_eff·(R²/Ia + R²/Ib)).
                let inv_r = rot_inv + p.rot_inv;
                let beta_r = 0.5 * p.rolling_dashpot_coef / p.rolling_stiffness_coef.sqrt()
                    * (m_eff * inv_r).sqrt();
                Self::offer(
                    &mut self.bound,
                    mode_step((p.rolling_stiffness_coef * inv_r).sqrt(), beta_r),
                    || format!("rolling resistance of {label} with {}", p.label),
                );
            }
        }
        let stiffest = |k: fn(&Partner) -> f64| partners.iter().map(k).fold(0.0, f64::max);
        let softest = |k: fn(&Partner) -> f64| partners.iter().map(k).fold(f64::INFINITY, f64::min);
        let contacts =
            |k: fn(&Partner) -> f64| (z - 1.0).max(0.0) * softest(k) + z.min(1.0) * stiffest(k);
        let sum_kn = contacts(|p| p.kn);
        let sum_ks = contacts(|p| p.ks);
        let sum_kr = contacts(|p| p.rolling_stiffness_coef);
        let beta = stiffest(|p| p.beta_n).max(stiffest(|p| p.beta_s));
        Self::offer(
            &mut self.critical,
            mode_step((sum_kn.max(sum_ks) / m).sqrt(), beta * z.sqrt()),
            || format!("translation of {label} with {z} contacts"),
        );
        for a in 0..3 {
            let lever2 = b.axis_lever_m[a].powi(2);
            let inertia = b.principal_inertia[a];
            let omega = ((2.0 * sum_ks + sum_kr) * lever2 / inertia).sqrt();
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

#[cfg(test)]
mod tests {
    use super::*;

    fn partner(label: &str, k: f64, inv_mass: f64) -> Partner {
        Partner {
            label: label.into(),
            kn: k,
            ks: k,
            beta_n: 0.7,
            beta_s: 0.0,
            inv_mass,
            rot_inv: 0.0,
            rolling_stiffness_coef: 0.0,
            rolling_dashpot_coef: 0.0,
        }
    }

    /// A sphere of 1 g (I = 0.4·m·R², so R²/I = 2.5/m) meeting its like at 1e5 N/m and a stiff,
    /// immovable lander at 1.8e5 N/m: the binary bound is the tighter of the two pair modes
    /// (like: ω² = k·2/m; lander: ω² = K/m; tangential modes add R²/I), and the multi-contact
    /// step counts five like contacts and one lander contact.
    #[test]
    fn binary_modes_use_each_pair_and_the_critical_step_one_stiff_contact() {
        let (m, k, kl) = (1e-3, 1e5, 1.8e5);
        let r = 1e-3;
        let body = BodyInertia {
            mass_kg: m,
            principal_inertia: Vec3::repeat(0.4 * m * r * r),
            axis_lever_m: Vec3::repeat(r),
        };
        let mut est = StepEstimator::new(6.0, 0.8);
        est.add_body(
            "grain",
            &body,
            &[partner("like", k, 1.0 / m), partner("lander", kl, 0.0)],
        );
        let e = est.finish();
        let rot = 2.5 / m;
        let like_t = mode_step((k * (2.0 / m + 2.0 * rot)).sqrt(), 0.0);
        let lander_t = mode_step((kl * (1.0 / m + rot)).sqrt(), 0.0);
        let like_n = mode_step((k * 2.0 / m).sqrt(), 0.7);
        let lander_n = mode_step((kl / m).sqrt(), 0.7);
        let bound = like_t.min(lander_t).min(like_n).min(lander_n);
        assert!((e.stable_bound_s - bound).abs() < 1e-15, "{e:?}");
        let sum_k = 5.0 * k + kl;
        let translation = mode_step((sum_k / m).sqrt(), 0.7 * 6f64.sqrt());
        let rotation = mode_step((2.0 * sum_k * r * r / (0.4 * m * r * r)).sqrt(), 0.0);
        assert!(
            (e.critical_s - translation.min(rotation)).abs() < 1e-15,
            "{e:?}"
        );
        assert!((e.default_s - 0.8 * e.critical_s.min(e.stable_bound_s)).abs() < 1e-18);
        // All six contacts at the lander's stiffness would have given a shorter step.
        let all_stiff = mode_step((6.0 * kl / m).sqrt(), 0.7 * 6f64.sqrt());
        assert!(translation > all_stiff * 1.1);
    }

    /// With rolling resistance of μr = 1.5 (coef = 2.25·k·μr² ≈ 5.1·k), the rolling spring
    /// turning two like spheres against each other (ω² = coef·2·R²/I) is the fastest binary
    /// mode and bounds the step; the multi-contact rotation counts it beside the tangential
    /// springs; with μr = 0 nothing changes.
    #[test]
    fn the_rolling_spring_bounds_the_step_when_it_is_the_stiffest_mode() {
        let (m, k, r) = (1e-3, 1e5, 1e-3);
        let body = BodyInertia {
            mass_kg: m,
            principal_inertia: Vec3::repeat(0.4 * m * r * r),
            axis_lever_m: Vec3::repeat(r),
        };
        let estimate = |mu_r: f64| {
            let mut p = partner("like", k, 1.0 / m);
            p.rot_inv = 2.5 / m;
            p.rolling_stiffness_coef = 2.25 * k * mu_r * mu_r;
            let mut est = StepEstimator::new(6.0, 0.8);
            est.add_body("grain", &body, &[p]);
            est.finish()
        };
        let rot = 2.5 / m;
        let coef = 2.25 * k * 1.5 * 1.5;
        let e = estimate(1.5);
        let rolling = mode_step((coef * 2.0 * rot).sqrt(), 0.0);
        assert!((e.stable_bound_s - rolling).abs() < 1e-15, "{e:?}");
        assert!(e.bound_mode.starts_with("rolling resistance"), "{e:?}");
        let rotation = mode_step(((2.0 * 6.0 * k + 6.0 * coef) * rot).sqrt(), 0.0);
        assert!((e.critical_s - rotation).abs() < 1e-15, "{e:?}");
        let without = estimate(0.0);
        assert!(without.stable_bound_s > e.stable_bound_s);
        assert!(!without.bound_mode.starts_with("rolling"), "{without:?}");
    }
}
