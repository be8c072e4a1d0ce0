//! The force pass: the contact law ([`super::contact::spring_dashpot`]) over every listed pair
//! and sphere–wall pair, summed into per-sphere force and torque (about the sphere's centre).
//!
//! Spheres are processed in fixed blocks of about [`block_spheres`] consecutive indices (never
//! splitting a body), one rayon task per block. Inside a block the owner adds its share and,
//! when the partner lies in the same block, the partner's share directly (sequentially, in list
//! order); a partner in another block gets its share through the block's cross buffer (sorted
//! by target sphere), which the target block applies in source-block order before it integrates
//! ([`CrossView::apply`]). The order of every sum therefore depends on the block layout
//! alone, never on the thread count, and no per-pair force needs to be stored or gathered again.
//! (Spheres are sorted along a Morton curve, so most partners share their owner's block.)
//!
//! The contact point is the middle of the overlap along the line of centres,
//! `c = x_a − n·(r_a − δ/2)`; the relative velocity is that of the two bodies' material points
//! at `c`: `vel + omega × (c − pos)` of each sphere.

use super::Vec3;
use super::body::SphereKin;
use super::contact::{LawParams, NormalDashpot, spring_dashpot, sqrt_effective_mass};
use super::lanes::{Lanes, Real, V3};
use super::material::{MaterialId, MaterialTable, PairParams};
use super::neighbor::{ContactLists, WallSlot};
use super::parallel::{SharedMut, Team};
use super::wall::Wall;

/// Spheres per block of the force pass in a world of `spheres` spheres: an eighth of them,
/// from 1 024 to 4 096. The layout fixes the summation order (see the module docs), so it
/// depends on the sphere count alone, never on the thread count. Larger blocks send fewer
/// shares across blocks (benchmark at 50 000 spheres and 2 threads, alternated, medians of 9:
/// 2.47e7 sphere-steps/s with 4 096-sphere blocks against 2.31e7 with 1 024); up to 32 768
/// spheres there are at least eight blocks, so that two threads stay balanced.
pub fn block_spheres(spheres: usize) -> usize {
    (spheres / 8).clamp(1024, 4096)
}

/// Pairs per run of the two phases of a block (see [`contact_pass`]): small enough that a
/// run's partners stay in the first-level cache between the phases.
const PAIR_RUN: usize = 256;

/// How many pairs ahead phase 1 prefetches a partner's kinematics record: far enough for a
/// last-level-cache or memory fetch to arrive when the machine is busy (50 000 × 2, 1 000 steps,
/// slow spells, alternated in both orders, 10 rounds: median 1.39e7 sphere-steps/s with 24
/// against 1.30e7 with 12; in a calm spell, ABBA, 5 rounds: 2.70e7 against 2.54e7).
const PREFETCH_AHEAD: usize = 24;

/// Asks for the cache lines of `v` (a hint; no effect on results).
#[inline(always)]
fn prefetch<T>(v: &T) {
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

/// Read-only state of a force pass.
pub struct ForceInput<'a> {
    /// Kinematics of every sphere.
    pub kin: &'a [SphereKin],
    /// Material of each sphere.
    pub material: &'a [MaterialId],
    /// Materials.
    pub materials: &'a MaterialTable,
    /// Walls.
    pub walls: &'a [Wall],
    /// Increment of the tangential displacement per unit slip velocity (the time step, or 0
    /// for a set-up pass that must not advance history), s.
    pub dt_s: f64,
    /// Normal dashpot variant.
    pub law: NormalDashpot,
    /// 1 per sphere of a sleeping body.
    pub asleep: &'a [u8],
    /// Whether any sphere sleeps (else phase 1 runs its plain loop).
    pub any_asleep: bool,
    /// Start of each block's bodies in the awake list (a block without awake bodies, pairs or
    /// wall contacts is skipped).
    pub awake_block: &'a [u32],
    /// Wake thresholds, when sleeping is on.
    pub wake: Option<super::activity::SleepParams>,
    /// When given, every sphere's count of touching contacts (spheres and walls) is added up
    /// here (order-free, so atomics keep it exact).
    pub contact_count: Option<&'a [std::sync::atomic::AtomicU32]>,
}

/// A partner's share of a contact force whose partner lies in another block.
#[derive(Clone, Copy, Debug, Default)]
struct CrossEntry {
    sphere: u32,
    force: Vec3,
    torque: Vec3,
}

/// Reusable per-block buffers.
#[derive(Clone, Debug, Default)]
struct BlockScratch {
    /// Cross shares in pass order.
    cross: Vec<CrossEntry>,
    /// The same, grouped by target block (pass order kept within a group).
    grouped: Vec<CrossEntry>,
    /// (target block, first entry in `grouped`), ascending by block, plus an end marker.
    groups: Vec<(u32, u32)>,
    touching: Vec<u32>,
    /// The block's touching wall contacts of this pass, in slot order.
    wall_touch: Vec<WallTouch>,
    /// Sleeping spheres this block's awake spheres struck hard enough to wake.
    wake: Vec<u32>,
}

impl BlockScratch {
    /// Groups the cross shares by target block: a counting sort over the few blocks a block's
    /// partners lie in, keeping pass order within each group.
    fn group_cross(&mut self, block_of: impl Fn(u32) -> u32) {
        self.groups.clear();
        for e in &self.cross {
            let t = block_of(e.sphere);
            match self.groups.iter_mut().find(|g| g.0 == t) {
                Some(g) => g.1 += 1,
                None => self.groups.push((t, 1)),
            }
        }
        self.groups.sort_unstable_by_key(|g| g.0);
        let mut acc = 0u32;
        for g in self.groups.iter_mut() {
            let c = g.1;
            g.1 = acc;
            acc += c;
        }
        self.grouped.clear();
        self.grouped.resize(self.cross.len(), CrossEntry::default());
        for e in &self.cross {
            let t = block_of(e.sphere);
            let g = self.groups.iter_mut().find(|g| g.0 == t).unwrap();
            self.grouped[g.1 as usize] = *e;
            g.1 += 1;
        }
        // Turn the running ends back into starts.
        let mut start = 0u32;
        for g in self.groups.iter_mut() {
            std::mem::swap(&mut g.1, &mut start);
        }
        self.groups.push((u32::MAX, start));
    }
}

/// A touching sphere–wall contact found by the wall pass's first phase.
#[derive(Clone, Copy, Debug)]
struct WallTouch {
    /// Index of the contact among the block's wall slots.
    slot: u32,
    /// Unit normal from the wall towards the sphere.
    normal: Vec3,
    /// m.
    overlap_m: f64,
}

/// One sphere's totals of contact forces (N) and of their torques about its centre (N·m), in
/// one 64-byte line: x, y, z and a zero pad each, so that a contact's share is added with one
/// 4-wide addition per vector (the pad adds zeros; x, y, z get the same additions as three
/// scalar ones).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C, align(64))]
pub struct SphereSum {
    force: [f64; 4],
    torque: [f64; 4],
}

impl SphereSum {
    /// Total contact force, N.
    #[inline(always)]
    pub fn force(&self) -> Vec3 {
        Vec3::new(self.force[0], self.force[1], self.force[2])
    }

