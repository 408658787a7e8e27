//! Joint positions (radians for revolute and continuous joints, metres for prismatic ones), given
//! through the API or read from a frame's `joints.csv`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// Joint name to position (radians or metres).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct JointPositions {
    values: BTreeMap<String, f64>,
    /// The `joints.csv` they were read from and the line of each joint, for errors found later.
    source: Option<CsvSource>,
}

#[derive(Clone, Debug, PartialEq)]
struct CsvSource {
    path: PathBuf,
    lines: BTreeMap<String, usize>,
}

impl JointPositions {
    pub fn new() -> Self {
        JointPositions::default()
    }

    /// The positions with joint `joint` at `position` (set or replaced).
    pub fn with(mut self, joint: impl Into<String>, position: f64) -> Self {
        self.set(joint, position);
        self
    }

    /// Sets (or replaces) one joint's position.
    pub fn set(&mut self, joint: impl Into<String>, position: f64) {
        self.values.insert(joint.into(), position);
    }

    pub fn get(&self, joint: &str) -> Option<f64> {
        self.values.get(joint).copied()
    }

    /// In name order.
    pub fn iter(&self) -> impl Iterator<Item = (&str, f64)> {
        self.values.iter().map(|(k, v)| (k.as_str(), *v))
    }

    pub fn len(&self) -> usize {
        self.values.len()
    }

    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }

    /// The error for `joint`, naming the CSV file and line when the positions came from one, else
    /// `urdf` (the model they were checked against).
    pub(crate) fn error(&self, urdf: &Path, joint: &str, message: String) -> Error {
        match &self.source {
            Some(s) => Error::Joints {
                path: s.path.clone(),
                line: s.lines.get(joint).copied(),
                joint: Some(joint.to_string()),
                message: format!("{message} (robot {})", urdf.display()),
            },
            None => Error::Joints { path: urdf.to_path_buf(), line: None, joint: Some(joint.to_string()), message },
        }
    }
}

/// As a map of joint name to position (where they were read from is left out).
impl serde::Serialize for JointPositions {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        self.values.serialize(s)
    }
}

impl<S: Into<String>> FromIterator<(S, f64)> for JointPositions {
    fn from_iter<I: IntoIterator<Item = (S, f64)>>(iter: I) -> Self {
        JointPositions { values: iter.into_iter().map(|(k, v)| (k.into(), v)).collect(), source: None }
    }
}

/// Reads a frame's `joints.csv`: the header `joint,position`, then one `name,position` per line.
/// Whitespace around fields, blank lines and lines starting with `#` are allowed. A bad header, a
/// position that is not a finite number, a missing field or a joint named twice is an error
/// naming the file, the line and the joint.
pub fn load_joints_csv(path: &Path) -> Result<JointPositions> {
    let text = std::fs::read_to_string(path).map_err(|source| Error::Io { path: path.to_path_buf(), source })?;
    parse_joints_csv(&text, path)
}

/// Parses a `joints.csv` (see [`load_joints_csv`]); `path` names it in errors.
pub fn parse_joints_csv(text: &str, path: &Path) -> Result<JointPositions> {
    let err = |line: usize, joint: Option<&str>, message: String| Error::Joints {
        path: path.to_path_buf(),
        line: Some(line),
        joint: joint.map(str::to_string),
        message,
    };
    let mut values = BTreeMap::new();
    let mut lines = BTreeMap::new();
    let mut header = false;
    for (n, raw) in text.lines().enumerate() {
        let line_no = n + 1;
        let line = raw.trim().trim_start_matches('\u{feff}');
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if !header {
            if fields != ["joint", "position"] {
                return Err(err(line_no, None, format!("the header must be `joint,position`, got `{line}`")));
            }
            header = true;
            continue;
        }
        let [name, position] = fields[..] else {
            return Err(err(line_no, None, format!("expected `joint,position`, got {} fields", fields.len())));
        };
        if name.is_empty() {
            return Err(err(line_no, None, "the joint name is empty".into()));
        }
        let value: f64 =
            position.parse().map_err(|_| err(line_no, Some(name), format!("position `{position}` is not a number")))?;
        if !value.is_finite() {
            return Err(err(line_no, Some(name), format!("position must be finite, got {position}")));
        }
        if let Some(first) = lines.insert(name.to_string(), line_no) {
            return Err(err(line_no, Some(name), format!("given twice (first on line {first})")));
        }
        values.insert(name.to_string(), value);
    }
    if !header {
        return Err(Error::Joints {
            path: path.to_path_buf(),
            line: None,
            joint: None,
            message: "empty: the header `joint,position` is missing".into(),
        });
    }
    Ok(JointPositions { values, source: Some(CsvSource { path: path.to_path_buf(), lines }) })
}
