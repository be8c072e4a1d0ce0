//! Phase 1 of the force pass: which listed pairs of a run touch. The test of two spheres is
//! `(dx² + dy²) + dz² < (ra + rb)²` ([`separation`]), the same operations in every variant.
//! The touching pairs' indices are compacted into a list for phase 2 without a
//! data-dependent branch; a pair that came apart forgets its history; only pairs whose state
//! changed write anything. Each partner's record is prefetched [`PREFETCH_AHEAD`] pairs
//! ahead, so that it has arrived when phase 1 and then phase 2 read it.
//!
//! Here is the plain loop (nobody sleeps, nothing is counted), four pairs at a time with AVX2
//! where the processor has it; the loop with sleepers and counters is the pass's own.

use super::dispatch::{Kernel, kernel};
#[cfg(target_arch = "x86_64")]
use super::gather::transpose4;
use crate::dem::Vec3;
use crate::dem::body::SphereKin;

/// How many pairs ahead phase 1 prefetches a partner's kinematics record: far enough for a
/// last-level-cache or memory fetch to arrive when the machine is busy.
pub(super) const PREFETCH_AHEAD: usize = 24;

/// Asks for the cache lines of `v` (a hint; no effect on results).
#[inline(always)]
pub(super) fn prefetch<T>(v: &T) {
    prefetch_at(v as *const T);
}

/// Asks for the cache lines of a `T` at `v`, which need not be valid: a prefetch never
/// faults (a hint; no effect on results).
#[inline(always)]
fn prefetch_at<T>(v: *const T) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
        let p = v.cast::<i8>();
        // SAFETY: a prefetch never faults, whatever the address (wrapping arithmetic only).
        unsafe {
            _mm_prefetch::<_MM_HINT_T0>(p);
            _mm_prefetch::<_MM_HINT_T0>(p.wrapping_add(std::mem::size_of::<T>() - 1));
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = v;
}

/// Phase 1 when nobody sleeps and nothing is counted: which of the run's pairs (`own`, `par`:
/// pairs `first..`) touch, their indices written to `touching`; returns how many. A pair
/// whose state changed updates `touch`, and one that came apart forgets its history (`xis`).
/// The test is `(dx² + dy²) + dz² < (ra + rb)²`, the same operations whichever variant runs.
pub(super) fn scan_plain(
    kin: &[SphereKin],
    partner: &[u32],
    first: usize,
    (own, par): (&[u32], &[u32]),
    (touch, xis): (&mut [u8], &mut [Vec3]),
    touching: &mut [u32],
) -> usize {
    #[cfg(target_arch = "x86_64")]
    if kernel() != Kernel::Portable {
        // SAFETY: every kernel but the portable one was chosen because the processor has
        // AVX2 (AVX-512F processors have it too).
        return unsafe { scan_plain_avx2(kin, partner, first, (own, par), (touch, xis), touching) };
    }
    scan_plain_scalar(
        kin,
        partner,
        first,
        0,
        (own, par),
        (touch, xis),
        touching,
        0,
    )
}

/// Phase 1's test of two spheres: the squared distance of their centres,
/// `(dx² + dy²) + dz²`, and the sum of their radii.
#[inline(always)]
pub(super) fn separation(a: &SphereKin, b: &SphereKin) -> (f64, f64) {
    let (dx, dy, dz) = (a.pos.x - b.pos.x, a.pos.y - b.pos.y, a.pos.z - b.pos.z);
    (dx * dx + dy * dy + dz * dz, a.radius + b.radius)
}

/// [`scan_plain`] one pair at a time, from pair `from` of the run on, `count` already found.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn scan_plain_scalar(
    kin: &[SphereKin],
    partner: &[u32],
    first: usize,
    from: usize,
    (own, par): (&[u32], &[u32]),
    (touch, xis): (&mut [u8], &mut [Vec3]),
    touching: &mut [u32],
    mut count: usize,
) -> usize {
    for m in from..own.len() {
        if let Some(&p) = partner.get(first + m + PREFETCH_AHEAD) {
            prefetch(&kin[p as usize]);
        }
        let (dist2, rsum) = separation(&kin[own[m] as usize], &kin[par[m] as usize]);
        let hit = dist2 < rsum * rsum;
        touching[count] = (first + m) as u32;
        count += hit as usize;
        if hit as u8 != touch[m] {
            touch[m] = hit as u8;
            if !hit {
                xis[m] = Vec3::zeros();
            }
        }
    }
    count
}

