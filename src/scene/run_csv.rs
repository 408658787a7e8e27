//! An avoidance run as CSV, written by `depthgrid demo --avoid` and read back by the inspector's
//! playback: one row per control tick, seconds, metres, m/s and milliseconds.
//!
//! Header: `t_s`, then `d_<id>_m` per control point (empty when the point is clear), then
//! [`TAIL`]. Reading checks the header and every field, and names the file and line of the first
//! that is wrong.

use std::path::Path;

use glam::DVec3;

use crate::error::{Error, Result};

use super::avoid::{Run, Tick};

/// The columns after the distances.
pub const TAIL: [&str; 9] = [
    "repulsion_m_s",
    "tracking_error_m",
    "surface_distance_m",
    "query_ms",
    "frames",
    "stopped",
    "tip_x",
    "tip_y",
    "tip_z",
];

impl Run {
    /// The run as CSV (see the module).
    pub fn to_csv(&self) -> String {
        let mut s = String::from("t_s");
        for id in &self.point_ids {
            s.push_str(&format!(",d_{id}_m"));
        }
        for column in TAIL {
            s.push(',');
            s.push_str(column);
        }
        s.push('\n');
        for t in &self.ticks {
            s.push_str(&format!("{:.3}", t.t));
            for d in &t.distances {
                if d.is_finite() {
                    s.push_str(&format!(",{d:.4}"));
                } else {
                    s.push(',');
                }
            }
            s.push_str(&format!(
                ",{:.4},{:.4},{:.4},{:.3},{},{},{:.4},{:.4},{:.4}\n",
                t.repulsion,
                t.tracking_error,
                t.surface_distance,
                t.query_ms,
                t.frames,
                u8::from(t.stopped),
                t.tip.x,
                t.tip.y,
                t.tip.z
            ));
        }
        s
    }

