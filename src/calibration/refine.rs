//! Refine: the rig with the check's corrections applied, in memory or as rig TOML.

use std::path::Path;

use glam::DVec3;

use crate::rig::Rig;

use super::error::CalibrationError;
use super::report::CalibrationReport;

/// `rig` with each failed camera's pose corrected ([`super::CameraCheck::refinement`]); the
/// report must come from a check of this rig.
pub fn refined_rig(rig: &Rig, report: &CalibrationReport) -> Rig {
    let mut rig = rig.clone();
    for check in &report.cameras {
        if let (Some(correction), Some(camera)) =
            (check.refinement(), rig.cameras.iter_mut().find(|c| c.name == check.name))
        {
            camera.world_from_camera = correction.apply(&camera.world_from_camera);
        }
    }
    rig
}

/// The rig file `text` (read from `path`, which only names it in errors) with each failed
/// camera's `translation` and `rotation` (rows) replaced by the corrected pose and its
/// `quaternion`, if any, dropped. Every other key is kept; comments and layout are not (the
/// file is rewritten from its parsed table). The result is checked to load as a rig.
pub fn refined_rig_toml(text: &str, path: &Path, report: &CalibrationReport) -> Result<String, CalibrationError> {
    let rig = Rig::from_toml(text, path)?;
    let refined = refined_rig(&rig, report);
    let mut table: toml::Table = toml::from_str(text)
        .map_err(|e| crate::error::Error::RigSyntax { path: path.into(), message: e.to_string() })?;
    let vector = |v: DVec3| toml::Value::Array(v.to_array().iter().map(|&x| toml::Value::Float(x)).collect());
    for check in report.cameras.iter().filter(|c| c.refinement().is_some()) {
        let unknown = || CalibrationError::UnknownCamera { path: path.into(), camera: check.name.clone() };
        let camera = refined.camera(&check.name).ok_or_else(unknown)?;
        let entry = match table.get_mut("camera") {
            Some(toml::Value::Array(cameras)) => cameras
                .iter_mut()
                .filter_map(toml::Value::as_table_mut)
                .find(|t| t.get("name").and_then(toml::Value::as_str) == Some(check.name.as_str())),
            _ => None,
        }
        .ok_or_else(unknown)?;
        let pose = &camera.world_from_camera;
        // Rows of the rotation are the columns of its transpose.
        let rows = pose.rotation.transpose();
        entry.insert("translation".into(), vector(pose.translation));
        entry.insert(
            "rotation".into(),
            toml::Value::Array(vec![vector(rows.x_axis), vector(rows.y_axis), vector(rows.z_axis)]),
        );
        entry.remove("quaternion");
    }
    let out = toml::to_string(&table)
        .map_err(|e| crate::error::Error::RigSyntax { path: path.into(), message: e.to_string() })?;
    Rig::from_toml(&out, path)?;
    Ok(out)
}
