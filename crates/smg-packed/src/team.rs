//! Two threads through one forward pass: the thread that runs it and a
//! helper that waits, spinning, for the next product to share.
//!
//! Splitting every product with `rayon::join` costs a wake-up of the other
//! pool thread each time (about 20 per denoising step). Where waking a
//! thread is slow (Web Workers blocked in `Atomics.wait`), the other half was
//! often done by the caller itself before the helper woke, and two threads
//! ran little faster than one. A [`Team`] wakes the helper once per forward
//! pass: it spins on an atomic word until the pass ends, and each product is
//! posted to it as numbered chunks of rows that both threads claim until
//! none are left. The caller never waits for a helper that has not come: it
//! claims every chunk itself. Which thread computes a chunk does not change
//! its values, so results are the same bit for bit as on one thread.

use std::cell::Cell;
use std::sync::atomic::{AtomicBool, AtomicPtr, AtomicU64, AtomicUsize, Ordering};

/// One posted product: chunk `i` is `run(i)`.
type Chunk<'a> = dyn Fn(usize) + Sync + 'a;

/// The shared state of one forward pass's two threads.
pub struct Team {
    /// Epoch (high 32 bits), chunk count (next 16) and next unclaimed chunk
    /// (low 16) of the posted product. A claim is a compare-and-swap on the
    /// whole word, so a chunk is claimed only while its own product is posted.
    state: AtomicU64,
    /// The posted product's chunk function (a `*const Chunk` erased to a thin
    /// pointer to its box on the caller's stack).
    job: AtomicPtr<&'static Chunk<'static>>,
    /// Chunks of the posted product finished.
    finished: AtomicUsize,
    /// The pass is over: the helper returns.
    done: AtomicBool,
}

const CHUNK_BITS: u32 = 16;
const MAX_CHUNKS: usize = (1 << CHUNK_BITS) - 1;

fn unpack(state: u64) -> (u64, usize, usize) {
    let mask = (1u64 << CHUNK_BITS) - 1;
    (
        state >> (2 * CHUNK_BITS),
        ((state >> CHUNK_BITS) & mask) as usize,
        (state & mask) as usize,
    )
}

fn pack(epoch: u64, count: usize, next: usize) -> u64 {
    (epoch << (2 * CHUNK_BITS)) | ((count as u64) << CHUNK_BITS) | next as u64
}

impl Default for Team {
    fn default() -> Self {
        Team::new()
    }
}

impl Team {
    /// A team with nothing posted.
    pub fn new() -> Team {
        Team {
            state: AtomicU64::new(0),
            job: AtomicPtr::new(std::ptr::null_mut()),
            finished: AtomicUsize::new(0),
            done: AtomicBool::new(false),
        }
    }

    /// Claims the next chunk of the product posted at `epoch`, if any is left.
    fn claim(&self, epoch: u64) -> Option<usize> {
        let mut s = self.state.load(Ordering::Acquire);
        loop {
            let (e, count, next) = unpack(s);
            if e != epoch || next >= count {
                return None;
            }
            match self.state.compare_exchange_weak(
                s,
                pack(e, count, next + 1),
                Ordering::AcqRel,
                Ordering::Acquire,
            ) {
                Ok(_) => return Some(next),
                Err(now) => s = now,
            }
        }
    }

    /// Runs `chunk(0..count)` on this thread and the helper, returning when
    /// every chunk is finished. Call from one thread only (the pass's own).
    pub fn run(&self, count: usize, chunk: &(dyn Fn(usize) + Sync)) {
        if count == 0 {
            return;
        }
        if count > MAX_CHUNKS {
            (0..count).for_each(chunk);
            return;
        }
        let (epoch, _, _) = unpack(self.state.load(Ordering::Relaxed));
        let epoch = (epoch + 1) & 0xFFFF_FFFF;
        // The chunk function outlives every claim: this returns only once all
        // `count` chunks are finished, and none can be claimed after that
        // (the epoch's chunks are used up).
        let erased: &'static Chunk<'static> = unsafe { std::mem::transmute(chunk) };
        let slot: *const &'static Chunk<'static> = &erased;
        self.finished.store(0, Ordering::Relaxed);
        self.job.store(slot as *mut _, Ordering::Relaxed);
        self.state.store(pack(epoch, count, 0), Ordering::Release);
        while let Some(i) = self.claim(epoch) {
            chunk(i);
            self.finished.fetch_add(1, Ordering::AcqRel);
        }
        while self.finished.load(Ordering::Acquire) < count {
            std::hint::spin_loop();
        }
    }

