//! `joint_pd`: a joint controller that tracks, per joint,
//! `q_des(t) = q₀ + A sin(2π f t + φ)` (q₀ the standing posture) with the
//! bridge's joint PD, `τ = τ_ff + k_p (q_des − q) + k_d (q̇_des − q̇)`, and
//! optional gravity compensation `τ_ff = g_j(q)` (the actuated rows of g).
//!
//! ```toml
//! [[stages]]
//! stage = "joint_controller"
//! plugin = "joint_pd"
//! [stages.params]
//! amplitude = 0.3             # rad, one value or one per joint
//! frequency_hz = 0.5          # one value or one per joint
//! phase = 0.0                 # rad, one value or one per joint
//! gravity_compensation = true
//! # kp = [..], kd = [..]      # default: the robot's gains (robot.toml)
//! ```

use serde::Deserialize;
use stride_core::config::ConfigError;
use stride_core::control::{ControlFrame, Params, Stage, StageError, StageKind, StagePlugin, TickContext};
use stride_core::robot::Robot;
use stride_core::wire::CommandMode;

/// One value for every joint, or one per joint.
#[derive(Deserialize, Debug, Clone)]
#[serde(untagged)]
enum PerJoint {
    One(f64),
    Each(Vec<f64>),
}

impl PerJoint {
    fn expand(&self, n: usize, key: &str, params: &Params) -> Result<Vec<f64>, ConfigError> {
        match self {
            PerJoint::One(x) => Ok(vec![*x; n]),
            PerJoint::Each(v) if v.len() == n => Ok(v.clone()),
            PerJoint::Each(v) => Err(params.error(&format!("{}.{key}", params.key), format!("expected {n} values (one per joint), got {}", v.len()))),
        }
    }
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct JointPdParams {
    #[serde(default = "zero")]
    amplitude: PerJoint,
    #[serde(default = "zero")]
    frequency_hz: PerJoint,
    #[serde(default = "zero")]
    phase: PerJoint,
    #[serde(default)]
    gravity_compensation: bool,
    kp: Option<Vec<f64>>,
    kd: Option<Vec<f64>>,
}

fn zero() -> PerJoint {
    PerJoint::One(0.0)
}

/// Per-joint sinusoid tracking.
pub struct JointPd {
    center: Vec<f64>,
    amplitude: Vec<f64>,
    omega: Vec<f64>,
    phase: Vec<f64>,
    kp: Vec<f64>,
    kd: Vec<f64>,
    gravity_compensation: bool,
}

impl StagePlugin for JointPd {
    const NAME: &'static str = "joint_pd";
    const KIND: StageKind = StageKind::JointController;

    fn create(params: &Params, robot: &Robot) -> Result<Self, ConfigError> {
        let p: JointPdParams = params.parse()?;
        let n = robot.model.n_actuated();
        let gains = |given: &Option<Vec<f64>>, key: &str, default: fn(&stride_core::robot::JointSpec) -> f64| match given {
            Some(v) => PerJoint::Each(v.clone()).expand(n, key, params),
            None => Ok(robot.joints.iter().map(default).collect()),
        };
        Ok(JointPd {
            center: robot.standing_q.iter().skip(7).copied().collect(),
            amplitude: p.amplitude.expand(n, "amplitude", params)?,
            omega: p.frequency_hz.expand(n, "frequency_hz", params)?.iter().map(|f| 2.0 * std::f64::consts::PI * f).collect(),
            phase: p.phase.expand(n, "phase", params)?,
            kp: gains(&p.kp, "kp", |j| j.kp)?,
            kd: gains(&p.kd, "kd", |j| j.kd)?,
            gravity_compensation: p.gravity_compensation,
        })
    }
}

impl JointPd {
    /// Desired position and velocity of joint `j` at time `t`.
    pub fn reference(&self, j: usize, t: f64) -> (f64, f64) {
        let arg = self.omega[j] * t + self.phase[j];
        (self.center[j] + self.amplitude[j] * arg.sin(), self.amplitude[j] * self.omega[j] * arg.cos())
    }
}

impl Stage for JointPd {
    fn process(&mut self, ctx: &TickContext, frame: &mut ControlFrame) -> Result<(), StageError> {
        let cmd = &mut frame.command;
        cmd.mode = CommandMode::Torque;
        let gravity = &ctx.dynamics.data.gravity_torque;
        for j in 0..self.center.len() {
            let (q, qd) = self.reference(j, ctx.time);
            cmd.q_des[j] = q;
            cmd.qd_des[j] = qd;
            cmd.kp[j] = self.kp[j];
            cmd.kd[j] = self.kd[j];
            cmd.tau_ff[j] = if self.gravity_compensation { gravity[6 + j] } else { 0.0 };
        }
        Ok(())
    }
}

stride_core::export_plugin! { stages: [JointPd], tasks: [] }
