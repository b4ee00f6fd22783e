//! The optimisers allocate their buffers once per run, not per iteration: the number of
//! allocations in a run does not grow with the number of iterations (beyond the value
//! trace's amortised doubling).

use gp_optim::{MinimizeOptions, ScgOptions, minimize, scg};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations_during(run: impl FnOnce() -> usize) -> (usize, usize) {
    let before = ALLOCATIONS.with(Cell::get);
    let iterations = run();
    (ALLOCATIONS.with(Cell::get) - before, iterations)
}

/// An allocation-free objective (the Rosenbrock valley, 10-D) that never converges
/// within the limits used here.
fn slow(x: &[f64], g: &mut [f64]) -> f64 {
    let mut f = 0.0;
    for k in 0..x.len() / 2 {
        let (i, j) = (2 * k, 2 * k + 1);
        let (a, b) = (1.0 - x[i], x[j] - x[i] * x[i]);
        g[i] = -2.0 * a - 400.0 * x[i] * b;
        g[j] = 200.0 * b;
        f += a * a + 100.0 * b * b;
    }
    f
}

#[test]
fn allocations_do_not_grow_with_iterations() {
    let x0: Vec<f64> = (0..10)
        .map(|i| if i % 2 == 0 { -1.2 } else { 1.0 })
        .collect();
    let mut mins = Vec::new();
    let mut scgs = Vec::new();
    for iters in [5usize, 15] {
        let opts = MinimizeOptions::from_length(iters as i64);
        mins.push(allocations_during(|| {
            minimize(&mut slow, &x0, &opts, &mut ()).unwrap().iterations
        }));
        let opts = ScgOptions {
            max_iterations: 3 * iters,
            ..ScgOptions::default()
        };
        scgs.push(allocations_during(|| {
            scg(&mut slow, &x0, &opts, &mut ()).unwrap().iterations
        }));
    }
    for (name, runs) in [("minimize", &mins), ("scg", &scgs)] {
        let (short, long) = (runs[0], runs[1]);
        assert!(long.1 >= short.1 + 10, "{name}: {runs:?}");
        // The trace (a Vec pushed once per iteration) may reallocate a few times; nothing
        // else may depend on the iteration count.
        assert!(long.0 <= short.0 + 3, "{name}: allocations {runs:?}");
        assert!(short.0 <= 16, "{name}: allocations {runs:?}");
    }
}
