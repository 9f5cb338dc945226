//! The fixed-rate tick, as in ros2_control: **read** (the caller hands in the
//! measured state) → **update** (dynamics once, then each stage in config
//! order, a stage possibly at a lower rate) → **write** (a command checked by
//! [`safety`]). Each stage is timed every tick; a tick longer than the
//! control period counts as an overrun. On any fault the controller enters
//! safe mode (joint damping) for the rest of the run and records why.

mod build;
pub mod safety;
mod scenario;
pub mod telemetry;
pub mod timing;

pub use build::{BuildError, build_controller, build_controller_with, robot_dir};
pub use scenario::Scenario;

use crate::control::{Claims, ControlFrame, OperatorCommand, RobotDynamics, Stage, StageKind, TickContext};
use crate::plugin::GuardedStage;
use crate::robot::Robot;
use crate::wire::{Command, State};
use nalgebra::DVector;
use safety::Fault;
use std::time::Instant;
use telemetry::TelemetrySample;
use timing::LatencyHistogram;

/// A stage in the tick, with its rate and timing.
pub struct StageSlot {
    /// The config's name for the stage (`name`, default its kind, e.g. "planner"), unique
    /// within the config, and the plug-in behind it.
    pub name: String,
    pub plugin: String,
    /// The names of its task stack, highest priority first (empty without one).
    pub tasks: Vec<String>,
    pub kind: StageKind,
    /// What it reads and writes of the frame (its plug-in's claims and what its tasks read).
    pub claims: Claims,
    /// Runs every `divider` ticks.
    pub divider: u64,
    pub stage: GuardedStage,
    pub timing: LatencyHistogram,
}

/// The controller: a robot, its stages, and the state of the run.
pub struct Controller {
    pub robot: Robot,
    pub stages: Vec<StageSlot>,
    pub dynamics: RobotDynamics,
    pub frame: ControlFrame,
    /// Control period [s].
    pub dt: f64,
    pub tick_timing: LatencyHistogram,
    pub dynamics_timing: LatencyHistogram,
    pub ticks: u64,
    pub overruns: u64,
    pub clamped_torques: u64,
    /// Safe mode (joint damping) is entered on the first fault and kept for the rest of the run.
    pub safe_mode: bool,
    /// Every fault, in order; the first is why safe mode was entered.
    pub faults: Vec<Fault>,
    q: DVector<f64>,
    v: DVector<f64>,
    last_stage_ns: Vec<u64>,
    last_tick_ns: u64,
    last_time: f64,
}

impl Controller {
    pub fn new(robot: Robot, stages: Vec<StageSlot>, rate_hz: f64) -> Self {
        let (nq, nv) = (robot.model.nq, robot.model.nv);
        let n = stages.len();
        Controller {
            dynamics: RobotDynamics::new(&robot),
            frame: ControlFrame::new(&robot),
            robot,
            stages,
            dt: 1.0 / rate_hz,
            tick_timing: LatencyHistogram::new(),
            dynamics_timing: LatencyHistogram::new(),
            ticks: 0,
            overruns: 0,
            clamped_torques: 0,
            safe_mode: false,
            faults: Vec::with_capacity(16),
            q: DVector::zeros(nq),
            v: DVector::zeros(nv),
            last_stage_ns: vec![0; n + 1],
            last_tick_ns: 0,
            last_time: 0.0,
        }
    }

    /// Starts every stage (lifecycle `start`). A failure is a fault: it is
    /// recorded (once, here), safe mode is entered, and it is returned.
    pub fn start(&mut self) -> Result<(), &Fault> {
        let failed = self.stages.iter_mut().find_map(|slot| {
            slot.stage.start(&self.robot).err().map(|e| Fault {
                tick: 0,
                time_s: 0.0,
                source: slot.name.clone(),
                message: e.0,
            })
        });
        match failed {
            None => Ok(()),
            Some(fault) => {
                self.enter_safe_mode(fault);
                Err(self.faults.last().expect("just recorded"))
            }
        }
    }

    /// Records `fault` and switches to safe mode (joint damping) for good.
    pub fn enter_safe_mode(&mut self, fault: Fault) {
        self.safe_mode = true;
        self.faults.push(fault);
    }

