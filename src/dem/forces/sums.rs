//! The deterministic sums of the force pass: each sphere's totals of contact force and torque
//! ([`SphereSum`]), the fixed split of the spheres into blocks ([`block_spheres`]) and the
//! shares that cross a block boundary.
//!
//! A pair's owner adds its share to its own block's sums; a partner in the same block gets
//! its share there too, in list order; a partner in another block gets it through the owner
//! block's cross buffer, grouped by target block and indexed after the pass, which the target
//! block applies in source-block order ([`CrossView::apply`]). Every sum's order therefore
//! follows from the block layout alone, never from the thread count: floating-point addition
//! is not associative, so a fixed order is what makes a run's bits independent of its threads.

use super::WallTouch;
use crate::dem::Vec3;
use crate::dem::vector::pad;

/// Spheres per block of the force pass in a world of `spheres` spheres: an eighth of them,
/// from 1 024 to 4 096. The layout fixes the summation order (see the [`super`] module docs), so it
/// depends on the sphere count alone, never on the thread count. Larger blocks send fewer
/// shares across blocks; up to 32 768 spheres there are at least eight blocks, so that two
/// threads stay balanced.
pub fn block_spheres(spheres: usize) -> usize {
    (spheres / 8).clamp(1024, 4096)
}

/// A partner's share of a contact force whose partner lies in another block.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct CrossEntry {
    /// The partner sphere, which lies in another block.
    pub(super) sphere: u32,
    /// Force on the partner, N.
    pub(super) force: Vec3,
    /// Torque on the partner about its centre, N·m.
    pub(super) torque: Vec3,
}

/// Reusable per-block buffers.
#[derive(Clone, Debug, Default)]
pub(super) struct BlockScratch {
    /// Cross shares in pass order.
    pub(super) cross: Vec<CrossEntry>,
    /// The same, grouped by target block (pass order kept within a group).
    grouped: Vec<CrossEntry>,
    /// (target block, first entry in `grouped`), ascending by block, plus an end marker.
    pub(super) groups: Vec<(u32, u32)>,
    /// Phase 1's touching pairs of the current run of pairs (indices into the lists).
    pub(super) touching: Vec<u32>,
    /// With rolling resistance: the block's touching pairs of this pass, in pair order (the
    /// rolling torques are added once the law has run on every run of pairs, so that their
    /// order in the sums does not depend on where the runs split).
    pub(super) rolling: Vec<u32>,
    /// The block's touching wall contacts of this pass, in slot order.
    pub(super) wall_touch: Vec<WallTouch>,
    /// Sleeping spheres this block's awake spheres struck hard enough to wake.
    pub(super) wake: Vec<u32>,
}

impl BlockScratch {
    /// Groups the cross shares by target block: a counting sort over the few blocks a block's
    /// partners lie in, keeping pass order within each group.
    pub(super) fn group_cross(&mut self, block_of: impl Fn(u32) -> u32) {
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
    pub(super) fn add_rows(&mut self, force: &[f64; 4], torque: &[f64; 4]) {
        for c in 0..4 {
            self.force[c] += force[c];
            self.torque[c] += torque[c];
        }
    }

    /// Subtracts a share given as padded rows.
    #[inline(always)]
    pub(super) fn sub_rows(&mut self, force: &[f64; 4], torque: &[f64; 4]) {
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

    /// Adds a torque alone (a rolling resistance's), N·m.
    #[inline(always)]
    pub(super) fn add_torque(&mut self, torque: &Vec3) {
        for (c, t) in torque.iter().enumerate() {
            self.torque[c] += t;
        }
    }
}

/// Per-sphere totals of contact forces and of their torques about the sphere centre, plus the
/// reusable per-block buffers.
#[derive(Clone, Debug, Default)]
pub struct SphereSums {
    /// Per sphere.
    pub sums: Vec<SphereSum>,
    /// Per block: its cross shares and the pass's scratch.
    pub(super) blocks: Vec<BlockScratch>,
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
    pub(super) fn index_cross(&mut self) {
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
