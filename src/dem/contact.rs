//! The contact force law: linear spring–dashpot with no tension and Coulomb slip
//! (paper-summary section 2). One self-contained function, used for sphere–sphere and
//! sphere–wall contacts alike, so every contact obeys the same law.
//!
//! For a contact with unit normal `n` (pointing from the other body to this one), overlap `δ`
//! and relative velocity `v` of this body's contact point with respect to the other's:
//! - normal: `Fn = kn·δ − cn·(v·n)`; with [`NormalDashpot::NoTension`] (the default, the
//!   paper's no-tension element) the total normal force is clipped at zero, never attractive;
//!   with [`NormalDashpot::Tensile`] the dashpot may pull while the bodies overlap.
//! - tangential: the contact's own accumulated tangential displacement `ξ` (its history) is
//!   first rotated into the current tangent plane (projected, then rescaled to keep its
//!   length), then incremented by `v_t·dt`; `Fs = −ks·ξ − cs·v_t`. If `|Fs| > μ·Fn` the contact
//!   slips: `Fs` is scaled to `μ·Fn` and the spring is scaled back to carry it alone,
//!   `ξ = −Fs/ks` (the dashpot is inactive while slipping, as in PFC's linear model).
//!
//! Dashpots `cn = 2·βn·sqrt(m_eff·kn)`, `cs = 2·βs·sqrt(m_eff·ks)` are set per contact from the
//! effective mass ([`sqrt_effective_mass`]; the mixing rule is in [`super::material`]).

use serde::{Deserialize, Serialize};

use super::lanes::{Real, V3};

/// How the normal dashpot behaves when the contact is separating fast.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NormalDashpot {
    /// Total normal force clipped at zero (the paper's no-tension element). Coefficient of
    /// restitution: Schwager & Pöschel (2007) closed form ([`restitution_no_tension`]).
    #[default]
    NoTension,
    /// Linear dashpot, may pull while overlapping: `e = exp(−π·β/sqrt(1−β²))`.
    Tensile,
}

/// Contact parameters of one contact (or one per lane).
#[derive(Clone, Copy, Debug)]
pub struct LawParams<T> {
    /// kn, N/m.
    pub kn: T,
    /// ks, N/m.
    pub ks: T,
    /// μ.
    pub mu: T,
    /// Normal dashpot cn, N·s/m.
    pub cn: T,
    /// Tangential dashpot cs, N·s/m.
    pub cs: T,
}

/// The law, written once for one contact (`T = f64`) or several at a time (`T = F4`).
/// Returns the force on "this" body and the updated tangential displacement.
///
/// `n`: unit normal towards this body; `overlap` > 0; `v`: contact-point velocity of this body
/// minus the other's; `xi`: stored tangential displacement; `dt`: history increment per unit
/// slip velocity (the step). No data-dependent branches: stick and slip, zero and non-zero
/// history are blended per lane (the slip scaling is skipped when no lane slips: same result).
#[inline(always)]
pub fn spring_dashpot<T: Real>(
    n: V3<T>,
    overlap: T,
    v: V3<T>,
    xi: V3<T>,
    p: &LawParams<T>,
    dt: T,
    law: NormalDashpot,
) -> (V3<T>, V3<T>) {
    let vn = v.dot(n);
    let mut fn_mag = p.kn * overlap - p.cn * vn;
    if law == NormalDashpot::NoTension {
        fn_mag = fn_mag.max(T::splat(0.0));
    }
    let vt = v - n.scale(vn);
    // Rotate the stored displacement into the current tangent plane, keeping its length:
    // project, then rescale by sqrt(|ξ|² / |ξ_proj|²) (0 when ξ = 0).
    let xi_len2 = xi.dot(xi);
    let proj = xi - n.scale(xi.dot(n));
    let proj_len2 = proj.dot(proj);
    let rescale = (xi_len2 / proj_len2.max(T::splat(f64::MIN_POSITIVE))).sqrt();
    let u = proj.scale(rescale) + vt.scale(dt);
    let ft_trial = u.scale(-p.ks) - vt.scale(p.cs);
    let ft2 = ft_trial.dot(ft_trial);
    let limit = p.mu * fn_mag.abs();
    // Coulomb: scale the force to μ·Fn if it exceeds it, and let the spring alone carry it
    // (ξ = −Fs/ks).
    let slipping = ft2.gt(limit * limit);
    if !T::any(slipping) {
        // All stick (the common case in a bed at rest): the blend below would give exactly
        // this, without its square root and division.
        return (n.scale(fn_mag) + ft_trial, u);
    }
    let scale = T::select(slipping, limit / ft2.sqrt(), T::splat(1.0));
    let ft = ft_trial.scale(scale);
    let xi_new = V3::select(slipping, ft.scale(T::splat(-1.0) / p.ks), u);
    (n.scale(fn_mag) + ft, xi_new)
}

/// `sqrt(m_eff)` from the two bodies' summed inverse masses, `1/sqrt(1/m1 + 1/m2)` (a wall or
/// prescribed body adds 0): the dashpots are `c = 2·β·sqrt(k)·sqrt(m_eff)`. Two bodies without
/// free mass get 0, no dashpot (neither moves under forces).
#[inline(always)]
pub fn sqrt_effective_mass<T: Real>(inv_mass_sum: T) -> T {
    let zero = T::splat(0.0);
    let has_mass = inv_mass_sum.gt(zero);
    T::select(
        has_mass,
        T::splat(1.0) / T::select(has_mass, inv_mass_sum, T::splat(1.0)).sqrt(),
        zero,
    )
}

/// Coefficient of restitution of a head-on linear spring–dashpot impact with the normal force
/// clipped at zero (Schwager & Pöschel 2007, Phys. Rev. E 75, 051304), valid for β < 1.
pub fn restitution_no_tension(beta: f64) -> f64 {
    let w = (1.0 - beta * beta).sqrt();
    if beta < std::f64::consts::FRAC_1_SQRT_2 {
        (-beta / w * (std::f64::consts::PI - (2.0 * beta * w / (w * w - beta * beta)).atan())).exp()
    } else {
        (-beta / w * (-2.0 * beta * w / (w * w - beta * beta)).atan()).exp()
    }
}

/// Coefficient of restitution of the linear dashpot that may pull: `exp(−π·β/sqrt(1−β²))`.
pub fn restitution_tensile(beta: f64) -> f64 {
    (-std::f64::consts::PI * beta / (1.0 - beta * beta).sqrt()).exp()
}

/// Contact duration of the tensile linear spring–dashpot: `π / (ωn·sqrt(1−β²))`,
/// `ωn = sqrt(kn/m_eff)`.
pub fn contact_duration_tensile(kn: f64, m_eff: f64, beta: f64) -> f64 {
    std::f64::consts::PI / ((kn / m_eff).sqrt() * (1.0 - beta * beta).sqrt())
}
