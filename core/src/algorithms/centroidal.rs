//! Centroidal dynamics: the centroidal momentum matrix and its drift
//! (Orin, Goswami & Lee, "Centroidal dynamics of a humanoid robot", 2013).

use super::kinematics::{Accel, kinematics_pass};
use crate::model::{Data, Model};
use crate::spatial::{Force, SpatialInertia};
use nalgebra::{DVector, Vector6};

/// Fills `o_ycrb` with each joint's composite (subtree) inertia about the world
/// origin (`I^c_λ(i) += I^c_i`, Featherstone *RBDA* §6.2, in world coordinates).
/// Needs `o_m_i`.
fn composite_inertias(model: &Model, data: &mut Data) {
    for i in 1..model.njoints() {
        data.o_ycrb[i] = SpatialInertia::from_body(&model.inertias[i], &data.o_m_i[i]);
    }
    data.o_ycrb[0] = SpatialInertia::ZERO;
    for i in (1..model.njoints()).rev() {
        let child = data.o_ycrb[i];
        data.o_ycrb[model.joints[i].parent] += child;
    }
}

/// Shifts a momentum taken about the world origin to the point `c`:
/// `[l; k_O − c × l]`.
#[inline]
fn about(c: &nalgebra::Vector3<f64>, h: &Force) -> Vector6<f64> {
    let k = h.angular - c.cross(&h.linear);
    Vector6::new(h.linear.x, h.linear.y, h.linear.z, k.x, k.y, k.z)
}

/// Centroidal momentum matrix `A_G` (6 × nv, linear rows first, angular
/// momentum about the CoM, world axes) into `data.centroidal_matrix`, with
/// `h_G = A_G v` into `data.centroidal_momentum` and the CoM into `data.com`.
/// Column k is the momentum of joint k's subtree moving at `S_k`:
/// `A_G[:, k] = shift_c(I^c_i S_k)`.
pub fn ccrba(model: &Model, data: &mut Data, q: &DVector<f64>, v: &DVector<f64>) {
    kinematics_pass(model, data, q, None, Accel::Skip);
    composite_inertias(model, data);
    let com = data.o_ycrb[1].com();
    data.com = com;
    for i in 1..model.njoints() {
        let joint = &model.joints[i];
        for k in joint.idx_v..joint.idx_v + joint.nv() {
            let h = data.o_ycrb[i].act(&data.joint_columns[k]);
            data.centroidal_matrix.set_column(k, &about(&com, &h));
        }
    }
    data.centroidal_momentum = &data.centroidal_matrix * v;
}

/// Centroidal momentum drift `Ȧ_G v` into `data.centroidal_drift`: the rate
/// of centroidal momentum at zero generalised acceleration,
/// `ḣ_O = Σ I_i a_i + v_i ×* I_i v_i` (with `a_i` from q̈ = 0), shifted to the
/// CoM; the shift's own rate `ċ × m ċ` vanishes.
pub fn centroidal_momentum_drift(model: &Model, data: &mut Data, q: &DVector<f64>, v: &DVector<f64>) -> Vector6<f64> {
    kinematics_pass(model, data, q, Some(v), Accel::Zero);
    let mut rate = Force::ZERO;
    let mut mass = 0.0;
    let mut moment = nalgebra::Vector3::zeros();
    for i in 1..model.njoints() {
        let inertia = SpatialInertia::from_body(&model.inertias[i], &data.o_m_i[i]);
        let ov = data.ov[i];
        rate += inertia.act(&data.oa[i]) + ov.cross_force(&inertia.act(&ov));
        mass += inertia.mass;
        moment += inertia.moment;
    }
    data.centroidal_drift = about(&(moment / mass), &rate);
    data.centroidal_drift
}
