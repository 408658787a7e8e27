//! A scene: solid primitives in the world frame, each marked as the robot's own body or not.

use std::sync::Arc;

use glam::DVec3;

use crate::robot::PosedRobot;

use super::primitive::{Shape, Sphere};

/// One solid of a scene. `robot` marks the robot's own body: a depth sensor sees it like any other
/// surface, but it is no obstacle to the robot's control points.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Primitive {
    pub shape: Shape,
    pub robot: bool,
}

/// The nearest surface along a ray: distance `t` (metres, along a unit direction) and whether it
/// belongs to the robot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    pub t: f64,
    pub robot: bool,
}

/// Solids in the world frame (metres), and, when the robot comes from a model, the model posed
/// as the robot solids are: frames of the scene then carry the robot's body from the model
/// ([`crate::frame::Frame::with_robot_body`]).
#[derive(Clone, Debug, Default)]
pub struct Scene {
    pub primitives: Vec<Primitive>,
    pub robot: Option<Arc<PosedRobot>>,
}

impl PartialEq for Scene {
    /// The same solids and the same posed robot (the same one, not an equal one).
    fn eq(&self, o: &Self) -> bool {
        let robot = match (&self.robot, &o.robot) {
            (Some(a), Some(b)) => Arc::ptr_eq(a, b),
            (a, b) => a.is_none() && b.is_none(),
        };
        self.primitives == o.primitives && robot
    }
}

/// Whether the ray `origin + t dir` (unit `dir`, `t >= 0`) can meet `bound` before `t_max`: the
/// closest approach of the line to the centre must be within the radius and the ball must not lie
/// wholly behind the origin or beyond `t_max`.
fn may_hit(bound: &Sphere, origin: DVec3, dir: DVec3, t_max: f64) -> bool {
    let oc = bound.centre - origin;
    let along = oc.dot(dir);
    let r2 = bound.radius * bound.radius;
    along + bound.radius >= 0.0 && along - bound.radius < t_max && oc.length_squared() - along * along <= r2
}

impl Primitive {
    pub fn obstacle(shape: impl Into<Shape>) -> Self {
        Primitive { shape: shape.into(), robot: false }
    }

    pub fn robot(shape: impl Into<Shape>) -> Self {
        Primitive { shape: shape.into(), robot: true }
    }
}

impl Scene {
    pub fn new(primitives: Vec<Primitive>) -> Self {
        Scene { primitives, robot: None }
    }

    /// The nearest surface hit by the ray from `origin` along the unit direction `dir` among the
    /// primitives that `keep` accepts.
    pub fn nearest_hit_among(&self, origin: DVec3, dir: DVec3, keep: impl Fn(&Primitive) -> bool) -> Option<Hit> {
        let mut best: Option<Hit> = None;
        for p in self.primitives.iter().filter(|p| keep(p)) {
            let t_max = best.map_or(f64::INFINITY, |h| h.t);
            if let Some(bound) = p.shape.bounding_sphere()
                && !may_hit(&bound, origin, dir, t_max)
            {
                continue;
            }
            if let Some(t) = p.shape.ray(origin, dir)
                && t < t_max
            {
                best = Some(Hit { t, robot: p.robot });
            }
        }
        best
    }

    /// The nearest surface hit by the ray from `origin` along the unit direction `dir` (`t` in
    /// metres), robot or not.
    pub fn nearest_hit(&self, origin: DVec3, dir: DVec3) -> Option<Hit> {
        self.nearest_hit_among(origin, dir, |_| true)
    }

    /// The nearest robot surface along the ray, ignoring everything that is not the robot.
    pub fn nearest_robot_hit(&self, origin: DVec3, dir: DVec3) -> Option<Hit> {
        self.nearest_hit_among(origin, dir, |p| p.robot)
    }

    /// Exact Euclidean distance (metres) from the world point `p` to the nearest non-robot solid,
    /// `min_i distance_i(p)`; `f64::INFINITY` when the scene has no obstacle.
    pub fn distance_to_obstacles(&self, p: DVec3) -> f64 {
        self.primitives.iter().filter(|q| !q.robot).map(|q| q.shape.distance(p)).fold(f64::INFINITY, f64::min)
    }

    /// Exact Euclidean distance (metres) from `p` to the robot's own body.
    pub fn distance_to_robot(&self, p: DVec3) -> f64 {
        self.primitives.iter().filter(|q| q.robot).map(|q| q.shape.distance(p)).fold(f64::INFINITY, f64::min)
    }

    /// Whether the world point `p` is visible from `origin`: nothing lies on the open segment
    /// between them (a `margin` in metres before `p` is allowed, for a point on a surface).
    pub fn visible_from(&self, origin: DVec3, p: DVec3, margin: f64) -> bool {
        let v = p - origin;
        let len = v.length();
        self.nearest_hit(origin, v / len).is_none_or(|h| h.t >= len - margin)
    }
}
