//! stride-core: the pieces every stride controller stands on.
//!
//! - [`model`], [`algorithms`], [`spatial`]: floating-base rigid-body dynamics,
//!   shaped like pinocchio (a constant `Model`, a scratch `Data`, algorithms as
//!   free functions).
//! - [`robot`]: a robot definition (`robot.toml` + URDF + MuJoCo scene).
//! - [`qp`]: one dense QP interface with a Clarabel reference backend and a
//!   pure-Rust Goldfarb–Idnani active-set backend.
//! - [`control`]: the data a tick reads and the stages hand each other, and
//!   the traits plug-ins implement.
//! - [`plugin`]: the plug-in ABI, the export macro and the loader.
//! - [`config`]: configuration files with located errors.
//! - [`scheduler`]: the controller's tick; [`runner`]: the loop around it, over any bridge.
//! - [`wire`]: the messages exchanged with bridges and monitors, and their
//!   binary format.

pub mod algorithms;
pub mod config;
pub mod control;
pub mod model;
pub mod plugin;
pub mod qp;
pub mod robot;
pub mod runner;
pub mod scheduler;
pub mod spatial;
pub mod wire;

/// Re-exported so plug-ins use exactly stride-core's versions.
pub use nalgebra;
pub use toml;
