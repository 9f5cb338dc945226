//! The robot's dynamics at the measured state, computed once per tick before
//! the stages run, so that no stage recomputes them.

use crate::algorithms::{
    ReferenceFrame, ccrba, center_of_mass, crba, forward_kinematics, frame_jacobian, generalized_gravity,
    jacobian_center_of_mass, nonlinear_effects,
};
use crate::model::Data;
use crate::robot::{ContactPoint, Robot};
use crate::spatial::Motion;
use nalgebra::{DVector, Matrix6xX};

/// Kinematics and dynamics at (q, v). Written by [`RobotDynamics::update`], read by every stage.
#[derive(Clone, Debug)]
pub struct RobotDynamics {
    /// Scratch of the algorithms, left holding FK at (q, v, 0) and M, h, c, J_c.
    pub data: Data,
    /// Per contact: the point in contact, its Jacobian (6 × nv, world axes) and drift `J̇ v`.
    pub contact_points: Vec<ContactPoint>,
    pub contact_jacobians: Vec<Matrix6xX<f64>>,
    pub contact_drifts: Vec<Motion>,
    /// Base frame Jacobian (6 × nv, world axes at the base origin).
    pub base_jacobian: Matrix6xX<f64>,
    zero: DVector<f64>,
}

impl RobotDynamics {
    pub fn new(robot: &Robot) -> Self {
        let nv = robot.model.nv;
        let nc = robot.contacts.len();
        Self {
            data: Data::new(&robot.model),
            contact_points: vec![
                ContactPoint { joint: 0, position: Default::default(), rotation: Default::default() };
                nc
            ],
            contact_jacobians: vec![Matrix6xX::zeros(nv); nc],
            contact_drifts: vec![Motion::ZERO; nc],
            base_jacobian: Matrix6xX::zeros(nv),
            zero: DVector::zeros(nv),
        }
    }

    /// Updates everything at (q, v): M (`data.mass_matrix`), h (`data.nle`), g (`data.gravity_torque`),
    /// the centroidal momentum matrix A_G and momentum h_G (`data.centroidal_matrix`,
    /// `data.centroidal_momentum`), CoM, its velocity and Jacobian, contact Jacobians and drifts, and FK
    /// at (q, v, 0) last so that `data.ov`/`data.oa` hold velocities and drifts.
    pub fn update(&mut self, robot: &Robot, q: &DVector<f64>, v: &DVector<f64>) {
        let model = &robot.model;
        let d = &mut self.data;
        ccrba(model, d, q, v);
        crba(model, d, q);
        nonlinear_effects(model, d, q, v);
        generalized_gravity(model, d, q);
        jacobian_center_of_mass(model, d, q);
        center_of_mass(model, d, q, Some(v));
        forward_kinematics(model, d, q, Some(v), Some(&self.zero));
        for (k, c) in robot.contacts.iter().enumerate() {
            self.contact_points[k] = c.jacobian(model, d, &mut self.contact_jacobians[k]);
            self.contact_drifts[k] = c.jdot_v_at(model, d, &self.contact_points[k]);
        }
        frame_jacobian(model, d, robot.base_frame, ReferenceFrame::LocalWorldAligned, &mut self.base_jacobian);
    }
}
