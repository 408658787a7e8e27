//! The query against an independent brute-force reference on randomized synthetic scenes, and
//! the two single-camera failures of the paper's Sec. VII (Figs. 8-9) on the bundled scene.
//!
//! # The reference
//!
//! A Cartesian lattice of voxel centres `x = p + h (i, j, k)` (spacing `h = 1 cm`) around each
//! control point `p`. A voxel centre is FREE when some camera (principal included) has a valid
//! pixel at `x`'s projection (pixel index `floor(u + 0.5)`, image `[-0.5, W - 0.5)`) that
//! measures a depth greater than `x`'s depth in that camera (`x` is in front of the measured
//! surface); otherwise it is POSSIBLY OCCUPIED (gray area, a surface, or outside every view).
//! The reference distance `d_ref` is the distance from `p` to the nearest possibly-occupied voxel
//! centre. It shares no code with the library's map, evidence or query: it only projects points
//! with its own arithmetic and reads the rendered depth images.
//!
//! Test points are chosen so that the cube of half-side `rho + 6 cm` around them lies inside
//! every camera's image and the principal grid's depth range: no `Unmonitored`, and every cell
//! that matters has a footprint in every secondary camera.
//!
//! # Bounds
//!
//! Notation at the point: `D` = `p`'s principal depth + `rho` (the deepest the ball reaches),
//! `w(D) = D sqrt(1/fx^2 + 1/fy^2)` the diagonal of a principal pixel's cross-section at depth
//! `D`, `c = w(D) + 1.3 delta_d` a cell's diameter there (`1.3 >= |u|` bounds the ray slant),
//! `w_k` the same pixel diagonal for secondary camera `k` at `p`'s depth in `k` + `rho`,
//! `h_v = h sqrt(3) / 2` the voxel half-diagonal, `delta = w_max / 2` the largest half-pixel
//! diagonal of any camera.
//!
//! **Safety, `d_lib <= d_ref + b_safe` with `b_safe = w(D)`.** Let `x*` be the nearest
//! possibly-occupied voxel centre, in principal column `c` at depth `z*`. It is not free in the
//! principal, so `z* >= occupied_from(c)` (or the pixel is invalid). Its cell `g` is therefore
//! the observed surface's cell or a gray cell. A secondary camera `k` clears `g` only if every
//! pixel of the bounding box of the 8 projected corners measures beyond the cell's far depth
//! `d_end`; `x*` projects inside that box (the cell is convex) at a depth `<= d_end`, so that
//! would make `x*` free in `k`. Hence `g` is an obstacle. The library's eq. (5) ray `o(t)` of
//! column `c` meets the cross-section of the column at depth `z*`, within `w(z*)` of `x*`, so
//! the library's distance for that column is `<= |o(z*) - p| <= d_ref + w(D)` (and the window
//! contains column `c` because `x*` lies in the cube). No voxel term: `x*` itself is a point of
//! possibly-occupied space. When `d_ref + b_safe >= rho` the library may also answer Clear.
//!
//! **Usefulness, `d_ref <= d_lib + b_useful` with
//! `b_useful = w(D) + c + 2 max_k w_k + sqrt(3) (delta + h_v) + h_v`.** The library reports a
//! point `o` of an obstacle cell. Either (a) it is the principal's surface cell, whose observed
//! point `s` (the pixel-centre ray at the measured depth) is within `w(D) + delta_d |u|` of `o`;
//! or (b) it is a gray cell that some pixel of each secondary's bounding-box footprint sees at or
//! in front of `d_end`: that pixel's centre ray meets a surface `s` within the box around the
//! cell, no farther than `c + 2 w_k` from `o` (the box adds at most a pixel per side), when the
//! surface is not in front of the whole cell. In both cases `s` is on a solid (every ray of
//! these closed rooms hits one), and a voxel centre `x` with the ball `B(x, delta)` inside the
//! solid lies within `sqrt(3) (delta + h_v) + h_v` of `s` (the solids' features are larger than
//! `delta + h_v`): every camera's pixel-centre ray through `x`'s pixel passes within `delta` of
//! `x`, so it hits the solid no deeper than `x`, and `x` is possibly occupied. Summing gives
//! `b_useful`. Case (b) with a surface in front of the whole cell (the cell is in `k`'s shadow)
//! is not covered by this argument when several secondaries each shadow a different part of the
//! cell; the test measures the actual worst deficit and reports it.

mod common;

use common::*;
use depthgrid::camera::Camera;
use depthgrid::frame::{Evidence, RobotShadow};
use depthgrid::map::DepthGridMap;
use depthgrid::query::{Mode, PointResult, Query, QueryOptions, Status};
use depthgrid::rig::Rig;
use depthgrid::scene::{Capsule, Cuboid, Plane, Primitive, Scene, Sphere};
use glam::DVec3;

/// Voxel spacing of the reference (metres).
const H: f64 = 0.01;
const RHO: f64 = 0.3;
/// Extra half-side of the cube kept inside every view, beyond `rho` (metres).
const VIEW_MARGIN: f64 = 0.06;

/// The brute-force model of possibly-occupied space of one frame.
struct Reference<'a> {
    cameras: &'a [Camera],
    depth: &'a [Vec<f32>],
    /// Lattice offsets sorted by length, up to the largest radius asked for.
    offsets: Vec<(DVec3, f64)>,
}

impl<'a> Reference<'a> {
    fn new(cameras: &'a [Camera], depth: &'a [Vec<f32>], radius: f64) -> Self {
        let n = (radius / H).ceil() as i64;
        let mut offsets = Vec::new();
        for i in -n..=n {
            for j in -n..=n {
                for k in -n..=n {
                    let v = DVec3::new(i as f64, j as f64, k as f64) * H;
                    let l = v.length();
                    if l <= radius {
                        offsets.push((v, l));
                    }
                }
            }
        }
        offsets.sort_by(|a, b| a.1.total_cmp(&b.1));
        Reference { cameras, depth, offsets }
    }

    /// Whether some camera sees beyond `x`.
    fn free(&self, x: DVec3) -> bool {
        self.cameras.iter().zip(self.depth).any(|(c, d)| {
            let q = to_camera(c, x);
            if q.z <= 0.0 || q.z.is_nan() {
                return false;
            }
            let i = &c.intrinsics;
            let (u, v) = (q.x * i.fx / q.z + i.cx, q.y * i.fy / q.z + i.cy);
            let Some((px, py)) = pixel_of(i, u, v) else { return false };
            let m = d[py * i.width as usize + px];
            m.is_finite() && m > 0.0 && m as f64 > q.z
        })
    }

    /// Distance from `p` to the nearest possibly-occupied voxel centre within `radius`.
    fn nearest(&self, p: DVec3, radius: f64) -> Option<f64> {
        self.offsets.iter().take_while(|(_, l)| *l <= radius).find(|(v, _)| !self.free(p + *v)).map(|(_, l)| *l)
    }
}

fn pixel_diagonal(c: &Camera, depth: f64) -> f64 {
    let i = &c.intrinsics;
    depth * (1.0 / (i.fx * i.fx) + 1.0 / (i.fy * i.fy)).sqrt()
}

/// `(b_safe, b_useful)` at `p` (see the module doc).
fn bounds(rig: &Rig, p: DVec3, rho: f64) -> (f64, f64) {
    let principal = rig.principal();
    let d = project(principal, p).2 + rho;
    let w = pixel_diagonal(principal, d);
    let cell = w + 1.3 * rig.grid.delta_d;
    let w_k = rig.secondaries().iter().map(|c| pixel_diagonal(c, project(c, p).2 + rho)).fold(0.0, f64::max);
    let delta = 0.5 * w.max(w_k);
    let h_v = H * 3f64.sqrt() / 2.0;
    (w + 1e-9, w + cell + 2.0 * w_k + 3f64.sqrt() * (delta + h_v) + h_v)
}

/// A closed room (every ray hits something) with random solids around the origin.
fn random_scene(rng: &mut SplitMix64) -> Scene {
    let mut primitives = vec![
        Primitive::obstacle(Plane { point: DVec3::ZERO, normal: DVec3::Z }),
        Primitive::obstacle(Plane { point: DVec3::new(0.0, 0.0, 3.5), normal: -DVec3::Z }),
        Primitive::obstacle(Plane { point: DVec3::new(3.5, 0.0, 0.0), normal: -DVec3::X }),
        Primitive::obstacle(Plane { point: DVec3::new(-3.5, 0.0, 0.0), normal: DVec3::X }),
        Primitive::obstacle(Plane { point: DVec3::new(0.0, 3.5, 0.0), normal: -DVec3::Y }),
        Primitive::obstacle(Plane { point: DVec3::new(0.0, -3.5, 0.0), normal: DVec3::Y }),
    ];
    let count = 4 + rng.below(4);
    for _ in 0..count {
        let centre = DVec3::new(rng.range(-0.7, 0.7), rng.range(-0.7, 0.7), rng.range(0.1, 1.3));
        let shape: Primitive = match rng.below(3) {
            0 => Primitive::obstacle(Sphere { centre, radius: rng.range(0.08, 0.25) }),
            1 => Primitive::obstacle(Cuboid {
                centre,
                half_extents: DVec3::new(rng.range(0.05, 0.25), rng.range(0.05, 0.25), rng.range(0.05, 0.25)),
                rotation: rng.rotation(),
            }),
            _ => {
                let half = rng.unit_vector() * rng.range(0.1, 0.3);
                Primitive::obstacle(Capsule { a: centre - half, b: centre + half, radius: rng.range(0.05, 0.12) })
            }
        };
        primitives.push(shape);
    }
    Scene::new(primitives)
}

