#![allow(dead_code, reason = "each fuzz target uses one entry point")]

//! The loaders' entry points that the fuzz targets drive, shared with `tests/malformed.rs`
//! (included there by path), so that the kept corpus runs through exactly the same calls. Each
//! returns the loader's typed error, or checks what it accepted; a panic is the bug.

use std::path::Path;
use std::sync::OnceLock;

use depthgrid::Result;
use depthgrid::frame::{DepthFormat, decode_depth};
use depthgrid::map::DepthGridMap;
use depthgrid::query::parse_points_csv;
use depthgrid::rig::Rig;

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
