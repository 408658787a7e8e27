//! A camera rig: the cameras in order (the first is the principal), the depth grid's parameters,
//! the robot-pixel tolerance, the robot's URDF model and pose, and an optional workspace box.
//! Loaded from TOML and validated here, so that everything downstream can trust it.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use glam::{DMat3, DQuat, DVec3};
use serde::Deserialize;

use crate::camera::{Camera, Intrinsics, Pose};
use crate::error::{Error, Result};
use crate::grid::{GridParams, Quantization};
use crate::remap::{DepthKind, RawCamera};
use crate::robot::{GeometrySource, JointPositions, LoadOptions, PosedRobot, RobotModel};

/// An axis-aligned box in the world frame (metres).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    pub min: DVec3,
    pub max: DVec3,
}

impl Aabb {
    pub fn contains(&self, p: DVec3) -> bool {
        p.cmpge(self.min).all() && p.cmple(self.max).all()
    }

    pub fn corners(&self) -> [DVec3; 8] {
        std::array::from_fn(|i| {
            DVec3::new(
                if i & 1 == 0 { self.min.x } else { self.max.x },
                if i & 2 == 0 { self.min.y } else { self.max.y },
                if i & 4 == 0 { self.min.z } else { self.max.z },
            )
        })
    }
}

/// When a measured depth counts as the robot: `|measured - robot| <= tolerance(d)` with
/// `tolerance(d) = absolute + per_metre2 * d^2` (metres), growing with depth like a
/// structured-light sensor's noise.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RobotTolerance {
    pub absolute: f64,
    pub per_metre2: f64,
}

impl Default for RobotTolerance {
    fn default() -> Self {
        // 3 sigma of sigma(z) = 1.5e-3 z^2 m, plus a floor for the 1 mm quantization.
        RobotTolerance { absolute: 0.01, per_metre2: 4.5e-3 }
    }
}

impl RobotTolerance {
    pub fn at(&self, d: f64) -> f64 {
        self.absolute + self.per_metre2 * d * d
    }
}

/// A depth camera's axial noise, `sigma(z) = a + b z^2` (metres, `z` the measured depth in
/// metres), and how many sigmas the method allows for: a measured surface may be up to
/// `k sigma(m)` nearer than the measurement `m`, so the principal camera's free space ends at
/// `m - k sigma(m)` and a secondary camera clears only what lies in front of that depth.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DepthNoise {
    /// Metres: the floor where `b z^2` vanishes.
    pub a: f64,
    /// Metres per square metre: the quadratic growth of structured-light and stereo sensors.
    pub b: f64,
    /// Sigmas allowed for (dimensionless).
    pub k: f64,
}

impl Default for DepthNoise {
    /// A Kinect-like sensor. `b = 1.5e-3`: the quadratic random error of the Kinect v1
    /// (Khoshelham and Elberink, Sensors 2012: ~4 cm at 5 m), the `sigma(z)` of
    /// `scene::NoiseModel::kinect` and of [`RobotTolerance::default`]. `a = 1 mm`: the depth step
    /// of the 16-bit millimetre frames that the Kinect, RealSense, Azure Kinect and Orbbec
    /// drivers deliver. `k = 3`: as [`RobotTolerance::default`], 99.87 % of a gaussian one-sided.
    fn default() -> Self {
        DepthNoise { a: 1e-3, b: 1.5e-3, k: 3.0 }
    }
}

impl DepthNoise {
    /// An ideal sensor: exact depth, no margin (synthetic renders).
    pub const EXACT: DepthNoise = DepthNoise { a: 0.0, b: 0.0, k: 0.0 };

    /// `sigma(z)` (metres).
    pub fn sigma(&self, z: f64) -> f64 {
        self.a + self.b * z * z
    }

    /// `k sigma(z)` (metres): how much nearer than a measurement `z` the surface may be.
    pub fn margin(&self, z: f64) -> f64 {
        self.k * self.sigma(z)
    }

    /// `m - k sigma(m)` in f32, as every evidence path computes it (the GPU pass and its twin
    /// too): the depth up to which a measurement `m` (metres) shows free space, at least `0`.
    pub fn free_depth(&self, m: f32) -> f32 {
        let (a, b, k) = (self.a as f32, self.b as f32, self.k as f32);
        (m - k * (a + b * m * m)).max(0.0)
    }
}

