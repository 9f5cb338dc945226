//! Building a [`Model`] from a URDF with urdf-rs: a free-flyer on the root
//! link, revolute / continuous / prismatic joints, fixed joints merged.
//! Meshes are never opened: dynamics need only inertias.

use super::{Frame, Joint, JointKind, JointLimits, Model};
use crate::spatial::{Inertia, Se3};
use nalgebra::{Matrix3, Vector3};
use std::collections::HashMap;
use std::path::Path;

/// Why a URDF could not become a model.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    #[error("cannot read URDF {path}: {source}")]
    Read { path: String, source: std::io::Error },
    #[error("malformed URDF: {0}")]
    Parse(String),
    #[error("unsupported joint kind '{kind}' for joint '{joint}' (supported: revolute, continuous, prismatic, fixed)")]
    UnsupportedJoint { joint: String, kind: String },
    #[error("URDF has {0} root links ({1}); a robot needs exactly one")]
    Roots(usize, String),
    #[error("joint '{joint}' names link '{link}', which the URDF does not define")]
    UnknownLink { joint: String, link: String },
    #[error("link '{link}' has an invalid inertia: {why}")]
    BadInertia { link: String, why: String },
    #[error("joint '{0}' has a zero axis")]
    ZeroAxis(String),
    #[error("the URDF's links weigh nothing: a floating-base model needs mass")]
    Massless,
}

/// Reads and builds a model from a URDF file.
pub fn build_model_from_urdf_file(path: &Path) -> Result<Model, ModelError> {
    let text = std::fs::read_to_string(path)
        .map_err(|source| ModelError::Read { path: path.display().to_string(), source })?;
    build_model_from_urdf_str(&text)
}

/// Builds a model from URDF text.
pub fn build_model_from_urdf_str(text: &str) -> Result<Model, ModelError> {
    let robot = urdf_rs::read_from_string(text).map_err(|e| ModelError::Parse(e.to_string()))?;
    Builder::new(&robot)?.build()
}

struct Builder<'a> {
    links: HashMap<&'a str, &'a urdf_rs::Link>,
    children: HashMap<&'a str, Vec<&'a urdf_rs::Joint>>,
    root: &'a str,
    model: Model,
}

impl<'a> Builder<'a> {
    fn new(robot: &'a urdf_rs::Robot) -> Result<Self, ModelError> {
        let links: HashMap<&str, &urdf_rs::Link> = robot.links.iter().map(|l| (l.name.as_str(), l)).collect();
        let mut children: HashMap<&str, Vec<&urdf_rs::Joint>> = HashMap::new();
        for j in &robot.joints {
            for link in [&j.parent.link, &j.child.link] {
                if !links.contains_key(link.as_str()) {
                    return Err(ModelError::UnknownLink { joint: j.name.clone(), link: link.clone() });
                }
            }
            children.entry(j.parent.link.as_str()).or_default().push(j);
        }
        // urdfdom (and so pinocchio) visits a link's child joints in name order.
        for list in children.values_mut() {
            list.sort_by(|a, b| a.name.cmp(&b.name));
        }
        let roots: Vec<&str> = robot
            .links
            .iter()
            .map(|l| l.name.as_str())
            .filter(|l| !robot.joints.iter().any(|j| j.child.link == *l))
            .collect();
        if roots.len() != 1 {
            return Err(ModelError::Roots(roots.len(), roots.join(", ")));
        }
        let universe = Joint::new(
            "universe".into(),
            JointKind::Universe,
            0,
            Se3::identity(),
            Vector3::zeros(),
            0,
            0,
            JointLimits::NONE,
        );
        let model = Model {
            name: robot.name.clone(),
            joints: vec![universe],
            inertias: vec![Inertia::zero()],
            frames: Vec::new(),
            supports: vec![Vec::new()],
            subtree_end: Vec::new(),
            nq: 0,
            nv: 0,
            gravity: Vector3::new(0.0, 0.0, -9.81),
        };
        Ok(Self { links, children, root: roots[0], model })
    }

    fn build(mut self) -> Result<Model, ModelError> {
        let root = self.add_joint(
            "root_joint".into(),
            JointKind::FreeFlyer,
            0,
            Se3::identity(),
            Vector3::zeros(),
            JointLimits::NONE,
        );
        self.visit(self.root, root, Se3::identity())?;
        let n = self.model.joints.len();
        // Depth-first order: a subtree is a contiguous range of joint indices.
        let mut subtree_end = vec![n; n];
        for i in (1..n).rev() {
            let end = (i + 1..n).find(|&k| !self.model.supports[k].contains(&i)).unwrap_or(n);
            subtree_end[i] = end;
        }
        self.model.subtree_end = subtree_end;
        if self.model.total_mass() <= 0.0 {
            return Err(ModelError::Massless);
        }
        Ok(self.model)
    }

