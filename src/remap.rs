//! Raw camera images onto the camera's virtual pinhole camera: lens distortion removed and range
//! turned into depth, through a table built once per camera when the rig is loaded.
//!
//! The virtual camera has the raw camera's `width`, `height`, `fx`, `fy`, `cx`, `cy` and no
//! distortion, so the rig's [`Intrinsics`] describe it and the grid, the map and the query work
//! on it unchanged. (Like ROS `image_proc` with the raw camera matrix as the new one: no zoom.
//! A barrel lens sees more than the virtual camera, and its rim falls off the virtual image; a
//! pincushion lens sees less, and the virtual image's rim, which no raw pixel reaches, is
//! invalid.) The map depends on the virtual camera only, so it does not change with the lens.
//!
//! Nearest neighbour, never a blend: a blended depth lies on no surface and would clear space
//! that is occupied. Virtual pixel `j` takes the nearest depth among its *contributors*:
//!
//! - every raw pixel whose centre, undistorted, lands in `j` (forward: where the lens compresses,
//!   several raw pixels land in one virtual pixel, and all of them count);
//! - the raw pixel holding the distortion of `j`'s centre (backward: where the lens magnifies,
//!   forward mapping leaves holes between the raw pixels it places), if that raw pixel's centre
//!   lies within [`MAX_SHIFT_PX`] virtual pixels of `j`'s centre.
//!
//! An invalid raw pixel (depth 0) is the nearest of all: unknown space may be anywhere along the
//! ray, so one invalid contributor makes `j` invalid. A virtual pixel with no contributor is
//! invalid. So every valid virtual depth was measured along a ray within `MAX_SHIFT_PX` pixels of
//! the virtual pixel's centre, and is the nearest surface measured there: nearest neighbour moves
//! a surface sideways by at most that, never deeper. The robot image is copied from the same
//! raw pixel as the depth, so the pair stays one measurement.
//!
//! A `range` camera measures distance along the pixel's ray; its depth is
//! `z = range / |(x, y, 1)|` with `(x, y)` the ideal normalized coordinates of the raw pixel's
//! centre, done in the same pass (the robot image is then in range too, like the depth).

use std::sync::Arc;

use glam::DVec2;

use crate::camera::{Intrinsics, pixel_index};
use crate::distortion::{Distortion, DistortionModel};
use crate::frame::{CameraFrame, DepthImage};

/// What a camera's depth values measure (metres).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum DepthKind {
    /// The camera-frame `z` of the surface: what the grid uses.
    #[default]
    Z,
    /// The distance from the camera centre to the surface along the pixel's ray.
    Range,
}

impl DepthKind {
    /// The rig file's `depth_kind` value.
    pub fn name(self) -> &'static str {
        match self {
            DepthKind::Z => "z",
            DepthKind::Range => "range",
        }
    }

    pub fn from_name(name: &str) -> Option<Self> {
        [DepthKind::Z, DepthKind::Range].into_iter().find(|k| k.name() == name)
    }
}

/// How far (virtual pixels) the raw pixel a virtual pixel takes its depth from may lie. Forward
/// contributors are within `sqrt(2) / 2` by construction; a backward one farther than this (a
/// lens magnifying over 2.8 times) leaves the virtual pixel invalid rather than guessed.
pub const MAX_SHIFT_PX: f64 = 2.0;

/// Marks "no pixel" in the tables.
const NONE: u32 = u32::MAX;

/// What one camera delivers before the remap, and the table that takes it to the virtual
/// pinhole camera. Only cameras with a distortion or range depth have one.
#[derive(Clone, Debug, PartialEq)]
pub struct RawCamera {
    /// The rig camera's name.
    pub camera: String,
    pub distortion: Option<Distortion>,
    pub depth_kind: DepthKind,
    table: Arc<RemapTable>,
}

impl RawCamera {
    /// Builds the remap table for a camera with these intrinsics (validated by the rig).
    pub fn new(camera: &str, intrinsics: Intrinsics, distortion: Option<Distortion>, depth_kind: DepthKind) -> Self {
        let table = Arc::new(RemapTable::new(intrinsics, distortion.as_ref(), depth_kind));
        RawCamera { camera: camera.into(), distortion, depth_kind, table }
    }

    pub fn table(&self) -> &RemapTable {
        &self.table
    }

