//! The seed scenario in MuJoCo, for real (bridge and controller as separate
//! processes over zenoh, lockstep): the point-foot biped stands, steps in
//! place and walks at 1.0 m/s for 20 s; it follows a velocity change, walks
//! sideways and turns; it recovers from a push.

mod common;

use common::*;

const CONFIG: &str = "configs/point_foot_walk.toml";

#[test]
fn seed_scenario_walks_20_s_at_the_commanded_velocity() {
    let dir = run_dir("walk_seed");
    let out = stride_run(CONFIG, &dir, "walk", &[]);
    let s = summary(&dir);
    assert!(out.status.success(), "run failed: {}\n{s}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(s["fell"], false);
    assert!(s["duration_s"].as_f64().unwrap() > 19.99);
    let v = &s["walk"]["mean_velocity"];
    assert!((v[0].as_f64().unwrap() - 1.0).abs() <= 0.1, "mean forward velocity {v} over the last 10 s");
    assert!(s["walk"]["lateral_drift_m"].as_f64().unwrap() < 0.3, "lateral drift {}", s["walk"]["lateral_drift_m"]);
    // The base stayed up: above the fall height and tilt of the config's [safety].
    assert!(s["faults"].as_array().unwrap().is_empty(), "{}", s["faults"]);
    let steps = &s["walk"]["step_duration_s"];
    assert!(steps["min"].as_f64().unwrap() >= 0.19 && steps["max"].as_f64().unwrap() <= 0.51, "step durations {steps}");
    let phases: Vec<&str> = s["phases"].as_array().unwrap().iter().map(|p| p["name"].as_str().unwrap()).collect();
    assert_eq!(phases, ["stand", "step_in_place", "walk"]);
    assert!(dir.join("report/top_view.png").is_file());
}

#[test]
fn a_push_while_walking_is_recovered() {
    let dir = run_dir("walk_push");
    let out = stride_run(CONFIG, &dir, "push", &["--duration", "9", "--set", "scenario.push=[{ at_s = 5.0, force_n = [20.0, 0.0, 0.0], duration_s = 0.1 }]"]);
    let s = summary(&dir);
    assert!(out.status.success(), "run failed: {}\n{s}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(s["pushes"][0]["recovered"], true);
    assert!((s["pushes"][0]["impulse_ns"].as_f64().unwrap() - 2.0).abs() < 1e-9);
    assert_eq!(s["fell"], false);
}

/// Over `[t0, t1]` of a run's log: mean yaw rate [rad/s] and mean base
/// velocity in the heading frame `[forward, sideways]` [m/s].
fn heading_velocity(dir: &std::path::Path, t0: f64, t1: f64) -> (f64, [f64; 2]) {
    let (header, rows) = read_csv(&dir.join("telemetry.csv"));
    let col = |n: &str| header.iter().position(|h| h == n).unwrap();
    let mut yaw = Vec::new();
    for r in &rows {
        let (x, y, z, w) = (r[col("base_qx")], r[col("base_qy")], r[col("base_qz")], r[col("base_qw")]);
        let raw = (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z));
        // Unwrap.
        let prev: f64 = yaw.last().copied().unwrap_or(raw);
        let d = (raw - prev + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI) - std::f64::consts::PI;
        yaw.push(prev + d);
    }
    let idx: Vec<usize> = (0..rows.len()).filter(|&i| rows[i][0] >= t0 && rows[i][0] <= t1).collect();
    let (a, b) = (idx[0], *idx.last().unwrap());
    let rate = (yaw[b] - yaw[a]) / (rows[b][0] - rows[a][0]);
    let mut v = [0.0; 2];
    for &i in &idx {
        let (s, c) = yaw[i].sin_cos();
        let (vx, vy) = (rows[i][col("base_vx")], rows[i][col("base_vy")]);
        v[0] += (c * vx + s * vy) / idx.len() as f64;
        v[1] += (-s * vx + c * vy) / idx.len() as f64;
    }
    (rate, v)
}

#[test]
fn velocity_change_sideways_walking_and_turning_are_tracked() {
    // Speeding up from 0.5 to 1.0 m/s at 8 s.
    let dir = run_dir("walk_change");
    let out = stride_run(CONFIG, &dir, "change", &["--set", "scenario.walk.velocity=[0.5, 0.0, 0.0]", "--set", "scenario.walk.changes=[{ at_s = 8.0, velocity = [1.0, 0.0, 0.0] }]"]);
    assert!(out.status.success(), "run failed: {}", String::from_utf8_lossy(&out.stderr));
    let (_, before) = heading_velocity(&dir, 4.0, 8.0);
    let (_, after) = heading_velocity(&dir, 10.0, 20.0);
    assert!((before[0] - 0.5).abs() <= 0.1, "before the change: {before:?}");
    assert!((after[0] - 1.0).abs() <= 0.1, "after the change: {after:?}");

    // Sideways at 0.3 m/s.
    let dir = run_dir("walk_sideways");
    let out = stride_run(CONFIG, &dir, "sideways", &["--set", "scenario.walk.velocity=[0.0, 0.3, 0.0]"]);
    assert!(out.status.success(), "run failed: {}", String::from_utf8_lossy(&out.stderr));
    let (_, v) = heading_velocity(&dir, 10.0, 20.0);
    assert!((v[1] - 0.3).abs() <= 0.05 && v[0].abs() <= 0.1, "sideways: {v:?}");

    // Turning at 0.5 rad/s while walking at 0.5 m/s.
    let dir = run_dir("walk_turn");
    let out = stride_run(CONFIG, &dir, "turn", &["--set", "scenario.walk.velocity=[0.5, 0.0, 0.5]"]);
    assert!(out.status.success(), "run failed: {}", String::from_utf8_lossy(&out.stderr));
    let (rate, v) = heading_velocity(&dir, 10.0, 20.0);
    assert!((rate - 0.5).abs() <= 0.05, "yaw rate {rate}");
    assert!((v[0] - 0.5).abs() <= 0.1, "forward speed while turning: {v:?}");
}