    /// Total torque about the sphere centre, N·m.
    #[inline(always)]
    pub fn torque(&self) -> Vec3 {
        Vec3::new(self.torque[0], self.torque[1], self.torque[2])
    }

    /// Adds a share given as padded rows (`[x, y, z, 0]`).
    #[inline(always)]
    fn add_rows(&mut self, force: &[f64; 4], torque: &[f64; 4]) {
        for c in 0..4 {
            self.force[c] += force[c];
            self.torque[c] += torque[c];
        }
    }

    /// Subtracts a share given as padded rows.
    #[inline(always)]
    fn sub_rows(&mut self, force: &[f64; 4], torque: &[f64; 4]) {
        for c in 0..4 {
            self.force[c] -= force[c];
            self.torque[c] -= torque[c];
        }
    }

    /// Adds a share.
    #[inline(always)]
    fn add(&mut self, force: &Vec3, torque: &Vec3) {
        self.add_rows(&pad(force), &pad(torque));
    }
}

/// `[x, y, z, 0]`.
#[inline(always)]
fn pad(v: &Vec3) -> [f64; 4] {
    [v.x, v.y, v.z, 0.0]
}

/// Per-sphere totals of contact forces and of their torques about the sphere centre, plus the
/// reusable per-block buffers.
#[derive(Clone, Debug, Default)]
pub struct SphereSums {
    /// Per sphere.
    pub sums: Vec<SphereSum>,
    blocks: Vec<BlockScratch>,
    /// First sphere of each block (len = blocks + 1).
    pub block_start: Vec<u32>,
    /// First body of each block (len = blocks + 1).
    pub block_body_start: Vec<u32>,
    /// For each target block, where its cross shares lie: `incoming[incoming_start[t] ..
    /// incoming_start[t + 1]]` = (source block, first, end) in `grouped`, by source block.
    incoming_start: Vec<u32>,
    incoming: Vec<(u32, u32, u32)>,
}

impl SphereSums {
    /// Partner shares that crossed a block boundary in the last pass.
    pub fn cross_entries(&self) -> usize {
        self.blocks.iter().map(|b| b.cross.len()).sum()
    }

    /// Indexes the cross shares of the last pass by target block (a counting sort over the
    /// few groups each block has), so that a block finds its shares without visiting every
    /// other block's buffers.
    fn index_cross(&mut self) {
        let nb = self.block_count();
        self.incoming_start.clear();
        self.incoming_start.resize(nb + 2, 0);
        for b in &self.blocks {
            for w in b.groups.windows(2) {
                self.incoming_start[w[0].0 as usize + 2] += 1;
            }
        }
        for t in 2..nb + 2 {
            self.incoming_start[t] += self.incoming_start[t - 1];
        }
        let total = self.incoming_start[nb + 1] as usize;
        self.incoming.clear();
        self.incoming.resize(total, (0, 0, 0));
        for (src, b) in self.blocks.iter().enumerate() {
            for w in b.groups.windows(2) {
                let slot = &mut self.incoming_start[w[0].0 as usize + 1];
                self.incoming[*slot as usize] = (src as u32, w[0].1, w[1].1);
                *slot += 1;
            }
        }
        // Now incoming_start[t] is the start of target t's shares, incoming_start[t + 1] its end.
    }

    /// Splits bodies into blocks of about [`block_spheres`] spheres; `sphere_start` is the
    /// bodies' first-sphere table.
    pub fn set_blocks(&mut self, sphere_start: &[u32]) {
        let block = block_spheres(sphere_start.last().map_or(0, |&n| n as usize)) as u32;
        self.block_start.clear();
        self.block_body_start.clear();
        self.block_start.push(0);
        self.block_body_start.push(0);
        let nb = sphere_start.len().saturating_sub(1);
        for b in 0..nb {
            if sphere_start[b + 1] - *self.block_start.last().unwrap() >= block || b + 1 == nb {
                self.block_start.push(sphere_start[b + 1]);
                self.block_body_start.push(b as u32 + 1);
            }
        }
        self.blocks
            .resize_with(self.block_count(), BlockScratch::default);
        for blk in &mut self.blocks {
            blk.cross.clear();
            blk.groups.clear();
        }
        self.incoming_start.clear();
        self.incoming.clear();
    }

    /// Number of blocks.
    pub fn block_count(&self) -> usize {
        self.block_start.len().saturating_sub(1)
    }

    /// The bodies (indices, ascending, unique) of the sleeping spheres the last pass found
    /// struck; clears the requests.
    pub fn take_wake_requests(&mut self, sphere_body: &[u32]) -> Vec<u32> {
        let mut out: Vec<u32> = Vec::new();
        for b in &mut self.blocks {
            out.extend(b.wake.drain(..).map(|s| sphere_body[s as usize]));
        }
        out.sort_unstable();
        out.dedup();
        out
    }

    /// The per-sphere sums (mutable) and a view of the cross buffers, for the body pass.
    pub fn split(&mut self) -> (&mut [SphereSum], CrossView<'_>) {
        (
            &mut self.sums,
            CrossView {
                blocks: &self.blocks,
                block_start: &self.block_start,
                block_body_start: &self.block_body_start,
                incoming_start: &self.incoming_start,
                incoming: &self.incoming,
            },
        )
    }
}

/// Read access to the cross-block shares of the last force pass.
pub struct CrossView<'a> {
    blocks: &'a [BlockScratch],
    block_start: &'a [u32],
    block_body_start: &'a [u32],
    incoming_start: &'a [u32],
    incoming: &'a [(u32, u32, u32)],
}

impl CrossView<'_> {
    /// Number of blocks.
    pub fn block_count(&self) -> usize {
        self.block_start.len().saturating_sub(1)
    }

    /// Spheres of block `t`.
    pub fn spheres(&self, t: usize) -> std::ops::Range<usize> {
        self.block_start[t] as usize..self.block_start[t + 1] as usize
    }

    /// Bodies of block `t`.
    pub fn bodies(&self, t: usize) -> std::ops::Range<usize> {
        self.block_body_start[t] as usize..self.block_body_start[t + 1] as usize
    }

    /// Adds the shares other blocks computed for the spheres of block `t` to that block's sums
    /// (`sums`: the block's slice), in source-block order.
    pub fn apply(&self, t: usize, sums: &mut [SphereSum]) {
        let lo = self.block_start[t];
        let Some(range) = self.incoming_start.get(t..t + 2) else {
            return;
        };
        for &(src, first, end) in &self.incoming[range[0] as usize..range[1] as usize] {
            for e in &self.blocks[src as usize].grouped[first as usize..end as usize] {
                sums[(e.sphere - lo) as usize].add(&e.force, &e.torque);
            }
        }
    }
}

