//! Watching and steering a running controller over zenoh from other
//! processes: `stride monitor --once` shows its live telemetry, and
//! `stride cmd-vel` reaches its operator command (visible in the log).

mod common;

use common::*;

#[test]
fn monitor_sees_the_run_and_cmd_vel_reaches_the_controller() {
    let dir = run_dir("monitor_cmd_vel");
    let LiveRun { child: mut run, id, endpoint } =
        spawn_live_run("configs/point_foot_fixed_base.toml", &dir, "mon", "40", &[]);
    wait_for_telemetry(&dir, 100_000);
    let monitor = stride()
        .args(["monitor", "--once", "--window", "0.5", "--robot", &id, "--connect", &endpoint])
        .output()
        .unwrap();
    let view = String::from_utf8_lossy(&monitor.stdout);
    assert!(monitor.status.success(), "monitor failed: {}", String::from_utf8_lossy(&monitor.stderr));
    for needle in ["tick rate", "tick latency", "safe mode: off", "base position", "joint_controller", "dynamics"] {
        assert!(view.contains(needle), "monitor view lacks '{needle}':\n{view}");
    }
    let sent = stride()
        .args(["cmd-vel", "0.5", "-0.1", "0.2", "--for", "1.0", "--robot", &id, "--connect", &endpoint])
        .status()
        .unwrap();
    assert!(sent.success());
    let status = run.wait().unwrap();
    assert!(status.success(), "run failed: {status}");

    let (header, rows) = read_csv(&dir.join("telemetry.csv"));
    let col = |n: &str| header.iter().position(|h| h == n).unwrap();
    let commanded = rows
        .iter()
        .filter(|r| r[col("cmd_vx")] == 0.5 && r[col("cmd_vy")] == -0.1 && r[col("cmd_yaw_rate")] == 0.2)
        .count();
    assert!(commanded > 100, "the velocity command reached only {commanded} ticks");
    // Before the command and after it went stale (0.5 s), the scenario's velocity (0) applies.
    assert_eq!(rows[0][col("cmd_vx")], 0.0);
    assert_eq!(rows.last().unwrap()[col("cmd_vx")], 0.0);
}
