//! Verlet neighbour lists with a skin, and the contact history they carry.
//!
//! Every sphere pair closer than `r1 + r2 + skin` is listed once, under its *owner*: the finer
//! sphere's level owns cross-level pairs (a fine grain's search of a coarse grid is small,
//! the reverse large), and within a level the lower index owns. Each entry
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
    /// Accumulated rolling rotation, rad (zero without rolling resistance).
    pub roll: Vec3,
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
    /// Accumulated rolling rotation on the owner's side, rad (zero when apart, and always
    /// without rolling resistance).
    pub roll: Vec<Vec3>,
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
        self.roll.clear();
    }

    fn resize(&mut self, n: usize) {
        self.owner.resize(n, 0);
        self.partner.resize(n, 0);
        self.touching.resize(n, 0);
        self.xi.resize(n, Vec3::zeros());
        self.roll.resize(n, Vec3::zeros());
    }

    fn heap_bytes(&self) -> usize {
        use std::mem::size_of;
        (self.owner.capacity() + self.partner.capacity()) * 4
            + self.touching.capacity()
            + (self.xi.capacity() + self.roll.capacity()) * size_of::<Vec3>()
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

    /// The owner and partner of the pair {a, b} when both list: the finer sphere's, then the
    /// lower index.
    #[inline]
    pub fn owner_partner(&self, a: u32, b: u32) -> (u32, u32) {
        let (la, lb) = (self.level[a as usize], self.level[b as usize]);
        if la < lb || (la == lb && a < b) {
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
    /// Collision group of each sphere: spheres of one non-zero group have no pairs.
    pub collision_group: &'a [u32],
    /// Walls.
    pub walls: &'a [Wall],
    /// Skin, m.
    pub skin_m: f64,
    /// 1 for a sphere whose body sleeps: it lists no pairs of its own, and pairs of two
    /// sleeping spheres are not listed at all.
    pub asleep: &'a [u8],
    /// How far an isolated sphere (nothing within its skin) looks for its nearest neighbour, m:
    /// its clearance, and so how far it may fly before a rebuild, is up to this.
    pub isolated_search_m: f64,
    /// Some sphere sleeps (else coarser levels need no search: their spheres own those pairs).
    pub any_asleep: bool,
    /// Sleeping spheres within this gap of an awake one list their pairs too, so that the wave
    /// of waking spreading from a disturbance needs a rebuild only once it has crossed this, m.
    pub halo_m: f64,
}

/// All contact lists, double-buffered so that a rebuild can carry history over without
/// allocating once capacities have grown.
#[derive(Debug, Default)]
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
    /// Per sphere: the smallest gap to any sphere or wall it has no listed pair with (at least
    /// the skin), m. A rebuild is due when some sphere has moved half its clearance.
    pub clearance: Vec<f64>,
    frozen: FrozenHistory,
    listing: Vec<u8>,
    listing_flags: Vec<std::sync::atomic::AtomicU8>,
    chunk_partners: Vec<Vec<u32>>,
}

/// Spheres per task of the neighbour search (fixed, so the lists do not depend on threads).
const BUILD_CHUNK: usize = 1024;

/// Tangential histories of contacts between sleeping bodies, kept out of the lists (nothing
/// is evaluated between two sleeping bodies) and handed back, once, when one of them wakes.
#[derive(Clone, Debug, Default)]
struct FrozenHistory {
    start: Vec<u32>,
    partner: Vec<u32>,
    xi: Vec<Vec3>,
    roll: Vec<Vec3>,
    used: Vec<bool>,
}

/// A contact's history in index form: (owner or sphere, partner or wall, ξ, rolling
/// rotation).
pub type HistoryEntry = (u32, u32, Vec3, Vec3);

/// The frozen store during a rebuild: entries are read and marked used by the task of the
/// pair's listed owner.
struct FrozenView<'a> {
    start: &'a [u32],
    partner: &'a [u32],
    xi: &'a [Vec3],
    roll: &'a [Vec3],
    used: SharedMut<'a, bool>,
}