/// 2 or 3 cameras around the scene, all looking at it from 2-2.8 m.
fn random_rig(rng: &mut SplitMix64, count: usize) -> Rig {
    let azimuth0 = rng.range(0.0, std::f64::consts::TAU);
    let mut cameras = Vec::new();
    for k in 0..count {
        let azimuth = azimuth0 + if k == 0 { 0.0 } else { rng.range(1.2, 2.6) * if k == 1 { 1.0 } else { -1.0 } };
        let radius = rng.range(2.0, 2.8);
        let eye = DVec3::new(radius * azimuth.cos(), radius * azimuth.sin(), rng.range(0.9, 2.3));
        let target = DVec3::new(rng.range(-0.1, 0.1), rng.range(-0.1, 0.1), rng.range(0.5, 0.7));
        let (w, h) = if k == 0 { (240, 180) } else { (200 + 8 * rng.below(6) as u32, 150 + 6 * rng.below(6) as u32) };
        let half_fov = rng.range(33.0, 38.0f64).to_radians();
        let f = (w as f64 / 2.0) / half_fov.tan();
        cameras.push(camera(&format!("c{k}"), intrinsics(w, h, f), look_at(eye, target)));
    }
    rig(cameras, uniform_grid(0.5, 0.01, 450))
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    Free,
    NearSurface,
    Gray,
}

/// Random control points of the three kinds whose surveillance cube is inside every view.
fn control_points(
    rng: &mut SplitMix64,
    rig: &Rig,
    scene: &Scene,
    reference: &Reference,
    per_kind: usize,
) -> Vec<(DVec3, Kind)> {
    let grid = &rig.grid;
    let d_max = grid.d_min + grid.delta_d * grid.cells as f64;
    let mut out = Vec::new();
    let mut counts = [0usize; 3];
    for _ in 0..20_000 {
        if counts.iter().all(|&c| c >= per_kind) {
            break;
        }
        let p = DVec3::new(rng.range(-0.75, 0.75), rng.range(-0.75, 0.75), rng.range(0.05, 1.4));
        let to_solid = scene.distance_to_obstacles(p);
        if to_solid <= 0.0 {
            continue;
        }
        let half = RHO + VIEW_MARGIN;
        let (principal, rest) = rig.cameras.split_first().unwrap();
        if !cube_in_view(principal, p, half, 1.0, grid.d_min + 0.05, d_max - 0.05) {
            continue;
        }
        if !rest.iter().all(|c| cube_in_view(c, p, half, 1.0, 0.2, 100.0)) {
            continue;
        }
        let kind = if !reference.free(p) {
            Kind::Gray
        } else if to_solid < 0.08 {
            Kind::NearSurface
        } else {
            Kind::Free
        };
        let n = &mut counts[kind as usize];
        if *n < per_kind {
            *n += 1;
            out.push((p, kind));
        }
    }
    out
}

fn options(mode: Mode, principal_only: bool) -> QueryOptions {
    QueryOptions { mode, principal_only, ..QueryOptions::default() }
}

#[derive(Default)]
struct Stats {
    points: usize,
    kinds: [usize; 3],
    /// Worst `d_lib - d_ref` (how much farther the library is), over points with both finite.
    worst_farther: f64,
    /// Worst `d_ref - d_lib` (how much nearer the library is).
    worst_nearer: f64,
    worst_farther_of_bound: f64,
    worst_nearer_of_bound: f64,
    max_b_safe: f64,
    max_b_useful: f64,
    obstacle: usize,
    clear: usize,
}

fn check_point(
    map: &DepthGridMap,
    evidence: &Evidence,
    reference: &Reference,
    p: DVec3,
    kind: Kind,
    stats: &mut Stats,
    failures: &mut Vec<String>,
) {
    let rig = map.rig();
    let (b_safe, b_useful) = bounds(rig, p, RHO);
    stats.max_b_safe = stats.max_b_safe.max(b_safe);
    stats.max_b_useful = stats.max_b_useful.max(b_useful);
    let query = Query::new(map);
    let run = |o: QueryOptions| query.evaluate_point(evidence, &point(p, RHO), &o);
    let all = run(options(Mode::All, false));
    let image = run(options(Mode::Image, false));
    let min = run(options(Mode::Min, false));
    let only = run(options(Mode::All, true));
    let d_ref = reference.nearest(p, RHO + b_useful);
    let mut fail = |what: &str| {
        failures.push(format!(
            "{what}: point {p} ({kind:?}), reference {d_ref:?}, b_safe {b_safe:.4}, b_useful {b_useful:.4}\n  all {all:?}\n  image {image:?}\n  min {min:?}\n  principal only {only:?}"
        ))
    };
    stats.points += 1;
    stats.kinds[kind as usize] += 1;
    match all.status {
        Status::Obstacle => stats.obstacle += 1,
        Status::Clear => stats.clear += 1,
        _ => fail("status must be Obstacle or Clear (the cube is inside every view)"),
    }
    // (a) Safety.
    if let Some(d) = d_ref.filter(|&d| d < RHO) {
        if d + b_safe < RHO {
            if !(all.status == Status::Obstacle && all.distance <= d + b_safe) {
                fail("SAFETY: library farther than reference + b_safe");
            }
        } else if all.status == Status::Obstacle && all.distance > d + b_safe {
            fail("SAFETY: library farther than reference + b_safe (near rho)");
        }
    }
    // (b) Usefulness.
    if all.status == Status::Obstacle {
        match d_ref {
            Some(d) if d <= all.distance + b_useful => {}
            _ => fail("USEFULNESS: library reports an obstacle the reference has nowhere near"),
        }
    }
    if let Some(d) = d_ref
        && all.status == Status::Obstacle
    {
        stats.worst_farther = stats.worst_farther.max(all.distance - d);
        stats.worst_nearer = stats.worst_nearer.max(d - all.distance);
        stats.worst_farther_of_bound = stats.worst_farther_of_bound.max((all.distance - d) / b_safe);
        stats.worst_nearer_of_bound = stats.worst_nearer_of_bound.max((d - all.distance) / b_useful);
    }
    if !is_mean_of_unit_vectors(&all) {
        fail("the direction is no mean of unit vectors");
    }
    // Mode::Image scans every pixel: the same answer as the window.
    let same = all.status == image.status
        && all.count == image.count
        && all.distance.to_bits() == image.distance.to_bits()
        && all.nearest == image.nearest
        && (all.direction - image.direction).length() <= 1e-12;
    if !same {
        fail("Mode::Image differs from Mode::All");
    }
    // Mode::Min: the same distance and nearest point, though it visits the tiles in another
    // order (nearest the point's projection first).
    let min_same = min.status == all.status
        && (min.distance == all.distance || (min.distance - all.distance).abs() <= 1e-12)
        && min.nearest == all.nearest
        && min.count == u32::from(all.count > 0);
    if !min_same {
        fail("Mode::Min distance, nearest point or status differs from Mode::All");
    }
    // Principal only: every gray cell is an obstacle, never farther.
    if only.distance > all.distance || only.distance.is_nan() {
        fail("principal_only distance above the all-camera distance");
    }
    if all.status == Status::Obstacle && only.status != Status::Obstacle {
        fail("principal_only Clear where all cameras find an obstacle");
    }
}

fn run_scenes(seed: u64, scenes: &[usize], per_kind: usize) {
    let mut rng = SplitMix64::new(seed);
    let mut stats = Stats::default();
    let mut failures = Vec::new();
    for (n, &cameras) in scenes.iter().enumerate() {
        let scene = random_scene(&mut rng);
        let rig = random_rig(&mut rng, cameras);
        let images = Images::render(&rig, &scene);
        let map = map(&rig);
        let evidence = images.evidence(&rig, false, RobotShadow::default());
        let reference = Reference::new(&rig.cameras, &images.depth, RHO + 0.3);
        let points = control_points(&mut rng, &rig, &scene, &reference, per_kind);
        assert!(points.len() >= 2 * per_kind, "scene {n}: only {} usable control points", points.len());
        for (p, kind) in points {
            check_point(&map, &evidence, &reference, p, kind, &mut stats, &mut failures);
        }
    }
    println!(
        "{} points (free {}, near a surface {}, gray {}): {} obstacle, {} clear",
        stats.points, stats.kinds[0], stats.kinds[1], stats.kinds[2], stats.obstacle, stats.clear
    );
    println!(
        "library farther than reference by at most {:.4} m ({:.3} of b_safe, b_safe <= {:.4}); nearer by at most {:.4} m ({:.3} of b_useful, b_useful <= {:.4})",
        stats.worst_farther,
        stats.worst_farther_of_bound,
        stats.max_b_safe,
        stats.worst_nearer,
        stats.worst_nearer_of_bound,
        stats.max_b_useful
    );
    assert!(stats.obstacle > 0 && stats.clear > 0, "the scenes should give both answers");
    assert!(failures.is_empty(), "{} failures:\n{}", failures.len(), failures.join("\n"));
}

#[test]
fn reference_two_cameras_safety_and_usefulness_and_modes_agree() {
    run_scenes(0x0005_eed0_0002, &[2, 2, 2, 2, 2], 12);
}

#[test]
fn reference_three_cameras_safety_and_usefulness_and_modes_agree() {
    run_scenes(0x0005_eed0_0003, &[3, 3, 3, 3, 3], 12);
}

#[test]
fn mode_min_breaks_ties_as_the_raster_order_does() {
    // Two posts at 1 m, columns 55 and 65, mirror images about the principal point's column 60
    // (the point is on the optical axis): each pixel of one is exactly as far from the point as
    // its mirror pixel. Column 65's tile lies nearer the point's projection, so `Mode::Min`
    // meets it first; the nearest point must still be the left post's, the first in raster
    // order, as `Mode::All` reports it. Everything else is a wall at 3 m, beyond rho.
    let i = depthgrid::camera::Intrinsics { fx: 50.0, fy: 50.0, cx: 60.0, cy: 60.0, width: 128, height: 128 };
    let rig = rig(vec![identity_camera("p", i)], uniform_grid(0.3, 0.01, 300));
    let mut depth = vec![3.0f32; i.pixel_count()];
    for y in 40..=80 {
        for x in [55, 65] {
            depth[y * 128 + x] = 1.0;
        }
    }
    let frame = depthgrid::frame::Frame::from_slices(&rig, &[depth.as_slice()], None).expect("frame");
    let evidence = Evidence::new(&rig, &frame, RobotShadow::default());
    let map = map(&rig);
    let p = DVec3::new(0.0, 0.0, 0.8);
    let all = eval(&map, &evidence, p, 0.5, QueryOptions { mode: Mode::All, ..QueryOptions::default() });
    let min = eval(&map, &evidence, p, 0.5, QueryOptions { mode: Mode::Min, ..QueryOptions::default() });
    let nearest = all.nearest.expect("the posts are within rho");
    assert_eq!(all.status, Status::Obstacle);
    assert!(nearest.x < 0.0, "the left post's pixel comes first in raster order: {}", describe(&all));
    assert_eq!(min.distance.to_bits(), all.distance.to_bits(), "{} against {}", describe(&min), describe(&all));
    assert_eq!(min.nearest, all.nearest, "{} against {}", describe(&min), describe(&all));
}

