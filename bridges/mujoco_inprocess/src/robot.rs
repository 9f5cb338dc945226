//! A robot folder read as the Python bridge reads it (`stride_mujoco/robot.py`):
//! `scene.xml`, an optional `robot.toml` (name; optional scene/urdf file names;
//! `[[contacts]]`), an optional URDF giving the joint order.

use crate::Error;
use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};

/// What the bridge needs from a robot folder.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotFolder {
    pub name: String,
    pub folder: PathBuf,
    pub scene: PathBuf,
    /// The schema's joint order: the URDF's tree order, or None to take MuJoCo's
    /// hinge/slide joints in model order (no URDF in the folder).
    pub joint_names: Option<Vec<String>>,
    /// `[[contacts]]`: (name, frame = a site or body of the scene). Empty: the
    /// scene's touch sensors are the contacts.
    pub contacts: Vec<(String, String)>,
}

fn find_str<'a>(t: &'a toml::Table, paths: &[&str]) -> Option<&'a str> {
    paths.iter().find_map(|p| {
        let mut parts = p.split('.');
        let mut cur = t.get(parts.next()?)?;
        for k in parts {
            cur = cur.as_table()?.get(k)?;
        }
        cur.as_str()
    })
}

impl RobotFolder {
    /// `load_robot_spec(folder)`.
    pub fn load(folder: &Path) -> Result<RobotFolder, Error> {
        let bad = |msg: String| Error::Invalid(format!("{}: {msg}", folder.display()));
        let toml_path = folder.join("robot.toml");
        let table: toml::Table = if toml_path.is_file() {
            let text = std::fs::read_to_string(&toml_path).map_err(|e| bad(format!("robot.toml: {e}")))?;
            text.parse().map_err(|e| bad(format!("robot.toml: {e}")))?
        } else {
            toml::Table::new()
        };
        let scene =
            match find_str(&table, &["robot.scene", "mujoco.scene", "robot.mujoco.scene", "scene", "files.scene"]) {
                Some(s) => folder.join(s),
                None => folder.join("scene.xml"),
            };
        if !scene.is_file() {
            return Err(Error::Invalid(format!("{}: no MuJoCo scene in the robot folder", scene.display())));
        }
        let name = find_str(&table, &["name", "robot.name"])
            .map(str::to_owned)
            .unwrap_or_else(|| folder.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default());
        let urdf = folder.join(find_str(&table, &["urdf", "robot.urdf", "files.urdf"]).unwrap_or("robot.urdf"));
        let joint_names = if urdf.is_file() { Some(urdf_joint_order(&urdf)?) } else { None };
        let mut contacts = Vec::new();
        if let Some(list) = table.get("contacts").and_then(|c| c.as_array()) {
            for c in list {
                let t = c.as_table().ok_or_else(|| bad("robot.toml: [[contacts]] entries must be tables".into()))?;
                let s = |k: &str| t.get(k).and_then(|v| v.as_str()).filter(|s| !s.is_empty());
                let frame = s("frame")
                    .or(s("site"))
                    .or(s("body"))
                    .or(s("name"))
                    .ok_or_else(|| bad(format!("robot.toml contact {t}: no frame")))?;
                contacts.push((s("name").unwrap_or(frame).to_owned(), frame.to_owned()));
            }
        }
        Ok(RobotFolder { name, folder: folder.to_path_buf(), scene, joint_names, contacts })
    }
}

/// Movable joints of a URDF in tree order: depth first from the root link,
/// children in file order (pinocchio's order; `urdf_joint_order`).
pub fn urdf_joint_order(path: &Path) -> Result<Vec<String>, Error> {
    let robot = urdf_rs::read_file(path).map_err(|e| Error::Invalid(format!("{}: {e}", path.display())))?;
    let mut children: HashMap<&str, Vec<&urdf_rs::Joint>> = HashMap::new();
    let mut child_links = HashSet::new();
    for j in &robot.joints {
        children.entry(j.parent.link.as_str()).or_default().push(j);
        child_links.insert(j.child.link.as_str());
    }
    let roots: Vec<&str> = robot.links.iter().map(|l| l.name.as_str()).filter(|n| !child_links.contains(n)).collect();
    if roots.len() != 1 {
        return Err(Error::Invalid(format!("{}: expected one root link, found {roots:?}", path.display())));
    }
    fn visit(link: &str, children: &HashMap<&str, Vec<&urdf_rs::Joint>>, order: &mut Vec<String>) {
        for j in children.get(link).map(Vec::as_slice).unwrap_or(&[]) {
            use urdf_rs::JointType::*;
            if !matches!(j.joint_type, Fixed | Floating | Planar) {
                order.push(j.name.clone());
            }
            visit(&j.child.link, children, order);
        }
    }
    let mut order = Vec::new();
    visit(roots[0], &children, &mut order);
    Ok(order)
}
