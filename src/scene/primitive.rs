//! Solid shapes in the world frame (metres): exact ray casts and exact point-to-solid distances.
//!
//! Every shape is a closed convex solid, so a line meets it in one interval `[t_in, t_out]` of the
//! ray parameter. A ray cast from outside returns `t_in`; from inside it returns `0` (the origin
//! already touches the solid), as a depth sensor inside an object would read nothing useful.
//! Directions passed to `ray` must be unit vectors, so `t` is a length in metres.

use glam::{DMat3, DVec3};

/// A solid half-space: the points `p` with `(p - point) . normal <= 0` (the side opposite the
/// normal is solid). `normal` need not be unit length; it is normalized where used.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plane {
    pub point: DVec3,
    pub normal: DVec3,
}

/// An oriented box: the points `centre + rotation * q` with `|q_i| <= half_extents_i` (metres).
/// `rotation` maps box-frame vectors to world-frame vectors and must be orthonormal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cuboid {
    pub centre: DVec3,
    pub half_extents: DVec3,
    pub rotation: DMat3,
}

/// A solid ball: the points `p` with `|p - centre| <= radius` (metres).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sphere {
    pub centre: DVec3,
    pub radius: f64,
}

/// A solid capsule: the points within `radius` (metres) of the segment `a`-`b`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Capsule {
    pub a: DVec3,
    pub b: DVec3,
    pub radius: f64,
}

/// A solid cylinder with flat caps: the points within `radius` (metres) of the axis line whose
/// projection onto the axis falls on the segment `a`-`b` (a URDF `<cylinder>`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cylinder {
    pub a: DVec3,
    pub b: DVec3,
    pub radius: f64,
}

/// Any of the shapes, so that a scene can hold them in one list.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shape {
    Plane(Plane),
    Cuboid(Cuboid),
    Sphere(Sphere),
    Capsule(Capsule),
    Cylinder(Cylinder),
}

/// The interval `[t_in, t_out]` (metres, possibly infinite) of the line `origin + t dir` inside a
/// solid, `None` if the line misses it.
type Span = Option<(f64, f64)>;

/// The nearest `t >= 0` of a line's span: `max(t_in, 0)` when `t_out >= 0`.
fn nearest_non_negative(span: Span) -> Option<f64> {
    span.and_then(|(t_in, t_out)| (t_out >= 0.0).then_some(t_in.max(0.0)))
}

fn intersect(a: Span, b: Span) -> Span {
    let (a0, a1) = a?;
    let (b0, b1) = b?;
    let (t0, t1) = (a0.max(b0), a1.min(b1));
    (t0 <= t1).then_some((t0, t1))
}

/// Span of the line in the slab `lo <= s0 + t ds <= hi`.
fn slab(s0: f64, ds: f64, lo: f64, hi: f64) -> Span {
    if ds == 0.0 {
        return (lo <= s0 && s0 <= hi).then_some((f64::NEG_INFINITY, f64::INFINITY));
    }
    let (t0, t1) = ((lo - s0) / ds, (hi - s0) / ds);
    Some((t0.min(t1), t0.max(t1)))
}

/// Roots of `a t^2 + 2 b t + c = 0` with `a > 0`, as a span; `None` when there are none.
fn quadratic_span(a: f64, b: f64, c: f64) -> Span {
    let disc = b * b - a * c;
    if disc < 0.0 {
        return None;
    }
    let root = disc.sqrt();
    // The cancellation-free form of the two roots: q = -(b + sign(b) sqrt(disc)).
    let q = -(b + root.copysign(b));
    if q == 0.0 {
        return Some((0.0, 0.0));
    }
    let (t0, t1) = (q / a, c / q);
    Some((t0.min(t1), t0.max(t1)))
}

impl Plane {
    fn unit_normal(&self) -> DVec3 {
        self.normal.normalize()
    }

    /// Signed height of `p` above the boundary, `s = (p - point) . n / |n|` (metres).
    pub fn signed_distance(&self, p: DVec3) -> f64 {
        (p - self.point).dot(self.unit_normal())
    }

