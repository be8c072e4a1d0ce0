//! Verlet neighbour lists with a skin, and the contact history they carry.
//!
//! Every sphere pair closer than `r1 + r2 + skin` is listed once, under its *owner*: the larger
//! sphere's level owns cross-level pairs, and within a level the lower index owns. Each entry
//! holds the partner, the contact's tangential displacement ξ and its dashpots. Lists are
//! rebuilt when some sphere may have moved more than half the skin since the last build; on
//! rebuild the tangential history of every surviving pair is carried over by merging the old
//! and new lists (both sorted by partner), so history survives any number of rebuilds.
//! Sphere–wall contacts are kept the same way in a per-sphere list.
//!
//! The build is deterministic: candidates are found in a fixed cell order and each owner's list
//! is sorted, so the lists do not depend on the thread count.

use super::Vec3;
use super::body::SphereKin;
use super::grid::HashGrid;
use super::parallel::{SharedMut, for_each_index};
use super::wall::Wall;

/// One sphere–wall pair.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct WallSlot {
    /// The sphere.
    pub sphere: u32,
    /// The wall's index.
    pub wall: u32,
    /// Accumulated tangential displacement, m.
    pub xi: Vec3,
    /// Force on the sphere from the wall in the last force pass, N (zero when apart).
    pub force: Vec3,
}

/// Listed sphere pairs as parallel arrays, grouped by owner.
#[derive(Clone, Debug, Default)]
pub struct PairArrays {
    /// The owner (lets the force pass run over all pairs of a block in one flat loop).
    pub owner: Vec<u32>,
    /// The other sphere.
    pub partner: Vec<u32>,
    /// 1 while the pair touches (as of the last force pass), else 0. Lets the force pass skip
    /// the history of pairs that stay apart without reading it.
    pub touching: Vec<u8>,
    /// Accumulated tangential displacement on the owner's side, m (zero when apart).
    pub xi: Vec<Vec3>,
}

impl PairArrays {
    /// Number of pairs.
    pub fn len(&self) -> usize {
        self.partner.len()
    }

    /// True if empty.
    pub fn is_empty(&self) -> bool {
        self.partner.is_empty()
    }

    fn clear(&mut self) {
        self.owner.clear();
        self.partner.clear();
        self.touching.clear();
        self.xi.clear();
    }

    fn resize(&mut self, n: usize) {
        self.owner.resize(n, 0);
        self.partner.resize(n, 0);
        self.touching.resize(n, 0);
        self.xi.resize(n, Vec3::zeros());
    }

    fn heap_bytes(&self) -> usize {
        use std::mem::size_of;
        (self.owner.capacity() + self.partner.capacity()) * 4
            + self.touching.capacity()
            + self.xi.capacity() * size_of::<Vec3>()
    }
}

/// Per-level neighbour grids.
#[derive(Clone, Debug, Default)]
pub struct LevelSet {
    /// Largest sphere radius of each level, m.
    pub max_radius_m: Vec<f64>,
    /// Level of each sphere.
    pub level: Vec<u8>,
    /// Sphere indices of each level.
    pub members: Vec<Vec<u32>>,
    /// One grid per level.
    pub grids: Vec<HashGrid>,
}

impl LevelSet {
    /// Groups spheres by size.
    pub fn new(kin: &[SphereKin]) -> Self {
        let radii: Vec<f64> = kin.iter().map(|k| k.radius).collect();
        let (level, max_radius_m) = super::grid::assign_levels(&radii);
        let mut members = vec![Vec::new(); max_radius_m.len()];
        for (i, &l) in level.iter().enumerate() {
            members[l as usize].push(i as u32);
        }
        LevelSet {
            grids: vec![HashGrid::default(); max_radius_m.len()],
            max_radius_m,
            level,
            members,
        }
    }

    /// The owner and partner of the pair {a, b}.
    #[inline]
    pub fn owner_partner(&self, a: u32, b: u32) -> (u32, u32) {
        let (la, lb) = (self.level[a as usize], self.level[b as usize]);
        if la > lb || (la == lb && a < b) {
            (a, b)
        } else {
            (b, a)
        }
    }
}

/// Read-only data the build needs.
pub struct BuildInput<'a> {
    /// Sphere kinematics (positions and radii are used).
    pub kin: &'a [SphereKin],
    /// Body of each sphere.
    pub body: &'a [u32],
    /// Walls.
    pub walls: &'a [Wall],
    /// Skin, m.
    pub skin_m: f64,
}