/// The rig's detection capability by default (metres): see [`Rig::detection_capability`].
pub const DEFAULT_DETECTION_CAPABILITY: f64 = 0.05;

/// Secondary cameras a rig may have: each is one bit of
/// [`crate::query::QueryOptions::disabled_secondaries`]. The GPU path takes fewer
/// ([`crate::gpu::layout::MAX_CAMERAS`]) and says so when it is built.
pub const MAX_SECONDARIES: usize = 64;

/// A validated rig.
#[derive(Clone, Debug, PartialEq)]
pub struct Rig {
    pub cameras: Vec<Camera>,
    pub grid: GridParams,
    pub workspace: Option<Aabb>,
    pub robot_tolerance: RobotTolerance,
    /// Per camera (rig order), its depth noise.
    pub noise: Vec<DepthNoise>,
    /// The smallest object the rig must detect (metres): the diameter of the test piece, as IEC
    /// 61496 and ISO 13855 state a detection capability. Invalid regions too small to hide it are
    /// filled from their border (`crate::frame::holes`).
    pub detection_capability: f64,
    /// The cameras whose images are remapped onto their virtual pinhole camera (lens
    /// distortion, range depth) as frames are built; the others deliver pinhole `z` already.
    pub raw_cameras: Vec<RawCamera>,
    /// The robot's model, when `[robot]` names a URDF: its body along every camera ray is then
    /// known from the joint positions ([`crate::frame::Frame::with_robot_body`]).
    pub robot: Option<RigRobot>,
}

/// The rig's robot: its URDF model and where its base stands.
#[derive(Clone, Debug)]
pub struct RigRobot {
    pub model: Arc<RobotModel>,
    /// Maps base-frame points to world-frame points (metres).
    pub world_from_base: Pose,
    /// The URDF file, as loaded (the rig file's directory joined with its `urdf`).
    pub urdf: PathBuf,
    /// Geometry and `package://` directories, as loaded.
    pub options: LoadOptions,
}

impl PartialEq for RigRobot {
    /// The same file, options and pose: the same robot.
    fn eq(&self, o: &Self) -> bool {
        self.urdf == o.urdf && self.options == o.options && self.world_from_base == o.world_from_base
    }
}

impl RigRobot {
    /// Loads the URDF at `urdf` with `options`, the base at `world_from_base`.
    pub fn load(urdf: &Path, options: LoadOptions, world_from_base: Pose) -> Result<Self> {
        let model = Arc::new(RobotModel::load(urdf, &options)?);
        Ok(RigRobot { model, world_from_base, urdf: urdf.into(), options })
    }

    /// The robot at joint positions `joints` (radians or metres per joint).
    pub fn pose(&self, joints: &JointPositions) -> Result<PosedRobot> {
        self.model.pose(&self.world_from_base, joints)
    }
}

impl Rig {
    /// Builds a rig from parts, with the same checks as a file gets (`source` names it in errors).
    pub fn new(
        cameras: Vec<Camera>,
        grid: GridParams,
        workspace: Option<Aabb>,
        robot_tolerance: RobotTolerance,
        source: &Path,
    ) -> Result<Self> {
        let noise = vec![DepthNoise::default(); cameras.len()];
        let rig = Rig {
            cameras,
            grid,
            workspace,
            robot_tolerance,
            noise,
            detection_capability: DEFAULT_DETECTION_CAPABILITY,
            raw_cameras: Vec::new(),
            robot: None,
        };
        rig.validate(source)?;
        Ok(rig)
    }

    pub fn principal(&self) -> &Camera {
        &self.cameras[0]
    }

    pub fn secondaries(&self) -> &[Camera] {
        &self.cameras[1..]
    }

    pub fn camera(&self, name: &str) -> Option<&Camera> {
        self.cameras.iter().find(|c| c.name == name)
    }

    // Raw images (`crate::remap`): the virtual pinhole camera is the rig camera itself.

