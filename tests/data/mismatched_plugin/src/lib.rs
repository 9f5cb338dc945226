//! Exports `stride_plugin_compat_mismatched_plugin` by hand: a `#[repr(C)]`
//! struct laid out like version 1 of `stride_core::plugin::CompatRecord`
//! (`u32`, `u64`, then NUL-padded strings of 32, 96 and 64 bytes), the
//! fields every version starts with, holding a record no host matches: ABI
//! version 999, stride-core 0.0.0-mismatched. A host of another ABI version
//! reads only those fields (its `source_hash` shows as 0).
//!
//! It also exports a manifest symbol that aborts the process if called, so a
//! loader that went past the record check would crash the test loudly.

#[repr(C)]
pub struct FixedStr<const N: usize> {
    bytes: [u8; N],
}

const fn fixed<const N: usize>(s: &str) -> FixedStr<N> {
    let src = s.as_bytes();
    let mut bytes = [0u8; N];
    let mut i = 0;
    while i < src.len() && i < N {
        bytes[i] = src[i];
        i += 1;
    }
    FixedStr { bytes }
}

/// Same fields, same order, same types as `CompatRecord` of ABI version 1.
#[repr(C)]
pub struct CompatRecord {
    pub abi_version: u32,
    pub layout: u64,
    pub core_version: FixedStr<32>,
    pub rustc_version: FixedStr<96>,
    pub features: FixedStr<64>,
}

#[unsafe(no_mangle)]
pub extern "C" fn stride_plugin_compat_mismatched_plugin() -> CompatRecord {
    CompatRecord {
        abi_version: 999,
        layout: 0x0123_4567_89ab_cdef,
        core_version: fixed("0.0.0-mismatched"),
        rustc_version: fixed("rustc 0.0.0 (mismatched 1970-01-01)"),
        features: fixed("from-another-world"),
    }
}

#[unsafe(no_mangle)]
pub extern "C" fn stride_plugin_manifest_mismatched_plugin() {
    std::process::abort();
}
