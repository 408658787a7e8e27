//! Depth images: one depth image per camera of the rig, and optionally the robot's own depth in
//! that camera (for case iv). Loaded from files or slices and validated here.
//!
//! Depth is the camera-frame `z` in metres. 0, NaN, ±inf and negative values are invalid, which
//! means unknown, never free; they are stored as `0.0`.

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::rig::Rig;

/// A depth image in metres, row-major (`y * width + x`), invalid pixels `0.0`.
#[derive(Clone, Debug, PartialEq)]
pub struct DepthImage {
    pub width: u32,
    pub height: u32,
    pub metres: Vec<f32>,
}

impl DepthImage {
    /// Takes metres as given and marks every non-finite or non-positive value invalid.
    pub fn from_metres(width: u32, height: u32, mut metres: Vec<f32>) -> Option<Self> {
        if metres.len() != width as usize * height as usize {
            return None;
        }
        for v in &mut metres {
            if !(v.is_finite() && *v > 0.0) {
                *v = 0.0;
            }
        }
        Some(DepthImage { width, height, metres })
    }

    pub fn at(&self, x: u32, y: u32) -> f32 {
        self.metres[y as usize * self.width as usize + x as usize]
    }

    pub fn valid_count(&self) -> usize {
        self.metres.iter().filter(|v| **v > 0.0).count()
    }
}

/// One camera's measurements for a frame.
#[derive(Clone, Debug, PartialEq)]
pub struct CameraFrame {
    /// Depth as measured, robot included.
    pub depth: DepthImage,
    /// The robot's own depth as seen by this camera (`0.0` where no robot), if known: where each
    /// pixel's ray enters the robot.
    pub robot: Option<DepthImage>,
    /// Where each pixel's ray leaves the robot again (metres, `0.0` where no robot), from the
    /// robot's geometry ([`crate::robot`]), on the virtual pinhole camera. `None` for rendered robot
    /// images: [`crate::frame::RobotShadow`] then says what lies behind the robot's surface.
    pub robot_exit: Option<DepthImage>,
}

/// A frame: one [`CameraFrame`] per rig camera, in the rig's order.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    pub cameras: Vec<CameraFrame>,
}

impl Frame {
    /// Builds a frame from images in metres, checking their sizes against the rig. The images
    /// are on the virtual pinhole cameras already (`crate::remap`): `from_slices` and `load_dir`
    /// take raw ones. `source` names the frame in errors.
    pub fn new(rig: &Rig, cameras: Vec<CameraFrame>, source: &Path) -> Result<Self> {
        let frame = Frame { cameras };
        frame.check(rig, source)?;
        Ok(frame)
    }

    /// Checks the image count and sizes against `rig` (a frame's fields are public, so one made
    /// by hand is checked where it enters the engine). `source` names the frame in errors.
    pub fn check(&self, rig: &Rig, source: &Path) -> Result<()> {
        let cameras = &self.cameras;
        if cameras.len() != rig.cameras.len() {
            return Err(Error::Frame {
                path: source.into(),
                camera: rig.principal().name.clone(),
                message: format!("{} depth images given, the rig has {} cameras", cameras.len(), rig.cameras.len()),
            });
        }
        for (c, f) in rig.cameras.iter().zip(cameras) {
            let i = &c.intrinsics;
            let images =
                [("depth", Some(&f.depth)), ("robot depth", f.robot.as_ref()), ("robot exit", f.robot_exit.as_ref())];
            for (what, img) in images {
                if let Some(img) = img
                    && (img.width != i.width || img.height != i.height || img.metres.len() != i.pixel_count())
                {
                    return Err(Error::Frame {
                        path: source.into(),
                        camera: c.name.clone(),
                        message: format!(
                            "{what} image is {}x{}, the rig says {}x{}",
                            img.width, img.height, i.width, i.height
                        ),
                    });
                }
            }
        }
        Ok(())
    }

    /// Builds a frame from raw slices in metres (`depth[k]`, optional `robot[k]`, one per rig
    /// camera), e.g. straight from a driver. Non-finite and non-positive values become invalid.
    /// Cameras with a distortion or range depth are remapped onto their virtual pinhole camera.
    pub fn from_slices(rig: &Rig, depth: &[&[f32]], robot: Option<&[&[f32]]>) -> Result<Self> {
        let source = Path::new("<slices>");
        let count_err = |what: &str, n: usize| Error::Frame {
            path: source.into(),
            camera: rig.principal().name.clone(),
            message: format!("{n} {what} slices given, the rig has {} cameras", rig.cameras.len()),
        };
        if depth.len() != rig.cameras.len() {
            return Err(count_err("depth", depth.len()));
        }
        if let Some(r) = robot
            && r.len() != rig.cameras.len()
        {
            return Err(count_err("robot depth", r.len()));
        }
        let mut cameras = Vec::with_capacity(depth.len());
        for (c, d) in rig.cameras.iter().zip(depth) {
            let k = cameras.len();
            let i = c.intrinsics;
            let image = |data: &[f32], what: &str| {
                DepthImage::from_metres(i.width, i.height, data.to_vec()).ok_or_else(|| Error::Frame {
                    path: source.into(),
                    camera: c.name.clone(),
                    message: format!(
                        "{what} slice has {} values, expected {}x{} = {}",
                        data.len(),
                        i.width,
                        i.height,
                        i.pixel_count()
                    ),
                })
            };
            let robot = match robot.and_then(|r| r.get(k)) {
                Some(r) => Some(image(r, "robot depth")?),
                None => None,
            };
            cameras.push(to_virtual(
                rig,
                c,
                CameraFrame { depth: image(d, "depth")?, robot, robot_exit: None },
                source,
            )?);
        }
        Frame::new(rig, cameras, source)
    }

