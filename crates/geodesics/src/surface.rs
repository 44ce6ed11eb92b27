//! Distances between arbitrary surface points (sub-vertex maps).

use meshio::{SurfacePoint, TriMesh, vec3};

use crate::error::GeodesicError;
use crate::fmm::{FastMarching, Stop, Workspace, check_point, point_in_face, solve_point_source};

impl FastMarching {
    /// Distance from the last march's field in `ws` to the surface point `b`, and the
    /// same-face shortcut from the source `a` (if given).
    ///
    /// For `b` inside a face with corners `c_k` (distances `T_k`, position `x`), the value is
    /// the minimum of
    /// * `T_k + |c_k − x|` (a path through a corner: an upper bound), and
    /// * for each edge `(c_i, c_j)` of the face, the final point-source update *into `x`*: the
    ///   virtual source `s` with `|s − c_i| = T_i`, `|s − c_j| = T_j` on the far side of the edge,
    ///   giving `|s − x|` when the segment `s x` crosses the edge (the same planar wavefront
    ///   solve as inside the march, with `x` as the target), and
    /// * `|a − x|` when `a` lies in the same face (or is one of its corners).
    fn finish_at(&self, ws: &Workspace, a: Option<&SurfacePoint>, b: &SurfacePoint) -> f64 {
        let pos = self.positions();
        let faces = self.faces();
        match *b {
            SurfacePoint::Vertex(v) => {
                let mut d = ws.distance(v);
                if let Some(SurfacePoint::Face { face, bary }) = a {
                    let t = faces[*face as usize];
                    if t.contains(&v) {
                        let xa = point_in_face(pos, t, *bary);
                        d = d.min(vec3::dist(xa, pos[v as usize]));
                    }
                }
                d
            }
            SurfacePoint::Face { face, bary } => {
                let t = faces[face as usize];
                let x = point_in_face(pos, t, bary);
                let mut best = f64::INFINITY;
                let corners = t.map(|c| pos[c as usize]);
                let tk = t.map(|c| ws.distance(c));
                for k in 0..3 {
                    best = best.min(tk[k] + vec3::dist(corners[k], x));
                }
                if let Some(frame) = face_frame(corners) {
                    let local = corners.map(|p| frame(vec3::sub(p, x)));
                    for k in 0..3 {
                        let (i, j) = (k, (k + 1) % 3);
                        if !(tk[i].is_finite() && tk[j].is_finite()) {
                            continue;
                        }
                        if norm2(local[i]) <= 0.0 || norm2(local[j]) <= 0.0 {
                            continue;
                        }
                        if let Some(d) = solve_point_source(local[i], local[j], tk[i], tk[j]) {
                            best = best.min(d);
                        }
                    }
                }
                if let Some(a) = a {
                    match *a {
                        SurfacePoint::Face { face: fa, bary: ba } if fa == face => {
                            best = best.min(vec3::dist(point_in_face(pos, t, ba), x));
                        }
                        SurfacePoint::Vertex(v) if t.contains(&v) => {
                            best = best.min(vec3::dist(pos[v as usize], x));
                        }
                        _ => {}
                    }
                }
                best
            }
        }
    }

    /// Geodesic distance (mesh units) between two surface points: marches from `a` (exact
    /// in-plane distances at its face's corners) until the corners of `b`'s face are accepted,
    /// then finishes with a planar wavefront update into `b` (the approximation is described at
    /// [`crate::surface_distance`]). `f64::INFINITY` when `b` is not reachable from `a`.
    /// Cost proportional to the region closer to `a` than `b`'s face plus one reach of the mesh.
    /// Not exactly symmetric in
    /// `a`, `b` (fast-marching error).
    ///
    /// # Errors
    /// A bad point (out-of-range vertex or face, invalid barycentric weights); `a` has index 0
    /// and `b` index 1 in the error.
    pub fn surface_distance(
        &self,
        ws: &mut Workspace,
        a: &SurfacePoint,
        b: &SurfacePoint,
    ) -> Result<f64, GeodesicError> {
        Ok(self.surface_distances_stopped(ws, a, std::slice::from_ref(b))?[0])
    }

