//! A URDF robot as the scene's exact solids: each link's boxes, cylinders, spheres and capsules
//! at the link's pose, for the ray caster to render and for references to measure against.
//!
//! This reads the URDF itself (through `urdf-rs`) and places the exact shapes, independently of
//! the robot model's tessellated body ([`crate::robot`]), which must lie inside them.

use std::path::Path;

use glam::DVec3;

use crate::error::{Error, Result};
use crate::robot::kinematics::pose_from_origin;
use crate::robot::{GeometrySource, PosedRobot};

use super::primitive::{Capsule, Cuboid, Cylinder, Shape, Sphere};
use super::world::Primitive;

/// The robot's solids (`robot = true`) in the world, from the URDF text `urdf` (read from the file
/// `source`) and the link poses of `posed`. Mesh geometry is an error: the scene renders
/// primitives only.
pub fn robot_primitives(
    urdf: &str,
    source: &Path,
    geometry: GeometrySource,
    posed: &PosedRobot,
) -> Result<Vec<Primitive>> {
    let urdf_path = source;
    let err = |link: &str, message: String| Error::Robot {
        path: urdf_path.into(),
        link: Some(link.into()),
        joint: None,
        message,
    };
    let robot = urdf_rs::read_from_string(urdf).map_err(|e| Error::Robot {
        path: urdf_path.into(),
        link: None,
        joint: None,
        message: format!("not a valid URDF: {e}"),
    })?;
    let mut out = Vec::new();
    for link in &robot.links {
        let Some(world_from_link) = posed.link_pose(&link.name) else {
            return Err(err(&link.name, "not in the posed robot".into()));
        };
        let elements: Vec<(&urdf_rs::Pose, &urdf_rs::Geometry)> = match geometry {
            GeometrySource::Visual => link.visual.iter().map(|v| (&v.origin, &v.geometry)).collect(),
            GeometrySource::Collision => link.collision.iter().map(|c| (&c.origin, &c.geometry)).collect(),
        };
        for (origin, g) in elements {
            let world = world_from_link.compose(&pose_from_origin(origin.xyz.0, origin.rpy.0));
            let along_z = |half: f64| (world.transform_point(-DVec3::Z * half), world.transform_point(DVec3::Z * half));
            let shape: Shape = match g {
                urdf_rs::Geometry::Box { size } => Cuboid {
                    centre: world.translation,
                    half_extents: DVec3::from_array(size.0) / 2.0,
                    rotation: world.rotation,
                }
                .into(),
                urdf_rs::Geometry::Cylinder { radius, length } => {
                    let (a, b) = along_z(length / 2.0);
                    Cylinder { a, b, radius: *radius }.into()
                }
                urdf_rs::Geometry::Capsule { radius, length } => {
                    let (a, b) = along_z(length / 2.0);
                    Capsule { a, b, radius: *radius }.into()
                }
                urdf_rs::Geometry::Sphere { radius } => Sphere { centre: world.translation, radius: *radius }.into(),
                urdf_rs::Geometry::Mesh { filename, .. } => {
                    return Err(err(
                        &link.name,
                        format!("mesh `{filename}`: the scene renders boxes, cylinders, spheres and capsules only"),
                    ));
                }
            };
            out.push(Primitive::robot(shape));
        }
    }
    Ok(out)
}
