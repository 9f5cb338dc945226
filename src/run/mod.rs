//! What `stride run` needs around the controller: the MuJoCo bridge as a
//! child process, the run folder, and the telemetry consumer.

pub mod bridge;
pub mod folder;
pub mod log;
pub mod summary;