    fn span(&self, origin: DVec3, dir: DVec3) -> Span {
        let n = self.unit_normal();
        // Solid where s0 + t (dir . n) <= 0.
        slab(self.signed_distance(origin), dir.dot(n), f64::NEG_INFINITY, 0.0)
    }

    /// Nearest `t >= 0` (metres) with `origin + t dir` in the half-space: `0` if `s(origin) <= 0`,
    /// else `t = -s(origin) / (dir . n)` when `dir . n < 0`, else `None`.
    pub fn ray(&self, origin: DVec3, dir: DVec3) -> Option<f64> {
        nearest_non_negative(self.span(origin, dir))
    }

    /// Euclidean distance (metres) from `p` to the half-space: `max(s(p), 0)`.
    pub fn distance(&self, p: DVec3) -> f64 {
        self.signed_distance(p).max(0.0)
    }
}

impl Cuboid {
    /// An axis-aligned box.
    pub fn axis_aligned(centre: DVec3, half_extents: DVec3) -> Self {
        Cuboid { centre, half_extents, rotation: DMat3::IDENTITY }
    }

    fn box_from_world(&self, v: DVec3) -> DVec3 {
        self.rotation.transpose() * v
    }

    fn span(&self, origin: DVec3, dir: DVec3) -> Span {
        let o = self.box_from_world(origin - self.centre);
        let d = self.box_from_world(dir);
        let h = self.half_extents;
        let x = slab(o.x, d.x, -h.x, h.x);
        let y = slab(o.y, d.y, -h.y, h.y);
        let z = slab(o.z, d.z, -h.z, h.z);
        intersect(intersect(x, y), z)
    }

    /// Nearest `t >= 0` (metres) inside the box: the slab method in the box frame, where the ray is
    /// `o = R^T (origin - centre)`, `d = R^T dir`, and the span is the intersection over axes `i`
    /// of `(+-h_i - o_i) / d_i`.
    pub fn ray(&self, origin: DVec3, dir: DVec3) -> Option<f64> {
        nearest_non_negative(self.span(origin, dir))
    }

    /// Euclidean distance (metres) from `p` to the box: `|max(|q| - h, 0)|` with
    /// `q = R^T (p - centre)` taken componentwise.
    pub fn distance(&self, p: DVec3) -> f64 {
        let q = self.box_from_world(p - self.centre);
        (q.abs() - self.half_extents).max(DVec3::ZERO).length()
    }
}

impl Sphere {
    fn span(&self, origin: DVec3, dir: DVec3) -> Span {
        let oc = origin - self.centre;
        quadratic_span(dir.length_squared(), oc.dot(dir), oc.length_squared() - self.radius * self.radius)
    }

    /// Nearest `t >= 0` (metres) inside the ball: the smaller root of
    /// `|origin + t dir - centre|^2 = radius^2`, i.e. `t = -b - sqrt(b^2 - c)` with
    /// `b = (origin - centre) . dir`, `c = |origin - centre|^2 - radius^2`; `0` from inside.
    pub fn ray(&self, origin: DVec3, dir: DVec3) -> Option<f64> {
        nearest_non_negative(self.span(origin, dir))
    }

    /// Euclidean distance (metres) from `p` to the ball: `max(|p - centre| - radius, 0)`.
    pub fn distance(&self, p: DVec3) -> f64 {
        ((p - self.centre).length() - self.radius).max(0.0)
    }
}

impl Capsule {
    /// The point of segment `a`-`b` nearest to `p`: `a + clamp(((p - a) . (b - a)) / |b - a|^2,
    /// 0, 1) (b - a)`.
    pub fn nearest_on_axis(&self, p: DVec3) -> DVec3 {
        let ab = self.b - self.a;
        let len2 = ab.length_squared();
        if len2 == 0.0 {
            return self.a;
        }
        self.a + ab * ((p - self.a).dot(ab) / len2).clamp(0.0, 1.0)
    }