/// A group's records, one per lane, found (and their indices checked) before the gather.
struct GroupRefs<'a, const N: usize> {
    owner: [&'a SphereKin; N],
    partner: [&'a SphereKin; N],
    xi: [&'a Vec3; N],
}

/// A group gathered into lanes: the owners' kinematics, the partners', the pairs' histories.
type Gathered<const N: usize> = (KinLanes<Lanes<N>>, KinLanes<Lanes<N>>, V3<Lanes<N>>);

/// The kinematics of spheres `s` (one per lane), column by column: any width, any processor.
#[inline(always)]
fn column_side<const N: usize>(r: &[&SphereKin; N]) -> KinLanes<Lanes<N>> {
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
fn column_gather<const N: usize>(g: &GroupRefs<N>) -> Gathered<N> {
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

/// Phase 2's results for a group: force on the owner, torque on the owner, torque on the
/// partner, updated history, each lane one contact.
type Results<const N: usize> = [V3<Lanes<N>>; 4];

/// Each lane's results as padded rows `[x, y, z, 0]` (so that a sum takes a share with one
/// 4-wide addition per vector).
type Rows<const N: usize> = [[[f64; 4]; 4]; N];

/// Phase 2's results as rows, column by column (any width, any processor).
#[inline(always)]
fn column_rows<const N: usize>(out: &Results<N>) -> Rows<N> {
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
            // the transposes into the law and computes its last steps lane by lane (measured:
            // 40 % more instructions in phase 2).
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

/// One sphere's kinematics in lane form.
#[derive(Clone, Copy)]
struct KinLanes<T> {
    pos: V3<T>,
    radius: T,
    vel: V3<T>,
    omega: V3<T>,
    inv_mass: T,
}

/// A material pair's parameters in lane form (one value per lane): what the law needs
/// before the contact's effective mass sets its dashpots.
#[derive(Clone, Copy)]
struct PairLanes<T> {
    kn: T,
    ks: T,
    mu: T,
    /// `2·β·sqrt(k)`, normal and tangential: the dashpots are these times `sqrt(m_eff)`.
    cn_coef: T,
    cs_coef: T,
    /// `−1/ks`.
    neg_inv_ks: T,
}

impl<T: Real> PairLanes<T> {
    /// The law's parameters for a contact of effective mass `m_eff` (given as its square root).
    #[inline(always)]
    fn law(&self, sqrt_m_eff: T) -> LawParams<T> {
        LawParams {
            kn: self.kn,
            ks: self.ks,
            mu: self.mu,
            cn: self.cn_coef * sqrt_m_eff,
            cs: self.cs_coef * sqrt_m_eff,
            neg_inv_ks: self.neg_inv_ks,
        }
    }
}

/// Geometry and law of sphere–sphere contacts, for one contact or a group of lanes at a time:
/// force on `a`, torques on `a` and `b` about their centres, updated history.
#[inline(always)]
fn sphere_pair<T: Real>(
    a: &KinLanes<T>,
    b: &KinLanes<T>,
    xi: V3<T>,
    pair: &PairLanes<T>,
    dt: T,
    law: NormalDashpot,
) -> [V3<T>; 4] {
    let zero = T::splat(0.0);
    let d = a.pos - b.pos;
    let dist2 = d.dot(d);
    let dist = dist2.sqrt();
    let apart = dist2.gt(zero);
    let inv = T::splat(1.0) / T::select(apart, dist, T::splat(1.0));
    let n = V3::select(apart, d.scale(inv), V3::new(zero, zero, T::splat(1.0)));
    let overlap = a.radius + b.radius - dist;
    let arm_a = n.scale(-(a.radius - T::splat(0.5) * overlap));
    // Arm of the contact point from the partner's centre.
    let arm_b = arm_a + d;
    let v_rel = (a.vel + a.omega.cross(arm_a)) - (b.vel + b.omega.cross(arm_b));
    // Dashpots from the effective mass: c = 2·β·sqrt(k)·sqrt(m_eff).
    let p = pair.law(sqrt_effective_mass(a.inv_mass + b.inv_mass));
    let (f, xi_new) = spring_dashpot(n, overlap, v_rel, xi, &p, dt, law);
    [f, arm_a.cross(f), arm_b.cross(f), xi_new]
}

/// The parameters of the material pairs `params` (one per lane) in lane form.
#[inline(always)]
fn pair_lanes<const N: usize>(params: &[PairParams; N]) -> PairLanes<Lanes<N>> {
    let lanes = |c: fn(&PairParams) -> f64| Lanes(std::array::from_fn(|l| c(&params[l])));
    PairLanes {
        kn: lanes(|p| p.kn),
        ks: lanes(|p| p.ks),
        mu: lanes(|p| p.mu),
        cn_coef: lanes(|p| p.normal_dashpot_coef),
        cs_coef: lanes(|p| p.tangential_dashpot_coef),
        neg_inv_ks: lanes(|p| p.neg_inv_ks),
    }
}

/// The one material pair's parameters in lane form when a world has a single material (the
/// common case), computed once per pass rather than once per group.
fn uniform_pair_lanes<const N: usize>(materials: &MaterialTable) -> Option<PairLanes<Lanes<N>>> {
    (materials.len() == 1).then(|| pair_lanes(&[*materials.pair(0, 0); N]))
}

/// `items` in groups of `N`, each with how many of its items are real: the full groups, then
/// a short one padded with copies of its last item (whose results the caller drops). One
/// loop body serves both, so that it is compiled once, inside the caller's instruction set.
#[inline(always)]
fn padded_groups<T: Copy, const N: usize>(items: &[T]) -> impl Iterator<Item = ([T; N], usize)> {
    let full = items.chunks_exact(N);
    let rest = full.remainder();
    let short = rest.last().map(|&last| {
        let group: [T; N] = std::array::from_fn(|l| rest.get(l).copied().unwrap_or(last));
        (group, rest.len())
    });
    full.map(|g| (<[T; N]>::try_from(g).expect("a chunk of N"), N))
        .chain(short)
}

/// Phase 2 of a block: the law on the touching pairs, `N` at a time; results are applied in
/// pair order, so the sums are the same as one at a time.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn touching_pairs_lanes<const N: usize>(
    touching: &[u32],
    owner: &[u32],
    partner: &[u32],
    xis: &mut [Vec3],
    ps: usize,
    (lo, hi): (usize, usize),
    sums: &mut [SphereSum],
    cross: &mut Vec<CrossEntry>,
    inp: &ForceInput,
    gather: impl Fn(&GroupRefs<N>) -> Gathered<N>,
    rows: impl Fn(&Results<N>) -> Rows<N>,
) {
    if touching.is_empty() {
        return;
    }
    let kin = inp.kin;
    assert!(owner.len() == partner.len() && hi - lo <= sums.len());
    let uniform = uniform_pair_lanes::<N>(inp.materials);
    // Every index is checked here, before the groups, by folds over the run's arrays (which
    // vectorise): the touching pairs lie in the block's arrays, and every listed pair from
    // the least touching one to the greatest has its owner in the block and its partner in
    // `kin`. The groups below then load and store without checks of their own (measured: a
    // tenth of phase 2's instructions were the checks of each lane's indices).
    let pairs = owner.len().min(ps + xis.len());
    let (least, most) = touching
        .iter()
        .fold((u32::MAX, 0u32), |(a, b), &k| (a.min(k), b.max(k)));
    assert!(
        least as usize >= ps && (most as usize) < pairs,
        "a touching pair's index lies outside the block's arrays"
    );
    let span = least as usize..most as usize + 1;
    let (own_least, own_most, par_most) = owner[span.clone()]
        .iter()
        .zip(&partner[span])
        .fold((u32::MAX, 0u32, 0u32), |(a, b, c), (&i, &j)| {
            (a.min(i), b.max(i), c.max(j))
        });
    assert!(
        own_least as usize >= lo
            && (own_most as usize) < hi.min(kin.len())
            && (par_most as usize) < kin.len(),
        "a touching pair's index lies outside the block's arrays"
    );
    for (ks, len) in padded_groups::<_, N>(touching) {
        // SAFETY (every unchecked access of the group): each k is a touching pair, so
        // ps <= k < pairs <= owner.len() = partner.len() and k - ps < xis.len(); its owner i
        // satisfies lo <= i < hi <= lo + sums.len() and i < kin.len(), its partner j < kin.len():
        // all checked above.
        let idx: [(usize, usize, usize); N] = std::array::from_fn(|l| {
            let k = ks[l] as usize;
            let (i, j) = unsafe { (*owner.get_unchecked(k), *partner.get_unchecked(k)) };
            (i as usize, j as usize, k - ps)
        });
        let refs = unsafe {
            GroupRefs {
                owner: std::array::from_fn(|l| kin.get_unchecked(idx[l].0)),
                partner: std::array::from_fn(|l| kin.get_unchecked(idx[l].1)),
                xi: std::array::from_fn(|l| xis.get_unchecked(idx[l].2)),
            }
        };
        // Gather the group into lanes (`gather`: column by column, or whole rows transposed
        // with AVX2).
        let (a, b, xi) = gather(&refs);
        let pair = uniform.unwrap_or_else(|| {
            pair_lanes(&std::array::from_fn(|l| {
                *inp.materials
                    .pair(inp.material[idx[l].0], inp.material[idx[l].1])
            }))
        });
        let out = sphere_pair(&a, &b, xi, &pair, Lanes::splat(inp.dt_s), inp.law);
        // One contact after the other: force and torque on the owner, on the partner (or its
        // cross share), the history.
        let lane_rows = rows(&out);
        for (&(i, j, k), [f, ta, tb, xn]) in idx.iter().zip(&lane_rows).take(len) {
            unsafe {
                *xis.get_unchecked_mut(k) = Vec3::new(xn[0], xn[1], xn[2]);
                sums.get_unchecked_mut(i - lo).add_rows(f, ta);
            }
            if (lo..hi).contains(&j) {
                // SAFETY: lo <= j < hi <= lo + sums.len().
                unsafe { sums.get_unchecked_mut(j - lo).sub_rows(f, tb) };
            } else {
                cross.push(CrossEntry {
                    sphere: j as u32,
                    force: -Vec3::new(f[0], f[1], f[2]),
                    torque: -Vec3::new(tb[0], tb[1], tb[2]),
                });
            }
        }
    }
}

/// The law on a block's touching wall contacts, `N` at a time, applied in slot order (so the
/// sums are the same as one at a time): each slot's force and history, the sphere's force and
/// torque (`bs`: the block's sums, from sphere `lo`). `side` gathers the spheres' kinematics
/// and `rows` turns the results into rows, as for the pairs.
#[inline(always)]
fn wall_contacts_lanes<const N: usize>(
    touch: &[WallTouch],
    slots: &mut [WallSlot],
    lo: usize,
    bs: &mut [SphereSum],
    inp: &ForceInput,
    side: impl Fn(&[&SphereKin; N]) -> KinLanes<Lanes<N>>,
    rows: impl Fn(&Results<N>) -> Rows<N>,
) {
    if touch.is_empty() {
        return;
    }
    let kin = inp.kin;
    // Every index is checked here, in one plain loop, so that the groups below load and store
    // without checks: each touching contact's slot, and that slot's sphere (in the block and
    // in `kin`) and wall.
    let (slots_exist, least_sphere, most_sphere, most_wall) =
        touch
            .iter()
            .fold(
                (true, u32::MAX, 0u32, 0u32),
                |(ok, a, b, c), t| match slots.get(t.slot as usize) {
                    Some(s) => (ok, a.min(s.sphere), b.max(s.sphere), c.max(s.wall)),
                    None => (false, a, b, c),
                },
            );
    assert!(
        slots_exist
            && least_sphere as usize >= lo
            && (most_sphere as usize) < (lo + bs.len()).min(kin.len())
            && (most_wall as usize) < inp.walls.len(),
        "a wall contact's index lies outside the block's arrays"
    );
    let uniform = uniform_pair_lanes::<N>(inp.materials);
    // Most walls stand still (a floor, a container): then no lane's wall velocity is gathered.
    let walls_still = inp
        .walls
        .iter()
        .all(|w| w.velocity_mps.iter().all(|c| c.to_bits() == 0));
    for (group, len) in padded_groups::<_, N>(touch) {
        // SAFETY (every unchecked access of the group): slots, spheres and walls checked above.
        let slot: [&WallSlot; N] =
            std::array::from_fn(|l| unsafe { slots.get_unchecked(group[l].slot as usize) });
        let sphere: [usize; N] = std::array::from_fn(|l| slot[l].sphere as usize);
        let wall: [&Wall; N] =
            std::array::from_fn(|l| unsafe { inp.walls.get_unchecked(slot[l].wall as usize) });
        macro_rules! lanes {
            ($l:ident => $e:expr) => {
                Lanes::<N>(std::array::from_fn(|$l| $e))
            };
        }
        let n = V3::new(
            lanes!(l => group[l].normal.x),
            lanes!(l => group[l].normal.y),
            lanes!(l => group[l].normal.z),
        );
        let overlap = lanes!(l => group[l].overlap_m);
        let k = side(&std::array::from_fn(|l| unsafe {
            kin.get_unchecked(sphere[l])
        }));
        let wall_vel = if walls_still {
            V3::new(Lanes::splat(0.0), Lanes::splat(0.0), Lanes::splat(0.0))
        } else {
            V3::new(
                lanes!(l => wall[l].velocity_mps.x),
                lanes!(l => wall[l].velocity_mps.y),
                lanes!(l => wall[l].velocity_mps.z),
            )
        };
        let xi = V3::new(
            lanes!(l => slot[l].xi.x),
            lanes!(l => slot[l].xi.y),
            lanes!(l => slot[l].xi.z),
        );
        let pair = uniform.unwrap_or_else(|| {
            pair_lanes(&std::array::from_fn(|l| {
                *inp.materials
                    .pair(inp.material[sphere[l]], wall[l].material)
            }))
        });
        // The wall does not move under forces: m_eff is the sphere's mass.
        let p = pair.law(sqrt_effective_mass(k.inv_mass));
        let arm = n.scale(-(k.radius - Lanes::splat(0.5) * overlap));
        let v_rel = (k.vel + k.omega.cross(arm)) - wall_vel;
        let (f, xn) = spring_dashpot(n, overlap, v_rel, xi, &p, Lanes::splat(inp.dt_s), inp.law);
        let tq = arm.cross(f);
        // Rows come in fours (the pairs' force, two torques, history): the history fills
        // the fourth place, which is not read.
        let lane_rows = rows(&[f, tq, xn, xn]);
        for (t, [f, tq, xn, _]) in group.iter().zip(&lane_rows).take(len) {
            let slot = unsafe { slots.get_unchecked_mut(t.slot as usize) };
            slot.xi = Vec3::new(xn[0], xn[1], xn[2]);
            slot.force = Vec3::new(f[0], f[1], f[2]);
            unsafe {
                bs.get_unchecked_mut(slot.sphere as usize - lo)
                    .add_rows(f, tq)
            };
        }
    }
}

/// [`wall_contacts_lanes`] compiled for an instruction set with `$n` lanes, rows gathered and
/// results transposed with AVX2 (as phase 2; the same lane counts as phase 2's variants).
macro_rules! walls_with_feature {
    ($name:ident, $feat:literal, $n:literal) => {
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = $feat)]
        unsafe fn $name(
            t: &[WallTouch],
            s: &mut [WallSlot],
            lo: usize,
            bs: &mut [SphereSum],
            inp: &ForceInput,
        ) {
            let side = |records: &[&SphereKin; $n]| avx2_side!($n, records);
            wall_contacts_lanes::<$n>(t, s, lo, bs, inp, side, avx2_rows!($n))
        }
    };
}
walls_with_feature!(wall_contacts_avx512, "avx512f,avx512vl", 4);
walls_with_feature!(wall_contacts_avx2, "avx2", 8);

/// [`wall_contacts_lanes`] compiled for `kernel` (as [`touching_pairs_on`]); the results are
/// the same whichever runs.
///
/// # Safety
/// The processor must support `kernel`'s instruction set.
unsafe fn wall_contacts_on(
    kernel: Kernel,
    touch: &[WallTouch],
    slots: &mut [WallSlot],
    lo: usize,
    bs: &mut [SphereSum],
    inp: &ForceInput,
) {
    match kernel {
        // SAFETY: the caller's promise: the processor supports AVX-512F and AVX-512VL.
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx512 => unsafe { wall_contacts_avx512(touch, slots, lo, bs, inp) },
        // SAFETY: the caller's promise: the processor supports AVX2.
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx2 => unsafe { wall_contacts_avx2(touch, slots, lo, bs, inp) },
        Kernel::Portable => wall_contacts_portable(touch, slots, lo, bs, inp),
    }
}

/// [`wall_contacts_lanes`] on any processor: two lanes, column by column.
fn wall_contacts_portable(
    touch: &[WallTouch],
    slots: &mut [WallSlot],
    lo: usize,
    bs: &mut [SphereSum],
    inp: &ForceInput,
) {
    let side = |records: &[&SphereKin; 2]| column_side(records);
    wall_contacts_lanes::<2>(touch, slots, lo, bs, inp, side, column_rows)
}

macro_rules! lanes_with_feature {
    ($name:ident, $feat:literal, $n:literal) => {
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = $feat)]
        #[allow(clippy::too_many_arguments)]
        unsafe fn $name(
            touching: &[u32],
            owner: &[u32],
            partner: &[u32],
            xis: &mut [Vec3],
            ps: usize,
            block: (usize, usize),
            bs: &mut [SphereSum],
            cross: &mut Vec<CrossEntry>,
            inp: &ForceInput,
        ) {
            let (gather, rows) = (avx2_gather!($n), avx2_rows!($n));
            touching_pairs_lanes::<$n>(
                touching, owner, partner, xis, ps, block, bs, cross, inp, gather, rows,
            )
        }
    };
}
lanes_with_feature!(touching_pairs_avx512, "avx512f,avx512vl", 4);
lanes_with_feature!(touching_pairs_avx2, "avx2", 8);

