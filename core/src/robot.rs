//! A robot definition: `robots/<name>/robot.toml` beside the URDF (the model,
//! single source of truth for kinematics and inertia) and the MuJoCo scene.
//!
//! `robot.toml` adds what a URDF does not say: which frames touch the ground
//! and how (a point, a rolling ball or a rolling wheel), the IMU frame, the nominal standing
//! posture, and per-joint limits and default gains.

use crate::algorithms::{ReferenceFrame, point_classical_acceleration, point_jacobian};
use crate::config::{ConfigError, parse_toml_str};
use crate::model::{Data, Model, ModelError, build_model_from_urdf_file};
use crate::spatial::{Motion, Se3};
use nalgebra::{DVector, Matrix3, Matrix6xX, Vector3};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RobotFile {
    robot: RobotSection,
    #[serde(default)]
    contacts: Vec<ContactSpec>,
    standing: StandingSpec,
    joints: BTreeMap<String, JointSpec>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RobotSection {
    name: String,
    urdf: PathBuf,
    scene: PathBuf,
    base_link: String,
    imu_frame: String,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ContactSpec {
    name: String,
    kind: ContactKindSpec,
    frame: String,
    radius: Option<f64>,
    axis: Option<[f64; 3]>,
    crown_radius: Option<f64>,
}

#[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
enum ContactKindSpec {
    Point,
    Ball,
    Wheel,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct StandingSpec {
    base_height: f64,
    joints: BTreeMap<String, f64>,
}

/// Limits and default gains of one actuated joint (`[joints.<name>]`).
#[derive(Debug, Deserialize, Clone, Copy, PartialEq, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct JointSpec {
    /// N·m (N for prismatic joints).
    pub torque_limit: f64,
    /// rad/s (m/s).
    pub velocity_limit: f64,
    pub kp: f64,
    pub kd: f64,
}

/// How a contact touches the ground.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ContactGeometry {
    /// At the origin of its frame.
    Point,
    /// A rigid ball of `radius` centred at the origin of its frame (a
    /// point foot's sphere), rolling on flat ground: the contact is the
    /// ball's lowest point, so a ball that rolls without slipping has a
    /// contact point at rest while its centre moves by r·θ.
    Ball { radius: f64 },
    /// A wheel of `radius` about `axis` (in the wheel frame) rolling on flat
    /// ground. Its tyre's cross-section is a circle of `crown_radius` ρ
    /// (0: a thin disc; `radius`: a sphere, as the project's wheels collide in
    /// MuJoCo): the tread is the torus swept by that circle, and the contact
    /// is its lowest point.
    Wheel { radius: f64, axis: Vector3<f64>, crown_radius: f64 },
}

/// A contact of the robot with the ground.
#[derive(Debug, Clone)]
pub struct Contact {
    pub name: String,
    /// Frame index in the model (the foot frame, or the wheel link).
    pub frame: usize,
    pub geometry: ContactGeometry,
}

/// Where a contact touches the ground, in the world.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactPoint {
    /// The body whose material point is in contact.
    pub joint: usize,
    pub position: Vector3<f64>,
    /// The contact frame's orientation: the foot frame for a point contact;
    /// for a wheel, z along the ground normal and x along the rolling direction.
    pub rotation: Matrix3<f64>,
}

