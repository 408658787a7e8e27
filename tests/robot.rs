//! The robot model from its URDF and its body along every camera ray, against references that
//! share no code with them: poses computed by hand, the exact solids (a box's slabs, a sphere's
//! quadratic) and a brute-force ray caster (Moller-Trumbore in f64 against every triangle, all
//! hits sorted, its own stretch rule).
//!
//! Tolerances. Rasterizer and ray caster read the same f32 world triangles and both compute in
//! f64, so they agree to rounding: depths within 1e-6 m (the f32 output's step at 4 m is 4.8e-7
//! m). They may differ only on pixels whose ray passes within a hair of a triangle edge (a hit's
//! barycentric coordinate within 1e-7 of 0, well under 1e-4 px at these triangle sizes): there
//! the rasterizer's tie rule gives the pixel to exactly one of the edge's triangles and the ray
//! caster may give it to both or neither. Such pixels are counted and must stay rare. Against the
//! true primitives, a tessellated sphere lies between the true sphere and the one of radius
//! `r - TESSELLATION_ERROR_M`, so its entry and exit lie between those two spheres'.

use std::f64::consts::{FRAC_PI_2, PI};
use std::path::{Path, PathBuf};

use depthgrid::Error;
use depthgrid::camera::{Camera, Intrinsics, Pose};
use depthgrid::robot::body::{NEAR_M, TOUCH_M};
use depthgrid::robot::mesh::TESSELLATION_ERROR_M;
use depthgrid::robot::synthetic::{arm_urdf, random_arm_joints, write_mesh_arm};
use depthgrid::robot::{
    BodyImage, BodyRenderer, GeometrySource, JointPositions, LoadOptions, PosedRobot, RobotModel, RobotModelSpec,
    load_joints_csv, render_bodies, render_body, render_body_with_threads,
};
use depthgrid::scene::bundled::look_at;
use depthgrid::scene::rng::SplitMix64;
use glam::{DMat3, DVec3};

fn data() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/robot")
}

/// A URDF text read as if it were `tests/data/robot/test.urdf`.
fn parse(urdf: &str) -> Result<RobotModel, Error> {
    RobotModel::parse(urdf, &data().join("test.urdf"), &LoadOptions::default())
}

fn model(urdf: &str) -> RobotModel {
    parse(urdf).unwrap_or_else(|e| panic!("{e}"))
}

