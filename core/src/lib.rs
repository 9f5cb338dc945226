//! stride-core: the pieces every stride controller stands on.
//!
//! - [`model`], [`algorithms`]: floating-base rigid-body dynamics, shaped like
//!   pinocchio (a constant `Model`, a scratch `Data`, algorithms as free functions).
//! - [`robot`]: a robot definition (`robot.toml` + URDF + MuJoCo scene).
//! - [`transport`]: the stride wire format and the zenoh transport (bridge link, telemetry, cmd_vel, config).

pub mod transport;
