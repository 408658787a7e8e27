//! Synthetic arms for tests and benches: a serial arm of capsule-like links on a box base, as URDF
//! primitives or as STL meshes written to a directory.

use std::fmt::Write;
use std::path::{Path, PathBuf};

use glam::DVec3;

use super::joints::JointPositions;
use crate::scene::rng::SplitMix64;

/// Link `i`'s length (metres) along its z axis; joints alternate about z and y.
/// Length of link `i` (from 0) of the synthetic arms (metres).
pub fn link_length(i: usize) -> f64 {
    0.34 - 0.03 * i as f64
}

/// Radius of link `i` (from 0) of the synthetic arms (metres).
pub fn link_radius(i: usize) -> f64 {
    0.06 - 0.005 * i as f64
}

/// The joint names of an arm of `links` moving links: `joint1`..`jointN`.
pub fn arm_joint_names(links: usize) -> Vec<String> {
    (1..=links).map(|i| format!("joint{i}")).collect()
}

/// Random joint positions in `[-limit, limit]` (radians).
pub fn random_arm_joints(links: usize, limit: f64, rng: &mut SplitMix64) -> JointPositions {
    arm_joint_names(links).into_iter().map(|n| (n, rng.range(-limit, limit))).collect()
}

/// The URDF of a serial arm: a box base, then `links` links, each a cylinder with a sphere at its
/// joint (primitives; a few thousand triangles for 6 links).
pub fn arm_urdf(links: usize) -> String {
    arm(links, |i, s| {
        let (r, l) = (link_radius(i), link_length(i));
        let _ = write!(
            s,
            r#"<visual><origin xyz="0 0 {}"/><geometry><cylinder radius="{r}" length="{l}"/></geometry></visual>
<visual><geometry><sphere radius="{}"/></geometry></visual>"#,
            l / 2.0,
            r * 1.15
        );
    })
}

/// A serial arm like [`arm_urdf`] whose links are capsule meshes of about `triangles_per_link`
/// triangles each, written to `dir` as binary STL files with the URDF beside them; returns the
/// URDF's path.
pub fn write_mesh_arm(dir: &Path, links: usize, triangles_per_link: usize) -> std::io::Result<PathBuf> {
    std::fs::create_dir_all(dir)?;
    // 2 segments (2 rings + 1) triangles, less the poles' degenerate ones.
    let segments = (triangles_per_link as f64).sqrt().round().max(8.0) as usize;
    let rings = (triangles_per_link / (4 * segments)).max(2);
    for i in 0..links {
        let (r, l) = (link_radius(i), link_length(i));
        let triangles = capsule_triangles(r, l, rings, segments, DVec3::Z * (l / 2.0));
        let mut file = std::fs::File::create(dir.join(format!("link{}.stl", i + 1)))?;
        stl_io::write_stl(&mut file, triangles.iter())?;
    }
    let urdf = arm(links, |i, s| {
        let _ = write!(s, r#"<visual><geometry><mesh filename="link{}.stl"/></geometry></visual>"#, i + 1);
    });
    let path = dir.join("arm.urdf");
    std::fs::write(&path, urdf)?;
    Ok(path)
}

/// The arm's URDF text, `visuals(i, out)` writing link `i`'s geometry.
fn arm(links: usize, mut visuals: impl FnMut(usize, &mut String)) -> String {
    let mut s = String::from(
        r#"<?xml version="1.0"?>
<robot name="arm">
<link name="base"><visual><origin xyz="0 0 0.05"/><geometry><box size="0.3 0.3 0.1"/></geometry></visual></link>
"#,
    );
    for i in 0..links {
        let _ = write!(s, r#"<link name="link{}">"#, i + 1);
        visuals(i, &mut s);
        s += "</link>\n";
        let (parent, z) = if i == 0 { ("base".to_string(), 0.1) } else { (format!("link{i}"), link_length(i - 1)) };
        let axis = if i % 2 == 0 { "0 0 1" } else { "0 1 0" };
        let _ = writeln!(
            s,
            r#"<joint name="joint{n}" type="revolute"><parent link="{parent}"/><child link="link{n}"/><origin xyz="0 0 {z}"/><axis xyz="{axis}"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>"#,
            n = i + 1
        );
    }
    s += "</robot>\n";
    s
}

/// A closed capsule surface around the z axis (radius, cylinder length, centred on `centre`) as
/// STL triangles, wound outward: `rings` rings per hemisphere, `segments` around.
fn capsule_triangles(radius: f64, length: f64, rings: usize, segments: usize, centre: DVec3) -> Vec<stl_io::Triangle> {
    // Rows of vertices from the north pole to the south pole: each hemisphere's rings, the
    // equator twice (top and bottom of the cylinder).
    let mut rows: Vec<(f64, f64)> = Vec::new(); // (ring radius, z)
    for k in 0..=rings {
        let theta = std::f64::consts::FRAC_PI_2 * k as f64 / rings as f64;
        rows.push((radius * theta.sin(), length / 2.0 + radius * theta.cos()));
    }
    for k in 0..=rings {
        let theta = std::f64::consts::FRAC_PI_2 * (1.0 + k as f64 / rings as f64);
        let ring = if k == rings { 0.0 } else { radius * theta.sin() };
        rows.push((ring, -length / 2.0 + radius * theta.cos()));
    }
    let at = |row: usize, s: usize| {
        let (rr, z) = rows[row];
        let phi = 2.0 * std::f64::consts::PI * (s % segments) as f64 / segments as f64;
        centre + DVec3::new(rr * phi.cos(), rr * phi.sin(), z)
    };
    let mut out = Vec::new();
    let mut push = |a: DVec3, b: DVec3, c: DVec3| {
        if a == b || b == c || c == a {
            return;
        }
        let n = (b - a).cross(c - a).normalize();
        let v = |p: DVec3| stl_io::Vertex::new(p.as_vec3().to_array());
        out.push(stl_io::Triangle {
            normal: stl_io::Normal::new(n.as_vec3().to_array()),
            vertices: [v(a), v(b), v(c)],
        });
    };
    for row in 0..rows.len() - 1 {
        for s in 0..segments {
            let (a, b, c, d) = (at(row, s), at(row + 1, s), at(row + 1, s + 1), at(row, s + 1));
            push(a, b, c);
            push(a, c, d);
        }
    }
    out
}