    /// Loads a frames folder: the images ([`Frame::load_images`]) and, when the rig has a robot
    /// URDF, the robot's body at the joint positions of `<dir>/joints.csv`
    /// ([`Frame::with_robot_body`]), which takes the place of robot images.
    pub fn load_dir(rig: &Rig, dir: &Path) -> Result<Self> {
        let frame = Frame::load_images(rig, dir)?;
        Ok(match crate::frame::robot_body::load_robot_pose(rig, dir)? {
            Some(robot) => frame.with_robot_body(rig, &robot),
            None => frame,
        })
    }

    /// Loads `<camera>.png` or `<camera>.exr` per camera from `dir`, and `<camera>.robot.png` /
    /// `.exr` where present; remapped like [`Frame::from_slices`].
    pub fn load_images(rig: &Rig, dir: &Path) -> Result<Self> {
        let mut cameras = Vec::with_capacity(rig.cameras.len());
        for c in &rig.cameras {
            let depth = match find(dir, &c.name, "") {
                Some(path) => load_depth(&path, &c.name, c.intrinsics.width, c.intrinsics.height, c.depth_scale)?,
                None => {
                    return Err(Error::Frame {
                        path: dir.into(),
                        camera: c.name.clone(),
                        message: format!("no depth image: expected {0}.png (16-bit) or {0}.exr (32-bit float)", c.name),
                    });
                }
            };
            let robot = match find(dir, &c.name, ".robot") {
                Some(path) => Some(load_depth(&path, &c.name, c.intrinsics.width, c.intrinsics.height, c.depth_scale)?),
                None => None,
            };
            cameras.push(to_virtual(rig, c, CameraFrame { depth, robot, robot_exit: None }, dir)?);
        }
        Frame::new(rig, cameras, dir)
    }
}

/// `frame` of rig camera `c` on its virtual pinhole camera; as it is for a pinhole `z` camera.
fn to_virtual(rig: &Rig, c: &crate::camera::Camera, frame: CameraFrame, source: &Path) -> Result<CameraFrame> {
    match rig.raw_camera(&c.name) {
        None => Ok(frame),
        Some(raw) => raw.remap(&c.intrinsics, &frame).map_err(|message| Error::Frame {
            path: source.into(),
            camera: c.name.clone(),
            message,
        }),
    }
}

fn find(dir: &Path, camera: &str, suffix: &str) -> Option<PathBuf> {
    ["png", "exr"].iter().map(|ext| dir.join(format!("{camera}{suffix}.{ext}"))).find(|p| p.is_file())
}

/// A depth image file's encoding.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DepthFormat {
    /// 16-bit grayscale PNG, in units of the camera's `depth_scale` metres.
    Png16,
    /// OpenEXR with one 32-bit float channel (`Z`, `Y`, `R` or `depth`, or the only one), metres.
    ExrF32,
}

impl DepthFormat {
    /// The format a file's extension names (`.png`, `.exr`).
    pub fn from_path(path: &Path) -> Option<Self> {
        match path.extension().and_then(|e| e.to_str()) {
            Some("png") => Some(DepthFormat::Png16),
            Some("exr") => Some(DepthFormat::ExrF32),
            _ => None,
        }
    }
}

/// Loads one depth image: a 16-bit grayscale PNG (units of `depth_scale` metres) or a 32-bit
/// float EXR (metres), of `width` x `height` pixels.
pub fn load_depth(path: &Path, camera: &str, width: u32, height: u32, depth_scale: f64) -> Result<DepthImage> {
    let Some(format) = DepthFormat::from_path(path) else {
        return Err(Error::Frame {
            path: path.into(),
            camera: camera.into(),
            message: "unknown depth image type: expected .png (16-bit) or .exr (32-bit float)".into(),
        });
    };
    let bytes = std::fs::read(path).map_err(|source| Error::Io { path: path.into(), source })?;
    decode_depth(&bytes, format, depth_scale, (width, height), path, camera)
}

