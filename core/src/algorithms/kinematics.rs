//! Forward kinematics: joint placements, world-frame motion subspaces,
//! body velocities and accelerations.

use crate::model::{Data, Joint, JointKind, Model};
use crate::spatial::{Motion, Se3, quat_to_matrix};
use nalgebra::{DVector, Vector3};

/// The placement of the joint frame at coordinates `q` in its parent joint's
/// frame: the placement at q = 0 composed with the joint's own motion.
#[inline]
pub(crate) fn joint_placement(joint: &Joint, q: &[f64]) -> Se3 {
    let p = &joint.placement;
    match joint.kind {
        JointKind::Universe => *p,
        JointKind::FreeFlyer => {
            p.compose(&Se3::new(quat_to_matrix(q[3], q[4], q[5], q[6]), Vector3::new(q[0], q[1], q[2])))
        }
        JointKind::Revolute | JointKind::RevoluteUnbounded => {
            // R_p exp([a]× q) by Rodrigues' formula, with R_p[a]× and R_p[a]×² precomputed.
            let (s, c) = q[0].sin_cos();
            let [rk, rk2] = &joint.rodrigues;
            Se3::new(p.rotation + rk * s + rk2 * (1.0 - c), p.translation)
        }
        JointKind::Prismatic => Se3::new(p.rotation, p.act_point(&(joint.axis * q[0]))),
    }
}

/// What the acceleration pass of [`kinematics_pass`] uses for q̈.
#[derive(Clone, Copy)]
pub(crate) enum Accel<'a> {
    /// Do not compute accelerations.
    Skip,
    /// q̈ = 0: the accelerations are the velocity-product terms only.
    Zero,
    Given(&'a DVector<f64>),
}

/// Computes `li_m_i`, `o_m_i` and the world-frame joint columns; with `v`
/// also the body velocities `ov`; with `a` too, the body accelerations `oa`
/// (gravity excluded):
///
/// `ov_i = ov_λ(i) + S_i q̇_i`, `oa_i = oa_λ(i) + S_i q̈_i + ov_i ×ₘ S_i q̇_i`
/// (Featherstone, *RBDA* eq. 3.31–3.32 in world coordinates).
pub fn forward_kinematics(
    model: &Model,
    data: &mut Data,
    q: &DVector<f64>,
    v: Option<&DVector<f64>>,
    a: Option<&DVector<f64>>,
) {
    kinematics_pass(model, data, q, v, a.map_or(Accel::Skip, Accel::Given));
}

pub(crate) fn kinematics_pass(model: &Model, data: &mut Data, q: &DVector<f64>, v: Option<&DVector<f64>>, a: Accel) {
    let q = q.as_slice();
    for i in 1..model.njoints() {
        let joint = &model.joints[i];
        let local = joint_placement(joint, &q[joint.idx_q..]);
        let world = data.o_m_i[joint.parent].compose(&local);
        data.li_m_i[i] = local;
        data.o_m_i[i] = world;
        let cols = &mut data.joint_columns[joint.idx_v..joint.idx_v + joint.nv()];
        match joint.kind {
            JointKind::Universe => {}
            JointKind::FreeFlyer => {
                for k in 0..3 {
                    let e = world.rotation.column(k).into_owned();
                    cols[k] = Motion::new(e, Vector3::zeros());
                    cols[3 + k] = Motion::new(world.translation.cross(&e), e);
                }
            }
            JointKind::Revolute | JointKind::RevoluteUnbounded => {
                let w = world.rotation * joint.axis;
                cols[0] = Motion::new(world.translation.cross(&w), w);
            }
            JointKind::Prismatic => cols[0] = Motion::new(world.rotation * joint.axis, Vector3::zeros()),
        }
        let Some(v) = v else { continue };
        let mut vj = Motion::ZERO;
        for (k, col) in cols.iter().enumerate() {
            vj += col.scale(v[joint.idx_v + k]);
        }
        let ov = data.ov[joint.parent] + vj;
        data.ov[i] = ov;
        let mut aj = match a {
            Accel::Skip => continue,
            Accel::Zero | Accel::Given(_) => ov.cross_motion(&vj),
        };
        if let Accel::Given(a) = a {
            for (k, col) in cols.iter().enumerate() {
                aj += col.scale(a[joint.idx_v + k]);
            }
        }
        data.oa[i] = data.oa[joint.parent] + aj;
    }
}

/// Updates `o_m_f` for every frame from `o_m_i` (call after [`forward_kinematics`]).
pub fn update_frame_placements(model: &Model, data: &mut Data) {
    for (f, frame) in model.frames.iter().enumerate() {
        data.o_m_f[f] = data.o_m_i[frame.parent_joint].compose(&frame.placement);
    }
}
