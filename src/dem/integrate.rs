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

/// `v` rotated by the unit quaternion `(w, u)`: `v + 2w(u × v) + 2u × (u × v)`, in plain
/// scalar arithmetic (the generic quaternion code compiles to shuffles in this hot path).
#[inline(always)]
fn rotate(w: f64, u: [f64; 3], v: [f64; 3]) -> [f64; 3] {
    let t = [
        2.0 * (u[1] * v[2] - u[2] * v[1]),
        2.0 * (u[2] * v[0] - u[0] * v[2]),
        2.0 * (u[0] * v[1] - u[1] * v[0]),
    ];
    [
        v[0] + w * t[0] + (u[1] * t[2] - u[2] * t[1]),
        v[1] + w * t[1] + (u[2] * t[0] - u[0] * t[2]),
        v[2] + w * t[2] + (u[0] * t[1] - u[1] * t[0]),
    ]
}

#[inline(always)]
fn parts(q: &UnitQuaternion<f64>) -> (f64, [f64; 3]) {
    let q = q.quaternion();
    (q.w, [q.i, q.j, q.k])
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
    let (mut w, u) = parts(q);
    let mut u = u;
    // π = q⁻¹·L: rotate by the conjugate.
    let mut pi = rotate(w, [-u[0], -u[1], -u[2]], [l.x, l.y, l.z]);
    let half = 0.5 * h;
    for (axis, frac) in [(0usize, half), (1, half), (2, h), (1, half), (0, half)] {
        let theta = pi[axis] * inv_inertia[axis] * frac;
        let (c, s) = half_angle_cos_sin(theta);
        // q ← q ⊗ (c, s·e_axis): w' = w·c − s·u_a, u' = c·u + s·w·e_a + s·(u × e_a).
        let (j, k) = ((axis + 1) % 3, (axis + 2) % 3);
        let (ua, uj, uk) = (u[axis], u[j], u[k]);
        let w_new = w * c - s * ua;
        u[axis] = c * ua + s * w;
        u[j] = c * uj + s * uk;
        u[k] = c * uk - s * uj;
        w = w_new;
        // π' = R(−θ)·π about `axis`.
        let (cos_t, sin_t) = (c * c - s * s, 2.0 * s * c);
        let (pj, pk) = (pi[j], pi[k]);
        pi[j] = cos_t * pj + sin_t * pk;
        pi[k] = -sin_t * pj + cos_t * pk;
    }
    let n = 1.0 / (w * w + u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt();
    UnitQuaternion::new_unchecked(Quaternion::new(w * n, u[0] * n, u[1] * n, u[2] * n))
}

/// World-frame angular velocity `ω = R·I⁻¹·Rᵀ·L`.
#[inline(always)]
pub fn angular_velocity(q: &UnitQuaternion<f64>, l: &Vec3, inv_inertia: &Vec3) -> Vec3 {
    let (w, u) = parts(q);
    let pi = rotate(w, [-u[0], -u[1], -u[2]], [l.x, l.y, l.z]);
    let wb = [
        pi[0] * inv_inertia[0],
        pi[1] * inv_inertia[1],
        pi[2] * inv_inertia[2],
    ];
    let r = rotate(w, u, wb);
    Vec3::new(r[0], r[1], r[2])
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