    /// The frame on the virtual camera. `intrinsics` are the rig camera's now: an error where
    /// the table was built for others, or an image has another size.
    pub fn remap(&self, intrinsics: &Intrinsics, frame: &CameraFrame) -> Result<CameraFrame, String> {
        if *intrinsics != self.table.intrinsics {
            return Err(format!(
                "the remap table was built for intrinsics {:?}, the rig camera now has {intrinsics:?}",
                self.table.intrinsics
            ));
        }
        if frame.robot_exit.is_some() {
            return Err("a robot exit depth is made on the virtual camera (crate::robot), not remapped".into());
        }
        let (depth, robot) = self.table.remap(&frame.depth, frame.robot.as_ref())?;
        Ok(CameraFrame { depth, robot, robot_exit: None })
    }
}

/// The precomputed remap of one camera (see the module doc). Indices are row-major
/// (`y * width + x`), the same for raw and virtual images.
#[derive(Clone, PartialEq)]
pub struct RemapTable {
    intrinsics: Intrinsics,
    /// Per raw pixel, the virtual pixel its centre lands in. Empty without distortion (each
    /// raw pixel is its virtual pixel).
    forward: Vec<u32>,
    /// Per virtual pixel, the raw pixel holding its centre's distortion. Empty without
    /// distortion.
    backward: Vec<u32>,
    /// The same contributors, laid out for the per-frame pass: per virtual pixel one of them
    /// (the backward one where there is one; `NONE`: none), then the others as `(virtual, raw)`
    /// pairs in virtual pixel order.
    first: Vec<u32>,
    more: Vec<(u32, u32)>,
    /// For range cameras, `z_per_range` of those raw pixels, in the same order (empty for `z`):
    /// the per-frame pass then reads it in sequence.
    first_z_per_range: Vec<f32>,
    more_z_per_range: Vec<f32>,
    /// Per raw pixel, `z / range = 1 / |(x, y, 1)|`. Empty for `z` cameras.
    z_per_range: Vec<f32>,
    /// The largest distance (virtual pixels) from a virtual pixel's centre to the undistorted
    /// centre of a raw pixel it takes depth from.
    max_shift_px: f64,
}

impl std::fmt::Debug for RemapTable {
    /// A summary: the tables themselves are a pixel count long.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RemapTable")
            .field("size", &(self.intrinsics.width, self.intrinsics.height))
            .field("distorted", &!self.forward.is_empty())
            .field("range", &!self.z_per_range.is_empty())
            .field("max_shift_px", &self.max_shift_px)
            .finish()
    }
}

impl RemapTable {
    pub fn new(intrinsics: Intrinsics, distortion: Option<&Distortion>, depth_kind: DepthKind) -> Self {
        let i = intrinsics;
        let (width, height) = (i.width as usize, i.height as usize);
        let n = width * height;
        // Ideal normalized coordinates of each raw pixel centre, where the model has them.
        let ideal: Vec<Option<DVec2>> = (0..n)
            .map(|k| {
                let distorted = DVec2::new(((k % width) as f64 - i.cx) / i.fx, ((k / width) as f64 - i.cy) / i.fy);
                match distortion {
                    Some(d) => d.undistort(distorted),
                    None => Some(distorted),
                }
            })
            .collect();
        let to_pixels = |p: DVec2| DVec2::new(i.fx * p.x + i.cx, i.fy * p.y + i.cy);
        let pixel =
            |u: DVec2| i.contains(u.x, u.y).then(|| pixel_index(u.y) as usize * width + pixel_index(u.x) as usize);
        let z_per_range = match depth_kind {
            DepthKind::Z => Vec::new(),
            DepthKind::Range => ideal.iter().map(|p| p.map_or(0.0, |p| 1.0 / p.extend(1.0).length()) as f32).collect(),
        };
        let Some(d) = distortion else {
            return RemapTable {
                intrinsics,
                forward: Vec::new(),
                backward: Vec::new(),
                first: Vec::new(),
                more: Vec::new(),
                first_z_per_range: Vec::new(),
                more_z_per_range: Vec::new(),
                z_per_range,
                max_shift_px: 0.0,
            };
        };
        let forward: Vec<u32> =
            ideal.iter().map(|p| p.and_then(|p| pixel(to_pixels(p))).map_or(NONE, |t| t as u32)).collect();
        let mut max_shift_px = if forward.iter().any(|&t| t != NONE) { 0.5f64.sqrt() } else { 0.0 };
        let backward = (0..n)
            .map(|k| {
                let centre = DVec2::new((k % width) as f64, (k / width) as f64);
                let p = DVec2::new((centre.x - i.cx) / i.fx, (centre.y - i.cy) / i.fy);
                // Inside the domain only: beyond the fold the distortion names a raw pixel that
                // looks elsewhere.
                if !(p.length() < d.domain().max_radius && d.jacobian(p).determinant() > 0.0) {
                    return NONE;
                }
                let Some(source) = pixel(to_pixels(d.distort(p))) else { return NONE };
                let Some(source_ideal) = ideal[source] else { return NONE };
                let shift = (to_pixels(source_ideal) - centre).length();
                if !(shift <= MAX_SHIFT_PX) {
                    return NONE;
                }
                max_shift_px = max_shift_px.max(shift);
                source as u32
            })
            .collect::<Vec<u32>>();
        let mut landing: Vec<(u32, u32)> =
            forward.iter().enumerate().filter(|(_, t)| **t != NONE).map(|(k, &t)| (t, k as u32)).collect();
        landing.sort_unstable();
        let mut first = backward.clone();
        for &(j, k) in &landing {
            if first[j as usize] == NONE {
                first[j as usize] = k;
            }
        }
        let more: Vec<(u32, u32)> = landing.into_iter().filter(|&(j, k)| first[j as usize] != k).collect();
        let (first_z_per_range, more_z_per_range) = if z_per_range.is_empty() {
            (Vec::new(), Vec::new())
        } else {
            let at = |k: u32| z_per_range.get(k as usize).copied().unwrap_or(0.0);
            (first.iter().map(|&k| at(k)).collect(), more.iter().map(|&(_, k)| at(k)).collect())
        };
        RemapTable {
            intrinsics,
            forward,
            backward,
            first,
            more,
            first_z_per_range,
            more_z_per_range,
            z_per_range,
            max_shift_px,
        }
    }

