//! Panics stop at the plug-in boundary: every call into plug-in code goes
//! through `catch_unwind` and a panic becomes a [`StageError`] naming the plug-in.

use crate::control::{ControlFrame, Stage, StageError, Task, TaskOutput, TickContext};
use crate::robot::Robot;
use std::panic::{AssertUnwindSafe, catch_unwind};

/// The text of a panic payload.
pub fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "non-string panic payload".into())
}

fn guarded<T>(who: &str, what: &str, f: impl FnOnce() -> Result<T, StageError>) -> Result<T, StageError> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(r) => r.map_err(|e| StageError(format!("plug-in '{who}' failed in {what}: {e}"))),
        Err(payload) => Err(StageError(format!("plug-in '{who}' panicked in {what}: {}", panic_message(&*payload)))),
    }
}

/// A stage from a plug-in, behind the panic boundary.
pub struct GuardedStage {
    pub name: String,
    inner: Box<dyn Stage>,
}

impl GuardedStage {
    pub fn new(name: impl Into<String>, inner: Box<dyn Stage>) -> Self {
        GuardedStage { name: name.into(), inner }
    }
}

impl Stage for GuardedStage {
    fn start(&mut self, robot: &Robot) -> Result<(), StageError> {
        guarded(&self.name, "start", || self.inner.start(robot))
    }
    fn process(&mut self, ctx: &TickContext, frame: &mut ControlFrame) -> Result<(), StageError> {
        let inner = &mut self.inner;
        guarded(&self.name, "process", || inner.process(ctx, frame))
    }
    fn stop(&mut self) {
        let inner = &mut self.inner;
        let _ = guarded(&self.name, "stop", || {
            inner.stop();
            Ok(())
        });
    }
    fn counters(&self) -> Vec<(&'static str, f64)> {
        catch_unwind(AssertUnwindSafe(|| self.inner.counters())).unwrap_or_default()
    }
}

/// A task from a plug-in, behind the panic boundary.
pub struct GuardedTask {
    pub name: String,
    inner: Box<dyn Task>,
}

impl GuardedTask {
    pub fn new(name: impl Into<String>, inner: Box<dyn Task>) -> Self {
        GuardedTask { name: name.into(), inner }
    }
}

impl Task for GuardedTask {
    fn dim(&self) -> usize {
        catch_unwind(AssertUnwindSafe(|| self.inner.dim())).unwrap_or(0)
    }
    fn active(&self, ctx: &TickContext, frame: &ControlFrame) -> bool {
        catch_unwind(AssertUnwindSafe(|| self.inner.active(ctx, frame))).unwrap_or(false)
    }
    fn update(&mut self, ctx: &TickContext, frame: &ControlFrame, out: &mut TaskOutput) -> Result<(), StageError> {
        let inner = &mut self.inner;
        guarded(&self.name, "update", || inner.update(ctx, frame, out))
    }
}
