//! The robot in one pose: every link's `world_from_link` and all triangles in the world frame
//! (metres), flat and in f32 as the GPU takes them.

use glam::DVec3;

use super::mesh::Shell;
use crate::camera::Pose;

/// The robot posed by [`super::RobotModel::pose`].
#[derive(Clone, Debug)]
pub struct PosedRobot {
    link_names: Vec<String>,
    world_from_link: Vec<Pose>,
    /// Three per triangle, world frame (metres); closed shells' triangles counter-clockwise seen
    /// from outside.
    vertices: Vec<[f32; 3]>,
    /// The same triangles indexed: each shell's vertices once, world frame (metres).
    positions: Vec<[f32; 3]>,
    indices: Vec<[u32; 3]>,
    /// Per triangle: index into `link_names`.
    triangle_link: Vec<u32>,
    /// Per triangle: part of a closed shell (bounds a volume) or of an open one (a surface only).
    triangle_closed: Vec<bool>,
}

impl PosedRobot {
    pub(crate) fn new<'a>(links: impl Iterator<Item = (&'a str, Pose, &'a [Shell])>) -> PosedRobot {
        let mut robot = PosedRobot {
            link_names: Vec::new(),
            world_from_link: Vec::new(),
            vertices: Vec::new(),
            positions: Vec::new(),
            indices: Vec::new(),
            triangle_link: Vec::new(),
            triangle_closed: Vec::new(),
        };
        for (index, (name, world_from_link, shells)) in links.enumerate() {
            robot.link_names.push(name.to_string());
            robot.world_from_link.push(world_from_link);
            for shell in shells {
                let base = robot.positions.len() as u32;
                robot
                    .positions
                    .extend(shell.vertices.iter().map(|v| world_from_link.transform_point(*v).as_vec3().to_array()));
                for t in &shell.triangles {
                    let t = t.map(|i| base + i);
                    robot.vertices.extend(t.map(|i| robot.positions[i as usize]));
                    robot.indices.push(t);
                    robot.triangle_link.push(index as u32);
                    robot.triangle_closed.push(shell.closed);
                }
            }
        }
        robot
    }

    pub fn link_names(&self) -> &[String] {
        &self.link_names
    }

    /// `world_from_link` of the link called `name`.
    pub fn link_pose(&self, name: &str) -> Option<Pose> {
        self.link_names.iter().position(|n| n == name).map(|i| self.world_from_link[i])
    }

    pub fn triangle_count(&self) -> usize {
        self.triangle_link.len()
    }

    /// Three vertices per triangle, world frame (metres).
    pub fn vertices(&self) -> &[[f32; 3]] {
        &self.vertices
    }

    /// The triangles as shared vertices (world frame, metres) and three indices per triangle, in
    /// the order of [`Self::vertices`].
    pub fn indexed(&self) -> (&[[f32; 3]], &[[u32; 3]]) {
        (&self.positions, &self.indices)
    }

    /// Per triangle, the index of its link in [`Self::link_names`].
    pub fn triangle_links(&self) -> &[u32] {
        &self.triangle_link
    }

    /// Per triangle, whether its shell is closed (see [`super::mesh::Shell::closed`]).
    pub fn triangle_closed(&self) -> &[bool] {
        &self.triangle_closed
    }

    /// Triangle `i`'s vertices in f64.
    pub fn triangle(&self, i: usize) -> [DVec3; 3] {
        [0, 1, 2].map(|k| DVec3::from_array(self.vertices[3 * i + k].map(f64::from)))
    }

    /// The winding number of the closed shells about `p` (world frame): the number of closed
    /// shells that hold `p`, by the solid angles of their triangles (Van Oosterom & Strackee).
    pub fn winding_number(&self, p: DVec3) -> f64 {
        let mut total = 0.0;
        for i in (0..self.triangle_count()).filter(|&i| self.triangle_closed[i]) {
            let [a, b, c] = self.triangle(i).map(|v| v - p);
            let (la, lb, lc) = (a.length(), b.length(), c.length());
            let numerator = a.dot(b.cross(c));
            let denominator = la * lb * lc + a.dot(b) * lc + a.dot(c) * lb + b.dot(c) * la;
            total += 2.0 * numerator.atan2(denominator);
        }
        total / (4.0 * std::f64::consts::PI)
    }

    /// Whether `p` (world frame) is inside the robot's volume: inside some closed shell.
    pub fn contains(&self, p: DVec3) -> bool {
        self.winding_number(p) > 0.5
    }

    /// The distance (metres) from `p` to the nearest triangle, closed or open; infinite for a
    /// robot without triangles.
    pub fn distance_to_surface(&self, p: DVec3) -> f64 {
        (0..self.triangle_count())
            .map(|i| (closest_point_on_triangle(p, self.triangle(i)) - p).length())
            .fold(f64::INFINITY, f64::min)
    }
}

/// The point of triangle `[a, b, c]` nearest to `p` (Ericson, Real-Time Collision Detection 5.1.5).
fn closest_point_on_triangle(p: DVec3, [a, b, c]: [DVec3; 3]) -> DVec3 {
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return a + ab * (d1 / (d1 - d3));
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return a + ac * (d2 / (d2 - d6));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    }
    let denom = 1.0 / (va + vb + vc);
    a + ab * (vb * denom) + ac * (vc * denom)
}
