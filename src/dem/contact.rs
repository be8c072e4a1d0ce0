//! The contact force law: linear spring–dashpot with no tension and Coulomb slip (Lu et al.,
//! *Three-dimensional discrete element analysis of lunar dust raised by landing*, Spacecraft
//! Engineering 2011; the linear DEM contact of Cundall & Strack, *A discrete numerical model
//! for granular assemblies*, Géotechnique 29(1), 1979). One self-contained function, used for
//! sphere–sphere and sphere–wall contacts alike, so every contact obeys the same law.
//!
//! For a contact with unit normal `n` (pointing from the other body to this one), overlap `δ`
//! and relative velocity `v` of this body's contact point with respect to the other's:
//! - normal: `Fn = kn·δ − cn·(v·n)`; with [`NormalDashpot::NoTension`] (the default, the
//!   paper's no-tension element) the total normal force is clipped at zero, never attractive;
//!   with [`NormalDashpot::Tensile`] the dashpot may pull while the bodies overlap.
//! - tangential: the contact's own accumulated tangential displacement `ξ` (its history) is
//!   first rotated into the current tangent plane (projected, then rescaled to keep its
//!   length, [`keep_length_factor`]), then incremented by `v_t·dt`; `Fs = −ks·ξ − cs·v_t`.
//!   If `|Fs| > μ·Fn` the contact slips: `Fs` is scaled to `μ·Fn` and the spring is scaled
//!   back to carry it alone, `ξ = −Fs/ks` (the dashpot is inactive while slipping, as in
//!   PFC's linear model).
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
    /// `−1/ks`, m/N: a slipping contact's spring is `ξ = −Fs/ks`, and a product is cheaper than
    /// a division per contact (mixed once per material pair,
    /// [`super::material::PairParams::neg_inv_ks`]).
    pub neg_inv_ks: T,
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
    let xi_len2 = xi.dot(xi);
    let along = xi.dot(n);
    let proj = xi - n.scale(along);
    let u = proj.scale(keep_length_factor(xi_len2, along, proj)) + vt.scale(dt);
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
    let xi_new = V3::select(slipping, ft.scale(p.neg_inv_ks), u);
    (n.scale(fn_mag) + ft, xi_new)
}

/// Rolling-resistance parameters of one contact (or one per lane): the elastic-plastic
/// spring-dashpot model, type C of Ai, Chen, Rotter & Ooi (2011), *Assessment of rolling
/// resistance models in discrete element simulations*, Powder Technology 206:269.
#[derive(Clone, Copy, Debug)]
pub struct RollingParams<T> {
    /// Rolling stiffness `kr = 2.25·kn·μr²·R*²`, N·m/rad (Ai et al., eq. 25).
    pub kr: T,
    /// Rolling dashpot `cr = 2·βr·sqrt(kr·I)`, `I = m_eff·R*²`, N·m·s/rad.
    pub cr: T,
    /// `μr·R*`, m: the torque's cap is this times `|Fn|`.
    pub cap_arm: T,
    /// `−1/kr`, rad/(N·m) (0 where `kr` is 0).
    pub neg_inv_kr: T,
}

/// The rolling resistance of a contact (type C of Ai et al. 2011, as PFC's `rrlinear` and
/// LAMMPS's `rolling sds`), written once for one contact or a group of lanes.
///
/// `n`: unit normal towards this body; `omega_rel`: this body's angular velocity minus the
/// other's; `theta`: the stored rolling rotation (rad, a vector in the tangent plane);
/// `fn_mag`: the normal force. The relative rolling velocity is `ω_r = ω_rel − n(ω_rel·n)` (the
/// twist about the normal is left out). The history is first turned into the current tangent
/// plane, keeping its length (as the tangential history, [`keep_length_factor`]), then
/// incremented by `ω_r·dt`; `M = −kr·θ − cr·ω_r`. If `|M| > μr·R*·|Fn|` the contact rolls: `M`
/// is scaled to the cap and the spring alone carries it, `θ = −M/kr` (the dashpot is inactive
/// while rolling, as the tangential one while slipping). Returns the torque on this body (the
/// other takes `−M`) and the new history.
#[inline(always)]
pub fn rolling_resistance<T: Real>(
    n: V3<T>,
    omega_rel: V3<T>,
    theta: V3<T>,
    fn_mag: T,
    p: &RollingParams<T>,
    dt: T,
) -> (V3<T>, V3<T>) {
    let w_roll = omega_rel - n.scale(omega_rel.dot(n));
    let len2 = theta.dot(theta);
    let along = theta.dot(n);
    let proj = theta - n.scale(along);
    let turned = proj.scale(keep_length_factor(len2, along, proj)) + w_roll.scale(dt);
    let m_trial = turned.scale(-p.kr) - w_roll.scale(p.cr);
    let m2 = m_trial.dot(m_trial);
    let cap = p.cap_arm * fn_mag.abs();
    let rolling = m2.gt(cap * cap);
    if !T::any(rolling) {
        return (m_trial, turned);
    }
    let scale = T::select(rolling, cap / m2.sqrt(), T::splat(1.0));
    let m = m_trial.scale(scale);
    (m, V3::select(rolling, m.scale(p.neg_inv_kr), turned))
}

