//! Stepping and reading the state allocate nothing (counted by a global allocator).

use std::alloc::{GlobalAlloc, Layout, System};
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};
use stride_core::wire::Command;
use stride_mujoco_inprocess::{Push, Sim, SimConfig};

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

// SAFETY: forwards to the system allocator unchanged; only counts calls.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn step_and_read_state_do_not_allocate() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/point_foot");
    let cfg = SimConfig {
        control_dt: Some(0.002),
        pushes: vec![Push { at_s: 0.01, force_n: [20.0, 0.0, 0.0], duration_s: 0.05, body: "base".into() }],
        ..SimConfig::default()
    };
    let mut sim = Sim::load(&dir, &cfg).unwrap();
    let mut cmd = Command::with_joints(sim.nj());
    cmd.kp.fill(50.0);
    let mut state = sim.new_state();
    let zero = vec![0.0; sim.nj()];
    let before = ALLOCS.load(Ordering::Relaxed);
    for k in 0..100 {
        sim.step(Some(&cmd));
        sim.step(None);
        sim.step_torque(&zero);
        sim.read_state(k, &mut state);
    }
    assert_eq!(ALLOCS.load(Ordering::Relaxed) - before, 0, "allocations while stepping");
    assert!(state.contacts.iter().any(|c| c.active));
}
