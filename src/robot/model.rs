//! The robot model read from a URDF: its link tree, joints and every link's geometry as shells of
//! triangles in the link frame (metres).
//!
//! Supported: revolute, continuous, prismatic, fixed and mimic joints (`value = multiplier *
//! leader + offset`, chains of mimics too); box, cylinder, sphere, capsule and mesh geometry
//! (binary and ASCII STL, OBJ, with `scale`), several per link, each with its `origin`. Anything
//! else is an error naming the URDF and the link or joint.

use std::collections::{BTreeMap, HashMap, VecDeque};
use std::path::{Path, PathBuf};

use glam::DVec3;
use serde::Deserialize;

use super::joints::JointPositions;
use super::kinematics::{Motion, child_pose, pose_from_origin};
use super::mesh::{self, MeshReadError, RawMesh, Shell};
use super::posed::PosedRobot;
use crate::camera::Pose;
use crate::error::{Error, Result};

/// Which of a link's geometries make its body: URDF `<visual>` or `<collision>` elements.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GeometrySource {
    #[default]
    Visual,
    Collision,
}

/// How a URDF is read.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LoadOptions {
    pub geometry: GeometrySource,
    /// `package://NAME/rest` resolves to `packages[NAME]/rest`.
    pub packages: BTreeMap<String, PathBuf>,
}

/// The robot model as a rig file names it: `urdf` and the `packages` directories are relative to
/// the rig file's directory.
#[derive(Clone, Debug, PartialEq, Deserialize)]
pub struct RobotModelSpec {
    pub urdf: PathBuf,
    #[serde(default)]
    pub geometry: GeometrySource,
    #[serde(default)]
    pub packages: BTreeMap<String, PathBuf>,
}

impl RobotModelSpec {
    /// Loads the model, paths resolved against `base_dir` (the rig file's directory).
    pub fn load(&self, base_dir: &Path) -> Result<RobotModel> {
        let packages = self.packages.iter().map(|(k, v)| (k.clone(), base_dir.join(v))).collect();
        RobotModel::load(&base_dir.join(&self.urdf), &LoadOptions { geometry: self.geometry, packages })
    }
}

#[derive(Clone, Debug)]
struct Link {
    name: String,
    shells: Vec<Shell>,
}

#[derive(Clone, Debug)]
struct Joint {
    name: String,
    parent: usize,
    child: usize,
    /// `parent_from_joint`.
    origin: Pose,
    motion: Motion,
    /// Actuated joint (index into `joints`), multiplier and offset; chains resolved.
    mimic: Option<(usize, f64, f64)>,
}

/// A robot: its links, its joints in tree order (every parent before its children), and the
/// URDF it came from.
#[derive(Clone, Debug)]
pub struct RobotModel {
    name: String,
    path: PathBuf,
    links: Vec<Link>,
    root: usize,
    joints: Vec<Joint>,
}

impl RobotModel {
    /// Reads the URDF at `path`; relative mesh file names resolve against its directory.
    pub fn load(path: &Path, options: &LoadOptions) -> Result<RobotModel> {
        let text = std::fs::read_to_string(path).map_err(|source| Error::Io { path: path.to_path_buf(), source })?;
        RobotModel::parse(&text, path, options)
    }

