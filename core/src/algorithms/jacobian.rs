//! Frame and point Jacobians, and the classical acceleration drift `J̇ v`.

use crate::model::{Data, Model};
use crate::spatial::Motion;
use nalgebra::{Matrix3, Matrix6xX, Vector3};

/// In which frame a Jacobian or an acceleration is expressed (pinocchio's
/// `ReferenceFrame`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ReferenceFrame {
    /// Axes of the world, linear part at the point itself.
    LocalWorldAligned,
    /// Axes of the frame, linear part at the point itself.
    Local,
}

/// Jacobian of the body-fixed point `point` (world coordinates) of joint
/// `joint`'s body: rows `[linear; angular]`, `v_p = v_O + ω × p` column by
/// column over the joint's support. With [`ReferenceFrame::Local`], both parts
/// are rotated into the axes `rotation` (the frame's orientation in the world).
/// Needs [`forward_kinematics`](super::forward_kinematics) at q.
pub fn point_jacobian(
    model: &Model,
    data: &Data,
    joint: usize,
    point: &Vector3<f64>,
    rotation: &Matrix3<f64>,
    rf: ReferenceFrame,
    out: &mut Matrix6xX<f64>,
) {
    // A slice fill is a memset; nalgebra's `fill` walks an element iterator.
    out.as_mut_slice().fill(0.0);
    for &j in &model.supports[joint] {
        let jm = &model.joints[j];
        for k in jm.idx_v..jm.idx_v + jm.nv() {
            let col = &data.joint_columns[k];
            let (mut lin, mut ang) = (col.point_velocity(point), col.angular);
            if rf == ReferenceFrame::Local {
                lin = rotation.tr_mul(&lin);
                ang = rotation.tr_mul(&ang);
            }
            out.fixed_view_mut::<3, 1>(0, k).copy_from(&lin);
            out.fixed_view_mut::<3, 1>(3, k).copy_from(&ang);
        }
    }
}

/// Jacobian of frame `frame` (see [`point_jacobian`]). Needs
/// [`forward_kinematics`](super::forward_kinematics) at q.
pub fn frame_jacobian(model: &Model, data: &Data, frame: usize, rf: ReferenceFrame, out: &mut Matrix6xX<f64>) {
    let f = &model.frames[frame];
    let placement = data.o_m_i[f.parent_joint].compose(&f.placement);
    point_jacobian(model, data, f.parent_joint, &placement.translation, &placement.rotation, rf, out);
}

/// Classical acceleration of the body-fixed point `point` of joint `joint`'s
/// body: `a_p = a_O + α × p + ω × v_p` (linear), `α` (angular). With the
/// accelerations from `forward_kinematics(q, v, 0)` this is the drift `J̇ v`
/// of [`point_jacobian`].
pub fn point_classical_acceleration(
    data: &Data,
    joint: usize,
    point: &Vector3<f64>,
    rotation: &Matrix3<f64>,
    rf: ReferenceFrame,
) -> Motion {
    let v = &data.ov[joint];
    let a = &data.oa[joint];
    let vp = v.point_velocity(point);
    let lin = a.point_velocity(point) + v.angular.cross(&vp);
    match rf {
        ReferenceFrame::LocalWorldAligned => Motion::new(lin, a.angular),
        ReferenceFrame::Local => Motion::new(rotation.tr_mul(&lin), rotation.tr_mul(&a.angular)),
    }
}

/// Classical acceleration of frame `frame` (see [`point_classical_acceleration`]).
pub fn frame_classical_acceleration(model: &Model, data: &Data, frame: usize, rf: ReferenceFrame) -> Motion {
    let f = &model.frames[frame];
    let placement = data.o_m_i[f.parent_joint].compose(&f.placement);
    point_classical_acceleration(data, f.parent_joint, &placement.translation, &placement.rotation, rf)
}
