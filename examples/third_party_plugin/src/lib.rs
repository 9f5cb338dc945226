//! `posture_hold`: an example third-party stride plug-in (a
//! `joint_controller` stage) that holds the robot's standing posture.
//!
//! Per actuated joint j, every tick:
//!
//! ```text
//!   τ_j = g_j(q) + s(t)·k_p,j (q°_j − q_j) + k_d,j (0 − q̇_j)
//!   s(t) = s₀ + (1 − s₀)·smoothstep((t − t₀) / T_ramp),   smoothstep(x) = 3x² − 2x³ on [0, 1]
//! ```
//!
//! `q°` is the standing posture of `robot.toml` (or per-joint overrides),
//! `g_j(q)` the actuated rows of the generalised gravity (a feed-forward, so
//! the ramp starts from a robot that is already carried), and the stiffness
//! ramps up from `s₀` to full over `T_ramp` after the first tick `t₀`, so a
//! robot that starts away from its posture is pulled back gently rather than
//! kicked. Damping is applied in full from the first tick. The command goes
//! to the bridge's joint PD (`mode = torque`, `q_des`, `qd_des`, `kp`, `kd`,
//! `tau_ff`).
//!
//! ```toml
//! [[stages]]
//! stage = "joint_controller"
//! plugin = "posture_hold"
//! [stages.params]
//! ramp_s = 1.0                      # stiffness ramp duration [s] (0: full stiffness at once)
//! initial_stiffness = 0.0           # s₀, the fraction of k_p at the first tick
//! gravity_compensation = true       # feed-forward g(q)
//! # kp = 120.0                      # one value or one per joint; default: robot.toml's gains
//! # kd = [3, 3, 3, 3, 3, 3]
//! # posture = { left_knee = -0.8 }  # per-joint targets [rad]; default: the standing posture
//! ```
//!
//! See `docs/plugins.md` for how this crate is put together.

use serde::Deserialize;
use std::collections::BTreeMap;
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

/// The TOML parameters (`[stages.params]`). `deny_unknown_fields` turns a
/// typo into a located error with a "did you mean" suggestion.
#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct PostureHoldParams {
    /// Stiffness ramp duration [s]; 0 means full stiffness from the first tick.
    #[serde(default = "default_ramp")]
    ramp_s: f64,
    /// Fraction of the stiffness at the first tick, in [0, 1].
    #[serde(default)]
    initial_stiffness: f64,
    /// Feed-forward the actuated rows of g(q).
    #[serde(default = "yes")]
    gravity_compensation: bool,
    /// Position gains [N·m/rad]: one value or one per joint (default: robot.toml's).
    kp: Option<PerJoint>,
    /// Velocity gains [N·m·s/rad]: one value or one per joint (default: robot.toml's).
    kd: Option<PerJoint>,
    /// Per-joint posture targets by URDF joint name [rad] (default: the standing posture).
    #[serde(default)]
    posture: BTreeMap<String, f64>,
}

fn default_ramp() -> f64 {
    1.0
}

fn yes() -> bool {
    true
}

/// The stage: everything sized at creation, nothing allocated per tick.
#[derive(Debug)]
pub struct PostureHold {
    posture: Vec<f64>,
    kp: Vec<f64>,
    kd: Vec<f64>,
    ramp_s: f64,
    initial_stiffness: f64,
    gravity_compensation: bool,
    /// Time of the first tick after `start` (the ramp's origin).
    t0: Option<f64>,
    /// The stiffness fraction of the last tick (a counter for the run summary).
    last_scale: f64,
}

impl PostureHold {
    /// The stiffness fraction `s` at time `t`.
    pub fn stiffness_scale(&self, t: f64) -> f64 {
        let Some(t0) = self.t0 else { return self.initial_stiffness };
        let x = if self.ramp_s > 0.0 { ((t - t0) / self.ramp_s).clamp(0.0, 1.0) } else { 1.0 };
        let smooth = x * x * (3.0 - 2.0 * x);
        self.initial_stiffness + (1.0 - self.initial_stiffness) * smooth
    }

    /// The posture this stage holds (one angle per actuated joint).
    pub fn posture(&self) -> &[f64] {
        &self.posture
    }
}

