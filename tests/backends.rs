//! The two MuJoCo backends give the same runs: the Python bridge as a
//! separate process over zenoh (the reference, and the path to a remote
//! simulator or hardware) and MuJoCo stepped in the controller's process
//! (`bridge.kind = "mujoco_inprocess"`). Both run the same scene, scenario
//! and State conversion, in lockstep, so the same controller sees the same
//! states: the runs agree to rounding, well inside the outcome bounds
//! (mean velocity within 0.01 m/s, step count within 1).
//!
//! These are also the end-to-end tests over zenoh for each robot; the
//! long closed-loop tests elsewhere run in process.

mod common;

use common::*;
use std::path::{Path, PathBuf};

struct Run {
    dir: PathBuf,
    summary: serde_json::Value,
}

/// `config` with `extra` on each backend (zenoh first).
fn on_both(name: &str, config: &str, extra: &[&str]) -> [Run; 2] {
    ["zenoh", "in_process"].map(|backend| {
        let dir = run_dir(&format!("{name}_{backend}"));
        let mut args = extra.to_vec();
        if backend == "in_process" {
            args.extend(["--set", IN_PROCESS]);
        }
        let out = stride_run(config, &dir, name, &args);
        let summary = summary(&dir);
        assert!(out.status.success(), "{name} ({backend}) failed: {}\n{summary}", String::from_utf8_lossy(&out.stderr));
        assert_eq!(summary["fell"], false, "{name} ({backend})");
        assert!(summary["faults"].as_array().unwrap().is_empty(), "{name} ({backend}): {}", summary["faults"]);
        Run { dir, summary }
    })
}

/// The largest difference between the two runs' `column` over the ticks both logged.
fn largest_difference(a: &Path, b: &Path, columns: &[String]) -> f64 {
    let (ha, ra) = read_csv(&a.join("telemetry.csv"));
    let (hb, rb) = read_csv(&b.join("telemetry.csv"));
    assert_eq!(ha, hb);
    assert_eq!(ra.len(), rb.len(), "the runs logged {} and {} ticks", ra.len(), rb.len());
    let cols: Vec<usize> = columns.iter().map(|c| ha.iter().position(|h| h == c).expect(c)).collect();
    ra.iter().zip(&rb).flat_map(|(x, y)| cols.iter().map(move |&k| (x[k] - y[k]).abs())).fold(0.0, f64::max)
}

fn base_columns() -> Vec<String> {
    ["base_x", "base_y", "base_z", "base_vx", "base_vy"].map(String::from).to_vec()
}

#[test]
fn the_seed_scenario_walks_alike_on_both_backends() {
    let [zenoh, in_process] = on_both("backends_seed", "configs/point_foot_walk.toml", &[]);
    for (backend, s) in [("zenoh", &zenoh.summary), ("in process", &in_process.summary)] {
        assert!(s["duration_s"].as_f64().unwrap() > 19.99, "{backend}");
        let forward = s["walk"]["forward_velocity"].as_f64().unwrap();
        assert!((forward - 1.0).abs() <= 0.1, "{backend}: mean forward velocity {forward} m/s over the last 10 s");
        assert!(s["walk"]["lateral_drift_m"].as_f64().unwrap() < 0.3, "{backend}: {}", s["walk"]["lateral_drift_m"]);
        let steps = &s["walk"]["step_duration_s"];
        // Within the planner's bounds (t_min 0.15 s, t_max 0.5 s), less 10 ms of early touchdown.
        assert!(steps["min"].as_f64().unwrap() >= 0.14 && steps["max"].as_f64().unwrap() <= 0.51, "{backend}: {steps}");
        let phases: Vec<&str> = s["phases"].as_array().unwrap().iter().map(|p| p["name"].as_str().unwrap()).collect();
        assert_eq!(phases, ["stand", "step_in_place", "walk"], "{backend}");
    }
    let (a, b) = (&zenoh.summary["walk"], &in_process.summary["walk"]);
    let dv = (a["forward_velocity"].as_f64().unwrap() - b["forward_velocity"].as_f64().unwrap()).abs();
    assert!(dv <= 0.01, "mean forward velocities differ by {dv} m/s");
    let (na, nb) = (a["steps"].as_i64().unwrap(), b["steps"].as_i64().unwrap());
    assert!((na - nb).abs() <= 1, "step counts {na} and {nb}");
    // Same states in, same commands out: the base trajectories agree to far below a millimetre.
    let d = largest_difference(&zenoh.dir, &in_process.dir, &base_columns());
    assert!(d < 1e-6, "base trajectories differ by up to {d}");
    assert_eq!(zenoh.summary["bridge"]["kind"], "mujoco");
    assert_eq!(in_process.summary["bridge"]["kind"], "mujoco_inprocess");
    assert!(zenoh.dir.join("report/top_view.png").is_file());
}

