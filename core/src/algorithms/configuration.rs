//! Configurations on the free-flyer manifold: neutral, integrate, difference.

use crate::model::{JointKind, Model};
use crate::spatial::{Motion, Se3, exp6, log6, matrix_to_quat, quat_to_matrix};
use nalgebra::{DVector, Vector3};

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

fn base_placement(q: &[f64]) -> Se3 {
    Se3::new(quat_to_matrix(q[3], q[4], q[5], q[6]), Vector3::new(q[0], q[1], q[2]))
}

/// `q ⊕ v` into `out`: the base moves by the body twist, `M' = M exp6(v_b)`;
/// other joints add.
pub fn integrate(model: &Model, q: &DVector<f64>, v: &DVector<f64>, out: &mut DVector<f64>) {
    for j in model.joints.iter().skip(1) {
        let (iq, iv) = (j.idx_q, j.idx_v);
        match j.kind {
            JointKind::FreeFlyer => {
                let m = base_placement(&q.as_slice()[iq..]).compose(&exp6(&Motion::from_slice(&v.as_slice()[iv..])));
                out.fixed_rows_mut::<3>(iq).copy_from(&m.translation);
                let quat = matrix_to_quat(&m.rotation);
                // Keep the hemisphere of the input quaternion.
                let dot: f64 = (0..4).map(|k| q[iq + 3 + k] * quat[k]).sum();
                let sign = if dot < 0.0 { -1.0 } else { 1.0 };
                for k in 0..4 {
                    out[iq + 3 + k] = sign * quat[k];
                }
            }
            JointKind::Universe => {}
            _ => out[iq] = q[iq] + v[iv],
        }
    }
}

/// `q1 ⊖ q0` into `out` (nv): the base's body twist `log6(M0⁻¹ M1)`;
/// other joints subtract. Inverse of [`integrate`].
pub fn difference(model: &Model, q0: &DVector<f64>, q1: &DVector<f64>, out: &mut DVector<f64>) {
    for j in model.joints.iter().skip(1) {
        let (iq, iv) = (j.idx_q, j.idx_v);
        match j.kind {
            JointKind::FreeFlyer => {
                let m0 = base_placement(&q0.as_slice()[iq..]);
                let m1 = base_placement(&q1.as_slice()[iq..]);
                let d = log6(&m0.inverse().compose(&m1));
                out.fixed_rows_mut::<3>(iv).copy_from(&d.linear);
                out.fixed_rows_mut::<3>(iv + 3).copy_from(&d.angular);
            }
            JointKind::Universe => {}
            _ => out[iv] = q1[iq] - q0[iq],
        }
    }
}