    /// Span of the finite cylinder of the segment: the infinite cylinder
    /// `|w - (w . u) u|^2 <= r^2` (with `w` relative to `a`, `u` the unit axis) cut by the slab
    /// `0 <= w . u <= |b - a|`.
    fn cylinder_span(&self, origin: DVec3, dir: DVec3) -> Span {
        let ab = self.b - self.a;
        let len = ab.length();
        if len == 0.0 {
            return None;
        }
        let u = ab / len;
        let w = origin - self.a;
        let (w_perp, d_perp) = (w - u * w.dot(u), dir - u * dir.dot(u));
        let a = d_perp.length_squared();
        let c = w_perp.length_squared() - self.radius * self.radius;
        let tube = if a == 0.0 {
            // Parallel to the axis: all of the line or none of it lies in the tube.
            (c <= 0.0).then_some((f64::NEG_INFINITY, f64::INFINITY))
        } else {
            quadratic_span(a, w_perp.dot(d_perp), c)
        };
        intersect(tube, slab(w.dot(u), dir.dot(u), 0.0, len))
    }

    /// Nearest `t >= 0` (metres) inside the capsule. The capsule is the union of the finite
    /// cylinder and the balls at `a` and `b`; each part is convex, so the nearest entry is the
    /// smallest of the parts' entries (see [`Sphere::ray`] and the cylinder quadratic
    /// `|d_perp|^2 t^2 + 2 (w_perp . d_perp) t + |w_perp|^2 - r^2 = 0`).
    pub fn ray(&self, origin: DVec3, dir: DVec3) -> Option<f64> {
        let ends = [self.a, self.b].map(|centre| Sphere { centre, radius: self.radius }.ray(origin, dir));
        let tube = nearest_non_negative(self.cylinder_span(origin, dir));
        ends.into_iter().chain([tube]).flatten().min_by(f64::total_cmp)
    }

    /// Euclidean distance (metres) from `p` to the capsule: `max(|p - nearest_on_axis(p)| -
    /// radius, 0)`.
    pub fn distance(&self, p: DVec3) -> f64 {
        ((p - self.nearest_on_axis(p)).length() - self.radius).max(0.0)
    }
}

impl Cylinder {
    fn as_capsule(&self) -> Capsule {
        Capsule { a: self.a, b: self.b, radius: self.radius }
    }

    /// The span `[t_in, t_out]` (metres) of the line inside the cylinder (see
    /// [`Capsule`]'s tube quadratic, cut by the slab of the caps).
    pub fn span(&self, origin: DVec3, dir: DVec3) -> Option<(f64, f64)> {
        self.as_capsule().cylinder_span(origin, dir)
    }

    /// Nearest `t >= 0` (metres) inside the cylinder.
    pub fn ray(&self, origin: DVec3, dir: DVec3) -> Option<f64> {
        nearest_non_negative(self.span(origin, dir))
    }

    /// Euclidean distance (metres) from `p` to the cylinder: with `s` the axial and `q` the radial
    /// coordinate of `p`, `|(max(q - r, 0), max(-s, s - L, 0))|`.
    pub fn distance(&self, p: DVec3) -> f64 {
        let ab = self.b - self.a;
        let len = ab.length();
        if len == 0.0 {
            // No volume (`span` never meets it): nothing to be near.
            return f64::INFINITY;
        }
        let u = ab / len;
        let w = p - self.a;
        let s = w.dot(u);
        let q = (w - u * s).length();
        let radial = (q - self.radius).max(0.0);
        let axial = (-s).max(s - len).max(0.0);
        (radial * radial + axial * axial).sqrt()
    }
}

impl Shape {
    /// Nearest `t >= 0` (metres) along the unit direction `dir` inside the solid.
    pub fn ray(&self, origin: DVec3, dir: DVec3) -> Option<f64> {
        match self {
            Shape::Plane(s) => s.ray(origin, dir),
            Shape::Cuboid(s) => s.ray(origin, dir),
            Shape::Sphere(s) => s.ray(origin, dir),
            Shape::Capsule(s) => s.ray(origin, dir),
            Shape::Cylinder(s) => s.ray(origin, dir),
        }
    }

    /// Euclidean distance (metres) from `p` to the solid, `0` inside.
    pub fn distance(&self, p: DVec3) -> f64 {
        match self {
            Shape::Plane(s) => s.distance(p),
            Shape::Cuboid(s) => s.distance(p),
            Shape::Sphere(s) => s.distance(p),
            Shape::Capsule(s) => s.distance(p),
            Shape::Cylinder(s) => s.distance(p),
        }
    }

