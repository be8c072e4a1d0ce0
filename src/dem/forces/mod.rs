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
//!
//! Each block's pairs go in runs of a few hundred, each run in two phases, so that the
//! partners phase 1 fetched are still in the nearest cache when phase 2 evaluates them:
//! phase 1 finds which pairs touch (`scan`), phase 2 evaluates the law on those (`law`). The
//! walls go the same way, one contact at a time in phase 1 (as each wall's shape needs).
//!
//! | file | layer |
//! |---|---|
//! | `mod.rs` | the pass: blocks, runs of pairs, walls ([`contact_pass`], [`ForceInput`]) |
//! | `sums.rs` | the deterministic sums: per-sphere totals, block layout, cross-block shares |
//! | `scan.rs` | phase 1: which listed pairs touch |
//! | `gather.rs` | records into lanes, results back into rows (portable and AVX2) |
//! | `law.rs` | phase 2: the law on groups of touching pairs and wall contacts |
//! | `dispatch.rs` | the variant of the law this processor runs ([`law_variant`]) |

mod dispatch;
mod gather;
mod law;
mod scan;
mod sums;
#[cfg(test)]
mod test_support;

pub use dispatch::law_variant;
pub(crate) use law::pair_force_now;
pub use sums::{CrossView, SphereSum, SphereSums, block_spheres};

use super::Vec3;
use super::body::SphereKin;
use super::contact::NormalDashpot;
use super::material::{MaterialId, MaterialTable};
use super::neighbor::ContactLists;
use super::parallel::{SharedMut, Team};
use super::wall::Wall;
use dispatch::{kernel, touching_pairs_on, wall_contacts_on};
use scan::{PREFETCH_AHEAD, prefetch, scan_plain, separation};
use sums::BlockScratch;

/// Pairs per run of the two phases of a block (see [`contact_pass`]): small enough that a
/// run's partners stay in the first-level cache between the phases.
const PAIR_RUN: usize = 256;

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
    let roll_all = SharedMut::new(&mut lists.pairs.roll);
    // Rolling resistance only where some pair has it: without, the pass is the paper's law.
    let rolling = inp.materials.any_rolling();
    let wall_slots = SharedMut::new(&mut lists.wall_slots);
    let sum_all = SharedMut::new(&mut sums.sums);
    let kin = inp.kin;
    let block_task = |blk: usize, scratch: &mut BlockScratch| {
        let (lo, hi) = (block_start[blk] as usize, block_start[blk + 1] as usize);
        let (ps, pe) = (start[lo] as usize, start[hi] as usize);
        scratch.cross.clear();
        scratch.rolling.clear();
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
        let (bs, xis, rolls, touch) = unsafe {
            (
                sum_all.slice(lo..hi),
                xi_all.slice(ps..pe),
                roll_all.slice(ps..pe),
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
            if rolling {
                scratch.rolling.extend_from_slice(&touching[..count]);
            }
        }
        if rolling {
            // A pair that came apart forgets its rolling rotation too; the touching ones take
            // their rolling torques, after the law's, in pair order.
            for (r, &t) in rolls.iter_mut().zip(touch.iter()) {
                if t == 0 {
                    *r = Vec3::zeros();
                }
            }
            law::rolling_pairs(
                &scratch.rolling,
                owner,
                partner,
                rolls,
                ps,
                (lo, hi),
                bs,
                &mut scratch.cross,
                inp,
            );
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
                    .chain(slot.roll.iter())
                    .any(|c| c.to_bits() != 0)
                {
                    slot.xi = Vec3::zeros();
                    slot.roll = Vec3::zeros();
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
        if rolling {
            law::rolling_walls(wall_touch, walls, lo, bs, inp);
        }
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
