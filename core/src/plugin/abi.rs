//! The compatibility record: what a plug-in was built against.

use std::fmt;

/// Bumped whenever the plug-in boundary changes shape.
pub const ABI_VERSION: u32 = 1;

/// A NUL-padded string of at most `N` bytes, C-compatible.
#[repr(C)]
#[derive(Clone, Copy, PartialEq, Eq)]
pub struct FixedStr<const N: usize> {
    bytes: [u8; N],
}

impl<const N: usize> FixedStr<N> {
    /// Truncates at `N` bytes (on a character boundary).
    pub const fn new(s: &str) -> Self {
        let src = s.as_bytes();
        let mut bytes = [0u8; N];
        let mut i = 0;
        while i < src.len() && i < N {
            bytes[i] = src[i];
            i += 1;
        }
        FixedStr { bytes }
    }

    pub fn as_str(&self) -> &str {
        let end = self.bytes.iter().position(|&b| b == 0).unwrap_or(N);
        match std::str::from_utf8(&self.bytes[..end]) {
            Ok(s) => s,
            Err(e) => std::str::from_utf8(&self.bytes[..e.valid_up_to()]).unwrap_or(""),
        }
    }
}

impl<const N: usize> fmt::Debug for FixedStr<N> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:?}", self.as_str())
    }
}

/// What a plug-in (or the host) was built against. Host and plug-in must
/// agree on every field.
#[repr(C)]
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub struct CompatRecord {
    /// Must equal [`ABI_VERSION`].
    pub abi_version: u32,
    /// Fingerprint of the sizes and alignments of the types crossing the boundary.
    pub layout: u64,
    /// The stride-core version.
    pub core_version: FixedStr<32>,
    /// `rustc --version` of the compiler that built stride-core.
    pub rustc_version: FixedStr<96>,
    /// stride-core's enabled cargo features and build flags that change layout.
    pub features: FixedStr<64>,
}

impl CompatRecord {
    /// The record of the stride-core this code is compiled with.
    pub const fn current() -> Self {
        CompatRecord {
            abi_version: ABI_VERSION,
            layout: layout_fingerprint(),
            core_version: FixedStr::new(env!("CARGO_PKG_VERSION")),
            rustc_version: FixedStr::new(env!("STRIDE_RUSTC_VERSION")),
            features: FixedStr::new(if cfg!(debug_assertions) { "debug_assertions" } else { "" }),
        }
    }
}

impl fmt::Display for CompatRecord {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "abi {} · stride-core {} · {} · layout {:016x} · features [{}]",
            self.abi_version,
            self.core_version.as_str(),
            self.rustc_version.as_str(),
            self.layout,
            self.features.as_str()
        )
    }
}

/// FNV-1a over the sizes and alignments of the boundary types.
const fn layout_fingerprint() -> u64 {
    use crate::control::{ControlFrame, Params, RobotDynamics, StageError, TaskOutput, TickContext};
    use std::mem::{align_of, size_of};
    let sizes = [
        size_of::<ControlFrame>(),
        align_of::<ControlFrame>(),
        size_of::<TickContext>(),
        size_of::<RobotDynamics>(),
        size_of::<crate::robot::Robot>(),
        size_of::<Params>(),
        size_of::<StageError>(),
        size_of::<TaskOutput>(),
        size_of::<crate::config::ConfigError>(),
        size_of::<super::PluginManifest>(),
    ];
    let mut hash: u64 = 0xcbf29ce484222325;
    let mut i = 0;
    while i < sizes.len() {
        hash ^= sizes[i] as u64;
        hash = hash.wrapping_mul(0x100000001b3);
        i += 1;
    }
    hash
}
