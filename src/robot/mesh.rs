//! A link's geometry as triangles in the link frame (metres): primitives tessellated, STL and OBJ
//! meshes read, everything split into shells (connected pieces) that are closed and oriented
//! outward where they can be.
//!
//! Primitives are tessellated *inscribed*: every vertex lies on the true surface and the solid is
//! convex, so the polyhedron lies inside the true solid and the robot's volume is never
//! over-claimed. Circles get as many segments as keep the radial error (the true surface's
//! largest distance outside a face) at or below [`TESSELLATION_ERROR_M`] = 0.5 mm, for radii up to
//! 6 m on cylinders and 3 m on spheres (the segment caps); a 0.1 m radius gives a 32-gon.

use std::collections::HashMap;
use std::f64::consts::PI;
use std::path::Path;

use glam::DVec3;

/// The largest radial error of a tessellated cylinder or sphere (metres), within the radii above.
pub const TESSELLATION_ERROR_M: f64 = 0.5e-3;

const MIN_SEGMENTS: usize = 8;
const MAX_CIRCLE_SEGMENTS: usize = 256;
const MAX_SPHERE_FREQUENCY: u32 = 64;

/// A connected piece of a link's surface in the link frame (metres).
#[derive(Clone, Debug, PartialEq)]
pub struct Shell {
    pub vertices: Vec<DVec3>,
    /// Counter-clockwise seen from outside when `closed`.
    pub triangles: Vec<[u32; 3]>,
    /// Every edge is used as often in one direction as in the other (a 2-cycle: the shell bounds
    /// a volume and a ray's crossings alternate in and out), with a positive volume after
    /// orientation. An open shell is a surface only: nothing is assumed behind it.
    pub closed: bool,
}

/// An indexed triangle mesh before it is split into shells.
#[derive(Clone, Debug, Default)]
pub struct RawMesh {
    pub vertices: Vec<DVec3>,
    pub triangles: Vec<[u32; 3]>,
}

impl RawMesh {
    fn push_vertex(&mut self, v: DVec3) -> u32 {
        self.vertices.push(v);
        (self.vertices.len() - 1) as u32
    }

    /// Applies `f` to every vertex.
    pub fn map(mut self, f: impl Fn(DVec3) -> DVec3) -> RawMesh {
        for v in &mut self.vertices {
            *v = f(*v);
        }
        self
    }
}

/// Segments of a circle of `radius` whose inscribed polygon stays within the error bound:
/// `radius (1 - cos(pi / n)) <= TESSELLATION_ERROR_M`.
pub fn circle_segments(radius: f64) -> usize {
    let mut n = MIN_SEGMENTS;
    while n < MAX_CIRCLE_SEGMENTS && radius * (1.0 - (PI / n as f64).cos()) > TESSELLATION_ERROR_M {
        n += 1;
    }
    n
}

/// The axis-aligned box of `size` (metres) centred on the origin: 12 triangles, exact.
pub fn box_mesh(size: DVec3) -> RawMesh {
    let h = size / 2.0;
    let mut m = RawMesh::default();
    for i in 0..8 {
        let s = |bit: u32| if i & (1 << bit) != 0 { 1.0 } else { -1.0 };
        m.push_vertex(DVec3::new(s(0) * h.x, s(1) * h.y, s(2) * h.z));
    }
    // Faces as quads (outward, counter-clockwise), vertex index bits: x = 1, y = 2, z = 4.
    for [a, b, c, d] in [[0, 4, 6, 2], [1, 3, 7, 5], [0, 1, 5, 4], [2, 6, 7, 3], [0, 2, 3, 1], [4, 5, 7, 6]] {
        m.triangles.push([a, b, c]);
        m.triangles.push([a, c, d]);
    }
    m
}

/// The cylinder of `radius` and `length` (metres) around the z axis, centred on the origin, its
/// circles inscribed with [`circle_segments`].
pub fn cylinder_mesh(radius: f64, length: f64) -> RawMesh {
    let n = circle_segments(radius) as u32;
    let h = length / 2.0;
    let mut m = RawMesh::default();
    let bottom = m.push_vertex(DVec3::new(0.0, 0.0, -h));
    let top = m.push_vertex(DVec3::new(0.0, 0.0, h));
    for i in 0..n {
        let (s, c) = (2.0 * PI * i as f64 / n as f64).sin_cos();
        m.push_vertex(DVec3::new(radius * c, radius * s, -h));
        m.push_vertex(DVec3::new(radius * c, radius * s, h));
    }
    let ring = |i: u32, up: u32| 2 + 2 * (i % n) + up;
    for i in 0..n {
        let (b0, b1, t0, t1) = (ring(i, 0), ring(i + 1, 0), ring(i, 1), ring(i + 1, 1));
        m.triangles.push([bottom, b1, b0]);
        m.triangles.push([top, t0, t1]);
        m.triangles.push([b0, b1, t1]);
        m.triangles.push([b0, t1, t0]);
    }
    m
}

