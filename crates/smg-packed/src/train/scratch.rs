//! Recycled `f32` buffers for the training step.
//!
//! A forward and backward pass allocates the same few hundred activation
//! buffers every step, each a few hundred kilobytes. From the allocator
//! each one comes zeroed (a `memset`, or fresh pages the kernel faults in
//! and clears), which `perf` put at a tenth of the step. Taken from here a
//! buffer is one the last step gave back, still in the cache, and it is
//! zeroed only when the caller asks: [`take`] is for outputs that are
//! written in full (the products overwrite theirs), [`take_zeroed`] for
//! sums. A [`super::Tape`] and the gradients [`give`] their buffers back
//! when they are dropped.
//!
//! The contents of a [`take`]n buffer are an earlier use's values, never
//! uninitialised memory, so a caller that forgot to write a value would
//! read a stale number, not undefined behaviour; the gradient tests
//! against burn autodiff would see it.

use std::sync::{Mutex, MutexGuard};

/// Buffers kept for reuse, sorted by capacity (smallest first).
static FREE: Mutex<Vec<Vec<f32>>> = Mutex::new(Vec::new());

/// At most this many buffers are kept; more are freed.
const MAX_KEPT: usize = 2048;

/// Buffers shorter than this go back to the allocator: small ones are
/// cheap to make and would only lengthen the search.
const MIN_KEPT_LEN: usize = 1024;

fn free_list() -> MutexGuard<'static, Vec<Vec<f32>>> {
    // A panic while the lock was held leaves a list of whole buffers.
    FREE.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// The kept buffer with the smallest capacity of at least `len`, or a new one.
fn with_capacity(len: usize) -> Vec<f32> {
    if len >= MIN_KEPT_LEN {
        let mut free = free_list();
        let at = free.partition_point(|v| v.capacity() < len);
        if at < free.len() {
            return free.remove(at);
        }
    }
    Vec::with_capacity(len)
}

/// A buffer of `len` values holding whatever an earlier use left (zeros
/// where it is longer than that use): for an output written in full.
pub fn take(len: usize) -> Vec<f32> {
    let mut v = with_capacity(len);
    if v.len() >= len {
        v.truncate(len);
    } else {
        v.resize(len, 0.0);
    }
    v
}

/// A buffer of `len` zeros.
pub fn take_zeroed(len: usize) -> Vec<f32> {
    let mut v = with_capacity(len);
    v.clear();
    v.resize(len, 0.0);
    v
}

/// A copy of `x` in a recycled buffer.
pub fn take_copy(x: &[f32]) -> Vec<f32> {
    let mut v = with_capacity(x.len());
    v.clear();
    v.extend_from_slice(x);
    v
}

/// Gives a buffer back for reuse.
pub fn give(v: Vec<f32>) {
    if v.capacity() < MIN_KEPT_LEN {
        return;
    }
    let mut free = free_list();
    if free.len() >= MAX_KEPT {
        return;
    }
    let at = free.partition_point(|kept| kept.capacity() < v.capacity());
    free.insert(at, v);
}

/// Gives every buffer of `vs` back.
pub fn give_all(vs: impl IntoIterator<Item = Vec<f32>>) {
    for v in vs {
        give(v);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn buffers_come_back_with_the_asked_length_and_zeroed_when_asked() {
        let mut a = take(5000);
        assert_eq!(a.len(), 5000);
        a.iter_mut().for_each(|v| *v = 7.0);
        give(a);
        let b = take(4000);
        assert_eq!(b.len(), 4000);
        give(b);
        let z = take_zeroed(4500);
        assert_eq!(z.len(), 4500);
        assert!(z.iter().all(|v| *v == 0.0));
        let c = take_copy(&[1.0, 2.0, 3.0]);
        assert_eq!(c, vec![1.0, 2.0, 3.0]);
        // A buffer longer than the one asked for is cut, one shorter grows.
        give(z);
        let long = take(6000);
        assert_eq!(long.len(), 6000);
    }
}
