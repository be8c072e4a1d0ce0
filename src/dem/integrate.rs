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
use super::body::SphereKin;
use super::forces::SphereSum;

/// Half-angles below which [`series_cos_sin`] is used.
const SERIES_HALF_ANGLE: f64 = 5e-3;

/// `(cos h, sin h)` by their series, for `|h| <` [`SERIES_HALF_ANGLE`]: the first omitted
/// terms, h⁶/720 and h⁷/5040, are below a fifth of an ulp there.
#[inline(always)]
fn series_cos_sin(h: f64) -> (f64, f64) {
    let h2 = h * h;
    let c = 1.0 - h2 * (0.5 - h2 * (1.0 / 24.0));
    let s = h * (1.0 - h2 * (1.0 / 6.0 - h2 * (1.0 / 120.0)));
    (c, s)
}

/// `(cos h, sin h)` of a half-angle `h`, with the series for small ones (the common case:
/// ω·dt ≪ 1).
#[inline(always)]
fn half_angle_cos_sin(h: f64) -> (f64, f64) {
    if h.abs() < SERIES_HALF_ANGLE {
        series_cos_sin(h)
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

/// The angular momentum in the body frame, `π = q⁻¹·L` (rotation by the conjugate of the
/// orientation `(w, u)`).
#[inline(always)]
fn body_momentum(w: f64, u: [f64; 3], l: &Vec3) -> [f64; 3] {
    rotate(w, [-u[0], -u[1], -u[2]], [l.x, l.y, l.z])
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
    let mut q = [*q];
    free_rotation_lanes(&mut q, &[*l], &[*inv_inertia], h);
    q[0]
}

/// [`free_rotation`] of `N` bodies at once. Each lane does exactly the arithmetic of one body
/// alone (the results are the same bit for bit); side by side, the lanes' independent chains
/// fill the pipeline that one body's five dependent sub-rotations leave mostly idle.
#[inline]
pub fn free_rotation_lanes<const N: usize>(
    q: &mut [UnitQuaternion<f64>; N],
    l: &[Vec3; N],
    inv_inertia: &[Vec3; N],
    h: f64,
) {
    let mut w = [0.0; N];
    let mut u = [[0.0; 3]; N];
    let mut pi = [[0.0; 3]; N];
    for k in 0..N {
        (w[k], u[k]) = parts(&q[k]);
        pi[k] = body_momentum(w[k], u[k], &l[k]);
    }
    let half = 0.5 * h;
    for (axis, frac) in [(0usize, half), (1, half), (2, h), (1, half), (0, half)] {
        // Half of each lane's turn θ = πa·t/Ia.
        let mut half_turn = [0.0; N];
        for k in 0..N {
            half_turn[k] = 0.5 * (pi[k][axis] * inv_inertia[k][axis] * frac);
        }
        let all_small = half_turn.iter().all(|h| h.abs() < SERIES_HALF_ANGLE);
        let cs = half_turn.map(|h| {
            if all_small {
                series_cos_sin(h)
            } else {
                half_angle_cos_sin(h)
            }
        });
        let (j, m) = ((axis + 1) % 3, (axis + 2) % 3);
        for k in 0..N {
            let (c, s) = cs[k];
            // q ← q ⊗ (c, s·e_axis): w' = w·c − s·u_a, u' = c·u + s·w·e_a + s·(u × e_a).
            let (ua, uj, um) = (u[k][axis], u[k][j], u[k][m]);
            let w_new = w[k] * c - s * ua;
            u[k][axis] = c * ua + s * w[k];
            u[k][j] = c * uj + s * um;
            u[k][m] = c * um - s * uj;
            w[k] = w_new;
            // π' = R(−θ)·π about `axis`.
            let (cos_t, sin_t) = (c * c - s * s, 2.0 * s * c);
            let (pj, pm) = (pi[k][j], pi[k][m]);
            pi[k][j] = cos_t * pj + sin_t * pm;
            pi[k][m] = -sin_t * pj + cos_t * pm;
        }
    }
    for k in 0..N {
        let (w, u) = (w[k], u[k]);
        let n = 1.0 / (w * w + u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt();
        q[k] = UnitQuaternion::new_unchecked(Quaternion::new(w * n, u[0] * n, u[1] * n, u[2] * n));
    }
}

/// World-frame angular velocity `ω = R·I⁻¹·Rᵀ·L`.
#[inline(always)]
pub fn angular_velocity(q: &UnitQuaternion<f64>, l: &Vec3, inv_inertia: &Vec3) -> Vec3 {
    let (w, u) = parts(q);
    let pi = body_momentum(w, u, l);
    let wb = [
        pi[0] * inv_inertia[0],
        pi[1] * inv_inertia[1],
        pi[2] * inv_inertia[2],
    ];
    let r = rotate(w, u, wb);
    Vec3::new(r[0], r[1], r[2])
}

/// `|ω|²`, read in the body frame where `ω = I⁻¹·π` (one rotation where [`angular_velocity`]
/// needs two): what a sleep test needs.
#[inline(always)]
pub fn angular_speed_squared(q: &UnitQuaternion<f64>, l: &Vec3, inv_inertia: &Vec3) -> f64 {
    let (w, u) = parts(q);
    let pi = body_momentum(w, u, l);
    (0..3).map(|a| (pi[a] * inv_inertia[a]).powi(2)).sum()
}

/// Orientation after turning at a prescribed world angular velocity `omega` for `h` seconds.
#[inline]
pub fn prescribed_rotation(q: &UnitQuaternion<f64>, omega: &Vec3, h: f64) -> UnitQuaternion<f64> {
    let w = omega.norm();
    if w == 0.0 {
        return *q;
    }
    let (c, s) = half_angle_cos_sin(0.5 * (w * h));
    let r = Quaternion::from_parts(c, omega * (s / w));
    UnitQuaternion::new_normalize(r * q.quaternion())
}

/// Rotational kinetic energy `½ Σ πk²/Ik`.
#[inline]
pub fn rotational_energy(q: &UnitQuaternion<f64>, l: &Vec3, inv_inertia: &Vec3) -> f64 {
    let pi = q.inverse_transform_vector(l);
    0.5 * pi.component_mul(&pi).dot(inv_inertia)
}

/// The running maximum of how far spheres have moved past their rebuild trigger,
/// `max(worst, |x − x_build| − clearance/2)` with `d2 = |x − x_build|²` (a NaN gives +∞). The
/// square root is skipped when `d2` is clearly below `(worst + clearance/2)²`: the margin,
/// 1e-12 of the magnitudes, exceeds every rounding error, so the maximum is the plain one.
#[inline(always)]
pub(crate) fn past_trigger(worst: f64, d2: f64, half_clearance_m: f64) -> f64 {
    let u = (worst + half_clearance_m) - 1e-12 * (half_clearance_m + worst.abs());
    if u > 0.0 && d2 < u * u {
        return worst;
    }
    let e = d2.sqrt() - half_clearance_m;
    if e.is_nan() {
        f64::INFINITY
    } else {
        worst.max(e)
    }
}

/// The load on a free one-sphere body, `F = F_applied + m·g + ΣF_contact (+ F_bond)` and
/// `T = ΣT_contact (+ T_bond)`, added in this order: the body pass's general path and its
/// tight loop ([`kick_drift_free_spheres`]) both take it from here, so they agree to the bit.
/// `applied` = None stands for a zero applied force, which the caller may pass when no body
/// has one and no component of a body's `m·g` is −0 (then `+0 + m·g` is `m·g` to the bit).
#[inline(always)]
pub(crate) fn free_sphere_load(
    applied: Option<&Vec3>,
    gravity_mps2: Vec3,
    mass_kg: f64,
    contacts: &SphereSum,
    bond: Option<(&Vec3, &Vec3)>,
) -> (Vec3, Vec3) {
    let weight = gravity_mps2 * mass_kg;
    let external = match applied {
        Some(a) => a + weight,
        None => weight,
    };
    let (mut f, mut tq) = (external + contacts.force(), contacts.torque());
    if let Some((bf, bt)) = bond {
        f += bf;
        tq += bt;
    }
    (f, tq)
}

/// Half a kick of a free sphere: `v += F·(dt/2m)`, `ω += T·(dt/2I)` (isotropic inertia), with
/// `rates = (dt/2m, dt/2I)`.
#[inline(always)]
pub(crate) fn half_kick(v: &mut Vec3, omega: &mut Vec3, (f, tq): (Vec3, Vec3), rates: (f64, f64)) {
    *v += f * rates.0;
    *omega += tq * rates.1;
}

/// Whether any component of `v` or `ω` is infinite or NaN: then so is their sum (the pairs
/// added first, so that the additions are not one long chain).
#[inline(always)]
pub(crate) fn nonfinite(v: &Vec3, omega: &Vec3) -> bool {
    let s = v + omega;
    !(s.x + s.y + s.z).is_finite()
}

/// A run of consecutive free one-sphere bodies `b0..` (their spheres `s0..`, one each, in the
/// same order), the state of one close-and-open body pass over them: every slice is the run's.
pub(crate) struct FreeSphereRun<'a> {
    /// The spheres' kinematics records (their state during a run of steps).
    pub kin: &'a mut [SphereKin],
    /// Contact force and torque totals of the last force pass.
    pub sums: &'a [SphereSum],
    /// Applied force on each body, N; None when every body's is zero (see
    /// [`free_sphere_load`]).
    pub applied: Option<&'a [Vec3]>,
    /// Mass of each body, kg (1/m is the kinematics record's, the body's value to the bit).
    pub mass: &'a [f64],
    /// Reciprocal principal moments, 1/(kg m²) (a sphere is isotropic: `.x` is used).
    pub inv_inertia: &'a [Vec3],
    /// Bond force and torque totals, when the world has bonds.
    pub bonds: Option<(&'a [Vec3], &'a [Vec3])>,
    /// Positions at the last neighbour build and clearances, when there is a build.
    pub build: Option<(&'a [Vec3], &'a [f64])>,
    /// When set, the rebuild trigger is read only if [`TriggerBound`] cannot rule it out.
    pub bound: Option<TriggerBound>,
}

/// What lets the tight loop skip the rebuild trigger (and the reads of the positions at the
/// build and the clearances behind it): no free sphere can have moved more than `travel_m`
/// plus this step's largest move since the build, and every clearance is at least the skin
/// (see [`super::neighbor::ContactLists::clearance`]). When that bound on the excess,
/// `travel + max|Δx| − skin/2` with a relative margin, lies at or below `skip_below` (a value
/// the caller's rebuild test cannot reach), the loop returns the bound instead of the
/// exact maximum: the rebuild decision is the same.
#[derive(Clone, Copy, Debug)]
pub(crate) struct TriggerBound {
    /// Largest possible distance from the build position of any free sphere before this
    /// step's drift, m.
    pub travel_m: f64,
    /// Half the skin, m (clearances are at least the skin).
    pub half_skin_m: f64,
    /// Excess values at or below this cannot trigger a rebuild.
    pub skip_below: f64,
}

/// Relative margin of the travel bound: above every rounding error of the sums and roots it
/// is made of (a few parts in 1e16), far below any clearance.
pub(crate) const TRAVEL_MARGIN: f64 = 1e-9;

impl TriggerBound {
    /// The bound on the excess `|x − x_build| − clearance/2` of a sphere that moved at most
    /// `step_m` in this drift.
    #[inline(always)]
    pub fn excess_bound(&self, step_m: f64) -> f64 {
        (self.travel_m + step_m) * (1.0 + TRAVEL_MARGIN) - self.half_skin_m * (1.0 - TRAVEL_MARGIN)
    }
}

/// The close of one step and the open of the next for a run of free spheres (see
/// [`FreeSphereRun`]): `v += F·dt/2m` twice around the step boundary, `x += v·dt`, the same for
/// `ω` with `T·dt/2I`; the same arithmetic, in the same order, as the body pass's general path
/// for such a body ([`free_sphere_load`], [`half_kick`], [`nonfinite`] serve both), in one
/// tight loop (no per-body dispatch). Returns the running maximum of
/// the rebuild excess ([`past_trigger`], from `worst`; or its bound, see [`TriggerBound`]),
/// whether a velocity became non-finite, and the largest squared move of a sphere, m².
pub(crate) fn kick_drift_free_spheres(
    run: FreeSphereRun,
    gravity_mps2: Vec3,
    dt_s: f64,
    worst: f64,
) -> (f64, bool, f64) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        #[target_feature(enable = "avx2")]
        fn wide(run: FreeSphereRun, g: Vec3, dt: f64, worst: f64) -> (f64, bool, f64) {
            kick_drift::<false, true>(run, g, dt, worst)
        }
        if run.bonds.is_none() && run.build.is_some() {
            // SAFETY: the processor has AVX2.
            return unsafe { wide(run, gravity_mps2, dt_s, worst) };
        }
    }
    match (run.bonds.is_some(), run.build.is_some()) {
        (false, true) => kick_drift::<false, true>(run, gravity_mps2, dt_s, worst),
        (false, false) => kick_drift::<false, false>(run, gravity_mps2, dt_s, worst),
        (true, true) => kick_drift::<true, true>(run, gravity_mps2, dt_s, worst),
        (true, false) => kick_drift::<true, false>(run, gravity_mps2, dt_s, worst),
    }
}

