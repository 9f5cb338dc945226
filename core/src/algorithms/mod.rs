//! Rigid-body algorithms as free functions over `(&Model, &mut Data)`, named
//! as in pinocchio. They work in the world frame (pinocchio ≥ 2.6 style):
//! every body's velocity, acceleration, force and inertia is expressed at the
//! world origin with world axes, so composite quantities are plain sums.
//! The exception is [`crba`], which works in joint frames like pinocchio's
//! (its composite inertias and momentum columns move joint to parent).
//! None of them allocates.

mod centroidal;
mod com;
mod configuration;
mod crba;
mod jacobian;
mod kinematics;
mod rnea;

pub use centroidal::{ccrba, centroidal_momentum_drift};
pub use com::{center_of_mass, jacobian_center_of_mass};
pub use configuration::{ConfigurationError, check_configuration, difference, integrate, neutral};
pub use crba::{crba, crba_upper};
pub use jacobian::{
    ReferenceFrame, frame_classical_acceleration, frame_jacobian, point_classical_acceleration, point_jacobian,
};
pub use kinematics::{forward_kinematics, update_frame_placements};
pub use rnea::{generalized_gravity, nonlinear_effects, rnea};
