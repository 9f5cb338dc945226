//! `drifted_stage`: a joint controller that holds the standing posture, its
//! stiffness scaled by the fraction of contacts the plan has in stance. It
//! reads `plan.contacts`, a `Vec<ContactPlan>`: built against a
//! stride-core whose `ContactPlan` has another field, it would read every
//! element but the first at the wrong offset. The host must refuse it before
//! that (`tests/plugin_refusal.rs`).

use stride_core::config::ConfigError;
use stride_core::control::{Claims, FrameAccess, Params, Slot, Stage, StageError, StageKind, StagePlugin, TickContext};
use stride_core::robot::Robot;
use stride_core::wire::CommandMode;

pub struct DriftedStage {
    posture: Vec<f64>,
    kp: Vec<f64>,
    kd: Vec<f64>,
}

impl StagePlugin for DriftedStage {
    const NAME: &'static str = "drifted_stage";
    const KIND: StageKind = StageKind::JointController;
    /// Reads the plan's stance flags; writes the command.
    const CLAIMS: Claims = Claims::new(&[Slot::Plan], &[Slot::Command]);

    fn create(_params: &Params, robot: &Robot) -> Result<Self, ConfigError> {
        Ok(DriftedStage {
            posture: robot.standing_q.iter().skip(7).copied().collect(),
            kp: robot.joints.iter().map(|j| j.kp).collect(),
            kd: robot.joints.iter().map(|j| j.kd).collect(),
        })
    }
}

impl Stage for DriftedStage {
    fn process(&mut self, _ctx: &TickContext, frame: &mut FrameAccess) -> Result<(), StageError> {
        let contacts = &frame.plan.read()?.contacts;
        let stance = contacts.iter().filter(|c| c.stance).count();
        let scale = if contacts.is_empty() { 1.0 } else { stance as f64 / contacts.len() as f64 };
        let cmd = frame.command.write()?;
        cmd.mode = CommandMode::Torque;
        for j in 0..self.posture.len() {
            cmd.q_des[j] = self.posture[j];
            cmd.qd_des[j] = 0.0;
            cmd.kp[j] = scale * self.kp[j];
            cmd.kd[j] = self.kd[j];
            cmd.tau_ff[j] = 0.0;
        }
        Ok(())
    }
}

stride_core::export_plugin! { stages: [DriftedStage], tasks: [] }
