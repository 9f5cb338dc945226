//! Plug-ins: dynamic libraries that export stages and task kinds.
//!
//! A plug-in author implements [`StagePlugin`](crate::control::StagePlugin)
//! or [`TaskPlugin`](crate::control::TaskPlugin) and invokes
//! [`export_plugin!`](crate::export_plugin) once. The macro generates two
//! symbols, suffixed with the crate name so that plug-ins can link each other:
//!
//! - `stride_plugin_compat_<crate>`: `extern "C"`, returns the `#[repr(C)]`
//!   [`CompatRecord`] the host checks before touching anything else;
//! - `stride_plugin_manifest_<crate>`: the [`PluginManifest`] listing the
//!   stages and tasks with their factories (Rust ABI, safe once the records match).
//!
//! The host ([`PluginLoader`]) never unloads a library, catches panics at
//! every call ([`GuardedStage`], [`GuardedTask`]), and refuses any record
//! that differs from its own, printing both.

mod abi;
mod guard;
mod loader;
mod manifest;
#[cfg(test)]
mod source_hash;
#[cfg(test)]
mod source_hash_tests;

pub use abi::{ABI_VERSION, CompatRecord, FixedStr};
pub use guard::{GuardedStage, GuardedTask, TaskFaults, panic_message};
pub use loader::{LoadedPlugin, PluginError, PluginLoader, PluginRegistry, StaticRegistry};
pub use manifest::{PluginManifest, StageEntry, TaskEntry};

/// Exports a plug-in's stages and task kinds:
///
/// ```ignore
/// stride_core::export_plugin! { stages: [JointPd], tasks: [] }
/// ```
#[macro_export]
macro_rules! export_plugin {
    (stages: [$($stage:ty),* $(,)?], tasks: [$($task:ty),* $(,)?] $(,)?) => {
        /// The compatibility record of this plug-in (checked by the host first).
        #[unsafe(export_name = concat!("stride_plugin_compat_", env!("CARGO_CRATE_NAME")))]
        pub extern "C" fn __stride_plugin_compat() -> $crate::plugin::CompatRecord {
            $crate::plugin::CompatRecord::current()
        }

        /// The stages and task kinds of this plug-in.
        #[unsafe(export_name = concat!("stride_plugin_manifest_", env!("CARGO_CRATE_NAME")))]
        pub fn __stride_plugin_manifest() -> $crate::plugin::PluginManifest {
            $crate::plugin::PluginManifest {
                crate_name: env!("CARGO_PKG_NAME"),
                version: env!("CARGO_PKG_VERSION"),
                stages: vec![$($crate::plugin::StageEntry::of::<$stage>()),*],
                tasks: vec![$($crate::plugin::TaskEntry::of::<$task>()),*],
            }
        }
    };
}
