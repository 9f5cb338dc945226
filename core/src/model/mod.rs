//! The constant description of a robot's mechanism (pinocchio's `Model`).
//!
//! Joint 0 is the universe (the world, fixed); joint 1 is the free-flyer root
//! joint on the URDF's root link; the actuated joints follow in depth-first
//! tree order, so a joint's parent always has a smaller index. Links joined by
//! fixed joints are merged into the moving body they hang from and remain
//! addressable as [`Frame`]s.

mod data;
mod urdf;

pub use data::Data;
pub use urdf::{ModelError, build_model_from_urdf_file, build_model_from_urdf_str};

use crate::spatial::{Inertia, Se3, skew};
use nalgebra::{Matrix3, Vector3};

/// The kind of a joint and the coordinates it uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointKind {
    /// The world (joint 0): no coordinates.
    Universe,
    /// 6-DoF root: `q = [x y z qx qy qz qw]`, `v = [v_lin; ω]` in the base frame.
    FreeFlyer,
    /// Revolute joint with position limits (URDF `revolute`): one angle.
    Revolute,
    /// Revolute joint without limits (URDF `continuous`): one angle. Unlike
    /// pinocchio (which stores `cos θ, sin θ`), stride keeps the angle itself,
    /// as encoders and MuJoCo report it.
    RevoluteUnbounded,
    /// Prismatic joint (URDF `prismatic`): one displacement.
    Prismatic,
}

impl JointKind {
    pub fn nq(self) -> usize {
        match self {
            JointKind::Universe => 0,
            JointKind::FreeFlyer => 7,
            _ => 1,
        }
    }

    pub fn nv(self) -> usize {
        match self {
            JointKind::Universe => 0,
            JointKind::FreeFlyer => 6,
            _ => 1,
        }
    }

    /// The URDF word for this kind.
    pub fn urdf_name(self) -> &'static str {
        match self {
            JointKind::Universe => "universe",
            JointKind::FreeFlyer => "floating",
            JointKind::Revolute => "revolute",
            JointKind::RevoluteUnbounded => "continuous",
            JointKind::Prismatic => "prismatic",
        }
    }
}

/// Position, velocity and effort limits of a 1-DoF joint (URDF `<limit>`).
/// Missing limits are infinite.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointLimits {
    pub lower: f64,
    pub upper: f64,
    pub effort: f64,
    pub velocity: f64,
}

impl JointLimits {
    pub const NONE: JointLimits =
        JointLimits { lower: f64::NEG_INFINITY, upper: f64::INFINITY, effort: f64::INFINITY, velocity: f64::INFINITY };
}

/// One joint of the kinematic tree.
#[derive(Clone, Debug)]
pub struct Joint {
    pub name: String,
    pub kind: JointKind,
    /// Index of the parent joint (0 is the universe).
    pub parent: usize,
    /// Placement of this joint's frame in the parent joint's frame at q = 0.
    pub placement: Se3,
    /// Unit axis in the joint frame (1-DoF joints).
    pub axis: Vector3<f64>,
    pub idx_q: usize,
    pub idx_v: usize,
    pub limits: JointLimits,
    /// `(R_p [a]×, R_p [a]×²)` for the placement rotation `R_p` and unit
    /// axis `a` of a revolute joint, so that by Rodrigues' formula the
    /// joint's rotation in its parent is `R_p + sin q · R_p[a]× + (1 − cos q) · R_p[a]×²`
    /// without a matrix product per call.
    pub rodrigues: [Matrix3<f64>; 2],
    /// `Some((k, ±1))` for a revolute joint whose axis is `±e_k` and whose
    /// placement has no rotation: its rotation in the parent frame is then a
    /// plane rotation about `e_k` by `±q` (pinocchio's `JointModelRX/RY/RZ`),
    /// which [`crba`](crate::algorithms::crba) applies with a few products
    /// instead of a 3 × 3 matrix.
    pub principal_axis: Option<(usize, f64)>,
}

impl Joint {
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        name: String,
        kind: JointKind,
        parent: usize,
        placement: Se3,
        axis: Vector3<f64>,
        idx_q: usize,
        idx_v: usize,
        limits: JointLimits,
    ) -> Joint {
        let k = skew(&axis);
        let rk = placement.rotation * k;
        let rodrigues = [rk, rk * k];
        let revolute = matches!(kind, JointKind::Revolute | JointKind::RevoluteUnbounded);
        let principal_axis = (0..3)
            .find_map(|k| [1.0, -1.0].into_iter().find(|&sign| axis == Vector3::ith(k, sign)).map(|sign| (k, sign)))
            .filter(|_| revolute && placement.rotation == Matrix3::identity());
        Joint { name, kind, parent, placement, axis, idx_q, idx_v, limits, rodrigues, principal_axis }
    }

    pub fn nq(&self) -> usize {
        self.kind.nq()
    }
    pub fn nv(&self) -> usize {
        self.kind.nv()
    }
}

/// A named frame fixed to a joint's body (every URDF link is one).
#[derive(Clone, Debug)]
pub struct Frame {
    pub name: String,
    pub parent_joint: usize,
    /// Placement in the parent joint's frame.
    pub placement: Se3,
}

/// The mechanism: tree, placements, inertias, frames. Built once, never
/// changed by the algorithms.
#[derive(Clone, Debug)]
pub struct Model {
    pub name: String,
    pub joints: Vec<Joint>,
    /// Inertia of each joint's body (merged fixed links included), in its joint frame.
    pub inertias: Vec<Inertia>,
    pub frames: Vec<Frame>,
    /// For each joint, the joints from the root down to it (universe excluded).
    pub supports: Vec<Vec<usize>>,
    /// For each joint, one past the last joint of its subtree (depth-first order).
    pub subtree_end: Vec<usize>,
    pub nq: usize,
    pub nv: usize,
    /// Gravity acceleration in the world frame (z up).
    pub gravity: Vector3<f64>,
}

impl Model {
    pub fn njoints(&self) -> usize {
        self.joints.len()
    }

    pub fn joint_id(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    pub fn frame_id(&self, name: &str) -> Option<usize> {
        self.frames.iter().position(|f| f.name == name)
    }

    /// Names of the actuated joints (everything after the root), in order.
    pub fn actuated_joint_names(&self) -> impl Iterator<Item = &str> {
        self.joints.iter().skip(2).map(|j| j.name.as_str())
    }

    /// Number of actuated joint velocities (`nv − 6`).
    pub fn n_actuated(&self) -> usize {
        self.nv - 6
    }

    pub fn total_mass(&self) -> f64 {
        self.inertias.iter().map(|i| i.mass).sum()
    }
}
