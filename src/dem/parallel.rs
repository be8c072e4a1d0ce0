//! Small parallel building blocks whose results do not depend on the thread count.
//!
//! Element-wise work (one body, one sphere, one contact) writes only its own slots, so any
//! split across threads gives the same bits. Sums are the only place where the split could
//! leak into the result (floating-point addition is not associative); [`fixed_chunk_sum`] sums
//! fixed-size chunks in parallel and then the chunk totals in order, so the association is
//! fixed by the data size alone.
//!
//! A step's two passes run on a [`Team`]: the pool's threads held spinning through a run of
//! steps, claiming blocks from one counter, instead of rayon loops whose idle workers fall
//! asleep between the passes.

use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};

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

    /// Number of elements.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether the slice is empty.
    pub fn is_empty(&self) -> bool {
        self.len == 0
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

/// A pool's threads held awake through a run of steps, so that each parallel pass of a step
/// starts on every thread within a spin.
///
/// A step has two parallel passes (forces, then bodies) a few hundred microseconds apart. With
/// plain rayon loops a worker that runs out of work goes to sleep between them and must be
/// woken by the next, which costs tens of microseconds on a busy machine and left the second
/// thread idle for part of every pass. Inside [`with_team`] the other threads spin instead:
/// the calling thread (the *leader*) runs the step's serial parts and publishes each pass as a
/// block count and a closure; the threads claim blocks from the two ends of one atomic word
/// (the leader from the front, the helpers from the back) until none is left, and the leader
/// returns when all are done. Which thread runs a block never changes its result. While no
/// pass is running the helpers run any rayon work the leader spawns (the neighbour rebuild's
/// loops), so nothing else loses them. A world of one block runs without helpers.
pub struct Team {
    /// The current pass: epoch (bits 32..64), the first unclaimed block (16..32) and one past
    /// the last (0..16).
    word: Padded<AtomicU64>,
    /// Blocks of the current pass finished.
    done: Padded<AtomicUsize>,
    /// The current pass's closure; written by the leader before it publishes the pass.
    job: std::cell::UnsafeCell<Option<*const (dyn Fn(usize) + Sync)>>,
    /// Helpers that have started their loop.
    arrived: AtomicUsize,
    quit: AtomicBool,
    panicked: AtomicBool,
    helpers: usize,
    leader: Option<usize>,
    /// Nanoseconds the leader spent running blocks, the helpers together, and the leader's
    /// wall time inside passes (from publishing a pass to its last block done): what a run's
    /// threads did and how long they waited, see [`TeamTimes`].
    leader_busy_ns: Padded<AtomicU64>,
    helpers_busy_ns: Padded<AtomicU64>,
    in_passes_ns: AtomicU64,
}

/// Where a team's threads spent a run's parallel passes. Busy time is wall time inside
/// blocks (a thread the hypervisor or the OS took off its core still counts as busy), so a
/// thread's waiting is `in_passes − busy`, and `leader_busy + helpers_busy` against the
/// one-thread busy time of the same work is how much slower each thread ran beside the others.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TeamTimes {
    /// The leader's wall time inside passes.
    pub in_passes: std::time::Duration,
    /// Time the leader ran blocks.
    pub leader_busy: std::time::Duration,
    /// Time the helpers ran blocks, summed over the helpers.
    pub helpers_busy: std::time::Duration,
}

impl std::ops::AddAssign for TeamTimes {
    fn add_assign(&mut self, o: TeamTimes) {
        self.in_passes += o.in_passes;
        self.leader_busy += o.leader_busy;
        self.helpers_busy += o.helpers_busy;
    }
}

/// A value on its own cache line (the counters that every thread polls).
#[repr(align(64))]
struct Padded<T>(T);

impl<T> std::ops::Deref for Padded<T> {
    type Target = T;
    fn deref(&self) -> &T {
        &self.0
    }
}

// SAFETY: `job` is written only by the leader while no pass is running (no helper can claim a
// block, hence none reads it) and read by a helper only while it holds a claimed, unfinished
// block of the pass that published it; the word's release/acquire orders the two.
unsafe impl Sync for Team {}