    /// Reads URDF text; `path` names it in errors and its directory resolves relative mesh names.
    pub fn parse(urdf: &str, path: &Path, options: &LoadOptions) -> Result<RobotModel> {
        let err = |link: Option<&str>, joint: Option<&str>, message: String| Error::Robot {
            path: path.to_path_buf(),
            link: link.map(str::to_string),
            joint: joint.map(str::to_string),
            message,
        };
        let robot = urdf_rs::read_from_string(urdf).map_err(|e| match unknown_joint_type(urdf) {
            Some((joint, kind)) => err(None, Some(&joint), format!("type `{kind}` is not a URDF joint type")),
            None => err(None, None, format!("not a valid URDF: {e}")),
        })?;

        let mut link_index = HashMap::new();
        for (i, l) in robot.links.iter().enumerate() {
            if link_index.insert(l.name.as_str(), i).is_some() {
                return Err(err(Some(&l.name), None, "defined twice".into()));
            }
        }
        if robot.links.is_empty() {
            return Err(err(None, None, "no links".into()));
        }
        let dir = path.parent().unwrap_or(Path::new(""));
        let mut links = Vec::with_capacity(robot.links.len());
        for l in &robot.links {
            let geometries: Vec<(&urdf_rs::Pose, &urdf_rs::Geometry)> = match options.geometry {
                GeometrySource::Visual => l.visual.iter().map(|v| (&v.origin, &v.geometry)).collect(),
                GeometrySource::Collision => l.collision.iter().map(|c| (&c.origin, &c.geometry)).collect(),
            };
            let mut shells = Vec::new();
            for (origin, geometry) in geometries {
                let origin = checked_origin(origin).map_err(|m| err(Some(&l.name), None, m))?;
                let raw = geometry_mesh(geometry, dir, &options.packages).map_err(|m| err(Some(&l.name), None, m))?;
                let placed = raw.map(|v| origin.transform_point(v));
                if let Some(far) = placed.vertices.iter().map(|v| v.abs().max_element()).find(|d| !(*d <= MAX_EXTENT_M))
                {
                    let message = format!("geometry reaches {far:.3e} m from the link frame, {}", beyond_extent());
                    return Err(err(Some(&l.name), None, message));
                }
                shells.extend(mesh::shells(&placed));
            }
            links.push(Link { name: l.name.clone(), shells });
        }

        // The tree: joint names unique, parent and child links exist, one parent per link.
        let mut joint_index = HashMap::new();
        let mut parent_joint: Vec<Option<usize>> = vec![None; links.len()];
        let mut joints = Vec::with_capacity(robot.joints.len());
        for (j, u) in robot.joints.iter().enumerate() {
            let jerr = |m: String| err(None, Some(&u.name), m);
            if joint_index.insert(u.name.as_str(), j).is_some() {
                return Err(jerr("defined twice".into()));
            }
            let find = |role: &str, name: &str| {
                link_index
                    .get(name)
                    .copied()
                    .ok_or_else(|| jerr(format!("{role} link `{name}` is not a link of the URDF")))
            };
            let (parent, child) = (find("parent", &u.parent.link)?, find("child", &u.child.link)?);
            if let Some(other) = parent_joint[child] {
                return Err(jerr(format!(
                    "link `{}` is already the child of joint `{}`: a URDF is a tree",
                    u.child.link, robot.joints[other].name
                )));
            }
            parent_joint[child] = Some(j);
            let origin = checked_origin(&u.origin).map_err(&jerr)?;
            let far = origin.translation.abs().max_element();
            if !(far <= MAX_EXTENT_M) {
                return Err(jerr(format!("origin lies {far:.3e} m from the parent link's frame, {}", beyond_extent())));
            }
            let motion = match u.joint_type {
                urdf_rs::JointType::Fixed => Motion::Fixed,
                urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => {
                    Motion::Rotation(unit_axis(u).map_err(&jerr)?)
                }
                urdf_rs::JointType::Prismatic => Motion::Translation(unit_axis(u).map_err(&jerr)?),
                ref other => {
                    let kind = format!("{other:?}").to_lowercase();
                    return Err(jerr(format!(
                        "type `{kind}` is not supported (revolute, continuous, prismatic, fixed and mimic joints are)"
                    )));
                }
            };
            joints.push(Joint { name: u.name.clone(), parent, child, origin, motion, mimic: None });
        }
        let roots: Vec<usize> = (0..links.len()).filter(|&l| parent_joint[l].is_none()).collect();
        let root = match roots[..] {
            [root] => root,
            [] => return Err(err(None, None, "every link is some joint's child: the joints form a cycle".into())),
            _ => {
                let names: Vec<&str> = roots.iter().map(|&l| links[l].name.as_str()).collect();
                return Err(err(
                    None,
                    None,
                    format!("{} root links ({}): a URDF is one tree", names.len(), names.join(", ")),
                ));
            }
        };

        // Tree order from the root; a link not reached sits on a cycle.
        let mut children: Vec<Vec<usize>> = vec![Vec::new(); links.len()];
        for (j, joint) in joints.iter().enumerate() {
            children[joint.parent].push(j);
        }
        let mut order = Vec::with_capacity(joints.len());
        let mut queue = VecDeque::from([root]);
        while let Some(l) = queue.pop_front() {
            for &j in &children[l] {
                order.push(j);
                queue.push_back(joints[j].child);
            }
        }
        if order.len() < joints.len() {
            let lost = (0..joints.len()).find(|j| !order.contains(j)).expect("a joint not reached");
            return Err(err(
                Some(&links[joints[lost].child].name),
                Some(&joints[lost].name),
                "not reachable from the root link: the joints form a cycle".into(),
            ));
        }

        // Mimics, resolved to the actuated joint at the end of their chain.
        for j in 0..joints.len() {
            let Some(m) = &robot.joints[j].mimic else { continue };
            if joints[j].motion == Motion::Fixed {
                continue;
            }
            let (mut leader, mut multiplier, mut offset) = (j, 1.0, 0.0);
            let mut mimic = m;
            for step in 0.. {
                let jerr = |msg: String| err(None, Some(&joints[j].name), msg);
                let next = *joint_index
                    .get(mimic.joint.as_str())
                    .ok_or_else(|| jerr(format!("mimics `{}`, which is not a joint of the URDF", mimic.joint)))?;
                let (m, o) = (mimic.multiplier.unwrap_or(1.0), mimic.offset.unwrap_or(0.0));
                if !m.is_finite() || !o.is_finite() {
                    return Err(jerr("mimic multiplier and offset must be finite".into()));
                }
                // value(j) = multiplier * (m * value(next) + o) + offset
                (offset, multiplier, leader) = (multiplier * o + offset, multiplier * m, next);
                if joints[leader].motion == Motion::Fixed {
                    return Err(jerr(format!("mimics `{}`, a fixed joint", joints[leader].name)));
                }
                if step > joints.len() {
                    return Err(jerr("its mimic chain is a cycle".into()));
                }
                match &robot.joints[leader].mimic {
                    Some(next_mimic) => mimic = next_mimic,
                    None => break,
                }
            }
            joints[j].mimic = Some((leader, multiplier, offset));
        }

        let mut new_index = vec![0; joints.len()];
        for (new, &old) in order.iter().enumerate() {
            new_index[old] = new;
        }
        let mut sorted: Vec<Joint> = order.iter().map(|&j| joints[j].clone()).collect();
        for j in &mut sorted {
            if let Some((leader, _, _)) = &mut j.mimic {
                *leader = new_index[*leader];
            }
        }
        Ok(RobotModel { name: robot.name, path: path.to_path_buf(), links, root, joints: sorted })
    }