    /// How camera `name`'s images differ from its pinhole `z` images, if they do.
    pub fn raw_camera(&self, name: &str) -> Option<&RawCamera> {
        self.raw_cameras.iter().find(|r| r.camera == name)
    }

    /// The rig with camera `name` delivering images through `distortion` and in `depth_kind`,
    /// its remap table built here; no distortion and `z` make it a plain pinhole camera again.
    /// `source` names the rig in errors.
    pub fn with_raw_camera(
        mut self,
        name: &str,
        distortion: Option<crate::distortion::Distortion>,
        depth_kind: DepthKind,
        source: &Path,
    ) -> Result<Self> {
        let Some(camera) = self.camera(name) else {
            return Err(Error::RigField {
                path: source.into(),
                camera: Some(name.into()),
                field: "name".into(),
                message: "no camera of this name in the rig".into(),
            });
        };
        let intrinsics = camera.intrinsics;
        self.raw_cameras.retain(|r| r.camera != name);
        if distortion.is_some() || depth_kind != DepthKind::Z {
            self.raw_cameras.push(RawCamera::new(name, intrinsics, distortion, depth_kind));
        }
        Ok(self)
    }

    /// The rig with camera `name`'s depth noise set, checked like a file's (`source` names the
    /// rig in errors).
    pub fn with_noise(mut self, name: &str, noise: DepthNoise, source: &Path) -> Result<Self> {
        let Some(n) = self.cameras.iter().position(|c| c.name == name) else {
            return Err(Error::RigField {
                path: source.into(),
                camera: Some(name.into()),
                field: "name".into(),
                message: "no camera of this name in the rig".into(),
            });
        };
        self.noise[n] = noise;
        self.validate(source)?;
        Ok(self)
    }

    /// The rig with detection capability `metres`, checked like a file's.
    pub fn with_detection_capability(mut self, metres: f64, source: &Path) -> Result<Self> {
        self.detection_capability = metres;
        self.validate(source)?;
        Ok(self)
    }