// ---------------------------------------------------------------------------------------------
// Figs. 8-9 on the bundled scene, rendered without noise.

struct Bundled {
    rig: Rig,
    scene: Scene,
    points: Vec<depthgrid::query::ControlPoint>,
    images: Images,
    map: DepthGridMap,
}

fn bundled() -> Bundled {
    let (rig, scene, points) = depthgrid::scene::bundled::scene();
    let images = Images::render(&rig, &scene);
    let map = map(&rig);
    Bundled { rig, scene, points, images, map }
}

fn describe(r: &PointResult) -> String {
    format!("{:?} {:.4} nearest {:?}", r.status, r.distance, r.nearest.map(|n| format!("{n:.3}")))
}

#[test]
fn fig8_shadow_of_the_raised_arm_is_an_obstacle_to_the_principal_alone_and_cleared_by_both() {
    use depthgrid::scene::bundled::raised_arm;
    let b = bundled();
    let evidence = b.images.evidence(&b.rig, true, RobotShadow::default());
    let query = Query::new(&b.map);
    let arm = raised_arm();
    let principal = b.rig.principal();
    let eye = principal.world_from_camera.translation;
    let in_arm_shadow = |x: DVec3| {
        let v = x - eye;
        arm.ray(eye, v.normalize()).is_some_and(|t| t < v.length())
    };
    // Whether `x` lies behind the arm in the principal's pixels: a pixel within half a pixel of
    // `x`'s projection measures a point of the arm's surface (the library's reported points lie
    // on pixel edges).
    let behind_arm_pixel = |x: DVec3| {
        let (u, v, d) = project(principal, x);
        let i = &principal.intrinsics;
        [(-0.5, 0.0), (0.5, 0.0), (0.0, -0.5), (0.0, 0.5), (0.0, 0.0)].iter().any(|(du, dv)| {
            pixel_of(i, u + du, v + dv).is_some_and(|(px, py)| {
                let m = b.images.depth[0][py * i.width as usize + px] as f64;
                m > 0.0 && m < d && arm.distance(world_at(principal, px as f64, py as f64, m)) < 2e-3
            })
        })
    };
    let rho = depthgrid::scene::bundled::RHO;
    // Free-space points beside the robot, where the arm's gray area passes (Fig. 8): on a lattice
    // around the shadow's points nearest to the bundled control points, outside the shadow, with
    // no real obstacle and no robot within 0.3 m.
    let mut candidates = Vec::new();
    for cp in &b.points {
        let mut nearest_shadow = (f64::INFINITY, DVec3::ZERO);
        for i in 0..=40 {
            let on_axis = arm.a.lerp(arm.b, i as f64 / 40.0);
            let d = (on_axis - eye).normalize();
            let t = (cp.position - eye).dot(d).max((on_axis - eye).length() + arm.radius);
            let x = eye + d * t;
            if (x - cp.position).length() < nearest_shadow.0 {
                nearest_shadow = ((x - cp.position).length(), x);
            }
        }
        let x = nearest_shadow.1;
        for (i, j, k) in (0..125).map(|n| (n % 5, (n / 5) % 5, n / 25)) {
            let c = x + DVec3::new(i as f64 - 2.0, j as f64 - 2.0, k as f64 - 2.0) * 0.06;
            if !in_arm_shadow(c) && b.scene.distance_to_robot(c) >= 0.3 && b.scene.distance_to_obstacles(c) >= 0.3 {
                candidates.push(c);
            }
        }
    }
    assert!(!candidates.is_empty());
    let mut shown = 0;
    for &c in &candidates {
        let only = query.evaluate_point(&evidence, &point(c, rho), &options(Mode::All, true));
        let both = query.evaluate_point(&evidence, &point(c, rho), &options(Mode::All, false));
        // Principal-only never farther than both.
        assert!(only.distance <= both.distance, "{c}: only {} both {}", describe(&only), describe(&both));
        let shadow =
            only.status == Status::Obstacle && only.distance < 0.25 && only.nearest.is_some_and(behind_arm_pixel);
        if shadow && (both.status == Status::Clear || both.distance > only.distance + 0.1) {
            if shown < 6 {
                println!("{c:.3}: principal only {} | both cameras {}", describe(&only), describe(&both));
            }
            shown += 1;
        }
    }
    println!(
        "{shown} of {} free-space points near the robot see the arm's shadow alone and not with both cameras",
        candidates.len()
    );
    assert!(
        shown >= 10 && 2 * shown >= candidates.len(),
        "the Fig. 8 effect: a shadow obstacle near the robot for the principal alone, cleared by the second camera"
    );
}

#[test]
fn fig8_bundled_control_points_see_their_own_link_shadow_with_the_principal_alone() {
    // With the principal alone, the gray area behind each link beyond the default thickness is
    // unknown space: every bundled control point (on a link axis) reads it at about
    // T - r (r = link radius 0.04-0.07 m, T = 0.15 m), which masks the arm's shadow of Fig. 8 at
    // those points. With both cameras the distances are larger.
    let b = bundled();
    let evidence = b.images.evidence(&b.rig, true, RobotShadow::Thickness { metres: 0.15 });
    let query = Query::new(&b.map);
    for cp in &b.points {
        let only = query.evaluate_point(&evidence, &point(cp.position, cp.rho), &options(Mode::All, true));
        let both = query.evaluate_point(&evidence, &point(cp.position, cp.rho), &options(Mode::All, false));
        println!("{}: principal only {} | both {}", cp.id, describe(&only), describe(&both));
        assert_eq!(only.status, Status::Obstacle);
        assert!(only.distance > 0.04 && only.distance < 0.12, "{}: {}", cp.id, describe(&only));
        assert!(b.scene.distance_to_robot(only.nearest.unwrap()) < 0.06, "{}: nearest not next to the robot", cp.id);
        assert!(both.distance > only.distance + 0.03, "{}: both {}", cp.id, describe(&both));
    }
}

#[test]
fn fig9_hidden_hand_found_with_both_cameras_missed_by_the_principal_alone() {
    use depthgrid::scene::bundled::HIDDEN_HAND;
    let b = bundled();
    let hand = HIDDEN_HAND;
    let principal = b.rig.principal();
    // The hand is hidden from the principal: every pixel toward it sees the robot.
    let i = &principal.intrinsics;
    let mut pixels = 0;
    for n in 0..400 {
        let dir = SplitMix64::new(n).unit_vector();
        let s = hand.centre + dir * hand.radius;
        let (u, v, d) = project(principal, s);
        let (x, y) = pixel_of(i, u, v).unwrap();
        let k = y * i.width as usize + x;
        let (m, r) = (b.images.depth[0][k], b.images.robot[0][k]);
        assert!(r > 0.0 && m == r && (m as f64) < d, "hand point {s} visible to the principal");
        pixels += 1;
    }
    assert!(pixels > 0);
    let evidence = b.images.evidence(&b.rig, true, RobotShadow::Thickness { metres: 0.15 });
    // The paper's single-camera practice: the removed robot leaves free space behind it.
    let removed = b.images.evidence(&b.rig, true, RobotShadow::Thickness { metres: 10.0 });
    let query = Query::new(&b.map);
    let mut found = 0;
    for cp in &b.points {
        let truth = hand.distance(cp.position);
        if !(truth < 0.26 && b.scene.distance_to_obstacles(cp.position) == truth) {
            continue;
        }
        let both = query.evaluate_point(&evidence, &point(cp.position, cp.rho), &options(Mode::All, false));
        let single = query.evaluate_point(&removed, &point(cp.position, cp.rho), &options(Mode::All, true));
        println!(
            "{}: hand at {truth:.4} | both {} | principal alone, robot removed {}",
            cp.id,
            describe(&both),
            describe(&single)
        );
        assert_eq!(both.status, Status::Obstacle, "{}", cp.id);
        let n = both.nearest.unwrap();
        assert!(hand.distance(n) < 0.05, "{}: nearest obstacle {n} is not at the hand", cp.id);
        assert!(
            both.distance <= truth + 1e-3 && both.distance >= truth - 0.05,
            "{}: {} vs hand at {truth}",
            cp.id,
            both.distance
        );
        // Alone, with the robot removed, the principal sees nothing at the hand.
        assert!(
            single.status == Status::Clear
                || single.nearest.is_some_and(|n| hand.distance(n) > 0.1)
                || single.distance > truth + 0.05,
            "{}: the principal alone should miss the hand: {}",
            cp.id,
            describe(&single)
        );
        found += 1;
    }
    assert!(found >= 4, "the bundled hand should be the nearest obstacle of several control points, got {found}");
}

// ---------------------------------------------------------------------------------------------
// Noisy frames (issue 10): Kinect-like noise, dropouts and black spots, against the brute-force
// truth of the same scene without noise.
//
// Statistics over the points where the truth or the library has an obstacle within rho (a point
// both call clear has error 0 and is left out rather than counted as agreement), distances capped
// at rho:
// - safety: never farther than the clean truth by more than `b_safe + k sigma` (k sigma of the
//   rig's noise model at the deepest the ball reaches, the largest over the cameras), the issue's
//   bound;
// - usefulness: nearer by more than 5 cm at no more than 15 % of the points outside black spots,
//   and a median error `|d_lib - d_ref|` of at most 2 cm (both the issue's).
// A point is in a black spot when its reported nearest obstacle lies on a principal ray that the
// hole rule left unknown (an invalid region too large to fill): there the answer is unknown space
// at any depth by design.

