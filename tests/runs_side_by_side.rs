//! Two `stride run` at once on the default transport (no port, no id given):
//! each listens on a free loopback port under an id of its own and registers
//! itself in the run registry, so `stride monitor --list` sees both, `stride
//! monitor --robot ID` reads each, `stride cmd-vel --robot ID` reaches one of
//! them only, and both complete.

mod common;

use common::*;
use std::path::Path;
use std::process::Output;
use std::time::{Duration, Instant};

const CONFIG: &str = "configs/point_foot_fixed_base.toml";

/// `stride …` with the test's own run registry (so other runs on this machine do not show up).
fn stride_in(registry: &Path) -> std::process::Command {
    let mut cmd = stride();
    cmd.env("STRIDE_RUNTIME_DIR", registry);
    cmd
}

/// `stride monitor --list --json`.
fn list(registry: &Path) -> Vec<serde_json::Value> {
    let out = stride_in(registry).args(["monitor", "--list", "--json"]).output().unwrap();
    assert!(out.status.success(), "monitor --list failed: {}", text(&out.stderr));
    serde_json::from_slice::<serde_json::Value>(&out.stdout).unwrap().as_array().unwrap().clone()
}

fn check(out: &Output, what: &str) -> String {
    assert!(out.status.success(), "{what} failed ({}): {}", out.status, text(&out.stderr));
    text(&out.stdout)
}

#[test]
fn two_runs_side_by_side_are_listed_watched_and_steered_apart() {
    let registry = scratch_dir("side_by_side_registry");
    let dirs = [run_dir("side_by_side_a"), run_dir("side_by_side_b")];
    let mut runs: Vec<std::process::Child> = dirs
        .iter()
        .map(|d| {
            stride_in(&registry)
                .args(["run", CONFIG, "--quiet", "--duration", "30", "--out"])
                .arg(d)
                .stderr(std::process::Stdio::piped())
                .spawn()
                .unwrap()
        })
        .collect();

    // Both register, and both answer on their endpoints.
    let deadline = Instant::now() + Duration::from_secs(90);
    let entries = loop {
        for r in runs.iter_mut() {
            if let Some(status) = r.try_wait().unwrap() {
                let mut err = String::new();
                std::io::Read::read_to_string(r.stderr.as_mut().unwrap(), &mut err).unwrap();
                panic!("a run ended before both were listed ({status}): {err}");
            }
        }
        let live = list(&registry);
        let ours: Vec<serde_json::Value> = dirs
            .iter()
            .filter_map(|d| live.iter().find(|e| e["run_folder"] == d.display().to_string()).cloned())
            .collect();
        if ours.len() == 2 && ours.iter().all(|e| e["answers"] == true) {
            break ours;
        }
        assert!(Instant::now() < deadline, "the two runs were not both listed and answering: {live:?}");
        std::thread::sleep(Duration::from_millis(200));
    };
    let ids: Vec<String> = entries.iter().map(|e| e["id"].as_str().unwrap().to_string()).collect();
    let endpoints: Vec<String> = entries.iter().map(|e| e["endpoints"][0].as_str().unwrap().to_string()).collect();
    eprintln!("side by side: {ids:?} on {endpoints:?}");
    assert_ne!(ids[0], ids[1]);
    assert_ne!(endpoints[0], endpoints[1]);
    for (e, r) in entries.iter().zip(&runs) {
        assert!(e["id"].as_str().unwrap().starts_with("point_foot-"), "{e}");
        assert_eq!(e["pid"], r.id(), "{e}");
        let ep = e["endpoints"][0].as_str().unwrap();
        assert!(ep.starts_with("tcp/127.0.0.1:") && !ep.ends_with(":0"), "loopback, a concrete port: {e}");
    }
    // The human-readable list names both.
    let table = check(&stride_in(&registry).args(["monitor", "--list"]).output().unwrap(), "monitor --list");
    assert!(ids.iter().all(|id| table.contains(id.as_str())), "{table}");

    // Each is watched by its id, found in the registry.
    for id in &ids {
        let out = stride_in(&registry).args(["monitor", "--once", "--window", "0.5", "--robot", id]).output().unwrap();
        let view = check(&out, &format!("monitor --robot {id}"));
        assert!(
            view.contains(id.as_str()) && view.contains("tick rate") && view.contains("joint_controller"),
            "{view}"
        );
    }
    // With two live runs, a monitor without --robot does not guess.
    let out = stride_in(&registry).args(["monitor", "--once"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2), "{}", text(&out.stderr));
    assert!(ids.iter().all(|id| text(&out.stderr).contains(id.as_str())), "{}", text(&out.stderr));
    // Given only the endpoint, the monitor asks who is there.
    let out = stride_in(&registry)
        .args(["monitor", "--once", "--window", "0.2", "--connect", &endpoints[1]])
        .output()
        .unwrap();
    let view = check(&out, "monitor --connect");
    assert!(view.contains(ids[1].as_str()), "{view}");

    // A velocity command for the first run reaches the first run only.
    let out = stride_in(&registry)
        .args(["cmd-vel", "0.3", "0.0", "0.1", "--for", "1.0", "--robot", &ids[0]])
        .output()
        .unwrap();
    check(&out, "cmd-vel");

    for (r, d) in runs.iter_mut().zip(&dirs) {
        let status = r.wait().unwrap();
        let mut err = String::new();
        std::io::Read::read_to_string(r.stderr.as_mut().unwrap(), &mut err).unwrap();
        assert!(status.success(), "run {} failed: {err}", d.display());
    }
    let commanded = |d: &Path| {
        let (header, rows) = read_csv(&d.join("telemetry.csv"));
        let col = |n: &str| header.iter().position(|h| h == n).unwrap();
        rows.iter().filter(|r| r[col("cmd_vx")] == 0.3 && r[col("cmd_yaw_rate")] == 0.1).count()
    };
    let (a, b) = (commanded(&dirs[0]), commanded(&dirs[1]));
    assert!(a > 100 && b == 0, "ticks under the command: {a} in the first run, {b} in the second");
    for (d, id) in dirs.iter().zip(&ids) {
        let s = summary(d);
        assert_eq!(s["id"], id.as_str());
        assert!(s["duration_s"].as_f64().unwrap() > 29.9, "{}", s["duration_s"]);
    }
    // Ended runs leave the registry.
    let live = list(&registry);
    assert!(live.is_empty(), "still listed after the runs ended: {live:?}");
}
