//! The point-foot biped walking in MuJoCo (lockstep): it tracks velocity
//! commands over the range (forward −0.5 … 1.2 m/s, sideways
//! ±0.3 m/s, turning ±0.5 rad/s, speeding up and slowing down) and recovers
//! from pushes. These long runs step MuJoCo in process
//! (`bridge.kind = "mujoco_inprocess"`, the same physics and State as the
//! Python bridge: `tests/backends.rs`, which also walks the seed scenario
//! over zenoh); the live `cmd_vel` test runs over zenoh with the Python bridge.

mod common;

use common::*;

const CONFIG: &str = "configs/point_foot_walk.toml";

/// A 3 N·s sideways push (30 N for 0.1 s on the base) while walking at
/// 1.0 m/s, and a 1 N·s push forwards: both recovered. (`stride bench push`
/// measures the limits per gait phase: 4–9 N·s forwards, 7–19 N·s sideways;
/// see the README.)
#[test]
fn pushes_while_walking_are_recovered() {
    for (name, force, impulse) in
        [("walk_push_lateral", "[0.0, 30.0, 0.0]", 3.0), ("walk_push_sagittal", "[10.0, 0.0, 0.0]", 1.0)]
    {
        let (out, s) = push_run(name, 6.0, force, impulse, &[]);
        assert!(out.status.success(), "{name}: run failed: {}\n{s}", String::from_utf8_lossy(&out.stderr));
        assert_eq!(s["pushes"][0]["recovered"], true, "{name}");
        assert_eq!(s["fell"], false, "{name}");
    }
}

/// A 10 s walk with one 0.1 s push of `force` ([x, y, z] in TOML) at `at_s`,
/// plus `extra` arguments; checks the summary records the push's `impulse`.
fn push_run(
    name: &str,
    at_s: f64,
    force: &str,
    impulse: f64,
    extra: &[&str],
) -> (std::process::Output, serde_json::Value) {
    let dir = run_dir(name);
    let push = format!("scenario.push=[{{ at_s = {at_s}, force_n = {force}, duration_s = 0.1 }}]");
    let mut args = vec!["--duration", "10", "--no-report", "--set", &push, "--set", IN_PROCESS];
    args.extend(extra);
    let out = stride_run(CONFIG, &dir, "push", &args);
    let s = summary(&dir);
    assert!(s["pushes"][0]["impulse_ns"].as_f64().is_some_and(|j| (j - impulse).abs() < 1e-9), "{name}: {s}");
    (out, s)
}

/// Step-timing adaptation is what recovers a 5 N·s forward push (50 N for
/// 0.1 s at 6.10 s, two thirds into a step): the same push with
/// `adapt_timing = false` fells the robot, which walks without it. (Pushes at
/// 6.10 s: adapted timing recovers 6 and 7 N·s and falls at 8; fixed timing
/// recovers 2 and 4 N·s and falls at 3 and 5, so near its limit the outcome
/// is fragile.)
#[test]
fn timing_adaptation_recovers_a_push_fixed_timing_does_not() {
    let mut recovered = Vec::new();
    for adapt in ["true", "false"] {
        let name = format!("walk_push_adapt_{adapt}");
        let timing = format!("stages[0].params.adapt_timing={adapt}");
        let (out, s) = push_run(&name, 6.10, "[50.0, 0.0, 0.0]", 5.0, &["--set", &timing]);
        assert_eq!(s["pushes"][0]["recovered"] == true, s["fell"] == false, "{name}: {}", s["pushes"]);
        assert_eq!(out.status.success(), s["fell"] == false, "{name}: {}", String::from_utf8_lossy(&out.stderr));
        recovered.push(s["pushes"][0]["recovered"] == true);
    }
    assert_eq!(recovered, [true, false], "[with adaptation, fixed timing] recovered");
}

/// Over `[t0, t1]` of a run's log: mean yaw rate [rad/s] and mean base
/// velocity in the heading frame `[forward, sideways]` [m/s], as the summary's
/// `walk` figures are computed over its window (for other windows).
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

/// One velocity-command case: `--set` values, the window it is measured over, and what it must track.
struct Case {
    name: &'static str,
    sets: &'static [&'static str],
    /// Heading-frame targets over [10, 20] s: forward, sideways [m/s], yaw rate [rad/s].
    want: [f64; 3],
    /// Optional earlier window and its forward target (before a change).
    before: Option<(f64, f64, f64)>,
    tol: [f64; 3],
}

/// Tolerances: ±0.1 m/s forward (the issue's), ±0.05 m/s sideways, ±0.05 rad/s yaw rate.
const TOL: [f64; 3] = [0.1, 0.05, 0.05];
/// While turning, the planner's heading (the frame of the command and of the foot
/// placement) leads the base yaw by up to its leash (0.2 + 0.4·0.5 = 0.4 rad, about
/// 0.15 rad in steady turning), so measured in the base's yaw frame ~0.08 m/s of the
/// 0.5 m/s shows up as sideways velocity: ±0.1 m/s sideways there.
const TOL_TURN: [f64; 3] = [0.1, 0.1, 0.05];

