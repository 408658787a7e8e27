//! Control points as a points file gives them: fixed in the world, or bound to a link of the
//! robot so that they follow its joints.
//!
//! The CSV header names its columns: `id,x,y,z,rho` always, `link` and `radius` optionally, in
//! any order. A row with a `link` gives `x,y,z` as the offset in that link's frame (metres);
//! without one, the world position. `radius` (metres) is the point's own size: results then add
//! `clearance = distance - radius`.

use std::path::{Path, PathBuf};

use glam::DVec3;

use crate::error::{Error, Result};
use crate::query::ControlPoint;
use crate::robot::PosedRobot;

/// Where a control point is.
#[derive(Clone, Debug, PartialEq)]
pub enum Anchor {
    /// Fixed in the world frame (metres).
    World(DVec3),
    /// At `offset` (metres) in link `link`'s frame.
    Link { link: String, offset: DVec3 },
}

/// A control point as given: its anchor, surveillance radius `rho` and optional own `radius`
/// (metres).
#[derive(Clone, Debug, PartialEq)]
pub struct PointSpec {
    pub id: String,
    pub anchor: Anchor,
    pub rho: f64,
    pub radius: Option<f64>,
    /// Its line in the file (from 1), for errors; 0 when not from a file.
    pub line: usize,
}

/// Control points read from a file, resolved against the robot's pose per frame.
#[derive(Clone, Debug, PartialEq)]
pub struct PointSet {
    pub points: Vec<PointSpec>,
    /// Names the file in errors.
    pub source: PathBuf,
}

impl PointSet {
    /// Reads a points CSV (see the module doc).
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|source| Error::Io { path: path.into(), source })?;
        Self::parse(&text, path)
    }

    /// Parses a points CSV; `path` only names the input in errors.
    pub fn parse(text: &str, path: &Path) -> Result<Self> {
        let err = |line: usize, message: String| Error::Points { path: path.into(), line, message };
        let mut lines = text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty());
        let Some((header_at, header)) = lines.next() else {
            return Err(err(
                1,
                "empty file: expected the header `id,x,y,z,rho` (and optionally `link`, `radius`)".into(),
            ));
        };
        let columns: Vec<&str> = header.split(',').map(str::trim).collect();
        let column = |name: &str| columns.iter().position(|c| *c == name);
        for c in &columns {
            if !["id", "x", "y", "z", "rho", "link", "radius"].contains(c)
                || columns.iter().filter(|o| *o == c).count() > 1
            {
                return Err(err(
                    header_at + 1,
                    format!(
                        "header column `{c}` is unknown or repeated; expected `id,x,y,z,rho` and optionally `link`, `radius`"
                    ),
                ));
            }
        }
        let [id, x, y, z, rho] = ["id", "x", "y", "z", "rho"].map(column);
        let (Some(id), Some(x), Some(y), Some(z), Some(rho)) = (id, x, y, z, rho) else {
            return Err(err(header_at + 1, format!("header is `{header}`, expected the columns `id,x,y,z,rho`")));
        };
        let (link, radius) = (column("link"), column("radius"));
        let mut points: Vec<PointSpec> = Vec::new();
        for (n, line) in lines {
            let line_no = n + 1;
            let fields: Vec<&str> = line.split(',').map(str::trim).collect();
            if fields.len() != columns.len() {
                return Err(err(line_no, format!("{} fields, expected {} ({header})", fields.len(), columns.len())));
            }
            let num = |i: usize, name: &str| {
                fields[i]
                    .parse::<f64>()
                    .map_err(|_| err(line_no, format!("field `{name}` is `{}`, not a number", fields[i])))
            };
            let position = DVec3::new(num(x, "x")?, num(y, "y")?, num(z, "z")?);
            let anchor = match link.map(|l| fields[l]).filter(|l| !l.is_empty()) {
                Some(link) => Anchor::Link { link: link.to_string(), offset: position },
                None => Anchor::World(position),
            };
            let radius = match radius.filter(|&r| !fields[r].is_empty()) {
                Some(r) => Some(num(r, "radius")?),
                None => None,
            };
            let point = PointSpec { id: fields[id].to_string(), anchor, rho: num(rho, "rho")?, radius, line: line_no };
            if point.id.is_empty() {
                return Err(err(line_no, "field `id` is empty".into()));
            }
            if points.iter().any(|p| p.id == point.id) {
                return Err(err(line_no, format!("id `{}` appears twice", point.id)));
            }
            if let Some(r) = point.radius
                && !(r.is_finite() && r >= 0.0 && r < point.rho)
            {
                return Err(err(
                    line_no,
                    format!("point `{}`: radius must be finite, >= 0 and < rho, got {r}", point.id),
                ));
            }
            ControlPoint { id: point.id.clone(), position, rho: point.rho }.validate(path, line_no)?;
            points.push(point);
        }
        if points.is_empty() {
            return Err(err(1, "no control points after the header".into()));
        }
        Ok(PointSet { points, source: path.into() })
    }

    /// World-fixed points (`radius` none).
    pub fn world(points: &[ControlPoint]) -> Self {
        let points = points
            .iter()
            .map(|p| PointSpec {
                id: p.id.clone(),
                anchor: Anchor::World(p.position),
                rho: p.rho,
                radius: None,
                line: 0,
            })
            .collect();
        PointSet { points, source: "<control points>".into() }
    }

    /// The points as a CSV that [`PointSet::parse`] reads back (numbers in Rust's shortest
    /// round-trip form): `id,link,x,y,z,rho,radius`.
    pub fn to_csv(&self) -> String {
        let mut s = String::from("id,link,x,y,z,rho,radius\n");
        for p in &self.points {
            let (link, v) = match &p.anchor {
                Anchor::World(w) => ("", *w),
                Anchor::Link { link, offset } => (link.as_str(), *offset),
            };
            let radius = p.radius.map_or(String::new(), |r| format!("{r:?}"));
            s += &format!("{},{link},{:?},{:?},{:?},{:?},{radius}\n", p.id, v.x, v.y, v.z, p.rho);
        }
        s
    }

    /// Whether some point follows a link.
    pub fn on_links(&self) -> bool {
        self.points.iter().any(|p| matches!(p.anchor, Anchor::Link { .. }))
    }

    /// The points' world positions with `robot` posed (`None`: no robot, which only world points
    /// allow): `world_from_link * offset` for a link's point.
    pub fn resolve(&self, robot: Option<&PosedRobot>) -> Result<Vec<ControlPoint>> {
        let err = |line: usize, message: String| Error::Points { path: self.source.clone(), line, message };
        let mut out = Vec::with_capacity(self.points.len());
        for p in &self.points {
            let position = match &p.anchor {
                Anchor::World(w) => *w,
                Anchor::Link { link, offset } => {
                    let Some(robot) = robot else {
                        return Err(err(
                            p.line,
                            format!("point `{}` is on link `{link}`, but the rig has no robot URDF", p.id),
                        ));
                    };
                    let Some(pose) = robot.link_pose(link) else {
                        return Err(err(p.line, format!("point `{}`: the robot has no link `{link}`", p.id)));
                    };
                    pose.transform_point(*offset)
                }
            };
            out.push(ControlPoint { id: p.id.clone(), position, rho: p.rho });
        }
        Ok(out)
    }
}
