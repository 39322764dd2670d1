//! The number of threads the solver may use: cell-parallel assembly
//! ([`crate::fem::assembly`]) and faer's parallel factorisation (`Par::Rayon`, which runs on
//! rayon's global pool). One by default, so that every figure is a one-thread figure unless
//! a run asks for more (`eulerfsi --threads N`).
//!
//! The count is process-wide: set once at start-up ([`set`]), read where work is split
//! ([`count`]). Results do not depend on it: the parallel assembly adds the cell
//! contributions in the serial order, and faer's LU gives the same factors for any
//! thread count up to rounding in the dense kernels' blocking.

use std::sync::atomic::{AtomicUsize, Ordering};

static THREADS: AtomicUsize = AtomicUsize::new(1);

/// Why the thread count could not be set.
#[derive(Debug, thiserror::Error)]
pub enum ThreadsError {
    #[error("threads: must be at least 1, got {0}")]
    Zero(usize),
    #[error("threads: rayon's pool was already built with {have} threads, cannot use {want}")]
    PoolBuilt { have: usize, want: usize },
}

/// Uses `n` threads from now on; builds rayon's global pool with `n` threads on the first
/// call with `n > 1` (the pool cannot be resized later: a later `n > 1` is an error unless
/// the pool has at least that many threads).
pub fn set(n: usize) -> Result<(), ThreadsError> {
    if n == 0 {
        return Err(ThreadsError::Zero(n));
    }
    if n > 1 {
        // an error only means the pool exists already; its size decides
        let _ = rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global();
        let have = rayon::current_num_threads();
        if have < n {
            return Err(ThreadsError::PoolBuilt { have, want: n });
        }
    }
    THREADS.store(n, Ordering::Relaxed);
    Ok(())
}

/// The number of threads to use (1 unless [`set`]).
pub fn count() -> usize {
    THREADS.load(Ordering::Relaxed)
}

/// faer's parallelism for the current count: sequential for one thread.
pub fn faer_par() -> faer::Par {
    match count() {
        1 => faer::Par::Seq,
        n => faer::Par::rayon(n),
    }
}