    /// The `name` attribute of the URDF's `<robot>`.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The URDF file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    pub fn link_names(&self) -> impl Iterator<Item = &str> {
        self.links.iter().map(|l| l.name.as_str())
    }

    pub fn root_link(&self) -> &str {
        &self.links[self.root].name
    }

    /// Every joint, in tree order.
    pub fn joint_names(&self) -> impl Iterator<Item = &str> {
        self.joints.iter().map(|j| j.name.as_str())
    }

    /// The joints that need a position: revolute, continuous and prismatic ones that mimic none.
    pub fn actuated_joints(&self) -> impl Iterator<Item = &str> {
        self.joints.iter().filter(|j| j.motion != Motion::Fixed && j.mimic.is_none()).map(|j| j.name.as_str())
    }

    /// Triangles over all links.
    pub fn triangle_count(&self) -> usize {
        self.links.iter().flat_map(|l| &l.shells).map(|s| s.triangles.len()).sum()
    }

    /// A link's shells in the link frame.
    pub fn link_shells(&self, link: &str) -> Option<&[Shell]> {
        self.links.iter().find(|l| l.name == link).map(|l| l.shells.as_slice())
    }

    /// Every link's pose and the robot's triangles in the world frame. Each actuated joint needs
    /// a finite position; a position for a name that is no joint of the model is an error, and
    /// positions for fixed and mimic joints are accepted and ignored (the URDF decides them).
    /// Joint limits are not checked.
    pub fn pose(&self, world_from_base: &Pose, joints: &JointPositions) -> Result<PosedRobot> {
        for (name, _) in joints.iter() {
            if !self.joints.iter().any(|j| j.name == name) {
                return Err(joints.error(&self.path, name, format!("not a joint of robot `{}`", self.name)));
            }
        }
        let mut q = vec![0.0; self.joints.len()];
        for (i, j) in self.joints.iter().enumerate() {
            if j.motion == Motion::Fixed || j.mimic.is_some() {
                continue;
            }
            q[i] = joints.get(&j.name).ok_or_else(|| joints.error(&self.path, &j.name, "no position given".into()))?;
            if !q[i].is_finite() {
                return Err(joints.error(&self.path, &j.name, format!("position must be finite, got {}", q[i])));
            }
        }
        let mut world_from_link = vec![Pose::IDENTITY; self.links.len()];
        world_from_link[self.root] = *world_from_base;
        for (i, j) in self.joints.iter().enumerate() {
            let value = match j.mimic {
                Some((leader, m, o)) => m * q[leader] + o,
                None => q[i],
            };
            world_from_link[j.child] = child_pose(&world_from_link[j.parent], &j.origin, &j.motion, value);
        }
        let links = self.links.iter().zip(&world_from_link).map(|(l, p)| (l.name.as_str(), *p, l.shells.as_slice()));
        Ok(PosedRobot::new(links))
    }
}