/// Phase 2 compiled for `kernel` ([`kernel`] picks the best variant the processor has): with
/// AVX-512 4 lanes, one 256-bit register per value, drawn from AVX-512VL's 32 registers
/// instead of AVX2's 16, so the law spills less (on an AMD EPYC with AVX-512, one process
/// alternating the variants in chunks of steps, medians of 80 to 300 chunk pairs: 1.04 at
/// 10 000 × 1, 1.03 at 10 000 × 2, 1.08 at 50 000 × 1 and 1.05 at 50 000 × 2 against 8 lanes
/// in 512-bit registers, which that processor runs as two 256-bit halves); with AVX2 8 lanes
/// (two registers per value: two groups' chains of square roots and divisions overlap; 3 %
/// faster than 4 lanes on an AMD EPYC), else 2. The results are the same whichever runs: the
/// lane arithmetic is identical.
///
/// # Safety
/// The processor must support `kernel`'s instruction set.
#[allow(clippy::too_many_arguments)]
unsafe fn touching_pairs_on(
    kernel: Kernel,
    touching: &[u32],
    owner: &[u32],
    partner: &[u32],
    xis: &mut [Vec3],
    ps: usize,
    block: (usize, usize),
    bs: &mut [SphereSum],
    cross: &mut Vec<CrossEntry>,
    inp: &ForceInput,
) {
    match kernel {
        // SAFETY: the caller's promise: the processor supports AVX-512F and AVX-512VL.
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx512 => unsafe {
            touching_pairs_avx512(touching, owner, partner, xis, ps, block, bs, cross, inp)
        },
        // SAFETY: the caller's promise: the processor supports AVX2.
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx2 => unsafe {
            touching_pairs_avx2(touching, owner, partner, xis, ps, block, bs, cross, inp)
        },
        Kernel::Portable => touching_pairs_lanes::<2>(
            touching,
            owner,
            partner,
            xis,
            ps,
            block,
            bs,
            cross,
            inp,
            column_gather,
            column_rows,
        ),
    }
}

