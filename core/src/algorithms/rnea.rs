//! Recursive Newton–Euler: inverse dynamics, nonlinear effects, gravity.

use super::kinematics::{Accel, kinematics_pass};
use crate::model::{Data, Model};
use crate::spatial::{Force, Motion, SpatialInertia};
use nalgebra::DVector;

/// Which part of the dynamics a pass computes.
#[derive(Clone, Copy)]
enum Terms<'a> {
    /// τ = M a + C v + g.
    Full(&'a DVector<f64>, &'a DVector<f64>),
    /// h = C v + g.
    Nonlinear(&'a DVector<f64>),
    /// g.
    Gravity,
}

/// One RNEA pass (Featherstone *RBDA* Table 5.1, world coordinates):
/// `f_i = I_i (a_i − a_g) + v_i ×* I_i v_i`, `f_λ(i) += f_i`, `τ_i = S_iᵀ f_i`,
/// where `a_g` is the gravity acceleration (the world accelerating upwards).
fn rnea_pass(model: &Model, data: &mut Data, q: &DVector<f64>, terms: Terms, out: &mut DVector<f64>) {
    match terms {
        Terms::Full(v, a) => kinematics_pass(model, data, q, Some(v), Accel::Given(a)),
        Terms::Nonlinear(v) => kinematics_pass(model, data, q, Some(v), Accel::Zero),
        Terms::Gravity => kinematics_pass(model, data, q, None, Accel::Skip),
    }
    let a_gravity = Motion::new(-model.gravity, nalgebra::Vector3::zeros());
    for i in 1..model.njoints() {
        let inertia = SpatialInertia::from_body(&model.inertias[i], &data.o_m_i[i]);
        data.of[i] = match terms {
            Terms::Gravity => inertia.act(&a_gravity),
            _ => {
                let ov = data.ov[i];
                inertia.act(&(data.oa[i] + a_gravity)) + ov.cross_force(&inertia.act(&ov))
            }
        };
    }
    data.of[0] = Force::ZERO;
    for i in (1..model.njoints()).rev() {
        let joint = &model.joints[i];
        let f = data.of[i];
        for k in joint.idx_v..joint.idx_v + joint.nv() {
            out[k] = data.joint_columns[k].dot(&f);
        }
        data.of[joint.parent] += f;
    }
}

/// Inverse dynamics `τ = M(q) a + C(q, v) v + g(q)` into `data.tau`.
pub fn rnea<'d>(
    model: &Model,
    data: &'d mut Data,
    q: &DVector<f64>,
    v: &DVector<f64>,
    a: &DVector<f64>,
) -> &'d DVector<f64> {
    let mut out = std::mem::replace(&mut data.tau, DVector::zeros(0));
    rnea_pass(model, data, q, Terms::Full(v, a), &mut out);
    data.tau = out;
    &data.tau
}

/// Nonlinear effects `h(q, v) = C(q, v) v + g(q)` into `data.nle`.
pub fn nonlinear_effects<'d>(
    model: &Model,
    data: &'d mut Data,
    q: &DVector<f64>,
    v: &DVector<f64>,
) -> &'d DVector<f64> {
    let mut out = std::mem::replace(&mut data.nle, DVector::zeros(0));
    rnea_pass(model, data, q, Terms::Nonlinear(v), &mut out);
    data.nle = out;
    &data.nle
}

/// Generalised gravity `g(q)` into `data.gravity_torque`.
pub fn generalized_gravity<'d>(model: &Model, data: &'d mut Data, q: &DVector<f64>) -> &'d DVector<f64> {
    let mut out = std::mem::replace(&mut data.gravity_torque, DVector::zeros(0));
    rnea_pass(model, data, q, Terms::Gravity, &mut out);
    data.gravity_torque = out;
    &data.gravity_torque
}