/// The farthest a link's geometry may reach from its link frame, and a joint's origin lie from
/// its parent link's frame (metres, per coordinate). The body is rendered in single precision
/// (`f32`), which overflows past 3.4e38 and keeps about 6 cm at this distance: farther, the
/// body would be lost or wrong, so the model is refused.
pub const MAX_EXTENT_M: f64 = 1.0e6;

fn beyond_extent() -> String {
    format!("farther than {MAX_EXTENT_M:.0e} m: the robot's body is rendered in single precision (f32)")
}

fn checked_origin(o: &urdf_rs::Pose) -> Result<Pose, String> {
    if o.xyz.iter().chain(o.rpy.iter()).any(|v| !v.is_finite()) {
        return Err(format!("origin must be finite, got xyz {:?} rpy {:?}", o.xyz.0, o.rpy.0));
    }
    Ok(pose_from_origin(o.xyz.0, o.rpy.0))
}

fn unit_axis(j: &urdf_rs::Joint) -> Result<DVec3, String> {
    let axis = DVec3::from_array(j.axis.xyz.0);
    let length = axis.length();
    if !(length.is_finite() && length > 1e-12) {
        return Err(format!("axis must be a finite non-zero vector, got {:?}", j.axis.xyz.0));
    }
    Ok(axis / length)
}

/// A geometry element as triangles in its own frame (before its origin), scale applied.
fn geometry_mesh(g: &urdf_rs::Geometry, dir: &Path, packages: &BTreeMap<String, PathBuf>) -> Result<RawMesh, String> {
    let non_negative = |what: &str, v: f64| {
        if v.is_finite() && v >= 0.0 { Ok(v) } else { Err(format!("{what} must be finite and >= 0 m, got {v}")) }
    };
    // A zero-sized primitive encloses nothing: no triangles.
    Ok(match g {
        urdf_rs::Geometry::Box { size } => {
            let s = DVec3::new(
                non_negative("box size", size[0])?,
                non_negative("box size", size[1])?,
                non_negative("box size", size[2])?,
            );
            if s.min_element() == 0.0 { RawMesh::default() } else { mesh::box_mesh(s) }
        }
        urdf_rs::Geometry::Cylinder { radius, length } => {
            let (r, l) = (non_negative("cylinder radius", *radius)?, non_negative("cylinder length", *length)?);
            if r == 0.0 || l == 0.0 { RawMesh::default() } else { mesh::cylinder_mesh(r, l) }
        }
        urdf_rs::Geometry::Capsule { radius, length } => {
            let (r, l) = (non_negative("capsule radius", *radius)?, non_negative("capsule length", *length)?);
            if r == 0.0 {
                RawMesh::default()
            } else {
                // The union of a cylinder and two spheres: three shells, overlapping.
                let mut m = if l > 0.0 { mesh::cylinder_mesh(r, l) } else { RawMesh::default() };
                for z in [-l / 2.0, l / 2.0] {
                    let s = mesh::sphere_mesh(r).map(|v| v + DVec3::Z * z);
                    let base = m.vertices.len() as u32;
                    m.vertices.extend(s.vertices);
                    m.triangles.extend(s.triangles.iter().map(|t| t.map(|i| i + base)));
                }
                m
            }
        }
        urdf_rs::Geometry::Sphere { radius } => {
            let r = non_negative("sphere radius", *radius)?;
            if r == 0.0 { RawMesh::default() } else { mesh::sphere_mesh(r) }
        }
        urdf_rs::Geometry::Mesh { filename, scale } => {
            let file = resolve_mesh_path(filename, dir, packages)?;
            let scale = DVec3::from_array(scale.map_or([1.0; 3], |s| s.0));
            if !scale.is_finite() || scale.to_array().contains(&0.0) {
                return Err(format!("mesh `{filename}`: scale must be finite and non-zero, got {scale}"));
            }
            let raw = mesh::read_mesh_file(&file).map_err(|e| {
                let f = file.display();
                match e {
                    MeshReadError::Format(ext) if ext == "dae" => format!(
                        "mesh {f}: COLLADA (.dae) meshes are not read (STL and OBJ are); \
                         convert it, or use the collision geometry if that is STL or OBJ"
                    ),
                    MeshReadError::Format(ext) => {
                        format!("mesh {f}: format `{ext}` is not read (binary or ASCII STL and OBJ are)")
                    }
                    MeshReadError::Unreadable(m) => format!("mesh {f}: {m}"),
                    MeshReadError::Empty => format!("mesh {f}: no triangles"),
                }
            })?;
            raw.map(|v| v * scale)
        }
    })
}

