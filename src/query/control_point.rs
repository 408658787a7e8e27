//! Control points: where the robot wants distances, and how far it looks.

use std::path::Path;

use glam::DVec3;

use crate::error::{Error, Result};

/// A point of interest in the world frame (metres) with its surveillance radius `rho` (metres).
#[derive(Clone, Debug, PartialEq)]
pub struct ControlPoint {
    pub id: String,
    pub position: DVec3,
    pub rho: f64,
}

impl ControlPoint {
    /// Checks the values a query relies on; `source` names the input in errors.
    pub fn validate(&self, source: &Path, line: usize) -> Result<()> {
        let err = |message: String| Error::Points { path: source.into(), line, message };
        if !self.position.is_finite() {
            return Err(err(format!("point `{}`: x, y, z must be finite metres, got {}", self.id, self.position)));
        }
        if !(self.rho.is_finite() && self.rho > 0.0) {
            return Err(err(format!("point `{}`: rho must be finite and > 0 m, got {}", self.id, self.rho)));
        }
        Ok(())
    }
}

/// Checks points handed over through the API (a CSV's points were checked as they were read);
/// errors name the point's position in `points`, from 1.
pub fn validate_points(points: &[ControlPoint]) -> Result<()> {
    points.iter().enumerate().try_for_each(|(n, p)| p.validate(Path::new("<control points>"), n + 1))
}

/// Reads a points CSV with the header `id,x,y,z,rho` (metres).
pub fn load_points_csv(path: &Path) -> Result<Vec<ControlPoint>> {
    let text = std::fs::read_to_string(path).map_err(|source| Error::Io { path: path.into(), source })?;
    parse_points_csv(&text, path)
}

/// Parses a points CSV; `path` only names the input in errors.
pub fn parse_points_csv(text: &str, path: &Path) -> Result<Vec<ControlPoint>> {
    let err = |line: usize, message: String| Error::Points { path: path.into(), line, message };
    let mut lines = text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty());
    let Some((header_at, header)) = lines.next() else {
        return Err(err(1, "empty file: expected the header `id,x,y,z,rho`".into()));
    };
    let columns: Vec<&str> = header.split(',').map(str::trim).collect();
    if columns != ["id", "x", "y", "z", "rho"] {
        return Err(err(header_at + 1, format!("header is `{header}`, expected `id,x,y,z,rho`")));
    }
    let mut points: Vec<ControlPoint> = Vec::new();
    for (n, line) in lines {
        let line_no = n + 1;
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if fields.len() != 5 {
            return Err(err(line_no, format!("{} fields, expected 5 (id,x,y,z,rho)", fields.len())));
        }
        let num = |i: usize, name: &str| {
            fields[i]
                .parse::<f64>()
                .map_err(|_| err(line_no, format!("field `{name}` is `{}`, not a number", fields[i])))
        };
        let point = ControlPoint {
            id: fields[0].to_string(),
            position: DVec3::new(num(1, "x")?, num(2, "y")?, num(3, "z")?),
            rho: num(4, "rho")?,
        };
        if point.id.is_empty() {
            return Err(err(line_no, "field `id` is empty".into()));
        }
        if points.iter().any(|p| p.id == point.id) {
            return Err(err(line_no, format!("id `{}` appears twice", point.id)));
        }
        point.validate(path, line_no)?;
        points.push(point);
    }
    if points.is_empty() {
        return Err(err(1, "no control points after the header".into()));
    }
    Ok(points)
}
