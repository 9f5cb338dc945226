//! `stride robot inspect` end to end: its JSON against the pinocchio
//! fixtures, and its errors on bad input.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn stride(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_stride")).args(args).current_dir(root()).output().expect("run stride")
}

fn numbers(v: &Value) -> Vec<f64> {
    match v {
        Value::Array(a) => a.iter().flat_map(numbers).collect(),
        Value::Number(n) => vec![n.as_f64().unwrap()],
        _ => panic!("not numeric: {v}"),
    }
}

fn assert_close(what: &str, got: &Value, want: &Value) {
    let (g, w) = (numbers(got), numbers(want));
    assert_eq!(g.len(), w.len(), "{what}: size");
    for (i, (a, b)) in g.iter().zip(&w).enumerate() {
        assert!((a - b).abs() <= 1e-9 * (1.0 + b.abs()), "{what}[{i}]: {a} vs pinocchio {b}");
    }
}

/// The JSON output, at a fixture's state, against pinocchio's numbers.
#[test]
fn json_matches_pinocchio_at_fixture_states() {
    for robot in ["point_foot", "wheel_legged_humanoid"] {
        let fixture: Value = serde_json::from_str(
            &std::fs::read_to_string(root().join(format!("tests/fixtures/{robot}.json"))).unwrap(),
        )
        .unwrap();
        for state in fixture["states"].as_array().unwrap().iter().take(3) {
            let q_pin = numbers(&state["q"]);
            let mut q: Vec<f64> = q_pin[..7].to_vec();
            q.extend(numbers(&state["joint_angles"]));
            let enc = |v: &[f64]| serde_json::to_string(v).unwrap();
            let out = stride(&[
                "robot",
                "inspect",
                &format!("robots/{robot}"),
                "--json",
                "--q",
                &enc(&q),
                "--v",
                &enc(&numbers(&state["v"])),
                "--a",
                &enc(&numbers(&state["a"])),
            ]);
            assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
            let got: Value = serde_json::from_slice(&out.stdout).unwrap();
            assert_eq!(got["nv"], fixture["nv"]);
            assert_eq!(got["joint_names"], fixture["joint_names"]);
            for key in ["M", "h", "g", "tau", "com", "J_com", "A_G", "dA_G_v"] {
                assert_close(&format!("{robot} {key}"), &got[key], &state[key]);
            }
            for c in fixture["contacts"].as_array().unwrap() {
                let name = c["name"].as_str().unwrap();
                for key in ["position", "jacobian", "jdot_v"] {
                    assert_close(
                        &format!("{robot} {name} {key}"),
                        &got["contacts"][name][key],
                        &state["contacts"][name][key],
                    );
                }
            }
        }
    }
}

#[test]
fn summary_lists_joints_masses_and_contacts() {
    let out = stride(&["robot", "inspect", "robots/point_foot"]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    for needle in [
        "nq = 13, nv = 12",
        "total mass 18.600 kg",
        "left_hip_abduction",
        "right_knee",
        "left_foot",
        "rolling ball, r = 0.032 m on frame",
    ] {
        assert!(text.contains(needle), "summary lacks '{needle}':\n{text}");
    }
}

#[test]
fn third_party_urdf_without_meshes_loads() {
    let out = stride(&["robot", "inspect", "tests/data/third_party", "--json"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let got: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(got["nv"], 8);
    assert!((got["total_mass"].as_f64().unwrap() - 6.5).abs() < 1e-12);
}

/// A one-line error on stderr, exit status 2, no panic.
#[track_caller]
fn assert_bad_input(out: &Output, needle: &str) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "stderr: {err}");
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "not one line: {err}");
    assert!(err.contains(needle), "'{needle}' not in: {err}");
}

fn robot_dir_with(urdf: &str) -> tempdir::Dir {
    let dir = tempdir::Dir::new();
    let base = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/third_party");
    std::fs::copy(base.join("robot.toml"), dir.path().join("robot.toml")).unwrap();
    std::fs::write(dir.path().join("robot.urdf"), urdf).unwrap();
    dir
}

mod tempdir {
    /// A scratch folder under the target dir, removed on drop.
    pub struct Dir(std::path::PathBuf);
    impl Dir {
        pub fn new() -> Self {
            use std::sync::atomic::{AtomicUsize, Ordering};
            static N: AtomicUsize = AtomicUsize::new(0);
            let p = std::env::temp_dir().join(format!(
                "stride-test-{}-{}",
                std::process::id(),
                N.fetch_add(1, Ordering::SeqCst)
            ));
            std::fs::create_dir_all(&p).unwrap();
            Dir(p)
        }
        pub fn path(&self) -> &std::path::Path {
            &self.0
        }
    }
    impl Drop for Dir {
        fn drop(&mut self) {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

#[test]
fn bad_input_is_a_clear_error() {
    assert_bad_input(
        &stride(&["robot", "inspect", "robots/point_foot", "--json", "--q", "[0,0,1]"]),
        "expected 13 numbers, got 3",
    );
    assert_bad_input(
        &stride(&["robot", "inspect", "robots/point_foot", "--json", "--v", "[1,2"]),
        "--v: expected a JSON array",
    );
    assert_bad_input(
        &stride(&["robot", "inspect", "robots/point_foot", "--json", "--q", "[0,0,0.8,0,0,0,0.5,0,0,0,0,0,0]"]),
        "not 1",
    );
    assert_bad_input(&stride(&["robot", "inspect", "robots/no_such_robot"]), "unknown robot");

    let text = std::fs::read_to_string(root().join("tests/data/third_party/robot.urdf")).unwrap();
    let malformed = robot_dir_with(&text.replace("</robot>", ""));
    assert_bad_input(&stride(&["robot", "inspect", malformed.path().to_str().unwrap()]), "malformed URDF");
    let planar = robot_dir_with(&text.replace("type=\"prismatic\"", "type=\"planar\""));
    assert_bad_input(
        &stride(&["robot", "inspect", planar.path().to_str().unwrap()]),
        "unsupported joint kind 'planar' for joint 'slide'",
    );
    let bad_inertia = robot_dir_with(&text.replace("ixx=\"0.05\"", "ixx=\"-5\""));
    assert_bad_input(&stride(&["robot", "inspect", bad_inertia.path().to_str().unwrap()]), "invalid inertia");
}
