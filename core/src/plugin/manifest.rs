//! What a plug-in exports: named stage and task factories.

use crate::config::ConfigError;
use crate::control::{Claims, Params, Slots, Stage, StageKind, StagePlugin, Task, TaskPlugin};
use crate::robot::Robot;

/// Builds a stage from its parameters.
pub type StageFactory = fn(&Params, &Robot) -> Result<Box<dyn Stage>, ConfigError>;
/// Builds a task from its parameters.
pub type TaskFactory = fn(&Params, &Robot) -> Result<Box<dyn Task>, ConfigError>;

/// A stage a plug-in exports, with what it reads and writes
/// ([`StagePlugin::CLAIMS`]), checked against the other stages of a config
/// before anything is created.
#[derive(Clone, Copy)]
pub struct StageEntry {
    pub name: &'static str,
    pub kind: StageKind,
    pub claims: Claims,
    pub create: StageFactory,
}

impl StageEntry {
    pub fn of<S: StagePlugin>() -> Self {
        StageEntry { name: S::NAME, kind: S::KIND, claims: S::CLAIMS, create: |p, r| Ok(Box::new(S::create(p, r)?)) }
    }
}

/// A task kind a plug-in exports, with the slots it reads ([`TaskPlugin::READS`]).
#[derive(Clone, Copy)]
pub struct TaskEntry {
    pub name: &'static str,
    pub reads: Slots,
    pub create: TaskFactory,
}

impl TaskEntry {
    pub fn of<T: TaskPlugin>() -> Self {
        TaskEntry { name: T::NAME, reads: T::READS, create: |p, r| Ok(Box::new(T::create(p, r)?)) }
    }
}

/// Everything one plug-in library exports.
pub struct PluginManifest {
    pub crate_name: &'static str,
    pub version: &'static str,
    pub stages: Vec<StageEntry>,
    pub tasks: Vec<TaskEntry>,
}
