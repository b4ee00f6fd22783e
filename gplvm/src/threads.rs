//! [`Threads`]: how many threads a model's objective may use for its independent terms.
//!
//! The objective of the GPDM is a sum of two Gaussian terms (the observation term and the
//! dynamics term) that depend on the same latents but not on each other; each costs one
//! Cholesky factorisation and one inverse. With more than one thread they are
//! evaluated side by side ([`run_both`], on scoped threads), and their gradients are summed
//! in a fixed order afterwards, so the value and the gradient are bit for bit the same
//! whatever the number of threads.

use std::num::NonZeroUsize;

/// How many threads an objective evaluation may use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Threads {
    /// As many as the machine has ([`std::thread::available_parallelism`]), the default.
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
            Threads::Available => std::thread::available_parallelism().map_or(1, usize::from),
            Threads::Sequential => 1,
            Threads::AtMost(n) => n.get(),
        }
    }
}

/// Runs `a` and `b` and returns both results: `b` on a scoped thread of its own while `a`
/// runs on the calling thread when `threads` allows two or more, else one after the other
/// (`a` first). A panic in `b` is resumed on the calling thread.
pub fn run_both<A, B, RA, RB>(threads: Threads, a: A, b: B) -> (RA, RB)
where
    A: FnOnce() -> RA,
    B: FnOnce() -> RB + Send,
    RB: Send,
{
    if threads.count() < 2 {
        let ra = a();
        return (ra, b());
    }
    std::thread::scope(|s| {
        let hb = s.spawn(b);
        let ra = a();
        let rb = hb
            .join()
            .unwrap_or_else(|panic| std::panic::resume_unwind(panic));
        (ra, rb)
    })
}