use depthgrid::frame::PixelKind;
use depthgrid::rig::DepthNoise;
use depthgrid::scene::NoiseModel;

/// Nearer than the truth by more than this counts against usefulness (metres; the 5 cm).
const NEARER_BY: f64 = 0.05;
/// The share of points outside black spots that may be nearer by more than [`NEARER_BY`] (the issue's).
const NEARER_SHARE: f64 = 0.15;
/// The largest median error allowed (metres; the issue's).
const MEDIAN_ERROR: f64 = 0.02;

/// 2-4 cameras with Kinect v1 optics (640x480, f = 525) around the scene, as [`random_rig`] places them.
fn kinect_rig(rng: &mut SplitMix64, count: usize) -> Rig {
    let azimuth0 = rng.range(0.0, std::f64::consts::TAU);
    let mut cameras = Vec::new();
    for k in 0..count {
        let azimuth = azimuth0 + std::f64::consts::TAU * k as f64 / count as f64 + rng.range(-0.3, 0.3);
        let radius = rng.range(2.0, 2.8);
        let eye = DVec3::new(radius * azimuth.cos(), radius * azimuth.sin(), rng.range(0.9, 2.3));
        let target = DVec3::new(rng.range(-0.1, 0.1), rng.range(-0.1, 0.1), rng.range(0.5, 0.7));
        cameras.push(camera(&format!("c{k}"), intrinsics(640, 480, 525.0), look_at(eye, target)));
    }
    noisy_rig(cameras, uniform_grid(0.5, 0.01, 450))
}

/// Camera `k`'s Kinect noise seed in scene `n`.
fn noise_seed(seed: u64, n: usize, k: usize) -> u64 {
    seed ^ ((n as u64) << 32) ^ (k as u64 + 1).wrapping_mul(0x9e37_79b9_7f4a_7c15)
}

/// The deepest `k sigma` any camera allows for within `rho` of `p` (metres).
fn noise_margin(rig: &Rig, p: DVec3, rho: f64) -> f64 {
    rig.cameras.iter().enumerate().map(|(k, c)| rig.noise_of(k).margin(project(c, p).2 + rho)).fold(0.0, f64::max)
}

/// Whether principal column `pixel` is unknown from the sensor on: invalid and not filled.
fn black_spot(evidence: &Evidence, pixel: usize) -> bool {
    evidence.kinds()[0][pixel] == PixelKind::Invalid && evidence.occupied_from()[pixel] == 0.0
}

fn principal_pixel(rig: &Rig, x: DVec3) -> Option<usize> {
    let c = rig.principal();
    let (u, v, _) = project(c, x);
    pixel_of(&c.intrinsics, u, v).map(|(px, py)| py * c.intrinsics.width as usize + px)
}

#[derive(Default)]
struct NoiseStats {
    errors: Vec<f64>,
    outside_black: usize,
    nearer: usize,
    in_black: usize,
    worst_excess: f64,
    worst_excess_of_margin: f64,
    worst_nearer: f64,
}

fn run_noisy_scenes(seed: u64, scenes: &[usize], per_kind: usize) {
    let mut rng = SplitMix64::new(seed);
    let mut stats = NoiseStats {
        worst_excess: f64::NEG_INFINITY,
        worst_excess_of_margin: f64::NEG_INFINITY,
        ..NoiseStats::default()
    };
    let mut failures = Vec::new();
    for (n, &cameras) in scenes.iter().enumerate() {
        let scene = random_scene(&mut rng);
        let rig = kinect_rig(&mut rng, cameras);
        let clean = Images::render(&rig, &scene);
        let reference = Reference::new(&rig.cameras, &clean.depth, RHO + 0.3);
        let names: Vec<String> = rig.cameras.iter().map(|c| c.name.clone()).collect();
        let frame = scene.frame(&rig, |c, r| {
            let k = names.iter().position(|m| *m == c.name).expect("a rig camera");
            NoiseModel::kinect().apply(&mut r.depth, r.width, r.height, noise_seed(seed, n, k));
        });
        let evidence = Evidence::new(&rig, &frame, RobotShadow::default());
        let map = map(&rig);
        let query = Query::new(&map);
        let points = control_points(&mut rng, &rig, &scene, &reference, per_kind);
        assert!(points.len() >= 2 * per_kind, "scene {n}: only {} usable control points", points.len());
        for (p, kind) in points {
            let (b_safe, b_useful) = bounds(&rig, p, RHO);
            let margin = noise_margin(&rig, p, RHO);
            let r = query.evaluate_point(&evidence, &point(p, RHO), &options(Mode::All, false));
            let d_ref = reference.nearest(p, RHO + b_useful).unwrap_or(f64::INFINITY);
            let lib = if r.status == Status::Obstacle { r.distance } else { f64::INFINITY };
            if !matches!(r.status, Status::Obstacle | Status::Clear) {
                failures.push(format!("scene {n} point {p} ({kind:?}): status {:?}", r.status));
                continue;
            }
            // Safety.
            let bound = d_ref + b_safe + margin;
            if bound < RHO && lib > bound {
                failures.push(format!(
                    "SAFETY: scene {n} point {p} ({kind:?}): library {lib:.4}, clean truth {d_ref:.4}, bound {bound:.4}: {r:?}"
                ));
            }
            let (lib_c, ref_c) = (lib.min(RHO), d_ref.min(RHO));
            if lib_c >= RHO && ref_c >= RHO {
                continue;
            }
            if d_ref < RHO {
                let excess = lib_c - d_ref - b_safe;
                stats.worst_excess = stats.worst_excess.max(excess);
                stats.worst_excess_of_margin = stats.worst_excess_of_margin.max(excess / margin);
            }
            stats.errors.push((lib_c - ref_c).abs());
            let in_black = r.nearest.and_then(|o| principal_pixel(&rig, o)).is_some_and(|px| black_spot(&evidence, px));
            if in_black {
                stats.in_black += 1;
            } else {
                stats.outside_black += 1;
                stats.worst_nearer = stats.worst_nearer.max(ref_c - lib_c);
                if ref_c - lib_c > NEARER_BY {
                    stats.nearer += 1;
                }
            }
        }
    }
    let mut errors = stats.errors.clone();
    errors.sort_by(f64::total_cmp);
    let median = errors.get(errors.len() / 2).copied().unwrap_or(0.0);
    let share = stats.nearer as f64 / stats.outside_black.max(1) as f64;
    println!(
        "{} points with an obstacle within rho ({} answered from a black spot): median error {:.4} m, \
         nearer by > {NEARER_BY} m at {} of {} outside black spots ({:.1} %), worst nearer {:.4} m; \
         farther than truth + b_safe by at most {:.4} m ({:.2} of k sigma)",
        errors.len(),
        stats.in_black,
        median,
        stats.nearer,
        stats.outside_black,
        100.0 * share,
        stats.worst_nearer,
        stats.worst_excess,
        stats.worst_excess_of_margin
    );
    assert!(failures.is_empty(), "{} failures:\n{}", failures.len(), failures.join("\n"));
    assert!(errors.len() >= 20, "too few points with an obstacle: {}", errors.len());
    assert!(
        share <= NEARER_SHARE,
        "nearer by > {NEARER_BY} m at {:.1} % of the points outside black spots",
        100.0 * share
    );
    assert!(median <= MEDIAN_ERROR, "median error {median:.4} m");
}

#[test]
fn noisy_frames_two_to_four_cameras_safe_and_useful_against_the_clean_truth() {
    run_noisy_scenes(0x0005_eed0_0a10, &[2, 3, 4, 2, 3, 4, 2, 3, 4, 2, 3, 4], 8);
}

// ---------------------------------------------------------------------------------------------
// Detection capability (issue 10): a ball of diameter c anywhere in a noisy frame, also inside
// and behind dropouts and across depth edges, is never missed: every control point near it reads
// no farther than its exact distance to the ball plus b_safe.

/// Invalidates a disc of radius `r` (pixels) around `(u, v)` in a row-major depth image.
fn punch(depth: &mut [f32], width: usize, height: usize, u: f64, v: f64, r: f64) {
    for y in 0..height {
        for x in 0..width {
            let (dx, dy) = (x as f64 - u, y as f64 - v);
            if dx * dx + dy * dy <= r * r {
                depth[y * width + x] = 0.0;
            }
        }
    }
}