/// Expands a per-joint parameter, or reports its key with what was expected.
fn per_joint(
    given: &Option<PerJoint>,
    default: Vec<f64>,
    n: usize,
    name: &str,
    params: &Params,
) -> Result<Vec<f64>, ConfigError> {
    let key = format!("{}.{name}", params.key);
    let values = match given {
        None => default,
        Some(PerJoint::One(x)) => vec![*x; n],
        Some(PerJoint::Each(v)) if v.len() == n => v.clone(),
        Some(PerJoint::Each(v)) => {
            return Err(
                params.error(&key, format!("expected one value or {n} values (one per joint), got {}", v.len()))
            );
        }
    };
    if let Some(bad) = values.iter().find(|x| !(x.is_finite() && **x >= 0.0)) {
        return Err(params.error(&key, format!("expected gains ≥ 0, got {bad}")));
    }
    Ok(values)
}

impl StagePlugin for PostureHold {
    const NAME: &'static str = "posture_hold";
    const KIND: StageKind = StageKind::JointController;
    /// Reads nothing of the frame (the posture and gains are its own); writes the command.
    const CLAIMS: Claims = Claims::new(&[], &[Slot::Command]);

    fn create(params: &Params, robot: &Robot) -> Result<Self, ConfigError> {
        let p: PostureHoldParams = params.parse()?;
        let key = |name: &str| format!("{}.{name}", params.key);
        if !(p.ramp_s.is_finite() && p.ramp_s >= 0.0) {
            return Err(params.error(&key("ramp_s"), format!("expected a duration ≥ 0 [s], got {}", p.ramp_s)));
        }
        if !(0.0..=1.0).contains(&p.initial_stiffness) {
            return Err(params.error(
                &key("initial_stiffness"),
                format!("expected a fraction in [0, 1], got {}", p.initial_stiffness),
            ));
        }
        let n = robot.model.n_actuated();
        let names: Vec<&str> = robot.model.actuated_joint_names().collect();
        let mut posture: Vec<f64> = robot.standing_q.iter().skip(7).copied().collect();
        for (joint, angle) in &p.posture {
            let Some(j) = names.iter().position(|n| n == joint) else {
                return Err(params
                    .error(&key("posture"), format!("unknown joint `{joint}`, expected one of {}", names.join(", "))));
            };
            if !angle.is_finite() {
                return Err(
                    params.error(&key("posture"), format!("joint `{joint}`: expected a finite angle, got {angle}"))
                );
            }
            posture[j] = *angle;
        }
        Ok(PostureHold {
            posture,
            kp: per_joint(&p.kp, robot.joints.iter().map(|j| j.kp).collect(), n, "kp", params)?,
            kd: per_joint(&p.kd, robot.joints.iter().map(|j| j.kd).collect(), n, "kd", params)?,
            ramp_s: p.ramp_s,
            initial_stiffness: p.initial_stiffness,
            gravity_compensation: p.gravity_compensation,
            t0: None,
            last_scale: p.initial_stiffness,
        })
    }
}

impl Stage for PostureHold {
    fn start(&mut self, _robot: &Robot) -> Result<(), StageError> {
        self.t0 = None;
        Ok(())
    }

    fn process(&mut self, ctx: &TickContext, frame: &mut FrameAccess) -> Result<(), StageError> {
        if !ctx.time.is_finite() {
            // Allocating here is fine: an error ends normal operation (safe mode).
            return Err(StageError::new(format!("non-finite time {}", ctx.time)));
        }
        self.t0.get_or_insert(ctx.time);
        let s = self.stiffness_scale(ctx.time);
        self.last_scale = s;
        let gravity = &ctx.dynamics.data.gravity_torque;
        let offset = ctx.robot.model.nv - self.posture.len();
        let cmd = frame.command.write()?;
        cmd.mode = CommandMode::Torque;
        for j in 0..self.posture.len() {
            cmd.q_des[j] = self.posture[j];
            cmd.qd_des[j] = 0.0;
            cmd.kp[j] = s * self.kp[j];
            cmd.kd[j] = self.kd[j];
            cmd.tau_ff[j] = if self.gravity_compensation { gravity[offset + j] } else { 0.0 };
        }
        Ok(())
    }

    fn counters(&self) -> Vec<(&'static str, f64)> {
        vec![("stiffness_scale", self.last_scale)]
    }
}

stride_core::export_plugin! { stages: [PostureHold], tasks: [] }

#[cfg(test)]
mod tests;