/// `package://NAME/rest` through `packages`, `file://` paths, plain names relative to `dir`.
fn resolve_mesh_path(filename: &str, dir: &Path, packages: &BTreeMap<String, PathBuf>) -> Result<PathBuf, String> {
    if let Some(rest) = filename.strip_prefix("package://") {
        let (package, relative) = rest.split_once('/').unwrap_or((rest, ""));
        let root = packages.get(package).ok_or_else(|| {
            let known: Vec<&str> = packages.keys().map(String::as_str).collect();
            format!(
                "mesh `{filename}`: package `{package}` is not in the robot's `packages` table (it has: {})",
                if known.is_empty() { "none".to_string() } else { known.join(", ") }
            )
        })?;
        return Ok(root.join(relative));
    }
    let path = Path::new(filename.strip_prefix("file://").unwrap_or(filename));
    Ok(if path.is_absolute() { path.to_path_buf() } else { dir.join(path) })
}

/// The first `<joint name=.. type=..>` whose type is none URDF knows, when urdf-rs refused the
/// file (its message does not name the joint). Joints without a `type` (a transmission's) are
/// skipped.
fn unknown_joint_type(urdf: &str) -> Option<(String, String)> {
    const KNOWN: [&str; 7] = ["revolute", "continuous", "prismatic", "fixed", "floating", "planar", "spherical"];
    let mut rest = urdf;
    while let Some(start) = rest.find("<joint") {
        let tag = &rest[start + 6..];
        let end = tag.find('>').unwrap_or(tag.len());
        let (attrs, next) = tag.split_at(end);
        rest = next;
        if !attrs.starts_with(char::is_whitespace) {
            continue;
        }
        let (Some(kind), name) = (attribute(attrs, "type"), attribute(attrs, "name")) else { continue };
        if !KNOWN.contains(&kind) {
            return Some((name.unwrap_or("?").to_string(), kind.to_string()));
        }
    }
    None
}

/// The value of `name="..."` (or single quotes) in a tag's attribute text.
fn attribute<'a>(attrs: &'a str, name: &str) -> Option<&'a str> {
    let mut from = 0;
    while let Some(i) = attrs[from..].find(name) {
        let at = from + i;
        from = at + name.len();
        let before_ok = at == 0 || attrs[..at].ends_with(char::is_whitespace);
        let after = attrs[from..].trim_start();
        if !before_ok || !after.starts_with('=') {
            continue;
        }
        let value = after[1..].trim_start();
        let quote = value.chars().next()?;
        if quote != '"' && quote != '\'' {
            return None;
        }
        return value[1..].split(quote).next();
    }
    None
}
