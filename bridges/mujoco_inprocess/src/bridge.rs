//! [`InProcessBridge`]: the [`Sim`] as the runner's [`Bridge`], in lockstep
//! exactly as the Python bridge's lockstep loop (`stride_mujoco/bridge.py`)
//! runs it: the first read is the initial state; each later read first steps
//! one control period with the command written since, then reads.

use crate::sim::Sim;
use std::time::{Duration, Instant};
use stride_core::runner::{Bridge, BridgeDescription, Liveness, ReadError};
use stride_core::scheduler::timing::LatencyHistogram;
use stride_core::wire::{Command, State};

/// MuJoCo in this process, stepped by the runner.
pub struct InProcessBridge {
    sim: Sim,
    description: BridgeDescription,
    /// The last command written, to apply at the next read (sized once).
    command: Command,
    has_command: bool,
    reads: u64,
    step_timing: LatencyHistogram,
    state_timing: LatencyHistogram,
}

impl InProcessBridge {
    pub fn new(sim: Sim) -> Self {
        let description = BridgeDescription {
            robot: sim.robot().name.clone(),
            joint_names: sim.joint_names().to_vec(),
            sim_dt: sim.sim_dt(),
            control_dt: sim.control_dt(),
            mode: "lockstep".into(),
            fixed_base: sim.fixed_base(),
        };
        let command = Command::with_joints(sim.nj());
        InProcessBridge {
            sim,
            description,
            command,
            has_command: false,
            reads: 0,
            step_timing: LatencyHistogram::new(),
            state_timing: LatencyHistogram::new(),
        }
    }

    pub fn sim(&self) -> &Sim {
        &self.sim
    }

    /// Where a read's time goes: one control period of physics (`mj_step` × substeps, with
    /// the motor loop and pushes) and the State conversion.
    pub fn step_timing(&self) -> &LatencyHistogram {
        &self.step_timing
    }
    pub fn state_timing(&self) -> &LatencyHistogram {
        &self.state_timing
    }
}

impl Bridge for InProcessBridge {
    fn description(&self) -> &BridgeDescription {
        &self.description
    }

    /// Steps with the last command (none before the first write), then reads;
    /// never waits. A diverged simulation is a failure, not a state.
    fn read(&mut self, out: &mut State, _timeout: Duration) -> Result<(), ReadError> {
        if self.has_command {
            let t = Instant::now();
            self.sim.step(Some(&self.command));
            self.step_timing.record(t.elapsed().as_nanos() as u64);
            self.has_command = false;
        }
        if self.sim.diverged() {
            return Err(ReadError::Failed(format!(
                "the simulation diverged (non-finite qpos/qvel) at t = {:.4} s",
                self.sim.time()
            )));
        }
        let t = Instant::now();
        self.sim.read_state(self.reads, out);
        self.state_timing.record(t.elapsed().as_nanos() as u64);
        self.reads += 1;
        Ok(())
    }

    /// Keeps the command for the next read's step (copied into a buffer sized once).
    fn write(&mut self, command: &Command) -> Result<(), String> {
        if command.nj() != self.sim.nj() {
            return Err(format!("command for {} joints, the simulation has {}", command.nj(), self.sim.nj()));
        }
        self.command.copy_from(command);
        self.has_command = true;
        Ok(())
    }

    fn liveness(&mut self) -> Liveness {
        Liveness::Alive
    }
}
