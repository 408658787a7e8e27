#![allow(dead_code, reason = "each fuzz target uses one entry point")]

//! The loaders' entry points that the fuzz targets drive, shared with `tests/malformed.rs`
//! (included there by path), so that the kept corpus runs through exactly the same calls. Each
//! returns the loader's typed error, or checks what it accepted; a panic is the bug.

use std::path::Path;
use std::sync::OnceLock;

use depthgrid::Result;
use depthgrid::camera::{Camera, Intrinsics, Pose};
use depthgrid::frame::{DepthFormat, decode_depth};
use depthgrid::map::DepthGridMap;
use depthgrid::points::{Anchor, PointSet};
use depthgrid::query::parse_points_csv;
use depthgrid::rig::Rig;
use depthgrid::robot::mesh::{MeshReadError, read_mesh_bytes, shells};
use depthgrid::robot::{JointPositions, LoadOptions, RobotModel, parse_joints_csv, render_body};
use glam::{DMat3, DVec3};

/// The rig the map target reads maps for.
pub const FUZZ_RIG: &str = include_str!("../tests/data/fuzz-rig.toml");

/// The bytes as the text files are read (`std::fs::read_to_string`): invalid UTF-8 is an
/// `Error::Io` of kind `InvalidData`.
fn text<'a>(bytes: &'a [u8], path: &str) -> Result<&'a str> {
    std::str::from_utf8(bytes).map_err(|e| depthgrid::Error::Io {
        path: path.into(),
        source: std::io::Error::new(std::io::ErrorKind::InvalidData, e),
    })
}

/// `Rig::from_toml` on the bytes as text; an accepted rig must read back from its own `to_toml`
/// to the same rig.
pub fn rig(bytes: &[u8]) -> Result<()> {
    let rig = Rig::from_toml(text(bytes, "<fuzz rig>")?, Path::new("<fuzz rig>"))?;
    let again = Rig::from_toml(&rig.to_toml(), Path::new("<fuzz rig written back>"))
        .unwrap_or_else(|e| panic!("an accepted rig does not read back from its TOML: {e}"));
    assert!(again == rig, "an accepted rig reads back different from its TOML");
    Ok(())
}

/// The size the depth image target expects (the kept corpus's images are this size).
pub const IMAGE_SIZE: (u32, u32) = (4, 3);

/// A depth image decoded from memory as `format` (millimetre PNG units) for a camera of
/// [`IMAGE_SIZE`]; an accepted image has that size and one finite positive value or `0`
/// (invalid) per pixel.
pub fn depth_image(bytes: &[u8], format: DepthFormat) -> Result<()> {
    let image = decode_depth(bytes, format, 0.001, IMAGE_SIZE, Path::new("<fuzz image>"), "fuzz")?;
    assert_eq!((image.width, image.height), IMAGE_SIZE, "the size asked for");
    assert_eq!(image.metres.len(), image.width as usize * image.height as usize, "pixel count");
    assert!(image.metres.iter().all(|v| *v == 0.0 || (v.is_finite() && *v > 0.0)), "a pixel is neither valid nor 0");
    Ok(())
}

/// `parse_points_csv` on the bytes as text; accepted points are finite with `rho > 0`, ids unique.
pub fn points_csv(bytes: &[u8]) -> Result<()> {
    let points = parse_points_csv(text(bytes, "<fuzz points>")?, Path::new("<fuzz points>"))?;
    assert!(!points.is_empty());
    for (n, p) in points.iter().enumerate() {
        assert!(p.position.is_finite() && p.rho.is_finite() && p.rho > 0.0, "point {}", p.id);
        assert!(points[..n].iter().all(|o| o.id != p.id), "id {} twice", p.id);
    }
    Ok(())
}

fn fuzz_rig() -> &'static (Rig, Vec<u8>) {
    static RIG: OnceLock<(Rig, Vec<u8>)> = OnceLock::new();
    RIG.get_or_init(|| {
        let rig = Rig::from_toml(FUZZ_RIG, Path::new("tests/data/fuzz-rig.toml")).expect("the fuzz rig is valid");
        let map = DepthGridMap::build(&rig, &mut |_| {}).to_bytes();
        (rig, map)
    })
}

/// A valid map of [`FUZZ_RIG`] (a seed for the corpus).
pub fn valid_map() -> Vec<u8> {
    fuzz_rig().1.clone()
}

/// `DepthGridMap::from_bytes` for [`FUZZ_RIG`]: the bytes as they are, and after the valid
/// 20-byte header (magic, version, the rig's fingerprint), so that the fuzzer reaches the
/// tables without guessing the fingerprint. An accepted map writes back to the bytes it was
/// read from.
pub fn map(bytes: &[u8]) -> [Result<()>; 2] {
    let (rig, valid) = fuzz_rig();
    let read = |bytes: &[u8]| {
        let map = DepthGridMap::from_bytes(bytes, rig, Path::new("<fuzz map>"))?;
        assert!(map.to_bytes() == bytes, "an accepted map writes back different bytes");
        Ok(())
    };
    let mut headed = valid[..20].to_vec();
    headed.extend_from_slice(bytes);
    [read(bytes), read(&headed)]
}

/// The camera the robot targets render into: 16x12 pixels, pinhole, 2 m from the origin on the
/// x axis looking at it (as `scene::bundled::look_at` builds it, z up).
pub fn fuzz_camera() -> Camera {
    let (eye, z) = (DVec3::new(2.0, 0.0, 0.0), -DVec3::X);
    let x = z.cross(DVec3::Z).normalize();
    Camera {
        name: "fuzz".into(),
        intrinsics: Intrinsics { fx: 12.0, fy: 12.0, cx: 7.5, cy: 5.5, width: 16, height: 12 },
        depth_scale: 0.001,
        world_from_camera: Pose { rotation: DMat3::from_cols(x, z.cross(x), z), translation: eye },
    }
}

