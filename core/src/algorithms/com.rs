//! Centre of mass: position, velocity, Jacobian.

use super::kinematics::{Accel, kinematics_pass};
use crate::model::{Data, Model};
use nalgebra::{DVector, Vector3};

/// Centre of mass `c = Σ m_i c_i / m` into `data.com`, and with `v` its
/// velocity `ċ = Σ m_i (v_i + ω_i × c_i) / m` into `data.vcom`.
pub fn center_of_mass(model: &Model, data: &mut Data, q: &DVector<f64>, v: Option<&DVector<f64>>) -> Vector3<f64> {
    kinematics_pass(model, data, q, v, Accel::Skip);
    let mut mass = 0.0;
    let mut moment = Vector3::zeros();
    let mut momentum = Vector3::zeros();
    for i in 1..model.njoints() {
        let body = &model.inertias[i];
        let c = data.o_m_i[i].act_point(&body.lever);
        mass += body.mass;
        moment += c * body.mass;
        if v.is_some() {
            momentum += data.ov[i].point_velocity(&c) * body.mass;
        }
    }
    data.com = moment / mass;
    if v.is_some() {
        data.vcom = momentum / mass;
    }
    data.com
}

/// CoM Jacobian `J_c` (3 × nv) into `data.jacobian_com`, and `data.com`.
/// Moving joint k carries its whole subtree rigidly, so column k is
/// `(m_sub v_k + ω_k × h_sub) / m` with the subtree's mass `m_sub` and first
/// moment `h_sub = Σ m_i c_i` (world frame), summed leaves first
/// (`m_λ(i) += m_i`, `h_λ(i) += h_i`, the mass and moment rows of the
/// composite inertias of Featherstone *RBDA* §6.2; the rotational part is not
/// needed).
pub fn jacobian_center_of_mass(model: &Model, data: &mut Data, q: &DVector<f64>) {
    kinematics_pass(model, data, q, None, Accel::Skip);
    for i in 1..model.njoints() {
        let body = &model.inertias[i];
        data.subtree_mass[i] = body.mass;
        data.subtree_moment[i] = data.o_m_i[i].act_point(&body.lever) * body.mass;
    }
    data.subtree_mass[0] = 0.0;
    data.subtree_moment[0] = Vector3::zeros();
    for i in (1..model.njoints()).rev() {
        let parent = model.joints[i].parent;
        data.subtree_mass[parent] += data.subtree_mass[i];
        let moment = data.subtree_moment[i];
        data.subtree_moment[parent] += moment;
    }
    let total = data.subtree_mass[1];
    for i in 1..model.njoints() {
        let joint = &model.joints[i];
        let (mass, moment) = (data.subtree_mass[i], data.subtree_moment[i]);
        for k in joint.idx_v..joint.idx_v + joint.nv() {
            let col = &data.joint_columns[k];
            let jk = (col.linear * mass + col.angular.cross(&moment)) / total;
            data.jacobian_com.set_column(k, &jk);
        }
    }
    data.com = data.subtree_moment[1] / total;
}
