//! Between the sphere records and the lanes of the law: a group's kinematics records and
//! histories gathered into lanes (one contact per lane), and the law's results turned back
//! into padded rows `[x, y, z, 0]`, one per contact, which a [`super::SphereSum`] takes with
//! one 4-wide addition per vector.
//!
//! Each has a portable form (column by column, any width, any processor) and an AVX2 form
//! (whole 32-byte rows loaded and transposed in registers) with the same values. The AVX2
//! forms are macros, so that they expand inside the `#[target_feature]` functions of
//! `dispatch` (and of phase 1's scan) and inherit their instruction set.

use crate::dem::Vec3;
use crate::dem::body::SphereKin;
use crate::dem::lanes::{Lanes, V3};

/// A group's records, one per lane, found (and their indices checked) before the gather.
pub(super) struct GroupRefs<'a, const N: usize> {
    /// The owners' kinematics.
    pub(super) owner: [&'a SphereKin; N],
    /// The partners' kinematics.
    pub(super) partner: [&'a SphereKin; N],
    /// The pairs' tangential histories.
    pub(super) xi: [&'a Vec3; N],
}

/// A group gathered into lanes: the owners' kinematics, the partners', the pairs' histories.
pub(super) type Gathered<const N: usize> = (KinLanes<Lanes<N>>, KinLanes<Lanes<N>>, V3<Lanes<N>>);

/// The kinematics of spheres `s` (one per lane), column by column: any width, any processor.
#[inline(always)]
pub(super) fn column_side<const N: usize>(r: &[&SphereKin; N]) -> KinLanes<Lanes<N>> {
    #[inline(always)]
    fn col<const N: usize>(r: &[&SphereKin; N], f: impl Fn(&SphereKin) -> f64) -> Lanes<N> {
        Lanes(std::array::from_fn(|l| f(r[l])))
    }
    KinLanes {
        pos: V3::new(
            col(r, |k| k.pos.x),
            col(r, |k| k.pos.y),
            col(r, |k| k.pos.z),
        ),
        radius: col(r, |k| k.radius),
        vel: V3::new(
            col(r, |k| k.vel.x),
            col(r, |k| k.vel.y),
            col(r, |k| k.vel.z),
        ),
        omega: V3::new(
            col(r, |k| k.omega.x),
            col(r, |k| k.omega.y),
            col(r, |k| k.omega.z),
        ),
        inv_mass: col(r, |k| k.inv_mass),
    }
}

/// Phase 2's gather, column by column: any width, any processor. Lane `l` holds the records
/// `g.owner[l]` and `g.partner[l]` and the history `g.xi[l]`.
#[inline(always)]
pub(super) fn column_gather<const N: usize>(g: &GroupRefs<N>) -> Gathered<N> {
    let c = |c: usize| Lanes::<N>(std::array::from_fn(|l| g.xi[l][c]));
    (
        column_side(&g.owner),
        column_side(&g.partner),
        V3::new(c(0), c(1), c(2)),
    )
}

// The row loads of [`avx2_gather`] and of phase 1 rely on this layout.
#[cfg(target_arch = "x86_64")]
const _: () = {
    use std::mem::{offset_of, size_of};
    assert!(size_of::<SphereKin>() == 88);
    assert!(offset_of!(SphereKin, radius) == 24 && offset_of!(SphereKin, vel) == 32);
    assert!(offset_of!(SphereKin, omega) == 56 && offset_of!(SphereKin, inv_mass) == 80);
    assert!(size_of::<Vec3>() == 24);
};

/// The 4 x 4 transpose of four AVX2 rows of f64 (eight shuffles): element `c` of the result
/// holds element `c` of every row, in row order. A macro so that it expands inside the AVX2
/// functions and closures that use it (it needs their target feature).
#[cfg(target_arch = "x86_64")]
macro_rules! transpose4 {
    ($r0:expr, $r1:expr, $r2:expr, $r3:expr) => {{
        let (t0, t1) = (_mm256_unpacklo_pd($r0, $r1), _mm256_unpackhi_pd($r0, $r1));
        let (t2, t3) = (_mm256_unpacklo_pd($r2, $r3), _mm256_unpackhi_pd($r2, $r3));
        [
            _mm256_permute2f128_pd::<0x20>(t0, t2),
            _mm256_permute2f128_pd::<0x20>(t1, t3),
            _mm256_permute2f128_pd::<0x31>(t0, t2),
            _mm256_permute2f128_pd::<0x31>(t1, t3),
        ]
    }};
}
#[cfg(target_arch = "x86_64")]
pub(super) use transpose4;

/// The kinematics records `$records` (a reference to `$n` of them, 4 or 8) with AVX2, the
/// same values as [`column_side`]: each record is read as three 32-byte rows and transposed in
/// registers (instead of 11 scalar loads and inserts per lane). A macro so that it expands
/// inside the AVX2 functions and closures that use it (it needs their target feature).
#[cfg(target_arch = "x86_64")]
macro_rules! avx2_side {
    ($n:literal, $records:expr) => {{
        use std::arch::x86_64::*;
        let records: &[&SphereKin; $n] = $records;
        /// Groups of four lanes.
        const H: usize = $n / 4;
        // SAFETY: H 4-lane vectors are $n f64 in lane order.
        let join = |c: [__m256d; H]| {
            Lanes::<$n>(unsafe { std::mem::transmute::<[__m256d; H], [f64; $n]>(c) })
        };
        // SphereKin is repr(C): pos (bytes 0-23), radius (24), vel (32-55), omega (56-79),
        // inv_mass (80-87); rows at 0, 32 and 56 cover it without reading past the record.
        let rows = |h: usize, at: usize| {
            let row = |l: usize| {
                let r: *const SphereKin = records[4 * h + l];
                // SAFETY: bytes at..at + 32 lie inside the 88-byte record.
                unsafe { _mm256_loadu_pd(r.cast::<u8>().add(at).cast::<f64>()) }
            };
            transpose4!(row(0), row(1), row(2), row(3))
        };
        let q: [[[__m256d; 4]; 3]; H] =
            std::array::from_fn(|h| [rows(h, 0), rows(h, 32), rows(h, 56)]);
        let c = |r: usize, c: usize| join(std::array::from_fn(|h| q[h][r][c]));
        KinLanes {
            pos: V3::new(c(0, 0), c(0, 1), c(0, 2)),
            radius: c(0, 3),
            vel: V3::new(c(1, 0), c(1, 1), c(1, 2)),
            omega: V3::new(c(2, 0), c(2, 1), c(2, 2)),
            inv_mass: c(2, 3),
        }
    }};
}
#[cfg(target_arch = "x86_64")]
pub(super) use avx2_side;

/// Phase 2's gather with AVX2 for 4 or 8 lanes (`$n`), the same values as [`column_gather`]:
/// both sides by [`avx2_side`], each history's x and y as one 16-byte load. A closure
/// expression, written inside the AVX2 kernels so that it inherits their target feature and
/// is inlined there.
#[cfg(target_arch = "x86_64")]
macro_rules! avx2_gather {
    ($n:literal) => {
        |g: &GroupRefs<$n>| -> Gathered<$n> {
            use std::arch::x86_64::*;
            /// Groups of four lanes.
            const H: usize = $n / 4;
            // SAFETY: H 4-lane vectors are $n f64 in lane order.
            let join = |c: [__m256d; H]| {
                Lanes::<$n>(unsafe { std::mem::transmute::<[__m256d; H], [f64; $n]>(c) })
            };
            // History: x and y of slots l and l + 2 in one register, then interleaved.
            let xy = |l: usize| {
                let (a, b) = (g.xi[l], g.xi[l + 2]);
                // SAFETY: the first 16 bytes of each 24-byte Vec3.
                unsafe { _mm256_loadu2_m128d(b.as_ptr(), a.as_ptr()) }
            };
            let hx: [(__m256d, __m256d); H] = std::array::from_fn(|h| {
                let (a, b) = (xy(4 * h), xy(4 * h + 1));
                (_mm256_unpacklo_pd(a, b), _mm256_unpackhi_pd(a, b))
            });
            let z = Lanes(std::array::from_fn(|l| g.xi[l].z));
            (
                avx2_side!($n, &g.owner),
                avx2_side!($n, &g.partner),
                V3::new(
                    join(std::array::from_fn(|h| hx[h].0)),
                    join(std::array::from_fn(|h| hx[h].1)),
                    z,
                ),
            )
        }
    };
}
#[cfg(target_arch = "x86_64")]
pub(super) use avx2_gather;

/// Phase 2's results for a group: force on the owner, torque on the owner, torque on the
/// partner, updated history, each lane one contact.
pub(super) type Results<const N: usize> = [V3<Lanes<N>>; 4];

/// Each lane's results as padded rows `[x, y, z, 0]` (so that a sum takes a share with one
/// 4-wide addition per vector).
pub(super) type Rows<const N: usize> = [[[f64; 4]; 4]; N];

/// Phase 2's results as rows, column by column (any width, any processor).
#[inline(always)]
pub(super) fn column_rows<const N: usize>(out: &Results<N>) -> Rows<N> {
    std::array::from_fn(|l| out.map(|c| [c.x.0[l], c.y.0[l], c.z.0[l], 0.0]))
}

/// [`column_rows`] with AVX2: four lanes' `x`, `y`, `z` (and a zero) transposed at a time,
/// eight shuffles for four rows. A closure expression like [`avx2_gather`], for the same reason.
#[cfg(target_arch = "x86_64")]
macro_rules! avx2_rows {
    ($n:literal) => {
        |out: &Results<$n>| -> Rows<$n> {
            use std::arch::x86_64::*;
            // The results leave the law through memory: left to itself the compiler folds
            // the transposes into the law and computes its last steps lane by lane, which
            // costs phase 2 many more instructions.
            let out = std::hint::black_box(*out);
            // SAFETY: plain loads of 4 of a lane array's $n f64, and a bit cast of a 4-lane
            // vector to its 4 f64.
            let quarter =
                |c: &Lanes<$n>, h: usize| unsafe { _mm256_loadu_pd(c.0.as_ptr().add(4 * h)) };
            let row = |r: __m256d| unsafe { std::mem::transmute::<__m256d, [f64; 4]>(r) };
            let mut rows = [[[0.0; 4]; 4]; $n];
            for h in 0..$n / 4 {
                for (c, v) in out.iter().enumerate() {
                    let lanes = transpose4!(
                        quarter(&v.x, h),
                        quarter(&v.y, h),
                        quarter(&v.z, h),
                        _mm256_setzero_pd()
                    );
                    for (l, r) in lanes.into_iter().enumerate() {
                        rows[4 * h + l][c] = row(r);
                    }
                }
            }
            rows
        }
    };
}
#[cfg(target_arch = "x86_64")]
pub(super) use avx2_rows;

/// One sphere's kinematics in lane form.
#[derive(Clone, Copy)]
pub(super) struct KinLanes<T> {
    /// Centre, m.
    pub(super) pos: V3<T>,
    /// Radius, m.
    pub(super) radius: T,
    /// Velocity of the centre, m/s.
    pub(super) vel: V3<T>,
    /// Angular velocity of the body, rad/s.
    pub(super) omega: V3<T>,
    /// Inverse mass of the body, 1/kg.
    pub(super) inv_mass: T,
}
