//! Fixtures for plug-in unit tests and timing examples: a robot from
//! `robots/`, its dynamics at a state, a [`TickContext`], [`Params`] from a
//! TOML string, a frame whose plan holds the current posture, and a
//! task-priority stack for a robot's contacts.

use nalgebra::DVector;
use std::path::{Path, PathBuf};
use stride_core::algorithms::integrate;
use stride_core::control::{Claims, ControlFrame, OperatorCommand, Params, RobotDynamics, Slot, TickContext};
use stride_core::qp::testing::SplitMix64;
use stride_core::robot::Robot;
use stride_core::wire::State;

/// The seed's task-priority stack for `robot`, as a stage's `tasks = [...]`
/// TOML: stance contacts → base orientation → CoM → each contact's swing →
/// joint posture (seed slide "Kinematic-level Whole-Body Control (1)").
pub fn seed_stack(robot: &Robot) -> String {
    let swings: String =
        robot.contacts.iter().map(|c| format!("{{ kind = \"frame_position\", contact = \"{}\" }}, ", c.name)).collect();
    format!(
        "tasks = [{{ kind = \"contact\" }}, {{ kind = \"body_orientation\" }}, {{ kind = \"com\" }}, {swings}{{ kind = \"joint_posture\" }}]"
    )
}

/// What [`seed_stack`] reads, and the kinematic WBC holding it writes.
pub const SEED_STACK_CLAIMS: Claims = Claims::new(&[Slot::Plan, Slot::Swing], &[Slot::Joints]);

/// The workspace's `robots/<name>` folder.
pub fn robot_dir(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots").join(name)
}

/// A robot and its dynamics at (q, v).
pub struct Fixture {
    pub robot: Robot,
    pub dynamics: RobotDynamics,
    pub state: State,
    pub q: DVector<f64>,
    pub v: DVector<f64>,
}

impl Fixture {
    /// `robots/<name>` at its standing posture, at rest.
    pub fn new(name: &str) -> Self {
        let robot = Robot::load(&robot_dir(name)).expect("robot loads");
        let (nq, nv) = (robot.model.nq, robot.model.nv);
        let q = robot.standing_q.clone();
        let mut f = Fixture {
            dynamics: RobotDynamics::new(&robot),
            state: State::with_dims(nq, nv, robot.model.n_actuated(), robot.contacts.len()),
            v: DVector::zeros(nv),
            q,
            robot,
        };
        f.update();
        f
    }

    pub fn point_foot() -> Self {
        Self::new("point_foot")
    }

    /// Sets (q, v) and recomputes the dynamics.
    pub fn set(&mut self, q: &DVector<f64>, v: &DVector<f64>) {
        self.q.copy_from(q);
        self.v.copy_from(v);
        self.update();
    }

    /// Standing posture perturbed by `dq_scale · U(−1, 1)` (on the manifold),
    /// velocity `v_scale · U(−1, 1)`.
    pub fn randomize(&mut self, seed: u64, dq_scale: f64, v_scale: f64) {
        let mut rng = SplitMix64::new(seed);
        let nv = self.robot.model.nv;
        let dq = DVector::from_fn(nv, |_, _| rng.uniform(-dq_scale, dq_scale));
        let v = DVector::from_fn(nv, |_, _| rng.uniform(-v_scale, v_scale));
        let mut q = self.q.clone();
        integrate(&self.robot.model, &self.robot.standing_q, &dq, &mut q);
        self.set(&q, &v);
    }

    pub fn update(&mut self) {
        self.dynamics.update(&self.robot, &self.q, &self.v);
        self.state.q.copy_from_slice(self.q.as_slice());
        self.state.v.copy_from_slice(self.v.as_slice());
    }

    pub fn ctx(&self) -> TickContext<'_> {
        TickContext {
            tick: 0,
            time: 0.0,
            dt: 1e-3,
            robot: &self.robot,
            state: &self.state,
            q: &self.q,
            v: &self.v,
            dynamics: &self.dynamics,
            operator: OperatorCommand::default(),
        }
    }

    /// A frame in double support whose plan is the current state: CoM, base
    /// rotation, contact targets where the contacts are; zero velocities.
    pub fn frame(&self) -> ControlFrame {
        let mut f = ControlFrame::new(&self.robot);
        let d = &self.dynamics.data;
        f.plan.com = d.com;
        f.plan.base_rotation = d.o_m_i[1].rotation;
        for (k, c) in f.plan.contacts.iter_mut().enumerate() {
            c.stance = true;
            c.target = self.dynamics.contact_points[k].position;
        }
        f.joints.q.copy_from(&self.q);
        f
    }
}

/// Calls `f` with [`Params`] parsed from `text` (a TOML table body). A
/// `tasks = [...]` array becomes the stage's task stack, built from this
/// crate's task kinds as the framework builds `[[stages.tasks]]`.
pub fn with_params<R>(text: &str, robot: &stride_core::robot::Robot, f: impl FnOnce(&Params) -> R) -> R {
    let mut table: toml::Table = text.parse().expect("test TOML parses");
    let mut tasks = Vec::new();
    if let Some(toml::Value::Array(list)) = table.remove("tasks") {
        for (i, t) in list.into_iter().enumerate() {
            let mut t = t.as_table().expect("task table").clone();
            let kind = t.remove("kind").and_then(|k| k.as_str().map(str::to_string)).expect("task kind");
            let key = format!("tasks[{i}]");
            let sub = Params::new(&t, Path::new("test.toml"), text, 0..text.len(), &key);
            tasks.push(crate::create_task(&kind, &sub, robot).expect("known kind").expect("task builds"));
        }
    }
    let params = Params::new(&table, Path::new("test.toml"), text, 0..text.len(), "params").with_tasks(tasks);
    f(&params)
}

/// Median of a set of durations in microseconds (sorts in place).
pub fn median_us(samples: &mut [f64]) -> f64 {
    samples.sort_by(|a, b| a.total_cmp(b));
    if samples.is_empty() { f64::NAN } else { samples[samples.len() / 2] }
}
