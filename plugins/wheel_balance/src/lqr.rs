//! The sagittal wheeled inverted pendulum and its LQR.
//!
//! The CoM c moves over the wheels' contact point p as a linear inverted
//! pendulum of height z_c (ω₀² = g / z_c), the wheels' rolling being the
//! moving support: `c̈ = ω₀² (c − p)`, the input is the wheels' acceleration
//! over the ground `u = p̈`. With the lean `e = c − p`:
//! ```text
//!   X = [s − s_ref, ṗ − v_ref, e − e_ref, ė],   e_ref = a_ref / ω₀²
//!   Ẋ = A X + B (u − a_ref),   A = [0 1 0 0; 0 0 0 0; 0 0 0 1; 0 0 ω₀² 0],   B = [0 1 0 −1]ᵀ
//! ```
//! (s the distance rolled along the heading). Discretised at the tick
//! (`A_d = I + A dt`, `B_d = B dt`), the infinite-horizon LQR gain
//! `K = (R + B_dᵀ P B_d)⁻¹ B_dᵀ P A_d` comes from the discrete algebraic
//! Riccati equation, solved by the structure-preserving doubling algorithm
//! (Chu, Fan, Lin & Wang 2004), which converges quadratically: a few dozen
//! 4 × 4 steps, cheap enough to reschedule the gain when ω₀ changes with
//! the height.

use nalgebra::{Matrix4, RowVector4, Vector4};

/// `A_d`, `B_d` of the pendulum at ω₀ and time step `dt`.
pub fn pendulum(omega: f64, dt: f64) -> (Matrix4<f64>, Vector4<f64>) {
    let mut a = Matrix4::identity();
    a[(0, 1)] = dt;
    a[(2, 3)] = dt;
    a[(3, 2)] = omega * omega * dt;
    (a, Vector4::new(0.0, dt, 0.0, -dt))
}

/// The discrete LQR gain for `x⁺ = A x + B u`, cost `Σ xᵀ Q x + r u²`, with
/// Q diagonal. `None` if the doubling does not converge (an unstabilisable
/// pair, or non-positive weights).
pub fn lqr_gain(a: &Matrix4<f64>, b: &Vector4<f64>, q: &Vector4<f64>, r: f64) -> Option<RowVector4<f64>> {
    let p = dare(a, b, q, r)?;
    let s = r + (b.transpose() * p * b)[0];
    let k = (b.transpose() * p * a) / s;
    k.iter().all(|x| x.is_finite()).then_some(k)
}

/// P solving `P = Aᵀ P A − Aᵀ P B (r + Bᵀ P B)⁻¹ Bᵀ P A + Q` by doubling:
/// `A₀ = A, G₀ = B r⁻¹ Bᵀ, H₀ = Q`; `W = I + G H`;
/// `A⁺ = A W⁻¹ A`, `G⁺ = G + A W⁻¹ G Aᵀ`, `H⁺ = H + Aᵀ H W⁻¹ A`; H → P.
pub fn dare(a: &Matrix4<f64>, b: &Vector4<f64>, q: &Vector4<f64>, r: f64) -> Option<Matrix4<f64>> {
    if !(r > 0.0 && q.iter().all(|&x| x >= 0.0)) {
        return None;
    }
    let (mut ak, mut g, mut h) = (*a, b * b.transpose() / r, Matrix4::from_diagonal(q));
    for _ in 0..100 {
        let w_inv = (Matrix4::identity() + g * h).try_inverse()?;
        let a_next = ak * w_inv * ak;
        let g_next = g + ak * w_inv * g * ak.transpose();
        let h_next = h + ak.transpose() * h * w_inv * ak;
        let converged = (h_next - h).norm() <= 1e-12 * h_next.norm();
        (ak, g, h) = (a_next, g_next, h_next);
        if converged {
            let p = (h + h.transpose()) * 0.5;
            return p.iter().all(|x| x.is_finite()).then_some(p);
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn doubling_solves_the_riccati_equation_and_stabilises() {
        for (omega, dt) in [(3.5, 1e-3), (4.2, 1e-3), (3.8, 5e-3)] {
            let (a, b) = pendulum(omega, dt);
            let (q, r) = (Vector4::new(10.0, 20.0, 400.0, 10.0), 1.0);
            let p = dare(&a, &b, &q, r).unwrap();
            let s = r + (b.transpose() * p * b)[0];
            let residual = a.transpose() * p * a - a.transpose() * p * b * (b.transpose() * p * a) / s
                + Matrix4::from_diagonal(&q)
                - p;
            assert!(residual.norm() < 1e-8 * p.norm(), "ω₀ {omega}: residual {}", residual.norm());
            let k = lqr_gain(&a, &b, &q, r).unwrap();
            let closed = a - b * k;
            let rho = closed.complex_eigenvalues().iter().map(|l| l.norm()).fold(0.0, f64::max);
            assert!(rho < 1.0, "ω₀ {omega}: spectral radius {rho}");
            // the gain leans the CoM forward to accelerate: u grows with the lean e (K[2] < 0)
            assert!(k[2] < 0.0, "{k}");
        }
    }

    #[test]
    fn scalar_riccati_matches_its_closed_form() {
        // x⁺ = x + dt u embedded in the first state: P₀₀ solves p = p − p² dt² / (r + p dt²) + q,
        // i.e. p² dt² = q (r + p dt²): p = (q dt² + sqrt(q² dt⁴ + 4 q r dt²)) / (2 dt²).
        let dt = 0.01;
        // (states 1..3 decay at 0.5 per step and cost nothing: their block of P is 0)
        let b = Vector4::new(dt, 0.0, 0.0, 0.0);
        let (q, r) = (3.0, 2.0);
        let mut a1 = Matrix4::identity() * 0.5;
        a1[(0, 0)] = 1.0;
        let p = dare(&a1, &b, &Vector4::new(q, 0.0, 0.0, 0.0), r).unwrap();
        let want = (q * dt * dt + (q * q * dt.powi(4) + 4.0 * q * r * dt * dt).sqrt()) / (2.0 * dt * dt);
        assert!((p[(0, 0)] - want).abs() < 1e-9 * want, "{} vs {want}", p[(0, 0)]);
    }

    #[test]
    fn bad_weights_are_refused() {
        let (a, b) = pendulum(3.5, 1e-3);
        assert!(lqr_gain(&a, &b, &Vector4::new(1.0, 1.0, 1.0, 1.0), 0.0).is_none());
        assert!(lqr_gain(&a, &b, &Vector4::new(-1.0, 1.0, 1.0, 1.0), 1.0).is_none());
    }
}
