//! [`Threads`]: how many threads a model's objective may use for its independent terms.
//!
//! The objectives of the GPDM and the CGPDM are sums of Gaussian terms (observation terms and
//! dynamics terms) that depend on the same latents but not on each other; each costs one
//! Cholesky factorisation and one inverse. The models split them into two tasks, the
//! observation terms and the dynamics terms. With more than one thread they are
//! evaluated side by side ([`run_both`]) and their gradients are summed in a fixed order
//! afterwards, so the value and the gradient are bit for bit the same whatever the number
//! of threads.
//!
//! The two tasks run on rayon's global pool (`rayon::join`), whose threads live on between
//! evaluations: starting a thread per evaluation cost about 60 µs here, and every new thread
//! also had to allocate faer's thread-local packing buffers again (measured on a two-part
//! CGPDM, N = 200: 3.12 ms per evaluation with a new scoped thread each time, 2.81 ms on the
//! pool, 3.78 ms on one thread). Inside a caller's own rayon tasks the join nests without
//! oversubscribing the machine.

use std::num::NonZeroUsize;

/// Fewest frames for which an objective evaluates its two tasks side by side: below, handing
/// a task to another thread costs more than it saves (GPDM, N = 100: 0.47 ms on the pool,
/// 0.43 ms on one thread; N = 200: 1.08 and 1.65 ms).
pub const PARALLEL_MIN_FRAMES: usize = 150;

/// How many threads an objective evaluation may use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Threads {
    /// As many as rayon's global pool has (by default one per CPU), the default. The
    /// objectives split an evaluation into two tasks, so they use at most two.
    #[default]
    Available,
    /// Everything on the calling thread.
    Sequential,
    /// At most this many (1 is the same as [`Threads::Sequential`]).
    AtMost(NonZeroUsize),
}

impl Threads {
    /// The number of threads this setting allows on this machine (at least 1).
    pub fn count(self) -> usize {
        match self {
            Threads::Available => rayon::current_num_threads(),
            Threads::Sequential => 1,
            Threads::AtMost(n) => n.get(),
        }
    }

    /// The setting to use for an evaluation of a model with `frames` frames: this one from
    /// [`PARALLEL_MIN_FRAMES`] frames on, [`Threads::Sequential`] below.
    pub fn for_frames(self, frames: usize) -> Threads {
        if frames >= PARALLEL_MIN_FRAMES {
            self
        } else {
            Threads::Sequential
        }
    }
}

/// Runs `a` and `b` and returns both results: side by side on rayon's pool when `threads`
/// allows two or more, else one after the other on the calling thread (`a` first). A panic
/// in either is resumed on the calling thread.
pub fn run_both<A, B, RA, RB>(threads: Threads, a: A, b: B) -> (RA, RB)
where
    A: FnOnce() -> RA + Send,
    B: FnOnce() -> RB + Send,
    RA: Send,
    RB: Send,
{
    if threads.count() < 2 {
        let ra = a();
        return (ra, b());
    }
    rayon::join(a, b)
}
