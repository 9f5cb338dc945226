//! `robot.toml` contacts: a ball's contact point is the sphere's lowest point
//! (on the ground when the robot stands), and malformed contact entries are
//! refused with the file, line and key.

use std::path::{Path, PathBuf};
use stride_core::control::RobotDynamics;
use stride_core::robot::{ContactGeometry, Robot};

fn robots() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../robots")
}

#[test]
fn ball_feet_touch_the_ground_when_standing() {
    let robot = Robot::load(&robots().join("point_foot")).unwrap();
    let mut dynamics = RobotDynamics::new(&robot);
    dynamics.update(&robot, &robot.standing_q, &nalgebra::DVector::zeros(robot.model.nv));
    for (c, p) in robot.contacts.iter().zip(&dynamics.contact_points) {
        assert_eq!(c.geometry, ContactGeometry::Ball { radius: 0.032 });
        // base_height is written with 6 decimals
        assert!(p.position.z.abs() < 1e-6, "{}: contact at z = {}", c.name, p.position.z);
        assert!((p.rotation.column(2) - nalgebra::Vector3::z()).norm() < 1e-12, "contact frame z is the ground normal");
    }
}

/// A copy of `robots/point_foot` with its first contact entry replaced by `contact`.
fn robot_with_contact(dir: &Path, contact: &str) -> PathBuf {
    let src = robots().join("point_foot");
    std::fs::create_dir_all(dir).unwrap();
    for f in ["robot.urdf", "scene.xml"] {
        std::fs::copy(src.join(f), dir.join(f)).unwrap();
    }
    let text = std::fs::read_to_string(src.join("robot.toml")).unwrap();
    let first = text.find("[[contacts]]").unwrap();
    let second = first + 1 + text[first + 1..].find("[[contacts]]").unwrap();
    let out = format!("{}[[contacts]]\n{contact}\n\n{}", &text[..first], &text[second..]);
    std::fs::write(dir.join("robot.toml"), out).unwrap();
    dir.to_path_buf()
}

#[test]
fn malformed_contacts_are_refused_with_file_line_and_key() {
    let tmp = std::env::temp_dir().join(format!("stride-robot-toml-{}", std::process::id()));
    let cases = [
        (
            "ball_without_radius",
            "name = \"left_foot\"\nkind = \"ball\"\nframe = \"left_foot\"",
            "contacts[0].radius",
            "radius > 0",
        ),
        (
            "ball_with_axis",
            "name = \"left_foot\"\nkind = \"ball\"\nframe = \"left_foot\"\nradius = 0.03\naxis = [0.0, 1.0, 0.0]",
            "contacts[0].radius",
            "takes no axis",
        ),
        (
            "ball_negative",
            "name = \"left_foot\"\nkind = \"ball\"\nframe = \"left_foot\"\nradius = -0.03",
            "contacts[0].radius",
            "radius > 0",
        ),
        (
            "point_with_radius",
            "name = \"left_foot\"\nkind = \"point\"\nframe = \"left_foot\"\nradius = 0.03",
            "contacts[0].radius",
            "takes no radius",
        ),
        (
            "wheel_without_axis",
            "name = \"left_foot\"\nkind = \"wheel\"\nframe = \"left_foot\"\nradius = 0.03",
            "contacts[0].radius",
            "non-zero axis",
        ),
        ("unknown_kind", "name = \"left_foot\"\nkind = \"sphere\"\nframe = \"left_foot\"", "contacts[0].kind", "ball"),
    ];
    for (name, contact, key, what) in cases {
        let dir = robot_with_contact(&tmp.join(name), contact);
        let err = Robot::load(&dir).expect_err(name).to_string();
        assert!(err.contains("robot.toml:"), "{name}: no file:line in {err}");
        assert!(err.contains(key), "{name}: key {key} not named in {err}");
        assert!(err.contains(what), "{name}: '{what}' not in {err}");
    }
    let _ = std::fs::remove_dir_all(&tmp);
}
