//! Small parallel building blocks whose results do not depend on the thread count.
//!
//! Element-wise work (one body, one sphere, one contact) writes only its own slots, so any
//! split across threads gives the same bits. Sums are the only place where the split could
//! leak into the result (floating-point addition is not associative); [`fixed_chunk_sum`] sums
//! fixed-size chunks in parallel and then the chunk totals in order, so the association is
//! fixed by the data size alone.

use rayon::prelude::*;

/// Bodies, spheres or contacts handed to one rayon task at the least: below this a loop runs
/// on the calling thread, so tiny worlds pay no scheduling cost.
pub const MIN_TASK_LEN: usize = 512;

/// Chunk length of deterministic reductions.
pub const REDUCE_CHUNK: usize = 4096;

/// A slice that several rayon tasks may write through at *disjoint* indices.
///
/// The hot loops write per-element results (a body's state, a contact's force) into several
/// parallel arrays at once; borrowing each array mutably per task is not expressible with
/// iterator adaptors over so many arrays, so this wrapper hands out element references. Every
/// use site documents why its indices are disjoint.
pub struct SharedMut<'a, T> {
    ptr: *mut T,
    len: usize,
    _life: std::marker::PhantomData<&'a mut [T]>,
}

// SAFETY: access is only through `unsafe` methods whose callers guarantee disjointness.
unsafe impl<T: Send> Sync for SharedMut<'_, T> {}
unsafe impl<T: Send> Send for SharedMut<'_, T> {}

impl<'a, T> SharedMut<'a, T> {
    /// Wraps a mutable slice for the duration of one parallel loop.
    pub fn new(s: &'a mut [T]) -> Self {
        SharedMut {
            ptr: s.as_mut_ptr(),
            len: s.len(),
            _life: std::marker::PhantomData,
        }
    }

    /// # Safety
    /// No other task may access index `i` during the loop.
    #[inline(always)]
    #[allow(clippy::mut_from_ref)]
    pub unsafe fn get(&self, i: usize) -> &mut T {
        debug_assert!(i < self.len);
        unsafe { &mut *self.ptr.add(i) }
    }

    /// # Safety
    /// No other task may access any index of `range` during the loop.
    #[inline(always)]
    #[allow(clippy::mut_from_ref)]
    pub unsafe fn slice(&self, range: std::ops::Range<usize>) -> &mut [T] {
        debug_assert!(range.start <= range.end && range.end <= self.len);
        unsafe {
            std::slice::from_raw_parts_mut(self.ptr.add(range.start), range.end - range.start)
        }
    }
}

/// Runs `f(i)` for every `i` in `0..n`, in parallel when `n` is large.
#[inline]
pub fn for_each_index<F: Fn(usize) + Sync + Send>(n: usize, f: F) {
    if n < 2 * MIN_TASK_LEN {
        (0..n).for_each(f);
    } else {
        (0..n)
            .into_par_iter()
            .with_min_len(MIN_TASK_LEN)
            .for_each(f);
    }
}

/// Sums `f(i)` over `0..n` with an association fixed by `n` alone (bit-identical for any
/// thread count). `T` is any additive value (f64, vectors, small arrays).
pub fn fixed_chunk_sum<T, F>(n: usize, zero: T, f: F) -> T
where
    T: Copy + Send + Sync + std::ops::Add<Output = T>,
    F: Fn(usize) -> T + Sync + Send,
{
    let chunks = n.div_ceil(REDUCE_CHUNK);
    let chunk_sum = |c: usize| {
        let lo = c * REDUCE_CHUNK;
        let hi = (lo + REDUCE_CHUNK).min(n);
        (lo..hi).fold(zero, |acc, i| acc + f(i))
    };
    if chunks <= 1 {
        return chunk_sum(0);
    }
    let partial: Vec<T> = (0..chunks).into_par_iter().map(chunk_sum).collect();
    partial.into_iter().fold(zero, |a, b| a + b)
}

/// Maximum of `f(i)` over `0..n` (max is associative, so any split gives the same result).
pub fn par_max<F: Fn(usize) -> f64 + Sync + Send>(n: usize, f: F) -> f64 {
    if n < 2 * MIN_TASK_LEN {
        (0..n).map(f).fold(0.0, f64::max)
    } else {
        (0..n)
            .into_par_iter()
            .with_min_len(MIN_TASK_LEN)
            .map(f)
            .reduce(|| 0.0, f64::max)
    }
}
