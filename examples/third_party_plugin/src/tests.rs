//! Unit tests: parameters (defaults, located errors), the stiffness ramp,
//! the gravity feed-forward, and no allocation in `process`.

use super::*;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::path::{Path, PathBuf};
use stride_core::control::{ControlFrame, OperatorCommand, RobotDynamics};
use stride_core::toml;
use stride_core::wire::State;

/// Counts allocations made by the current thread (tests run on several threads).
struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

fn allocations() -> usize {
    ALLOCATIONS.with(|c| c.get())
}

fn robot_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/point_foot")
}

/// The robot at its standing posture, at rest, and its dynamics.
struct Fixture {
    robot: Robot,
    dynamics: RobotDynamics,
    state: State,
    q: stride_core::nalgebra::DVector<f64>,
    v: stride_core::nalgebra::DVector<f64>,
}

impl Fixture {
    fn new() -> Self {
        let robot = Robot::load(&robot_dir()).expect("robots/point_foot loads");
        let (nq, nv) = (robot.model.nq, robot.model.nv);
        let q = robot.standing_q.clone();
        let v = stride_core::nalgebra::DVector::zeros(nv);
        let mut dynamics = RobotDynamics::new(&robot);
        dynamics.update(&robot, &q, &v);
        let state = State::with_dims(nq, nv, robot.model.n_actuated(), robot.contacts.len());
        Fixture { robot, dynamics, state, q, v }
    }

    fn ctx(&self, time: f64) -> TickContext<'_> {
        TickContext {
            tick: 0,
            time,
            dt: 1e-3,
            robot: &self.robot,
            state: &self.state,
            q: &self.q,
            v: &self.v,
            dynamics: &self.dynamics,
            operator: OperatorCommand::default(),
        }
    }
}

/// Creates the stage from a `[stages.params]` body, as the framework does.
fn create(body: &str, robot: &Robot) -> Result<PostureHold, ConfigError> {
    let text = format!("[stages.params]\n{body}");
    let table: toml::Table = body.parse().expect("test TOML parses");
    let params = Params::new(&table, Path::new("test.toml"), &text, 0..text.len(), "stages[0].params");
    PostureHold::create(&params, robot)
}

#[test]
fn defaults_hold_the_standing_posture_with_the_robots_gains() {
    let f = Fixture::new();
    let stage = create("", &f.robot).unwrap();
    let standing: Vec<f64> = f.robot.standing_q.iter().skip(7).copied().collect();
    assert_eq!(stage.posture(), standing.as_slice());
    assert_eq!(stage.kp, f.robot.joints.iter().map(|j| j.kp).collect::<Vec<_>>());
    assert_eq!(stage.kd, f.robot.joints.iter().map(|j| j.kd).collect::<Vec<_>>());
    assert!(stage.gravity_compensation);
    assert_eq!(stage.ramp_s, 1.0);
}

#[test]
fn stiffness_ramps_smoothly_from_the_first_tick() {
    let f = Fixture::new();
    let mut stage = create("ramp_s = 2.0\nkp = 100.0\ninitial_stiffness = 0.2", &f.robot).unwrap();
    let mut frame = ControlFrame::new(&f.robot);
    let t0 = 5.0; // the ramp starts at the first tick, whatever the clock says
    let mut kp_at = |stage: &mut PostureHold, t: f64| {
        stage.process(&f.ctx(t), &mut frame.access(PostureHold::CLAIMS)).unwrap();
        frame.command.kp[0]
    };
    assert!((kp_at(&mut stage, t0) - 20.0).abs() < 1e-12);
    assert!((kp_at(&mut stage, t0 + 1.0) - 60.0).abs() < 1e-12, "half way: s = 0.2 + 0.8 · 0.5");
    assert!((kp_at(&mut stage, t0 + 2.0) - 100.0).abs() < 1e-12);
    assert!((kp_at(&mut stage, t0 + 10.0) - 100.0).abs() < 1e-12);
    let mut last = 0.0;
    for i in 0..=200 {
        let s = stage.stiffness_scale(t0 + 0.01 * i as f64);
        assert!(s >= last && (0.2..=1.0).contains(&s), "monotone, within [s0, 1]");
        last = s;
    }
    // `start` resets the ramp's origin.
    stage.start(&f.robot).unwrap();
    assert!((kp_at(&mut stage, 100.0) - 20.0).abs() < 1e-12);
    assert_eq!(stage.counters(), vec![("stiffness_scale", 0.2)]);
}

