//! Reusable per-thread scratch buffers for the derivative defaults and the
//! discretizers, so that they allocate only on their first call.

use std::cell::RefCell;

thread_local! {
    static POOL: RefCell<Vec<Vec<f64>>> = const { RefCell::new(Vec::new()) };
}

/// Runs `f` with a zeroed-or-stale buffer of `len` floats taken from a
/// per-thread pool. Nested calls take different buffers; after warm-up no
/// call allocates.
pub(crate) fn with_scratch<R>(len: usize, f: impl FnOnce(&mut [f64]) -> R) -> R {
    let mut buf = POOL.with(|p| p.borrow_mut().pop()).unwrap_or_default();
    if buf.len() < len {
        buf.resize(len, 0.0);
    }
    let r = f(&mut buf[..len]);
    POOL.with(|p| p.borrow_mut().push(buf));
    r
}

/// Makes the calling thread's pool hold at least `count` buffers of at
/// least `len` floats each, so that nested calls up to that depth and size
/// never allocate (a controller that must not allocate per step calls it
/// once).
pub(crate) fn reserve(count: usize, len: usize) {
    POOL.with(|p| {
        let mut pool = p.borrow_mut();
        for buf in pool.iter_mut() {
            if buf.len() < len {
                buf.resize(len, 0.0);
            }
        }
        while pool.len() < count {
            pool.push(vec![0.0; len]);
        }
    });
}

/// A bound on the floats one scratch buffer of the derivative defaults and
/// discretizers takes for `n` states, `m` controls and `p` noise channels
/// (the finite-difference second derivatives take the most).
pub(crate) fn bound(n: usize, m: usize, p: usize) -> usize {
    let d = n + m;
    let second = 2 * d * d * (n + 1) + 3 * d;
    let discretizer = 3 * n * n + 3 * n * m + 2 * n;
    let noise = p * d * (d + 1);
    second.max(discretizer).max(noise) + d
}