    /// Camera `k`'s depth noise (rig order).
    pub fn noise_of(&self, k: usize) -> DepthNoise {
        self.noise[k]
    }

    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|source| Error::Io { path: path.into(), source })?;
        Self::from_toml(&text, path)
    }

    /// Parses rig TOML; `path` is only used to name the file in errors.
    pub fn from_toml(text: &str, path: &Path) -> Result<Self> {
        let file: RigFile =
            toml::from_str(text).map_err(|e| Error::RigSyntax { path: path.into(), message: e.to_string() })?;
        file.into_rig(path)
    }

    /// The rig as TOML that [`Rig::from_toml`] reads back to the same values.
    pub fn to_toml(&self) -> String {
        self.to_toml_in(Path::new(""))
    }

    /// [`Rig::to_toml`] for a rig file in `dir`: the robot's files under `dir` are named
    /// relative to it, as a rig file names them.
    pub fn to_toml_in(&self, dir: &Path) -> String {
        use std::fmt::Write;
        let g = &self.grid;
        let mut s = format!("detection_capability = {:?}\n\n", self.detection_capability);
        let q = match g.quantization {
            Quantization::Uniform => "uniform",
            Quantization::Proportional => "proportional",
        };
        let _ = writeln!(
            s,
            "[grid]\nd_min = {:?}\ndelta_d = {:?}\ncells = {}\nquantization = \"{q}\"\n",
            g.d_min, g.delta_d, g.cells
        );
        if let Some(w) = &self.workspace {
            let _ = writeln!(s, "[workspace]\nmin = {}\nmax = {}\n", vec3(w.min), vec3(w.max));
        }
        let t = &self.robot_tolerance;
        let _ = writeln!(s, "[robot]\ntolerance = {:?}\ntolerance_per_m2 = {:?}", t.absolute, t.per_metre2);
        if let Some(robot) = &self.robot {
            let geometry = match robot.options.geometry {
                GeometrySource::Visual => "visual",
                GeometrySource::Collision => "collision",
            };
            let r = robot.world_from_base.rotation.transpose();
            let relative = |p: &Path| p.strip_prefix(dir).unwrap_or(p).display().to_string();
            let _ = writeln!(
                s,
                "urdf = {:?}\ngeometry = \"{geometry}\"\ntranslation = {}\nrotation = [{}, {}, {}]",
                relative(&robot.urdf),
                vec3(robot.world_from_base.translation),
                vec3(r.x_axis),
                vec3(r.y_axis),
                vec3(r.z_axis)
            );
            if !robot.options.packages.is_empty() {
                let packages: Vec<String> = robot
                    .options
                    .packages
                    .iter()
                    .map(|(name, package)| format!("{name:?} = {:?}", relative(package)))
                    .collect();
                let _ = writeln!(s, "packages = {{ {} }}", packages.join(", "));
            }
        }
        s.push('\n');
        for (c, noise) in self.cameras.iter().zip(&self.noise) {
            let i = &c.intrinsics;
            let r = c.world_from_camera.rotation.transpose();
            let _ = write!(
                s,
                "[[camera]]\nname = \"{}\"\nwidth = {}\nheight = {}\nfx = {:?}\nfy = {:?}\ncx = {:?}\ncy = {:?}\ndepth_scale = {:?}\ntranslation = {}\nrotation = [{}, {}, {}]\n",
                c.name,
                i.width,
                i.height,
                i.fx,
                i.fy,
                i.cx,
                i.cy,
                c.depth_scale,
                vec3(c.world_from_camera.translation),
                vec3(r.x_axis),
                vec3(r.y_axis),
                vec3(r.z_axis)
            );
            if let Some(raw) = self.raw_camera(&c.name) {
                if let Some(d) = &raw.distortion {
                    let k: Vec<String> = d.coefficients().iter().map(|v| format!("{v:?}")).collect();
                    let _ = writeln!(
                        s,
                        "distortion = {{ model = \"{}\", coefficients = [{}] }}",
                        d.model().name(),
                        k.join(", ")
                    );
                }
                let _ = writeln!(s, "depth_kind = \"{}\"", raw.depth_kind.name());
            }
            let _ = writeln!(s, "noise = {{ a = {:?}, b = {:?}, k = {:?} }}", noise.a, noise.b, noise.k);
            s.push('\n');
        }
        s
    }

    fn validate(&self, path: &Path) -> Result<()> {
        let grid_err = |field: &str, message: String| Error::RigField {
            path: path.into(),
            camera: None,
            field: field.into(),
            message,
        };
        let g = &self.grid;
        if !(g.d_min.is_finite() && g.d_min > 0.0) {
            return Err(grid_err("grid.d_min", format!("must be a finite depth > 0 m, got {}", g.d_min)));
        }
        if !(g.delta_d.is_finite() && g.delta_d > 0.0) {
            return Err(grid_err("grid.delta_d", format!("must be a finite depth > 0 m, got {}", g.delta_d)));
        }
        if g.cells == 0 {
            return Err(grid_err("grid.cells", "must be at least 1".into()));
        }
        if g.cells > 65_535 {
            return Err(grid_err("grid.cells", format!("at most 65535 cells per ray, got {}", g.cells)));
        }
        if self.cameras.len() > MAX_SECONDARIES + 1 {
            return Err(grid_err(
                "camera",
                format!(
                    "{} cameras, at most {} (a principal and {MAX_SECONDARIES} secondaries)",
                    self.cameras.len(),
                    MAX_SECONDARIES + 1
                ),
            ));
        }
        let far = crate::grid::DepthGrid::new(*g).d_max();
        if !far.is_finite() {
            return Err(grid_err("grid.cells", "the grid's far depth overflows".into()));
        }
        if let Some(w) = &self.workspace {
            if !(w.min.is_finite() && w.max.is_finite()) {
                return Err(grid_err("workspace", "min and max must be finite".into()));
            }
            if !w.min.cmplt(w.max).all() {
                return Err(grid_err("workspace", format!("min {} must be below max {} on every axis", w.min, w.max)));
            }
        }
        let t = &self.robot_tolerance;
        if !(t.absolute.is_finite() && t.absolute >= 0.0) {
            return Err(grid_err("robot.tolerance", format!("must be finite and >= 0 m, got {}", t.absolute)));
        }
        if !(t.per_metre2.is_finite() && t.per_metre2 >= 0.0) {
            return Err(grid_err("robot.tolerance_per_m2", format!("must be finite and >= 0, got {}", t.per_metre2)));
        }
        let c = self.detection_capability;
        if !(c.is_finite() && c > 0.0) {
            return Err(grid_err("detection_capability", format!("must be a finite size > 0 m, got {c}")));
        }
        if self.noise.len() != self.cameras.len() {
            return Err(grid_err(
                "noise",
                format!("{} noise models for {} cameras", self.noise.len(), self.cameras.len()),
            ));
        }
        if self.cameras.is_empty() {
            return Err(grid_err(
                "camera",
                "the rig needs at least one [[camera]] (the first is the principal)".into(),
            ));
        }
        for (n, c) in self.cameras.iter().enumerate() {
            let err = |field: &str, message: String| Error::RigField {
                path: path.into(),
                camera: Some(if c.name.is_empty() { format!("#{n}") } else { c.name.clone() }),
                field: field.into(),
                message,
            };
            if c.name.is_empty() || !c.name.chars().all(|ch| ch.is_ascii_alphanumeric() || "_-.".contains(ch)) {
                return Err(err(
                    "name",
                    "must be non-empty letters, digits, '_', '-' or '.' (it names frame files)".into(),
                ));
            }
            if self.cameras[..n].iter().any(|o| o.name == c.name) {
                return Err(err("name", "two cameras have this name".into()));
            }
            let i = &c.intrinsics;
            if i.width == 0 || i.width > 16_384 {
                return Err(err("width", format!("must be 1..=16384 pixels, got {}", i.width)));
            }
            if i.height == 0 || i.height > 16_384 {
                return Err(err("height", format!("must be 1..=16384 pixels, got {}", i.height)));
            }
            for (field, v) in [("fx", i.fx), ("fy", i.fy)] {
                if !(v.is_finite() && v > 0.0) {
                    return Err(err(field, format!("focal length must be finite and > 0 pixels, got {v}")));
                }
            }
            for (field, v) in [("cx", i.cx), ("cy", i.cy)] {
                if !v.is_finite() {
                    return Err(err(field, format!("must be finite, got {v}")));
                }
            }
            if !(c.depth_scale.is_finite() && c.depth_scale > 0.0) {
                return Err(err("depth_scale", format!("must be finite and > 0 m per unit, got {}", c.depth_scale)));
            }
            let p = &c.world_from_camera;
            if !p.translation.is_finite() {
                return Err(err("translation", "must be three finite numbers (metres)".into()));
            }
            let r = p.rotation;
            if !r.is_finite() {
                return Err(err("rotation", "must be finite".into()));
            }
            let noise = &self.noise[n];
            for (field, v, unit) in
                [("noise.a", noise.a, "m"), ("noise.b", noise.b, "m per m^2"), ("noise.k", noise.k, "sigmas")]
            {
                if !(v.is_finite() && v >= 0.0) {
                    return Err(err(field, format!("must be finite and >= 0 {unit}, got {v}")));
                }
            }
            let off = (r.transpose() * r - DMat3::IDENTITY).to_cols_array().iter().fold(0.0f64, |m, v| m.max(v.abs()));
            if off > 1e-6 || r.determinant() < 0.0 {
                return Err(err(
                    "rotation",
                    format!(
                        "must be orthonormal with determinant +1 within 1e-6 (largest error {off:.3e}, determinant {:.6})",
                        r.determinant()
                    ),
                ));
            }
        }
        Ok(())
    }
}