    /// Reads a run that [`Run::to_csv`] wrote (`path` names it in errors). The wall-clock totals
    /// of rendering and submitting are not in the file and read as NaN.
    pub fn from_csv(text: &str, path: &Path) -> Result<Run> {
        let error = |line: usize, message: String| Error::Recording { path: path.to_path_buf(), line, message };
        let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l.trim_end_matches('\r')));
        let (_, header) = lines.next().ok_or_else(|| error(1, "empty file: expected the header `t_s,...`".into()))?;
        let columns: Vec<&str> = header.split(',').collect();
        let points = columns.len().checked_sub(1 + TAIL.len()).filter(|&n| n > 0);
        let valid = columns.first() == Some(&"t_s") && points.is_some_and(|n| columns[1 + n..] == TAIL);
        let Some(n) = points.filter(|_| valid) else {
            return Err(error(
                1,
                format!("the header must be `t_s`, one `d_<id>_m` per control point, then `{}`", TAIL.join(",")),
            ));
        };
        let mut point_ids = Vec::with_capacity(n);
        for column in &columns[1..=n] {
            let id = column.strip_prefix("d_").and_then(|c| c.strip_suffix("_m")).filter(|id| !id.is_empty());
            let id = id.ok_or_else(|| error(1, format!("column `{column}`: expected `d_<id>_m`")))?;
            point_ids.push(id.to_string());
        }
        let mut ticks: Vec<Tick> = Vec::new();
        for (line, row) in lines {
            if row.trim().is_empty() {
                continue;
            }
            let fields: Vec<&str> = row.split(',').collect();
            if fields.len() != columns.len() {
                return Err(error(line, format!("{} fields, the header has {}", fields.len(), columns.len())));
            }
            let number = |k: usize| -> Result<f64> {
                let v: f64 = fields[k]
                    .trim()
                    .parse()
                    .map_err(|_| error(line, format!("`{}`: `{}` is not a number", columns[k], fields[k])))?;
                if v.is_finite() { Ok(v) } else { Err(error(line, format!("`{}`: not finite", columns[k]))) }
            };
            let t = number(0)?;
            if ticks.last().is_some_and(|last| t < last.t) {
                return Err(error(line, format!("`t_s` goes back in time ({t} s)")));
            }
            // Empty: the point is clear.
            let distances = (1..=n)
                .map(|k| if fields[k].trim().is_empty() { Ok(f64::INFINITY) } else { number(k) })
                .collect::<Result<Vec<f64>>>()?;
            let tail = |i: usize| number(1 + n + i);
            let count = |i: usize| -> Result<u64> {
                let k = 1 + n + i;
                fields[k]
                    .trim()
                    .parse()
                    .map_err(|_| error(line, format!("`{}`: `{}` is not a whole number", columns[k], fields[k])))
            };
            let stopped = match count(5)? {
                0 => false,
                1 => true,
                other => return Err(error(line, format!("`stopped`: {other}, expected 0 or 1"))),
            };
            ticks.push(Tick {
                t,
                distances,
                repulsion: tail(0)?,
                tracking_error: tail(1)?,
                surface_distance: tail(2)?,
                query_ms: tail(3)?,
                frames: count(4)? as usize,
                stopped,
                tip: DVec3::new(tail(6)?, tail(7)?, tail(8)?),
            });
        }
        if ticks.is_empty() {
            return Err(error(2, "no ticks after the header".into()));
        }
        Ok(Run { ticks, point_ids, render_s: f64::NAN, submit_s: f64::NAN })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::rng::SplitMix64;

    fn random_run(rng: &mut SplitMix64) -> Run {
        let point_ids: Vec<String> = (0..9).map(|i| format!("cp{i}")).collect();
        let mut t = 0.0;
        let ticks = (0..50)
            .map(|_| {
                t += 0.002;
                Tick {
                    t,
                    distances: (0..9)
                        .map(|_| if rng.uniform() < 0.3 { f64::INFINITY } else { rng.range(0.0, 0.4) })
                        .collect(),
                    repulsion: rng.range(0.0, 0.5),
                    tracking_error: rng.range(0.0, 0.1),
                    surface_distance: rng.range(0.0, 3.0),
                    query_ms: rng.range(0.1, 3.0),
                    frames: rng.below(100),
                    stopped: rng.uniform() < 0.1,
                    tip: DVec3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(0.0, 2.0)),
                }
            })
            .collect();
        Run { ticks, point_ids, render_s: 1.0, submit_s: 1.0 }
    }

    #[test]
    fn a_written_run_reads_back_to_the_same_file() {
        let mut rng = SplitMix64::new(0xC5F);
        for _ in 0..10 {
            let text = random_run(&mut rng).to_csv();
            let back = Run::from_csv(&text, Path::new("run.csv")).unwrap();
            assert_eq!(back.to_csv(), text);
            assert_eq!(back.point_ids.len(), 9);
            assert_eq!(back.ticks.len(), 50);
        }
    }

    #[test]
    fn bad_files_name_the_line_and_column() {
        let good = random_run(&mut SplitMix64::new(3)).to_csv();
        let path = Path::new("run.csv");
        let stopped_7 = |l: &str| {
            let mut f: Vec<&str> = l.split(',').collect();
            let k = f.len() - 4;
            f[k] = "7";
            f.join(",")
        };
        let with_line = |k: usize, f: &dyn Fn(&str) -> String| {
            good.lines()
                .enumerate()
                .map(|(i, l)| if i == k { f(l) } else { l.to_string() })
                .collect::<Vec<_>>()
                .join("\n")
        };
        let cases: Vec<(String, &str)> = vec![
            (String::new(), "line 1: empty file"),
            (good.lines().next().unwrap().to_string(), "line 2: no ticks"),
            (with_line(0, &|l| l.replace("t_s", "time")), "line 1: the header must be"),
            (with_line(0, &|l| l.replace("tip_z", "tip_w")), "line 1: the header must be"),
            (with_line(0, &|l| l.replace("d_cp3_m", "cp3")), "line 1: column `cp3`"),
            (with_line(3, &|l| l.replacen(',', ",x", 1)), "line 4: `d_cp0_m`: `x"),
            (with_line(3, &|l| format!("{l},1")), "line 4: 20 fields, the header has 19"),
            (with_line(5, &|_| "0.000".to_string() + &",0".repeat(18)), "line 6: `t_s` goes back in time"),
            (with_line(2, &stopped_7), "line 3: `stopped`: 7, expected 0 or 1"),
        ];
        for (text, expected) in cases {
            let e = Run::from_csv(&text, path).unwrap_err().to_string();
            assert!(e.starts_with("run.csv: ") && e.contains(expected), "{e:?} should contain {expected:?}");
        }
    }
}
