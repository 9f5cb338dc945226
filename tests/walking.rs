//! The seed scenario in MuJoCo, for real (bridge and controller as separate
//! processes over zenoh, lockstep): the point-foot biped stands, steps in
//! place and walks at 1.0 m/s for 20 s; it recovers from a push.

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
