//! Cell lists for neighbour search.
//!
//! Spheres are binned into cubic cells; the cell table is a hash table over cell coordinates,
//! so memory follows the number of spheres, not the volume they span (a grain thrown far
//! above the bed costs one entry, not a column of empty cells). Each item stores its cell key,
//! so a query visits a cell's own spheres exactly once even when two cells share a bucket.
//!
//! Spheres of very different sizes (fine dust, coarse grains, the lander's 10 mm spheres) go
//! to separate *levels*, each with cells sized to its own largest sphere; a sphere searches its
//! own level and every finer one (as LAMMPS' `neighbor multi`), so a fine grain never scans
//! cells sized for the lander.

use super::Vec3;
use super::body::SphereKin;

/// Cell coordinates are clamped to ±2²⁰ so that keys pack into 63 bits; a sphere beyond that
/// (kilometres away at millimetre cells) shares an edge cell and is filtered by distance.
const COORD_LIMIT: i64 = 1 << 20;

/// Integer cell coordinates of a point.
#[inline(always)]
pub fn cell_of(x: &Vec3, inv_cell: f64) -> [i64; 3] {
    let c = |v: f64| {
        let f = (v * inv_cell).floor();
        // NaN maps to 0 through `as`; the caller reports NaN positions separately.
        (f.clamp(-(COORD_LIMIT as f64), (COORD_LIMIT - 1) as f64)) as i64
    };
    [c(x.x), c(x.y), c(x.z)]
}

#[inline(always)]
fn key_of(c: [i64; 3]) -> u64 {
    let p = |v: i64| ((v + COORD_LIMIT) as u64) & 0x1F_FFFF;
    p(c[0]) | (p(c[1]) << 21) | (p(c[2]) << 42)
}

#[inline(always)]
fn bucket_of(key: u64, bits: u32) -> usize {
    (key.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> (64 - bits)) as usize
}

/// One level's hashed cell list.
#[derive(Clone, Debug, Default)]
pub struct HashGrid {
    /// Cell side, m.
    pub cell_m: f64,
    inv_cell: f64,
    bits: u32,
    bucket_start: Vec<u32>,
    items: Vec<u32>,
    keys: Vec<u64>,
    scratch_bucket: Vec<u32>,
    scratch_next: Vec<u32>,
}

impl HashGrid {
    /// Bins `members` (sphere indices) by their positions. Reuses its buffers.
    pub fn build(&mut self, cell_m: f64, members: &[u32], kin: &[SphereKin]) {
        self.cell_m = cell_m;
        self.inv_cell = 1.0 / cell_m;
        let n = members.len().max(1);
        self.bits = (usize::BITS - (2 * n - 1).leading_zeros()).clamp(4, 30);
        let nb = 1usize << self.bits;
        self.bucket_start.clear();
        self.bucket_start.resize(nb + 1, 0);
        self.scratch_bucket.clear();
        self.keys.clear();
        self.keys.resize(members.len(), 0);
        self.items.clear();
        self.items.resize(members.len(), 0);
        for &s in members {
            let k = key_of(cell_of(&kin[s as usize].pos, self.inv_cell));
            let b = bucket_of(k, self.bits);
            self.scratch_bucket.push(b as u32);
            self.bucket_start[b + 1] += 1;
        }
        for b in 0..nb {
            self.bucket_start[b + 1] += self.bucket_start[b];
        }
        // Stable counting sort: within a bucket, items keep member order.
        let mut fill: Vec<u32> = std::mem::take(&mut self.scratch_bucket);
        let mut next = std::mem::take(&mut self.scratch_next);
        next.clear();
        next.extend_from_slice(&self.bucket_start);
        for (m, &s) in members.iter().enumerate() {
            let b = fill[m] as usize;
            let slot = next[b] as usize;
            next[b] += 1;
            self.items[slot] = s;
            self.keys[slot] = key_of(cell_of(&kin[s as usize].pos, self.inv_cell));
        }
        fill.clear();
        self.scratch_bucket = fill;
        self.scratch_next = next;
    }

    /// Calls `f(sphere)` for every member whose centre lies in a cell overlapping the box
    /// `[lo, hi]`.
    #[inline]
    pub fn for_each_in_box<F: FnMut(u32)>(&self, lo: &Vec3, hi: &Vec3, mut f: F) {
        if self.items.is_empty() {
            return;
        }
        let a = cell_of(lo, self.inv_cell);
        let b = cell_of(hi, self.inv_cell);
        for cz in a[2]..=b[2] {
            for cy in a[1]..=b[1] {
                for cx in a[0]..=b[0] {
                    let key = key_of([cx, cy, cz]);
                    let bk = bucket_of(key, self.bits);
                    let (s, e) = (
                        self.bucket_start[bk] as usize,
                        self.bucket_start[bk + 1] as usize,
                    );
                    for k in s..e {
                        if self.keys[k] == key {
                            f(self.items[k]);
                        }
                    }
                }
            }
        }
    }
}

/// Assigns spheres to size levels: a new level starts where a radius exceeds twice the
/// smallest radius of the current level. Returns (level of each sphere, largest radius of
/// each level).
pub fn assign_levels(radii: &[f64]) -> (Vec<u8>, Vec<f64>) {
    let mut sorted: Vec<f64> = radii.to_vec();
    sorted.sort_by(f64::total_cmp);
    sorted.dedup();
    let mut bounds: Vec<(f64, f64)> = Vec::new(); // (min, max) per level
    for r in sorted {
        match bounds.last_mut() {
            Some((lo, hi)) if r <= 2.0 * *lo => *hi = r,
            _ => bounds.push((r, r)),
        }
    }
    let level = radii
        .iter()
        .map(|r| bounds.iter().position(|(_, hi)| r <= hi).unwrap_or(0) as u8)
        .collect();
    (level, bounds.iter().map(|b| b.1).collect())
}
