//! The linearised friction cone (seed slide "Centroidal Dynamics (2)",
//! "Approximation Cone", whose basis omits μ, i.e. takes μ = 1; here with μ):
//! `U = [u_1 … u_m]`, `u_i = [μ cos(2π(i−1)/m), μ sin(2π(i−1)/m), 1]` in the
//! contact frame. Edges lie on the true cone, so `f = R_C U ρ`, `ρ ≥ 0`, is an
//! inner (conservative) pyramid.

use nalgebra::{Matrix3, Vector3};
use serde::Deserialize;

/// Which frame the cone is expressed in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ConeFrame {
    /// World axes: normal = world z (flat ground). Default: a point foot's own
    /// frame follows the shank, not the ground.
    #[default]
    World,
    /// The contact frame `R_C` from the robot's contact (for a wheel: z along
    /// the ground normal, x along the rolling direction).
    Contact,
}

impl ConeFrame {
    pub fn rotation(self, contact_rotation: &Matrix3<f64>) -> Matrix3<f64> {
        match self {
            ConeFrame::World => Matrix3::identity(),
            ConeFrame::Contact => *contact_rotation,
        }
    }
}

/// Edge `i` (0-based) of an `m`-edge pyramid of friction coefficient `mu`, contact frame.
pub fn edge(mu: f64, m: usize, i: usize) -> Vector3<f64> {
    let a = 2.0 * std::f64::consts::PI * i as f64 / m as f64;
    Vector3::new(mu * a.cos(), mu * a.sin(), 1.0)
}

/// Inward normal of face `i` (between edges `i` and `i+1`), contact frame:
/// a force `f` lies in the pyramid iff `n_iᵀ f ≥ 0` for every face.
pub fn face_normal(mu: f64, m: usize, i: usize) -> Vector3<f64> {
    let n = edge(mu, m, i).cross(&edge(mu, m, (i + 1) % m));
    n / n.norm()
}

/// Whether the contact-frame force `f` lies in the `m`-edge pyramid, up to `tol` (N).
pub fn in_pyramid(mu: f64, m: usize, f: &Vector3<f64>, tol: f64) -> bool {
    f.z >= -tol && (0..m).all(|i| face_normal(mu, m, i).dot(f) >= -tol)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn edges_inside_and_faces_point_in() {
        for m in [3, 4, 6, 8] {
            for i in 0..m {
                let e = edge(0.6, m, i);
                assert!((e.xy().norm() - 0.6).abs() < 1e-12);
                assert!(in_pyramid(0.6, m, &e, 1e-12));
            }
            assert!(in_pyramid(0.6, m, &Vector3::z(), 0.0));
            assert!(!in_pyramid(0.6, m, &Vector3::new(1.0, 0.0, 1.0), 1e-9));
            assert!(!in_pyramid(0.6, m, &Vector3::new(0.0, 0.0, -1.0), 1e-9));
        }
    }
}
