//! Helpers for the end-to-end tests: the `stride` binary, free loopback
//! ports, run folders, CSV logs.

#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

pub fn stride() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_stride"));
    c.current_dir(root());
    c
}

/// A loopback port nobody listens on right now.
pub fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port()
}

/// `--set` overrides that give a run its own zenoh endpoint and robot id, so
/// that tests running in parallel do not see each other.
pub fn isolated(id: &str) -> Vec<String> {
    let port = free_port();
    vec![
        "--set".into(),
        format!("transport.listen=[\"tcp/127.0.0.1:{port}\"]"),
        "--set".into(),
        format!("bridge.id=\"{id}-{port}\""),
    ]
}

/// A scratch folder for a run, removed first if it exists.
pub fn run_dir(name: &str) -> PathBuf {
    let d = root().join("target").join("e2e").join(name);
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// `stride run CONFIG --out DIR --quiet` plus `extra`.
pub fn stride_run(config: &str, dir: &Path, id: &str, extra: &[&str]) -> Output {
    let mut c = stride();
    c.args(["run", config, "--quiet", "--out"]).arg(dir).args(isolated(id)).args(extra);
    c.output().expect("run stride")
}

/// The telemetry log as a header and rows of numbers.
pub fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(str::to_string).collect();
    let rows = lines.map(|l| l.split(',').map(|x| x.parse().unwrap()).collect()).collect();
    (header, rows)
}

pub fn summary(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}