#[inline(always)]
fn kick_drift<const BONDS: bool, const BUILD: bool>(
    run: FreeSphereRun,
    g: Vec3,
    dt: f64,
    mut worst: f64,
) -> (f64, bool, f64) {
    let half_dt = 0.5 * dt;
    let n = run.kin.len();
    let (sums, mass, inv_inertia) = (&run.sums[..n], &run.mass[..n], &run.inv_inertia[..n]);
    let applied = run.applied.map(|a| &a[..n]);
    let none: (&[Vec3], &[Vec3]) = (&[], &[]);
    let (bond_f, bond_t) = run.bonds.unwrap_or(none);
    let nothing: (&[Vec3], &[f64]) = (&[], &[]);
    let (at_build, clearance) = run.build.unwrap_or(nothing);
    if BONDS {
        assert!(bond_f.len() >= n && bond_t.len() >= n);
    }
    if BUILD {
        assert!(at_build.len() >= n && clearance.len() >= n);
    }
    let mut bad = false;
    let mut max_move2: f64 = 0.0;
    for (i, k) in run.kin.iter_mut().enumerate() {
        let bond = BONDS.then(|| (&bond_f[i], &bond_t[i]));
        let load = free_sphere_load(applied.map(|a| &a[i]), g, mass[i], &sums[i], bond);
        let rates = (k.inv_mass * half_dt, inv_inertia[i].x * half_dt);
        let (mut v_s, mut w_s) = (k.vel, k.omega);
        half_kick(&mut v_s, &mut w_s, load, rates);
        bad |= nonfinite(&v_s, &w_s);
        half_kick(&mut v_s, &mut w_s, load, rates);
        let p_s = k.pos + v_s * dt;
        max_move2 = max_move2.max((p_s - k.pos).norm_squared());
        (k.pos, k.vel, k.omega) = (p_s, v_s, w_s);
    }
    if bad {
        // Non-finite motion: no bound holds (the caller reports the error).
        max_move2 = f64::INFINITY;
    }
    if BUILD {
        // The trigger waits until the run's largest move is known: the bound may rule it out.
        let bound = run
            .bound
            .map(|b| (b.excess_bound(max_move2.sqrt()), b.skip_below));
        match bound {
            Some((excess, skip_below)) if excess <= skip_below => worst = worst.max(excess),
            _ => {
                for (i, k) in run.kin.iter().enumerate() {
                    worst = past_trigger(
                        worst,
                        (k.pos - at_build[i]).norm_squared(),
                        0.5 * clearance[i],
                    );
                }
            }
        }
    }
    (worst, bad, max_move2)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A zero applied force left out gives the load to the bit (weights without a −0
    /// component, as the caller ensures), and an applied force is added.
    #[test]
    fn zero_applied_force_may_be_left_out() {
        let sum = SphereSum::default();
        for g in [
            Vec3::new(0.0, 0.0, -1.62),
            Vec3::new(3.0, 0.0, 9.81),
            Vec3::zeros(),
        ] {
            for m in [1e-5, 2.5, 7.0e3] {
                let with = free_sphere_load(Some(&Vec3::zeros()), g, m, &sum, None);
                let without = free_sphere_load(None, g, m, &sum, None);
                let bits = |v: Vec3| v.map(f64::to_bits);
                assert_eq!(bits(with.0), bits(without.0), "g {g:?} m {m}");
                assert_eq!(bits(with.1), bits(without.1));
            }
        }
        let pushed = free_sphere_load(
            Some(&Vec3::new(1.0, 0.0, 0.0)),
            Vec3::zeros(),
            2.0,
            &sum,
            None,
        );
        assert_eq!(pushed.0, Vec3::new(1.0, 0.0, 0.0));
    }

    /// The tight loop's rebuild trigger with the travel bound: where the bound lies at or
    /// below `skip_below` it is returned (and it is above the exact excess); where it does
    /// not, the exact maximum comes back, the same bits as without a bound; the largest move
    /// is returned either way, and a non-finite velocity makes it infinite.
    #[test]
    fn trigger_bound_skips_only_what_cannot_trigger() {
        let dt = 1e-3;
        let kin0: Vec<SphereKin> = (0..5)
            .map(|i| SphereKin {
                pos: Vec3::new(0.01 * i as f64, 0.02, 0.03),
                radius: 1e-3,
                vel: Vec3::new(1e-3 * i as f64, -2e-4, 5e-4),
                omega: Vec3::zeros(),
                inv_mass: 1.0,
            })
            .collect();
        let at_build: Vec<Vec3> = kin0
            .iter()
            .map(|k| k.pos - Vec3::new(3e-5, 0.0, 0.0))
            .collect();
        let clearance = vec![2e-4; 5];
        let sums = vec![SphereSum::default(); 5];
        let (ones, ones3) = (vec![1.0; 5], vec![Vec3::repeat(1.0); 5]);
        let go = |kin: &mut Vec<SphereKin>, bound: Option<TriggerBound>| {
            let run = FreeSphereRun {
                kin,
                sums: &sums,
                applied: None,
                mass: &ones,
                inv_inertia: &ones3,
                bonds: None,
                build: Some((&at_build, &clearance)),
                bound,
            };
            kick_drift_free_spheres(run, Vec3::zeros(), dt, f64::NEG_INFINITY)
        };
        let (exact, bad, moved2) = go(&mut kin0.clone(), None);
        assert!(!bad);
        let fastest = 4e-3 * dt; // sphere 4's step along x dominates
        let expected_move2 = (0..5)
            .map(|i| (kin0[i].vel * dt).norm_squared())
            .fold(0.0, f64::max);
        assert!(
            (moved2 - expected_move2).abs() <= 1e-9 * expected_move2,
            "{moved2}"
        );
        assert!(moved2.sqrt() > 0.99 * fastest);
        let bound = |skip_below| TriggerBound {
            travel_m: 3e-5,
            half_skin_m: 1e-4,
            skip_below,
        };
        // Skipped: the bound comes back, above the exact excess.
        let (skipped, _, m2) = go(&mut kin0.clone(), Some(bound(0.0)));
        assert_eq!(skipped, bound(0.0).excess_bound(moved2.sqrt()));
        assert!(skipped >= exact && skipped < 0.0, "{skipped} {exact}");
        assert_eq!(m2, moved2);
        // Not skipped: exactly the plain maximum.
        let (checked, _, _) = go(&mut kin0.clone(), Some(bound(-1.0)));
        assert_eq!(checked.to_bits(), exact.to_bits());
        // A non-finite velocity: no bound, the exact path.
        let mut wild = kin0.clone();
        wild[2].vel.y = f64::NAN;
        let (e, bad, m2) = go(&mut wild, Some(bound(0.0)));
        assert!(bad && m2 == f64::INFINITY && e == f64::INFINITY, "{e} {m2}");
    }

    /// Side by side, each lane turns exactly as the body would alone, also when one lane turns
    /// fast enough to leave the series.
    #[test]
    fn lanes_turn_as_each_body_alone() {
        let q = [
            UnitQuaternion::from_euler_angles(0.3, -1.2, 2.0),
            UnitQuaternion::from_euler_angles(-2.9, 0.4, 0.1),
            UnitQuaternion::identity(),
            UnitQuaternion::from_euler_angles(1.0, 1.0, -0.5),
        ];
        let inv = [
            Vec3::new(1e7, 2e7, 3.5e7),
            Vec3::new(4e6, 4e6, 9e6),
            Vec3::new(1.0, 1.0, 1.0),
            Vec3::new(2e8, 1e8, 5e7),
        ];
        let slow = [
            Vec3::new(1e-6, -2e-6, 3e-7),
            Vec3::new(-5e-6, 1e-6, 2e-6),
            Vec3::zeros(),
            Vec3::new(1e-7, 1e-7, -3e-7),
        ];
        let mut fast = slow;
        fast[1] *= 1e4;
        let h = 7.8e-6;
        for l in [slow, fast] {
            let mut lanes = q;
            free_rotation_lanes(&mut lanes, &l, &inv, h);
            for k in 0..4 {
                let alone = free_rotation(&q[k], &l[k], &inv[k], h);
                assert_eq!(lanes[k].quaternion(), alone.quaternion(), "lane {k}");
            }
        }
        // The fast lane did leave the series: its half-angle is above the threshold.
        let pi = q[1].inverse_transform_vector(&fast[1]);
        let biggest = (0..3)
            .map(|a| (0.5 * pi[a] * inv[1][a] * h).abs())
            .fold(0.0, f64::max);
        assert!(biggest > SERIES_HALF_ANGLE, "{biggest}");
    }

    /// The truncated series agrees with the library's cos and sin to within an ulp.
    #[test]
    fn series_matches_cos_sin() {
        for k in 0..=1000 {
            let h = SERIES_HALF_ANGLE * (k as f64 / 1000.0) * if k % 2 == 0 { 1.0 } else { -1.0 };
            let (c, s) = series_cos_sin(h);
            assert!((c - h.cos()).abs() <= f64::EPSILON, "cos at {h}");
            assert!(
                (s - h.sin()).abs() <= f64::EPSILON * h.abs().max(f64::MIN_POSITIVE),
                "sin at {h}"
            );
        }
    }
}