/// [`scan_plain`] four pairs at a time: a sphere's centre and radius are one 32-byte load from
/// its record, the four squared differences are transposed into components and summed in the
/// scalar order, and the hits' indices are packed with one byte shuffle.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn scan_plain_avx2(
    kin: &[SphereKin],
    partner: &[u32],
    first: usize,
    (own, par): (&[u32], &[u32]),
    (touch, xis): (&mut [u8], &mut [Vec3]),
    touching: &mut [u32],
) -> usize {
    use std::arch::x86_64::*;
    // Bytes 0/1 of the four touching flags for each 4-bit hit mask.
    const SPREAD: [u32; 16] = {
        let mut t = [0u32; 16];
        let mut m = 0;
        while m < 16 {
            let mut l = 0;
            while l < 4 {
                t[m] |= (((m >> l) & 1) as u32) << (8 * l);
                l += 1;
            }
            m += 1;
        }
        t
    };
    let load = |k: &SphereKin| {
        // SAFETY: pos and radius are the record's first 32 bytes (repr(C), asserted in `gather`).
        unsafe { _mm256_loadu_pd((k as *const SphereKin).cast::<f64>()) }
    };
    // Flips the radius's sign, so that a − b' = (dx, dy, dz, ra + rb).
    let flip = _mm256_set_pd(-0.0, 0.0, 0.0, 0.0);
    // For each 4-bit hit mask, the byte shuffle that packs the hit lanes' indices to the front.
    const COMPRESS: [[u8; 16]; 16] = {
        let mut t = [[0x80u8; 16]; 16];
        let mut m = 0;
        while m < 16 {
            let (mut l, mut at) = (0, 0);
            while l < 4 {
                if (m >> l) & 1 != 0 {
                    let mut b = 0;
                    while b < 4 {
                        t[m][4 * at + b] = (4 * l + b) as u8;
                        b += 1;
                    }
                    at += 1;
                }
                l += 1;
            }
            m += 1;
        }
        t
    };
    let n = own.len().min(par.len()).min(touch.len()).min(xis.len());
    // Every sphere of the run's pairs, checked once (one pass over the indices, which
    // vectorises), so that the loads below need no check of their own.
    let (own, par) = (&own[..n], &par[..n]);
    let largest = own.iter().chain(par).fold(0u32, |a, &b| a.max(b));
    assert!(
        n == 0 || (largest as usize) < kin.len(),
        "a listed pair names sphere {largest} of {}",
        kin.len()
    );
    let mut count = 0usize;
    let mut m = 0usize;
    let step = _mm_set_epi32(3, 2, 1, 0);
    while m + 4 <= n && m + 4 <= touching.len() {
        if let Some(ahead) = partner.get(first + m + PREFETCH_AHEAD..first + m + PREFETCH_AHEAD + 4)
        {
            for &p in ahead {
                // A prefetch never faults: the address needs no check.
                prefetch_at(kin.as_ptr().wrapping_add(p as usize));
            }
        }
        let (o4, p4) = (&own[m..m + 4], &par[m..m + 4]);
        let sq = |l: usize| {
            // SAFETY: every index of `own` and `par` is below kin.len(), checked above.
            let (a, b) = unsafe {
                (
                    kin.get_unchecked(o4[l] as usize),
                    kin.get_unchecked(p4[l] as usize),
                )
            };
            let a = load(a);
            let b = _mm256_xor_pd(load(b), flip);
            let d = _mm256_sub_pd(a, b);
            _mm256_mul_pd(d, d)
        };
        let (s0, s1, s2, s3) = (sq(0), sq(1), sq(2), sq(3));
        let [x, y, z, w] = transpose4!(s0, s1, s2, s3);
        let dist2 = _mm256_add_pd(_mm256_add_pd(x, y), z);
        let bits = _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_GT_OQ>(w, dist2)) as usize & 15;
        // The hit pairs' indices, packed to the front of four slots at `count` (the slots
        // after the hits are overwritten by the next four).
        let index = _mm_add_epi32(_mm_set1_epi32((first + m) as i32), step);
        // SAFETY: COMPRESS[bits] is 16 bytes; count + 4 <= m + 4 <= touching.len().
        unsafe {
            let packed = _mm_shuffle_epi8(index, _mm_loadu_si128(COMPRESS[bits].as_ptr().cast()));
            _mm_storeu_si128(touching.as_mut_ptr().add(count).cast(), packed);
        }
        count += bits.count_ones() as usize;
        let t4: &mut [u8; 4] = (&mut touch[m..m + 4]).try_into().expect("four flags");
        if u32::from_le_bytes(*t4) != SPREAD[bits] {
            for l in 0..4 {
                let hit = (bits >> l) & 1 != 0;
                if hit as u8 != t4[l] {
                    t4[l] = hit as u8;
                    if !hit {
                        xis[m + l] = Vec3::zeros();
                    }
                }
            }
        }
        m += 4;
    }
    scan_plain_scalar(
        kin,
        partner,
        first,
        m,
        (own, par),
        (touch, xis),
        touching,
        count,
    )
}

