//! The run registry: one small JSON file per live `stride run` on this machine, so that
//! `stride monitor` and `stride cmd-vel` find a run that listens on a port chosen at start.
//!
//! The directory is `$STRIDE_RUNTIME_DIR` if set, else `$XDG_RUNTIME_DIR/stride/runs`, else
//! `/tmp/stride-<uid>/runs` (created private to the user). A run writes `<id>.json` once its zenoh
//! session listens and removes it when it ends (also on Ctrl-C and on a panic); a file left by a
//! run that was killed names a process that no longer exists and is ignored (and removed) by
//! [`live_runs`]. Nothing here opens a socket: the registry only says where to connect.

use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// What a live run says about itself.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunEntry {
    /// Robot instance id (`bridge.id`): its keys are `<key_prefix>/<id>/…`.
    pub id: String,
    pub key_prefix: String,
    /// The zenoh endpoints the controller listens on (concrete ports).
    pub endpoints: Vec<String>,
    pub robot: String,
    /// The config file it runs, as given on the command line.
    pub config: String,
    /// The run folder, absolute.
    pub run_folder: String,
    pub pid: u32,
    /// Start time, seconds since the Unix epoch.
    pub started_unix_s: f64,
}

/// The registry directory (see the module documentation); not created here.
pub fn dir() -> PathBuf {
    if let Some(d) = std::env::var_os("STRIDE_RUNTIME_DIR").filter(|d| !d.is_empty()) {
        return PathBuf::from(d);
    }
    if let Some(d) = std::env::var_os("XDG_RUNTIME_DIR").filter(|d| !d.is_empty()) {
        return PathBuf::from(d).join("stride/runs");
    }
    let user = own_uid().map(|u| u.to_string()).or_else(|| std::env::var("USER").ok()).unwrap_or_else(|| "user".into());
    std::env::temp_dir().join(format!("stride-{user}")).join("runs")
}

/// This process's user id (the owner of `/proc/self`), where `/proc` exists.
fn own_uid() -> Option<u32> {
    use std::os::unix::fs::MetadataExt;
    std::fs::metadata("/proc/self").ok().map(|m| m.uid())
}

/// Whether process `pid` exists (always true where there is no `/proc` to ask).
fn process_exists(pid: u32) -> bool {
    !Path::new("/proc/self").exists() || Path::new("/proc").join(pid.to_string()).exists()
}

/// A run's entry in the registry; dropping it removes the file.
pub struct Registration {
    path: PathBuf,
}

impl Registration {
    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Drop for Registration {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

/// Writes `entry` into the registry at `dir` as `<id>.json` (written whole, then renamed into
/// place, so a reader never sees half a file).
pub fn register(dir: &Path, entry: &RunEntry) -> std::io::Result<Registration> {
    use std::os::unix::fs::{DirBuilderExt, MetadataExt, PermissionsExt};
    std::fs::DirBuilder::new().recursive(true).mode(0o700).create(dir)?;
    let meta = std::fs::metadata(dir)?;
    if own_uid().is_some_and(|u| u != meta.uid()) {
        return Err(std::io::Error::new(
            std::io::ErrorKind::PermissionDenied,
            format!("{} belongs to another user", dir.display()),
        ));
    }
    if meta.permissions().mode() & 0o022 != 0 {
        std::fs::set_permissions(dir, std::fs::Permissions::from_mode(0o700))?;
    }
    let file: String =
        entry.id.chars().map(|c| if c.is_ascii_alphanumeric() || "-_.".contains(c) { c } else { '_' }).collect();
    let path = dir.join(format!("{file}.json"));
    let tmp = dir.join(format!(".{file}.{}.tmp", std::process::id()));
    std::fs::write(&tmp, serde_json::to_string_pretty(entry).expect("json"))?;
    std::fs::rename(&tmp, &path)?;
    Ok(Registration { path })
}

/// The runs registered in `dir` whose process still exists, by id. Unreadable files are skipped;
/// entries of processes that are gone (a killed run) are removed.
pub fn live_runs(dir: &Path) -> Vec<RunEntry> {
    let Ok(files) = std::fs::read_dir(dir) else { return Vec::new() };
    let mut runs = Vec::new();
    for f in files.flatten() {
        let path = f.path();
        if path.extension().is_none_or(|e| e != "json") {
            continue;
        }
        let Some(entry) = std::fs::read_to_string(&path).ok().and_then(|t| serde_json::from_str::<RunEntry>(&t).ok())
        else {
            continue;
        };
        if process_exists(entry.pid) {
            runs.push(entry);
        } else {
            let _ = std::fs::remove_file(&path);
        }
    }
    runs.sort_by(|a, b| a.id.cmp(&b.id));
    runs
}

#[cfg(test)]
mod tests {
    use super::*;

    fn entry(id: &str, pid: u32) -> RunEntry {
        RunEntry {
            id: id.into(),
            key_prefix: "stride".into(),
            endpoints: vec!["tcp/127.0.0.1:40001".into()],
            robot: "point_foot".into(),
            config: "configs/point_foot_walk.toml".into(),
            run_folder: "runs/x".into(),
            pid,
            started_unix_s: 1.0,
        }
    }

    #[test]
    fn a_registration_lists_while_it_lives_and_a_dead_process_is_forgotten() {
        let dir = std::env::temp_dir().join(format!("stride-registry-test-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let me = std::process::id();
        let a = register(&dir, &entry("point_foot-1", me)).unwrap();
        let b = register(&dir, &entry("weird/id", me)).unwrap();
        assert!(b.path().ends_with("weird_id.json"), "{}", b.path().display());
        // A process id beyond the kernel's maximum (2^22) never exists.
        let stale = register(&dir, &entry("killed", 9_999_999)).unwrap();
        let stale_path = stale.path().to_path_buf();
        std::mem::forget(stale);
        std::fs::write(dir.join("garbage.json"), "{ not json").unwrap();
        let ids: Vec<String> = live_runs(&dir).into_iter().map(|e| e.id).collect();
        assert_eq!(ids, ["point_foot-1", "weird/id"]);
        assert!(!stale_path.exists(), "the dead run's entry is removed");
        assert_eq!(live_runs(&dir)[0], entry("point_foot-1", me));
        drop(a);
        let ids: Vec<String> = live_runs(&dir).into_iter().map(|e| e.id).collect();
        assert_eq!(ids, ["weird/id"]);
        drop(b);
        assert!(live_runs(&dir).is_empty());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