/// Which end of a pass's blocks a thread takes from: the leader works up from the first, the
/// helpers down from the last, so each thread meets mostly the same blocks (the same spheres'
/// data) in every pass and step, while the split still follows the work.
#[derive(Clone, Copy)]
enum End {
    Front,
    Back,
}

/// Most blocks in one pass (the word's 16-bit fields); larger counts run in rounds.
const MAX_PASS_BLOCKS: usize = 0xFFFF;

/// Idle polls a waiting thread spins through before it yields its core between polls.
const SPINS_BEFORE_YIELD: u32 = 1 << 14;

impl Team {
    fn new(helpers: usize) -> Self {
        Team {
            word: Padded(AtomicU64::new(0)),
            done: Padded(AtomicUsize::new(0)),
            job: std::cell::UnsafeCell::new(None),
            arrived: AtomicUsize::new(0),
            quit: AtomicBool::new(false),
            panicked: AtomicBool::new(false),
            helpers,
            leader: rayon::current_thread_index(),
            leader_busy_ns: Padded(AtomicU64::new(0)),
            helpers_busy_ns: Padded(AtomicU64::new(0)),
            in_passes_ns: AtomicU64::new(0),
        }
    }

    /// The passes' times so far (read by the leader between passes).
    pub fn times(&self) -> TeamTimes {
        let d = |a: &AtomicU64| std::time::Duration::from_nanos(a.load(Ordering::Acquire));
        TeamTimes {
            in_passes: d(&self.in_passes_ns),
            leader_busy: d(&self.leader_busy_ns),
            helpers_busy: d(&self.helpers_busy_ns),
        }
    }

    /// Threads that run the passes (the leader and its helpers).
    pub fn threads(&self) -> usize {
        self.helpers + 1
    }

    /// Runs `f(block)` for every block in `0..n` on all the team's threads; returns when all
    /// are done. Called by the leader only.
    pub fn for_each(&self, n: usize, f: &(dyn Fn(usize) + Sync)) {
        if self.helpers == 0 || n <= 1 {
            let t = std::time::Instant::now();
            (0..n).for_each(f);
            let ns = elapsed_ns(t);
            self.leader_busy_ns.fetch_add(ns, Ordering::Relaxed);
            self.in_passes_ns.fetch_add(ns, Ordering::Relaxed);
            return;
        }
        let mut first = 0;
        while first < n {
            let len = (n - first).min(MAX_PASS_BLOCKS);
            let shifted = |i: usize| f(first + i);
            self.pass(len, &shifted);
            first += len;
        }
    }

    fn pass(&self, n: usize, f: &(dyn Fn(usize) + Sync)) {
        let t = std::time::Instant::now();
        // SAFETY: the pointer outlives its use: this function returns only when every block
        // is done, after which no helper can claim a block of this pass (see `claim`).
        let erased: *const (dyn Fn(usize) + Sync) = unsafe { std::mem::transmute(f) };
        unsafe { *self.job.get() = Some(erased) };
        self.done.store(0, Ordering::Relaxed);
        let epoch = (self.word.load(Ordering::Relaxed) >> 32).wrapping_add(1) & 0xFFFF_FFFF;
        self.word.store(epoch << 32 | n as u64, Ordering::Release);
        while let Some(i) = self.claim(End::Front) {
            self.run_block(f, i, &self.leader_busy_ns);
        }
        wait_until(|| self.done.load(Ordering::Acquire) >= n);
        self.in_passes_ns
            .fetch_add(elapsed_ns(t), Ordering::Relaxed);
        if self.panicked.load(Ordering::Acquire) {
            panic!("a worker thread panicked in a parallel pass");
        }
    }