    /// One tick: `state` in, the command to write out. Allocation-free
    /// unless a fault is recorded.
    pub fn update(&mut self, state: &State, operator: OperatorCommand) -> &Command {
        let start = Instant::now();
        let tick = self.ticks;
        self.ticks += 1;
        self.last_time = state.stamp;
        if !self.safe_mode
            && let Err(message) = safety::check_state(&self.robot, state)
        {
            self.enter_safe_mode(Fault { tick, time_s: state.stamp, source: "state".into(), message });
        }
        if !self.safe_mode {
            self.q.as_mut_slice().copy_from_slice(&state.q);
            self.v.as_mut_slice().copy_from_slice(&state.v);
            self.dynamics.update(&self.robot, &self.q, &self.v);
            let t_dyn = start.elapsed().as_nanos() as u64;
            self.dynamics_timing.record(t_dyn);
            self.last_stage_ns[0] = t_dyn;
            let mut failed = None;
            for (k, slot) in self.stages.iter_mut().enumerate() {
                if !tick.is_multiple_of(slot.divider) {
                    self.last_stage_ns[k + 1] = 0;
                    continue;
                }
                let ctx = TickContext {
                    tick,
                    time: state.stamp,
                    dt: self.dt * slot.divider as f64,
                    robot: &self.robot,
                    state,
                    q: &self.q,
                    v: &self.v,
                    dynamics: &self.dynamics,
                    operator,
                };
                let mut frame = self.frame.access(slot.claims);
                let t0 = Instant::now();
                let result = slot.stage.process(&ctx, &mut frame);
                let ns = t0.elapsed().as_nanos() as u64;
                slot.timing.record(ns);
                self.last_stage_ns[k + 1] = ns;
                if let Err(e) = result {
                    failed = Some(Fault { tick, time_s: state.stamp, source: slot.name.clone(), message: e.0 });
                    break;
                }
            }
            if let Some(fault) = failed {
                self.enter_safe_mode(fault);
            }
        }
        if !self.safe_mode {
            match safety::sanitize_command(&self.robot, &mut self.frame.command) {
                Ok(n) => self.clamped_torques += n as u64,
                Err(message) => {
                    self.enter_safe_mode(Fault { tick, time_s: state.stamp, source: "command".into(), message })
                }
            }
        }
        if self.safe_mode {
            safety::damping_command(&self.robot, &mut self.frame.command);
        }
        let ns = start.elapsed().as_nanos() as u64;
        self.tick_timing.record(ns);
        self.last_tick_ns = ns;
        if ns as f64 > self.dt * 1e9 {
            self.overruns += 1;
        }
        &self.frame.command
    }

    /// Stops every stage (lifecycle `stop`).
    pub fn stop(&mut self) {
        for slot in &mut self.stages {
            slot.stage.stop();
        }
    }

    /// A telemetry sample shaped for this controller.
    pub fn telemetry_template(&self) -> TelemetrySample {
        let m = &self.robot.model;
        TelemetrySample::sized(m.nq, m.nv, m.n_actuated(), self.robot.contacts.len(), self.stages.len() + 1)
    }

    /// Copies the last tick into `s` (no allocation: `s` is sized by
    /// [`telemetry_template`](Self::telemetry_template)).
    pub fn fill_telemetry(&self, state: &State, operator: &OperatorCommand, s: &mut TelemetrySample) {
        let plan = &self.frame.plan;
        let d = &self.dynamics.data;
        s.tick = self.ticks.saturating_sub(1);
        s.time = self.last_time;
        s.tick_ns = self.last_tick_ns;
        s.stage_ns.copy_from_slice(&self.last_stage_ns);
        s.safe_mode = self.safe_mode;
        s.faults = self.faults.len() as u32;
        s.q.copy_from_slice(&state.q);
        s.v.copy_from_slice(&state.v);
        s.tau.copy_from_slice(&self.frame.command.tau_ff);
        s.phase = operator.phase;
        s.velocity_command = operator.velocity;
        s.base_height_command = operator.base_height.unwrap_or(f64::NAN);
        s.com = d.com.into();
        s.com_velocity = d.vcom.into();
        s.dcm = plan.dcm.into();
        s.steps = plan.steps;
        s.step_duration = plan.step_duration;
        for k in 0..s.stance.len() {
            s.stance[k] = plan.contacts[k].stance;
            s.contact_target[k] = plan.contacts[k].target.into();
            s.contact_force[k] = self.frame.forces[k].force.into();
            s.contact_position[k] = self.dynamics.contact_points[k].position.into();
            let swing = &self.frame.swing[k];
            s.contact_reference[k] =
                if swing.active { swing.position } else { self.dynamics.contact_points[k].position }.into();
            s.measured_normal_force[k] = state.contacts.get(k).map_or(0.0, |c| c.normal_force);
        }
    }
}
