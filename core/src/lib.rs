//! stride-core: the pieces every stride controller stands on.
//!
//! - [`model`], [`algorithms`]: floating-base rigid-body dynamics, shaped like
//!   pinocchio (a constant `Model`, a scratch `Data`, algorithms as free functions).
//! - [`robot`]: a robot definition (`robot.toml` + URDF + MuJoCo scene).

pub mod algorithms;
pub mod config;
pub mod model;
pub mod robot;
pub mod spatial;
pub mod wire;
pub mod control;