#[test]
fn command_is_posture_pd_plus_gravity_feed_forward() {
    let f = Fixture::new();
    let mut stage = create("ramp_s = 0.0\nposture = { left_knee = -0.9 }", &f.robot).unwrap();
    let mut frame = ControlFrame::new(&f.robot);
    stage.process(&f.ctx(0.0), &mut frame.access(PostureHold::CLAIMS)).unwrap();
    let cmd = &frame.command;
    assert_eq!(cmd.mode, CommandMode::Torque);
    let names: Vec<&str> = f.robot.model.actuated_joint_names().collect();
    let knee = names.iter().position(|n| *n == "left_knee").unwrap();
    assert_eq!(cmd.q_des[knee], -0.9);
    let g = &f.dynamics.data.gravity_torque;
    for j in 0..names.len() {
        assert_eq!(cmd.tau_ff[j], g[6 + j], "joint {j}: τ_ff = g_j(q)");
        assert_eq!(cmd.qd_des[j], 0.0);
        assert_eq!(cmd.kp[j], f.robot.joints[j].kp, "ramp_s = 0: full stiffness at once");
    }
    assert!(g.rows(6, names.len()).iter().any(|x| x.abs() > 1e-3), "the legs do carry weight");

    let mut no_ff = create("gravity_compensation = false", &f.robot).unwrap();
    no_ff.process(&f.ctx(0.0), &mut frame.access(PostureHold::CLAIMS)).unwrap();
    assert!(frame.command.tau_ff.iter().all(|&t| t == 0.0));
}

#[test]
fn bad_parameters_are_located_errors() {
    let f = Fixture::new();
    let e = create("kp = [1.0, 2.0]", &f.robot).unwrap_err();
    assert_eq!((e.key.as_str(), e.line), ("stages[0].params.kp", 2));
    assert!(e.message.contains("6 values (one per joint), got 2"), "{e}");

    let e = create("ramp_s = 1.0\nramp = 2.0", &f.robot).unwrap_err();
    assert_eq!(e.suggestion.as_deref(), Some("ramp_s"), "{e}");
    assert_eq!(e.line, 3, "{e}");

    let e = create("posture = { left_kne = 0.1 }", &f.robot).unwrap_err();
    assert!(e.message.contains("unknown joint `left_kne`") && e.message.contains("left_knee"), "{e}");

    let e = create("ramp_s = -1.0", &f.robot).unwrap_err();
    assert!(e.to_string().starts_with("test.toml:2:1: key `stages[0].params.ramp_s`: expected a duration"), "{e}");

    assert!(create("initial_stiffness = 1.5", &f.robot).is_err());
    assert!(create("kd = -1.0", &f.robot).is_err());
    assert!(create("gravity_compensation = \"yes\"", &f.robot).unwrap_err().message.contains("invalid type"));
}

#[test]
fn process_allocates_nothing() {
    let f = Fixture::new();
    let mut stage = create("ramp_s = 0.5", &f.robot).unwrap();
    let mut frame = ControlFrame::new(&f.robot);
    stage.process(&f.ctx(0.0), &mut frame.access(PostureHold::CLAIMS)).unwrap();
    let before = allocations();
    for i in 1..1000 {
        stage.process(&f.ctx(i as f64 * 1e-3), &mut frame.access(PostureHold::CLAIMS)).unwrap();
    }
    assert_eq!(allocations() - before, 0);
}

#[test]
fn non_finite_time_is_an_error_not_a_panic() {
    let f = Fixture::new();
    let mut stage = create("", &f.robot).unwrap();
    let mut frame = ControlFrame::new(&f.robot);
    assert!(stage.process(&f.ctx(f64::NAN), &mut frame.access(PostureHold::CLAIMS)).is_err());
}