/// `noisy`: Kinect noise and the default noise model; else exact frames and `k = 0`, where the
/// hole rule alone must keep the ball (no noise margin to hide a rule that claims too much).
fn run_balls(seed: u64, c: f64, scenes: usize, noisy: bool, capability_rule: bool) {
    let mut rng = SplitMix64::new(seed);
    let mut failures = Vec::new();
    let (mut checked, mut placements) = (0, [0usize; 3]);
    // The ball's centre pixel per camera: valid, in a filled hole, in an unknown one.
    let mut centre_pixels = [0usize; 3];
    for n in 0..scenes {
        let base = random_scene(&mut rng);
        let cameras = 2 + rng.below(3);
        let source = std::path::Path::new("<ball rig>");
        let mut rig = kinect_rig(&mut rng, cameras).with_detection_capability(c, source).expect("valid capability");
        if !noisy {
            rig = with_noise(rig, DepthNoise::EXACT);
        }
        let radius = c / 2.0;
        // Where the ball goes: anywhere free, against a solid (a depth edge in some view), or
        // behind a solid from the principal camera.
        let placement = n % 3;
        let eye = rig.principal().world_from_camera.translation;
        let mut centre = None;
        for _ in 0..10_000 {
            let x = DVec3::new(rng.range(-0.7, 0.7), rng.range(-0.7, 0.7), rng.range(0.1, 1.3));
            let gap = base.distance_to_obstacles(x) - radius;
            let ok = match placement {
                0 => gap > 0.01,
                1 => gap > 0.002 && gap < 0.03,
                _ => gap > 0.01 && !base.visible_from(eye, x, radius),
            };
            if ok && cube_in_view(rig.principal(), x, RHO + VIEW_MARGIN, 1.0, rig.grid.d_min + 0.05, 4.9) {
                centre = Some(x);
                break;
            }
        }
        let Some(centre) = centre else { continue };
        placements[placement] += 1;
        let ball = Sphere { centre, radius };
        let mut primitives = base.primitives.clone();
        primitives.push(Primitive::obstacle(ball));
        let scene = Scene::new(primitives);
        // Per camera: Kinect noise, then with probability 3/4 a hole over the ball's image, from
        // well inside it to well beyond, at its centre or across its silhouette.
        let holes: Vec<(f64, f64)> = rig.cameras.iter().map(|_| (rng.uniform(), rng.range(0.3, 2.5))).collect();
        let offsets: Vec<DVec3> = rig.cameras.iter().map(|_| rng.unit_vector()).collect();
        let names: Vec<String> = rig.cameras.iter().map(|c| c.name.clone()).collect();
        let frame = scene.frame(&rig, |cam, r| {
            let k = names.iter().position(|m| *m == cam.name).expect("a rig camera");
            if noisy {
                NoiseModel::kinect().apply(&mut r.depth, r.width, r.height, noise_seed(seed, n, k));
            }
            let (chance, scale) = holes[k];
            if chance < 0.75 {
                let (u, v, z) = project(cam, centre);
                let image_radius = cam.intrinsics.fx * radius / z;
                let shift = if chance < 0.4 { 0.0 } else { image_radius };
                let (du, dv) = (offsets[k].x * shift, offsets[k].y * shift);
                punch(&mut r.depth, r.width, r.height, u + du, v + dv, scale * image_radius);
            }
        });
        let evidence = Evidence::new(&rig, &frame, RobotShadow::default());
        // Per camera, what the hole rule made of the pixel at the ball's centre.
        let fills = depthgrid::frame::evidence::hole_fills(&rig, &frame);
        for (k, cam) in rig.cameras.iter().enumerate() {
            let (u, v, _) = project(cam, centre);
            if let Some((x, y)) = pixel_of(&cam.intrinsics, u, v) {
                let i = y * cam.intrinsics.width as usize + x;
                let slot = match (frame.cameras[k].depth.metres[i] > 0.0, fills[k][i]) {
                    (true, _) => 0,
                    (false, depthgrid::frame::holes::Fill::None) => 2,
                    (false, _) => 1,
                };
                centre_pixels[slot] += 1;
            }
        }
        let map = map(&rig);
        let query = Query::new(&map);
        for _ in 0..6 {
            let p = centre + rng.unit_vector() * (radius + rng.range(0.02, 0.25));
            if scene.distance_to_obstacles(p) <= 0.0
                || !cube_in_view(rig.principal(), p, RHO + VIEW_MARGIN, 1.0, rig.grid.d_min + 0.05, 4.9)
            {
                continue;
            }
            let truth = ball.distance(p);
            let (b_safe, _) = bounds(&rig, p, RHO);
            let o = QueryOptions { capability_rule, ..options(Mode::All, false) };
            let r = query.evaluate_point(&evidence, &point(p, RHO), &o);
            checked += 1;
            if !(r.status == Status::Obstacle && r.distance <= truth + b_safe) {
                failures.push(format!(
                    "c {c}: scene {n} (placement {placement}) ball at {centre:.3}, point {p:.3}: ball at {truth:.4} + b_safe {b_safe:.4}, library {r:?}"
                ));
            }
        }
    }
    println!(
        "c = {c} m, noisy {noisy}: {checked} points near balls (placements free/against a solid/hidden: \
         {placements:?}; the ball's centre pixel valid/filled/unknown: {centre_pixels:?})"
    );
    assert!(checked >= 10 * scenes / 3, "only {checked} points checked");
    assert!(
        centre_pixels[1] > 0 && centre_pixels[2] > 0,
        "no ball in a filled or in an unknown hole: {centre_pixels:?}"
    );
    assert!(failures.is_empty(), "{} misses:\n{}", failures.len(), failures.join("\n"));
}

#[test]
fn an_object_of_the_detection_capability_is_never_missed() {
    run_balls(0x0005_eed0_0c05, depthgrid::rig::DEFAULT_DETECTION_CAPABILITY, 24, true, false);
    run_balls(0x0005_eed0_0c06, depthgrid::rig::DEFAULT_DETECTION_CAPABILITY, 24, false, false);
}

#[test]
fn an_object_of_the_detection_capability_is_never_missed_under_the_capability_rule() {
    run_balls(0x0005_eed0_0c05, depthgrid::rig::DEFAULT_DETECTION_CAPABILITY, 24, true, true);
    run_balls(0x0005_eed0_0c06, depthgrid::rig::DEFAULT_DETECTION_CAPABILITY, 24, false, true);
}

#[test]
fn an_object_of_twice_the_detection_capability_is_never_missed() {
    run_balls(0x0005_eed0_0c10, 2.0 * depthgrid::rig::DEFAULT_DETECTION_CAPABILITY, 24, true, false);
    run_balls(0x0005_eed0_0c11, 2.0 * depthgrid::rig::DEFAULT_DETECTION_CAPABILITY, 24, false, false);
}

#[test]
fn an_object_of_twice_the_detection_capability_is_never_missed_under_the_capability_rule() {
    run_balls(0x0005_eed0_0c10, 2.0 * depthgrid::rig::DEFAULT_DETECTION_CAPABILITY, 24, true, true);
    run_balls(0x0005_eed0_0c11, 2.0 * depthgrid::rig::DEFAULT_DETECTION_CAPABILITY, 24, false, true);
}

// ---------------------------------------------------------------------------------------------
// The robot's body from its URDF (issue 9): the bundled arm in random poses, 2-4 cameras.
//
// The reference's robot is the exact solids of the URDF (the scene's primitives, not the
// library's tessellated body): a voxel centre inside them is the robot, never possibly occupied;
// so is one whose pixel-centre ray in some camera is inside them at its depth there (a pixel's
// measurement holds across its cross-section, as for free space above). Everything else follows
// the reference of the module doc. The bounds are the module doc's, plus one principal pixel
// diagonal `w(D)` for the silhouette: a column whose centre ray grazes a link holds the link's
// body where half its cross-section does not.

/// Whether `x` is the robot's, for the reference (see above).
fn reference_robot(scene: &Scene, cameras: &[Camera], x: DVec3) -> bool {
    if scene.distance_to_robot(x) == 0.0 {
        return true;
    }
    cameras.iter().any(|c| {
        let (u, v, d) = project(c, x);
        let Some((px, py)) = pixel_of(&c.intrinsics, u, v) else { return false };
        d > 0.0 && scene.distance_to_robot(world_at(c, px as f64, py as f64, d)) == 0.0
    })
}

/// The arm of the bundled scene at random joint positions about its static pose (within about
/// 0.8 rad), standing at the world origin.
fn random_arm(rng: &mut SplitMix64) -> [f64; 7] {
    let mut q = depthgrid::scene::bundled::STATIC_JOINTS;
    for qi in &mut q {
        *qi += rng.range(-0.8, 0.8);
    }
    q
}

/// A robot for [`run_robot_scenes`]: its exact solids, its posed model and, per link with control
/// points, the link's name and how far along its `z` the points may lie (metres).
struct ArmDraw {
    solids: Vec<Primitive>,
    posed: std::sync::Arc<depthgrid::robot::PosedRobot>,
    links: Vec<(String, f64)>,
}

/// The bundled arm (URDF primitives, tessellated by the library) at random joints.
fn bundled_arm(rng: &mut SplitMix64) -> ArmDraw {
    use depthgrid::scene::bundled::{ARM_URDF, arm_urdf_path, posed_arm};
    let posed = std::sync::Arc::new(posed_arm(random_arm(rng)));
    let solids =
        depthgrid::scene::robot::robot_primitives(ARM_URDF, &arm_urdf_path(), Default::default(), &posed).unwrap();
    let links = [("link1", 0.38), ("link3", 0.38), ("link5", 0.38), ("link7", 0.17)];
    ArmDraw { solids, posed, links: links.map(|(l, a)| (l.to_string(), a)).to_vec() }
}

/// A 6-link arm of binary STL capsule meshes (about 1,000 triangles a link) at random joints;
/// its exact solids are the capsules the meshes are inscribed in.
fn mesh_arm(rng: &mut SplitMix64) -> ArmDraw {
    use depthgrid::robot::synthetic::{link_length, link_radius, random_arm_joints, write_mesh_arm};
    use depthgrid::robot::{LoadOptions, RobotModel};
    static MODEL: std::sync::OnceLock<RobotModel> = std::sync::OnceLock::new();
    let model = MODEL.get_or_init(|| {
        let dir = std::env::temp_dir().join(format!("depthgrid-mesh-arm-{}", std::process::id()));
        let urdf = write_mesh_arm(&dir, 6, 1000).unwrap();
        RobotModel::load(&urdf, &LoadOptions::default()).unwrap()
    });
    // The base at 0.4 m below the cell's centre, so that the arm reaches through it.
    let base = depthgrid::camera::Pose { rotation: glam::DMat3::IDENTITY, translation: DVec3::new(0.0, 0.0, -0.1) };
    let posed = std::sync::Arc::new(model.pose(&base, &random_arm_joints(6, 1.2, rng)).unwrap());
    let mut solids = vec![Primitive::robot(Cuboid::axis_aligned(
        base.transform_point(DVec3::new(0.0, 0.0, 0.05)),
        DVec3::new(0.15, 0.15, 0.05),
    ))];
    let mut links = Vec::new();
    for i in 0..6 {
        let name = format!("link{}", i + 1);
        let pose = posed.link_pose(&name).unwrap();
        let (a, b) = (pose.transform_point(DVec3::ZERO), pose.transform_point(DVec3::Z * link_length(i)));
        solids.push(Primitive::robot(Capsule { a, b, radius: link_radius(i) }));
        links.push((name, link_length(i)));
    }
    ArmDraw { solids, posed, links }
}