/// All contact lists, double-buffered so that a rebuild can carry history over without
/// allocating once capacities have grown.
#[derive(Clone, Debug, Default)]
pub struct ContactLists {
    /// Start of each owner's pairs in `pairs` (len = spheres + 1).
    pub start: Vec<u32>,
    /// The pairs.
    pub pairs: PairArrays,
    /// Start of each sphere's wall contacts in `wall_slots`.
    pub wall_start: Vec<u32>,
    /// Sphere–wall pairs.
    pub wall_slots: Vec<WallSlot>,
    old_start: Vec<u32>,
    old_pairs: PairArrays,
    old_wall_start: Vec<u32>,
    old_wall_slots: Vec<WallSlot>,
    counts: Vec<u32>,
}

/// A contact's history in index form: (owner or sphere, partner or wall, ξ).
pub type HistoryEntry = (u32, u32, Vec3);

impl ContactLists {
    /// Calls `f(j)` for every sphere `j` that `i` owns a listed pair with, in a fixed order.
    #[inline]
    fn for_each_candidate<F: FnMut(u32)>(i: usize, inp: &BuildInput, levels: &LevelSet, mut f: F) {
        let xi = inp.kin[i].pos;
        let ri = inp.kin[i].radius;
        let li = levels.level[i] as usize;
        let bi = inp.body[i];
        for lb in 0..=li {
            let reach = ri + levels.max_radius_m[lb] + inp.skin_m;
            let lo = xi - Vec3::repeat(reach);
            let hi = xi + Vec3::repeat(reach);
            levels.grids[lb].for_each_in_box(&lo, &hi, |j| {
                let ju = j as usize;
                if (lb == li && ju <= i) || inp.body[ju] == bi {
                    return;
                }
                let cut = ri + inp.kin[ju].radius + inp.skin_m;
                if (xi - inp.kin[ju].pos).norm_squared() < cut * cut {
                    f(j);
                }
            });
        }
    }

    /// Rebuilds every list from current positions, carrying the history over.
    pub fn rebuild(&mut self, inp: &BuildInput, levels: &mut LevelSet) {
        let n = inp.kin.len();
        for (l, grid) in levels.grids.iter_mut().enumerate() {
            let cell = 2.0 * levels.max_radius_m[l] + inp.skin_m;
            grid.build(cell, &levels.members[l], inp.kin);
        }
        let levels = &*levels;
        std::mem::swap(&mut self.start, &mut self.old_start);
        std::mem::swap(&mut self.pairs, &mut self.old_pairs);
        if self.old_start.len() != n + 1 {
            self.old_start.clear();
            self.old_start.resize(n + 1, 0);
            self.old_pairs.clear();
        }
        // Pass 1: count.
        self.counts.clear();
        self.counts.resize(n, 0);
        {
            let counts = SharedMut::new(&mut self.counts);
            for_each_index(n, |i| {
                let mut c = 0u32;
                Self::for_each_candidate(i, inp, levels, |_| c += 1);
                // SAFETY: index i is written by task i only.
                unsafe { *counts.get(i) = c };
            });
        }
        self.start.clear();
        self.start.reserve(n + 1);
        self.start.push(0);
        let mut acc = 0u32;
        for &c in &self.counts {
            acc += c;
            self.start.push(acc);
        }
        self.pairs.clear();
        self.pairs.resize(acc as usize);
        // Pass 2: fill, sort, carry history.
        {
            let owner = SharedMut::new(&mut self.pairs.owner);
            let partner = SharedMut::new(&mut self.pairs.partner);
            let touching = SharedMut::new(&mut self.pairs.touching);
            let xi = SharedMut::new(&mut self.pairs.xi);
            let (start, old_start, old) = (&self.start, &self.old_start, &self.old_pairs);
            for_each_index(n, |i| {
                let (s, e) = (start[i] as usize, start[i + 1] as usize);
                // SAFETY: owner i writes only its own segment [start[i], start[i+1]).
                let (seg, seg_xi, seg_touch) =
                    unsafe { (partner.slice(s..e), xi.slice(s..e), touching.slice(s..e)) };
                unsafe { owner.slice(s..e) }.fill(i as u32);
                let mut k = 0;
                Self::for_each_candidate(i, inp, levels, |j| {
                    seg[k] = j;
                    k += 1;
                });
                seg.sort_unstable();
                let (os, oe) = (old_start[i] as usize, old_start[i + 1] as usize);
                let mut o = os;
                for (k, &j) in seg.iter().enumerate() {
                    while o < oe && old.partner[o] < j {
                        o += 1;
                    }
                    if o < oe && old.partner[o] == j {
                        seg_xi[k] = old.xi[o];
                        // A carried history marks the pair as touching: the next force pass
                        // clears both if it is not.
                        seg_touch[k] = (old.touching[o] != 0 || old.xi[o] != Vec3::zeros()) as u8;
                    }
                }
            });
        }
        self.rebuild_walls(inp);
    }

