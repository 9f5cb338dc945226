//! `joint_pd`: a joint controller that tracks, per joint,
//! `q_des(t) = q₀ + A sin(2π f t + φ)` (q₀ the standing posture) with the
//! bridge's joint PD, `τ = τ_ff + k_p (q_des − q) + k_d (q̇_des − q̇)`, and a
//! feed-forward `τ_ff`: none, gravity `g_j(q)`, or inverse dynamics
//! `M_jj(q) q̈_des + h_j(q, q̇)` (the actuated rows; exact when the base is
//! fixed).
//!
//! ```toml
//! [[stages]]
//! stage = "joint_controller"
//! plugin = "joint_pd"
//! [stages.params]
//! amplitude = 0.3             # rad, one value or one per joint
//! frequency_hz = 0.5          # one value or one per joint
//! phase = 0.0                 # rad, one value or one per joint
//! feedforward = "inverse_dynamics"   # "none" | "gravity" | "inverse_dynamics"
//! # kp = [..], kd = [..]      # default: the robot's gains (robot.toml)
//! ```

use serde::Deserialize;
use stride_core::config::ConfigError;
use stride_core::control::{Claims, FrameAccess, Params, Slot, Stage, StageError, StageKind, StagePlugin, TickContext};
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
            PerJoint::Each(v) => Err(params.error(
                &format!("{}.{key}", params.key),
                format!("expected {n} values (one per joint), got {}", v.len()),
            )),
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
    feedforward: Feedforward,
    kp: Option<Vec<f64>>,
    kd: Option<Vec<f64>>,
}

/// The feed-forward torque.
#[derive(Deserialize, Debug, Clone, Copy, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
enum Feedforward {
    #[default]
    None,
    Gravity,
    InverseDynamics,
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
    feedforward: Feedforward,
    /// This tick's reference accelerations q̈_des (scratch).
    acceleration: Vec<f64>,
}

impl StagePlugin for JointPd {
    const NAME: &'static str = "joint_pd";
    const KIND: StageKind = StageKind::JointController;
    /// Reads only the state and its own reference; writes the command.
    const CLAIMS: Claims = Claims::new(&[], &[Slot::Command]);

    fn create(params: &Params, robot: &Robot) -> Result<Self, ConfigError> {
        let p: JointPdParams = params.parse()?;
        let n = robot.model.n_actuated();
        let gains =
            |given: &Option<Vec<f64>>, key: &str, default: fn(&stride_core::robot::JointSpec) -> f64| match given {
                Some(v) => PerJoint::Each(v.clone()).expand(n, key, params),
                None => Ok(robot.joints.iter().map(default).collect()),
            };
        Ok(JointPd {
            center: robot.standing_q.iter().skip(7).copied().collect(),
            amplitude: p.amplitude.expand(n, "amplitude", params)?,
            omega: p
                .frequency_hz
                .expand(n, "frequency_hz", params)?
                .iter()
                .map(|f| 2.0 * std::f64::consts::PI * f)
                .collect(),
            phase: p.phase.expand(n, "phase", params)?,
            kp: gains(&p.kp, "kp", |j| j.kp)?,
            kd: gains(&p.kd, "kd", |j| j.kd)?,
            feedforward: p.feedforward,
            acceleration: vec![0.0; n],
        })
    }
}

impl JointPd {
    /// Desired position, velocity and acceleration of joint `j` at time `t`.
    pub fn reference(&self, j: usize, t: f64) -> (f64, f64, f64) {
        let (a, w) = (self.amplitude[j], self.omega[j]);
        let (s, c) = (w * t + self.phase[j]).sin_cos();
        (self.center[j] + a * s, a * w * c, -a * w * w * s)
    }
}

impl Stage for JointPd {
    fn process(&mut self, ctx: &TickContext, frame: &mut FrameAccess) -> Result<(), StageError> {
        let cmd = frame.command.write()?;
        cmd.mode = CommandMode::Torque;
        let d = &ctx.dynamics.data;
        let n = self.center.len();
        for j in 0..n {
            let (q, qd, qdd) = self.reference(j, ctx.time);
            cmd.q_des[j] = q;
            cmd.qd_des[j] = qd;
            cmd.kp[j] = self.kp[j];
            cmd.kd[j] = self.kd[j];
            self.acceleration[j] = qdd;
        }
        for j in 0..n {
            cmd.tau_ff[j] = match self.feedforward {
                Feedforward::None => 0.0,
                Feedforward::Gravity => d.gravity_torque[6 + j],
                Feedforward::InverseDynamics => {
                    let inertial: f64 = (0..n).map(|k| d.mass_matrix[(6 + j, 6 + k)] * self.acceleration[k]).sum();
                    inertial + d.nle[6 + j]
                }
            };
        }
        Ok(())
    }
}

stride_core::export_plugin! { stages: [JointPd], tasks: [] }