/// `max_nearer`: the share of points allowed nearer than the reference by more than `b_useful`.
/// Whether some point within `radius` of `x` is exactly unseen by every camera of `rig` and
/// inside no solid, robot or not (20,000 random draws, fixed seed).
fn exactly_unseen_within(scene: &Scene, rig: &Rig, x: DVec3, radius: f64) -> bool {
    let mut rng = SplitMix64::new(0x0005_ee11);
    (0..20_000).any(|_| {
        let y = x + rng.unit_vector() * rng.range(0.0, radius);
        scene.distance_to_robot(y) > 0.0
            && scene.distance_to_obstacles(y) > 0.0
            && rig.cameras.iter().all(|c| !scene.visible_from(c.world_from_camera.translation, y, 0.0))
    })
}

/// A random scene around the arm: no obstacle inside it (a solid that overlaps the robot is
/// part of neither), the arm's exact solids and its tessellated body.
fn arm_scene(
    rng: &mut SplitMix64,
    robot: Vec<Primitive>,
    posed: &std::sync::Arc<depthgrid::robot::PosedRobot>,
) -> Scene {
    let mut primitives = random_scene(rng).primitives;
    let robot_scene = Scene::new(robot.clone());
    primitives.retain(|p| {
        let Some(b) = p.shape.bounding_sphere() else { return true };
        robot_scene.distance_to_robot(b.centre) > b.radius + 0.02
    });
    primitives.extend(robot);
    Scene { primitives, robot: Some(posed.clone()) }
}

/// A random point on a link's axis, on its surface or 8-20 cm around it, when its surveillance
/// cube is in every camera's view and it lies in no obstacle.
fn link_point(
    rng: &mut SplitMix64,
    links: &[(String, f64)],
    posed: &depthgrid::robot::PosedRobot,
    rig: &Rig,
    scene: &Scene,
) -> Option<DVec3> {
    let (link, length) = &links[rng.below(links.len())];
    let pose = posed.link_pose(link).unwrap();
    let along = rng.range(0.0, *length);
    let radial = match rng.below(3) {
        0 => 0.0,
        1 => 0.035,
        _ => rng.range(0.08, 0.2),
    };
    let phi = rng.range(0.0, std::f64::consts::TAU);
    let p = pose.transform_point(DVec3::new(radial * phi.cos(), radial * phi.sin(), along));
    let half = RHO + VIEW_MARGIN;
    let grid = &rig.grid;
    let d_max = grid.d_min + grid.delta_d * grid.cells as f64;
    let (principal, rest) = rig.cameras.split_first().unwrap();
    let in_view = cube_in_view(principal, p, half, 1.0, grid.d_min + 0.05, d_max - 0.05)
        && rest.iter().all(|c| cube_in_view(c, p, half, 1.0, 0.2, 100.0));
    (in_view && scene.distance_to_obstacles(p) > 0.0).then_some(p)
}

fn run_robot_scenes(
    seed: u64,
    cameras: &[usize],
    per_scene: usize,
    draw_arm: fn(&mut SplitMix64) -> ArmDraw,
    max_nearer: f64,
) {
    let mut rng = SplitMix64::new(seed);
    let (mut checked, mut on_robot, mut failures, mut nearer, mut explained) = (0, 0, Vec::new(), Vec::new(), 0);
    let (mut worst_farther, mut worst_nearer, mut robot_distance_sum) = (0.0f64, 0.0f64, 0.0);
    for (n, &count) in cameras.iter().enumerate() {
        let ArmDraw { solids: robot, posed, links } = draw_arm(&mut rng);
        let scene = arm_scene(&mut rng, robot, &posed);
        let rig = random_rig(&mut rng, count);
        let frame = scene.frame(&rig, |_, _| {});
        let depth: Vec<Vec<f32>> = frame.cameras.iter().map(|c| c.depth.metres.clone()).collect();
        let map = map(&rig);
        let evidence = Evidence::new(&rig, &frame, RobotShadow::Geometry);
        let query = Query::new(&map);
        let reference = Reference::new(&rig.cameras, &depth, RHO + 0.3);
        let occupied = |x: DVec3| !reference.free(x) && !reference_robot(&scene, &rig.cameras, x);
        let nearest = |p: DVec3, radius: f64| {
            reference.offsets.iter().take_while(|(_, l)| *l <= radius).find(|(v, _)| occupied(p + *v)).map(|(_, l)| *l)
        };
        // Points on the links' axes and surfaces, and around the arm.
        let mut points = Vec::new();
        for _ in 0..50 * per_scene {
            if points.len() >= per_scene {
                break;
            }
            if let Some(p) = link_point(&mut rng, &links, &posed, &rig, &scene) {
                points.push((p, scene.distance_to_robot(p) == 0.0));
            }
        }
        assert!(points.len() >= per_scene / 2, "scene {n}: only {} usable points", points.len());
        for (p, inside) in points {
            let (b_safe, b_useful) = bounds(&rig, p, RHO);
            let w = b_safe;
            let r = query.evaluate_point(&evidence, &point(p, RHO), &options(Mode::All, false));
            let d_ref = nearest(p, RHO + b_useful + w);
            checked += 1;
            if let Some(d) = d_ref.filter(|&d| d + b_safe + w < RHO)
                && !(r.status == Status::Obstacle && r.distance <= d + b_safe + w)
            {
                failures
                    .push(format!("SAFETY scene {n} point {p} (on robot {inside}): reference {d:.4}, library {r:?}"));
            }
            if r.status == Status::Obstacle {
                match d_ref {
                    Some(d) if d <= r.distance + b_useful => {}
                    _ if r.nearest.is_some_and(|x| exactly_unseen_within(&scene, &rig, x, 0.03)) => explained += 1,
                    _ => nearer.push(format!(
                        "scene {n} point {p}: reference {d_ref:?}, library {r:?}; nearest {:?} from the robot, {:?} from obstacles",
                        r.nearest.map(|x| scene.distance_to_robot(x)),
                        r.nearest.map(|x| scene.distance_to_obstacles(x))
                    )),
                }
                if let Some(d) = d_ref {
                    worst_farther = worst_farther.max(r.distance - d);
                    worst_nearer = worst_nearer.max(d - r.distance);
                }
            }
            if inside {
                on_robot += 1;
                robot_distance_sum += r.distance.min(RHO);
            }
        }
    }
    println!(
        "{checked} points ({on_robot} on the robot, mean distance {:.3} m): library farther than the reference by at most {worst_farther:.4} m, nearer by at most {worst_nearer:.4} m",
        robot_distance_sum / on_robot.max(1) as f64
    );
    assert!(on_robot > 0, "the draw must put points on the robot");
    assert!(failures.is_empty(), "{} failures:\n{}", failures.len(), failures.join("\n"));
    // Usefulness. Behind a link the space hidden from every camera can be a wedge thinner than the
    // lattice, which the reference misses: a point much nearer than the reference counts as
    // explained when exactly unseen space (ray casts on the exact solids) lies within 3 cm of
    // the library's nearest point. The rest read a gray cell right behind a link that the
    // conservative footprint test (errata item 3) leaves unconfirmed; `max_nearer` is their
    // share measured on these seeds, rounded up.
    println!("{explained} points much nearer than the reference explained by exactly unseen space");
    println!("{} points nearer than the reference by more than b_useful:\n{}", nearer.len(), nearer.join("\n"));
    assert!(
        nearer.len() as f64 <= max_nearer * checked as f64,
        "{} of {checked} points much nearer than the reference",
        nearer.len()
    );
}

#[test]
fn robot_body_from_the_urdf_safe_and_useful_in_random_poses() {
    // Measured: 2 of 96 points much nearer, 1 explained, 1 not (1 %).
    run_robot_scenes(0x0009_a7a1_0001, &[2, 3, 4, 2, 3, 4], 16, bundled_arm, 0.02);
}

#[test]
fn mesh_robot_body_safe_and_useful_in_random_poses() {
    // Measured: 8 of 64 points much nearer, by up to 0.4 m; 6 explained, 2 not (3 %).
    run_robot_scenes(0x0009_3e54_0001, &[2, 3, 4, 3], 16, mesh_arm, 0.05);
}

// ---------------------------------------------------------------------------------------------
// The detection-capability rule (README deviation 17, `QueryOptions::capability_rule`), against
// its own brute-force reference, which shares no code with the probes.
//
// U: the lattice nodes no camera shows free (as above), less the robot's (scenes with a robot).
// C: the nodes `v` whose ball of radius `c/2 - h_c sqrt(3)/2` lies in U, tested at every node of
// a lattice of step `h_c = 5 mm` inside it (erosion by a ball, brute force). Conservative: a true
// centre `x` (its ball of radius `c/2` in U) has a node within `h_c sqrt(3)/2`, whose smaller
// ball lies inside `x`'s, so no centre is dropped for the lattice's sake; the reference may keep
// centres whose full ball does not fit (the safety check is the stricter for it).
// S: the principal's measured points (pixel-centre ray at the measured depth), the robot's left
// out. Reference distance: `min(dist(p, S), dist(p, C) - c/2)`, at least 0.

/// Lattice step of the capability reference (metres).
const HC: f64 = 0.005;

struct CapabilityReference {
    /// Lattice offsets (in steps of `HC`) sorted by length (metres), up to the largest radius.
    offsets: Vec<([i32; 3], f64)>,
    /// The eroding ball's offsets.
    ball: Vec<[i32; 3]>,
    half: f64,
}

impl CapabilityReference {
    fn new(c: f64, radius: f64) -> Self {
        let lattice = |r: f64| {
            let n = (r / HC).ceil() as i32;
            let mut v = Vec::new();
            for i in -n..=n {
                for j in -n..=n {
                    for k in -n..=n {
                        let l = DVec3::new(i as f64, j as f64, k as f64).length() * HC;
                        if l <= r {
                            v.push(([i, j, k], l));
                        }
                    }
                }
            }
            v.sort_by(|a, b| a.1.total_cmp(&b.1));
            v
        };
        let ball = lattice(c / 2.0 - HC * 3f64.sqrt() / 2.0).into_iter().map(|(k, _)| k).collect();
        CapabilityReference { offsets: lattice(radius + c / 2.0), ball, half: c / 2.0 }
    }