fn check_case(c: &Case) {
    let dir = run_dir(&format!("walk_{}", c.name));
    let mut args = vec!["--no-report", "--set", IN_PROCESS];
    for s in c.sets {
        args.extend(["--set", s]);
    }
    let out = stride_run(CONFIG, &dir, c.name, &args);
    assert!(
        out.status.success(),
        "{}: run failed: {}\n{}",
        c.name,
        String::from_utf8_lossy(&out.stderr),
        summary(&dir)
    );
    // The summary's walk figures are over the last 10 s of walking: [10, 20] s.
    let walk = &summary(&dir)["walk"];
    let window: Vec<f64> = walk["window_s"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    assert!((window[0] - 10.0).abs() < 0.01 && (window[1] - 20.0).abs() < 0.01, "{}: window {window:?}", c.name);
    let got = ["forward_velocity", "sideways_velocity", "yaw_rate"].map(|k| walk[k].as_f64().unwrap());
    eprintln!(
        "{}: forward {:.3} m/s, sideways {:.3} m/s, yaw rate {:.3} rad/s (want {:?})",
        c.name, got[0], got[1], got[2], c.want
    );
    for k in 0..3 {
        assert!(
            (got[k] - c.want[k]).abs() <= c.tol[k],
            "{}: [forward, sideways, yaw rate] = {got:?}, want {:?} ± {:?}",
            c.name,
            c.want,
            c.tol
        );
    }
    if let Some((t0, t1, vx)) = c.before {
        let (_, v) = heading_velocity(&dir, t0, t1);
        assert!((v[0] - vx).abs() <= c.tol[0], "{}: forward {} over [{t0}, {t1}] s, want {vx}", c.name, v[0]);
    }
}

#[test]
fn velocity_changes_are_tracked() {
    check_case(&Case {
        name: "speed_up",
        sets: &[
            "scenario.walk.velocity=[0.5, 0.0, 0.0]",
            "scenario.walk.changes=[{ at_s = 8.0, velocity = [1.0, 0.0, 0.0] }]",
        ],
        want: [1.0, 0.0, 0.0],
        before: Some((4.0, 8.0, 0.5)),
        tol: TOL,
    });
    check_case(&Case {
        name: "slow_down",
        sets: &["scenario.walk.changes=[{ at_s = 8.0, velocity = [0.5, 0.0, 0.0] }]"],
        want: [0.5, 0.0, 0.0],
        before: Some((4.0, 8.0, 1.0)),
        tol: TOL,
    });
}

#[test]
fn walking_backwards_is_tracked() {
    check_case(&Case {
        name: "backwards",
        sets: &["scenario.walk.velocity=[-0.5, 0.0, 0.0]"],
        want: [-0.5, 0.0, 0.0],
        before: None,
        tol: TOL,
    });
}

/// The top of the forward range.
#[test]
fn walking_at_1_2_m_s_is_tracked() {
    check_case(&Case {
        name: "fast",
        sets: &["scenario.walk.velocity=[1.2, 0.0, 0.0]"],
        want: [1.2, 0.0, 0.0],
        before: None,
        tol: TOL,
    });
}

#[test]
fn sideways_walking_is_tracked() {
    check_case(&Case {
        name: "left",
        sets: &["scenario.walk.velocity=[0.0, 0.3, 0.0]"],
        want: [0.0, 0.3, 0.0],
        before: None,
        tol: TOL,
    });
    check_case(&Case {
        name: "right",
        sets: &["scenario.walk.velocity=[0.0, -0.3, 0.0]"],
        want: [0.0, -0.3, 0.0],
        before: None,
        tol: TOL,
    });
}

#[test]
fn turning_is_tracked() {
    check_case(&Case {
        name: "turn_left",
        sets: &["scenario.walk.velocity=[0.5, 0.0, 0.5]"],
        want: [0.5, 0.0, 0.5],
        before: None,
        tol: TOL_TURN,
    });
    check_case(&Case {
        name: "turn_right",
        sets: &["scenario.walk.velocity=[0.5, 0.0, -0.5]"],
        want: [0.5, 0.0, -0.5],
        before: None,
        tol: TOL_TURN,
    });
}

/// The live path: the robot walks in place (commanded velocity 0) until
/// `stride cmd-vel` sends 0.5 m/s over zenoh from another process; it then
/// walks at the commanded speed while the command is fresh, and keeps its
/// balance when the command goes stale (back to 0). Lockstep runs faster
/// than real time, so the window is read from the log's `cmd_vx` column.
#[test]
fn a_live_cmd_vel_over_zenoh_is_walked_on() {
    let still = ["--set", "scenario.walk.velocity=[0.0, 0.0, 0.0]"];
    // Sent once the robot is walking (in place): > 3 s of simulated time logged.
    let (dir, t0, t1) = live_cmd_vel_run(CONFIG, "walk_live_cmd_vel", "45", &still, 3 * 1000 * 700, [0.5, 0.0, 0.0]);
    let (_, v) = heading_velocity(&dir, t1 - 2.5, t1);
    assert!((v[0] - 0.5).abs() <= 0.1 && v[1].abs() <= 0.1, "walking on the live command: {v:?}");
    let (_, before) = heading_velocity(&dir, 2.0, t0);
    assert!(before[0].abs() <= 0.1, "before the command: {before:?}");
}