fn robot(links: &str) -> String {
    format!(r#"<?xml version="1.0"?><robot name="test">{links}</robot>"#)
}

fn none() -> JointPositions {
    JointPositions::new()
}

fn translation(x: f64, y: f64, z: f64) -> Pose {
    Pose { rotation: DMat3::IDENTITY, translation: DVec3::new(x, y, z) }
}

fn camera(width: u32, height: u32, f: f64, eye: DVec3, target: DVec3) -> Camera {
    Camera {
        name: "test".into(),
        intrinsics: Intrinsics {
            fx: f,
            fy: f,
            cx: (width as f64 - 1.0) / 2.0,
            cy: (height as f64 - 1.0) / 2.0,
            width,
            height,
        },
        depth_scale: 0.001,
        world_from_camera: look_at(eye, target),
    }
}

fn assert_close(a: DVec3, b: DVec3, what: &str) {
    assert!((a - b).length() < 1e-12, "{what}: {a} against {b}");
}

// ---------------------------------------------------------------- forward kinematics

/// URDF's rpy as the closed-form matrix (fixed axes x, y, z).
fn rpy_matrix(r: f64, p: f64, y: f64) -> DMat3 {
    let (sr, cr, sp, cp, sy, cy) = (r.sin(), r.cos(), p.sin(), p.cos(), y.sin(), y.cos());
    DMat3::from_cols(
        DVec3::new(cy * cp, sy * cp, -sp),
        DVec3::new(cy * sp * sr - sy * cr, sy * sp * sr + cy * cr, cp * sr),
        DVec3::new(cy * sp * cr + sy * sr, sy * sp * cr - cy * sr, cp * cr),
    )
}

const CHAIN: &str = r#"
<link name="base"/><link name="l1"/><link name="l2"/><link name="l3"/><link name="l4"/>
<joint name="a" type="revolute"><parent link="base"/><child link="l1"/><origin xyz="0 0 0.5"/><axis xyz="0 0 1"/>
  <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
<joint name="b" type="continuous"><parent link="l1"/><child link="l2"/><origin xyz="0.3 0 0"/><axis xyz="0 2 0"/></joint>
<joint name="c" type="prismatic"><parent link="l2"/><child link="l3"/><origin xyz="0.2 0 0"/><axis xyz="1 0 0"/>
  <limit lower="0" upper="1" effort="1" velocity="1"/></joint>
<joint name="d" type="revolute"><parent link="l3"/><child link="l4"/><axis xyz="0 0 1"/>
  <limit lower="-9" upper="9" effort="1" velocity="1"/><mimic joint="a" multiplier="2" offset="0.1"/></joint>
"#;

#[test]
fn a_revolute_continuous_prismatic_and_mimic_chain_poses_as_computed_by_hand() {
    let m = model(&robot(CHAIN));
    assert_eq!(m.actuated_joints().collect::<Vec<_>>(), ["a", "b", "c"]);
    let q: JointPositions = [("a", FRAC_PI_2), ("b", FRAC_PI_2), ("c", 0.1)].into_iter().collect();
    let posed = m.pose(&translation(1.0, 0.0, 0.0), &q).unwrap();
    let pose = |l: &str| posed.link_pose(l).unwrap();
    // l1: up 0.5, turned 90 degrees about z.
    assert_close(pose("l1").translation, DVec3::new(1.0, 0.0, 0.5), "l1");
    assert_close(pose("l1").rotation * DVec3::X, DVec3::Y, "l1 x");
    // l2: 0.3 along l1's x (world y), then 90 degrees about l1's y (the axis given unnormalized):
    // its x points down, its y along world -x, its z along world y.
    assert_close(pose("l2").translation, DVec3::new(1.0, 0.3, 0.5), "l2");
    let r2 = pose("l2").rotation;
    assert_close(r2 * DVec3::X, -DVec3::Z, "l2 x");
    assert_close(r2 * DVec3::Y, -DVec3::X, "l2 y");
    assert_close(r2 * DVec3::Z, DVec3::Y, "l2 z");
    // l3: 0.2 + 0.1 along l2's x (down).
    assert_close(pose("l3").translation, DVec3::new(1.0, 0.3, 0.2), "l3");
    // l4 mimics a: 2 * pi/2 + 0.1 about l3's z; its x is l2's rotation of (cos, sin, 0).
    let angle = PI + 0.1;
    let x4 = angle.cos() * -DVec3::Z + angle.sin() * -DVec3::X;
    assert_close(pose("l4").rotation * DVec3::X, x4, "l4 x");
    assert_close(pose("l4").translation, DVec3::new(1.0, 0.3, 0.2), "l4");
}

#[test]
fn origins_in_rpy_follow_the_urdf_convention() {
    let (r, p, y) = (0.3, -0.7, 1.9);
    let m = model(&robot(&format!(
        r#"<link name="base"/><link name="tip">
        <visual><origin xyz="0.1 0.2 0.3" rpy="{r} {p} {y}"/><geometry><box size="0.2 0.4 0.6"/></geometry></visual></link>
        <joint name="f" type="fixed"><parent link="base"/><child link="tip"/><origin xyz="0 0 1" rpy="{FRAC_PI_2} 0 {FRAC_PI_2}"/></joint>"#
    )));
    let posed = m.pose(&Pose::IDENTITY, &none()).unwrap();
    let tip = posed.link_pose("tip").unwrap();
    // Roll 90 then yaw 90: x -> y, y -> z, z -> x.
    assert_close(tip.rotation * DVec3::X, DVec3::Y, "x");
    assert_close(tip.rotation * DVec3::Y, DVec3::Z, "y");
    assert_close(tip.rotation * DVec3::Z, DVec3::X, "z");
    assert!(rpy_matrix(FRAC_PI_2, 0.0, FRAC_PI_2).abs_diff_eq(tip.rotation, 1e-15));
    // The box's corners: tip * visual origin * (+-0.1, +-0.2, +-0.3), within f32 rounding.
    let visual = rpy_matrix(r, p, y);
    let corner = |s: DVec3| tip.transform_point(visual * (s * DVec3::new(0.1, 0.2, 0.3)) + DVec3::new(0.1, 0.2, 0.3));
    let mut expected: Vec<DVec3> = (0..8)
        .map(|i| corner(DVec3::new([-1.0, 1.0][i & 1], [-1.0, 1.0][(i >> 1) & 1], [-1.0, 1.0][i >> 2])))
        .collect();
    for v in posed.vertices() {
        let v = DVec3::from_array(v.map(f64::from));
        let nearest = expected.iter().map(|e| (*e - v).length()).fold(f64::INFINITY, f64::min);
        assert!(nearest < 1e-6, "a vertex {v} is no corner of the box");
    }
    expected.retain(|e| !posed.vertices().iter().any(|v| (DVec3::from_array(v.map(f64::from)) - *e).length() < 1e-6));
    assert!(expected.is_empty(), "corners without a vertex: {expected:?}");
}

#[test]
fn a_mimic_of_a_mimic_resolves_to_the_actuated_joint() {
    let m = model(&robot(
        r#"<link name="b"/><link name="l1"/><link name="l2"/><link name="l3"/>
        <joint name="j1" type="revolute"><parent link="b"/><child link="l1"/><axis xyz="0 0 1"/><limit effort="1" velocity="1"/></joint>
        <joint name="j3" type="revolute"><parent link="l2"/><child link="l3"/><axis xyz="0 0 1"/><limit effort="1" velocity="1"/><mimic joint="j2" multiplier="3" offset="0.2"/></joint>
        <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><axis xyz="0 0 1"/><limit effort="1" velocity="1"/><mimic joint="j1" multiplier="-0.5"/></joint>"#,
    ));
    assert_eq!(m.actuated_joints().collect::<Vec<_>>(), ["j1"]);
    let q: JointPositions = [("j1", 0.4)].into_iter().collect();
    let posed = m.pose(&Pose::IDENTITY, &q).unwrap();
    // l3 turned by j1 + j2 + j3 = 0.4 - 0.2 + (3 * -0.2 + 0.2) = -0.2 about z.
    let x = posed.link_pose("l3").unwrap().rotation * DVec3::X;
    assert_close(x, DVec3::new((-0.2f64).cos(), (-0.2f64).sin(), 0.0), "l3 x");
    // A position given for a mimic or fixed joint is accepted and ignored.
    let q: JointPositions = [("j1", 0.4), ("j2", 9.0)].into_iter().collect();
    let again = m.pose(&Pose::IDENTITY, &q).unwrap();
    assert_eq!(again.link_pose("l3"), posed.link_pose("l3"));
}

// ---------------------------------------------------------------- loader errors

fn error_text(result: Result<RobotModel, Error>) -> String {
    match result {
        Ok(_) => panic!("loaded where an error was due"),
        Err(e) => e.to_string(),
    }
}

fn assert_mentions(text: &str, words: &[&str]) {
    for w in words {
        assert!(text.contains(w), "`{text}` does not mention `{w}`");
    }
}

fn one_joint(kind: &str) -> String {
    robot(&format!(
        r#"<link name="base"/><link name="tool"/><joint name="wrist" type="{kind}"><parent link="base"/><child link="tool"/></joint>"#
    ))
}

#[test]
fn floating_planar_and_unknown_joints_are_errors_naming_file_and_joint() {
    for kind in ["floating", "planar", "spherical", "hinge"] {
        let text = error_text(parse(&one_joint(kind)));
        assert_mentions(&text, &["test.urdf", "joint `wrist`", kind]);
    }
}

#[test]
fn a_broken_tree_is_an_error_naming_links_and_joints() {
    let joint = |name: &str, parent: &str, child: &str| {
        format!(r#"<joint name="{name}" type="fixed"><parent link="{parent}"/><child link="{child}"/></joint>"#)
    };
    let links = r#"<link name="a"/><link name="b"/><link name="c"/>"#;
    // Two roots.
    let text = error_text(parse(&robot(&format!("{links}{}", joint("j1", "a", "b")))));
    assert_mentions(&text, &["test.urdf", "a", "c", "root"]);
    // A cycle beside the root: c and d each other's child.
    let text = error_text(parse(&robot(&format!(
        r#"{links}<link name="d"/>{}{}{}"#,
        joint("j1", "a", "b"),
        joint("j2", "c", "d"),
        joint("j3", "d", "c")
    ))));
    assert_mentions(&text, &["test.urdf", "joint `j2`", "cycle"]);
    // A link with two parents.
    let text = error_text(parse(&robot(&format!("{links}{}{}", joint("j1", "a", "b"), joint("j2", "c", "b")))));
    assert_mentions(&text, &["joint `j2`", "link `b`", "tree"]);
    let text = error_text(parse(&robot(
        &format!("{links}{}{}", joint("j1", "a", "b"), joint("j2", "b", "c")).replace("name=\"c\"", "name=\"x\""),
    )));
    assert_mentions(&text, &["joint `j2`", "child link `c`"]);
    let text = error_text(parse(&robot(&format!(
        "{links}{}{}{}",
        joint("j1", "a", "b"),
        joint("j2", "a", "c"),
        joint("j1", "b", "c")
    ))));
    assert_mentions(&text, &["joint `j1`"]);
    let text = error_text(parse(&robot(&format!(
        r#"{links}{}<joint name="m" type="revolute"><parent link="b"/><child link="c"/><limit effort="1" velocity="1"/><mimic joint="nope"/></joint>"#,
        joint("j1", "a", "b")
    ))));
    assert_mentions(&text, &["joint `m`", "nope"]);
    assert_mentions(&error_text(parse("<robot name=\"r\"><link name=\"a\"></robot>")), &["test.urdf", "URDF"]);
}

fn mesh_link(filename: &str) -> String {
    robot(&format!(
        r#"<link name="forearm"><visual><geometry><mesh filename="{filename}"/></geometry></visual></link>"#
    ))
}

#[test]
fn unreadable_meshes_are_errors_naming_file_and_link() {
    for (file, words) in [
        ("link.dae", &["link.dae", "COLLADA"][..]),
        ("cube.ply", &["cube.ply", "ply"][..]),
        ("missing.stl", &["missing.stl"][..]),
        ("empty.stl", &["empty.stl", "no triangles"][..]),
        ("garbage.stl", &["garbage.stl", "STL"][..]),
        ("package://nowhere/meshes/cube.stl", &["nowhere", "packages"][..]),
    ] {
        let text = error_text(parse(&mesh_link(file)));
        assert_mentions(&text, &["test.urdf", "link `forearm`"]);
        assert_mentions(&text, words);
    }
}

/// Geometry the body could not be rendered from in single precision is refused, naming the
/// file and the link (or joint): a box of 1e39 m, a mesh scaled by 1e300, a visual origin and a
/// joint origin of 1e39 m. At the limit a box still loads.
#[test]
fn geometry_beyond_single_precision_is_an_error_naming_file_and_link() {
    let visual = |geometry: &str, origin: &str| {
        robot(&format!(r#"<link name="forearm"><visual>{origin}<geometry>{geometry}</geometry></visual></link>"#))
    };
    let unit = r#"<box size="1 1 1"/>"#;
    for urdf in [
        visual(r#"<box size="1e39 1 1"/>"#, ""),
        visual(r#"<sphere radius="1e300"/>"#, ""),
        visual(r#"<mesh filename="cube_ascii.stl" scale="1e300 1e300 1e300"/>"#, ""),
        visual(unit, r#"<origin xyz="0 1e39 0"/>"#),
    ] {
        let text = error_text(parse(&urdf));
        assert_mentions(&text, &["test.urdf", "link `forearm`", "single precision"]);
    }
    let joint = robot(
        r#"<link name="base"/><link name="forearm"><visual><geometry><box size="1 1 1"/></geometry></visual></link>
        <joint name="elbow" type="fixed"><parent link="base"/><child link="forearm"/><origin xyz="1e39 0 0"/></joint>"#,
    );
    assert_mentions(&error_text(parse(&joint)), &["test.urdf", "joint `elbow`", "single precision"]);
    // Within the limit: half a box of 2e6 m reaches exactly MAX_EXTENT_M.
    let size = 2.0 * depthgrid::robot::MAX_EXTENT_M;
    assert_eq!(model(&visual(&format!(r#"<box size="{size} 1 1"/>"#), "")).triangle_count(), 12);
    assert!(parse(&visual(&format!(r#"<box size="{} 1 1"/>"#, size * 1.001), "")).is_err());
}

#[test]
fn the_collision_geometry_is_read_when_asked_for() {
    let urdf = robot(
        r#"<link name="forearm"><visual><geometry><mesh filename="link.dae"/></geometry></visual>
        <collision><geometry><mesh filename="cube_ascii.stl"/></geometry></collision></link>"#,
    );
    assert!(parse(&urdf).is_err());
    let options = LoadOptions { geometry: GeometrySource::Collision, ..LoadOptions::default() };
    let m = RobotModel::parse(&urdf, &data().join("test.urdf"), &options).unwrap();
    assert_eq!(m.triangle_count(), 12);
}

// ---------------------------------------------------------------- joint positions

fn write_temp(name: &str, text: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("depthgrid-robot-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn joints_csv_reads_with_comments_and_whitespace() {
    let path = write_temp(
        "joints_ok.csv",
        "# frame 7\n joint , position \n\na, 1.5707963267948966\n b,1.5707963267948966\n# c\nc , 0.1\n",
    );
    let q = load_joints_csv(&path).unwrap();
    assert_eq!(q.len(), 3);
    assert_eq!(q.get("c"), Some(0.1));
    let posed = model(&robot(CHAIN)).pose(&translation(1.0, 0.0, 0.0), &q).unwrap();
    assert_close(posed.link_pose("l3").unwrap().translation, DVec3::new(1.0, 0.3, 0.2), "l3");
}

#[test]
fn bad_joints_csv_is_an_error_naming_file_line_and_joint() {
    for (name, text, words) in [
        ("header.csv", "name,value\na,1\n", &["header.csv", "line 1", "joint,position"][..]),
        ("number.csv", "joint,position\na,1\nb,fast\n", &["number.csv", "line 3", "joint `b`", "fast"][..]),
        ("nan.csv", "joint,position\na,NaN\n", &["nan.csv", "line 2", "joint `a`", "finite"][..]),
        ("twice.csv", "joint,position\na,1\n#\na,2\n", &["twice.csv", "line 4", "joint `a`", "line 2"][..]),
        ("fields.csv", "joint,position\na,1,2\n", &["fields.csv", "line 2"][..]),
        ("empty.csv", "# nothing\n", &["empty.csv", "header"][..]),
    ] {
        let path = write_temp(name, text);
        let e = load_joints_csv(&path).expect_err(name);
        assert!(matches!(e, Error::Joints { .. }), "{e:?}");
        assert_mentions(&e.to_string(), words);
    }
}

#[test]
fn a_missing_unknown_or_non_finite_position_is_an_error_naming_the_joint() {
    let m = model(&robot(CHAIN));
    let pose = |q: JointPositions| m.pose(&Pose::IDENTITY, &q).err().map(|e| e.to_string()).expect("an error");
    assert_mentions(&pose([("a", 0.0), ("b", 0.0)].into_iter().collect()), &["test.urdf", "joint `c`", "no position"]);
    assert_mentions(&pose([("a", 0.0), ("b", 0.0), ("c", 0.0), ("x", 1.0)].into_iter().collect()), &["joint `x`"]);
    assert_mentions(&pose([("a", 0.0), ("b", f64::NAN), ("c", 0.0)].into_iter().collect()), &["joint `b`", "finite"]);
    // From a CSV: the error names the CSV file and the line.
    let path = write_temp("unknown.csv", "joint,position\na,0\nb,0\nc,0\nelbow,1\n");
    let q = load_joints_csv(&path).unwrap();
    assert_mentions(&pose(q), &["unknown.csv", "line 5", "joint `elbow`", "test.urdf"]);
    let path = write_temp("missing.csv", "joint,position\na,0\nc,0\n");
    assert_mentions(&pose(load_joints_csv(&path).unwrap()), &["missing.csv", "joint `b`", "no position"]);
}

// ---------------------------------------------------------------- meshes and packages

/// The extent of a link's triangles in the world frame.
fn bounds(posed: &PosedRobot) -> (DVec3, DVec3) {
    posed
        .vertices()
        .iter()
        .map(|v| DVec3::from_array(v.map(f64::from)))
        .fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)))
}

#[test]
fn stl_binary_and_ascii_and_obj_with_scale_and_packages_load_as_closed_cubes() {
    let options = LoadOptions {
        packages: [("my_robot".to_string(), data().join("pkg/my_robot"))].into(),
        ..LoadOptions::default()
    };
    let abs = data().join("cube_ascii.stl");
    for (filename, scale, size) in [
        ("cube_ascii.stl".to_string(), None, DVec3::splat(0.2)),
        ("cube_binary_mm.stl".to_string(), Some("0.001 0.001 0.001"), DVec3::splat(0.1)),
        ("cube.obj".to_string(), Some("0.1 0.2 0.3"), DVec3::new(0.1, 0.2, 0.3)),
        ("CUBE.OBJ.missing".to_string(), None, DVec3::ZERO),
        ("package://my_robot/meshes/cube.stl".to_string(), None, DVec3::splat(0.1)),
        (format!("file://{}", abs.display()), None, DVec3::splat(0.2)),
        (abs.display().to_string(), Some("-1 1 1"), DVec3::splat(0.2)),
    ] {
        let scale = scale.map_or(String::new(), |s| format!(r#" scale="{s}""#));
        let urdf = robot(&format!(
            r#"<link name="cube"><visual><geometry><mesh filename="{filename}"{scale}/></geometry></visual></link>"#
        ));
        let result = RobotModel::parse(&urdf, &data().join("test.urdf"), &options);
        if size == DVec3::ZERO {
            assert!(result.is_err());
            continue;
        }
        let m = result.unwrap_or_else(|e| panic!("{filename}: {e}"));
        let shells = m.link_shells("cube").unwrap();
        assert_eq!(shells.len(), 1, "{filename}");
        assert!(shells[0].closed, "{filename}: a closed cube");
        let posed = m.pose(&translation(0.0, 0.0, 1.0), &none()).unwrap();
        let (lo, hi) = bounds(&posed);
        assert!(((hi - lo) - size).abs().max_element() < 1e-6, "{filename}: size {}", hi - lo);
        let centre = (lo + hi) / 2.0;
        assert!(posed.contains(centre), "{filename}: the centre is inside");
        assert!(!posed.contains(hi + DVec3::splat(0.01)), "{filename}: a point beyond a corner is outside");
        assert!((posed.distance_to_surface(centre) - size.min_element() / 2.0).abs() < 1e-6);
    }
}

#[test]
fn a_model_spec_resolves_the_urdf_and_packages_against_the_rig_directory() {
    let spec: RobotModelSpec =
        toml::from_str("urdf = \"meshes.urdf\"\ngeometry = \"collision\"\n[packages]\nmy_robot = \"pkg/my_robot\"\n")
            .unwrap();
    assert_eq!(spec.geometry, GeometrySource::Collision);
    let m = spec.load(&data()).unwrap();
    assert_eq!(m.triangle_count(), 12);
    let default: RobotModelSpec = toml::from_str("urdf = \"x.urdf\"").unwrap();
    assert_eq!(default.geometry, GeometrySource::Visual);
}

// ---------------------------------------------------------------- the brute-force ray caster

/// Per pixel: `(entry, exit)` (0, 0 on a miss) and whether the ray passes within a hair of an edge.
struct Reference {
    stretch: Vec<(f64, f64)>,
    near_edge: Vec<bool>,
}

/// Every pixel's ray against every triangle (Moller-Trumbore, f64), hits sorted, stretch by its
/// own sweep.
fn brute_force(robot: &PosedRobot, camera: &Camera) -> Reference {
    let k = camera.intrinsics;
    let (origin, rotation) = (camera.world_from_camera.translation, camera.world_from_camera.rotation);
    let triangles: Vec<([DVec3; 3], bool)> =
        (0..robot.triangle_count()).map(|i| (robot.triangle(i), robot.triangle_closed()[i])).collect();
    let mut out = Reference { stretch: Vec::new(), near_edge: Vec::new() };
    for v in 0..k.height {
        for u in 0..k.width {
            // Camera-frame direction with z = 1: the ray parameter is the depth.
            let d = rotation * DVec3::new((u as f64 - k.cx) / k.fx, (v as f64 - k.cy) / k.fy, 1.0);
            let mut hits: Vec<(f64, i32)> = Vec::new();
            let mut near = false;
            for ([a, b, c], closed) in &triangles {
                let (e1, e2) = (*b - *a, *c - *a);
                let p = d.cross(e2);
                let det = e1.dot(p);
                if det == 0.0 {
                    continue;
                }
                let s = origin - *a;
                let bu = s.dot(p) / det;
                let q = s.cross(e1);
                let bv = d.dot(q) / det;
                let t = e2.dot(q) / det;
                let bw = 1.0 - bu - bv;
                let lowest = bu.min(bv).min(bw);
                if t > 0.0 && lowest.abs() < 1e-7 {
                    near = true;
                }
                if lowest >= 0.0 && t > NEAR_M {
                    let facing = if !closed {
                        0
                    } else if d.dot(e1.cross(e2)) < 0.0 {
                        1
                    } else {
                        -1
                    };
                    hits.push((t, facing));
                }
            }
            hits.sort_by(|x, y| x.0.total_cmp(&y.0).then(y.1.cmp(&x.1)));
            out.stretch.push(sweep(&hits));
            out.near_edge.push(near);
        }
    }
    out
}

/// The first stretch inside the robot: from the first hit to where the inside count is back to
/// 0 with no entry within TOUCH_M after it; exit = entry if the first hit is no entry or the
/// count never closes.
fn sweep(hits: &[(f64, i32)]) -> (f64, f64) {
    let Some(&(entry, first)) = hits.first() else { return (0.0, 0.0) };
    if first != 1 {
        return (entry, entry);
    }
    let closed: Vec<(f64, i32)> = hits.iter().copied().filter(|h| h.1 != 0).collect();
    let mut count = 0;
    for (i, &(z, f)) in closed.iter().enumerate() {
        count += f;
        if count == 0 {
            match closed.get(i + 1) {
                Some(&(z_next, 1)) if z_next - z <= TOUCH_M => {}
                _ => return (entry, z),
            }
        }
    }
    (entry, entry)
}

/// Pixels compared, covered (hit) and set aside (near an edge), failing the comparison on any
/// pixel not set aside.
fn compare(body: &BodyImage, reference: &Reference, what: &str) -> (usize, usize) {
    let (mut covered, mut aside) = (0, 0);
    for p in 0..reference.stretch.len() {
        let (entry, exit) = reference.stretch[p];
        if reference.near_edge[p] {
            aside += 1;
            continue;
        }
        let (e, x) = (body.entry()[p] as f64, body.exit()[p] as f64);
        if entry > 0.0 {
            covered += 1;
        }
        let w = body.width as usize;
        assert!(
            (e - entry).abs() <= 1e-6 && (x - exit).abs() <= 1e-6,
            "{what}: pixel ({}, {}): rasterized entry {e} exit {x}, ray caster entry {entry} exit {exit}",
            p % w,
            p / w
        );
    }
    (covered, aside)
}

fn random_camera(rng: &mut SplitMix64, target: DVec3) -> Camera {
    let sizes = [(96, 72), (120, 90), (160, 120)];
    let (w, h) = sizes[rng.below(sizes.len())];
    let direction = DVec3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(-0.3, 1.0)).normalize();
    let eye = target + direction * rng.range(1.0, 2.5);
    let aim = target + rng.vec(-0.15, 0.15);
    camera(w, h, w as f64 * rng.range(1.0, 1.6), eye, aim)
}

#[test]
fn the_arm_rasterized_equals_the_brute_force_ray_caster_in_random_poses() {
    let m = model(&arm_urdf(6));
    let (mut covered, mut aside, mut stretches) = (0, 0, 0);
    for seed in 0..10 {
        let mut rng = SplitMix64::new(0x00b0_d1e5 + seed);
        let q = random_arm_joints(6, 2.0, &mut rng);
        let base = Pose { rotation: DMat3::from_rotation_z(rng.range(-PI, PI)), translation: rng.vec(-0.2, 0.2) };
        let posed = m.pose(&base, &q).unwrap();
        let cam = random_camera(&mut rng, base.translation + DVec3::Z * 0.6);
        let body = render_body(&posed, &cam);
        let (c, a) = compare(&body, &brute_force(&posed, &cam), &format!("seed {seed}"));
        covered += c;
        aside += a;
        stretches += (0..body.entry().len()).filter(|&p| body.exit()[p] > body.entry()[p] + 0.01).count();
    }
    eprintln!("arm: {covered} pixels covered, {aside} near an edge set aside, {stretches} with a stretch > 1 cm");
    assert!(covered > 5_000 && stretches > 3_000, "the arm must be well in view");
    assert!(aside * 100 < covered, "pixels set aside: {aside} of {covered}");
}

#[test]
fn a_mesh_arm_rasterized_equals_the_brute_force_ray_caster() {
    let dir = std::env::temp_dir().join(format!("depthgrid-mesh-arm-{}", std::process::id()));
    let urdf = write_mesh_arm(&dir, 4, 600).unwrap();
    let m = RobotModel::load(&urdf, &LoadOptions::default()).unwrap();
    assert!(m.link_names().filter_map(|l| m.link_shells(l)).flatten().all(|s| s.closed));
    let mut covered = 0;
    for seed in 0..4 {
        let mut rng = SplitMix64::new(0x5e5 + seed);
        let posed = m.pose(&Pose::IDENTITY, &random_arm_joints(4, 1.5, &mut rng)).unwrap();
        let cam = random_camera(&mut rng, DVec3::Z * 0.5);
        covered += compare(&render_body(&posed, &cam), &brute_force(&posed, &cam), &format!("mesh seed {seed}")).0;
    }
    assert!(covered > 2_000, "{covered} pixels covered");
}

#[test]
fn the_result_does_not_depend_on_the_thread_count() {
    let m = model(&arm_urdf(6));
    let mut rng = SplitMix64::new(77);
    let posed = m.pose(&Pose::IDENTITY, &random_arm_joints(6, 2.0, &mut rng)).unwrap();
    let cam = camera(320, 240, 300.0, DVec3::new(1.5, -1.0, 1.0), DVec3::Z * 0.5);
    let one = render_body_with_threads(&posed, &cam, 1);
    assert!(one.entry().iter().filter(|&&e| e > 0.0).count() > 2_000);
    for threads in [2, 3, 7] {
        assert!(render_body_with_threads(&posed, &cam, threads) == one, "{threads} threads");
    }
}

#[test]
fn cameras_rendered_at_once_equal_each_rendered_alone() {
    let m = model(&arm_urdf(6));
    let mut rng = SplitMix64::new(0xca3e7a5);
    let cameras: Vec<Camera> = (0..3).map(|_| random_camera(&mut rng, DVec3::Z * 0.5)).collect();
    let mut images = vec![BodyImage::default(); cameras.len()];
    for threads in [1, 2, 3, 5] {
        // One renderer across frames and thread splits: nothing of the last frame may remain.
        let mut renderer = BodyRenderer::with_threads(threads);
        for frame in 0..2 {
            let posed = m.pose(&Pose::IDENTITY, &random_arm_joints(6, 2.0, &mut rng)).unwrap();
            for count in [cameras.len(), 2] {
                renderer.render_cameras(&posed, &cameras[..count], &mut images[..count]);
                for (k, camera) in cameras[..count].iter().enumerate() {
                    let alone = render_body_with_threads(&posed, camera, 1);
                    assert!(alone.entry().iter().any(|&e| e > 0.0), "camera {k} sees the arm");
                    assert!(images[k] == alone, "{threads} threads, frame {frame}, {count} cameras: camera {k}");
                }
            }
        }
        let posed = m.pose(&Pose::IDENTITY, &random_arm_joints(6, 2.0, &mut rng)).unwrap();
        let fresh = render_bodies(&posed, &cameras);
        assert!(fresh.iter().zip(&cameras).all(|(image, c)| *image == render_body_with_threads(&posed, c, 1)));
    }
}

// ---------------------------------------------------------------- exact solids

#[test]
fn a_sphere_lies_between_the_true_sphere_and_the_tessellation_bound() {
    let (r, centre) = (0.1, DVec3::new(0.05, -0.02, 1.0));
    let m = model(&robot(&format!(
        r#"<link name="ball"><visual><origin xyz="{} {} {}"/><geometry><sphere radius="{r}"/></geometry></visual></link>"#,
        centre.x, centre.y, centre.z
    )));
    let posed = m.pose(&Pose::IDENTITY, &none()).unwrap();
    let cam = camera(200, 160, 500.0, DVec3::new(0.0, 0.0, 0.0), DVec3::new(0.0, 0.0, 1.0));
    let body = render_body(&posed, &cam);
    let k = cam.intrinsics;
    let inner = r - TESSELLATION_ERROR_M;
    let (mut inside, mut outside) = (0, 0);
    for v in 0..k.height {
        for u in 0..k.width {
            let p = (v * k.width + u) as usize;
            let d =
                cam.world_from_camera.rotation * DVec3::new((u as f64 - k.cx) / k.fx, (v as f64 - k.cy) / k.fy, 1.0);
            let o = cam.world_from_camera.translation - centre;
            // |o + z d|^2 = radius^2: the depths where the pixel's ray meets the sphere.
            let span = |radius: f64| {
                let (a, b, c) = (d.dot(d), d.dot(o), o.dot(o) - radius * radius);
                let disc = b * b - a * c;
                (disc > 0.0).then(|| ((-b - disc.sqrt()) / a, (-b + disc.sqrt()) / a))
            };
            let (e, x) = (body.entry()[p] as f64, body.exit()[p] as f64);
            match (span(r), span(inner)) {
                (None, _) => {
                    assert_eq!((e, x), (0.0, 0.0), "pixel ({u}, {v}) misses the true sphere");
                    outside += 1;
                }
                (Some((e_true, x_true)), Some((e_inner, x_inner))) => {
                    assert!(
                        e >= e_true - 1e-6 && e <= e_inner + 1e-6,
                        "({u}, {v}): entry {e} not in [{e_true}, {e_inner}]"
                    );
                    assert!(
                        x >= x_inner - 1e-6 && x <= x_true + 1e-6,
                        "({u}, {v}): exit {x} not in [{x_inner}, {x_true}]"
                    );
                    inside += 1;
                }
                (Some(_), None) => assert!(e == 0.0 || x >= e, "({u}, {v}): between the spheres"),
            }
        }
    }
    assert!(inside > 4_000 && outside > 4_000, "{inside} inside, {outside} outside");
}

/// The depths where the camera-frame ray with direction `d` (z = 1) meets the box `[lo, hi]`.
fn slab(lo: DVec3, hi: DVec3, d: DVec3) -> Option<(f64, f64)> {
    let (mut t0, mut t1) = (f64::NEG_INFINITY, f64::INFINITY);
    for a in 0..3 {
        if d[a] == 0.0 {
            if lo[a] > 0.0 || hi[a] < 0.0 {
                return None;
            }
            continue;
        }
        let (s0, s1) = (lo[a] / d[a], hi[a] / d[a]);
        t0 = t0.max(s0.min(s1));
        t1 = t1.min(s0.max(s1));
    }
    (t0 < t1).then_some((t0, t1))
}

/// A robot of boxes, one per link, each `(link, lo, hi)` in the world frame (the link frames at
/// the origin but for `moved`, a prismatic joint along x carrying the last link).
fn boxes(list: &[(DVec3, DVec3)]) -> RobotModel {
    let mut s = String::new();
    for (i, (lo, hi)) in list.iter().enumerate() {
        let (c, size) = ((*lo + *hi) / 2.0, *hi - *lo);
        s += &format!(
            r#"<link name="b{i}"><visual><origin xyz="{} {} {}"/><geometry><box size="{} {} {}"/></geometry></visual></link>"#,
            c.x, c.y, c.z, size.x, size.y, size.z
        );
        if i > 0 {
            s += &format!(
                r#"<joint name="slide{i}" type="prismatic"><parent link="b0"/><child link="b{i}"/><axis xyz="0 0 1"/><limit effort="1" velocity="1"/></joint>"#
            );
        }
    }
    model(&robot(&s))
}

fn slides(values: &[f64]) -> JointPositions {
    values.iter().enumerate().map(|(i, v)| (format!("slide{}", i + 1), *v)).collect()
}

/// The camera at the origin looking along +z (its frame is the world frame rotated about z).
fn forward_camera(w: u32, h: u32, f: f64) -> Camera {
    Camera {
        name: "fwd".into(),
        intrinsics: Intrinsics {
            fx: f,
            fy: f,
            cx: (w as f64 - 1.0) / 2.0,
            cy: (h as f64 - 1.0) / 2.0,
            width: w,
            height: h,
        },
        depth_scale: 0.001,
        world_from_camera: Pose::IDENTITY,
    }
}

#[test]
fn a_gap_between_two_links_stays_a_gap_and_touching_or_overlapping_links_are_one_stretch() {
    // Two boxes along the optical axis: [1.0, 1.2] and [1.4, 1.6] + slide.
    let m = boxes(&[
        (DVec3::new(-0.1, -0.1, 1.0), DVec3::new(0.1, 0.1, 1.2)),
        (DVec3::new(-0.1, -0.1, 1.4), DVec3::new(0.1, 0.1, 1.6)),
    ]);
    let cam = forward_camera(64, 48, 80.0);
    let centre = (24 * 64 + 32) as usize;
    for (slide, exit) in [(0.0, 1.2), (-0.2, 1.4), (-0.3, 1.3), (-0.2 + 2e-6, 1.4 + 2e-6)] {
        let posed = m.pose(&Pose::IDENTITY, &slides(&[slide])).unwrap();
        let body = render_body(&posed, &cam);
        assert!((body.entry()[centre] as f64 - 1.0).abs() < 1e-6, "slide {slide}: entry {}", body.entry()[centre]);
        assert!(
            (body.exit()[centre] as f64 - exit).abs() < 1e-6,
            "slide {slide}: exit {} against {exit}",
            body.exit()[centre]
        );
        compare(&body, &brute_force(&posed, &cam), &format!("slide {slide}"));
    }
    // A gap of 2e-6 m is touching (within TOUCH_M); a gap of 1 mm stays a gap.
    let posed = m.pose(&Pose::IDENTITY, &slides(&[-0.2 + 1e-3])).unwrap();
    assert!((render_body(&posed, &cam).exit()[centre] as f64 - 1.2).abs() < 1e-6);
}

#[test]
fn a_joint_moved_between_two_frames_moves_the_body() {
    // A box on a prismatic joint, seen by a camera looking along it: moved back by 0.3 m, its
    // entry moves with it and the space it left is no longer inside.
    let m = boxes(&[
        (DVec3::new(5.0, 5.0, 5.0), DVec3::new(5.1, 5.1, 5.1)),
        (DVec3::new(-0.1, -0.1, 1.0), DVec3::new(0.1, 0.1, 1.3)),
    ]);
    let cam = forward_camera(96, 72, 100.0);
    let first = render_body(&m.pose(&Pose::IDENTITY, &slides(&[0.0])).unwrap(), &cam);
    let second = render_body(&m.pose(&Pose::IDENTITY, &slides(&[0.3])).unwrap(), &cam);
    let centre = (36 * 96 + 48) as usize;
    assert!((first.entry()[centre] as f64 - 1.0).abs() < 1e-6 && (first.exit()[centre] as f64 - 1.3).abs() < 1e-6);
    assert!((second.entry()[centre] as f64 - 1.3).abs() < 1e-6, "pushed back by 0.3 m along z");
    let mut moved = m.pose(&Pose::IDENTITY, &slides(&[0.0])).unwrap();
    assert!(moved.contains(DVec3::new(0.0, 0.0, 1.1)));
    moved = m.pose(&Pose::IDENTITY, &slides(&[0.3])).unwrap();
    assert!(!moved.contains(DVec3::new(0.0, 0.0, 1.1)) && moved.contains(DVec3::new(0.0, 0.0, 1.4)));
}

#[test]
fn boxes_crossing_the_camera_plane_and_around_the_camera_equal_the_exact_slabs() {
    let cam = forward_camera(96, 72, 60.0);
    let k = cam.intrinsics;
    for (lo, hi, camera_inside) in [
        // Beside the camera, from behind it to 3 m: its side faces cross the camera plane.
        (DVec3::new(0.05, -0.2, -1.0), DVec3::new(0.4, 0.2, 3.0), false),
        (DVec3::new(-0.3, 0.02, -0.5), DVec3::new(0.3, 0.5, 0.8), false),
        // Around the camera: the first hit is an exit, so exit = entry.
        (DVec3::new(-0.2, -0.2, -0.2), DVec3::new(0.2, 0.2, 0.6), true),
    ] {
        let posed = boxes(&[(lo, hi)]).pose(&Pose::IDENTITY, &none()).unwrap();
        let body = render_body(&posed, &cam);
        let reference = brute_force(&posed, &cam);
        let (covered, _) = compare(&body, &reference, &format!("box {lo} {hi}"));
        assert!(covered > 300, "box {lo}..{hi}: {covered} covered");
        for v in 0..k.height {
            for u in 0..k.width {
                let p = (v * k.width + u) as usize;
                if reference.near_edge[p] {
                    continue;
                }
                let d = DVec3::new((u as f64 - k.cx) / k.fx, (v as f64 - k.cy) / k.fy, 1.0);
                let expected = match slab(lo, hi, d) {
                    Some((t0, t1)) if t1 > NEAR_M => {
                        if camera_inside {
                            (t1, t1)
                        } else {
                            (t0.max(NEAR_M), t1)
                        }
                    }
                    _ => (0.0, 0.0),
                };
                if !camera_inside && expected.0 == NEAR_M {
                    continue; // cut by the near plane: the ray starts inside the clipped box
                }
                let (e, x) = (body.entry()[p] as f64, body.exit()[p] as f64);
                assert!(
                    (e - expected.0).abs() < 1e-6 && (x - expected.1).abs() < 1e-6,
                    "({u}, {v}): entry {e} exit {x} against {expected:?}"
                );
            }
        }
    }
}

#[test]
fn an_open_mesh_is_a_surface_only() {
    let m = model(&robot(
        r#"<link name="cup"><visual><origin xyz="-0.1 -0.1 1"/><geometry><mesh filename="open_box.obj" scale="0.2 0.2 0.2"/></geometry></visual></link>"#,
    ));
    assert!(!m.link_shells("cup").unwrap()[0].closed);
    let posed = m.pose(&Pose::IDENTITY, &none()).unwrap();
    let cam = forward_camera(64, 48, 60.0);
    let body = render_body(&posed, &cam);
    let covered = (0..body.entry().len()).filter(|&p| body.entry()[p] > 0.0).count();
    assert!(covered > 100);
    assert!(body.entry().iter().zip(body.exit()).all(|(e, x)| e == x), "nothing assumed behind an open surface");
    assert!(!posed.contains(DVec3::new(0.0, 0.0, 1.1)));
    compare(&body, &brute_force(&posed, &cam), "open box");
}

#[test]
fn a_renderer_reused_across_frames_and_cameras_leaves_nothing_of_the_last_frame() {
    let m = model(&arm_urdf(6));
    let mut rng = SplitMix64::new(0xf4a3e);
    let mut renderer = depthgrid::robot::BodyRenderer::with_threads(2);
    let mut image = BodyImage::default();
    for frame in 0..4 {
        let posed = m.pose(&Pose::IDENTITY, &random_arm_joints(6, 2.0, &mut rng)).unwrap();
        let cam = random_camera(&mut rng, DVec3::Z * 0.6);
        renderer.render(&posed, &cam, &mut image);
        assert!(image == render_body_with_threads(&posed, &cam, 1), "frame {frame}");
    }
}