impl FrozenView<'_> {
    /// Takes the unused frozen history of pair (i, j), stored under either sphere: ξ and the
    /// rolling rotation on i's side.
    #[inline]
    fn take(&self, i: usize, j: u32) -> Option<(Vec3, Vec3)> {
        let find = |o: usize, p: u32| {
            if o + 1 >= self.start.len() {
                return None;
            }
            let (s, e) = (self.start[o] as usize, self.start[o + 1] as usize);
            // SAFETY: a pair is listed under one owner, so one task alone looks at this entry.
            self.partner[s..e]
                .binary_search(&p)
                .ok()
                .map(|k| s + k)
                .filter(|&k| !unsafe { *self.used.get(k) })
        };
        let (k, x) = match find(i, j) {
            Some(k) => (k, (self.xi[k], self.roll[k])),
            None => {
                let k = find(j as usize, i as u32)?;
                (k, (-self.xi[k], -self.roll[k]))
            }
        };
        // SAFETY: as above.
        unsafe { *self.used.get(k) = true };
        Some(x)
    }
}

impl ContactLists {
    /// Calls `f(j)` for every sphere `j` that `i` owns a listed pair with, in a fixed order, and
    /// returns the smallest gap to a sphere within the searched boxes that is not within the
    /// skin (computed only when `extra_reach_m > 0`), and how many spheres are within the skin
    /// (owned by `i` or not).
    ///
    /// A sphere *lists* if it is awake or lies within the halo of an awake one. A pair is
    /// listed if at least one of its spheres lists (two non-listing sleepers have no pair), and
    /// belongs to the finer sphere's level, then to the lower index, so a sphere searches only
    /// its own and coarser levels: a few cells each, where a coarse sphere searching the grid
    /// of fine ones visits hundreds. Listing the sleepers next to awake ones means that when
    /// one of them wakes, its pairs are there already: no rebuild is needed.
    #[inline]
    fn for_each_candidate<F: FnMut(u32)>(
        i: usize,
        inp: &BuildInput,
        levels: &LevelSet,
        listing: &[u8],
        extra_reach_m: f64,
        mut f: F,
    ) -> (f64, u32) {
        let mut nearest = f64::INFINITY;
        let mut near = 0u32;
        let lists = listing[i] != 0;
        let xi = inp.kin[i].pos;
        let ri = inp.kin[i].radius;
        let li = levels.level[i] as usize;
        let bi = inp.body[i];
        let gi = inp.collision_group[i];
        let want_gap = extra_reach_m > 0.0;
        // Finer levels own their pairs with this sphere: only the clearance search, which
        // needs every neighbour, looks at them.
        let first = if want_gap { 0 } else { li };
        for lb in first..levels.grids.len() {
            let finer = lb < li;
            let reach = ri + levels.max_radius_m[lb] + inp.skin_m + extra_reach_m;
            let lo = xi - Vec3::repeat(reach);
            let hi = xi + Vec3::repeat(reach);
            levels.grids[lb].for_each_in_box(&lo, &hi, |j| {
                let ju = j as usize;
                if ju == i || inp.body[ju] == bi || (gi != 0 && inp.collision_group[ju] == gi) {
                    return;
                }
                if !lists && listing[ju] == 0 {
                    return;
                }
                let mine = !finer && (lb > li || ju > i);
                let rs = ri + inp.kin[ju].radius;
                let d2 = (xi - inp.kin[ju].pos).norm_squared();
                let cut = rs + inp.skin_m;
                if d2 < cut * cut {
                    near += 1;
                    if mine {
                        f(j);
                    }
                } else if want_gap {
                    nearest = nearest.min(d2.sqrt() - rs);
                }
            });
        }
        (nearest, near)
    }