/// Up to this `c = (ξ·n)²/|ξ|²` [`keep_length_factor`] uses its series: the first term left
/// out, `5c³/16`, is then below 3.2e-19, under half an ulp of the factor (1.1e-16).
pub const SERIES_BELOW: f64 = 1e-6;

/// The factor that gives the projected history `ξ_p = ξ − n(ξ·n)` the length of `ξ`:
/// `sqrt(|ξ|²/|ξ_p|²) = 1/sqrt(1 − c)`, `c = (ξ·n)²/|ξ|²` (`along` = ξ·n); any value when
/// `ξ = 0` (then `ξ_p = 0`); finite for every finite history.
///
/// One step turns a contact's normal by a tiny angle θ, and `c ≈ θ²`: up to the bound the
/// series `1 + c/2 + 3c²/8` gives the factor to rounding ([`SERIES_BELOW`]), with one division
/// (`1/|ξ|²`, which depends on the stored history alone, so it is ready early) and no square
/// root on the law's longest chain of dependent operations. Lanes above the bound take the
/// exact quotient (skipped when no lane needs it: same result; groups that need it are rare).
#[inline(always)]
pub fn keep_length_factor<T: Real>(xi_len2: T, along: T, proj: V3<T>) -> T {
    let zero = T::splat(0.0);
    // A history too short for `1/|ξ|²` to be finite (below 1.5e-154 m) counts as none: its
    // spring force is nothing beside rounding anyway.
    let inv_len2 = T::select(
        xi_len2.gt(T::splat(f64::MIN_POSITIVE)),
        T::splat(1.0) / xi_len2,
        zero,
    );
    let c = along * along * inv_len2;
    let series = T::splat(1.0) + c * (T::splat(0.5) + c * T::splat(0.375));
    let turned = c.gt(T::splat(SERIES_BELOW));
    if !T::any(turned) {
        return series;
    }
    let proj_len2 = proj.dot(proj);
    let exact = (xi_len2 / proj_len2.max(T::splat(f64::MIN_POSITIVE))).sqrt();
    T::select(turned, exact, series)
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dem::lanes::Lanes;

    /// The rolling parameters of a contact of kn, μr, βr, R*, m_eff.
    fn rolling(kn: f64, mu_r: f64, beta_r: f64, r: f64, m_eff: f64) -> RollingParams<f64> {
        let kr = 2.25 * kn * mu_r * mu_r * r * r;
        RollingParams {
            kr,
            cr: 2.0 * beta_r * (kr * m_eff * r * r).sqrt(),
            cap_arm: mu_r * r,
            neg_inv_kr: -1.0 / kr,
        }
    }

    /// A steady relative rolling winds the spring up linearly (`M = −kr·ω·t`, the dashpot
    /// adding `−cr·ω`) until the torque reaches `μr·R*·Fn`; from there it stays at the cap and
    /// the spring holds exactly the cap's rotation. The twist about the normal is not resisted.
    #[test]
    fn the_rolling_torque_winds_up_to_its_cap_and_stays_there() {
        let n = V3::new(0.0, 0.0, 1.0);
        let (kn, mu_r, r, fn_mag, dt) = (1e5, 0.2, 1e-3, 0.5, 1e-6);
        let p = rolling(kn, mu_r, 0.3, r, 1e-5);
        let w = V3::new(0.0, 2.0, 0.0);
        let cap = mu_r * r * fn_mag;
        let mut theta = V3::new(0.0, 0.0, 0.0);
        let mut reached = None;
        for k in 1..=20_000 {
            let (m, t) = rolling_resistance(n, w, theta, fn_mag, &p, dt);
            theta = t;
            let mag = m.dot(m).sqrt();
            assert!(mag <= cap * (1.0 + 1e-12), "step {k}: {mag} over {cap}");
            // Against the rolling, about the rolling axis.
            assert!(m.y < 0.0 && m.x == 0.0 && m.z == 0.0);
            let elastic = p.kr * 2.0 * dt * k as f64 + p.cr * 2.0;
            if elastic < cap {
                assert!((mag - elastic).abs() <= 1e-9 * elastic, "step {k}");
            } else {
                reached.get_or_insert(k);
                assert!((mag - cap).abs() <= 1e-12 * cap);
                assert!((theta.y - cap / p.kr).abs() <= 1e-12 * cap / p.kr);
            }
        }
        assert!(reached.is_some(), "the cap was never reached");
        // A twist about the normal meets no resistance.
        let (m, t) = rolling_resistance(
            n,
            V3::new(0.0, 0.0, 5.0),
            V3::new(0.0, 0.0, 0.0),
            fn_mag,
            &p,
            dt,
        );
        assert_eq!((m.dot(m), t.dot(t)), (0.0, 0.0));
    }

    /// Any state: the torque never exceeds `μr·R*·|Fn|`, lies in the tangent plane, and a
    /// group of lanes gives each lane's one-at-a-time result to the bit.
    #[test]
    fn the_rolling_torque_never_exceeds_its_cap_and_lanes_agree() {
        let mut state = 0x9e37_79b9_7f4a_7c15_u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        for _ in 0..2000 {
            let nv = V3::new(next(), next(), next());
            let n = nv.scale(1.0 / nv.dot(nv).sqrt());
            let w = V3::new(next(), next(), next()).scale(50.0);
            let theta = V3::new(next(), next(), next()).scale(1e-2);
            let fn_mag = next().abs() * 2.0;
            let p = rolling(1e5, 0.4 * next().abs(), 0.3, 2e-3, 1e-4);
            let (m, t) = rolling_resistance(n, w, theta, fn_mag, &p, 1e-5);
            let cap = p.cap_arm * fn_mag;
            assert!(m.dot(m).sqrt() <= cap * (1.0 + 1e-12) + 1e-300);
            assert!(m.dot(n).abs() <= 1e-12 * (m.dot(m).sqrt() + 1e-300));
            assert!(t.dot(t).is_finite());
            let lanes =
                |v: V3<f64>| V3::new(Lanes::<4>::splat(v.x), Lanes::splat(v.y), Lanes::splat(v.z));
            let pl = RollingParams {
                kr: Lanes::<4>::splat(p.kr),
                cr: Lanes::splat(p.cr),
                cap_arm: Lanes::splat(p.cap_arm),
                neg_inv_kr: Lanes::splat(p.neg_inv_kr),
            };
            let (ml, tl) = rolling_resistance(
                lanes(n),
                lanes(w),
                lanes(theta),
                Lanes::splat(fn_mag),
                &pl,
                Lanes::splat(1e-5),
            );
            for l in 0..4 {
                assert_eq!(
                    [
                        ml.x.0[l], ml.y.0[l], ml.z.0[l], tl.x.0[l], tl.y.0[l], tl.z.0[l]
                    ]
                    .map(f64::to_bits),
                    [m.x, m.y, m.z, t.x, t.y, t.z].map(f64::to_bits)
                );
            }
        }
    }

    /// A history, its projection on the tangent plane and its component along the normal.
    type Tilted = (V3<f64>, V3<f64>, f64);

    /// A history `ξ` of length `len` at angle `θ` from the tangent plane of `n = (0, 0, 1)`, so
    /// that `c = sin²θ`, with its projection and `ξ·n`.
    fn tilted(len: f64, sin_theta: f64, azimuth: f64) -> Tilted {
        let cos_theta = (1.0 - sin_theta * sin_theta).sqrt();
        let xi = V3::new(
            len * cos_theta * azimuth.cos(),
            len * cos_theta * azimuth.sin(),
            len * sin_theta,
        );
        let n = V3::new(0.0, 0.0, 1.0);
        let along = xi.dot(n);
        (xi, xi - n.scale(along), along)
    }

    /// Length of a vector.
    fn length(v: V3<f64>) -> f64 {
        v.dot(v).sqrt()
    }

    /// The rescaled projection has the length of the history, to rounding, whether the series
    /// or the exact quotient gives the factor: `c` from 0 through both sides of the switch to
    /// 60 degrees, lengths from 1 nm to 1 mm.
    #[test]
    fn rescaled_history_keeps_its_length() {
        let below = SERIES_BELOW.sqrt();
        for len in [1e-9, 3.7e-6, 1e-3] {
            for sin_theta in [
                0.0,
                1e-8,
                1e-6,
                1e-4,
                0.999 * below,
                below,
                1.001 * below,
                1e-2,
                0.3,
                0.866,
            ] {
                for azimuth in [0.0, 0.7, 2.9] {
                    let (xi, proj, along) = tilted(len, sin_theta, azimuth);
                    let kept = length(proj.scale(keep_length_factor(xi.dot(xi), along, proj)));
                    let rel = (kept - length(xi)).abs() / length(xi);
                    assert!(
                        rel < 1e-15,
                        "|ξ| {len}, sin θ {sin_theta}: kept {kept} against {}",
                        length(xi)
                    );
                }
            }
        }
    }

    /// On each side of the switch the series and the exact quotient agree to two ulps, so the
    /// switch adds no step of its own to the force.
    #[test]
    fn series_meets_the_exact_factor_at_the_switch() {
        for c in [1e-12, 1e-9, 0.5 * SERIES_BELOW, SERIES_BELOW] {
            let (xi, proj, along) = tilted(1e-5, c.sqrt(), 0.4);
            let series = keep_length_factor(xi.dot(xi), along, proj);
            let exact = (xi.dot(xi) / proj.dot(proj)).sqrt();
            assert!(
                (series - exact).abs() <= 2.0 * f64::EPSILON * exact,
                "c {c}: series {series}, exact {exact}"
            );
        }
    }

    /// A history of zero (a new contact) and one along the normal (turned a quarter: nothing
    /// of it lies in the tangent plane) give a zero rescaled projection, never a NaN; so do
    /// histories so short that `|ξ|²` is subnormal or `(ξ·n)²` underflows.
    #[test]
    fn empty_normal_or_tiny_history_gives_a_finite_factor() {
        let n = V3::new(0.0, 0.0, 1.0);
        for xi in [V3::new(0.0, 0.0, 0.0), V3::new(0.0, 0.0, 2e-6)] {
            let along = xi.dot(n);
            let proj = xi - n.scale(along);
            let u = proj.scale(keep_length_factor(xi.dot(xi), along, proj));
            assert_eq!([u.x, u.y, u.z], [0.0; 3], "ξ {:?}", [xi.x, xi.y, xi.z]);
        }
        for xi in [
            V3::new(1e-160, 0.0, 3e-161),
            V3::new(1e-150, 2e-151, 1e-170),
            V3::new(3e-154, 0.0, 1e-155),
        ] {
            let along = xi.dot(n);
            let proj = xi - n.scale(along);
            let f = keep_length_factor(xi.dot(xi), along, proj);
            assert!(
                f.is_finite() && f >= 1.0,
                "ξ {:?}: factor {f}",
                [xi.x, xi.y, xi.z]
            );
        }
    }

    /// Each lane of a group gets the bits it gets alone, whichever form its neighbours need:
    /// a contact's force does not depend on which contacts share its group.
    #[test]
    fn a_lane_gets_its_own_factor_whatever_its_neighbours() {
        let cases: [(f64, f64); 4] = [(1e-7, 0.1), (0.2, 1.3), (0.0, 2.0), (1e-4, 0.5)];
        let one: Vec<Tilted> = cases.iter().map(|&(s, a)| tilted(2e-6, s, a)).collect();
        let col = |f: fn(&Tilted) -> f64| Lanes::<4>(std::array::from_fn(|l| f(&one[l])));
        let xi_len2 = col(|c| c.0.dot(c.0));
        let along = col(|c| c.2);
        let proj = V3::new(col(|c| c.1.x), col(|c| c.1.y), col(|c| c.1.z));
        let lanes = keep_length_factor(xi_len2, along, proj);
        for (l, (xi, proj, along)) in one.iter().enumerate() {
            let alone = keep_length_factor(xi.dot(*xi), *along, *proj);
            assert_eq!(lanes.0[l].to_bits(), alone.to_bits(), "lane {l}");
        }
        // And a group that needs no exact lane gives the same bits as each lane alone.
        let small = Lanes::<4>([1e-8; 4]);
        let p = V3::new(
            Lanes::<4>([1e-3; 4]),
            Lanes::<4>([0.0; 4]),
            Lanes::<4>([0.0; 4]),
        );
        let x2 = Lanes::<4>([1e-6 + 1e-16; 4]);
        let group = keep_length_factor(x2, small, p);
        let alone = keep_length_factor(1e-6 + 1e-16, 1e-8, V3::new(1e-3, 0.0, 0.0));
        assert!(group.0.iter().all(|v| v.to_bits() == alone.to_bits()));
    }
}
