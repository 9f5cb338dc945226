//! The last gate before a motor: a command with a NaN or infinite value never
//! leaves the controller, torques are clamped to the joint limits, and safe
//! mode (joint damping) replaces any command once a fault has happened.

use crate::robot::Robot;
use crate::wire::{Command, CommandMode, State};

/// Why the controller stopped trusting itself.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Fault {
    pub tick: u64,
    pub time_s: f64,
    /// The stage (plug-in) or check that raised it.
    pub source: String,
    pub message: String,
}

/// Checks a received state: sizes and finiteness (the wire decoder already
/// rejects NaN; this guards other sources).
pub fn check_state(robot: &Robot, state: &State) -> Result<(), String> {
    let m = &robot.model;
    if state.q.len() != m.nq || state.v.len() != m.nv {
        return Err(format!(
            "state has nq = {}, nv = {}; the robot needs {} and {}",
            state.q.len(),
            state.v.len(),
            m.nq,
            m.nv
        ));
    }
    if state.q.iter().chain(&state.v).any(|x| !x.is_finite()) {
        return Err("state has a non-finite value".into());
    }
    let quat = &state.q[3..7];
    let norm = quat.iter().map(|x| x * x).sum::<f64>().sqrt();
    if (norm - 1.0).abs() > 1e-3 {
        return Err(format!("base quaternion has norm {norm}"));
    }
    Ok(())
}

/// Makes `cmd` safe to send: rejects non-finite values (Err: the caller
/// faults), clamps feed-forward torques to `robot.joints[j].torque_limit` and
/// gains to be non-negative. Returns how many torques were clamped.
pub fn sanitize_command(robot: &Robot, cmd: &mut Command) -> Result<usize, String> {
    let n = robot.joints.len();
    if cmd.tau_ff.len() != n || cmd.q_des.len() != n || cmd.qd_des.len() != n || cmd.kp.len() != n || cmd.kd.len() != n
    {
        return Err(format!("command is not sized for {n} joints"));
    }
    let mut clamped = 0;
    for j in 0..n {
        let values = [cmd.tau_ff[j], cmd.q_des[j], cmd.qd_des[j], cmd.kp[j], cmd.kd[j]];
        if values.iter().any(|x| !x.is_finite()) {
            return Err(format!("non-finite command for joint {j}"));
        }
        let limit = robot.joints[j].torque_limit;
        if cmd.tau_ff[j].abs() > limit {
            cmd.tau_ff[j] = cmd.tau_ff[j].clamp(-limit, limit);
            clamped += 1;
        }
        cmd.kp[j] = cmd.kp[j].max(0.0);
        cmd.kd[j] = cmd.kd[j].max(0.0);
    }
    Ok(clamped)
}

/// Safe mode: joint damping with the robot's default `kd`, nothing else.
pub fn damping_command(robot: &Robot, cmd: &mut Command) {
    cmd.mode = CommandMode::Damping;
    for (j, spec) in robot.joints.iter().enumerate() {
        cmd.tau_ff[j] = 0.0;
        cmd.kp[j] = 0.0;
        cmd.qd_des[j] = 0.0;
        cmd.kd[j] = spec.kd.max(1.0);
    }
}