    /// A ball holding the whole solid (`None` for the unbounded half-space), so that a ray can be
    /// rejected with one dot product.
    pub fn bounding_sphere(&self) -> Option<Sphere> {
        match self {
            Shape::Plane(_) => None,
            Shape::Cuboid(c) => Some(Sphere { centre: c.centre, radius: c.half_extents.length() }),
            Shape::Sphere(s) => Some(*s),
            Shape::Capsule(c) => {
                Some(Sphere { centre: (c.a + c.b) * 0.5, radius: (c.b - c.a).length() * 0.5 + c.radius })
            }
            Shape::Cylinder(c) => {
                Some(Sphere { centre: (c.a + c.b) * 0.5, radius: ((c.b - c.a).length() * 0.5).hypot(c.radius) })
            }
        }
    }
}

impl From<Plane> for Shape {
    fn from(s: Plane) -> Self {
        Shape::Plane(s)
    }
}

impl From<Cuboid> for Shape {
    fn from(s: Cuboid) -> Self {
        Shape::Cuboid(s)
    }
}

impl From<Sphere> for Shape {
    fn from(s: Sphere) -> Self {
        Shape::Sphere(s)
    }
}

impl From<Capsule> for Shape {
    fn from(s: Capsule) -> Self {
        Shape::Capsule(s)
    }
}

impl From<Cylinder> for Shape {
    fn from(s: Cylinder) -> Self {
        Shape::Cylinder(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const EPS: f64 = 1e-12;

    #[test]
    fn quadratic_span_is_both_roots() {
        // (t - 1)(t - 3) = t^2 - 4 t + 3: a = 1, b = -2, c = 3.
        assert_eq!(quadratic_span(1.0, -2.0, 3.0), Some((1.0, 3.0)));
        assert_eq!(quadratic_span(1.0, 0.0, 1.0), None);
    }

    #[test]
    fn capsule_ray_along_its_axis_hits_the_end_cap() {
        let c = Capsule { a: DVec3::ZERO, b: DVec3::Z, radius: 0.25 };
        let t = c.ray(DVec3::new(0.0, 0.0, -2.0), DVec3::Z).unwrap();
        assert!((t - 1.75).abs() < EPS);
        // Parallel to the axis but outside the tube and the caps.
        assert_eq!(c.ray(DVec3::new(0.3, 0.0, -2.0), DVec3::Z), None);
    }

    #[test]
    fn cylinder_has_flat_caps() {
        let c = Cylinder { a: DVec3::ZERO, b: DVec3::Z, radius: 0.25 };
        // Along the axis: the flat cap at z = 0, then out through the cap at z = 1.
        assert_eq!(c.span(DVec3::new(0.1, 0.0, -2.0), DVec3::Z), Some((2.0, 3.0)));
        // Across: the tube, |x| <= 0.25.
        let (t0, t1) = c.span(DVec3::new(-2.0, 0.0, 0.5), DVec3::X).unwrap();
        assert!((t0 - 1.75).abs() < EPS && (t1 - 2.25).abs() < EPS);
        // Beyond a cap's rim the distance is to the rim circle.
        assert!((c.distance(DVec3::new(0.55, 0.0, 1.4)) - 0.5).abs() < EPS);
        assert_eq!(c.distance(DVec3::new(0.2, 0.0, 0.5)), 0.0);
    }

    #[test]
    fn rotated_cuboid_distance_uses_its_frame() {
        let r = DMat3::from_rotation_z(std::f64::consts::FRAC_PI_4);
        let c = Cuboid { centre: DVec3::ZERO, half_extents: DVec3::new(1.0, 0.1, 0.1), rotation: r };
        // Along the box's long axis (world diagonal), 2 m from the centre: 1 m from its end face.
        let p = r * DVec3::new(2.0, 0.0, 0.0);
        assert!((c.distance(p) - 1.0).abs() < EPS);
        assert_eq!(c.distance(r * DVec3::new(0.9, 0.05, 0.0)), 0.0);
    }
}
