//! The first closed loop, for real: `stride run` and the MuJoCo bridge as
//! separate processes over zenoh on loopback, in lockstep. The point-foot
//! biped's base is welded in the air; each joint tracks a sinusoid.

mod common;

use common::*;
use std::time::{Duration, Instant};

const CONFIG: &str = "configs/point_foot_fixed_base.toml";
const JOINTS: [&str; 6] =
    ["left_hip_abduction", "left_hip_flexion", "left_knee", "right_hip_abduction", "right_hip_flexion", "right_knee"];
// The config's sinusoids.
const AMPLITUDE: [f64; 6] = [0.2, 0.4, 0.5, 0.2, 0.4, 0.5];
const FREQUENCY: [f64; 6] = [0.5, 1.0, 1.0, 0.5, 1.0, 1.0];
// The config's literal 3.14159, not π: the test replays exactly what the config commands.
#[allow(clippy::approx_constant)]
const PHASE: [f64; 6] = [0.0, 0.0, 0.0, 3.14159, 3.14159, 3.14159];

fn standing() -> Vec<f64> {
    let text = std::fs::read_to_string(root().join("robots/point_foot/robot.toml")).unwrap();
    let t: toml::Table = text.parse().unwrap();
    JOINTS.iter().map(|j| t["standing"]["joints"][*j].as_float().unwrap()).collect()
}

/// Tracking error bound after the start-up transient (the reference starts
/// moving at up to Aω ≈ 3.1 rad/s while the joints start at rest): with the
/// inverse-dynamics feed-forward the residual is the one-tick delay between
/// the state and the command it produces, ≤ Aω·dt ≈ 3.1 mrad, plus the
/// discretisation of the simulator; 5 mrad bounds both.
const BOUND_RAD: f64 = 5e-3;

#[test]
fn joints_track_sinusoids_and_lockstep_runs_are_identical() {
    let (a, b) = (run_dir("fixed_base_a"), run_dir("fixed_base_b"));
    for dir in [&a, &b] {
        // The stage is named: its name labels its telemetry column and summary entry.
        let out = stride_run(CONFIG, dir, "fixed", &["--duration", "3", "--set", "stages[0].name=\"legs\""]);
        assert!(out.status.success(), "stride run failed: {}", String::from_utf8_lossy(&out.stderr));
    }
    let s = summary(&a);
    assert_eq!(s["faults"].as_array().unwrap().len(), 0, "{s}");
    assert_eq!(s["safe_mode"], false);
    assert!(s["ticks"].as_u64().unwrap() >= 2999, "{}", s["ticks"]);
    for key in ["p50", "p99", "max"] {
        assert!(s["tick_us"][key].as_f64().unwrap() > 0.0);
    }

    assert_eq!((s["stages"][1]["name"].as_str(), s["stages"][1]["plugin"].as_str()), (Some("legs"), Some("joint_pd")));

    let (header, rows) = read_csv(&a.join("telemetry.csv"));
    let col = |name: &str| header.iter().position(|h| h == name).unwrap_or_else(|| panic!("no column {name}"));
    assert!(header.iter().any(|h| h == "legs_us") && !header.iter().any(|h| h == "joint_controller_us"), "{header:?}");
    let q0 = standing();
    let mut worst = [0.0f64; 6];
    for r in rows.iter().filter(|r| r[col("t")] >= 1.0) {
        let t = r[col("t")];
        for j in 0..6 {
            let reference = q0[j] + AMPLITUDE[j] * (2.0 * std::f64::consts::PI * FREQUENCY[j] * t + PHASE[j]).sin();
            worst[j] = worst[j].max((r[col(&format!("q_{}", JOINTS[j]))] - reference).abs());
        }
    }
    assert!(worst.iter().all(|e| *e < BOUND_RAD), "tracking error {worst:?} rad exceeds {BOUND_RAD}");
    // The joints really moved: the error is not small because nothing happened.
    let knee = col("q_left_knee");
    let span = rows.iter().map(|r| r[knee]).fold(f64::NEG_INFINITY, f64::max)
        - rows.iter().map(|r| r[knee]).fold(f64::INFINITY, f64::min);
    assert!(span > 0.9, "left knee moved only {span} rad");

    // Lockstep is deterministic: identical logs but for the timing columns.
    let (header_b, rows_b) = read_csv(&b.join("telemetry.csv"));
    assert_eq!(header, header_b);
    assert_eq!(rows.len(), rows_b.len());
    let timing: Vec<usize> = header.iter().enumerate().filter(|(_, h)| h.ends_with("_us")).map(|(i, _)| i).collect();
    for (k, (ra, rb)) in rows.iter().zip(&rows_b).enumerate() {
        for i in (0..header.len()).filter(|i| !timing.contains(i)) {
            assert_eq!(
                ra[i].to_bits(),
                rb[i].to_bits(),
                "row {k} column {} differs: {} vs {}",
                header[i],
                ra[i],
                rb[i]
            );
        }
    }
}

/// The bridge's process id: the `python` child of the `stride run` process.
fn bridge_pid(stride_pid: u32) -> Option<u32> {
    let children = std::fs::read_to_string(format!("/proc/{stride_pid}/task/{stride_pid}/children")).ok()?;
    children.split_whitespace().filter_map(|p| p.parse().ok()).next()
}

#[test]
fn bridge_killed_mid_run_stops_the_controller_with_status_1() {
    let dir = run_dir("fixed_base_killed");
    let child = stride()
        .args(["run", CONFIG, "--quiet", "--duration", "60", "--out"])
        .arg(&dir)
        .args(isolated("killed"))
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Wait until the loop is running (the log has rows), then kill the bridge.
    let deadline = Instant::now() + Duration::from_secs(120);
    let bridge = loop {
        assert!(Instant::now() < deadline, "the run never started");
        if std::fs::metadata(dir.join("telemetry.csv")).map(|m| m.len() > 200_000).unwrap_or(false)
            && let Some(pid) = bridge_pid(child.id())
        {
            break pid;
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    std::process::Command::new("kill").args(["-9", &bridge.to_string()]).status().unwrap();
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "stderr: {stderr}");
    assert!(stderr.contains("no state from the bridge"), "unclear error: {stderr}");

    // The run folder is complete: config, full log lines, a summary with the fault.
    assert!(dir.join("config.toml").is_file());
    let s = summary(&dir);
    let fault = &s["faults"][0];
    assert_eq!(fault["source"], "watchdog", "{s}");
    assert_eq!(s["safe_mode"], true);
    let (header, rows) = read_csv(&dir.join("telemetry.csv"));
    assert!(rows.iter().all(|r| r.len() == header.len()), "truncated log line");
    let last_t = rows.last().unwrap()[0];
    // Stopped within 100 ms of simulated time after the last state.
    assert!(
        fault["time_s"].as_f64().unwrap() - last_t <= 0.1,
        "fault at {} s, last state at {last_t} s",
        fault["time_s"]
    );
    assert!((s["duration_s"].as_f64().unwrap() - last_t).abs() < 1e-9);
}
