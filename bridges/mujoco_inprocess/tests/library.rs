//! Finding and checking libmujoco.

use std::path::Path;
use stride_mujoco_inprocess::{Error, Library, Sim, SimConfig, mj};

#[test]
fn finds_the_wheels_library_and_its_version_matches_the_headers() {
    let lib = Library::open(None).expect("the project's .venv has the mujoco wheel");
    let (v, s) = lib.version();
    assert_eq!(v as u32, mj::mjVERSION_HEADER);
    assert_eq!(s, "4.0.1");
    assert!(lib.path().to_string_lossy().contains("site-packages/mujoco/libmujoco.so"));
}

#[test]
fn a_missing_library_names_where_it_looked() {
    let missing = Path::new("/nonexistent/libmujoco.so.4.0.1");
    let err = Library::open(Some(missing)).unwrap_err();
    assert!(matches!(err, Error::LibraryNotFound { .. }), "{err:?}");
    let msg = err.to_string();
    assert!(msg.contains("/nonexistent/libmujoco.so.4.0.1") && msg.contains("STRIDE_LIBMUJOCO"), "{msg}");
}

#[test]
fn not_a_mujoco_library_is_a_load_error() {
    // A file that exists but is not a shared library.
    let bogus = Path::new(env!("CARGO_MANIFEST_DIR")).join("Cargo.toml");
    let err = Library::open(Some(&bogus)).unwrap_err();
    assert!(matches!(err, Error::LibraryLoad { .. }), "{err:?}");
}

#[test]
fn scenario_errors_are_the_python_bridges() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/point_foot");
    let e = |cfg: SimConfig| Sim::load(&dir, &cfg).err().expect("an error").to_string();
    assert!(e(SimConfig { control_dt: Some(0.0015), ..SimConfig::default() }).contains("whole multiple"));
    assert!(e(SimConfig { initial_q: Some(vec![0.0; 3]), ..SimConfig::default() }).contains("needs 13 values"));
    let push = stride_mujoco_inprocess::Push { at_s: 0.0, force_n: [1.0; 3], duration_s: 1.0, body: "nope".into() };
    assert!(e(SimConfig { pushes: vec![push], ..SimConfig::default() }).contains("not in the model"));
    let bad_scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("Cargo.toml");
    assert!(matches!(Sim::load_scene(&bad_scene, &SimConfig::default()), Err(Error::Parse { .. })));
}

#[test]
fn fixed_base_keeps_the_free_flyer_shape() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/point_foot");
    let mut sim = Sim::load(&dir, &SimConfig { fixed_base: true, ..SimConfig::default() }).unwrap();
    assert_eq!(sim.physics().nq(), 6, "the free joint is gone");
    let s0 = sim.state(0);
    assert_eq!((s0.q.len(), s0.v.len()), (13, 12));
    for _ in 0..50 {
        sim.step(None);
    }
    let s = sim.state(1);
    assert_eq!(&s.q[..7], &s0.q[..7], "constant base pose");
    assert!(s.v[..6].iter().all(|&x| x == 0.0));
}

/// The settings `stride run` gives the Python bridge (src/run/bridge.rs), from a run config.
#[test]
fn sim_config_from_a_run_config() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let overrides = [
        "bridge.initial_height=0.9".to_string(),
        "scenario.push=[{at_s = 0.5, force_n = [10.0, 0.0, 0.0], duration_s = 0.1}]".to_string(),
    ];
    let loaded =
        stride_core::config::load_run_config(&root.join("configs/point_foot_fixed_base.toml"), &overrides).unwrap();
    let robot = stride_core::robot::Robot::load(&root.join("robots/point_foot")).unwrap();
    let cfg = SimConfig::from_run(&loaded.config, &robot);
    assert!(cfg.fixed_base);
    assert_eq!(cfg.control_dt, Some(1.0 / loaded.config.rate_hz));
    assert_eq!(cfg.pushes.len(), 1);
    assert_eq!(cfg.pushes[0].body, "base");
    let q0 = cfg.initial_q.clone().unwrap();
    assert_eq!(q0[2], 0.9);
    let sim = Sim::load(&robot.dir, &cfg).unwrap();
    let s = sim.state(0);
    assert_eq!(s.q[2], 0.9);
    assert_eq!(&s.q[7..], &q0[7..]);
    assert_eq!(sim.joint_names(), robot.model.actuated_joint_names().collect::<Vec<_>>());
}
