//! Composite rigid body algorithm: the joint-space mass matrix.

use super::kinematics::{Accel, kinematics_pass};
use crate::model::{Data, JointKind, Model};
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

/// Joint-space mass matrix `M(q)` into `data.mass_matrix`, both triangles:
/// [`crba_upper`] with every entry also written to its mirror image.
pub fn crba<'d>(model: &Model, data: &'d mut Data, q: &DVector<f64>) -> &'d DMatrix<f64> {
    mass_matrix::<true>(model, data, q);
    &data.mass_matrix
}

/// The upper triangle (row ≤ column) of the joint-space mass matrix `M(q)`
/// into `data.mass_matrix`, as pinocchio's `crba` computes it; the strictly
/// lower triangle is not written. `M_{jk} = S_jᵀ I^c_i S_k` for every column
/// j of joint i and every column k of a joint in i's subtree, whose composite
/// inertia is `I^c_i` (Featherstone *RBDA* Table 6.2, world-frame form).
pub fn crba_upper<'d>(model: &Model, data: &'d mut Data, q: &DVector<f64>) -> &'d DMatrix<f64> {
    mass_matrix::<false>(model, data, q);
    &data.mass_matrix
}

/// The pass behind [`crba`] (`SYMMETRIC`) and [`crba_upper`]. Joints are
/// visited leaves first, so the momenta `F_k = I^c S_k` of a joint's subtree
/// (`ycrb_columns`) are known when its rows are filled; the subtree's columns
/// are contiguous (depth-first order). A free-flyer's six rows are `Xᵀ F_k`,
/// the subtree momenta in the joint's own frame, and its diagonal block is
/// `Xᵀ I^c X`, the composite inertia in that frame (`S = X`, its motion
/// transform), instead of six dot products per entry. Entries between joints
/// on different branches stay zero.
fn mass_matrix<const SYMMETRIC: bool>(model: &Model, data: &mut Data, q: &DVector<f64>) {
    kinematics_pass(model, data, q, None, Accel::Skip);
    composite_inertias(model, data);
    let nv = model.nv;
    let m = data.mass_matrix.as_mut_slice(); // column-major: (row r, column c) at c * nv + r
    for i in (1..model.njoints()).rev() {
        let joint = &model.joints[i];
        let start = joint.idx_v;
        let end = model.joints.get(model.subtree_end[i]).map_or(nv, |next| next.idx_v);
        let ycrb = &data.o_ycrb[i];
        match joint.kind {
            JointKind::Universe => {}
            JointKind::FreeFlyer => {
                let x = &data.o_m_i[i];
                let block = ycrb.act_inv(x).matrix();
                for c in 0..6 {
                    for r in 0..=c {
                        m[(start + c) * nv + start + r] = block[(r, c)];
                        if SYMMETRIC {
                            m[(start + r) * nv + start + c] = block[(r, c)];
                        }
                    }
                }
                for k in start + 6..end {
                    let f = x.act_inv_force(&data.ycrb_columns[k]).to_vector6();
                    m[k * nv + start..k * nv + start + 6].copy_from_slice(f.as_slice());
                    if SYMMETRIC {
                        for (r, x) in f.iter().enumerate() {
                            m[(start + r) * nv + k] = *x;
                        }
                    }
                }
            }
            JointKind::Revolute | JointKind::RevoluteUnbounded | JointKind::Prismatic => {
                let s = data.joint_columns[start];
                data.ycrb_columns[start] = ycrb.act(&s);
                // Row `start`, columns start..end (upper triangle, strided).
                for (k, f) in (start..end).zip(&data.ycrb_columns[start..end]) {
                    let x = s.dot(f);
                    m[k * nv + start] = x;
                    if SYMMETRIC {
                        m[start * nv + k] = x;
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn upper_triangle_is_crba_s() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../robots/wheel_legged_humanoid");
        let model = crate::robot::Robot::load(&dir).unwrap().model;
        let mut data = Data::new(&model);
        let q = DVector::from_fn(model.nq, |k, _| if (3..7).contains(&k) { 0.5 } else { 0.3 - 0.11 * k as f64 });
        let full = crba(&model, &mut data, &q).clone();
        assert!((&full - full.transpose()).amax() == 0.0, "crba: both triangles, mirrored exactly");
        let mut data = Data::new(&model);
        let upper = crba_upper(&model, &mut data, &q);
        assert_eq!(upper, &full.upper_triangle());
    }
}
