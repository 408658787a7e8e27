//! The command line.

use std::path::PathBuf;

use clap::Parser;

use crate::inputs::InputPaths;

/// Inspect a depthgrid rig: depth images, grid slices, distances and the calibration check.
/// With no input, the bundled synthetic scene.
#[derive(Debug, Parser)]
#[command(name = "depthgrid-inspector", version)]
pub struct Args {
    /// The rig (TOML).
    #[arg(long)]
    pub rig: Option<PathBuf>,
    /// A frame folder: `<camera>.png` or `.exr` per camera, `joints.csv` when the rig names a
    /// robot URDF (else `<camera>.robot.png` optional).
    #[arg(long)]
    pub frames: Option<PathBuf>,
    /// Control points (CSV `id,x,y,z,rho`).
    #[arg(long)]
    pub points: Option<PathBuf>,
    /// Render one view to this PNG and exit, without a window.
    #[arg(long)]
    pub screenshot: Option<PathBuf>,
    /// The view: cameras, slices, principal, calibration or run (default: principal, or run
    /// with `--play`).
    #[arg(long)]
    pub view: Option<String>,
    /// Window size of the screenshot (points), `WIDTHxHEIGHT`.
    #[arg(long, default_value = "1280x800")]
    pub size: String,
    /// Start in live mode (the animated bundled scene), at this animation time (seconds).
    #[arg(long)]
    pub live: Option<f64>,
    /// Play a recorded avoidance run (`avoid.csv` of `depthgrid demo --avoid`).
    #[arg(long)]
    pub play: Option<PathBuf>,
    /// Where the playback starts (seconds of the run).
    #[arg(long)]
    pub play_at: Option<f64>,
}

impl Args {
    pub fn input_paths(&self) -> InputPaths {
        InputPaths { rig: self.rig.clone(), frames: self.frames.clone(), points: self.points.clone() }
    }

    /// The `--size` as points.
    pub fn window_size(&self) -> Result<egui::Vec2, String> {
        let bad = || format!("--size must be WIDTHxHEIGHT, got `{}`", self.size);
        let (w, h) = self.size.split_once('x').ok_or_else(bad)?;
        let (w, h): (f32, f32) = (w.parse().map_err(|_| bad())?, h.parse().map_err(|_| bad())?);
        if !(w >= 200.0 && h >= 200.0 && w <= 8192.0 && h <= 8192.0) {
            return Err(bad());
        }
        Ok(egui::vec2(w, h))
    }
}
