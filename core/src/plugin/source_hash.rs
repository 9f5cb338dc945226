//! The hash of stride-core's sources that the compatibility record carries
//! (`CompatRecord::source_hash`). Compiled twice: by `core/build.rs`, which
//! hashes the sources and exports the result as `STRIDE_SOURCE_HASH`, into
//! the crate's unit tests (`source_hash_tests.rs`), and into
//! `tests/plugin_refusal.rs`. Only `std`, no `crate::`.
//!
//! What is hashed: every file under `core/src` and `core/Cargo.toml`. Not a
//! hand-picked list of the modules the boundary types live in: those types
//! ([`ControlFrame`](crate::control::ControlFrame), `TickContext`, `Robot`,
//! `Params`, the manifests, the config errors, the wire messages …) reach
//! most of the crate, and a list would silently go stale when a boundary type
//! starts holding a type from another module. `Cargo.toml` names the
//! dependencies whose types (nalgebra's) cross the boundary.
//!
//! Hashing sources is conservative: any change, a comment included, makes
//! the host refuse plug-ins built before it. That is the intent; a refusal
//! asks for a rebuild, a missed field change reads garbage.
//!
//! The hash does not depend on where the sources are (paths are relative to
//! the crate directory, with `/` separators) nor on the order directories
//! list their files (sorted), and line endings are normalised (CRLF → LF) so
//! a checkout on another OS hashes the same. It does not cover the versions
//! cargo resolved for the dependencies (the lock file is the plug-in's, not
//! stride-core's); the record's `rustc_version` and `layout` fields remain.

use std::path::Path;

/// The crate-relative paths hashed besides everything under `src/`.
pub const EXTRA_FILES: &[&str] = &["Cargo.toml"];

/// The files hashed for the crate at `crate_dir`: every file under `src/`
/// and [`EXTRA_FILES`], as (`/`-separated path relative to `crate_dir`,
/// contents), sorted by path.
pub fn collect(crate_dir: &Path) -> std::io::Result<Vec<(String, Vec<u8>)>> {
    let mut files = Vec::new();
    walk(crate_dir, "src", &mut files)?;
    for extra in EXTRA_FILES {
        files.push(((*extra).to_string(), std::fs::read(crate_dir.join(extra))?));
    }
    files.sort_by(|a, b| a.0.cmp(&b.0));
    Ok(files)
}

fn walk(crate_dir: &Path, rel: &str, files: &mut Vec<(String, Vec<u8>)>) -> std::io::Result<()> {
    for entry in std::fs::read_dir(crate_dir.join(rel))? {
        let entry = entry?;
        let name = entry.file_name().into_string().map_err(|n| {
            std::io::Error::new(std::io::ErrorKind::InvalidData, format!("non-UTF-8 file name {n:?} under {rel}"))
        })?;
        let path = format!("{rel}/{name}");
        if entry.file_type()?.is_dir() {
            walk(crate_dir, &path, files)?;
        } else {
            files.push((path, std::fs::read(entry.path())?));
        }
    }
    Ok(())
}

/// FNV-1a (64-bit) over each file's path, a NUL, its length after line-ending
/// normalisation (little-endian `u64`) and its normalised contents, in the
/// order given.
pub fn hash(files: &[(String, Vec<u8>)]) -> u64 {
    let mut h = FNV1A_OFFSET;
    for (path, contents) in files {
        h = fnv1a(h, path.as_bytes());
        h = fnv1a(h, &[0]);
        let normalised = normalise_line_endings(contents);
        h = fnv1a(h, &(normalised.len() as u64).to_le_bytes());
        h = fnv1a(h, &normalised);
    }
    h
}

/// CRLF → LF (a lone CR is kept).
fn normalise_line_endings(bytes: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(bytes.len());
    for (i, &b) in bytes.iter().enumerate() {
        if b == b'\r' && bytes.get(i + 1) == Some(&b'\n') {
            continue;
        }
        out.push(b);
    }
    out
}

/// The 64-bit FNV-1a offset basis: the hash of no bytes.
pub const FNV1A_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;

/// 64-bit FNV-1a: `state` (the hash so far) continued over `bytes`.
pub fn fnv1a(mut state: u64, bytes: &[u8]) -> u64 {
    for &b in bytes {
        state ^= u64::from(b);
        state = state.wrapping_mul(0x0000_0100_0000_01b3);
    }
    state
}