    /// `dist(p, C) - c/2` (at least 0) for a centre within `radius + c/2` of `p`, if any.
    fn nearest_centre(&self, p: DVec3, radius: f64, unseen: impl Fn(DVec3) -> bool) -> Option<f64> {
        let mut memo = std::collections::HashMap::new();
        let mut occupied = |k: [i32; 3]| {
            *memo.entry(k).or_insert_with(|| unseen(p + DVec3::new(k[0] as f64, k[1] as f64, k[2] as f64) * HC))
        };
        for &(k, l) in self.offsets.iter().take_while(|(_, l)| *l <= radius + self.half) {
            if occupied(k) && self.ball.iter().all(|e| occupied([k[0] + e[0], k[1] + e[1], k[2] + e[2]])) {
                return Some((l - self.half).max(0.0));
            }
        }
        None
    }
}

/// The distance from `p` to the nearest measured point of camera `c` (`depth`, metres), those
/// `skip` names left out.
fn measured_surface_distance(c: &Camera, depth: &[f32], p: DVec3, skip: impl Fn(DVec3) -> bool) -> f64 {
    let i = &c.intrinsics;
    let mut best = f64::INFINITY;
    for (n, &m) in depth.iter().enumerate() {
        if !(m.is_finite() && m > 0.0) {
            continue;
        }
        let s = world_at(c, (n % i.width as usize) as f64, (n / i.width as usize) as f64, m as f64);
        let d = (s - p).length();
        if d < best && !skip(s) {
            best = d;
        }
    }
    best
}

#[derive(Default)]
struct CapabilityStats {
    checked: usize,
    obstacle: usize,
    worst_farther: f64,
    worst_nearer: f64,
    nearer: Vec<String>,
    failures: Vec<String>,
}

impl CapabilityStats {
    /// Checks the library's answer `r` at `p` against the reference distance `d_ref` (`None`:
    /// nothing within `rho + b_useful`), with the module doc's bounds.
    fn check(&mut self, what: &str, p: DVec3, r: &PointResult, d_ref: Option<f64>, (b_safe, b_useful): (f64, f64)) {
        self.checked += 1;
        if let Some(d) = d_ref.filter(|&d| d + b_safe < RHO)
            && !(r.status == Status::Obstacle && r.distance <= d + b_safe)
        {
            self.failures.push(format!("SAFETY {what} point {p}: reference {d:.4}, b_safe {b_safe:.4}, library {r:?}"));
        }
        if r.status == Status::Obstacle {
            self.obstacle += 1;
            if let Some(d) = d_ref {
                if r.distance > d + b_safe {
                    self.failures
                        .push(format!("SAFETY {what} point {p}: reference {d:.4}, b_safe {b_safe:.4}, library {r:?}"));
                }
                self.worst_farther = self.worst_farther.max(r.distance - d);
                self.worst_nearer = self.worst_nearer.max(d - r.distance);
            }
            if !d_ref.is_some_and(|d| d <= r.distance + b_useful) {
                self.nearer
                    .push(format!("{what} point {p}: reference {d_ref:?}, b_useful {b_useful:.4}, library {r:?}"));
            }
        } else if r.status != Status::Clear {
            self.failures.push(format!("{what} point {p}: status {r:?} (the cube is inside every view)"));
        }
    }

    fn finish(&self, max_nearer: f64) {
        println!(
            "{} points, {} obstacle: library farther than the reference by at most {:.4} m, nearer by at most {:.4} m",
            self.checked, self.obstacle, self.worst_farther, self.worst_nearer
        );
        println!(
            "{} points nearer than the reference by more than b_useful:\n{}",
            self.nearer.len(),
            self.nearer.join("\n")
        );
        assert!(self.failures.is_empty(), "{} failures:\n{}", self.failures.len(), self.failures.join("\n"));
        assert!(
            self.nearer.len() as f64 <= max_nearer * self.checked as f64,
            "{} of {} points much nearer than the reference",
            self.nearer.len(),
            self.checked
        );
    }
}

/// Whether an obstacle's direction is what eq. (11) makes it, the mean of `count` unit vectors:
/// at most 1 long, and exactly 1 for one pixel.
fn is_mean_of_unit_vectors(r: &PointResult) -> bool {
    let length = r.direction.length();
    r.status != Status::Obstacle || (length <= 1.0 + 1e-9 && (r.count != 1 || (length - 1.0).abs() <= 1e-9))
}

fn capability(mode: Mode) -> QueryOptions {
    QueryOptions { capability_rule: true, ..options(mode, false) }
}

fn run_capability_scenes(seed: u64, scenes: &[usize], per_kind: usize, max_nearer: f64) {
    let mut rng = SplitMix64::new(seed);
    let mut stats = CapabilityStats::default();
    for (n, &cameras) in scenes.iter().enumerate() {
        let scene = random_scene(&mut rng);
        let rig = random_rig(&mut rng, cameras);
        let images = Images::render(&rig, &scene);
        let map = map(&rig);
        let evidence = images.evidence(&rig, false, RobotShadow::default());
        let reference = Reference::new(&rig.cameras, &images.depth, RHO + 0.3);
        let eroded = CapabilityReference::new(rig.detection_capability, RHO + 0.15);
        let query = Query::new(&map);
        for (p, kind) in control_points(&mut rng, &rig, &scene, &reference, per_kind) {
            let bounds = bounds(&rig, p, RHO);
            let all = query.evaluate_point(&evidence, &point(p, RHO), &capability(Mode::All));
            let surface = measured_surface_distance(rig.principal(), &images.depth[0], p, |_| false);
            let centre = eroded.nearest_centre(p, RHO + bounds.1, |x| !reference.free(x));
            let d_ref = Some(centre.map_or(surface, |c| c.min(surface))).filter(|&d| d <= RHO + bounds.1);
            stats.check(&format!("scene {n} ({kind:?})"), p, &all, d_ref, bounds);
            // The modes agree under the rule too; it never reads farther than without it by more
            // than the cells' rounding allows, and never nearer than `c/2` less.
            let image = query.evaluate_point(&evidence, &point(p, RHO), &capability(Mode::Image));
            let min = query.evaluate_point(&evidence, &point(p, RHO), &capability(Mode::Min));
            if (image.status, image.count, image.distance.to_bits()) != (all.status, all.count, all.distance.to_bits())
                || min.status != all.status
                || (min.distance - all.distance).abs() > 1e-12 && min.distance != all.distance
            {
                stats
                    .failures
                    .push(format!("scene {n} point {p}: modes differ: all {all:?} image {image:?} min {min:?}"));
            }
            if !is_mean_of_unit_vectors(&all) {
                stats.failures.push(format!("scene {n} point {p}: the direction is no mean of unit vectors: {all:?}"));
            }
            let off = query.evaluate_point(&evidence, &point(p, RHO), &options(Mode::All, false));
            if all.status == Status::Obstacle
                && off.status == Status::Obstacle
                && all.distance < off.distance - rig.detection_capability / 2.0 - 1e-9
            {
                stats
                    .failures
                    .push(format!("scene {n} point {p}: {all:?} nearer than c/2 less than without the rule {off:?}"));
            }
        }
    }
    stats.finish(max_nearer);
}

#[test]
fn capability_rule_two_cameras_safe_and_useful_against_the_eroded_reference() {
    run_capability_scenes(0x0005_eed0_0172, &[2, 2, 2, 2], 8, 0.05);
}

#[test]
fn capability_rule_three_cameras_safe_and_useful_against_the_eroded_reference() {
    run_capability_scenes(0x0005_eed0_0173, &[3, 3, 3, 3], 8, 0.05);
}

/// How deep `p` lies inside the robot's solids (metres): the shortest way out over 400 fixed
/// directions, in steps of 1 mm.
fn depth_inside_robot(scene: &Scene, p: DVec3) -> f64 {
    let mut rng = SplitMix64::new(0x0005_ee12);
    (0..400)
        .map(|_| {
            let dir = rng.unit_vector();
            (0..200).map(|s| s as f64 * 1e-3).find(|&t| scene.distance_to_robot(p + dir * t) > 0.0).unwrap_or(0.2)
        })
        .fold(f64::INFINITY, f64::min)
}

