//! The active-set backend must not allocate in `solve` once built: every tick of the
//! controller calls it. A counting global allocator proves it.
//!
//! Counting is per thread (a `const` thread-local, which itself never allocates), so
//! the test harness's own threads cannot disturb the count.

use nalgebra::DVector;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use stride_core::qp::testing::{fill_random_problem, friction_cone_problem};
use stride_core::qp::{ActiveSetSolver, QpBackend, QpProblem, QpSolver, make_solver};

struct Counting;

thread_local! {
    static ALLOCS: Cell<usize> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCS.with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        ALLOCS.with(|c| c.set(c.get() + 1));
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCS.with(|c| c.set(c.get() + 1));
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> usize {
    ALLOCS.with(|c| c.get())
}

/// Solve `problem` once (allowed to allocate), then `reps` more times, counting.
fn allocs_after_first(solver: &mut dyn QpSolver, problem: &QpProblem, x: &mut DVector<f64>, reps: usize) -> usize {
    solver.solve(problem, x).expect("first solve");
    let before = allocations();
    for _ in 0..reps {
        solver.solve(problem, x).expect("solve");
    }
    allocations() - before
}

#[test]
fn active_set_solve_does_not_allocate() {
    // The allocator must see allocations at all (sanity check of the harness).
    let before = allocations();
    let v = std::hint::black_box(vec![1u8; 16]);
    assert!(allocations() > before, "counting allocator is not installed");
    drop(v);

    for &(n, e, m) in &[(12, 0, 20), (30, 6, 40), (42, 18, 60)] {
        let mut problem = QpProblem::new(n, e, m);
        let mut solver = ActiveSetSolver::new(n, e, m);
        let mut x = DVector::zeros(n);
        // new data every "tick", filled in place: the refill is counted too.
        fill_random_problem(&mut problem, 1000);
        solver.solve(&problem, &mut x).unwrap(); // the first solve may allocate (it does not)
        let before = allocations();
        let mut active = 0;
        for seed in 0..50 {
            fill_random_problem(&mut problem, seed);
            let info = solver.solve(&problem, &mut x).expect("solve");
            active = active.max(info.active_set_size);
        }
        let count = allocations() - before;
        assert_eq!(count, 0, "size {n}/{e}/{m}: {count} allocations in 50 fill+solve ticks");
        assert!(active > e, "size {n}/{e}/{m}: the test problems should activate inequalities");
    }

    // Through the trait object made by make_solver, on the friction-cone QP.
    let (problem, _) = friction_cone_problem(0.7, [0.0, 0.0, 182.0, 0.0, 0.0, 0.0], 80.0, 1e-4);
    let mut solver = make_solver(QpBackend::ActiveSet, 12, 0, 2);
    let mut x = DVector::zeros(12);
    assert_eq!(allocs_after_first(solver.as_mut(), &problem, &mut x, 20), 0);

    // The error path (infeasible) does not allocate either.
    let mut bad = problem.clone();
    bad.u[0] = -1.0; // Σρ ≤ −1 with ρ ≥ 0
    let before = allocations();
    assert!(solver.solve(&bad, &mut x).is_err());
    assert_eq!(allocations() - before, 0, "an infeasible solve allocated");

    // Contrast: the Clarabel backend allocates on every solve (it builds its solver).
    let mut clarabel = make_solver(QpBackend::Clarabel, 12, 0, 2);
    assert!(allocs_after_first(clarabel.as_mut(), &problem, &mut x, 1) > 0);
}