    /// The intrinsics of both the raw and the virtual camera.
    pub fn intrinsics(&self) -> &Intrinsics {
        &self.intrinsics
    }

    /// Per raw pixel, the virtual pixel its undistorted centre lands in (`None`: off the
    /// virtual image or outside the model's domain); the identity without distortion.
    pub fn forward(&self, raw: usize) -> Option<usize> {
        match self.forward.get(raw) {
            Some(&t) => (t != NONE).then_some(t as usize),
            None => (self.forward.is_empty() && raw < self.intrinsics.pixel_count()).then_some(raw),
        }
    }

    /// Per virtual pixel, the raw pixel its centre is filled from when forward mapping misses
    /// it (`None`: none within [`MAX_SHIFT_PX`]); the identity without distortion.
    pub fn backward(&self, virtual_pixel: usize) -> Option<usize> {
        match self.backward.get(virtual_pixel) {
            Some(&s) => (s != NONE).then_some(s as usize),
            None => {
                (self.backward.is_empty() && virtual_pixel < self.intrinsics.pixel_count()).then_some(virtual_pixel)
            }
        }
    }

    /// The largest distance (virtual pixels) between a virtual pixel's centre and the
    /// undistorted centre of a raw pixel it takes depth from: at most [`MAX_SHIFT_PX`].
    pub fn max_shift_px(&self) -> f64 {
        self.max_shift_px
    }

    /// Depth and robot depth (metres; the camera's [`DepthKind`]) on the virtual camera, z in
    /// metres, invalid `0.0`. Errors where an image is not the table's size.
    pub fn remap(
        &self,
        depth: &DepthImage,
        robot: Option<&DepthImage>,
    ) -> Result<(DepthImage, Option<DepthImage>), String> {
        let i = &self.intrinsics;
        for (what, image) in [("depth", Some(depth)), ("robot depth", robot)] {
            if let Some(image) = image
                && (image.width != i.width || image.height != i.height || image.metres.len() != i.pixel_count())
            {
                return Err(format!(
                    "{what} image is {}x{}, the remap table {}x{}",
                    image.width, image.height, i.width, i.height
                ));
            }
        }
        let image = |metres: Vec<f32>| DepthImage { width: i.width, height: i.height, metres };
        if self.forward.is_empty() && self.z_per_range.is_empty() {
            return Ok((depth.clone(), robot.cloned()));
        }
        if self.forward.is_empty() {
            // No distortion: range to z in place.
            let scale = |m: &DepthImage| image(m.metres.iter().zip(&self.z_per_range).map(|(r, s)| r * s).collect());
            return Ok((scale(depth), robot.map(scale)));
        }
        let robot = robot.map(|r| &r.metres[..]);
        let (depth, robot) = if self.z_per_range.is_empty() {
            self.nearest::<false>(&depth.metres, robot)
        } else {
            self.nearest::<true>(&depth.metres, robot)
        };
        Ok((image(depth), robot.map(image)))
    }