/// Which compiled variant of the contact law runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kernel {
    #[cfg(target_arch = "x86_64")]
    Avx512,
    #[cfg(target_arch = "x86_64")]
    Avx2,
    Portable,
}

/// The variant to run on this processor, chosen once (it is asked for every run of pairs, and
/// reading the environment takes a lock): AVX-512 (F and VL) where present, else AVX2, else
/// portable. `LUNAR_DUST_NO_AVX512` set in the environment skips the AVX-512 one, to compare
/// the two on one machine; the results are the same bit for bit.
fn kernel() -> Kernel {
    static CHOICE: std::sync::OnceLock<Kernel> = std::sync::OnceLock::new();
    *CHOICE.get_or_init(|| {
        #[cfg(target_arch = "x86_64")]
        {
            if has_avx512_variant() && std::env::var_os("LUNAR_DUST_NO_AVX512").is_none() {
                return Kernel::Avx512;
            }
            if std::arch::is_x86_feature_detected!("avx2") {
                return Kernel::Avx2;
            }
        }
        Kernel::Portable
    })
}

/// Whether the processor runs the AVX-512 variant (it is compiled for AVX-512F and VL).
#[cfg(target_arch = "x86_64")]
fn has_avx512_variant() -> bool {
    std::arch::is_x86_feature_detected!("avx512f")
        && std::arch::is_x86_feature_detected!("avx512vl")
}

/// The variant of the contact law that runs on this processor, for reports: instruction set
/// and lanes per group (`avx512vl-4`, `avx2-8` or `portable-2`). The results are the same
/// whichever runs; the speed is not.
pub fn law_variant() -> &'static str {
    match kernel() {
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx512 => "avx512vl-4",
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx2 => "avx2-8",
        Kernel::Portable => "portable-2",
    }
}