    /// Distances (mesh units) from one source point to several target surface points, marching
    /// only until every target's face corners are accepted and the front is one reach of the
    /// mesh (its longest edge or unfolded stencil) past them, so that vertices reopened after
    /// their acceptance have settled (the multi-target form of
    /// [`FastMarching::surface_distance`]; in the tests the values equal the full march's,
    /// [`FastMarching::surface_distances`], whatever the other targets): cost proportional to
    /// the region closer to `source` than the farthest target plus that reach. Used to score
    /// several maps with one march per ground-truth point.
    ///
    /// # Errors
    /// A bad point; the source has index 0 and target `k` index `k + 1` in the error.
    pub fn surface_distances_stopped(
        &self,
        ws: &mut Workspace,
        source: &SurfacePoint,
        targets: &[SurfacePoint],
    ) -> Result<Vec<f64>, GeodesicError> {
        check_point(self.n_vertices(), self.n_faces(), 0, source)?;
        let mut stop: Vec<u32> = Vec::with_capacity(3 * targets.len());
        for (k, t) in targets.iter().enumerate() {
            check_point(self.n_vertices(), self.n_faces(), k + 1, t)?;
            match *t {
                SurfacePoint::Vertex(v) => stop.push(v),
                SurfacePoint::Face { face, .. } => {
                    stop.extend_from_slice(&self.faces()[face as usize])
                }
            }
        }
        stop.sort_unstable();
        stop.dedup();
        ws.fit(self.n_vertices());
        ws.begin(true);
        self.seed(ws, source, 0);
        self.run(
            ws,
            Stop {
                radius: f64::INFINITY,
                targets: &stop,
                max_accept: usize::MAX,
            },
        );
        Ok(targets
            .iter()
            .map(|b| self.finish_at(ws, Some(source), b))
            .collect())
    }

    /// Distances (mesh units) from one source point to many target surface points: one full
    /// march from `source`, then the final update of [`FastMarching::surface_distance`] into each
    /// target. O(n log n + #targets).
    ///
    /// # Errors
    /// A bad point; the source has index 0 and target `k` index `k + 1` in the error.
    pub fn surface_distances(
        &self,
        ws: &mut Workspace,
        source: &SurfacePoint,
        targets: &[SurfacePoint],
    ) -> Result<Vec<f64>, GeodesicError> {
        check_point(self.n_vertices(), self.n_faces(), 0, source)?;
        for (k, t) in targets.iter().enumerate() {
            check_point(self.n_vertices(), self.n_faces(), k + 1, t)?;
        }
        ws.fit(self.n_vertices());
        ws.begin(true);
        self.seed(ws, source, 0);
        self.run(ws, Stop::NONE);
        Ok(targets
            .iter()
            .map(|b| self.finish_at(ws, Some(source), b))
            .collect())
    }
}

#[inline]
fn norm2(a: [f64; 2]) -> f64 {
    (a[0] * a[0] + a[1] * a[1]).sqrt()
}

/// An orthonormal 2D frame of the plane of a triangle: a map from 3D offsets to in-plane
/// coordinates. `None` for a degenerate triangle.
fn face_frame(c: [[f64; 3]; 3]) -> Option<impl Fn([f64; 3]) -> [f64; 2]> {
    let e1 = vec3::sub(c[1], c[0]);
    let e2 = vec3::sub(c[2], c[0]);
    let n = vec3::cross(e1, e2);
    let ln = vec3::norm(n);
    let l1 = vec3::norm(e1);
    if ln.is_nan() || ln <= 1e-12 * l1 * vec3::norm(e2) || l1 <= 0.0 {
        return None;
    }
    let u = vec3::scale(e1, 1.0 / l1);
    let w = vec3::cross(vec3::scale(n, 1.0 / ln), u);
    Some(move |x: [f64; 3]| [vec3::dot(x, u), vec3::dot(x, w)])
}

/// Geodesic distance (mesh units) between two surface points of `mesh` by fast marching from
/// `a` with a final planar wavefront update into `b`.
///
/// The approximation: `a` is seeded exactly (in-plane Euclidean distances to its face's
/// corners); `b`'s value is the best of the paths through one of its face's corners
/// (`T(c) + |c − b|`, an upper bound) and of the point-source update into `b` from each edge of
/// its face (exact when the geodesic enters `b`'s face through that edge on a planar region);
/// points in the same face get their straight-line distance. Builds a [`FastMarching`] (O(f));
/// reuse one for many queries.
///
/// # Errors
/// A bad point (out-of-range vertex or face, invalid barycentric weights).
pub fn surface_distance(
    mesh: &TriMesh,
    a: &SurfacePoint,
    b: &SurfacePoint,
) -> Result<f64, GeodesicError> {
    check_point(mesh.n_vertices(), mesh.n_faces(), 0, a)?;
    check_point(mesh.n_vertices(), mesh.n_faces(), 1, b)?;
    let fm = FastMarching::new(mesh);
    let mut ws = fm.workspace();
    fm.surface_distance(&mut ws, a, b)
}

/// Distances (mesh units) from `source` to each of `targets` (the batched form of
/// [`surface_distance`]: one march, O(n log n + #targets)).
///
/// # Errors
/// A bad point; the source has index 0 and target `k` index `k + 1` in the error.
pub fn surface_distances(
    mesh: &TriMesh,
    source: &SurfacePoint,
    targets: &[SurfacePoint],
) -> Result<Vec<f64>, GeodesicError> {
    check_point(mesh.n_vertices(), mesh.n_faces(), 0, source)?;
    let fm = FastMarching::new(mesh);
    let mut ws = fm.workspace();
    fm.surface_distances(&mut ws, source, targets)
}