/// `RobotModel::parse` on the bytes as text, in a directory without mesh files (a mesh is then an
/// error naming it). An accepted model must pose with every actuated joint at 0, and its body
/// render into [`fuzz_camera`] with finite `0 <= entry <= exit` on every pixel.
pub fn urdf(bytes: &[u8]) -> Result<()> {
    let path = std::env::temp_dir().join("depthgrid-fuzz-no-meshes").join("robot.urdf");
    let model = RobotModel::parse(text(bytes, "<fuzz urdf>")?, &path, &LoadOptions::default())?;
    let zero: JointPositions = model.actuated_joints().map(|j| (j, 0.0)).collect();
    let posed = model
        .pose(&Pose::IDENTITY, &zero)
        .unwrap_or_else(|e| panic!("an accepted model does not pose at zero joint positions: {e}"));
    assert_eq!(posed.triangle_count(), model.triangle_count(), "triangles lost in the pose");
    assert_eq!(posed.link_names().len(), model.link_names().count(), "links lost in the pose");
    let body = render_body(&posed, &fuzz_camera());
    assert_eq!(body.entry().len(), 16 * 12, "pixel count");
    for (p, (entry, exit)) in body.entry().iter().zip(body.exit()).enumerate() {
        assert!(entry.is_finite() && exit.is_finite() && 0.0 <= *entry && entry <= exit, "pixel {p}: {entry}, {exit}");
    }
    Ok(())
}

/// `read_mesh_bytes` on the bytes as `ext` (`stl`: binary or ASCII, `obj`). An accepted mesh has
/// finite vertices and triangles that index them, and splits into shells that index their own
/// vertices, a closed one with a positive volume.
pub fn mesh(bytes: &[u8], ext: &str) -> std::result::Result<(), MeshReadError> {
    let raw = read_mesh_bytes(bytes, ext)?;
    assert!(!raw.triangles.is_empty(), "no triangles");
    assert!(raw.vertices.iter().all(|v| v.is_finite()), "a vertex is not finite");
    assert!(raw.triangles.iter().flatten().all(|&i| (i as usize) < raw.vertices.len()), "an index out of range");
    for shell in shells(&raw) {
        assert!(!shell.triangles.is_empty(), "a shell without triangles");
        assert!(shell.triangles.iter().flatten().all(|&i| (i as usize) < shell.vertices.len()), "shell index");
        if shell.closed {
            let origin = shell.vertices[0];
            let volume6: f64 = shell
                .triangles
                .iter()
                .map(|t| {
                    let [a, b, c] = t.map(|i| shell.vertices[i as usize] - origin);
                    a.dot(b.cross(c))
                })
                .sum();
            assert!(volume6 > 0.0, "a closed shell turned inward: {volume6}");
        }
    }
    Ok(())
}

/// `parse_joints_csv` on the bytes as text; accepted positions are finite, under non-empty
/// names as they were trimmed.
pub fn joints_csv(bytes: &[u8]) -> Result<()> {
    let joints = parse_joints_csv(text(bytes, "<fuzz joints>")?, Path::new("<fuzz joints>"))?;
    for (name, position) in joints.iter() {
        assert!(!name.is_empty() && name.trim() == name && !name.contains(','), "joint name `{name}`");
        assert!(position.is_finite(), "joint `{name}`: {position}");
        assert_eq!(joints.get(name), Some(position));
    }
    Ok(())
}

/// `PointSet::parse` on the bytes as text; accepted points are finite with `rho > 0`, `radius`
/// in `[0, rho)`, ids unique, and read back the same from their own `to_csv`; world points
/// resolve without a robot.
pub fn points(bytes: &[u8]) -> Result<()> {
    let set = PointSet::parse(text(bytes, "<fuzz points>")?, Path::new("<fuzz points>"))?;
    assert!(!set.points.is_empty());
    for (n, p) in set.points.iter().enumerate() {
        let v = match &p.anchor {
            Anchor::World(w) => *w,
            Anchor::Link { link, offset } => {
                assert!(!link.is_empty(), "point {}: an empty link", p.id);
                *offset
            }
        };
        assert!(v.is_finite() && p.rho.is_finite() && p.rho > 0.0, "point {}", p.id);
        assert!(p.radius.is_none_or(|r| 0.0 <= r && r < p.rho), "point {}: radius {:?}", p.id, p.radius);
        assert!(!p.id.is_empty() && set.points[..n].iter().all(|o| o.id != p.id), "id `{}`", p.id);
    }
    let again = PointSet::parse(&set.to_csv(), Path::new("<fuzz points written back>"))
        .unwrap_or_else(|e| panic!("accepted points do not read back from their CSV: {e}"));
    assert_eq!(again.points.len(), set.points.len());
    for (a, p) in again.points.iter().zip(&set.points) {
        assert!(
            (&a.id, &a.anchor, a.rho, a.radius) == (&p.id, &p.anchor, p.rho, p.radius),
            "point {} reads back different",
            p.id
        );
    }
    if !set.on_links() {
        let world = set.resolve(None).unwrap_or_else(|e| panic!("world points do not resolve: {e}"));
        assert_eq!(world.len(), set.points.len());
    }
    Ok(())
}