    fn rebuild_walls(&mut self, inp: &BuildInput) {
        let n = inp.kin.len();
        std::mem::swap(&mut self.wall_start, &mut self.old_wall_start);
        std::mem::swap(&mut self.wall_slots, &mut self.old_wall_slots);
        if self.old_wall_start.len() != n + 1 {
            self.old_wall_start.clear();
            self.old_wall_start.resize(n + 1, 0);
            self.old_wall_slots.clear();
        }
        self.wall_start.clear();
        self.wall_slots.clear();
        self.wall_start.push(0);
        // Walls are few: one sequential pass keeps the order trivially fixed.
        for i in 0..n {
            let old = &self.old_wall_slots
                [self.old_wall_start[i] as usize..self.old_wall_start[i + 1] as usize];
            for (w, wall) in inp.walls.iter().enumerate() {
                let (d, _) = wall.distance(&inp.kin[i].pos);
                if d < inp.kin[i].radius + inp.skin_m {
                    let mut slot = WallSlot {
                        sphere: i as u32,
                        wall: w as u32,
                        ..Default::default()
                    };
                    if let Some(o) = old.iter().find(|o| o.wall == w as u32) {
                        slot.xi = o.xi;
                    }
                    self.wall_slots.push(slot);
                }
            }
            self.wall_start.push(self.wall_slots.len() as u32);
        }
    }

    /// Non-zero tangential histories, as (owner, partner, ξ) and (sphere, wall, ξ).
    pub fn export_history(&self) -> (Vec<HistoryEntry>, Vec<HistoryEntry>) {
        let mut pairs = Vec::new();
        for i in 0..self.start.len().saturating_sub(1) {
            for k in self.start[i] as usize..self.start[i + 1] as usize {
                if self.pairs.xi[k] != Vec3::zeros() {
                    pairs.push((i as u32, self.pairs.partner[k], self.pairs.xi[k]));
                }
            }
        }
        let mut walls = Vec::new();
        for i in 0..self.wall_start.len().saturating_sub(1) {
            for w in &self.wall_slots[self.wall_start[i] as usize..self.wall_start[i + 1] as usize]
            {
                if w.xi != Vec3::zeros() {
                    walls.push((i as u32, w.wall, w.xi));
                }
            }
        }
        (pairs, walls)
    }

    /// Installs history (for instance from a checkpoint or after re-indexing) so that the
    /// next rebuild carries it into the new lists. Entries are (sphere a, sphere b, ξ on a's
    /// side); the pair's owner is decided by `levels`, flipping ξ if needed.
    pub fn install_history(
        &mut self,
        n_spheres: usize,
        levels: &LevelSet,
        pairs: &[HistoryEntry],
        walls: &[HistoryEntry],
    ) {
        let mut ordered: Vec<HistoryEntry> = pairs
            .iter()
            .map(|&(a, b, xi)| {
                let (o, p) = levels.owner_partner(a, b);
                if o == a { (o, p, xi) } else { (o, p, -xi) }
            })
            .collect();
        ordered.sort_by_key(|e| (e.0, e.1));
        self.start.clear();
        self.start.resize(n_spheres + 1, 0);
        self.pairs.clear();
        for &(o, p, xi) in &ordered {
            self.start[o as usize + 1] += 1;
            self.pairs.owner.push(o);
            self.pairs.partner.push(p);
            self.pairs.touching.push(1);
            self.pairs.xi.push(xi);
        }
        for i in 0..n_spheres {
            self.start[i + 1] += self.start[i];
        }
        let mut w: Vec<HistoryEntry> = walls.to_vec();
        w.sort_by_key(|e| (e.0, e.1));
        self.wall_start.clear();
        self.wall_start.resize(n_spheres + 1, 0);
        self.wall_slots.clear();
        for &(s, wall, xi) in &w {
            self.wall_start[s as usize + 1] += 1;
            self.wall_slots.push(WallSlot {
                sphere: s,
                wall,
                xi,
                ..Default::default()
            });
        }
        for i in 0..n_spheres {
            self.wall_start[i + 1] += self.wall_start[i];
        }
    }

    /// Number of listed sphere pairs.
    pub fn pair_count(&self) -> usize {
        self.pairs.len()
    }

    /// Bytes held by the lists (for memory reports).
    pub fn heap_bytes(&self) -> usize {
        use std::mem::size_of;
        (self.start.capacity() + self.old_start.capacity() + self.counts.capacity())
            * size_of::<u32>()
            + self.pairs.heap_bytes()
            + self.old_pairs.heap_bytes()
            + (self.wall_slots.capacity() + self.old_wall_slots.capacity()) * size_of::<WallSlot>()
            + (self.wall_start.capacity() + self.old_wall_start.capacity()) * size_of::<u32>()
    }
}