    /// The history of old pair `k`: ξ, the rolling rotation and whether it is touching or has
    /// a history.
    #[inline]
    fn old_entry(pairs: &PairArrays, k: usize) -> (Vec3, Vec3, bool) {
        (
            pairs.xi[k],
            pairs.roll[k],
            pairs.touching[k] != 0
                || pairs.xi[k] != Vec3::zeros()
                || pairs.roll[k] != Vec3::zeros(),
        )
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
        // Pass 0: which spheres list (awake ones and the sleepers in their halo).
        self.listing.clear();
        if inp.any_asleep {
            use std::sync::atomic::{AtomicU8, Ordering::Relaxed};
            self.listing_flags.clear();
            self.listing_flags.resize_with(n, || AtomicU8::new(0));
            let flags = &self.listing_flags;
            // Each sphere looks at coarser levels only, an awake one at its own level too (every
            // awake-sleeper pair is still seen, from its finer or its awake side), and marks
            // the sleeper of each such pair.
            for_each_index(n, |i| {
                let awake = inp.asleep[i] == 0;
                if awake {
                    flags[i].store(1, Relaxed);
                }
                let xi = inp.kin[i].pos;
                let ri = inp.kin[i].radius;
                let halo = inp.halo_m.max(inp.skin_m);
                let li = levels.level[i] as usize;
                for lb in li + usize::from(!awake)..levels.grids.len() {
                    let reach = ri + levels.max_radius_m[lb] + halo;
                    let (lo, hi) = (xi - Vec3::repeat(reach), xi + Vec3::repeat(reach));
                    levels.grids[lb].for_each_in_box(&lo, &hi, |j| {
                        let ju = j as usize;
                        if (inp.asleep[ju] == 0) == awake {
                            return;
                        }
                        let cut = ri + inp.kin[ju].radius + halo;
                        if (xi - inp.kin[ju].pos).norm_squared() < cut * cut {
                            flags[if awake { ju } else { i }].store(1, Relaxed);
                        }
                    });
                }
            });
            self.listing.extend(flags.iter().map(|f| f.load(Relaxed)));
        } else {
            self.listing.resize(n, 1);
        }
        let listing = &self.listing;
        // Pass 1, one search per sphere: candidates into per-chunk buffers (fixed chunks, so
        // the result does not depend on the thread count), counts, clearances.
        self.counts.clear();
        self.counts.resize(n, 0);
        self.clearance.clear();
        self.clearance.resize(n, f64::INFINITY);
        let chunks = n.div_ceil(BUILD_CHUNK);
        self.chunk_partners.resize_with(chunks, Vec::new);
        {
            let counts = SharedMut::new(&mut self.counts);
            let clearance = SharedMut::new(&mut self.clearance);
            let run = |(c, buf): (usize, &mut Vec<u32>)| {
                buf.clear();
                for i in c * BUILD_CHUNK..((c + 1) * BUILD_CHUNK).min(n) {
                    let before = buf.len();
                    let (_, near) =
                        Self::for_each_candidate(i, inp, levels, listing, 0.0, |j| buf.push(j));
                    if listing[i] == 0 {
                        // A sleeper far from anything awake: it does not move, so it needs no
                        // clearance and no wall list; it owns its pairs with listing spheres.
                        // SAFETY: index i belongs to chunk c only.
                        unsafe { *counts.get(i) = (buf.len() - before) as u32 };
                        continue;
                    }
                    let mut gap = inp.skin_m;
                    let wall_gap = inp
                        .walls
                        .iter()
                        .map(|w| w.distance(&inp.kin[i].pos).0 - inp.kin[i].radius)
                        .fold(f64::INFINITY, f64::min);
                    if near == 0 && wall_gap >= inp.skin_m && inp.isolated_search_m > inp.skin_m {
                        // Nothing near: look further, so that a grain in free flight can fly a
                        // long way between rebuilds.
                        // (The first search saw only this level and coarser ones: a finer
                        // sphere within the skin shows up here, and then the grain is not
                        // isolated after all.)
                        let extra = inp.isolated_search_m - inp.skin_m;
                        let (nearest, near_any) =
                            Self::for_each_candidate(i, inp, levels, listing, extra, |_| {});
                        if near_any == 0 {
                            gap = nearest.min(inp.isolated_search_m);
                        }
                    }
                    // SAFETY: index i belongs to chunk c only.
                    unsafe {
                        *counts.get(i) = (buf.len() - before) as u32;
                        *clearance.get(i) = gap.min(wall_gap).max(inp.skin_m);
                    }
                }
            };
            if chunks <= 1 {
                self.chunk_partners.iter_mut().enumerate().for_each(run);
            } else {
                use rayon::prelude::*;
                self.chunk_partners.par_iter_mut().enumerate().for_each(run);
            }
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
        // Pass 2: copy, sort each owner's segment, carry history (from the old lists, else from
        // the frozen store).
        {
            let owner = SharedMut::new(&mut self.pairs.owner);
            let partner = SharedMut::new(&mut self.pairs.partner);
            let touching = SharedMut::new(&mut self.pairs.touching);
            let xi = SharedMut::new(&mut self.pairs.xi);
            let roll = SharedMut::new(&mut self.pairs.roll);
            let FrozenHistory {
                start: f_start,
                partner: f_partner,
                xi: f_xi,
                roll: f_roll,
                used: f_used,
            } = &mut self.frozen;
            let frozen = FrozenView {
                start: f_start,
                partner: f_partner,
                xi: f_xi,
                roll: f_roll,
                used: SharedMut::new(f_used),
            };
            let (start, old_start, old) = (&self.start, &self.old_start, &self.old_pairs);
            let bufs = &self.chunk_partners;
            for_each_index(chunks, |c| {
                let lo = c * BUILD_CHUNK;
                let hi = ((c + 1) * BUILD_CHUNK).min(n);
                let (s0, s1) = (start[lo] as usize, start[hi] as usize);
                // SAFETY: chunk c writes only the segments of its own spheres, [s0, s1).
                unsafe { partner.slice(s0..s1) }.copy_from_slice(&bufs[c]);
                for i in lo..hi {
                    let (s, e) = (start[i] as usize, start[i + 1] as usize);
                    if s == e {
                        continue;
                    }
                    let (seg, seg_xi, seg_roll, seg_touch) = unsafe {
                        (
                            partner.slice(s..e),
                            xi.slice(s..e),
                            roll.slice(s..e),
                            touching.slice(s..e),
                        )
                    };
                    unsafe { owner.slice(s..e) }.fill(i as u32);
                    seg.sort_unstable();
                    // A pair keeps its owner (the finer sphere, then the lower index): its old
                    // entry is found by walking i's old segment, sorted too, alongside. (The
                    // levels, and so the owners, change only where the history is re-installed
                    // under the new owners: `install_history`.)
                    let (o0, o1) = if i + 1 < old_start.len() {
                        (old_start[i] as usize, old_start[i + 1] as usize)
                    } else {
                        (0, 0)
                    };
                    let mut o = o0;
                    for (k, &j) in seg.iter().enumerate() {
                        while o < o1 && old.partner[o] < j {
                            o += 1;
                        }
                        let carried =
                            (o < o1 && old.partner[o] == j).then(|| Self::old_entry(old, o));
                        if let Some((x, r, t)) = carried {
                            seg_xi[k] = x;
                            seg_roll[k] = r;
                            // A carried history marks the pair as touching: the next force pass
                            // clears both if it is not.
                            seg_touch[k] = t as u8;
                        } else if let Some((x, r)) = frozen.take(i, j) {
                            seg_xi[k] = x;
                            seg_roll[k] = r;
                            seg_touch[k] = 1;
                        }
                    }
                }
            });
        }
        self.rebuild_walls(inp);
    }

    /// True if sphere `i` listed its pairs at the last rebuild (awake, or touching an awake
    /// sphere): it can wake without a rebuild.
    pub fn is_listing(&self, i: usize) -> bool {
        self.listing.get(i).is_some_and(|&l| l != 0)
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
            if self.listing.get(i).is_none_or(|&l| l == 0) {
                self.wall_start.push(self.wall_slots.len() as u32);
                continue;
            }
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
                        slot.roll = o.roll;
                    }
                    self.wall_slots.push(slot);
                }
            }
            self.wall_start.push(self.wall_slots.len() as u32);
        }
    }

    /// The frozen histories still waiting, and the non-zero listed ones of the pairs `listed`
    /// accepts, as (lower sphere, higher sphere, ξ on the lower's side), sorted by pair. A pair
    /// that is both (listed in a halo and frozen earlier) keeps the listed, newer history.
    fn histories_newest_first(&self, listed: impl Fn(u32, u32) -> bool) -> Vec<HistoryEntry> {
        let canon = |a: u32, b: u32, xi: Vec3, r: Vec3| {
            if a < b {
                (a, b, xi, r)
            } else {
                (b, a, -xi, -r)
            }
        };
        let mut all: Vec<(HistoryEntry, bool)> = Vec::new();
        let f = &self.frozen;
        for i in 0..f.start.len().saturating_sub(1) {
            for k in f.start[i] as usize..f.start[i + 1] as usize {
                if !f.used[k] {
                    all.push((canon(i as u32, f.partner[k], f.xi[k], f.roll[k]), false));
                }
            }
        }
        let p = &self.pairs;
        for i in 0..self.start.len().saturating_sub(1) {
            for k in self.start[i] as usize..self.start[i + 1] as usize {
                let j = p.partner[k];
                if (p.xi[k] != Vec3::zeros() || p.roll[k] != Vec3::zeros()) && listed(i as u32, j) {
                    all.push((canon(i as u32, j, p.xi[k], p.roll[k]), true));
                }
            }
        }
        // Listed (true) sorts after frozen (false): keep the last of each pair.
        all.sort_by_key(|(e, listed)| (e.0, e.1, *listed));
        let mut kept = Vec::with_capacity(all.len());
        for (idx, (e, _)) in all.iter().enumerate() {
            if all
                .get(idx + 1)
                .is_none_or(|(n, _)| (n.0, n.1) != (e.0, e.1))
            {
                kept.push(*e);
            }
        }
        kept
    }

    /// Non-zero tangential histories, as (owner, partner, ξ) and (sphere, wall, ξ), frozen ones
    /// included.
    pub fn export_history(&self) -> (Vec<HistoryEntry>, Vec<HistoryEntry>) {
        let pairs = self.histories_newest_first(|_, _| true);
        let mut walls = Vec::new();
        for i in 0..self.wall_start.len().saturating_sub(1) {
            for w in &self.wall_slots[self.wall_start[i] as usize..self.wall_start[i + 1] as usize]
            {
                if w.xi != Vec3::zeros() || w.roll != Vec3::zeros() {
                    walls.push((i as u32, w.wall, w.xi, w.roll));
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
        self.frozen = FrozenHistory::default();
        let mut ordered: Vec<HistoryEntry> = pairs
            .iter()
            .map(|&(a, b, xi, r)| {
                let (o, p) = levels.owner_partner(a, b);
                if o == a {
                    (o, p, xi, r)
                } else {
                    (o, p, -xi, -r)
                }
            })
            .collect();
        ordered.sort_by_key(|e| (e.0, e.1));
        self.start.clear();
        self.start.resize(n_spheres + 1, 0);
        self.pairs.clear();
        for &(o, p, xi, r) in &ordered {
            self.start[o as usize + 1] += 1;
            self.pairs.owner.push(o);
            self.pairs.partner.push(p);
            self.pairs.touching.push(1);
            self.pairs.xi.push(xi);
            self.pairs.roll.push(r);
        }
        for i in 0..n_spheres {
            self.start[i + 1] += self.start[i];
        }
        let mut w: Vec<HistoryEntry> = walls.to_vec();
        w.sort_by_key(|e| (e.0, e.1));
        self.wall_start.clear();
        self.wall_start.resize(n_spheres + 1, 0);
        self.wall_slots.clear();
        for &(s, wall, xi, roll) in &w {
            self.wall_start[s as usize + 1] += 1;
            self.wall_slots.push(WallSlot {
                sphere: s,
                wall,
                xi,
                roll,
                ..Default::default()
            });
        }
        for i in 0..n_spheres {
            self.wall_start[i + 1] += self.wall_start[i];
        }
    }

    /// Moves the histories of the listed pairs whose spheres both sleep into the frozen store,
    /// where they wait until one of the two wakes. Call after putting bodies to
    /// sleep and before the next rebuild.
    pub fn freeze_sleeping_pairs(&mut self, n_spheres: usize, asleep: &[u8]) {
        // Entries still waiting in the store stay; listed pairs of two sleepers join them.
        let kept =
            self.histories_newest_first(|i, j| asleep[i as usize] != 0 && asleep[j as usize] != 0);
        let f = &mut self.frozen;
        f.start.clear();
        f.start.resize(n_spheres + 1, 0);
        f.partner.clear();
        f.xi.clear();
        f.roll.clear();
        for &(o, p, xi, r) in &kept {
            f.start[o as usize + 1] += 1;
            f.partner.push(p);
            f.xi.push(xi);
            f.roll.push(r);
        }
        for i in 0..n_spheres {
            f.start[i + 1] += f.start[i];
        }
        f.used.clear();
        f.used.resize(kept.len(), false);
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
            + self.clearance.capacity() * size_of::<f64>()
            + self.frozen.partner.capacity() * (4 + 2 * size_of::<Vec3>() + 1)
    }
}