    fn add_joint(
        &mut self,
        name: String,
        kind: JointKind,
        parent: usize,
        placement: Se3,
        axis: Vector3<f64>,
        limits: JointLimits,
    ) -> usize {
        let m = &mut self.model;
        let id = m.joints.len();
        m.joints.push(Joint::new(name, kind, parent, placement, axis, m.nq, m.nv, limits));
        m.nq += kind.nq();
        m.nv += kind.nv();
        m.inertias.push(Inertia::zero());
        let mut support = m.supports[parent].clone();
        support.push(id);
        m.supports.push(support);
        id
    }

    /// Adds `link` (placed at `placement` in joint `joint`'s frame) and,
    /// recursively, everything below it.
    fn visit(&mut self, link_name: &'a str, joint: usize, placement: Se3) -> Result<(), ModelError> {
        let link = self.links[link_name];
        let inertia = link_inertia(link)?.transformed(&placement);
        self.model.inertias[joint] = self.model.inertias[joint].merged(&inertia);
        self.model.frames.push(Frame { name: link_name.to_string(), parent_joint: joint, placement });
        let children = self.children.get(link_name).cloned().unwrap_or_default();
        for j in children {
            let origin = placement.compose(&Se3::from_xyz_rpy(j.origin.xyz.0, j.origin.rpy.0));
            let kind = match j.joint_type {
                urdf_rs::JointType::Fixed => {
                    self.visit(&j.child.link, joint, origin)?;
                    continue;
                }
                urdf_rs::JointType::Revolute => JointKind::Revolute,
                urdf_rs::JointType::Continuous => JointKind::RevoluteUnbounded,
                urdf_rs::JointType::Prismatic => JointKind::Prismatic,
                ref other => {
                    return Err(ModelError::UnsupportedJoint {
                        joint: j.name.clone(),
                        kind: format!("{other:?}").to_lowercase(),
                    });
                }
            };
            let axis = Vector3::from(j.axis.xyz.0);
            let norm = axis.norm();
            if !(norm > 1e-12 && norm.is_finite()) {
                return Err(ModelError::ZeroAxis(j.name.clone()));
            }
            let l = &j.limit;
            let limits = match kind {
                JointKind::RevoluteUnbounded => JointLimits {
                    lower: f64::NEG_INFINITY,
                    upper: f64::INFINITY,
                    effort: positive_or_inf(l.effort),
                    velocity: positive_or_inf(l.velocity),
                },
                _ => JointLimits {
                    lower: l.lower,
                    upper: l.upper,
                    effort: positive_or_inf(l.effort),
                    velocity: positive_or_inf(l.velocity),
                },
            };
            let id = self.add_joint(j.name.clone(), kind, joint, origin, axis / norm, limits);
            self.visit(&j.child.link, id, Se3::identity())?;
        }
        Ok(())
    }
}

/// URDF writes "no limit" as 0 in many files; stride reads it as infinite.
fn positive_or_inf(x: f64) -> f64 {
    if x > 0.0 { x } else { f64::INFINITY }
}

/// The link's inertia in the link frame, checked for physical validity.
fn link_inertia(link: &urdf_rs::Link) -> Result<Inertia, ModelError> {
    let i = &link.inertial;
    let bad = |why: String| ModelError::BadInertia { link: link.name.clone(), why };
    let m = i.mass.value;
    if !(m.is_finite() && m >= 0.0) {
        return Err(bad(format!("mass {m} is not a finite non-negative number")));
    }
    let t = &i.inertia;
    let local = Matrix3::new(t.ixx, t.ixy, t.ixz, t.ixy, t.iyy, t.iyz, t.ixz, t.iyz, t.izz);
    if local.iter().any(|x| !x.is_finite()) {
        return Err(bad("inertia tensor has a non-finite entry".into()));
    }
    if m > 0.0 && local.symmetric_eigenvalues().iter().any(|&e| e < -1e-12 * local.norm().max(1.0)) {
        return Err(bad("inertia tensor is not positive semi-definite".into()));
    }
    let frame = Se3::from_xyz_rpy(i.origin.xyz.0, i.origin.rpy.0);
    Ok(Inertia { mass: m, lever: Vector3::zeros(), inertia: local }.transformed(&frame))
}
