//! Balance → task-priority IK → WBIC on point_foot: `process` allocates
//! nothing after `create` (active-set backend), in double and single support.
//! Also loads the built cdylibs through the plug-in loader when present.

use centroidal_balance::CentroidalBalance;
use nalgebra::Vector3;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use stride_core::control::{Stage, StagePlugin};
use task_priority_ik::TaskPriorityIk;
use wbc_tasks::testing::{Fixture, SEED_STACK_CLAIMS, seed_stack, with_params};
use wbic::Wbic;

struct Counting;
thread_local! { static ALLOCS: Cell<usize> = const { Cell::new(0) }; }
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        ALLOCS.with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn alloc_zeroed(&self, l: Layout) -> *mut u8 {
        ALLOCS.with(|c| c.set(c.get() + 1));
        unsafe { System.alloc_zeroed(l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        ALLOCS.with(|c| c.set(c.get() + 1));
        unsafe { System.realloc(p, l, n) }
    }
}
#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn pipeline_process_does_not_allocate() {
    let mut fx = Fixture::point_foot();
    fx.randomize(4, 0.03, 0.2);
    let mut bal = with_params("", &fx.robot, |p| CentroidalBalance::create(p, &fx.robot)).unwrap();
    let mut ik = with_params(&seed_stack(&fx.robot), &fx.robot, |p| TaskPriorityIk::create(p, &fx.robot)).unwrap();
    let mut w = with_params("", &fx.robot, |p| Wbic::create(p, &fx.robot)).unwrap();
    let mut frame = fx.frame();
    frame.plan.com += Vector3::new(0.01, 0.0, -0.01);
    let ctx = fx.ctx();
    for single in [false, true, false] {
        frame.plan.contacts[1].stance = !single;
        frame.swing[1].active = single;
        frame.swing[1].position = fx.dynamics.contact_points[1].position + Vector3::new(0.0, 0.0, 0.05);
        // warm-up tick, then count
        bal.process(&ctx, &mut frame.access(CentroidalBalance::CLAIMS)).unwrap();
        ik.process(&ctx, &mut frame.access(SEED_STACK_CLAIMS)).unwrap();
        w.process(&ctx, &mut frame.access(Wbic::CLAIMS)).unwrap();
        let count = || ALLOCS.with(|c| c.get());
        let mut per = [0usize; 3];
        for _ in 0..10 {
            let t0 = count();
            bal.process(&ctx, &mut frame.access(CentroidalBalance::CLAIMS)).unwrap();
            let t1 = count();
            ik.process(&ctx, &mut frame.access(SEED_STACK_CLAIMS)).unwrap();
            let t2 = count();
            w.process(&ctx, &mut frame.access(Wbic::CLAIMS)).unwrap();
            let t3 = count();
            per[0] += t1 - t0;
            per[1] += t2 - t1;
            per[2] += t3 - t2;
        }
        assert_eq!(per, [0, 0, 0], "single = {single}: allocations in 10 ticks (balance, ik, wbic)");
        assert!(frame.joints.valid && frame.command.tau_ff.iter().all(|t| t.is_finite()));
    }
}

#[test]
fn cdylibs_load_through_the_plugin_loader() {
    use stride_core::plugin::PluginRegistry;
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../target/release");
    assert!(
        dir.join("libwbic.so").exists(),
        "cdylibs not built in {} (cargo build --release --workspace)",
        dir.display()
    );
    let loader = stride_core::plugin::PluginLoader::discover(&[dir]);
    for stage in ["task_priority_ik", "centroidal_balance", "wbic"] {
        loader.stage(stage).unwrap_or_else(|e| panic!("{stage}: {e}"));
    }
    for task in wbc_tasks::TASK_KINDS {
        loader.task(task).unwrap_or_else(|e| panic!("{task}: {e}"));
    }
}
