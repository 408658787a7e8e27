//! Malformed inputs: every kind gets its own clear error (variant and message naming the file,
//! the camera where there is one, and the field), never a panic and never silent acceptance.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use depthgrid::Error;
use depthgrid::frame::{CameraFrame, DepthImage, Frame, load_depth};
use depthgrid::grid::Quantization;
use depthgrid::map::{DepthGridMap, MAP_FORMAT_VERSION};
use depthgrid::query::{load_points_csv, parse_points_csv};
use depthgrid::rig::{DepthNoise, Rig};
use glam::{DMat3, DVec3};

// ---------------------------------------------------------------------------------------------
// Helpers

/// A directory under the system temp dir, unique per test, removed on drop.
struct TempDir(PathBuf);

impl TempDir {
    fn new(tag: &str) -> Self {
        static COUNTER: AtomicUsize = AtomicUsize::new(0);
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let nanos = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap().subsec_nanos();
        let dir = std::env::temp_dir().join(format!("depthgrid-inputs-{tag}-{}-{n}-{nanos}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        TempDir(dir)
    }

    fn path(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

const RIG_PATH: &str = "/nonexistent/rigs/test_rig.toml";

/// A valid rig: principal `right` (8x6), secondary `left` (6x4, given as a rotation) and
/// secondary `top` (5x5, given as a quaternion). Values are unique strings so that a test can
/// break exactly one of them with `str::replace`.
fn base_toml() -> String {
    r#"
[grid]
d_min = 0.5
delta_d = 0.05
cells = 20
quantization = "proportional"

[workspace]
min = [-1.0, -1.5, 0.0]
max = [1.0, 1.5, 2.0]

[robot]
tolerance = 0.02
tolerance_per_m2 = 0.004

[[camera]]
name = "right"
width = 8
height = 6
fx = 10.0
fy = 11.0
cx = 3.5
cy = 2.5
depth_scale = 0.001
translation = [0.0, 0.0, 2.0]
rotation = [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]]

[[camera]]
name = "left"
width = 6
height = 4
fx = 8.0
fy = 9.0
cx = 2.5
cy = 1.5
depth_scale = 0.0001
translation = [1.5, 0.25, 1.0]
rotation = [[0.0, 0.0, -1.0], [1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]

[[camera]]
name = "top"
width = 5
height = 5
fx = 7.0
fy = 7.0
cx = 2.0
cy = 2.0
translation = [0.0, 1.5, 1.0]
quaternion = [1.0, 0.0, 0.0, 0.0]
"#
    .to_string()
}

/// `base_toml()` with `from` replaced by `to`, asserting that `from` occurs exactly once.
fn edit(from: &str, to: &str) -> String {
    let base = base_toml();
    assert_eq!(base.matches(from).count(), 1, "test bug: `{from}` must occur once in the base rig");
    base.replacen(from, to, 1)
}

fn parse(text: &str) -> Result<Rig, Error> {
    Rig::from_toml(text, Path::new(RIG_PATH))
}

/// Asserts a `RigField` error for `camera` and `field`, with a message naming all three.
#[track_caller]
fn expect_rig_field(text: &str, camera: Option<&str>, field: &str) -> String {
    let err = match parse(text) {
        Ok(rig) => {
            panic!("accepted a bad rig (expected error on {camera:?} field `{field}`): {rig:?}")
        }
        Err(e) => e,
    };
    let msg = err.to_string();
    match &err {
        Error::RigField { path, camera: c, field: f, message } => {
            assert_eq!(path, Path::new(RIG_PATH), "{msg}");
            assert_eq!(c.as_deref(), camera, "wrong camera in: {msg}");
            assert_eq!(f, field, "wrong field in: {msg}");
            assert!(!message.trim().is_empty(), "empty message: {msg}");
        }
        other => panic!("expected Error::RigField for {camera:?} `{field}`, got {other:?} ({msg})"),
    }
    assert!(msg.contains(RIG_PATH), "message does not name the file: {msg}");
    assert!(msg.contains(&format!("`{field}`")), "message does not name the field `{field}`: {msg}");
    if let Some(name) = camera {
        assert!(msg.contains(&format!("camera `{name}`")), "message does not name camera `{name}`: {msg}");
    }
    msg
}

/// Asserts a `RigSyntax` error whose message names the file and contains every `needle`.
#[track_caller]
fn expect_rig_syntax(text: &str, needles: &[&str]) -> String {
    let err = match parse(text) {
        Ok(rig) => {
            panic!("accepted a bad rig (expected a syntax error mentioning {needles:?}): {rig:?}")
        }
        Err(e) => e,
    };
    let msg = err.to_string();
    match &err {
        Error::RigSyntax { path, .. } => assert_eq!(path, Path::new(RIG_PATH), "{msg}"),
        other => panic!("expected Error::RigSyntax, got {other:?} ({msg})"),
    }
    assert!(msg.contains(RIG_PATH), "message does not name the file: {msg}");
    for n in needles {
        assert!(msg.contains(n), "message does not mention `{n}`: {msg}");
    }
    msg
}

fn assert_mat_close(a: DMat3, b: DMat3, tol: f64) {
    let err = (a - b).to_cols_array().iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(err <= tol, "matrices differ by {err:e}:\n{a:?}\n{b:?}");
}

// ---------------------------------------------------------------------------------------------
// Rig TOML

#[test]
fn rig_base_is_valid() {
    let rig = parse(&base_toml()).expect("the base rig must load");
    assert_eq!(rig.cameras.len(), 3);
    assert_eq!(rig.principal().name, "right");
    assert_eq!(rig.grid.quantization, Quantization::Proportional);
    assert_eq!(rig.grid.cells, 20);
    assert_eq!(rig.cameras[1].depth_scale, 0.0001);
    // Default depth scale when omitted.
    assert_eq!(rig.cameras[2].depth_scale, 0.001);
    // `rotation` holds the rows of world_from_camera's rotation.
    let r = rig.cameras[1].world_from_camera.rotation;
    assert_eq!(r.row(0), DVec3::new(0.0, 0.0, -1.0));
    assert_eq!(r.row(1), DVec3::new(1.0, 0.0, 0.0));
    assert_eq!(r.row(2), DVec3::new(0.0, -1.0, 0.0));
    assert_eq!(rig.robot_tolerance.absolute, 0.02);
    assert_eq!(rig.robot_tolerance.per_metre2, 0.004);
    let w = rig.workspace.expect("workspace");
    assert_eq!(w.min, DVec3::new(-1.0, -1.5, 0.0));
}

#[test]
fn rig_missing_file_is_io_error_naming_the_file() {
    let dir = TempDir::new("rig-missing");
    let path = dir.path("absent.toml");
    let err = Rig::load(&path).expect_err("a missing rig file must be an error");
    assert!(matches!(&err, Error::Io { path: p, .. } if p == &path), "{err:?}");
    assert!(err.to_string().contains(&path.display().to_string()), "{err}");
}

#[test]
fn rig_load_reads_a_file_and_names_it_in_errors() {
    let dir = TempDir::new("rig-load");
    let path = dir.path("rig.toml");
    std::fs::write(&path, base_toml()).unwrap();
    let rig = Rig::load(&path).expect("valid rig file");
    assert_eq!(rig, parse(&base_toml()).unwrap());
    std::fs::write(&path, edit("fx = 8.0", "fx = 0.0")).unwrap();
    let err = Rig::load(&path).expect_err("fx = 0 must be refused");
    let msg = err.to_string();
    assert!(matches!(&err, Error::RigField { path: p, .. } if p == &path), "{err:?}");
    assert!(
        msg.contains(&path.display().to_string()) && msg.contains("`fx`") && msg.contains("camera `left`"),
        "{msg}"
    );
}

#[test]
fn rig_not_toml() {
    expect_rig_syntax("this is [[not toml", &["TOML"]);
    expect_rig_syntax("[grid\nd_min = 0.5", &["TOML"]);
    // Binary garbage.
    expect_rig_syntax("\u{0}\u{1}\u{2}garbage = = =", &["TOML"]);
}

#[test]
fn rig_missing_grid_table() {
    let text = base_toml();
    let start = text.find("[grid]").unwrap();
    let end = text.find("[workspace]").unwrap();
    let without = format!("{}{}", &text[..start], &text[end..]);
    expect_rig_syntax(&without, &["grid"]);
}

#[test]
fn rig_missing_grid_field() {
    expect_rig_syntax(&edit("delta_d = 0.05\n", ""), &["delta_d"]);
    expect_rig_syntax(&edit("cells = 20\n", ""), &["cells"]);
}

#[test]
fn rig_missing_camera_field_names_the_camera() {
    // `fx` of camera `left` is missing: the message must say which camera lacks it.
    expect_rig_field(&edit("fx = 8.0\n", ""), Some("left"), "fx");
    expect_rig_field(&edit("translation = [1.5, 0.25, 1.0]\n", ""), Some("left"), "translation");
}

#[test]
fn rig_unknown_field() {
    expect_rig_syntax(&edit("cells = 20\n", "cells = 20\ncell_size = 3\n"), &["cell_size"]);
    expect_rig_syntax(&format!("{}\n[extra]\nx = 1\n", base_toml()), &["extra"]);
}

#[test]
fn rig_unknown_camera_field_names_the_camera() {
    expect_rig_field(&edit("fy = 9.0\n", "fy = 9.0\nfz = 1.0\n"), Some("left"), "fz");
}

#[test]
fn rig_wrong_value_type() {
    expect_rig_syntax(&edit("cells = 20", "cells = -3"), &["cells"]);
    expect_rig_syntax(&edit("cells = 20", "cells = \"twenty\""), &["cells"]);
    expect_rig_syntax(&edit("quantization = \"proportional\"", "quantization = \"log\""), &["log"]);
}

#[test]
fn rig_d_min_out_of_range() {
    for v in ["0.0", "-0.5", "nan", "inf", "-inf"] {
        let msg = expect_rig_field(&edit("d_min = 0.5", &format!("d_min = {v}")), None, "grid.d_min");
        assert!(!msg.contains("camera `"), "a grid error must not name a camera: {msg}");
    }
}

#[test]
fn rig_delta_d_out_of_range() {
    for v in ["0.0", "-0.05", "nan", "inf"] {
        expect_rig_field(&edit("delta_d = 0.05", &format!("delta_d = {v}")), None, "grid.delta_d");
    }
}

#[test]
fn rig_zero_cells() {
    expect_rig_field(&edit("cells = 20", "cells = 0"), None, "grid.cells");
}

#[test]
fn rig_too_many_cells_or_overflowing_far_depth() {
    expect_rig_field(&edit("cells = 20", "cells = 70000"), None, "grid.cells");
    // Proportional cells with q = 1 + 1e300: the far depth overflows to infinity.
    expect_rig_field(&edit("delta_d = 0.05", "delta_d = 1e300"), None, "grid.cells");
}

#[test]
fn rig_workspace_min_not_below_max() {
    // Equal on one axis.
    expect_rig_field(&edit("max = [1.0, 1.5, 2.0]", "max = [1.0, -1.5, 2.0]"), None, "workspace");
    // Swapped on one axis.
    expect_rig_field(&edit("max = [1.0, 1.5, 2.0]", "max = [1.0, 1.5, -2.0]"), None, "workspace");
    // Non-finite.
    expect_rig_field(&edit("max = [1.0, 1.5, 2.0]", "max = [1.0, inf, 2.0]"), None, "workspace");
    expect_rig_field(&edit("min = [-1.0, -1.5, 0.0]", "min = [nan, -1.5, 0.0]"), None, "workspace");
}

#[test]
fn rig_negative_robot_tolerance() {
    expect_rig_field(&edit("tolerance = 0.02", "tolerance = -0.02"), None, "robot.tolerance");
    expect_rig_field(&edit("tolerance_per_m2 = 0.004", "tolerance_per_m2 = nan"), None, "robot.tolerance_per_m2");
}

#[test]
fn rig_noise_and_detection_capability_default_and_read() {
    let rig = parse(&base_toml()).unwrap();
    assert_eq!(rig.noise, vec![DepthNoise::default(); 3]);
    assert_eq!(rig.detection_capability, depthgrid::rig::DEFAULT_DETECTION_CAPABILITY);
    let text = format!(
        "detection_capability = 0.1\n{}",
        edit("name = \"left\"", "name = \"left\"\nnoise = { a = 0.002, k = 2.5 }")
    );
    let rig = parse(&text).unwrap();
    assert_eq!(rig.detection_capability, 0.1);
    assert_eq!(rig.noise[1], DepthNoise { a: 0.002, b: DepthNoise::default().b, k: 2.5 });
    assert_eq!(rig.noise[0], DepthNoise::default());
    // A `[camera.noise]` table belongs to the camera above it.
    let text = format!("{}\n[camera.noise]\nb = 0.003\n", base_toml());
    assert_eq!(parse(&text).unwrap().noise[2].b, 0.003);
}

#[test]
fn rig_bad_noise_names_the_camera_and_field() {
    let with = |noise: &str| edit("name = \"left\"", &format!("name = \"left\"\nnoise = {noise}"));
    expect_rig_field(&with("{ a = -0.001 }"), Some("left"), "noise.a");
    expect_rig_field(&with("{ b = nan }"), Some("left"), "noise.b");
    expect_rig_field(&with("{ k = inf }"), Some("left"), "noise.k");
    expect_rig_field(&with("0.01"), Some("left"), "noise");
}

#[test]
fn rig_bad_detection_capability() {
    for bad in ["0.0", "-0.05", "nan", "inf"] {
        expect_rig_field(&format!("detection_capability = {bad}\n{}", base_toml()), None, "detection_capability");
    }
}

#[test]
fn rig_no_cameras() {
    let text = base_toml();
    let cut = text.find("[[camera]]").unwrap();
    expect_rig_field(&text[..cut], None, "camera");
}

#[test]
fn rig_duplicate_camera_names() {
    let msg = expect_rig_field(&edit("name = \"top\"", "name = \"right\""), Some("right"), "name");
    assert!(msg.contains("two cameras") || msg.contains("duplicate"), "{msg}");
}

#[test]
fn rig_bad_camera_name() {
    expect_rig_field(&edit("name = \"left\"", "name = \"\""), Some("#1"), "name");
    expect_rig_field(&edit("name = \"left\"", "name = \"../left\""), Some("../left"), "name");
}

#[test]
fn rig_zero_width_or_height() {
    expect_rig_field(&edit("width = 6", "width = 0"), Some("left"), "width");
    expect_rig_field(&edit("height = 4", "height = 0"), Some("left"), "height");
    expect_rig_field(&edit("width = 6", "width = 100000"), Some("left"), "width");
}

#[test]
fn rig_focal_length_not_positive() {
    for v in ["0.0", "-8.0", "nan", "inf"] {
        expect_rig_field(&edit("fx = 8.0", &format!("fx = {v}")), Some("left"), "fx");
    }
    expect_rig_field(&edit("fy = 9.0", "fy = 0.0"), Some("left"), "fy");
}

#[test]
fn rig_non_finite_principal_point() {
    for v in ["nan", "inf", "-inf"] {
        expect_rig_field(&edit("cx = 2.5", &format!("cx = {v}")), Some("left"), "cx");
        expect_rig_field(&edit("cy = 1.5", &format!("cy = {v}")), Some("left"), "cy");
    }
}

#[test]
fn rig_depth_scale_not_positive() {
    for v in ["0.0", "-0.0001", "nan", "inf"] {
        expect_rig_field(&edit("depth_scale = 0.0001", &format!("depth_scale = {v}")), Some("left"), "depth_scale");
    }
}

#[test]
fn rig_non_finite_translation() {
    expect_rig_field(&edit("[1.5, 0.25, 1.0]", "[1.5, nan, 1.0]"), Some("left"), "translation");
    expect_rig_field(&edit("[1.5, 0.25, 1.0]", "[inf, 0.25, 1.0]"), Some("left"), "translation");
}

/// `base_toml()` with camera `left`'s rotation rows replaced by `rows`.
fn left_rotation(rows: &str) -> String {
    edit("rotation = [[0.0, 0.0, -1.0], [1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]", &format!("rotation = {rows}"))
}

#[test]
fn rig_rotation_not_orthonormal() {
    // One entry off by 1e-3.
    let msg = expect_rig_field(
        &left_rotation("[[0.0, 0.0, -1.0], [1.0, 0.001, 0.0], [0.0, -1.0, 0.0]]"),
        Some("left"),
        "rotation",
    );
    assert!(msg.contains("orthonormal"), "{msg}");
    for rows in [
        "[[0.0, 0.0, -1.001], [1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]",
        // Scaled rotation.
        "[[0.0, 0.0, -2.0], [2.0, 0.0, 0.0], [0.0, -2.0, 0.0]]",
        // Non-finite.
        "[[0.0, 0.0, nan], [1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]",
    ] {
        expect_rig_field(&left_rotation(rows), Some("left"), "rotation");
    }
}

#[test]
fn rig_rotation_is_a_reflection() {
    // Orthonormal, determinant -1.
    let msg = expect_rig_field(
        &left_rotation("[[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]"),
        Some("left"),
        "rotation",
    );
    assert!(msg.contains("determinant"), "{msg}");
    // The principal's too.
    let bad = "rotation = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]]";
    expect_rig_field(
        &edit("rotation = [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]]", bad),
        Some("right"),
        "rotation",
    );
}

#[test]
fn rig_both_rotation_and_quaternion() {
    let msg = expect_rig_field(
        &edit(
            "quaternion = [1.0, 0.0, 0.0, 0.0]",
            "quaternion = [1.0, 0.0, 0.0, 0.0]\nrotation = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]",
        ),
        Some("top"),
        "rotation",
    );
    assert!(msg.contains("quaternion"), "{msg}");
}

#[test]
fn rig_neither_rotation_nor_quaternion() {
    let msg = expect_rig_field(&edit("quaternion = [1.0, 0.0, 0.0, 0.0]\n", ""), Some("top"), "rotation");
    assert!(msg.contains("missing") && msg.contains("quaternion"), "{msg}");
}

#[test]
fn rig_zero_or_non_finite_quaternion() {
    expect_rig_field(
        &edit("quaternion = [1.0, 0.0, 0.0, 0.0]", "quaternion = [0.0, 0.0, 0.0, 0.0]"),
        Some("top"),
        "quaternion",
    );
    expect_rig_field(
        &edit("quaternion = [1.0, 0.0, 0.0, 0.0]", "quaternion = [1e-12, 0.0, 0.0, 0.0]"),
        Some("top"),
        "quaternion",
    );
    expect_rig_field(
        &edit("quaternion = [1.0, 0.0, 0.0, 0.0]", "quaternion = [nan, 0.0, 0.0, 0.0]"),
        Some("top"),
        "quaternion",
    );
    expect_rig_field(
        &edit("quaternion = [1.0, 0.0, 0.0, 0.0]", "quaternion = [1.0, inf, 0.0, 0.0]"),
        Some("top"),
        "quaternion",
    );
    // Wrong length: the camera and the field are named.
    expect_rig_field(
        &edit("quaternion = [1.0, 0.0, 0.0, 0.0]", "quaternion = [1.0, 0.0, 0.0]"),
        Some("top"),
        "quaternion",
    );
}

#[test]
fn rig_unnormalized_quaternion_is_normalized() {
    // [w, x, y, z] = 2 * (cos 45°, 0, sin 45°, 0) * sqrt 2: 90° about y.
    let rig = parse(&edit("quaternion = [1.0, 0.0, 0.0, 0.0]", "quaternion = [2.0, 0.0, 2.0, 0.0]"))
        .expect("non-unit quaternion is accepted");
    let r = rig.camera("top").unwrap().world_from_camera.rotation;
    let expected = DMat3::from_cols(DVec3::new(0.0, 0.0, -1.0), DVec3::new(0.0, 1.0, 0.0), DVec3::new(1.0, 0.0, 0.0));
    assert_mat_close(r, expected, 1e-12);
    assert!((r.determinant() - 1.0).abs() < 1e-12);
    // A general one: 120° about (1, 1, 1)/sqrt 3 is q = (1/2, 1/2, 1/2, 1/2); scaled by 5.
    let rig = parse(&edit("quaternion = [1.0, 0.0, 0.0, 0.0]", "quaternion = [2.5, 2.5, 2.5, 2.5]")).unwrap();
    let r = rig.camera("top").unwrap().world_from_camera.rotation;
    // Cyclic permutation x -> y -> z -> x.
    assert_mat_close(r, DMat3::from_cols(DVec3::Y, DVec3::Z, DVec3::X), 1e-12);
    // Slightly off unit length too.
    let rig = parse(&edit("quaternion = [1.0, 0.0, 0.0, 0.0]", "quaternion = [1.001, 0.0, 0.0, 0.0]")).unwrap();
    assert_mat_close(rig.camera("top").unwrap().world_from_camera.rotation, DMat3::IDENTITY, 1e-12);
}

#[test]
fn rig_round_trips_through_toml() {
    let rig = parse(&base_toml()).unwrap();
    let text = rig.to_toml();
    let back = Rig::from_toml(&text, Path::new("roundtrip.toml")).unwrap_or_else(|e| panic!("{e}\n{text}"));
    assert_eq!(back, rig, "{text}");

    // Awkward floats, a general rotation, no workspace, uniform quantization.
    let q = "quaternion = [0.3, -0.7, 0.2, 0.61]";
    let text = edit("quaternion = [1.0, 0.0, 0.0, 0.0]", q)
        .replace("[0.0, 1.5, 1.0]", "[1e-7, -3.3333333333333335, 12345678.9]")
        .replace("fx = 7.0", "fx = 0.30000000000000004")
        .replace("quantization = \"proportional\"", "quantization = \"uniform\"")
        .replace("delta_d = 0.05", "delta_d = 1e-5");
    let start = text.find("[workspace]").unwrap();
    let end = text.find("[robot]").unwrap();
    let text = format!("{}{}", &text[..start], &text[end..]);
    let rig = parse(&text).unwrap();
    assert_eq!(rig.workspace, None);
    assert_eq!(rig.grid.quantization, Quantization::Uniform);
    let out = rig.to_toml();
    let back = Rig::from_toml(&out, Path::new("roundtrip.toml")).unwrap_or_else(|e| panic!("{e}\n{out}"));
    assert_eq!(back, rig, "{out}");
    // And the output is stable.
    assert_eq!(back.to_toml(), out);
}

// ---------------------------------------------------------------------------------------------
// Frames

/// Principal `right` 8x6 (scale 1 mm) and secondary `left` 6x4 (scale 0.1 mm).
fn frame_rig() -> Rig {
    let rig = parse(&base_toml()).unwrap();
    Rig { cameras: rig.cameras[..2].to_vec(), ..rig }
}

fn write_png(path: &Path, width: u32, height: u32, color: png::ColorType, depth: png::BitDepth, data: &[u8]) {
    let file = std::fs::File::create(path).unwrap();
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), width, height);
    enc.set_color(color);
    enc.set_depth(depth);
    let mut w = enc.write_header().unwrap();
    w.write_image_data(data).unwrap();
    w.finish().unwrap();
}

fn write_png16(path: &Path, width: u32, height: u32, values: &[u16]) {
    assert_eq!(values.len(), (width * height) as usize);
    let data: Vec<u8> = values.iter().flat_map(|v| v.to_be_bytes()).collect();
    write_png(path, width, height, png::ColorType::Grayscale, png::BitDepth::Sixteen, &data);
}

fn write_exr(path: &Path, width: usize, height: usize, channels: Vec<(&str, exr::prelude::FlatSamples)>) {
    use exr::prelude::*;
    let list: Vec<AnyChannel<FlatSamples>> = channels.into_iter().map(|(n, s)| AnyChannel::new(n, s)).collect();
    let image = Image::from_channels((width, height), AnyChannels::sort(SmallVec::from_vec(list)));
    image.write().non_parallel().to_file(path).unwrap();
}

/// Asserts an `Error::Frame` for `camera` whose message names `path` and contains `needles`.
#[track_caller]
fn expect_frame_err<T: std::fmt::Debug>(r: Result<T, Error>, path: &Path, camera: &str, needles: &[&str]) -> String {
    let err = match r {
        Ok(v) => {
            panic!("accepted bad frame input (expected an error for camera `{camera}`): {v:?}")
        }
        Err(e) => e,
    };
    let msg = err.to_string();
    match &err {
        Error::Frame { path: p, camera: c, message } => {
            assert_eq!(p, path, "wrong path in: {msg}");
            assert_eq!(c, camera, "wrong camera in: {msg}");
            assert!(!message.trim().is_empty());
        }
        other => panic!("expected Error::Frame, got {other:?} ({msg})"),
    }
    assert!(msg.contains(&path.display().to_string()), "message does not name the file: {msg}");
    assert!(msg.contains(&format!("camera `{camera}`")), "message does not name the camera: {msg}");
    for n in needles {
        assert!(msg.contains(n), "message does not mention `{n}`: {msg}");
    }
    msg
}

fn valid_frame_dir(tag: &str) -> TempDir {
    let dir = TempDir::new(tag);
    write_png16(&dir.path("right.png"), 8, 6, &[1500; 48]);
    write_png16(&dir.path("left.png"), 6, 4, &[20000; 24]);
    dir
}

#[test]
fn frame_load_dir_valid_png_applies_each_cameras_depth_scale() {
    let rig = frame_rig();
    let dir = TempDir::new("frame-valid");
    let mut right: Vec<u16> = (0..48).map(|i| 1000 + i as u16).collect();
    right[5] = 1234;
    right[7] = 0;
    right[8] = 65535;
    write_png16(&dir.path("right.png"), 8, 6, &right);
    write_png16(&dir.path("left.png"), 6, 4, &[12340; 24]);
    let frame = Frame::load_dir(&rig, &dir.0).expect("valid frame");
    assert_eq!(frame.cameras.len(), 2);
    let d = &frame.cameras[0].depth;
    assert_eq!((d.width, d.height), (8, 6));
    // Row-major: index 5 is (5, 0).
    assert!((d.at(5, 0) - 1.234f32).abs() <= 1e-6, "{}", d.at(5, 0));
    assert!((d.metres[5] - 1.234f32).abs() <= 1e-6);
    assert_eq!(d.at(7, 0), 0.0);
    assert!((d.at(0, 1) - 65.535f32).abs() <= 1e-5, "{}", d.at(0, 1));
    assert!((d.at(1, 1) - 1.009f32).abs() <= 1e-6);
    assert_eq!(d.valid_count(), 47);
    // Left's scale is 0.1 mm per unit.
    let l = &frame.cameras[1].depth;
    assert!(l.metres.iter().all(|&v| (v - 1.234f32).abs() <= 1e-6), "{:?}", l.metres);
    assert!(frame.cameras.iter().all(|c| c.robot.is_none()));
}

#[test]
fn frame_load_depth_png_applies_depth_scale() {
    let dir = TempDir::new("depth-scale");
    let path = dir.path("cam.png");
    write_png16(&path, 2, 1, &[1234, 1]);
    let img = load_depth(&path, "cam", 2, 1, 0.001).unwrap();
    assert!((img.metres[0] - 1.234f32).abs() <= 1e-6 * 1.234, "{}", img.metres[0]);
    assert!((img.metres[1] - 0.001f32).abs() <= 1e-9);
    let img = load_depth(&path, "cam", 2, 1, 0.0005).unwrap();
    assert!((img.metres[0] - 0.617f32).abs() <= 1e-6, "{}", img.metres[0]);
}

#[test]
fn frame_load_dir_missing_file() {
    let rig = frame_rig();
    let dir = TempDir::new("frame-missing");
    expect_frame_err(Frame::load_dir(&rig, &dir.0), &dir.0, "right", &["right.png"]);
    write_png16(&dir.path("right.png"), 8, 6, &[1500; 48]);
    expect_frame_err(Frame::load_dir(&rig, &dir.0), &dir.0, "left", &["left.png"]);
    // A directory that does not exist.
    let nowhere = dir.path("nowhere");
    expect_frame_err(Frame::load_dir(&rig, &nowhere), &nowhere, "right", &["right.png"]);
}

#[test]
fn frame_load_depth_missing_file() {
    let dir = TempDir::new("depth-missing");
    let path = dir.path("gone.png");
    let r = load_depth(&path, "right", 8, 6, 0.001);
    match r {
        Err(Error::Frame { .. }) | Err(Error::Io { .. }) => {}
        other => panic!("expected an error for a missing file, got {other:?}"),
    }
    let msg = load_depth(&path, "right", 8, 6, 0.001).unwrap_err().to_string();
    assert!(msg.contains(&path.display().to_string()), "{msg}");
}

#[test]
fn frame_wrong_image_size() {
    let rig = frame_rig();
    let dir = valid_frame_dir("frame-size");
    let path = dir.path("left.png");
    write_png16(&path, 4, 6, &[20000; 24]);
    expect_frame_err(Frame::load_dir(&rig, &dir.0), &path, "left", &["4x6", "6x4"]);
    expect_frame_err(load_depth(&path, "left", 6, 4, 0.001), &path, "left", &["4x6", "6x4"]);
}

#[test]
fn frame_8bit_png() {
    let rig = frame_rig();
    let dir = valid_frame_dir("frame-8bit");
    let path = dir.path("right.png");
    write_png(&path, 8, 6, png::ColorType::Grayscale, png::BitDepth::Eight, &[100u8; 48]);
    expect_frame_err(Frame::load_dir(&rig, &dir.0), &path, "right", &["16-bit"]);
}

#[test]
fn frame_rgb16_png() {
    let rig = frame_rig();
    let dir = valid_frame_dir("frame-rgb16");
    let path = dir.path("right.png");
    write_png(&path, 8, 6, png::ColorType::Rgb, png::BitDepth::Sixteen, &[7u8; 48 * 6]);
    expect_frame_err(Frame::load_dir(&rig, &dir.0), &path, "right", &["16-bit"]);
    // Gray + alpha, 16-bit.
    write_png(&path, 8, 6, png::ColorType::GrayscaleAlpha, png::BitDepth::Sixteen, &[7u8; 48 * 4]);
    expect_frame_err(Frame::load_dir(&rig, &dir.0), &path, "right", &["16-bit"]);
}

#[test]
fn frame_truncated_png() {
    let rig = frame_rig();
    let dir = valid_frame_dir("frame-trunc");
    let path = dir.path("right.png");
    // Noisy content so that the compressed data is not tiny.
    let values: Vec<u16> = (0..48u32).map(|i| (i.wrapping_mul(2_654_435_761) >> 16) as u16).collect();
    write_png16(&path, 8, 6, &values);
    let bytes = std::fs::read(&path).unwrap();
    std::fs::write(&path, &bytes[..bytes.len() / 2]).unwrap();
    expect_frame_err(Frame::load_dir(&rig, &dir.0), &path, "right", &[]);
    // Every cut that loses anything before the final IEND chunk's CRC. (Cutting only the last
    // 4 bytes, IEND's CRC, still gives every pixel intact; the loader accepts that.)
    for n in 0..bytes.len() - 4 {
        std::fs::write(&path, &bytes[..n]).unwrap();
        let r = std::panic::catch_unwind(|| Frame::load_dir(&rig, &dir.0))
            .unwrap_or_else(|_| panic!("panicked on a PNG cut to {n} bytes"));
        expect_frame_err(r, &path, "right", &[]);
    }
    // Empty file.
    std::fs::write(&path, b"").unwrap();
    expect_frame_err(Frame::load_dir(&rig, &dir.0), &path, "right", &[]);
}

#[test]
fn frame_garbage_png() {
    let rig = frame_rig();
    let dir = valid_frame_dir("frame-garbage");
    let path = dir.path("left.png");
    std::fs::write(&path, b"this is definitely not a PNG file, just some bytes \x00\xff\x13").unwrap();
    expect_frame_err(Frame::load_dir(&rig, &dir.0), &path, "left", &["PNG"]);
}

#[test]
fn frame_unknown_extension() {
    let dir = TempDir::new("depth-ext");
    let path = dir.path("right.jpg");
    std::fs::write(&path, b"xx").unwrap();
    expect_frame_err(load_depth(&path, "right", 8, 6, 0.001), &path, "right", &[".png", ".exr"]);
}

#[test]
fn frame_exr_valid_loads_metres() {
    use exr::prelude::FlatSamples;
    let rig = frame_rig();
    let dir = valid_frame_dir("exr-valid");
    std::fs::remove_file(dir.path("left.png")).unwrap();
    let mut values: Vec<f32> = (0..24).map(|i| 0.5 + i as f32 * 0.125).collect();
    values[1] = f32::NAN;
    values[2] = -1.0;
    values[3] = f32::INFINITY;
    write_exr(&dir.path("left.exr"), 6, 4, vec![("Z", FlatSamples::F32(values.clone()))]);
    let frame = Frame::load_dir(&rig, &dir.0).expect("valid EXR frame");
    let l = &frame.cameras[1].depth;
    assert_eq!((l.width, l.height), (6, 4));
    assert_eq!(l.metres[0], 0.5);
    assert_eq!(&l.metres[1..4], &[0.0, 0.0, 0.0]);
    assert_eq!(&l.metres[4..], &values[4..]);
    assert_eq!(l.valid_count(), 21);
}

#[test]
fn frame_exr_wrong_channel() {
    use exr::prelude::FlatSamples;
    let rig = frame_rig();
    let dir = valid_frame_dir("exr-channel");
    std::fs::remove_file(dir.path("left.png")).unwrap();
    let path = dir.path("left.exr");
    write_exr(&path, 6, 4, vec![("G", FlatSamples::F32(vec![1.0; 24])), ("B", FlatSamples::F32(vec![1.0; 24]))]);
    expect_frame_err(Frame::load_dir(&rig, &dir.0), &path, "left", &["channel", "G", "B"]);
}

#[test]
fn frame_exr_non_f32_samples() {
    use exr::prelude::{FlatSamples, f16};
    let rig = frame_rig();
    let dir = valid_frame_dir("exr-f16");
    std::fs::remove_file(dir.path("left.png")).unwrap();
    let path = dir.path("left.exr");
    write_exr(&path, 6, 4, vec![("Z", FlatSamples::F16(vec![f16::from_f32(1.5); 24]))]);
    expect_frame_err(Frame::load_dir(&rig, &dir.0), &path, "left", &["f16", "32-bit float"]);
    write_exr(&path, 6, 4, vec![("Z", FlatSamples::U32(vec![1500; 24]))]);
    expect_frame_err(Frame::load_dir(&rig, &dir.0), &path, "left", &["u32"]);
}

#[test]
fn frame_exr_wrong_size_and_garbage() {
    use exr::prelude::FlatSamples;
    let rig = frame_rig();
    let dir = valid_frame_dir("exr-size");
    std::fs::remove_file(dir.path("left.png")).unwrap();
    let path = dir.path("left.exr");
    write_exr(&path, 4, 6, vec![("Z", FlatSamples::F32(vec![1.0; 24]))]);
    expect_frame_err(Frame::load_dir(&rig, &dir.0), &path, "left", &["4x6", "6x4"]);
    let bytes = std::fs::read(&path).unwrap();
    std::fs::write(&path, &bytes[..bytes.len() / 2]).unwrap();
    expect_frame_err(Frame::load_dir(&rig, &dir.0), &path, "left", &["EXR"]);
    std::fs::write(&path, b"garbage garbage garbage garbage").unwrap();
    expect_frame_err(Frame::load_dir(&rig, &dir.0), &path, "left", &["EXR"]);
}

#[test]
fn frame_robot_image_wrong_size() {
    let rig = frame_rig();
    let dir = valid_frame_dir("robot-size");
    let path = dir.path("left.robot.png");
    write_png16(&path, 6, 3, &[20000; 18]);
    expect_frame_err(Frame::load_dir(&rig, &dir.0), &path, "left", &["6x3", "6x4"]);
    // A good robot image loads.
    write_png16(&path, 6, 4, &[20000; 24]);
    let frame = Frame::load_dir(&rig, &dir.0).unwrap();
    assert!(frame.cameras[0].robot.is_none());
    assert!(frame.cameras[1].robot.as_ref().unwrap().metres.iter().all(|&v| (v - 2.0).abs() < 1e-6));
}

fn slices() -> (Vec<f32>, Vec<f32>) {
    (vec![1.0; 48], vec![2.0; 24])
}

const SLICES: &str = "<slices>";

#[test]
fn frame_from_slices_valid() {
    let rig = frame_rig();
    let (a, b) = slices();
    let f = Frame::from_slices(&rig, &[&a, &b], None).unwrap();
    assert_eq!(f.cameras[0].depth.metres, a);
    assert_eq!(f.cameras[1].depth.metres, b);
    let ra = vec![0.9f32; 48];
    let rb = vec![0.0f32; 24];
    let f = Frame::from_slices(&rig, &[&a, &b], Some(&[&ra, &rb])).unwrap();
    assert_eq!(f.cameras[0].robot.as_ref().unwrap().metres, ra);
    assert_eq!(f.cameras[1].robot.as_ref().unwrap().valid_count(), 0);
}

#[test]
fn frame_from_slices_too_few() {
    let rig = frame_rig();
    let (a, _) = slices();
    expect_frame_err(Frame::from_slices(&rig, &[&a], None), Path::new(SLICES), "right", &["1", "2"]);
    expect_frame_err(Frame::from_slices(&rig, &[], None), Path::new(SLICES), "right", &["0", "2"]);
}

#[test]
fn frame_from_slices_too_many() {
    // Three depth slices for a two-camera rig must not be silently truncated.
    let rig = frame_rig();
    let (a, b) = slices();
    let c = vec![3.0f32; 24];
    let r = Frame::from_slices(&rig, &[&a, &b, &c], None);
    let err = r.expect_err("3 depth slices for a 2-camera rig were silently accepted");
    assert!(matches!(err, Error::Frame { .. }), "{err:?}");
    assert!(err.to_string().contains('3'), "{err}");
}

#[test]
fn frame_from_slices_too_many_robot_slices() {
    let rig = frame_rig();
    let (a, b) = slices();
    let c = vec![3.0f32; 24];
    let r = Frame::from_slices(&rig, &[&a, &b], Some(&[&a, &b, &c]));
    let err = r.expect_err("3 robot slices for a 2-camera rig were silently accepted");
    assert!(matches!(err, Error::Frame { .. }), "{err:?}");
}

#[test]
fn frame_from_slices_wrong_length() {
    let rig = frame_rig();
    let (a, _) = slices();
    let short = vec![2.0f32; 23];
    expect_frame_err(Frame::from_slices(&rig, &[&a, &short], None), Path::new(SLICES), "left", &["23", "24"]);
    let long = vec![2.0f32; 49];
    expect_frame_err(Frame::from_slices(&rig, &[&long, &short], None), Path::new(SLICES), "right", &["49", "48"]);
}

#[test]
fn frame_from_slices_robot_wrong_length() {
    let rig = frame_rig();
    let (a, b) = slices();
    let rb = vec![0.0f32; 25];
    expect_frame_err(
        Frame::from_slices(&rig, &[&a, &b], Some(&[&a, &rb])),
        Path::new(SLICES),
        "left",
        &["robot", "25"],
    );
}

#[test]
fn frame_new_robot_image_wrong_size() {
    let rig = frame_rig();
    let (a, b) = slices();
    let good = |w, h, v: Vec<f32>| DepthImage::from_metres(w, h, v).unwrap();
    let cams = vec![
        CameraFrame { depth: good(8, 6, a.clone()), robot: Some(good(6, 8, vec![1.0; 48])), robot_exit: None },
        CameraFrame { depth: good(6, 4, b.clone()), robot: None, robot_exit: None },
    ];
    let src = Path::new("frame-7");
    expect_frame_err(Frame::new(&rig, cams, src), src, "right", &["robot", "6x8", "8x6"]);
    // Inconsistent image (len does not match width x height) built by hand.
    let cams = vec![
        CameraFrame { depth: DepthImage { width: 8, height: 6, metres: vec![1.0; 47] }, robot: None, robot_exit: None },
        CameraFrame { depth: good(6, 4, b), robot: None, robot_exit: None },
    ];
    expect_frame_err(Frame::new(&rig, cams, src), src, "right", &[]);
}

#[test]
fn frame_invalid_values_become_zero_and_are_counted() {
    let rig = frame_rig();
    let mut a = vec![1.0f32; 48];
    let bad = [0.0, -0.0, f32::NAN, f32::INFINITY, f32::NEG_INFINITY, -1.0, -1e-30, f32::MIN];
    for (i, v) in bad.iter().enumerate() {
        a[i * 3] = *v;
    }
    a[40] = f32::MIN_POSITIVE; // tiny but valid
    a[41] = f32::MAX; // huge but finite: valid
    let b = vec![f32::NAN; 24];
    let f = Frame::from_slices(&rig, &[&a, &b], Some(&[&a, &b])).unwrap();
    for img in [&f.cameras[0].depth, f.cameras[0].robot.as_ref().unwrap()] {
        for (i, v) in bad.iter().enumerate() {
            assert_eq!(img.metres[i * 3].to_bits(), 0.0f32.to_bits(), "value {v} at {} not stored as +0.0", i * 3);
        }
        assert_eq!(img.valid_count(), 48 - bad.len());
        assert_eq!(img.metres[40], f32::MIN_POSITIVE);
        assert_eq!(img.metres[41], f32::MAX);
    }
    assert_eq!(f.cameras[1].depth.valid_count(), 0);
    assert!(f.cameras[1].depth.metres.iter().all(|v| v.to_bits() == 0));
    // from_metres directly, and a size mismatch.
    let img = DepthImage::from_metres(2, 2, vec![f32::NAN, 1.0, -2.0, 0.5]).unwrap();
    assert_eq!(img.metres, vec![0.0, 1.0, 0.0, 0.5]);
    assert_eq!(img.valid_count(), 2);
    assert!(DepthImage::from_metres(2, 2, vec![1.0; 3]).is_none());
}

// ---------------------------------------------------------------------------------------------
// Points CSV

const CSV: &str = "/nonexistent/points.csv";

#[track_caller]
fn expect_points_err(text: &str, line: usize, needles: &[&str]) -> String {
    let err = match parse_points_csv(text, Path::new(CSV)) {
        Ok(p) => panic!("accepted bad points CSV (expected error at line {line}): {p:?}"),
        Err(e) => e,
    };
    let msg = err.to_string();
    match &err {
        Error::Points { path, line: l, .. } => {
            assert_eq!(path, Path::new(CSV));
            assert_eq!(*l, line, "wrong line number in: {msg}");
        }
        other => panic!("expected Error::Points, got {other:?} ({msg})"),
    }
    assert!(msg.contains(CSV), "message does not name the file: {msg}");
    assert!(msg.contains(&format!("line {line}")), "{msg}");
    for n in needles {
        assert!(msg.contains(n), "message does not mention `{n}`: {msg}");
    }
    msg
}

#[test]
fn points_valid() {
    let text = "id,x,y,z,rho\nhand, 0.1, -0.2, 1.5, 0.4\n\nelbow,1e-3,2,3,1\r\n";
    let pts = parse_points_csv(text, Path::new(CSV)).unwrap();
    assert_eq!(pts.len(), 2);
    assert_eq!(pts[0].id, "hand");
    assert_eq!(pts[0].position, DVec3::new(0.1, -0.2, 1.5));
    assert_eq!(pts[0].rho, 0.4);
    assert_eq!(pts[1].id, "elbow");
    assert_eq!(pts[1].rho, 1.0);
}

#[test]
fn points_empty() {
    expect_points_err("", 1, &["empty"]);
    expect_points_err("\n  \n\n", 1, &["empty"]);
    // Header only.
    expect_points_err("id,x,y,z,rho\n", 1, &["no control points"]);
}

#[test]
fn points_wrong_header() {
    expect_points_err("id,x,y,z\na,1,2,3\n", 1, &["header", "id,x,y,z,rho"]);
    expect_points_err("name,x,y,z,rho\na,1,2,3,1\n", 1, &["header"]);
    expect_points_err("a,1,2,3,1\n", 1, &["header"]);
}

#[test]
fn points_wrong_header_after_blank_lines_reports_its_line() {
    // Data lines are numbered as file lines (blank lines count); the header must be too.
    expect_points_err("\n\nid,x,y,rho\n", 3, &["header"]);
}

#[test]
fn points_wrong_field_count() {
    expect_points_err("id,x,y,z,rho\na,1,2,3,1\nb,1,2,3\n", 3, &["4 fields", "5"]);
    expect_points_err("id,x,y,z,rho\na,1,2,3,1,9\n", 2, &["6 fields"]);
    // Blank lines count in the numbering.
    expect_points_err("id,x,y,z,rho\n\na,1,2,3,1\n\n\nb,1\n", 6, &["2 fields"]);
}

#[test]
fn points_non_numeric() {
    expect_points_err("id,x,y,z,rho\na,1,abc,3,1\n", 2, &["`y`", "abc"]);
    expect_points_err("id,x,y,z,rho\na,1,2,3,1\nb,1,2,3,wide\n", 3, &["`rho`", "wide"]);
    expect_points_err("id,x,y,z,rho\na,,2,3,1\n", 2, &["`x`"]);
}

#[test]
fn points_rho_not_positive() {
    expect_points_err("id,x,y,z,rho\na,1,2,3,0\n", 2, &["rho", "`a`"]);
    expect_points_err("id,x,y,z,rho\na,1,2,3,1\nb,1,2,3,-0.5\n", 3, &["rho", "`b`"]);
    expect_points_err("id,x,y,z,rho\na,1,2,3,nan\n", 2, &["rho"]);
    expect_points_err("id,x,y,z,rho\na,1,2,3,inf\n", 2, &["rho"]);
}

#[test]
fn points_non_finite_coordinate() {
    expect_points_err("id,x,y,z,rho\na,1,2,3,1\nb,NaN,2,3,1\n", 3, &["`b`", "finite"]);
    expect_points_err("id,x,y,z,rho\na,1,2,nan,1\n", 2, &["finite"]);
    expect_points_err("id,x,y,z,rho\na,1,-inf,3,1\n", 2, &["finite"]);
}

#[test]
fn points_duplicate_id() {
    expect_points_err("id,x,y,z,rho\na,1,2,3,1\nb,1,2,3,1\n\na,4,5,6,1\n", 5, &["`a`", "twice"]);
}

#[test]
fn points_empty_id() {
    expect_points_err("id,x,y,z,rho\na,1,2,3,1\n,1,2,3,1\n", 3, &["`id`", "empty"]);
    expect_points_err("id,x,y,z,rho\n  ,1,2,3,1\n", 2, &["`id`"]);
}

#[test]
fn points_load_file() {
    let dir = TempDir::new("points");
    let path = dir.path("points.csv");
    let err = load_points_csv(&path).expect_err("missing file");
    assert!(matches!(&err, Error::Io { path: p, .. } if p == &path), "{err:?}");
    assert!(err.to_string().contains(&path.display().to_string()));
    std::fs::write(&path, "id,x,y,z,rho\na,1,2,3,1\nb,1,2,x,1\n").unwrap();
    let err = load_points_csv(&path).unwrap_err();
    assert!(matches!(&err, Error::Points { path: p, line: 3, .. } if p == &path), "{err:?}");
    assert!(err.to_string().contains(&path.display().to_string()), "{err}");
    std::fs::write(&path, "id,x,y,z,rho\na,1,2,3,1\n").unwrap();
    assert_eq!(load_points_csv(&path).unwrap().len(), 1);
    // Not UTF-8.
    std::fs::write(&path, b"id,x,y,z,rho\n\xff\xfe,1,2,3,1\n").unwrap();
    assert!(load_points_csv(&path).is_err());
}

// ---------------------------------------------------------------------------------------------
// Map files

struct MapFixture {
    dir: TempDir,
    rig: Rig,
    map: DepthGridMap,
    path: PathBuf,
    bytes: Vec<u8>,
}

fn map_fixture(tag: &str) -> MapFixture {
    let rig = parse(&base_toml()).unwrap();
    let map = DepthGridMap::build(&rig, &mut |_| {});
    let dir = TempDir::new(tag);
    let path = dir.path("rig.dgmap");
    map.save(&path).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    MapFixture { dir, rig, map, path, bytes }
}

#[track_caller]
fn expect_map_err(r: Result<DepthGridMap, Error>, path: &Path, needles: &[&str]) -> String {
    let err = match r {
        Ok(_) => panic!("accepted a bad map file (expected an error mentioning {needles:?})"),
        Err(e) => e,
    };
    let msg = err.to_string();
    match &err {
        Error::Map { path: p, .. } => assert_eq!(p, path),
        other => panic!("expected Error::Map, got {other:?} ({msg})"),
    }
    assert!(msg.contains(&path.display().to_string()), "message does not name the file: {msg}");
    for n in needles {
        assert!(msg.contains(n), "message does not mention `{n}`: {msg}");
    }
    msg
}

#[test]
fn map_save_load_round_trip() {
    let f = map_fixture("map-roundtrip");
    let back = DepthGridMap::load(&f.path, &f.rig).expect("load a saved map");
    assert!(back == f.map, "loaded map differs from the saved one");
    assert_eq!(back.secondaries().len(), 2);
    // Saving the loaded map gives the same bytes.
    let again = f.dir.path("again.dgmap");
    back.save(&again).unwrap();
    assert_eq!(std::fs::read(&again).unwrap(), f.bytes);
    // And it answers the same.
    let g = f.map.grid();
    for (s, t) in f.map.secondaries().iter().zip(back.secondaries()) {
        for gd in 0..g.cells() {
            for gy in 0..6 {
                for gx in 0..8 {
                    assert_eq!(s.footprint(gx, gy, g.near(gd), g.far(gd)), t.footprint(gx, gy, g.near(gd), g.far(gd)));
                }
            }
        }
    }
}

#[test]
fn map_missing_file() {
    let f = map_fixture("map-missing");
    let path = f.dir.path("none.dgmap");
    let err = DepthGridMap::load(&path, &f.rig).expect_err("missing map file");
    assert!(matches!(&err, Error::Io { path: p, .. } if p == &path), "{err:?}");
    assert!(err.to_string().contains(&path.display().to_string()));
}

#[test]
fn map_wrong_magic() {
    let f = map_fixture("map-magic");
    let mut bytes = f.bytes.clone();
    bytes[0] = b'X';
    std::fs::write(&f.path, &bytes).unwrap();
    expect_map_err(DepthGridMap::load(&f.path, &f.rig), &f.path, &["magic"]);
    // A PNG is not a map.
    write_png16(&f.path, 2, 2, &[1, 2, 3, 4]);
    expect_map_err(DepthGridMap::load(&f.path, &f.rig), &f.path, &["magic"]);
}

#[test]
fn map_other_version() {
    let f = map_fixture("map-version");
    for v in [0, MAP_FORMAT_VERSION + 1, u32::MAX] {
        let mut bytes = f.bytes.clone();
        bytes[8..12].copy_from_slice(&v.to_le_bytes());
        std::fs::write(&f.path, &bytes).unwrap();
        expect_map_err(DepthGridMap::load(&f.path, &f.rig), &f.path, &["version", &v.to_string()]);
    }
}

#[test]
fn map_built_for_a_different_rig() {
    let f = map_fixture("map-rig");
    // One camera moved by 1 mm.
    let mut other = f.rig.clone();
    other.cameras[2].world_from_camera.translation.x += 0.001;
    expect_map_err(DepthGridMap::load(&f.path, &other), &f.path, &["different rig"]);
    // The principal moved by 1 mm.
    let mut other = f.rig.clone();
    other.cameras[0].world_from_camera.translation.z -= 0.001;
    expect_map_err(DepthGridMap::load(&f.path, &other), &f.path, &["different rig"]);
    // Another grid.
    let mut other = f.rig.clone();
    other.grid.cells += 1;
    expect_map_err(DepthGridMap::load(&f.path, &other), &f.path, &["different rig"]);
    // A camera fewer.
    let mut other = f.rig.clone();
    other.cameras.pop();
    expect_map_err(DepthGridMap::load(&f.path, &other), &f.path, &[]);
    // Focal length changed.
    let mut other = f.rig.clone();
    other.cameras[1].intrinsics.fx *= 1.0 + 1e-9;
    expect_map_err(DepthGridMap::load(&f.path, &other), &f.path, &["different rig"]);
}

#[test]
fn map_truncated() {
    let f = map_fixture("map-trunc");
    let n = f.bytes.len();
    let mut cuts =
        vec![0, 1, 7, 8, 11, 12, 19, 20, 23, 24, 27, 28, 35, 36, 60, n / 2, n - 9, n - 8, n - 5, n - 4, n - 1];
    // Every cut inside the first 200 bytes, then a stride.
    cuts.extend(0..200.min(n));
    cuts.extend((0..n).step_by(97));
    for cut in cuts {
        std::fs::write(&f.path, &f.bytes[..cut]).unwrap();
        let r = std::panic::catch_unwind(|| DepthGridMap::load(&f.path, &f.rig));
        let r = r.unwrap_or_else(|_| panic!("load panicked on a file cut to {cut} of {n} bytes"));
        let msg = expect_map_err(r, &f.path, &[]);
        assert!(msg.contains("truncated"), "cut at {cut} of {n}: {msg}");
    }
}

#[test]
fn map_trailing_bytes() {
    let f = map_fixture("map-trailing");
    for extra in [&[0u8][..], &[1, 2, 3, 4, 5, 6, 7, 8, 9]] {
        let mut bytes = f.bytes.clone();
        bytes.extend_from_slice(extra);
        std::fs::write(&f.path, &bytes).unwrap();
        expect_map_err(DepthGridMap::load(&f.path, &f.rig), &f.path, &[&extra.len().to_string(), "bytes"]);
    }
}

#[test]
fn map_non_finite_table_refused() {
    let f = map_fixture("map-nan");
    // Header 24 bytes, then per secondary: camera u32, count u64, origin 3 f64, corner rays.
    let mut bytes = f.bytes.clone();
    let at = 24 + 4 + 8 + 24 + 8 * 5;
    bytes[at..at + 8].copy_from_slice(&f64::NAN.to_le_bytes());
    std::fs::write(&f.path, &bytes).unwrap();
    expect_map_err(DepthGridMap::load(&f.path, &f.rig), &f.path, &["camera `left`"]);
}

#[test]
fn map_non_finite_visibility_table_refused() {
    // The per-pixel visible depth intervals follow camera `left`'s corner rays: 8x6 principal
    // pixels, so 9x7 corners of 24 bytes. A NaN there must be refused like a NaN corner ray,
    // not silently make camera `left` blind to that column.
    let f = map_fixture("map-nan-visible");
    let at = 24 + 4 + 8 + 24 + 9 * 7 * 24 + 8 * 10;
    let mut bytes = f.bytes.clone();
    assert!(f32::from_le_bytes(bytes[at..at + 4].try_into().unwrap()).is_finite());
    bytes[at..at + 4].copy_from_slice(&f32::NAN.to_le_bytes());
    std::fs::write(&f.path, &bytes).unwrap();
    expect_map_err(DepthGridMap::load(&f.path, &f.rig), &f.path, &["camera `left`"]);
}

// ---------------------------------------------------------------------------------------------
// Lens distortion and depth kind (`distortion`, `depth_kind`)

const LEFT_POSE: &str = "translation = [1.5, 0.25, 1.0]";

/// The base rig with `keys` added to camera `left`.
fn left_with(keys: &str) -> String {
    edit(LEFT_POSE, &format!("{LEFT_POSE}\n{keys}"))
}

#[test]
fn rig_distortion_and_depth_kind_load_and_round_trip() {
    let text = left_with("distortion = { model = \"rational_polynomial\", coefficients = [0.4, -0.1, 0.001, -0.002, 0, 0.7, 0.05, 0.01] }")
        .replace("quaternion = [1.0, 0.0, 0.0, 0.0]", "quaternion = [1.0, 0.0, 0.0, 0.0]\ndepth_kind = \"range\"");
    let rig = parse(&text).expect("distortion and depth_kind are accepted");
    let left = rig.raw_camera("left").expect("left is distorted");
    let d = left.distortion.as_ref().unwrap();
    assert_eq!(d.model().name(), "rational_polynomial");
    assert_eq!(d.coefficients(), &[0.4, -0.1, 0.001, -0.002, 0.0, 0.7, 0.05, 0.01]);
    assert_eq!(left.depth_kind.name(), "z");
    let top = rig.raw_camera("top").expect("top measures range");
    assert!(top.distortion.is_none() && top.depth_kind.name() == "range");
    assert!(rig.raw_camera("right").is_none(), "a pinhole z camera has no remap");
    let out = rig.to_toml();
    let back = Rig::from_toml(&out, Path::new("roundtrip.toml")).unwrap_or_else(|e| panic!("{e}\n{out}"));
    assert_eq!(back, rig, "{out}");
    assert_eq!(back.to_toml(), out);
    // Explicit defaults are no remap at all.
    assert!(parse(&left_with("depth_kind = \"z\"")).unwrap().raw_cameras.is_empty());
}

#[test]
fn rig_distortion_unknown_or_missing_model() {
    let msg = expect_rig_field(
        &left_with("distortion = { model = \"brown\", coefficients = [0, 0, 0, 0, 0] }"),
        Some("left"),
        "distortion.model",
    );
    assert!(msg.contains("brown") && msg.contains("plumb_bob") && msg.contains("equidistant"), "{msg}");
    expect_rig_field(&left_with("distortion = { coefficients = [0, 0, 0, 0, 0] }"), Some("left"), "distortion.model");
    expect_rig_field(
        &left_with("distortion = { model = 5, coefficients = [0, 0, 0, 0, 0] }"),
        Some("left"),
        "distortion.model",
    );
}

#[test]
fn rig_distortion_wrong_coefficient_count() {
    for (model, n) in [("plumb_bob", 5), ("rational_polynomial", 8), ("equidistant", 4)] {
        for count in [0, n - 1, n + 1] {
            let k = vec!["0.01"; count].join(", ");
            let msg = expect_rig_field(
                &left_with(&format!("distortion = {{ model = \"{model}\", coefficients = [{k}] }}")),
                Some("left"),
                "distortion.coefficients",
            );
            assert!(msg.contains(&format!("takes {n}")) && msg.contains(&format!("got {count}")), "{msg}");
        }
    }
    expect_rig_field(&left_with("distortion = { model = \"plumb_bob\" }"), Some("left"), "distortion.coefficients");
}

#[test]
fn rig_distortion_non_finite_or_non_numeric_coefficients() {
    for v in ["nan", "inf", "-inf"] {
        let msg = expect_rig_field(
            &left_with(&format!("distortion = {{ model = \"plumb_bob\", coefficients = [0.1, 0.0, {v}, 0.0, 0.0] }}")),
            Some("left"),
            "distortion.coefficients",
        );
        assert!(msg.contains("p1") && msg.contains("finite"), "{msg}");
    }
    expect_rig_field(
        &left_with("distortion = { model = \"equidistant\", coefficients = [0.1, \"x\", 0.0, 0.0] }"),
        Some("left"),
        "distortion.coefficients",
    );
    expect_rig_field(
        &left_with("distortion = { model = \"equidistant\", coefficients = 0.1 }"),
        Some("left"),
        "distortion.coefficients",
    );
}

#[test]
fn rig_distortion_not_a_table_or_unknown_key() {
    expect_rig_field(&left_with("distortion = \"plumb_bob\""), Some("left"), "distortion");
    expect_rig_field(
        &left_with("distortion = { model = \"plumb_bob\", coefficients = [0, 0, 0, 0, 0], alpha = 0 }"),
        Some("left"),
        "distortion.alpha",
    );
}

#[test]
fn rig_unknown_depth_kind() {
    let msg = expect_rig_field(&left_with("depth_kind = \"disparity\""), Some("left"), "depth_kind");
    assert!(msg.contains("disparity") && msg.contains("range"), "{msg}");
    expect_rig_field(&left_with("depth_kind = 3"), Some("left"), "depth_kind");
}

#[test]
fn frame_remap_table_for_other_intrinsics_is_refused() {
    // The rig's cameras are public: changing a distorted camera's intrinsics after loading
    // leaves its remap table behind, and frames say so instead of remapping wrongly.
    let text = edit(
        "translation = [0.0, 0.0, 2.0]",
        "translation = [0.0, 0.0, 2.0]\ndistortion = { model = \"plumb_bob\", coefficients = [-0.1, 0.0, 0.0, 0.0, 0.0] }",
    );
    let mut rig = parse(&text).unwrap();
    rig.cameras.truncate(2);
    let (a, b) = (vec![1.0f32; 48], vec![1.0f32; 24]);
    assert!(Frame::from_slices(&rig, &[&a, &b], None).is_ok());
    rig.cameras[0].intrinsics.fx = 12.0;
    let msg =
        expect_frame_err(Frame::from_slices(&rig, &[&a, &b], None), Path::new("<slices>"), "right", &["remap table"]);
    assert!(msg.contains("intrinsics"), "{msg}");
}

/// A rig with more secondaries than the per-camera masks have bits is refused at load, naming
/// the field (a `1 << s` past 63 would have switched off the wrong camera).
#[test]
fn rig_more_cameras_than_the_masks_hold() {
    let extra = |n: usize| {
        let cameras: String = (0..n)
            .map(|k| {
                format!(
                    "\n[[camera]]\nname = \"extra{k}\"\nwidth = 4\nheight = 4\nfx = 5.0\nfy = 5.0\ncx = 1.5\ncy = 1.5\n\
                     translation = [0.0, 1.5, 1.0]\nquaternion = [1.0, 0.0, 0.0, 0.0]\n"
                )
            })
            .collect();
        base_toml() + &cameras
    };
    let max = depthgrid::rig::MAX_SECONDARIES;
    // The base rig has 3 cameras: a principal and 2 secondaries.
    assert!(parse(&extra(max - 2)).is_ok(), "{} secondaries are allowed", max);
    let msg = expect_rig_field(&extra(max - 1), None, "camera");
    assert!(msg.contains(&format!("{}", max + 2)) && msg.contains(&format!("{max} secondaries")), "{msg}");
}
