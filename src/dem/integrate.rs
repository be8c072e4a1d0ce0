//! Time integration: velocity Verlet (the usual half-step scheme) for translation, and for
//! rotation a kick of the world-frame angular momentum `L` plus an exact-per-axis splitting of
//! the free rigid-body rotation in the body (principal) frame (Dullweber, Leimkuhler &
//! McLachlan 1997): rotate about body axes 1, 2, 3, 2, 1 for h/2, h/2, h, h/2, h/2, each by
//! the angle `πk·t/Ik` of its own exact flow. Between kicks `L` is untouched, so a free
//! asymmetric clump keeps its angular momentum to rounding, and the scheme is symplectic, so
//! its rotational energy error stays bounded (O((ω·dt)²)) instead of drifting.
//!
//! Euler's equations `I·dω/dt + ω × (I·ω) = M` (body frame) are what the splitting integrates.

use nalgebra::{Quaternion, UnitQuaternion};

use super::Vec3;

/// `(cos(θ/2), sin(θ/2))`, with a series for small angles (the common case: ω·dt ≪ 1) that is
/// exact to double precision below 1e-2 rad.
#[inline(always)]
fn half_angle_cos_sin(theta: f64) -> (f64, f64) {
    let h = 0.5 * theta;
    if h.abs() < 5e-3 {
        let h2 = h * h;
        let c = 1.0 - h2 * (0.5 - h2 * (1.0 / 24.0 - h2 * (1.0 / 720.0)));
        let s = h * (1.0 - h2 * (1.0 / 6.0 - h2 * (1.0 / 120.0 - h2 * (1.0 / 5040.0))));
        (c, s)
    } else {
        (h.cos(), h.sin())
    }
}

/// Rotation of the body about its own axis `axis` (0, 1, 2) by `theta`: updates the
/// orientation `q` (body → world) and the body-frame angular momentum `pi` (which turns the
/// other way, keeping `L = q·π` fixed).
#[inline(always)]
fn rotate_about_body_axis(q: &mut Quaternion<f64>, pi: &mut Vec3, axis: usize, theta: f64) {
    let (c, s) = half_angle_cos_sin(theta);
    let mut v = Vec3::zeros();
    v[axis] = s;
    let r = Quaternion::from_parts(c, v);
    *q *= r;
    // π' = R(−θ)·π about `axis`.
    let (j, k) = ((axis + 1) % 3, (axis + 2) % 3);
    let (cos_t, sin_t) = (c * c - s * s, 2.0 * s * c);
    let (pj, pk) = (pi[j], pi[k]);
    pi[j] = cos_t * pj + sin_t * pk;
    pi[k] = -sin_t * pj + cos_t * pk;
}

/// Advances the orientation of a free body over `h` seconds with its world angular momentum
/// `l` fixed. `inv_inertia` holds the reciprocal principal moments.
#[inline]
pub fn free_rotation(
    q: &UnitQuaternion<f64>,
    l: &Vec3,
    inv_inertia: &Vec3,
    h: f64,
) -> UnitQuaternion<f64> {
    let mut pi = q.inverse_transform_vector(l);
    let mut qq = *q.quaternion();
    let half = 0.5 * h;
    for (axis, frac) in [(0, half), (1, half), (2, h), (1, half), (0, half)] {
        let theta = pi[axis] * inv_inertia[axis] * frac;
        rotate_about_body_axis(&mut qq, &mut pi, axis, theta);
    }
    UnitQuaternion::new_normalize(qq)
}

/// World-frame angular velocity `ω = R·I⁻¹·Rᵀ·L`.
#[inline(always)]
pub fn angular_velocity(q: &UnitQuaternion<f64>, l: &Vec3, inv_inertia: &Vec3) -> Vec3 {
    let pi = q.inverse_transform_vector(l);
    q.transform_vector(&pi.component_mul(inv_inertia))
}

/// Orientation after turning at a prescribed world angular velocity `omega` for `h` seconds.
#[inline]
pub fn prescribed_rotation(q: &UnitQuaternion<f64>, omega: &Vec3, h: f64) -> UnitQuaternion<f64> {
    let w = omega.norm();
    if w == 0.0 {
        return *q;
    }
    let (c, s) = half_angle_cos_sin(w * h);
    let r = Quaternion::from_parts(c, omega * (s / w));
    UnitQuaternion::new_normalize(r * q.quaternion())
}

/// Rotational kinetic energy `½ Σ πk²/Ik`.
#[inline]
pub fn rotational_energy(q: &UnitQuaternion<f64>, l: &Vec3, inv_inertia: &Vec3) -> f64 {
    let pi = q.inverse_transform_vector(l);
    0.5 * pi.component_mul(&pi).dot(inv_inertia)
}
