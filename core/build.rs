//! Records, for the plug-in compatibility record (`plugin::CompatRecord`),
//! what a plug-in and its host must share:
//!
//! - `STRIDE_RUSTC_VERSION`: `rustc --version` of the compiler that builds
//!   stride-core (a plug-in and its host must come from the same rustc);
//! - `STRIDE_SOURCE_HASH`: the hash of stride-core's sources (every file under
//!   `src/`, and `Cargo.toml`; `src/plugin/source_hash.rs` says what is hashed
//!   and why), 16 hex digits. The build script reruns when any of them
//!   changes, or a file is added under `src/`.

#[path = "src/plugin/source_hash.rs"]
mod source_hash;

fn main() {
    let rustc = std::env::var("RUSTC").unwrap_or_else(|_| "rustc".into());
    let version = std::process::Command::new(rustc)
        .arg("--version")
        .output()
        .ok()
        .and_then(|o| String::from_utf8(o.stdout).ok())
        .map(|s| s.trim().to_string())
        .unwrap_or_else(|| "unknown".into());
    println!("cargo:rustc-env=STRIDE_RUSTC_VERSION={version}");
    println!("cargo:rerun-if-env-changed=RUSTC");

    let crate_dir = std::path::PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").expect("cargo sets it"));
    let files = source_hash::collect(&crate_dir).expect("read stride-core's sources");
    // The directory too, so that a file added under src/ is noticed.
    println!("cargo:rerun-if-changed=src");
    for (path, _) in &files {
        println!("cargo:rerun-if-changed={path}");
    }
    println!("cargo:rustc-env=STRIDE_SOURCE_HASH={:016x}", source_hash::hash(&files));
}