fn vec3(v: DVec3) -> String {
    format!("[{:?}, {:?}, {:?}]", v.x, v.y, v.z)
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RigFile {
    detection_capability: Option<f64>,
    grid: GridFile,
    workspace: Option<WorkspaceFile>,
    robot: Option<RobotFile>,
    /// Parsed one by one, so that an error names its camera.
    #[serde(default)]
    camera: Vec<toml::Table>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct GridFile {
    d_min: f64,
    delta_d: f64,
    cells: u32,
    #[serde(default = "uniform")]
    quantization: Quantization,
}

fn uniform() -> Quantization {
    Quantization::Uniform
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct WorkspaceFile {
    min: [f64; 3],
    max: [f64; 3],
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RobotFile {
    tolerance: Option<f64>,
    tolerance_per_m2: Option<f64>,
    /// The robot's URDF, relative to the rig file.
    urdf: Option<PathBuf>,
    #[serde(default)]
    geometry: GeometrySource,
    /// `package://NAME/...` resolves to `packages.NAME/...` (relative to the rig file).
    #[serde(default)]
    packages: BTreeMap<String, PathBuf>,
    /// `world_from_base` (metres); the identity when absent.
    translation: Option<[f64; 3]>,
    rotation: Option<[[f64; 3]; 3]>,
    quaternion: Option<[f64; 4]>,
}

/// `world_from_x`'s rotation from rows or a `[w, x, y, z]` quaternion (normalized); `None` when
/// neither is given. On error, the field at fault and the message.
fn rotation_from(
    rows: Option<[[f64; 3]; 3]>,
    quaternion: Option<[f64; 4]>,
) -> std::result::Result<Option<DMat3>, (&'static str, &'static str)> {
    match (rows, quaternion) {
        (Some(rows), None) => Ok(Some(DMat3::from_cols_array_2d(&rows).transpose())),
        (None, Some([w, x, y, z])) => {
            let q = DQuat::from_xyzw(x, y, z, w);
            let len = q.length();
            if !(len.is_finite() && len > 1e-9) {
                return Err(("quaternion", "must be finite and non-zero"));
            }
            Ok(Some(DMat3::from_quat(q / len)))
        }
        (Some(_), Some(_)) => Err(("rotation", "give either `rotation` or `quaternion`, not both")),
        (None, None) => Ok(None),
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct CameraFile {
    name: String,
    width: u32,
    height: u32,
    fx: f64,
    fy: f64,
    cx: f64,
    cy: f64,
    #[serde(default = "millimetres")]
    depth_scale: f64,
    translation: [f64; 3],
    /// Rows of `world_from_camera`'s rotation.
    rotation: Option<[[f64; 3]; 3]>,
    /// `[w, x, y, z]`, normalized at load.
    quaternion: Option<[f64; 4]>,
    /// `{ model, coefficients }`, read by `crate::remap::parse_raw_keys`.
    distortion: Option<toml::Value>,
    depth_kind: Option<String>,
    noise: Option<NoiseFile>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct NoiseFile {
    a: Option<f64>,
    b: Option<f64>,
    k: Option<f64>,
}

/// Deserializes one `[[camera]]` table; on error, the field at fault and the message.
fn camera_file(table: &toml::Table) -> std::result::Result<CameraFile, (String, String)> {
    // Through text, so that the error's span finds the key even for a wrongly typed value.
    let text = toml::to_string(table).map_err(|e| ("camera".to_string(), e.to_string()))?;
    toml::from_str(&text).map_err(|e: toml::de::Error| {
        let message = e.message().to_string();
        let at_key = e.span().filter(|s| s.start > 0 && s.start < text.len()).and_then(|s| {
            let line_start = text[..s.start].rfind('\n').map_or(0, |i| i + 1);
            text[line_start..].split('=').next().map(|k| k.trim().to_string())
        });
        let named = message.split('`').nth(1).map(str::to_string);
        (named.filter(|_| message.contains("field")).or(at_key).unwrap_or_else(|| "camera".into()), message)
    })
}

fn millimetres() -> f64 {
    0.001
}

impl RigFile {
    fn into_rig(self, path: &Path) -> Result<Rig> {
        let mut cameras = Vec::with_capacity(self.camera.len());
        let mut raw = Vec::new();
        let mut noise = Vec::with_capacity(self.camera.len());
        for (n, table) in self.camera.into_iter().enumerate() {
            let label = match table.get("name") {
                Some(toml::Value::String(name)) if !name.is_empty() => name.clone(),
                _ => format!("#{n}"),
            };
            let c = camera_file(&table).map_err(|(field, message)| Error::RigField {
                path: path.into(),
                camera: Some(label.clone()),
                field,
                message,
            })?;
            let field_err = |field: &str, message: &str| Error::RigField {
                path: PathBuf::from(path),
                camera: Some(if c.name.is_empty() { format!("#{n}") } else { c.name.clone() }),
                field: field.into(),
                message: message.into(),
            };
            let rotation = match rotation_from(c.rotation, c.quaternion) {
                Ok(Some(rotation)) => rotation,
                Ok(None) => {
                    return Err(field_err(
                        "rotation",
                        "missing: give `rotation` (rows) or `quaternion` ([w, x, y, z])",
                    ));
                }
                Err((field, message)) => return Err(field_err(field, message)),
            };
            let (distortion, depth_kind) = crate::remap::parse_raw_keys(c.distortion.as_ref(), c.depth_kind.as_deref())
                .map_err(|(field, message)| field_err(&field, &message))?;
            raw.push((c.name.clone(), distortion, depth_kind));
            let d = DepthNoise::default();
            noise.push(c.noise.map_or(d, |f| DepthNoise {
                a: f.a.unwrap_or(d.a),
                b: f.b.unwrap_or(d.b),
                k: f.k.unwrap_or(d.k),
            }));
            cameras.push(Camera {
                name: c.name,
                intrinsics: Intrinsics { fx: c.fx, fy: c.fy, cx: c.cx, cy: c.cy, width: c.width, height: c.height },
                depth_scale: c.depth_scale,
                world_from_camera: Pose { rotation, translation: DVec3::from_array(c.translation) },
            });
        }
        let grid = GridParams {
            d_min: self.grid.d_min,
            delta_d: self.grid.delta_d,
            cells: self.grid.cells,
            quantization: self.grid.quantization,
        };
        let workspace = self.workspace.map(|w| Aabb { min: DVec3::from_array(w.min), max: DVec3::from_array(w.max) });
        let default = RobotTolerance::default();
        let robot_tolerance = self.robot.as_ref().map_or(default, |r| RobotTolerance {
            absolute: r.tolerance.unwrap_or(default.absolute),
            per_metre2: r.tolerance_per_m2.unwrap_or(default.per_metre2),
        });
        let mut rig = Rig::new(cameras, grid, workspace, robot_tolerance, path)?;
        rig.noise = noise;
        if let Some(r) = self.robot {
            rig.robot = robot_of(r, path)?;
        }
        rig.detection_capability = self.detection_capability.unwrap_or(DEFAULT_DETECTION_CAPABILITY);
        rig.validate(path)?;
        raw.into_iter()
            .try_fold(rig, |rig, (name, distortion, kind)| rig.with_raw_camera(&name, distortion, kind, path))
    }
}

/// The `[robot]` table's model, if it names a URDF; paths relative to the rig file `path`.
fn robot_of(r: RobotFile, path: &Path) -> Result<Option<RigRobot>> {
    let field_err = |field: &str, message: String| Error::RigField {
        path: path.into(),
        camera: None,
        field: format!("robot.{field}"),
        message,
    };
    let Some(urdf) = r.urdf else {
        let pose_given = r.translation.is_some() || r.rotation.is_some() || r.quaternion.is_some();
        if pose_given || !r.packages.is_empty() {
            return Err(field_err("urdf", "missing: the robot's pose and packages belong to its URDF".into()));
        }
        return Ok(None);
    };
    let rotation = rotation_from(r.rotation, r.quaternion)
        .map_err(|(field, message)| field_err(field, message.into()))?
        .unwrap_or(DMat3::IDENTITY);
    let translation = DVec3::from_array(r.translation.unwrap_or_default());
    if !translation.is_finite() {
        return Err(field_err("translation", format!("must be finite, got {translation}")));
    }
    if !rotation.is_finite() || !(rotation.transpose() * rotation).abs_diff_eq(DMat3::IDENTITY, 1e-6) {
        return Err(field_err("rotation", "must be a rotation (orthonormal rows)".into()));
    }
    if rotation.determinant() < 0.0 {
        return Err(field_err("rotation", "is a reflection (determinant -1), not a rotation".into()));
    }
    let dir = path.parent().unwrap_or(Path::new(""));
    let packages = r.packages.into_iter().map(|(name, p)| (name, dir.join(p))).collect();
    let options = LoadOptions { geometry: r.geometry, packages };
    RigRobot::load(&dir.join(urdf), options, Pose { rotation, translation }).map(Some)
}
