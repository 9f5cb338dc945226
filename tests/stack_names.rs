//! Stages and tasks carry the config's names (default: their kind), unique
//! within a config: they label telemetry columns, faults and the summary.
//! (Two stages of one plug-in cannot run side by side: both would write its
//! slots, and a slot has one writer; see `core/src/control/claims.rs`.)

mod common;

use common::*;
use stride_core::config::load_run_config;
use stride_core::scheduler::build_controller_with;

#[test]
fn the_walk_config_names_its_stages_by_kind_and_its_swing_tasks_by_foot() {
    std::env::set_current_dir(root()).unwrap();
    let loaded = load_run_config(std::path::Path::new("configs/point_foot_walk.toml"), &[]).unwrap();
    let c = build_controller_with(&loaded, &static_registry()).unwrap();
    let names: Vec<&str> = c.stages.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(names, ["planner", "swing", "balance", "kinematic_wbc", "dynamic_wbc"]);
    let ik = c.stages.iter().find(|s| s.name == "kinematic_wbc").unwrap();
    assert_eq!(ik.tasks, ["contact", "body_orientation", "com", "left_swing", "right_swing"]);
}

#[test]
fn stages_run_under_their_own_names_at_their_own_rates() {
    let dir = scratch_dir("stack_names");
    let path = dir.join("named_stages.toml");
    let robot = root().join("robots/point_foot");
    std::fs::write(
        &path,
        format!(
            "robot = {robot:?}\nrate_hz = 1000.0\n\n\
             [[stages]]\nname = \"steps\"\nstage = \"planner\"\nplugin = \"dcm_planner\"\nrate_hz = 500.0\n\n\
             [[stages]]\nname = \"hold\"\nstage = \"joint_controller\"\nplugin = \"joint_pd\"\n"
        ),
    )
    .unwrap();
    let loaded = load_run_config(&path, &[]).unwrap();
    let c = build_controller_with(&loaded, &static_registry()).unwrap();
    let stages: Vec<(&str, &str, u64)> =
        c.stages.iter().map(|s| (s.name.as_str(), s.plugin.as_str(), s.divider)).collect();
    assert_eq!(stages, [("steps", "dcm_planner", 2), ("hold", "joint_pd", 1)]);
}
