//! Composite rigid body algorithm: the joint-space mass matrix.

use super::kinematics::{Accel, kinematics_pass};
use crate::model::{Data, Model};
use crate::spatial::SpatialInertia;
use nalgebra::{DMatrix, DVector};

/// Fills `o_inertia` with each body's inertia about the world origin and
/// `o_ycrb` with each joint's composite (subtree) inertia
/// (`I^c_λ(i) += I^c_i`, Featherstone *RBDA* §6.2, in world coordinates).
/// Needs `o_m_i`.
pub(crate) fn composite_inertias(model: &Model, data: &mut Data) {
    for i in 1..model.njoints() {
        let body = SpatialInertia::from_body(&model.inertias[i], &data.o_m_i[i]);
        data.o_inertia[i] = body;
        data.o_ycrb[i] = body;
    }
    data.o_ycrb[0] = SpatialInertia::ZERO;
    for i in (1..model.njoints()).rev() {
        let child = data.o_ycrb[i];
        data.o_ycrb[model.joints[i].parent] += child;
    }
}

/// Joint-space mass matrix `M(q)` into `data.mass_matrix` (both triangles):
/// `M_{jk} = S_jᵀ I^c_i S_k` for every column j of joint i and every column
/// k of a joint in i's subtree, whose composite inertia is `I^c_i`
/// (Featherstone *RBDA* Table 6.2, world-frame form). The subtree's columns
/// are contiguous (depth-first order), so each row of joint i is one pass
/// over `ycrb_columns[idx_v_i .. end of subtree]`, as in pinocchio.
pub fn crba<'d>(model: &Model, data: &'d mut Data, q: &DVector<f64>) -> &'d DMatrix<f64> {
    kinematics_pass(model, data, q, None, Accel::Skip);
    composite_inertias(model, data);
    let nv = model.nv;
    let m = data.mass_matrix.as_mut_slice(); // column-major, nv × nv
    for i in (1..model.njoints()).rev() {
        let joint = &model.joints[i];
        let (start, own_end) = (joint.idx_v, joint.idx_v + joint.nv());
        let end = model.joints.get(model.subtree_end[i]).map_or(nv, |next| next.idx_v);
        let ycrb = &data.o_ycrb[i];
        for k in start..own_end {
            data.ycrb_columns[k] = ycrb.act(&data.joint_columns[k]);
        }
        for j in start..own_end {
            let s = &data.joint_columns[j];
            // Column j, rows start..end (contiguous), and row j (strided).
            for (k, f) in (start..end).zip(&data.ycrb_columns[start..end]) {
                let x = s.dot(f);
                m[j * nv + k] = x;
                m[k * nv + j] = x;
            }
        }
    }
    // Entries between joints on different branches stay zero.
    &data.mass_matrix
}