    /// Claims the next block of the current pass, if one is left. A claim is a
    /// compare-and-swap of the whole word, so it can only succeed for the pass that is
    /// running, before its last block is handed out.
    fn claim(&self, end: End) -> Option<usize> {
        let mut w = self.word.load(Ordering::Acquire);
        loop {
            let (front, back) = ((w >> 16) & 0xFFFF, w & 0xFFFF);
            if front >= back {
                return None;
            }
            let (next, i) = match end {
                End::Front => (w + (1 << 16), front),
                End::Back => (w - 1, back - 1),
            };
            match self
                .word
                .compare_exchange_weak(w, next, Ordering::AcqRel, Ordering::Acquire)
            {
                Ok(_) => return Some(i as usize),
                Err(now) => w = now,
            }
        }
    }

    /// Runs one claimed block, adds its wall time to `busy_ns` and counts it done. A panic
    /// is caught and recorded (the leader raises it once every block is done: until then
    /// other threads may still use the pass's closure, which lives on the leader's stack).
    fn run_block(&self, f: &(dyn Fn(usize) + Sync), i: usize, busy_ns: &AtomicU64) {
        let t = std::time::Instant::now();
        if std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| f(i))).is_err() {
            self.panicked.store(true, Ordering::Release);
        }
        // Before the block is counted done, so the leader reads it once the pass is over.
        busy_ns.fetch_add(elapsed_ns(t), Ordering::Relaxed);
        self.done.fetch_add(1, Ordering::Release);
    }

    /// A helper's loop: claim blocks of whatever pass is running, run other rayon work in
    /// between, until the leader is done.
    fn help(&self) {
        thread_local!(static HELPING: std::cell::Cell<bool> = const { std::cell::Cell::new(false) });
        self.arrived.fetch_add(1, Ordering::Release);
        if rayon::current_thread_index() == self.leader || HELPING.get() {
            // The leader itself picked this task up (it must not spin on its own passes), or
            // a helper did, through `rayon::yield_now`, while already helping.
            return;
        }
        HELPING.set(true);
        let mut idle = 0u32;
        while !self.quit.load(Ordering::Acquire) {
            if let Some(i) = self.claim(End::Back) {
                // SAFETY: block i of the running pass is claimed and not done, so the leader
                // is waiting in `pass` and the closure it published is alive.
                let f = unsafe { (*self.job.get()).expect("a pass publishes its closure") };
                self.run_block(unsafe { &*f }, i, &self.helpers_busy_ns);
                idle = 0;
                continue;
            }
            if let Some(rayon::Yield::Executed) = rayon::yield_now() {
                idle = 0;
                continue;
            }
            idle = idle.saturating_add(1);
            pause(idle);
        }
        HELPING.set(false);
    }
}

/// One idle poll of a waiting thread, the `polls`-th in a row: a spin hint at first, then a
/// yield of the core to the OS (so that an oversubscribed machine is not starved by spinning).
fn pause(polls: u32) {
    if polls < SPINS_BEFORE_YIELD {
        std::hint::spin_loop();
    } else {
        std::thread::yield_now();
    }
}

/// Nanoseconds since `t` (saturating: a run longer than 584 years is not expected).
fn elapsed_ns(t: std::time::Instant) -> u64 {
    u64::try_from(t.elapsed().as_nanos()).unwrap_or(u64::MAX)
}

/// Polls `ready` until it holds, pausing between polls.
fn wait_until(ready: impl Fn() -> bool) {
    let mut polls = 0u32;
    while !ready() {
        polls = polls.saturating_add(1);
        pause(polls);
    }
}