/// The sphere of `radius` (metres) centred on the origin: a geodesic polyhedron (each face of an
/// icosahedron cut into `n^2` triangles, every vertex pushed out onto the sphere), the smallest
/// `n` whose faces stay within the error bound (every face plane at least
/// `radius - TESSELLATION_ERROR_M` from the centre).
pub fn sphere_mesh(radius: f64) -> RawMesh {
    let mut n = 1;
    loop {
        let m = geodesic_sphere(radius, n);
        if n >= MAX_SPHERE_FREQUENCY || radius - inradius(&m) <= TESSELLATION_ERROR_M {
            return m;
        }
        n += 1;
    }
}

/// The smallest distance from the origin to a face plane of `m`.
fn inradius(m: &RawMesh) -> f64 {
    m.triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| m.vertices[i as usize]);
            let n = (b - a).cross(c - a);
            n.dot(a).abs() / n.length()
        })
        .fold(f64::INFINITY, f64::min)
}

fn geodesic_sphere(radius: f64, n: u32) -> RawMesh {
    let t = (1.0 + 5f64.sqrt()) / 2.0;
    let corners = [
        [-1.0, t, 0.0],
        [1.0, t, 0.0],
        [-1.0, -t, 0.0],
        [1.0, -t, 0.0],
        [0.0, -1.0, t],
        [0.0, 1.0, t],
        [0.0, -1.0, -t],
        [0.0, 1.0, -t],
        [t, 0.0, -1.0],
        [t, 0.0, 1.0],
        [-t, 0.0, -1.0],
        [-t, 0.0, 1.0],
    ]
    .map(DVec3::from_array);
    const FACES: [[u32; 3]; 20] = [
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    let mut m = RawMesh::default();
    // A grid point is its corner weights (summing to n), keyed by corner in index order, so that
    // faces sharing an edge or a corner share its vertices exactly.
    let mut index: HashMap<[(u32, u32); 3], u32> = HashMap::new();
    for face in FACES {
        let mut point = |i: u32, j: u32| {
            let mut key = [(face[0], n - i - j), (face[1], i), (face[2], j)];
            key.sort_unstable();
            let key = key.map(|(c, w)| if w == 0 { (u32::MAX, 0) } else { (c, w) });
            *index.entry(key).or_insert_with(|| {
                let p: DVec3 = key.iter().filter(|(_, w)| *w > 0).map(|&(c, w)| corners[c as usize] * w as f64).sum();
                m.vertices.push(p.normalize() * radius);
                (m.vertices.len() - 1) as u32
            })
        };
        let mut triangles = Vec::new();
        for i in 0..n {
            for j in 0..n - i {
                triangles.push([point(i, j), point(i + 1, j), point(i, j + 1)]);
                if i + j + 1 < n {
                    triangles.push([point(i + 1, j), point(i + 1, j + 1), point(i, j + 1)]);
                }
            }
        }
        m.triangles.extend(triangles);
    }
    m
}

/// Why a mesh file could not be read; the caller names the file and the link.
#[derive(Debug)]
pub enum MeshReadError {
    /// Not STL or OBJ; the extension, lower case.
    Format(String),
    Unreadable(String),
    Empty,
}

/// Reads an STL (binary or ASCII) or OBJ file, chosen by its extension, in the file's own units.
pub fn read_mesh_file(path: &Path) -> Result<RawMesh, MeshReadError> {
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
    if !matches!(ext.as_str(), "stl" | "obj") {
        return Err(MeshReadError::Format(ext));
    }
    let bytes = std::fs::read(path).map_err(|e| MeshReadError::Unreadable(e.to_string()))?;
    read_mesh_bytes(&bytes, &ext)
}

/// Reads an STL (binary or ASCII) or OBJ mesh from memory; `ext` names the format as a file
/// extension would (`stl`, `obj`, any case). An OBJ's material libraries are not read.
pub fn read_mesh_bytes(bytes: &[u8], ext: &str) -> Result<RawMesh, MeshReadError> {
    let ext = ext.to_ascii_lowercase();
    let mesh = match ext.as_str() {
        "stl" => read_stl(bytes)?,
        "obj" => read_obj(bytes)?,
        _ => return Err(MeshReadError::Format(ext)),
    };
    if mesh.triangles.is_empty() {
        return Err(MeshReadError::Empty);
    }
    if let Some(v) = mesh.vertices.iter().find(|v| !v.is_finite()) {
        return Err(MeshReadError::Unreadable(format!("a vertex is not finite: {v}")));
    }
    Ok(mesh)
}

fn read_stl(bytes: &[u8]) -> Result<RawMesh, MeshReadError> {
    let mut reader = std::io::Cursor::new(bytes);
    let stl = stl_io::read_stl(&mut reader).map_err(|e| MeshReadError::Unreadable(format!("not a valid STL: {e}")))?;
    Ok(RawMesh {
        vertices: stl.vertices.iter().map(|v| DVec3::new(v[0] as f64, v[1] as f64, v[2] as f64)).collect(),
        triangles: stl.faces.iter().map(|f| f.vertices.map(|i| i as u32)).collect(),
    })
}

fn read_obj(bytes: &[u8]) -> Result<RawMesh, MeshReadError> {
    // Indices into the positions themselves (not split by normals or texture coordinates).
    let options =
        tobj::LoadOptions { triangulate: true, ignore_points: true, ignore_lines: true, ..Default::default() };
    // Materials are not needed: no .mtl file is read, and a missing one is no error.
    let (models, _materials) =
        tobj::load_obj_buf(&mut std::io::Cursor::new(bytes), &options, |_| Err(tobj::LoadError::OpenFileFailed))
            .map_err(|e| MeshReadError::Unreadable(format!("not a valid OBJ: {e}")))?;
    let mut mesh = RawMesh::default();
    for model in &models {
        let base = mesh.vertices.len() as u32;
        let p = &model.mesh.positions;
        mesh.vertices.extend(p.chunks_exact(3).map(|c| DVec3::new(c[0] as f64, c[1] as f64, c[2] as f64)));
        let count = (p.len() / 3) as u32;
        for t in model.mesh.indices.chunks_exact(3) {
            if t.iter().any(|&i| i >= count) {
                return Err(MeshReadError::Unreadable(format!("model `{}`: a face index is out of range", model.name)));
            }
            mesh.triangles.push([base + t[0], base + t[1], base + t[2]]);
        }
    }
    Ok(mesh)
}

/// Splits a mesh into shells: vertices welded where their coordinates are equal, triangles with
/// a repeated vertex dropped, connected pieces found, each checked for closure and turned to a
/// positive volume.
pub fn shells(mesh: &RawMesh) -> Vec<Shell> {
    // Weld: -0.0 and 0.0 are one coordinate.
    let mut index_of = HashMap::new();
    let mut welded = Vec::new();
    let remap: Vec<u32> = mesh
        .vertices
        .iter()
        .map(|v| {
            let key = (*v + DVec3::ZERO).to_array().map(f64::to_bits);
            *index_of.entry(key).or_insert_with(|| {
                welded.push(*v + DVec3::ZERO);
                (welded.len() - 1) as u32
            })
        })
        .collect();
    let triangles: Vec<[u32; 3]> = mesh
        .triangles
        .iter()
        .map(|t| t.map(|i| remap[i as usize]))
        .filter(|[a, b, c]| a != b && b != c && c != a)
        .collect();

    // Connected pieces through shared vertices (union-find).
    let mut parent: Vec<u32> = (0..welded.len() as u32).collect();
    fn find(parent: &mut [u32], mut i: u32) -> u32 {
        while parent[i as usize] != i {
            parent[i as usize] = parent[parent[i as usize] as usize];
            i = parent[i as usize];
        }
        i
    }
    for t in &triangles {
        let r0 = find(&mut parent, t[0]);
        for &v in &t[1..] {
            let r = find(&mut parent, v);
            parent[r as usize] = r0;
        }
    }
    let mut shell_of_root = HashMap::new();
    let mut pieces: Vec<Vec<[u32; 3]>> = Vec::new();
    for t in &triangles {
        let root = find(&mut parent, t[0]);
        let k = *shell_of_root.entry(root).or_insert_with(|| {
            pieces.push(Vec::new());
            pieces.len() - 1
        });
        pieces[k].push(*t);
    }
    pieces.into_iter().map(|piece| shell(&welded, &piece)).collect()
}

/// One connected piece: its own vertex list, closure and orientation.
fn shell(all_vertices: &[DVec3], triangles: &[[u32; 3]]) -> Shell {
    let mut local = HashMap::new();
    let mut vertices = Vec::new();
    let mut triangles: Vec<[u32; 3]> = triangles
        .iter()
        .map(|t| {
            t.map(|i| {
                *local.entry(i).or_insert_with(|| {
                    vertices.push(all_vertices[i as usize]);
                    (vertices.len() - 1) as u32
                })
            })
        })
        .collect();

    // Each undirected edge: +1 per use from the lower index, -1 from the higher.
    let mut balance: HashMap<(u32, u32), i32> = HashMap::new();
    for t in &triangles {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            *balance.entry((a.min(b), a.max(b))).or_default() += if a < b { 1 } else { -1 };
        }
    }
    let balanced = balance.values().all(|&b| b == 0);

    let origin = vertices[0];
    let volume6: f64 = triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| vertices[i as usize] - origin);
            a.dot(b.cross(c))
        })
        .sum();
    let extent = vertices.iter().fold(0.0f64, |m, v| m.max((*v - origin).abs().max_element()));
    // A flat closed piece (a sheet used from both sides) bounds nothing.
    let solid = volume6.abs() > 1e-9 * extent.powi(3);
    if balanced && solid && volume6 < 0.0 {
        for t in &mut triangles {
            t.swap(1, 2);
        }
    }
    Shell { vertices, triangles, closed: balanced && solid }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn volume(s: &Shell) -> f64 {
        s.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| s.vertices[i as usize]);
                a.dot(b.cross(c)) / 6.0
            })
            .sum()
    }

    #[test]
    fn primitives_are_single_closed_outward_shells() {
        for (mesh, exact) in [
            (box_mesh(DVec3::new(0.1, 0.2, 0.3)), 0.1 * 0.2 * 0.3),
            (cylinder_mesh(0.05, 0.4), PI * 0.05 * 0.05 * 0.4),
            (sphere_mesh(0.08), 4.0 / 3.0 * PI * 0.08f64.powi(3)),
        ] {
            // The generators' own winding is already outward: no flip needed.
            let raw: f64 = mesh
                .triangles
                .iter()
                .map(|t| {
                    let [a, b, c] = t.map(|i| mesh.vertices[i as usize]);
                    a.dot(b.cross(c)) / 6.0
                })
                .sum();
            assert!(raw > 0.0);
            let s = shells(&mesh);
            assert_eq!(s.len(), 1);
            assert!(s[0].closed);
            let v = volume(&s[0]);
            // Inscribed: never more than the true volume, and close to it.
            assert!(v <= exact * (1.0 + 1e-12) && v > 0.97 * exact, "{v} against {exact}");
        }
    }

    #[test]
    fn tessellation_error_is_within_the_bound() {
        for r in [0.005, 0.02, 0.05, 0.1, 0.5, 2.0, 3.0, 6.0] {
            let n = circle_segments(r);
            assert!(r * (1.0 - (PI / n as f64).cos()) <= TESSELLATION_ERROR_M, "r = {r}: {n} segments");
            let m = sphere_mesh(r);
            assert!(r > 3.0 || r - inradius(&m) <= TESSELLATION_ERROR_M, "sphere r = {r}");
            for v in &m.vertices {
                assert!((v.length() - r).abs() < 1e-12);
            }
        }
        assert_eq!(circle_segments(0.1), 32);
    }

    #[test]
    fn an_open_piece_is_a_surface_and_an_inverted_one_is_turned_outward() {
        let mut b = box_mesh(DVec3::ONE);
        b.triangles.pop();
        assert!(!shells(&b)[0].closed);
        let mut inv = box_mesh(DVec3::ONE);
        for t in &mut inv.triangles {
            t.swap(0, 1);
        }
        let s = shells(&inv);
        assert!(s[0].closed && volume(&s[0]) > 0.99);
    }

    #[test]
    fn unwelded_triangles_and_two_pieces_are_found() {
        // A triangle soup as STL stores it: every corner its own vertex.
        let mut soup = RawMesh::default();
        for mesh in [box_mesh(DVec3::ONE), box_mesh(DVec3::ONE).map(|v| v + DVec3::X * 3.0)] {
            for t in &mesh.triangles {
                let base = soup.vertices.len() as u32;
                soup.vertices.extend(t.map(|i| mesh.vertices[i as usize]));
                soup.triangles.push([base, base + 1, base + 2]);
            }
        }
        let s = shells(&soup);
        assert_eq!(s.len(), 2);
        assert!(s.iter().all(|s| s.closed && s.vertices.len() == 8));
    }
}
