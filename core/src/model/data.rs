//! Scratch memory written by the algorithms (pinocchio's `Data`). Sized once
//! from a [`Model`]; no algorithm allocates afterwards.

use super::Model;
use crate::spatial::{Force, Motion, Se3, SpatialInertia};
use nalgebra::{DMatrix, DVector, Matrix3xX, Matrix6xX, Vector3, Vector6};

/// Results and intermediate quantities of the algorithms. Every field is in
/// the world frame unless its name or its comment says otherwise (`li_m_i`:
/// parent frame).
#[derive(Clone, Debug)]
pub struct Data {
    /// Placement of each joint frame in its parent joint's frame.
    pub li_m_i: Vec<Se3>,
    /// Placement of each joint frame in the world.
    pub o_m_i: Vec<Se3>,
    /// Placement of each frame in the world.
    pub o_m_f: Vec<Se3>,
    /// World-frame motion-subspace columns of every joint, one per velocity
    /// index: the columns of the full joint Jacobian (pinocchio's `data.J`).
    pub joint_columns: Vec<Motion>,
    /// Spatial velocity of each body (world frame, at the world origin).
    pub ov: Vec<Motion>,
    /// Spatial acceleration of each body (world frame, at the world origin), gravity excluded.
    pub oa: Vec<Motion>,
    /// Net spatial force on each body, then (after the backward pass) on its subtree.
    pub of: Vec<Force>,
    /// Composite (subtree) inertia of each joint about the world origin.
    pub o_ycrb: Vec<SpatialInertia>,
    /// Composite (subtree) inertia of each joint in its own frame, about its
    /// origin (crba scratch; pinocchio's `data.Ycrb`).
    pub ycrb: Vec<SpatialInertia>,
    /// `I^c_i S_k` for each velocity index k of a 1-DoF joint i: the momentum
    /// of joint i's subtree moving at S_k, expressed in the frame of the
    /// joint crba last moved it to (crba scratch; pinocchio's `data.Fcrb`).
    /// A free-flyer's entries are not written.
    pub ycrb_columns: Vec<Force>,
    /// Joint-space mass matrix M(q): both triangles from
    /// [`crba`](crate::algorithms::crba), the upper one from
    /// [`crba_upper`](crate::algorithms::crba_upper).
    pub mass_matrix: DMatrix<f64>,
    /// Joint torques from [`rnea`](crate::algorithms::rnea).
    pub tau: DVector<f64>,
    /// Nonlinear effects h(q, v) = C(q, v) v + g(q).
    pub nle: DVector<f64>,
    /// Generalised gravity g(q).
    pub gravity_torque: DVector<f64>,
    /// Centre of mass, its velocity and Jacobian.
    pub com: Vector3<f64>,
    pub vcom: Vector3<f64>,
    pub jacobian_com: Matrix3xX<f64>,
    /// Mass of each subtree.
    pub subtree_mass: Vec<f64>,
    /// First mass moment `Σ m_i c_i` of each subtree (world frame).
    pub subtree_moment: Vec<Vector3<f64>>,
    /// Centroidal momentum matrix A_G (linear rows first, angular about the CoM).
    pub centroidal_matrix: Matrix6xX<f64>,
    /// Centroidal momentum h_G = A_G v.
    pub centroidal_momentum: Vector6<f64>,
    /// Centroidal momentum drift Ȧ_G v.
    pub centroidal_drift: Vector6<f64>,
}

impl Data {
    pub fn new(model: &Model) -> Self {
        let nj = model.njoints();
        let nv = model.nv;
        Self {
            li_m_i: vec![Se3::identity(); nj],
            o_m_i: vec![Se3::identity(); nj],
            o_m_f: vec![Se3::identity(); model.frames.len()],
            joint_columns: vec![Motion::ZERO; nv],
            ov: vec![Motion::ZERO; nj],
            oa: vec![Motion::ZERO; nj],
            of: vec![Force::ZERO; nj],
            o_ycrb: vec![SpatialInertia::ZERO; nj],
            ycrb: vec![SpatialInertia::ZERO; nj],
            ycrb_columns: vec![Force::ZERO; nv],
            mass_matrix: DMatrix::zeros(nv, nv),
            tau: DVector::zeros(nv),
            nle: DVector::zeros(nv),
            gravity_torque: DVector::zeros(nv),
            com: Vector3::zeros(),
            vcom: Vector3::zeros(),
            jacobian_com: Matrix3xX::zeros(nv),
            subtree_mass: vec![0.0; nj],
            subtree_moment: vec![Vector3::zeros(); nj],
            centroidal_matrix: Matrix6xX::zeros(nv),
            centroidal_momentum: Vector6::zeros(),
            centroidal_drift: Vector6::zeros(),
        }
    }
}