/// Runs `body` with a [`Team`] of `threads` of the current rayon pool's threads (at most all
/// of them; the calling thread leads; call it inside `pool.install`). The helpers spin until
/// `body` returns, so keep `body` to the run of steps itself.
pub fn with_team<R: Send>(threads: usize, body: impl FnOnce(&Team) -> R + Send) -> R {
    let helpers = threads.min(rayon::current_num_threads()).saturating_sub(1);
    let team = Team::new(helpers);
    if helpers == 0 {
        return body(&team);
    }
    /// Releases the helpers however `body` ends (a panic included), so the scope can close.
    struct Release<'a>(&'a Team);
    impl Drop for Release<'_> {
        fn drop(&mut self) {
            self.0.quit.store(true, Ordering::Release);
        }
    }
    rayon::scope(|s| {
        let team = &team;
        let _release = Release(team);
        for _ in 0..helpers {
            s.spawn(move |_| team.help());
        }
        // Wait for the helpers to take their tasks before anything here can wait on rayon
        // work (which could make this thread pick a helper task up itself).
        wait_until(|| team.arrived.load(Ordering::Acquire) >= helpers);
        body(team)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pool(threads: usize) -> rayon::ThreadPool {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
    }

    /// Every block of every pass runs exactly once, on 1, 2 and 3 threads, for pass sizes
    /// from none to more than one round of the word's 16-bit counter; rayon loops run between
    /// the passes (the helpers take part in them) and give the sum they must.
    #[test]
    fn team_runs_every_block_once() {
        for threads in [1, 2, 3] {
            pool(threads).install(|| {
                with_team(threads, |team| {
                    assert_eq!(team.threads(), threads);
                    for n in [0, 1, 2, 7, 64, 1000, MAX_PASS_BLOCKS + 3] {
                        let hits: Vec<AtomicUsize> = (0..n).map(|_| AtomicUsize::new(0)).collect();
                        team.for_each(n, &|i| {
                            hits[i].fetch_add(1, Ordering::Relaxed);
                        });
                        let once = hits.iter().all(|h| h.load(Ordering::Relaxed) == 1);
                        assert!(once, "{threads} threads, {n} blocks");
                        let total: u64 = (0..n as u64).into_par_iter().sum();
                        assert_eq!(total, (n as u64) * (n as u64).saturating_sub(1) / 2);
                    }
                })
            });
        }
    }

    /// Two threads really share a pass: with blocks that wait for each other, one thread
    /// alone could never finish it.
    #[test]
    fn team_helpers_take_blocks() {
        pool(2).install(|| {
            with_team(2, |team| {
                let started = AtomicUsize::new(0);
                let deadline = std::time::Instant::now() + std::time::Duration::from_secs(30);
                team.for_each(2, &|_| {
                    started.fetch_add(1, Ordering::AcqRel);
                    while started.load(Ordering::Acquire) < 2 {
                        assert!(
                            std::time::Instant::now() < deadline,
                            "no helper took a block"
                        );
                        std::hint::spin_loop();
                    }
                });
            })
        });
    }

    /// The team's times account for its blocks: each of 16 blocks spins for at least 2 ms,
    /// so the threads' busy time sums to at least 32 ms, no thread is busy longer than the
    /// leader's time inside the pass, and on one thread busy and in-pass time are the same.
    #[test]
    fn team_times_account_for_blocks() {
        let block = std::time::Duration::from_millis(2);
        for threads in [1, 2] {
            let times = pool(threads).install(|| {
                with_team(threads, |team| {
                    team.for_each(16, &|_| {
                        let t = std::time::Instant::now();
                        while t.elapsed() < block {
                            std::hint::spin_loop();
                        }
                    });
                    team.times()
                })
            });
            let busy = times.leader_busy + times.helpers_busy;
            assert!(busy >= 16 * block, "{threads} threads: {times:?}");
            assert!(times.leader_busy <= times.in_passes, "{threads}: {times:?}");
            if threads == 1 {
                assert_eq!(times.helpers_busy, std::time::Duration::ZERO);
                assert_eq!(times.leader_busy, times.in_passes);
            } else {
                assert!(times.helpers_busy <= times.in_passes, "{times:?}");
            }
        }
    }

    /// A panic in a block (whichever thread runs it) reaches the leader once the pass is
    /// over, and the team still lets its scope close.
    #[test]
    fn team_passes_on_a_panic() {
        for bad in [0, 40, 63] {
            let caught = std::panic::catch_unwind(|| {
                pool(2).install(|| {
                    with_team(2, |team| {
                        team.for_each(64, &|i| {
                            if i == bad {
                                panic!("block {bad}");
                            }
                        })
                    })
                })
            });
            assert!(caught.is_err(), "block {bad}");
        }
    }
}
