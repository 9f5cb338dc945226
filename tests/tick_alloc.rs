//! The tick does not allocate: the seed's whole walking stack (planner,
//! swing, balance, kinematic WBC, WBIC, and the dynamics before them), built
//! from `configs/point_foot_walk.toml` with the plug-ins linked statically so
//! that a counting global allocator sees every allocation they make.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use stride_core::config::load_run_config;
use stride_core::plugin::{StageEntry, StaticRegistry, TaskEntry};
use stride_core::scheduler::{Scenario, build_controller_with};
use stride_core::wire::State;

struct Counting;
static COUNTING: AtomicBool = AtomicBool::new(false);
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new: usize) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.realloc(ptr, layout, new) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn registry() -> StaticRegistry {
    StaticRegistry {
        stages: vec![
            StageEntry::of::<dcm_planner::DcmPlanner>(),
            StageEntry::of::<swing_polynomial::SwingPolynomial>(),
            StageEntry::of::<centroidal_balance::CentroidalBalance>(),
            StageEntry::of::<task_priority_ik::TaskPriorityIk>(),
            StageEntry::of::<wbic::Wbic>(),
            StageEntry::of::<joint_pd::JointPd>(),
        ],
        tasks: vec![
            TaskEntry::of::<wbc_tasks::ContactTask>(),
            TaskEntry::of::<wbc_tasks::FramePositionTask>(),
            TaskEntry::of::<wbc_tasks::BodyOrientationTask>(),
            TaskEntry::of::<wbc_tasks::ComTask>(),
            TaskEntry::of::<wbc_tasks::JointPostureTask>(),
        ],
    }
}

#[test]
fn walking_tick_allocates_nothing() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    std::env::set_current_dir(root).unwrap();
    let loaded = load_run_config(std::path::Path::new("configs/point_foot_walk.toml"), &[]).unwrap();
    let mut controller = build_controller_with(&loaded, &registry()).unwrap();
    controller.start().unwrap();
    let scenario = Scenario::new(loaded.config.scenario.clone());
    let robot = controller.robot.clone();
    let (nq, nv) = (robot.model.nq, robot.model.nv);
    let mut state = State::with_dims(nq, nv, robot.joints.len(), 0);
    state.q.copy_from_slice(robot.standing_q.as_slice());
    // Through all three phases (stand, step in place, walk); the state is
    // the standing posture with a small sway so that the stages do real work.
    let tick = |k: u64, controller: &mut stride_core::scheduler::Controller, state: &mut State| {
        let t = k as f64 * 1e-3;
        state.stamp = t;
        state.tick = k;
        state.q[0] = 0.02 * (3.0 * t).sin();
        state.v[0] = 0.06 * (3.0 * t).cos();
        state.v[4] = 0.05 * (5.0 * t).sin();
        controller.update(state, scenario.operator_at(t, None));
    };
    for k in 0..2000 {
        tick(k, &mut controller, &mut state);
    }
    ALLOCATIONS.store(0, Ordering::SeqCst);
    COUNTING.store(true, Ordering::SeqCst);
    for k in 2000..3000 {
        tick(k, &mut controller, &mut state);
    }
    COUNTING.store(false, Ordering::SeqCst);
    let n = ALLOCATIONS.load(Ordering::SeqCst);
    assert!(controller.faults.is_empty(), "faults: {:?}", controller.faults);
    assert!(controller.frame.plan.steps > 0, "the planner never stepped");
    assert_eq!(n, 0, "{n} allocations in 1000 ticks of the walking stack");
}