impl Contact {
    /// The contact point on flat ground with normal `n` (world z). For a ball
    /// with centre c: `p = c − r n`, in a frame with z = n and x the foot
    /// frame's x projected on the ground. For a wheel with centre c, world
    /// axis a and crown radius ρ: `t = a × n`, `d = normalize(n − a (a·n))`
    /// (towards the ground, in the wheel plane), `p = c − (r − ρ) d − ρ n`
    /// (the lowest point of the tread torus), x along t (the rolling direction).
    /// Needs `forward_kinematics` at q.
    pub fn point(&self, model: &Model, data: &Data) -> ContactPoint {
        let f = &model.frames[self.frame];
        let placement: Se3 = data.o_m_i[f.parent_joint].compose(&f.placement);
        let n = Vector3::z();
        let (offset, rotation) = match self.geometry {
            ContactGeometry::Point => (Vector3::zeros(), placement.rotation),
            ContactGeometry::Ball { radius } => {
                let x_foot = placement.rotation.column(0).into_owned();
                (-n * radius, ground_frame(&(x_foot - n * n.dot(&x_foot)), &n))
            }
            ContactGeometry::Wheel { radius, axis, crown_radius } => {
                let a = placement.rotation * axis;
                let d = wheel_down(&a, &n).0;
                (-d * (radius - crown_radius) - n * crown_radius, ground_frame(&a.cross(&n), &n))
            }
        };
        ContactPoint { joint: f.parent_joint, position: placement.translation + offset, rotation }
    }

    /// A wheel's axis in the world (`None` for other contacts). Needs
    /// `forward_kinematics` at q.
    pub fn wheel_axis(&self, model: &Model, data: &Data) -> Option<Vector3<f64>> {
        let ContactGeometry::Wheel { axis, .. } = self.geometry else { return None };
        let f = &model.frames[self.frame];
        Some(data.o_m_i[f.parent_joint].rotation * f.placement.rotation * axis)
    }

    /// Jacobian (6 × nv, `[linear; angular]`, world axes) of the body point
    /// in contact. Needs `forward_kinematics` at q.
    pub fn jacobian(&self, model: &Model, data: &Data, out: &mut Matrix6xX<f64>) -> ContactPoint {
        let p = self.point(model, data);
        point_jacobian(model, data, p.joint, &p.position, &p.rotation, ReferenceFrame::LocalWorldAligned, out);
        p
    }

    /// Acceleration drift `J̇ v` of the contact (world axes), the q̈-free part
    /// of `d/dt (J(q) v)`, where `J(q)` is the Jacobian of the body point at
    /// the contact `p(q) = c + o(q)`. For a point contact o = 0 and this is the
    /// material point's classical acceleration. A ball's or wheel's contact
    /// moves over the body as it rolls, so with ω the body's angular velocity
    /// `d/dt (v_c + ω × o) = a_c + ω̇ × o + ω × ȯ`, while the material point's
    /// classical acceleration is `a_c + ω̇ × o + ω × (ω × o)`:
    /// `J̇ v = a_classical − ω × (ω × o) + ω × ȯ`.
    /// The middle term cancels the centripetal `ω² r` of the rim point (8.3 m/s²
    /// towards the axle at 1 m/s with r = 0.12): a wheel rolling without
    /// slipping keeps its centre at height r, it does not accelerate into the
    /// ground. For a ball o = −r n is constant; for a wheel
    /// `ȯ = −(r − ρ) ḋ`, with d moving only as the axis tilts (`ȧ = ω × a`).
    /// Needs `forward_kinematics(q, v, 0)`.
    pub fn jdot_v(&self, model: &Model, data: &Data) -> Motion {
        self.jdot_v_at(model, data, &self.point(model, data))
    }

    /// [`Contact::jdot_v`] at the contact point `p` already found by
    /// [`Contact::point`] or [`Contact::jacobian`] for this state.
    pub fn jdot_v_at(&self, model: &Model, data: &Data, p: &ContactPoint) -> Motion {
        let mut acc =
            point_classical_acceleration(data, p.joint, &p.position, &p.rotation, ReferenceFrame::LocalWorldAligned);
        let w = data.ov[p.joint].angular;
        let n = Vector3::z();
        match self.geometry {
            ContactGeometry::Point => {}
            ContactGeometry::Ball { radius } => acc.linear -= w.cross(&w.cross(&(-n * radius))),
            ContactGeometry::Wheel { radius, crown_radius, .. } => {
                let a = self.wheel_axis(model, data).expect("a wheel");
                let (d, u_norm) = wheel_down(&a, &n);
                let o = -d * (radius - crown_radius) - n * crown_radius;
                // u = n − a (a·n), d = u/|u|: ḋ = (u̇ − d (d·u̇)) / |u|.
                let a_dot = w.cross(&a);
                let u_dot = -a_dot * a.dot(&n) - a * a_dot.dot(&n);
                let d_dot = if u_norm > 1e-9 { (u_dot - d * d.dot(&u_dot)) / u_norm } else { Vector3::zeros() };
                acc.linear += -w.cross(&w.cross(&o)) + w.cross(&(-d_dot * (radius - crown_radius)));
            }
        }
        acc
    }
}