/// Phase 1 when nobody sleeps and nothing is counted: which of the run's pairs (`own`, `par`:
/// pairs `first..`) touch, their indices written to `touching`; returns how many. A pair
/// whose state changed updates `touch`, and one that came apart forgets its history (`xis`).
/// The test is `(dx² + dy²) + dz² < (ra + rb)²`, the same operations whichever variant runs.
fn scan_plain(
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
fn separation(a: &SphereKin, b: &SphereKin) -> (f64, f64) {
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
        // SAFETY: pos and radius are the record's first 32 bytes (repr(C), asserted above).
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

/// Evaluates every listed sphere pair and sphere–wall pair into `sums`.
pub fn contact_pass(
    lists: &mut ContactLists,
    sums: &mut SphereSums,
    inp: &ForceInput,
    team: &Team,
) {
    let n = inp.kin.len();
    sums.sums.resize(n, SphereSum::default());
    let blocks = sums.block_count();
    let block_start = &sums.block_start;
    let start = &lists.start;
    let wall_start = &lists.wall_start;
    let owner = &lists.pairs.owner;
    let partner = &lists.pairs.partner;
    let touch_all = SharedMut::new(&mut lists.pairs.touching);
    let xi_all = SharedMut::new(&mut lists.pairs.xi);
    let wall_slots = SharedMut::new(&mut lists.wall_slots);
    let sum_all = SharedMut::new(&mut sums.sums);
    let kin = inp.kin;
    let block_task = |blk: usize, scratch: &mut BlockScratch| {
        let (lo, hi) = (block_start[blk] as usize, block_start[blk + 1] as usize);
        let (ps, pe) = (start[lo] as usize, start[hi] as usize);
        scratch.cross.clear();
        scratch.groups.clear();
        scratch.groups.push((u32::MAX, 0));
        let has_awake = inp
            .awake_block
            .get(blk + 1)
            .is_none_or(|&e| e > inp.awake_block[blk]);
        if ps == pe && wall_start[lo] == wall_start[hi] && !has_awake {
            // Nothing here moves or touches anything that moves: its sums are never read.
            return;
        }
        // SAFETY: block `blk` alone touches the sums of spheres lo..hi, the pairs they own
        // (ps..pe) and their wall contacts.
        let (bs, xis, touch) = unsafe {
            (
                sum_all.slice(lo..hi),
                xi_all.slice(ps..pe),
                touch_all.slice(ps..pe),
            )
        };
        let walls = unsafe { wall_slots.slice(wall_start[lo] as usize..wall_start[hi] as usize) };
        bs.fill(SphereSum::default());
        // The block's pairs in runs of [`PAIR_RUN`], each run in two phases, so that the
        // partners phase 1 fetched are still in the nearest cache when phase 2 evaluates them.
        // Phase 1, one flat loop over the run's pairs: which pairs touch (compacted into
        // `touching` without a data-dependent branch); a pair that came apart forgets its
        // history. Only pairs whose state changed write anything.
        let touching = &mut scratch.touching;
        touching.resize(PAIR_RUN, 0);
        // The plain case (nobody sleeps, nothing counted): the same test without the
        // sleepers' and counters' branches.
        let plain = !inp.any_asleep && inp.wake.is_none() && inp.contact_count.is_none();
        for run in (ps..pe).step_by(PAIR_RUN) {
            let end = (run + PAIR_RUN).min(pe);
            let count = if plain {
                let part = (&owner[run..end], &partner[run..end]);
                let state = (&mut touch[run - ps..end - ps], &mut xis[run - ps..end - ps]);
                scan_plain(kin, partner, run, part, state, touching)
            } else {
                let mut count = 0usize;
                for k in run..end {
                    // The partners are scattered over the sphere arrays: fetch one a few pairs
                    // ahead (its record, read by both phases) so that its cache lines arrive
                    // while the pairs before it are checked.
                    if let Some(&p) = partner.get(k + PREFETCH_AHEAD) {
                        prefetch(&kin[p as usize]);
                    }
                    if inp.asleep[owner[k] as usize] & inp.asleep[partner[k] as usize] != 0 {
                        // Two sleepers listed in case one wakes: nothing to evaluate yet.
                        continue;
                    }
                    let (a, b) = (&kin[owner[k] as usize], &kin[partner[k] as usize]);
                    let (dist2, rsum) = separation(a, b);
                    let hit = dist2 < rsum * rsum;
                    touching[count] = k as u32;
                    count += hit as usize;
                    if let (true, Some(c)) = (hit, inp.contact_count) {
                        use std::sync::atomic::Ordering::Relaxed;
                        c[owner[k] as usize].fetch_add(1, Relaxed);
                        c[partner[k] as usize].fetch_add(1, Relaxed);
                    }
                    if let Some(w) = &inp.wake {
                        let (i, j) = (owner[k] as usize, partner[k] as usize);
                        if hit && inp.asleep[i] != inp.asleep[j] {
                            // An awake sphere touching a sleeping one: wake it if it comes fast or
                            // pushes deep.
                            let (awake, sleeper) = if inp.asleep[i] == 0 { (i, j) } else { (j, i) };
                            let overlap = rsum - dist2.sqrt();
                            let fast =
                                kin[awake].vel.norm_squared() > w.wake_speed_mps * w.wake_speed_mps;
                            let deep = overlap > w.wake_overlap_fraction * a.radius.min(b.radius);
                            if fast || deep {
                                scratch.wake.push(sleeper as u32);
                            }
                        }
                    }
                    if hit as u8 != touch[k - ps] {
                        touch[k - ps] = hit as u8;
                        if !hit {
                            xis[k - ps] = Vec3::zeros();
                        }
                    }
                }
                count
            };
            // Phase 2: the law on the touching pairs.
            // SAFETY: `kernel` chose a variant the processor supports.
            unsafe {
                touching_pairs_on(
                    kernel(),
                    &touching[..count],
                    owner,
                    partner,
                    xis,
                    ps,
                    (lo, hi),
                    bs,
                    &mut scratch.cross,
                    inp,
                )
            };
        }
        // Walls in two phases as the pairs: which contacts touch (distance and normal, one at a
        // time, as each wall's shape needs), then the law on the touching ones.
        let wall_touch = &mut scratch.wall_touch;
        wall_touch.clear();
        for (k, slot) in walls.iter_mut().enumerate() {
            let i = slot.sphere as usize;
            if inp.asleep[i] != 0 {
                continue;
            }
            let a = &kin[i];
            let (dist, normal) = inp.walls[slot.wall as usize].distance(&a.pos);
            if dist >= a.radius {
                // Apart: no force, history forgotten (written only when it changes, so that
                // the many slots that stay apart leave their cache lines clean).
                if slot
                    .force
                    .iter()
                    .chain(slot.xi.iter())
                    .any(|c| c.to_bits() != 0)
                {
                    slot.xi = Vec3::zeros();
                    slot.force = Vec3::zeros();
                }
                continue;
            }
            wall_touch.push(WallTouch {
                slot: k as u32,
                normal,
                overlap_m: a.radius - dist,
            });
            if let Some(c) = inp.contact_count {
                c[i].fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            }
        }
        // SAFETY: `kernel` chose a variant the processor supports.
        unsafe { wall_contacts_on(kernel(), wall_touch, walls, lo, bs, inp) };
        // Partners mostly lie in this block's successors: walk forward (or back) from here.
        scratch.group_cross(|sphere| {
            let mut t = blk;
            while (sphere as usize) >= block_start[t + 1] as usize {
                t += 1;
            }
            while (sphere as usize) < block_start[t] as usize {
                t -= 1;
            }
            t as u32
        });
    };
    let scratch = SharedMut::new(&mut sums.blocks);
    // SAFETY: each block's scratch is used by that block's task only.
    team.for_each(blocks, &|blk| block_task(blk, unsafe { scratch.get(blk) }));
    sums.index_cross();
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dem::material::Material;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// A force pass's input for spheres that are all awake, with a step of 2 µs and nothing
    /// counted.
    fn awake_input<'a>(
        kin: &'a [SphereKin],
        material: &'a [MaterialId],
        materials: &'a MaterialTable,
        walls: &'a [Wall],
        law: NormalDashpot,
    ) -> ForceInput<'a> {
        ForceInput {
            kin,
            material,
            materials,
            walls,
            dt_s: 2e-6,
            law,
            asleep: &[],
            any_asleep: false,
            awake_block: &[],
            wake: None,
            contact_count: None,
        }
    }

    /// A material of stiffness `kn` (ks = 0.8 kn) and friction `mu`, damped in both directions.
    fn material(name: &str, kn: f64, mu: f64) -> Material {
        Material {
            name: name.into(),
            density_kg_per_m3: 2770.0,
            normal_stiffness_n_per_m: kn,
            tangential_stiffness_n_per_m: 0.8 * kn,
            friction_coefficient: mu,
            normal_damping_ratio: 0.7,
            tangential_damping_ratio: 0.3,
        }
    }

    /// The bits of a vector, for comparisons that must be exact.
    fn bits(v: &Vec3) -> nalgebra::Vector3<u64> {
        v.map(f64::to_bits)
    }

    /// The bits of every sum's force and torque.
    fn sum_bits(sums: &[SphereSum]) -> Vec<(nalgebra::Vector3<u64>, nalgebra::Vector3<u64>)> {
        sums.iter()
            .map(|s| (bits(&s.force()), bits(&s.torque())))
            .collect()
    }

    /// The variant chosen is the best the processor has: AVX-512 where it has AVX-512F and VL
    /// (unless `LUNAR_DUST_NO_AVX512` is set), else AVX2, else portable; and reports name it.
    #[test]
    fn law_variant_is_the_best_the_processor_has() {
        #[allow(unused_mut)]
        let mut expected = "portable-2";
        #[cfg(target_arch = "x86_64")]
        {
            let avx512 = std::arch::is_x86_feature_detected!("avx512f")
                && std::arch::is_x86_feature_detected!("avx512vl")
                && std::env::var_os("LUNAR_DUST_NO_AVX512").is_none();
            if avx512 {
                expected = "avx512vl-4";
            } else if std::arch::is_x86_feature_detected!("avx2") {
                expected = "avx2-8";
            }
        }
        assert_eq!(law_variant(), expected);
    }

    /// The vector variants this processor runs: each is tested against the portable one.
    fn vector_kernels() -> Vec<Kernel> {
        #[allow(unused_mut)]
        let mut kernels = Vec::new();
        #[cfg(target_arch = "x86_64")]
        {
            if has_avx512_variant() {
                kernels.push(Kernel::Avx512);
            }
            if std::arch::is_x86_feature_detected!("avx2") {
                kernels.push(Kernel::Avx2);
            }
        }
        kernels
    }

    /// Phase 2 in every vector variant the processor has (AVX2, AVX-512: rows gathered and
    /// results transposed) against the portable variant (two lanes, column by column): the same
    /// bits for every sum, history and cross share, on random touching pairs with partners inside
    /// and outside the block, groups of every length, one material and two.
    #[test]
    fn vector_phase_two_matches_portable() {
        let kernels = vector_kernels();
        if kernels.is_empty() {
            eprintln!("no AVX2 here: only the portable phase 2 exists to test");
            return;
        }
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        // A jittered 4 x 4 x 3 lattice of spheres that overlap their neighbours.
        let mut kin = Vec::new();
        for i in 0..48 {
            let (x, y, z) = ((i % 4) as f64, ((i / 4) % 4) as f64, (i / 16) as f64);
            let mut v = || Vec3::new(rng.random(), rng.random(), rng.random()) - Vec3::repeat(0.5);
            let pos = Vec3::new(x, y, z) * 1.9e-3 + v() * 2e-4;
            kin.push(SphereKin {
                pos,
                radius: 1e-3 + 1e-4 * v().x,
                vel: v() * 0.3,
                omega: v() * 40.0,
                inv_mass: if i % 11 == 5 {
                    0.0
                } else {
                    1e5 * (1.0 + v().y)
                },
            });
        }
        let (mut owner, mut partner) = (Vec::new(), Vec::new());
        for i in 0..kin.len() {
            for j in i + 1..kin.len() {
                let (d2, r) = separation(&kin[i], &kin[j]);
                if d2 < r * r && i < 30 {
                    owner.push(i as u32);
                    partner.push(j as u32);
                }
            }
        }
        assert!(owner.len() > 60, "{} pairs", owner.len());
        let xis0: Vec<Vec3> = (0..owner.len())
            .map(|_| Vec3::new(rng.random(), rng.random(), rng.random()) * 1e-5)
            .collect();
        for materials_used in [1, 2] {
            let mut materials = MaterialTable::default();
            materials.add(material("a", 1e5, 0.3)).unwrap();
            if materials_used == 2 {
                materials.add(material("b", 4e5, 0.5)).unwrap();
            }
            let ids: Vec<MaterialId> = (0..kin.len())
                .map(|i| (i % materials_used) as MaterialId)
                .collect();
            for law in [NormalDashpot::NoTension, NormalDashpot::Tensile] {
                let inp = awake_input(&kin, &ids, &materials, &[], law);
                for len in [1, 3, 8, 9, 17, owner.len()] {
                    let touching: Vec<u32> = (0..len as u32).collect();
                    let run = |kernel: Kernel| {
                        let (mut xis, mut cross) = (xis0.clone(), Vec::new());
                        let mut sums = vec![SphereSum::default(); 30];
                        let args = (&touching[..], &owner[..], &partner[..]);
                        // SAFETY: `vector_kernels` lists only what the processor supports.
                        unsafe {
                            touching_pairs_on(
                                kernel,
                                args.0,
                                args.1,
                                args.2,
                                &mut xis,
                                0,
                                (0, 30),
                                &mut sums,
                                &mut cross,
                                &inp,
                            )
                        };
                        let sums = sum_bits(&sums);
                        let cross: Vec<_> = cross
                            .iter()
                            .map(|e| (e.sphere, bits(&e.force), bits(&e.torque)))
                            .collect();
                        (sums, xis.iter().map(bits).collect::<Vec<_>>(), cross)
                    };
                    let portable = run(Kernel::Portable);
                    if len == owner.len() {
                        assert!(!portable.2.is_empty(), "no cross shares tested");
                    }
                    for &kernel in &kernels {
                        assert_eq!(
                            run(kernel),
                            portable,
                            "{kernel:?}, {materials_used} material(s), {law:?}, {len} pairs"
                        );
                    }
                }
            }
        }
    }

    /// The wall law in every vector variant the processor has (AVX2, AVX-512: rows gathered,
    /// results transposed) against the portable variant: the same bits for every slot's force and
    /// history and every sum, on spheres touching a still floor, a moving side wall and a box,
    /// with group lengths 1 to all, one material and two (the side wall of the second).
    #[test]
    fn vector_walls_match_portable() {
        let kernels = vector_kernels();
        if kernels.is_empty() {
            eprintln!("no AVX2 here: only the portable wall law exists to test");
            return;
        }
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let mut materials = MaterialTable::default();
        for (name, kn, mu) in [("a", 1e5, 0.3), ("b", 3e5, 0.5)] {
            materials
                .add(Material {
                    name: name.into(),
                    density_kg_per_m3: 2770.0,
                    normal_stiffness_n_per_m: kn,
                    tangential_stiffness_n_per_m: 0.7 * kn,
                    friction_coefficient: mu,
                    normal_damping_ratio: 0.7,
                    tangential_damping_ratio: 0.4,
                })
                .unwrap();
        }
        let mut side = Wall::plane("side", Vec3::new(0.0, 0.0, 0.0), Vec3::x(), 1);
        side.velocity_mps = Vec3::new(0.02, -0.01, 0.005);
        let still = [
            Wall::plane("floor", Vec3::zeros(), Vec3::z(), 0),
            Wall::cuboid("box", Vec3::new(5e-3, 5e-3, 3e-3), Vec3::repeat(1e-3), 0),
        ];
        let mut kin = Vec::new();
        let mut slots = Vec::new();
        for i in 0..40 {
            let mut v = || Vec3::new(rng.random(), rng.random(), rng.random()) - Vec3::repeat(0.5);
            let pos =
                Vec3::new(0.9e-3, 0.9e-3, 0.9e-3) + v().component_mul(&Vec3::new(2e-4, 1e-2, 2e-4));
            kin.push(SphereKin {
                pos: if i % 5 == 4 {
                    Vec3::new(5e-3, 5e-3, 4.9e-3) + v() * 2e-4
                } else {
                    pos
                },
                radius: 1e-3 + 1e-4 * v().x,
                vel: v() * 0.3,
                omega: v() * 40.0,
                inv_mass: 1e5 * (1.0 + v().y),
            });
            for wall in 0..3 {
                slots.push(WallSlot {
                    sphere: i,
                    wall,
                    xi: v() * 1e-5,
                    force: Vec3::zeros(),
                });
            }
        }
        for walls in [
            vec![still[0].clone(), side.clone(), still[1].clone()],
            still.to_vec(),
        ] {
            for used in [1usize, 2] {
                let ids: Vec<MaterialId> =
                    (0..kin.len()).map(|i| (i % used) as MaterialId).collect();
                let mut table = MaterialTable::default();
                for m in 0..used {
                    table.add(materials.get(m as MaterialId).clone()).unwrap();
                }
                let walls: Vec<Wall> = walls
                    .iter()
                    .map(|w| Wall {
                        material: w.material.min(used as MaterialId - 1),
                        ..w.clone()
                    })
                    .collect();
                let inp = awake_input(&kin, &ids, &table, &walls, NormalDashpot::NoTension);
                let touch: Vec<WallTouch> = slots
                    .iter()
                    .enumerate()
                    .filter(|(_, s)| (s.wall as usize) < walls.len())
                    .filter_map(|(k, s)| {
                        let a = &kin[s.sphere as usize];
                        let (dist, normal) = walls[s.wall as usize].distance(&a.pos);
                        (dist < a.radius).then_some(WallTouch {
                            slot: k as u32,
                            normal,
                            overlap_m: a.radius - dist,
                        })
                    })
                    .collect();
                assert!(touch.len() > 30, "{} wall contacts", touch.len());
                for len in [1, 5, 8, 13, touch.len()] {
                    let run = |kernel: Kernel| {
                        let mut slots = slots.clone();
                        let mut sums = vec![SphereSum::default(); kin.len()];
                        // SAFETY: `vector_kernels` lists only what the processor supports.
                        unsafe {
                            wall_contacts_on(kernel, &touch[..len], &mut slots, 0, &mut sums, &inp)
                        };
                        let sums = sum_bits(&sums);
                        let slots: Vec<_> = slots
                            .iter()
                            .map(|s| (bits(&s.xi), bits(&s.force)))
                            .collect();
                        (sums, slots)
                    };
                    let portable = run(Kernel::Portable);
                    for &kernel in &kernels {
                        assert_eq!(
                            run(kernel),
                            portable,
                            "{kernel:?}, {used} material(s), {} walls, {len} contacts",
                            walls.len()
                        );
                    }
                }
            }
        }
    }

    /// Spheres of radius 1 mm jittered along a line 1.9 mm apart, about half of them
    /// touching their next neighbours, and random pairs among them.
    fn scan_case(seed: u64, pairs: usize) -> (Vec<SphereKin>, Vec<u32>, Vec<u32>) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let kin: Vec<SphereKin> = (0..64)
            .map(|i| SphereKin {
                pos: Vec3::new(1.9e-3 * i as f64, 3e-4 * rng.random::<f64>(), 0.0),
                radius: 1e-3 + 1e-4 * (rng.random::<f64>() - 0.5),
                ..Default::default()
            })
            .collect();
        let (mut owner, mut partner) = (Vec::new(), Vec::new());
        for _ in 0..pairs {
            let i = rng.random_range(0..63u32);
            owner.push(i);
            partner.push(i + rng.random_range(1..3u32).min(63 - i));
        }
        (kin, owner, partner)
    }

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

    /// A touching pair whose partner lies past the end of the kinematics, or one whose
    /// history slot lies past the histories, is refused with a panic before the gather, in
    /// every variant (their loads and stores rely on those checks).
    #[test]
    fn touching_pair_past_the_end_is_refused() {
        let (kin, owner, partner) = scan_case(5, 12);
        let mut far_partner = partner.clone();
        far_partner[10] = kin.len() as u32 + 5;
        let mut materials = MaterialTable::default();
        materials.add(material("a", 1e5, 0.3)).unwrap();
        let ids = vec![0 as MaterialId; kin.len()];
        let inp = awake_input(&kin, &ids, &materials, &[], NormalDashpot::NoTension);
        let mut kernels = vector_kernels();
        kernels.push(Kernel::Portable);
        let cases = [("partner", &far_partner, 12), ("history", &partner, 11)];
        let touching: Vec<u32> = (0..12).collect();
        for kernel in kernels {
            for &(what, partner, histories) in &cases {
                let refused = std::panic::catch_unwind(|| {
                    let (mut xis, mut cross) = (vec![Vec3::zeros(); histories], Vec::new());
                    let mut sums = vec![SphereSum::default(); 64];
                    // SAFETY: `vector_kernels` lists only what the processor supports.
                    unsafe {
                        touching_pairs_on(
                            kernel,
                            &touching,
                            &owner,
                            partner,
                            &mut xis,
                            0,
                            (0, 64),
                            &mut sums,
                            &mut cross,
                            &inp,
                        )
                    };
                });
                let message = refused.expect_err("the bad pair was used");
                assert_eq!(
                    message.downcast_ref::<&str>().copied(),
                    Some("a touching pair's index lies outside the block's arrays"),
                    "{kernel:?}, bad {what}"
                );
            }
        }
    }
}
