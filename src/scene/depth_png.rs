//! 16-bit grayscale depth PNGs, the format of a Kinect frame on disk.

use std::io;
use std::path::Path;

/// Depth image (metres) to 16-bit units of `depth_scale` metres: `round(z / depth_scale)`, with
/// `0` for invalid pixels and for depths beyond the 16-bit range (a sensor reports nothing there).
pub fn depth_units(depth: &[f32], depth_scale: f64) -> Vec<u16> {
    depth
        .iter()
        .map(|&z| {
            let u = (z as f64 / depth_scale).round();
            if z > 0.0 && u.is_finite() && u <= u16::MAX as f64 { u as u16 } else { 0 }
        })
        .collect()
}

/// Writes a row-major depth image (metres) as a 16-bit grayscale PNG in units of `depth_scale`.
/// Compression and filter are fixed (`Balanced`), so the same image gives the same bytes.
pub fn write_depth_png(path: &Path, depth: &[f32], width: usize, height: usize, depth_scale: f64) -> io::Result<()> {
    assert_eq!(depth.len(), width * height, "depth image is not width x height");
    let units = depth_units(depth, depth_scale);
    let mut bytes = Vec::with_capacity(units.len() * 2);
    for u in units {
        // PNG stores 16-bit samples big-endian.
        bytes.extend_from_slice(&u.to_be_bytes());
    }
    let mut png_bytes = Vec::new();
    let mut encoder = png::Encoder::new(&mut png_bytes, width as u32, height as u32);
    encoder.set_color(png::ColorType::Grayscale);
    encoder.set_depth(png::BitDepth::Sixteen);
    encoder.set_compression(png::Compression::Balanced);
    let mut writer = encoder.write_header().map_err(io::Error::other)?;
    writer.write_image_data(&bytes).map_err(io::Error::other)?;
    writer.finish().map_err(io::Error::other)?;
    std::fs::write(path, png_bytes)
}
