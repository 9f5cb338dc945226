//! stride-core: the pieces every stride controller stands on.
//!
//! - [`model`], [`algorithms`]: floating-base rigid-body dynamics, shaped like
//!   pinocchio (a constant `Model`, a scratch `Data`, algorithms as free functions).
//! - [`robot`]: a robot definition (`robot.toml` + URDF + MuJoCo scene).
//! - [`qp`]: one dense QP interface with a Clarabel reference backend and a pure-Rust Goldfarb–Idnani active-set backend.

pub mod qp;
