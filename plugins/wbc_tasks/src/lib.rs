//! Whole-body-control task kinds, reusable on any robot (contacts, nv and
//! frames are read from the model), for task-priority stacks such as
//! `task_priority_ik` (seed slide "Kinematic-level Whole-Body Control (1)":
//! task 1 supporting leg, task 2 body posture, task 3 CoM, task 4 swing leg).
//!
//! Every task fills a [`TaskOutput`]: `J` (dim × nv, world axes, pinocchio
//! velocity convention), the drift `J̇ v`, the error `x_des − x`, `ẋ_des` and
//! `ẍ_des`. Each kind takes optional task-space gains `kp`, `kd` (default 0):
//! when set, the acceleration target becomes
//! `ẍ_des + kp (x_des − x) + kd (ẋ_des − J v)` (operational-space PD, as in
//! Cheetah-Software's KinWBC task commands); with the defaults the feedback
//! is left to the dynamic WBC's joint-space PD on `q_d ⊖ q`.
//!
//! Kinds ([`TASK_KINDS`], built by [`create_task`]):
//! - `contact`: 3 position rows per selected stance contact.
//! - `frame_position`: a swing foot tracking `frame.swing[k]`, or any frame to a fixed target.
//! - `body_orientation`: base orientation, `log(R_d Rᵀ)`, angular rows.
//! - `com`: CoM position rows from `jacobian_com`.
//! - `joint_posture`: selected joints to `standing_q` or given targets.
//! - `rolling_contact` ([`wheel`]): a wheel's rolling, lateral and normal rows, contact frame.
//! - `wheel_drive` ([`wheel`]): a wheel's axle speed over the ground, from the plan.
//!
//! Each kind's `READS` says which slots of the frame it reads: `plan` for
//! all but `joint_posture` (nothing), and `swing` too for `frame_position`.
//!
//! Also: [`linalg`] (allocation-free Cholesky for small SPD systems),
//! [`cone`] (the linearised friction cone shared by the balance QP and WBIC),
//! and [`testing`] (fixtures for unit tests of plug-ins).

pub mod cone;
pub mod linalg;
pub mod tasks;
pub mod testing;
pub mod wheel;

pub use tasks::{BodyOrientationTask, ComTask, ContactTask, FramePositionTask, JointPostureTask};
pub use wheel::{RollingContactTask, WheelDriveTask};

use stride_core::config::ConfigError;
use stride_core::control::{Params, Task, TaskPlugin};
use stride_core::robot::Robot;

/// The task kinds of this crate, as configs name them.
pub const TASK_KINDS: &[&str] = &[
    ContactTask::NAME,
    FramePositionTask::NAME,
    BodyOrientationTask::NAME,
    ComTask::NAME,
    JointPostureTask::NAME,
    RollingContactTask::NAME,
    WheelDriveTask::NAME,
];

/// Builds a task of this crate by kind; `None` if the kind is not one of [`TASK_KINDS`].
pub fn create_task(kind: &str, params: &Params, robot: &Robot) -> Option<Result<Box<dyn Task>, ConfigError>> {
    fn boxed<T: TaskPlugin>(params: &Params, robot: &Robot) -> Result<Box<dyn Task>, ConfigError> {
        T::create(params, robot).map(|t| Box::new(t) as Box<dyn Task>)
    }
    Some(match kind {
        ContactTask::NAME => boxed::<ContactTask>(params, robot),
        FramePositionTask::NAME => boxed::<FramePositionTask>(params, robot),
        BodyOrientationTask::NAME => boxed::<BodyOrientationTask>(params, robot),
        ComTask::NAME => boxed::<ComTask>(params, robot),
        JointPostureTask::NAME => boxed::<JointPostureTask>(params, robot),
        RollingContactTask::NAME => boxed::<RollingContactTask>(params, robot),
        WheelDriveTask::NAME => boxed::<WheelDriveTask>(params, robot),
        _ => return None,
    })
}

stride_core::export_plugin! { stages: [], tasks: [
    ContactTask, FramePositionTask, BodyOrientationTask, ComTask, JointPostureTask, RollingContactTask, WheelDriveTask
] }