/// The robot scenes of [`run_robot_scenes`] under the capability rule, against the eroded
/// reference (the robot's interior, as [`reference_robot`] has it, is not unseen space), seen by
/// Kinect-like cameras ([`kinect_rig`]: the rule's probes are a pixel diagonal shorter than
/// `c/2`, and [`random_rig`]'s 1.4 cm pixels at 2.5 m leave them little room). Returns
/// the clearances (distance less the depth inside the robot) of the points on the robot, without
/// and with the rule.
fn run_robot_capability_scenes(
    seed: u64,
    cameras: &[usize],
    per_scene: usize,
    draw_arm: fn(&mut SplitMix64) -> ArmDraw,
    max_nearer: f64,
) -> (Vec<f64>, Vec<f64>) {
    let mut rng = SplitMix64::new(seed);
    let (mut stats, mut off_stats) = (CapabilityStats::default(), CapabilityStats::default());
    let (mut before, mut after) = (Vec::new(), Vec::new());
    for (n, &count) in cameras.iter().enumerate() {
        let ArmDraw { solids: robot, posed, links } = draw_arm(&mut rng);
        let scene = arm_scene(&mut rng, robot, &posed);
        let rig = kinect_rig(&mut rng, count);
        let frame = scene.frame(&rig, |_, _| {});
        let depth: Vec<Vec<f32>> = frame.cameras.iter().map(|c| c.depth.metres.clone()).collect();
        let map = map(&rig);
        let evidence = Evidence::new(&rig, &frame, RobotShadow::Geometry);
        let query = Query::new(&map);
        let reference = Reference::new(&rig.cameras, &depth, RHO + 0.3);
        let eroded = CapabilityReference::new(rig.detection_capability, RHO + 0.15);
        let unseen = |x: DVec3| !reference.free(x) && !reference_robot(&scene, &rig.cameras, x);
        let mut points = 0;
        for _ in 0..50 * per_scene {
            if points >= per_scene {
                break;
            }
            let Some(p) = link_point(&mut rng, &links, &posed, &rig, &scene) else { continue };
            points += 1;
            let (b_safe, b_useful) = bounds(&rig, p, RHO);
            // The module doc's silhouette allowance, as in `run_robot_scenes`.
            let bounds = (2.0 * b_safe, b_useful);
            let r = query.evaluate_point(&evidence, &point(p, RHO), &capability(Mode::All));
            let surface =
                measured_surface_distance(rig.principal(), &depth[0], p, |s| scene.distance_to_robot(s) < 1e-4);
            let centre = eroded.nearest_centre(p, RHO + b_useful, unseen);
            let d_ref = Some(centre.map_or(surface, |c| c.min(surface))).filter(|&d| d <= RHO + b_useful);
            if !is_mean_of_unit_vectors(&r) {
                stats.failures.push(format!("scene {n} point {p}: the direction is no mean of unit vectors: {r:?}"));
            }
            let off = query.evaluate_point(&evidence, &point(p, RHO), &options(Mode::All, false));
            off_stats.check(&format!("scene {n}, without the rule"), p, &off, d_ref, bounds);
            let nearer = stats.nearer.len();
            stats.check(&format!("scene {n}"), p, &r, d_ref, bounds);
            if stats.nearer.len() > nearer
                && let Some(x) = r.nearest
            {
                let seen: Vec<bool> =
                    rig.cameras.iter().map(|c| scene.visible_from(c.world_from_camera.translation, x, 0.0)).collect();
                let c0 = rig.principal();
                let (u, v, z) = project(c0, x);
                let (px, py) = pixel_of(&c0.intrinsics, u, v).unwrap();
                let pix = py * c0.intrinsics.width as usize + px;
                let gd = map.grid().cell_of_depth_clamped(z);
                let st = query.cell_state(&evidence, px as u32, py as u32, gd, &capability(Mode::All));
                let dbg = format!(
                    " [pixel ({px},{py}) u {u:.2} v {v:.2} z {z:.4} cell {gd} {:.4}..{:.4}: kind {:?} occupied_from {} robot {} state {st:?}]",
                    map.grid().near(gd),
                    map.grid().far(gd),
                    evidence.kinds()[0][pix],
                    evidence.occupied_from()[pix],
                    evidence.principal_robot_depth()[pix]
                );
                let last = stats.nearer.last_mut().unwrap();
                last.push_str(&dbg);
                last.push_str(&format!(
                    "; nearest {:.4} from the robot, {:.4} from obstacles, seen {seen:?}, unseen {}",
                    scene.distance_to_robot(x),
                    scene.distance_to_obstacles(x),
                    unseen(x)
                ));
            }
            if scene.distance_to_robot(p) == 0.0 {
                let inside = depth_inside_robot(&scene, p);
                before.push(off.distance.min(RHO) - inside);
                after.push(r.distance.min(RHO) - inside);
            }
        }
        assert!(points >= per_scene / 2, "scene {n}: only {points} usable points");
    }
    let (b, a) = (median(before.clone()), median(after.clone()));
    println!(
        "clearance of {} points on the links (distance - depth inside): median {b:.4} m without the rule, {a:.4} m with it",
        after.len()
    );
    println!(
        "without the rule, {} of {} points much nearer than the eroded reference; with it, {}",
        off_stats.nearer.len(),
        off_stats.checked,
        stats.nearer.len()
    );
    stats.finish(max_nearer);
    (before, after)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

#[test]
fn robot_body_under_the_capability_rule_reads_real_unknown_space_not_its_own_radius() {
    // Measured on these seeds: median clearance -0.0014 m without the rule, 0.0421 m with it (65
    // points on the links). Much nearer than the eroded reference: 39 of 96 points with the
    // rule, 61 without; those left read kept cells beside a link's silhouette pixels, where the
    // probes, a pixel diagonal short of `c/2`, do not reach out of the sliver.
    let (before, after) = run_robot_capability_scenes(0x0009_a7a1_0001, &[2, 3, 4, 2, 3, 4], 16, bundled_arm, 0.45);
    let (b, a) = (median(before), median(after.clone()));
    assert!(after.len() >= 10, "only {} points on the robot", after.len());
    assert!(a > 0.03 && a > b + 0.025, "median clearance {a:.4} m with the rule, {b:.4} m without");
}

#[test]
fn mesh_robot_body_under_the_capability_rule_reads_real_unknown_space_not_its_own_radius() {
    // Measured on these seeds: median clearance 0.0084 m without the rule, 0.0456 m with it (44
    // points on the links). Much nearer than the eroded reference: 22 of 64 points with the
    // rule, 39 without (as above).
    let (before, after) = run_robot_capability_scenes(0x0009_3e54_0001, &[2, 3, 4, 3], 16, mesh_arm, 0.40);
    let (b, a) = (median(before), median(after.clone()));
    assert!(after.len() >= 10, "only {} points on the robot", after.len());
    assert!(a > 0.03 && a > b + 0.025, "median clearance {a:.4} m with the rule, {b:.4} m without");
}

#[test]
fn capability_rule_keeps_balls_behind_a_thin_rod_and_across_the_image_edge() {
    // The probes' borders: a ball of size `c` hidden from the principal behind a rod thinner
    // than `c` near it (the principal's own lateral probes land in the rod's shadow), and a ball
    // across the principal image's edge (probes whose footprint leaves the image show nothing
    // free). Exact sensors (`k = 0`) and the Kinect model, 2-4 cameras.
    let c = depthgrid::rig::DEFAULT_DETECTION_CAPABILITY;
    let radius = c / 2.0;
    let mut rng = SplitMix64::new(0x0005_eed0_0174);
    let (mut checked, mut failures, mut hidden) = (0, Vec::new(), 0);
    for n in 0..16 {
        let base = random_scene(&mut rng);
        let mut rig = kinect_rig(&mut rng, 2 + n % 3);
        if n % 4 < 2 {
            rig = with_noise(rig, DepthNoise::EXACT);
        }
        let principal = rig.principal().clone();
        let i = principal.intrinsics;
        let eye = principal.world_from_camera.translation;
        let rod = n % 2 == 0;
        let (px, py) = if rod {
            (rng.range(200.0, 440.0), rng.range(150.0, 330.0))
        } else {
            let x = if rng.below(2) == 0 { rng.range(0.0, 5.0) } else { i.width as f64 - 1.0 - rng.range(0.0, 5.0) };
            (x, rng.range(60.0, 420.0))
        };
        let centre = world_at(&principal, px, py, rng.range(1.8, 3.0));
        if base.distance_to_obstacles(centre) < radius + 0.03 {
            continue;
        }
        let mut primitives = base.primitives.clone();
        primitives.push(Primitive::obstacle(Sphere { centre, radius }));
        if rod {
            let at = eye + (centre - eye).normalize() * 0.9;
            let across = principal.world_from_camera.rotation * DVec3::Y;
            primitives.push(Primitive::obstacle(Capsule {
                a: at - across * 0.3,
                b: at + across * 0.3,
                radius: c / 4.0,
            }));
        }
        let scene = Scene::new(primitives);
        if rod && !scene.visible_from(eye, centre + (eye - centre).normalize() * radius, 1e-3) {
            hidden += 1;
        }
        let frame = scene.frame(&rig, |_, _| {});
        let evidence = Evidence::new(&rig, &frame, RobotShadow::default());
        let map = map(&rig);
        let query = Query::new(&map);
        let ball = Sphere { centre, radius };
        for _ in 0..8 {
            let p = centre + rng.unit_vector() * (radius + rng.range(0.01, 0.2));
            let (u, v, z) = project(&principal, p);
            if scene.distance_to_obstacles(p) <= 0.0 || !i.contains(u, v) || z <= rig.grid.d_min + 0.05 {
                continue;
            }
            let truth = ball.distance(p);
            let (b_safe, _) = bounds(&rig, p, RHO);
            let r = query.evaluate_point(&evidence, &point(p, RHO), &capability(Mode::All));
            checked += 1;
            if r.status == Status::Clear || r.distance > truth + b_safe {
                failures.push(format!("scene {n} (rod {rod}) ball at {centre:.3}, point {p:.3}: ball at {truth:.4} + b_safe {b_safe:.4}, library {r:?}"));
            }
        }
    }
    println!("{checked} points near balls, {hidden} balls hidden from the principal behind a rod");
    assert!(checked >= 40 && hidden >= 2, "{checked} points, {hidden} hidden balls");
    assert!(failures.is_empty(), "{} misses:\n{}", failures.len(), failures.join("\n"));
}

#[test]
fn bundled_control_points_on_the_links_read_beyond_their_own_surface_under_the_capability_rule() {
    // The bundled scene without noise, the arm's body from its URDF. Without the rule every point
    // reads the sliver behind its own link: clearance (distance - link radius) -2 to -4 mm. With
    // it, measured: 4.8 mm (cp4, the nearest unknown space then lies at the next link) to 13 cm
    // (cp0), median 2.0 cm.
    let b = bundled();
    let posed = b.scene.robot.clone().expect("the bundled arm");
    let frame = b.images.frame(&b.rig, true).with_robot_body(&b.rig, &posed);
    let evidence = Evidence::new(&b.rig, &frame, RobotShadow::Geometry);
    let query = Query::new(&b.map);
    let specs = depthgrid::scene::bundled::point_set().points;
    let mut clearances = Vec::new();
    for (cp, spec) in b.points.iter().zip(&specs) {
        assert_eq!(cp.id, spec.id);
        let radius = spec.radius.expect("the bundled points have their link's radius");
        let off = query.evaluate_point(&evidence, &point(cp.position, cp.rho), &options(Mode::All, false));
        let on = query.evaluate_point(&evidence, &point(cp.position, cp.rho), &capability(Mode::All));
        println!("{}: without {} | with {}", cp.id, describe(&off), describe(&on));
        assert!(off.distance - radius < 0.0, "{}: without the rule it reads the sliver behind its link", cp.id);
        assert_eq!(on.status, Status::Obstacle, "{}", cp.id);
        clearances.push(on.distance - radius);
    }
    println!("clearances with the rule: {clearances:.4?}");
    assert!(clearances.iter().all(|&c| c > 0.0), "{clearances:?}");
    assert!(median(clearances.clone()) > 0.015, "{clearances:?}");
}
