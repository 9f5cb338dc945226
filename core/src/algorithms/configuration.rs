//! Configurations on the free-flyer manifold: neutral, integrate, difference.

use crate::model::{JointKind, Model};
use crate::spatial::{Motion, exp6_quat, log6_quat};
use nalgebra::{DVector, Quaternion, UnitQuaternion, Vector3};

/// Why a configuration vector is not valid for a model.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ConfigurationError {
    #[error("q has {got} entries, the model needs nq = {expected}")]
    Length { expected: usize, got: usize },
    #[error("q[{index}] is not finite ({value})")]
    NotFinite { index: usize, value: f64 },
    #[error("the base quaternion (qx qy qz qw) has norm {norm:.6}, not 1")]
    NotUnit { norm: f64 },
}

/// The neutral configuration: base at the origin, identity orientation, joints at 0.
pub fn neutral(model: &Model) -> DVector<f64> {
    let mut q = DVector::zeros(model.nq);
    for j in &model.joints {
        if j.kind == JointKind::FreeFlyer {
            q[j.idx_q + 6] = 1.0;
        }
    }
    q
}

/// Checks the length, finiteness and unit base quaternion of `q`.
pub fn check_configuration(model: &Model, q: &DVector<f64>) -> Result<(), ConfigurationError> {
    if q.len() != model.nq {
        return Err(ConfigurationError::Length { expected: model.nq, got: q.len() });
    }
    if let Some((index, &value)) = q.iter().enumerate().find(|(_, x)| !x.is_finite()) {
        return Err(ConfigurationError::NotFinite { index, value });
    }
    for j in model.joints.iter().filter(|j| j.kind == JointKind::FreeFlyer) {
        let norm = q.rows(j.idx_q + 3, 4).norm();
        if (norm - 1.0).abs() > 1e-6 {
            return Err(ConfigurationError::NotUnit { norm });
        }
    }
    Ok(())
}

/// The base's orientation `(qx qy qz qw)` and position.
fn base_pose(q: &[f64]) -> (UnitQuaternion<f64>, Vector3<f64>) {
    (UnitQuaternion::new_unchecked(Quaternion::new(q[6], q[3], q[4], q[5])), Vector3::new(q[0], q[1], q[2]))
}

/// `q ⊕ v` into `out`: the base moves by the body twist, `M' = M exp6(v_b)`
/// (quaternion `r' = r exp(ω_b)`, position `p' = p + r V(ω_b) v_b`, see
/// [`exp6_quat`]); other joints add. The quaternion is renormalised and keeps
/// the hemisphere of the input.
pub fn integrate(model: &Model, q: &DVector<f64>, v: &DVector<f64>, out: &mut DVector<f64>) {
    for j in model.joints.iter().skip(1) {
        let (iq, iv) = (j.idx_q, j.idx_v);
        match j.kind {
            JointKind::FreeFlyer => {
                let (r, p) = base_pose(&q.as_slice()[iq..]);
                let (dr, dp) = exp6_quat(&Motion::from_slice(&v.as_slice()[iv..]));
                out.fixed_rows_mut::<3>(iq).copy_from(&(p + r.transform_vector(&dp)));
                // ⟨r, r dr⟩ = |r|² cos θ/2: negative only when the step turns by more than π.
                let rq = r.quaternion() * dr.quaternion();
                let scale = dr.w.signum() / rq.norm();
                for (k, x) in [rq.i, rq.j, rq.k, rq.w].into_iter().enumerate() {
                    out[iq + 3 + k] = x * scale;
                }
            }
            JointKind::Universe => {}
            _ => out[iq] = q[iq] + v[iv],
        }
    }
}

/// `q1 ⊖ q0` into `out` (nv): the base's body twist `log6(M0⁻¹ M1)`, from
/// the quaternion `r0⁻¹ r1` and the translation `r0⁻¹ (p1 − p0)` (see
/// [`log6_quat`]); other joints subtract. Inverse of [`integrate`].
pub fn difference(model: &Model, q0: &DVector<f64>, q1: &DVector<f64>, out: &mut DVector<f64>) {
    for j in model.joints.iter().skip(1) {
        let (iq, iv) = (j.idx_q, j.idx_v);
        match j.kind {
            JointKind::FreeFlyer => {
                let (r0, p0) = base_pose(&q0.as_slice()[iq..]);
                let (r1, p1) = base_pose(&q1.as_slice()[iq..]);
                let d = log6_quat(&(r0.inverse() * r1), &r0.inverse_transform_vector(&(p1 - p0)));
                out.fixed_rows_mut::<3>(iv).copy_from(&d.linear);
                out.fixed_rows_mut::<3>(iv + 3).copy_from(&d.angular);
            }
            JointKind::Universe => {}
            _ => out[iv] = q1[iq] - q0[iq],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spatial::{Se3, exp6, log6, matrix_to_quat, quat_to_matrix};

    /// The matrix forms `M exp6(v)` and `log6(M0⁻¹ M1)` as references.
    fn placement(q: &[f64]) -> Se3 {
        Se3::new(quat_to_matrix(q[3], q[4], q[5], q[6]), Vector3::new(q[0], q[1], q[2]))
    }

    fn model() -> Model {
        crate::robot::Robot::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../robots/point_foot"))
            .unwrap()
            .model
    }

    #[test]
    fn integrate_and_difference_match_the_matrix_forms() {
        let model = model();
        let mut q = neutral(&model);
        let mut out_q = q.clone();
        let mut out_v = DVector::zeros(model.nv);
        let r = nalgebra::UnitQuaternion::from_euler_angles(0.3, -1.2, 2.9);
        q.rows_mut(0, 7).copy_from_slice(&[0.1, -0.4, 0.8, r.i, r.j, r.k, r.w]);
        // Steps from tiny (series branch) to beyond π (hemisphere flip).
        for scale in [1e-8, 1e-3, 0.5, 1.0, 2.0] {
            let v = DVector::from_fn(model.nv, |k, _| scale * (0.7 - 0.23 * k as f64));
            integrate(&model, &q, &v, &mut out_q);
            let m = placement(q.as_slice()).compose(&exp6(&Motion::from_slice(v.as_slice())));
            let want = matrix_to_quat(&m.rotation);
            let sign = if (0..4).map(|k| q[3 + k] * want[k]).sum::<f64>() < 0.0 { -1.0 } else { 1.0 };
            for k in 0..3 {
                assert!((out_q[k] - m.translation[k]).abs() < 1e-12, "scale {scale}: position");
            }
            for k in 0..4 {
                assert!((out_q[3 + k] - sign * want[k]).abs() < 1e-12, "scale {scale}: quaternion");
            }
            difference(&model, &q, &out_q, &mut out_v);
            // nalgebra's matrix logarithm (the reference) rounds a 1e-8 rad rotation to zero.
            if scale > 1e-6 {
                let d = log6(&placement(q.as_slice()).inverse().compose(&placement(out_q.as_slice())));
                let want = d.to_vector6();
                for k in 0..6 {
                    assert!((out_v[k] - want[k]).abs() < 1e-9, "scale {scale}: difference {k}");
                }
            }
            if scale < 1.0 {
                assert!((&out_v - &v).amax() < 1e-9, "scale {scale}: difference inverts integrate");
            }
        }
    }
}