#[cfg(test)]
mod tests {
    use super::super::test_support::scan_case;
    use super::*;

    /// Phase 1 four pairs at a time (AVX2) against one pair at a time: the same touching
    /// list, flags and forgotten histories, for run lengths that leave every tail length,
    /// starting from flags and histories that are stale for some pairs.
    #[test]
    fn vector_scan_matches_scalar() {
        #[cfg(target_arch = "x86_64")]
        {
            if !std::arch::is_x86_feature_detected!("avx2") {
                eprintln!("no AVX2 here: only the scalar phase 1 exists to test");
                return;
            }
            for len in [0, 1, 3, 4, 5, 8, 37, 256] {
                let (kin, owner, partner) = scan_case(len as u64, len);
                let run = |vector: bool| {
                    let mut touch: Vec<u8> = (0..len).map(|k| (k % 3 == 0) as u8).collect();
                    let mut xis: Vec<Vec3> = (0..len).map(|k| Vec3::repeat(k as f64)).collect();
                    let mut touching = vec![u32::MAX; len + 4];
                    let part = (&owner[..], &partner[..]);
                    let state = (&mut touch[..], &mut xis[..]);
                    let count = if vector {
                        // SAFETY: the processor has AVX2 (checked above).
                        unsafe { scan_plain_avx2(&kin, &partner, 0, part, state, &mut touching) }
                    } else {
                        scan_plain_scalar(&kin, &partner, 0, 0, part, state, &mut touching, 0)
                    };
                    touching.truncate(count);
                    (touching, touch, xis)
                };
                let scalar = run(false);
                let hits = scalar.0.len();
                assert_eq!(run(true), scalar, "{len} pairs");
                if len >= 37 {
                    assert!(hits > 0 && hits < len, "{hits} of {len} pairs touch");
                }
            }
        }
    }

    /// A listed pair that names a sphere past the end of the kinematics is refused with a
    /// panic before any load (the vector loads of phase 1 rely on that check; the scalar loop
    /// has its own bounds checks).
    #[test]
    fn scan_refuses_a_sphere_past_the_end() {
        let (kin, owner, mut partner) = scan_case(3, 9);
        partner[6] = kin.len() as u32;
        let refused = std::panic::catch_unwind(|| {
            let (mut touch, mut xis) = (vec![0u8; 9], vec![Vec3::zeros(); 9]);
            let mut touching = vec![0u32; 13];
            let part = (&owner[..], &partner[..]);
            scan_plain(
                &kin,
                &partner,
                0,
                part,
                (&mut touch, &mut xis),
                &mut touching,
            );
        });
        let message = refused.expect_err("the bad pair was used");
        if kernel() != Kernel::Portable {
            assert_eq!(
                message.downcast_ref::<String>().map(String::as_str),
                Some("a listed pair names sphere 64 of 64")
            );
        }
    }
}