/// The unit direction from a wheel's axle towards the ground in the wheel's
/// plane, `d = u / |u|` with `u = n − a (a·n)`, and `|u|` (d = n when the
/// axis is vertical).
fn wheel_down(a: &Vector3<f64>, n: &Vector3<f64>) -> (Vector3<f64>, f64) {
    let u = n - a * a.dot(n);
    let norm = u.norm();
    if norm > 1e-9 { (u / norm, norm) } else { (*n, 0.0) }
}

/// The contact frame on the ground: z along the normal `n`, x along
/// `x_hint` (a direction in the ground plane; world x when it vanishes).
fn ground_frame(x_hint: &Vector3<f64>, n: &Vector3<f64>) -> Matrix3<f64> {
    let x = if x_hint.norm() > 1e-9 { x_hint.normalize() } else { Vector3::x() };
    Matrix3::from_columns(&[x, n.cross(&x), *n])
}

/// A loaded robot: its model and everything `robot.toml` says about it.
#[derive(Debug, Clone)]
pub struct Robot {
    pub name: String,
    /// The folder holding `robot.toml`.
    pub dir: PathBuf,
    pub urdf_path: PathBuf,
    pub scene_path: PathBuf,
    pub model: Model,
    /// Frame of the base link (on the free-flyer).
    pub base_frame: usize,
    pub imu_frame: usize,
    pub contacts: Vec<Contact>,
    /// Nominal standing configuration (nq).
    pub standing_q: DVector<f64>,
    /// One entry per actuated joint, in model order.
    pub joints: Vec<JointSpec>,
}

/// Why a robot could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum RobotError {
    #[error("unknown robot '{0}': no robot.toml there")]
    NotFound(String),
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error("{file}: {source}")]
    Model { file: String, source: ModelError },
}