    /// Per virtual pixel, the nearest depth among its contributors (times `z / range` for a
    /// `RANGE` camera), and the robot's of the same raw pixel; `0.0` where there is none. Depths
    /// follow [`DepthImage`]'s rule (invalid is `0.0`), which is what makes an invalid
    /// contributor win. Ties keep the first.
    fn nearest<const RANGE: bool>(&self, depth: &[f32], robot: Option<&[f32]>) -> (Vec<f32>, Option<Vec<f32>>) {
        let gather = |image: &[f32]| -> Vec<f32> {
            // `NONE` is past the end: `get` turns it into 0.
            let mut out: Vec<f32> = self.first.iter().map(|&k| image.get(k as usize).copied().unwrap_or(0.0)).collect();
            if RANGE {
                for (d, s) in out.iter_mut().zip(&self.first_z_per_range) {
                    *d *= s;
                }
            }
            out
        };
        let scale = |n: usize| if RANGE { self.more_z_per_range[n] } else { 1.0 };
        let mut out = gather(depth);
        match robot {
            None => {
                for (n, &(j, k)) in self.more.iter().enumerate() {
                    let d = depth[k as usize] * scale(n);
                    let o = &mut out[j as usize];
                    if d < *o {
                        *o = d;
                    }
                }
                (out, None)
            }
            Some(robot) => {
                let mut out_robot = gather(robot);
                for (n, &(j, k)) in self.more.iter().enumerate() {
                    let s = scale(n);
                    let d = depth[k as usize] * s;
                    if d < out[j as usize] {
                        out[j as usize] = d;
                        out_robot[j as usize] = robot[k as usize] * s;
                    }
                }
                (out, Some(out_robot))
            }
        }
    }
}

/// Reads a camera's `distortion` (`{ model = "...", coefficients = [...] }`, ROS `CameraInfo`'s
/// `distortion_model` and `D`) and `depth_kind` keys; on error, the field at fault and why.
pub(crate) fn parse_raw_keys(
    distortion: Option<&toml::Value>,
    depth_kind: Option<&str>,
) -> Result<(Option<Distortion>, DepthKind), (String, String)> {
    let kind = match depth_kind {
        None => DepthKind::Z,
        Some(name) => DepthKind::from_name(name).ok_or_else(|| {
            ("depth_kind".to_string(), format!("unknown depth kind `{name}`: expected \"z\" or \"range\""))
        })?,
    };
    let Some(value) = distortion else { return Ok((None, kind)) };
    let err = |field: &str, message: String| (format!("distortion.{field}"), message);
    let table = value.as_table().ok_or_else(|| {
        (
            "distortion".to_string(),
            "must be a table: { model = \"plumb_bob\", coefficients = [k1, k2, p1, p2, k3] }".into(),
        )
    })?;
    if let Some(key) = table.keys().find(|k| !["model", "coefficients"].contains(&k.as_str())) {
        return Err(err(key, "unknown key: a distortion has `model` and `coefficients`".into()));
    }
    let names = || DistortionModel::ALL.map(|m| format!("\"{}\"", m.name())).join(", ");
    let model = match table.get("model") {
        None => return Err(err("model", format!("missing: one of {}", names()))),
        Some(toml::Value::String(s)) => DistortionModel::from_name(s)
            .ok_or_else(|| err("model", format!("unknown model `{s}`: expected one of {}", names())))?,
        Some(other) => return Err(err("model", format!("must be a string, one of {}; got {other}", names()))),
    };
    let coefficients = match table.get("coefficients") {
        None => return Err(err("coefficients", format!("missing: [{}]", model.coefficient_names().join(", ")))),
        Some(toml::Value::Array(values)) => values
            .iter()
            .map(|v| match v {
                toml::Value::Float(f) => Ok(*f),
                toml::Value::Integer(n) => Ok(*n as f64),
                other => Err(err("coefficients", format!("must be numbers, got {other}"))),
            })
            .collect::<Result<Vec<f64>, _>>()?,
        Some(other) => return Err(err("coefficients", format!("must be an array of numbers, got {other}"))),
    };
    let distortion = Distortion::new(model, &coefficients).map_err(|e| err("coefficients", e.to_string()))?;
    Ok((Some(distortion), kind))
}