/// A 3 N·s sideways push while walking at 1.0 m/s is recovered on both.
#[test]
fn a_push_is_recovered_on_both_backends() {
    let push = "scenario.push=[{ at_s = 6.0, force_n = [0.0, 30.0, 0.0], duration_s = 0.1 }]";
    let runs = on_both("backends_push", "configs/point_foot_walk.toml", &["--duration", "10", "--set", push]);
    for r in &runs {
        assert_eq!(r.summary["pushes"][0]["recovered"], true, "{}", r.summary["pushes"]);
    }
    let events = std::fs::read_to_string(runs[1].dir.join("events.jsonl")).unwrap();
    let push: serde_json::Value = serde_json::from_str(events.lines().next().expect("a push event")).unwrap();
    assert_eq!((push["event"].as_str(), push["index"].as_u64()), (Some("push"), Some(0)), "{events}");
    assert!((push["time_s"].as_f64().unwrap() - 6.0).abs() < 1e-9, "{events}");
}

/// The wheel-legged humanoid's joint-PD run, welded: joint trajectories agree.
#[test]
fn the_wheel_legged_humanoid_runs_alike_on_both_backends() {
    let config = "configs/wheel_legged_humanoid_fixed_base.toml";
    let [zenoh, in_process] = on_both("backends_wheel_legged", config, &["--duration", "2"]);
    let (header, _) = read_csv(&zenoh.dir.join("telemetry.csv"));
    let joints: Vec<String> = header.iter().filter(|h| h.starts_with("q_") || h.starts_with("v_")).cloned().collect();
    assert!(joints.len() >= 2 * 12, "{header:?}");
    let d = largest_difference(&zenoh.dir, &in_process.dir, &joints);
    assert!(d < 1e-9, "joint trajectories differ by up to {d}");
}

/// The wheel-legged humanoid balancing and driving (stand, then 1 m/s): the
/// end-to-end test of its controller over zenoh with the Python bridge; the
/// base trajectories of the two backends agree to rounding.
#[test]
fn the_wheel_legged_humanoid_drives_alike_on_both_backends() {
    let extra = [
        "--duration",
        "6",
        "--set",
        "scenario.walk.velocity=[1.0, 0.0, 0.0]",
        "--set",
        "scenario.walk.changes=[]",
        "--set",
        "scenario.height.changes=[]",
    ];
    let [zenoh, in_process] = on_both("backends_wheel_drive", "configs/wheel_legged_humanoid_drive.toml", &extra);
    for (backend, run) in [("zenoh", &zenoh), ("in process", &in_process)] {
        let (header, rows) = read_csv(&run.dir.join("telemetry.csv"));
        let col = |n: &str| header.iter().position(|h| h == n).unwrap();
        let last = rows.last().unwrap();
        // 1 s standing, a 1.33 s ramp to 1 m/s: 0.67 m + 3.67 m by 6 s
        assert!((last[col("base_x")] - 4.33).abs() < 0.1, "{backend}: base at x = {}", last[col("base_x")]);
        assert!((last[col("base_vx")] - 1.0).abs() < 0.1, "{backend}: {} m/s", last[col("base_vx")]);
    }
    let d = largest_difference(&zenoh.dir, &in_process.dir, &base_columns());
    assert!(d < 1e-9, "base trajectories differ by up to {d}");
}