    /// The helper's loop: claims chunks of whatever is posted until
    /// [`Team::finish`].
    pub fn help(&self) {
        while !self.done.load(Ordering::Acquire) {
            let (epoch, count, next) = unpack(self.state.load(Ordering::Acquire));
            if next >= count {
                std::hint::spin_loop();
                continue;
            }
            // The job pointer is read before the claim; a successful claim
            // proves it is still this epoch's (a later post needs this
            // epoch's chunks finished first, and a claim of ours is not).
            let job = self.job.load(Ordering::Acquire);
            while let Some(i) = self.claim(epoch) {
                // SAFETY: claimed at `epoch`, so the caller of `run` is still
                // waiting for this chunk and `job` points at its live function.
                let f: &Chunk = unsafe { *job };
                f(i);
                self.finished.fetch_add(1, Ordering::AcqRel);
            }
        }
    }

    /// Ends the pass: the helper returns from [`Team::help`].
    pub fn finish(&self) {
        self.done.store(true, Ordering::Release);
    }
}

thread_local! {
    /// The team of the forward pass this thread is running, if any.
    static CURRENT: Cell<*const Team> = const { Cell::new(std::ptr::null()) };
}

/// Puts back the thread's previous team when dropped.
struct Reset(*const Team);

impl Drop for Reset {
    fn drop(&mut self) {
        CURRENT.with(|c| c.set(self.0));
    }
}

/// Runs `work` with `team` as this thread's team ([`share`] posts to it).
pub fn with<R>(team: &Team, work: impl FnOnce() -> R) -> R {
    let _reset = Reset(CURRENT.with(|c| c.replace(team)));
    work()
}

/// Runs `work` (one forward pass) here with a [`Team`] (feature `parallel`,
/// a pool of more than one thread, called from outside it): one pool thread
/// is woken once and spins for the products `work` shares ([`share`]),
/// instead of one wake-up per product, and `work` itself stays on the calling
/// thread (`rayon::in_place_scope`: no hand-over to the pool and back). Where
/// the caller already is a pool thread, or there is no pool, it runs here
/// alone.
pub fn pass<R: Send>(work: impl FnOnce() -> R + Send) -> R {
    #[cfg(feature = "parallel")]
    if rayon::current_thread_index().is_none() && rayon::current_num_threads() > 1 {
        let team = Team::new();
        let team = &team;
        return rayon::in_place_scope(|s| {
            s.spawn(move |_| team.help());
            let out = with(team, work);
            team.finish();
            out
        });
    }
    work()
}

/// Whether this thread runs a pass with a team.
pub fn active() -> bool {
    CURRENT.with(|c| !c.get().is_null())
}

/// Runs `chunk(0..count)` on this thread's team, or here, in order, when it
/// has none.
pub fn share(count: usize, chunk: &(dyn Fn(usize) + Sync)) {
    let team = CURRENT.with(|c| c.get());
    // SAFETY: a non-null pointer was set by `with`, whose borrow of the team
    // lasts until it resets the pointer.
    match unsafe { team.as_ref() } {
        Some(team) => {
            // A product inside a chunk runs on its thread alone (the team
            // has one product posted at a time).
            let _reset = Reset(CURRENT.with(|c| c.replace(std::ptr::null())));
            team.run(count, chunk)
        }
        None => (0..count).for_each(chunk),
    }
}

/// A raw pointer that chunks of one product share to write their own,
/// disjoint rows of its output.
#[derive(Clone, Copy)]
pub(crate) struct RowsPtr(pub(crate) *mut f32);

impl RowsPtr {
    /// The pointer `offset` values in.
    ///
    /// # Safety
    /// As for `pointer::add`.
    pub(crate) unsafe fn at(self, offset: usize) -> *mut f32 {
        self.0.add(offset)
    }
}

// SAFETY: each chunk writes only its own rows through it (see the callers).
unsafe impl Sync for RowsPtr {}
unsafe impl Send for RowsPtr {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_chunk_runs_once_with_or_without_a_helper() {
        let counts: Vec<AtomicUsize> = (0..300).map(|_| AtomicUsize::new(0)).collect();
        let team = Team::new();
        // No helper: the caller does everything.
        team.run(100, &|i| {
            counts[i].fetch_add(1, Ordering::Relaxed);
        });
        // A helper on another thread, many products in a row.
        std::thread::scope(|s| {
            s.spawn(|| team.help());
            for round in 0..200 {
                let n = 1 + round % 300;
                team.run(n, &|i| {
                    counts[i].fetch_add(1, Ordering::Relaxed);
                });
            }
            team.finish();
        });
        let expected = |i: usize| 1 + (0..200).filter(|r| i < 1 + r % 300).count();
        for (i, c) in counts.iter().enumerate() {
            let want = if i < 100 {
                expected(i)
            } else {
                expected(i) - 1
            };
            assert_eq!(c.load(Ordering::Relaxed), want, "chunk {i}");
        }
    }

    #[test]
    fn the_state_word_round_trips() {
        assert_eq!(unpack(pack(7, 300, 12)), (7, 300, 12));
        assert_eq!(
            unpack(pack(0xFFFF_FFFF, MAX_CHUNKS, MAX_CHUNKS)).0,
            0xFFFF_FFFF
        );
    }
}