/// Decodes a depth image held in memory (`depth_scale`: metres per PNG unit) that must be
/// `size` (width, height) pixels: the size in the header is checked before any pixel is read,
/// so a header claiming a huge image costs nothing. `path` and `camera` name it in errors.
pub fn decode_depth(
    bytes: &[u8],
    format: DepthFormat,
    depth_scale: f64,
    size: (u32, u32),
    path: &Path,
    camera: &str,
) -> Result<DepthImage> {
    let decoded = match format {
        DepthFormat::Png16 => decode_png(bytes, depth_scale, size),
        DepthFormat::ExrF32 => decode_exr(bytes, size),
    };
    decoded.map_err(|message| Error::Frame { path: path.into(), camera: camera.into(), message })
}

fn size_error(width: impl std::fmt::Display, height: impl std::fmt::Display, size: (u32, u32)) -> String {
    format!("image is {width}x{height}, the rig says {}x{}", size.0, size.1)
}

fn decode_png(bytes: &[u8], depth_scale: f64, size: (u32, u32)) -> std::result::Result<DepthImage, String> {
    let mut decoder = png::Decoder::new(std::io::Cursor::new(bytes));
    decoder.set_transformations(png::Transformations::IDENTITY);
    let mut reader = decoder.read_info().map_err(|e| format!("not a readable PNG: {e}"))?;
    let info = reader.info();
    let (width, height, color, depth) = (info.width, info.height, info.color_type, info.bit_depth);
    if color != png::ColorType::Grayscale || depth != png::BitDepth::Sixteen {
        return Err(format!("PNG is {color:?} with {} bits per sample, expected 16-bit grayscale", depth as u8));
    }
    if (width, height) != size {
        return Err(size_error(width, height, size));
    }
    let bytes = reader.output_buffer_size().ok_or("PNG too large")?;
    let mut buf = vec![0u8; bytes];
    reader.next_frame(&mut buf).map_err(|e| format!("PNG is truncated or corrupt: {e}"))?;
    let metres = buf
        .chunks_exact(2)
        .take(width as usize * height as usize)
        .map(|b| (u16::from_be_bytes([b[0], b[1]]) as f64 * depth_scale) as f32)
        .collect();
    DepthImage::from_metres(width, height, metres).ok_or_else(|| "PNG data is shorter than its header says".into())
}

fn decode_exr(bytes: &[u8], size: (u32, u32)) -> std::result::Result<DepthImage, String> {
    // exr's reader panics on some corrupt files (fuzz: assertions on a tile's level): that is
    // the file's error, not the caller's.
    std::panic::catch_unwind(|| read_exr(bytes, size))
        .unwrap_or_else(|_| Err("not a readable EXR: the decoder failed on its data".into()))
}

fn read_exr(bytes: &[u8], size: (u32, u32)) -> std::result::Result<DepthImage, String> {
    use exr::prelude::*;
    // The reader allocates every layer's samples from the header's data window before it reads
    // them (an abort, not an error, for a huge one): the size is checked on the header first.
    let meta = exr::meta::MetaData::read_from_buffered(std::io::Cursor::new(bytes), false)
        .map_err(|e| format!("not a readable EXR: {e}"))?;
    if let Some(h) =
        meta.headers.iter().find(|h| h.layer_size.0 != size.0 as usize || h.layer_size.1 != size.1 as usize)
    {
        return Err(size_error(h.layer_size.0, h.layer_size.1, size));
    }
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .non_parallel()
        .from_buffered(std::io::Cursor::new(bytes))
        .map_err(|e| format!("not a readable EXR: {e}"))?;
    let layer = &image.layer_data;
    let size = layer.size;
    let channels = &layer.channel_data.list;
    let pick = ["Z", "Y", "R", "depth"]
        .iter()
        .find_map(|n| channels.iter().find(|c| c.name.to_string() == *n))
        .or(if channels.len() == 1 { channels.first() } else { None })
        .ok_or_else(|| {
            format!(
                "EXR has channels {:?}, expected one named Z, Y, R or depth",
                channels.iter().map(|c| c.name.to_string()).collect::<Vec<_>>()
            )
        })?;
    let metres = match &pick.sample_data {
        FlatSamples::F32(v) => v.clone(),
        other => {
            return Err(format!(
                "EXR channel `{}` holds {:?} samples, expected 32-bit float metres",
                pick.name,
                sample_kind(other)
            ));
        }
    };
    DepthImage::from_metres(size.0 as u32, size.1 as u32, metres)
        .ok_or_else(|| "EXR data does not match its size".into())
}

fn sample_kind(s: &exr::prelude::FlatSamples) -> &'static str {
    match s {
        exr::prelude::FlatSamples::F16(_) => "f16",
        exr::prelude::FlatSamples::F32(_) => "f32",
        exr::prelude::FlatSamples::U32(_) => "u32",
    }
}