impl Robot {
    /// Loads a robot from its folder or its `robot.toml`.
    pub fn load(path: &Path) -> Result<Robot, RobotError> {
        let toml_path = if path.is_dir() { path.join("robot.toml") } else { path.to_path_buf() };
        if !toml_path.is_file() {
            return Err(RobotError::NotFound(path.display().to_string()));
        }
        let dir = toml_path.parent().map(Path::to_path_buf).unwrap_or_default();
        let text = std::fs::read_to_string(&toml_path)
            .map_err(|e| ConfigError::at_key(&toml_path, "", format!("cannot read: {e}")))?;
        let file: RobotFile = parse_toml_str(&text, &toml_path)?;
        let cross =
            |key: &str, msg: String| RobotError::Config(ConfigError::at_key(&toml_path, key, msg).located(&text));

        let urdf_path = dir.join(&file.robot.urdf);
        let model = build_model_from_urdf_file(&urdf_path)
            .map_err(|source| RobotError::Model { file: urdf_path.display().to_string(), source })?;
        let frame = |key: &str, name: &str| {
            model
                .frame_id(name)
                .ok_or_else(|| cross(key, format!("frame '{name}' is not a link of {}", urdf_path.display())))
        };
        let base = frame("robot.base_link", &file.robot.base_link)?;
        if model.frames[base].parent_joint != 1 {
            return Err(cross("robot.base_link", format!("'{}' is not the URDF's root link", file.robot.base_link)));
        }
        let imu_frame = frame("robot.imu_frame", &file.robot.imu_frame)?;

        let mut contacts = Vec::new();
        for (i, c) in file.contacts.iter().enumerate() {
            let key = format!("contacts[{i}]");
            if c.crown_radius.is_some() && c.kind != ContactKindSpec::Wheel {
                return Err(cross(&format!("{key}.crown_radius"), "only a wheel contact takes a crown_radius".into()));
            }
            let geometry = match (c.kind, c.radius, c.axis) {
                (ContactKindSpec::Point, None, None) => ContactGeometry::Point,
                (ContactKindSpec::Point, _, _) => {
                    return Err(cross(&format!("{key}.radius"), "a point contact takes no radius or axis".into()));
                }
                (ContactKindSpec::Ball, Some(r), None) if r > 0.0 && r.is_finite() => {
                    ContactGeometry::Ball { radius: r }
                }
                (ContactKindSpec::Ball, _, _) => {
                    return Err(cross(
                        &format!("{key}.radius"),
                        "a ball contact needs radius > 0 and takes no axis".into(),
                    ));
                }
                (ContactKindSpec::Wheel, Some(r), Some(a)) if r > 0.0 && Vector3::from(a).norm() > 1e-9 => {
                    let crown_radius = c.crown_radius.unwrap_or(0.0);
                    if !(0.0..=r).contains(&crown_radius) {
                        return Err(cross(
                            &format!("{key}.crown_radius"),
                            format!("need 0 ≤ crown_radius ≤ radius (got {crown_radius} > {r})"),
                        ));
                    }
                    ContactGeometry::Wheel { radius: r, axis: Vector3::from(a).normalize(), crown_radius }
                }
                (ContactKindSpec::Wheel, _, _) => {
                    return Err(cross(
                        &format!("{key}.radius"),
                        "a wheel contact needs radius > 0 and a non-zero axis".into(),
                    ));
                }
            };
            contacts.push(Contact { name: c.name.clone(), frame: frame(&format!("{key}.frame"), &c.frame)?, geometry });
        }

        let names: Vec<&str> = model.actuated_joint_names().collect();
        let mut joints = Vec::with_capacity(names.len());
        for name in &names {
            let spec = file
                .joints
                .get(*name)
                .ok_or_else(|| cross("joints", format!("no [joints.{name}] table for URDF joint '{name}'")))?;
            let limits = model.joints[model.joint_id(name).expect("listed")].limits;
            if spec.torque_limit <= 0.0 || spec.velocity_limit <= 0.0 || spec.kp < 0.0 || spec.kd < 0.0 {
                return Err(cross(&format!("joints.{name}"), "limits must be > 0 and gains ≥ 0".into()));
            }
            if limits.effort.is_finite() && (limits.effort - spec.torque_limit).abs() > 1e-9 {
                return Err(cross(
                    &format!("joints.{name}.torque_limit"),
                    format!("{} differs from the URDF effort limit {}", spec.torque_limit, limits.effort),
                ));
            }
            joints.push(*spec);
        }
        if let Some(extra) = file.joints.keys().find(|k| !names.contains(&k.as_str())) {
            return Err(cross(&format!("joints.{extra}"), format!("'{extra}' is not an actuated joint of the URDF")));
        }

        let mut standing_q = crate::algorithms::neutral(&model);
        standing_q[2] = file.standing.base_height;
        for (name, value) in &file.standing.joints {
            let id = model.joint_id(name).filter(|&id| id > 1).ok_or_else(|| {
                cross(&format!("standing.joints.{name}"), format!("'{name}' is not an actuated joint"))
            })?;
            standing_q[model.joints[id].idx_q] = *value;
        }
        if let Some(missing) = names.iter().find(|n| !file.standing.joints.contains_key(**n)) {
            return Err(cross("standing.joints", format!("no standing angle for joint '{missing}'")));
        }

        Ok(Robot {
            name: file.robot.name,
            scene_path: dir.join(&file.robot.scene),
            dir,
            urdf_path,
            model,
            base_frame: base,
            imu_frame,
            contacts,
            standing_q,
            joints,
        })
    }
}
