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
/// `M_{jk} = S_jᵀ I^c_i S_k` for every column k of joint i and every column j
/// of a joint supporting i (Featherstone *RBDA* Table 6.2, world-frame form).
pub fn crba<'d>(model: &Model, data: &'d mut Data, q: &DVector<f64>) -> &'d DMatrix<f64> {
    kinematics_pass(model, data, q, None, Accel::Skip);
    composite_inertias(model, data);
    let m = &mut data.mass_matrix;
    for i in (1..model.njoints()).rev() {
        let joint = &model.joints[i];
        let ycrb = &data.o_ycrb[i];
        for k in joint.idx_v..joint.idx_v + joint.nv() {
            let f = ycrb.act(&data.joint_columns[k]);
            for &s in &model.supports[i] {
                let sj = &model.joints[s];
                for l in sj.idx_v..sj.idx_v + sj.nv() {
                    let x = data.joint_columns[l].dot(&f);
                    m[(l, k)] = x;
                    m[(k, l)] = x;
                }
            }
        }
    }
    // Entries between joints on different branches stay zero.
    &data.mass_matrix
}
