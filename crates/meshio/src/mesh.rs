//! The triangle mesh type, its geometry and its connectivity.

use std::sync::OnceLock;

use crate::error::{MeshError, Result};
use crate::surface_point::SurfacePoint;

/// Three-vector helpers on `[f64; 3]` (kept tiny and inlined; no linear-algebra crate needed).
pub mod vec3 {
    /// `a - b`.
    #[inline]
    pub fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
        [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
    }
    /// `a + b`.
    #[inline]
    pub fn add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
        [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
    }
    /// `s * a`.
    #[inline]
    pub fn scale(a: [f64; 3], s: f64) -> [f64; 3] {
        [a[0] * s, a[1] * s, a[2] * s]
    }
    /// Dot product.
    #[inline]
    pub fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
        a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
    }
    /// Cross product.
    #[inline]
    pub fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    }
    /// Euclidean norm.
    #[inline]
    pub fn norm(a: [f64; 3]) -> f64 {
        dot(a, a).sqrt()
    }
    /// Euclidean distance.
    #[inline]
    pub fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
        norm(sub(a, b))
    }
}

use vec3::{cross, dist, norm, sub};

/// Axis-aligned bounding box.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Aabb {
    /// Smallest coordinates.
    pub min: [f64; 3],
    /// Largest coordinates.
    pub max: [f64; 3],
}

impl Aabb {
    /// Length of the diagonal, in the mesh's units.
    pub fn diagonal(&self) -> f64 {
        dist(self.min, self.max)
    }
}

/// The similarity that took a mesh to unit area: `original = normalized · scale + translation`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Normalization {
    /// Length scale: √(original area). Multiply normalized lengths by it to get the user's units;
    /// multiply normalized areas by its square.
    pub scale: f64,
    /// The original area-weighted centroid.
    pub translation: [f64; 3],
}

/// A triangle mesh: `f64` positions and `u32` faces (counter-clockwise seen from outside).
///
/// Built only through [`TriMesh::new`], which guarantees every face index is in range and every
/// coordinate finite; it does **not** require manifoldness (see [`crate::MeshReport`]). Connectivity
/// ([`Topology`]) is computed on first use and cached.
#[derive(Clone, Debug)]
pub struct TriMesh {
    positions: Vec<[f64; 3]>,
    faces: Vec<[u32; 3]>,
    topology: OnceLock<Topology>,
}

impl TriMesh {
    /// Builds a mesh from positions and 0-based triangles.
    ///
    /// # Errors
    /// [`MeshError::IndexOutOfRange`] for a face index ≥ `positions.len()`, [`MeshError::NonFinite`]
    /// for a NaN or infinite coordinate, [`MeshError::Empty`] without vertices. Cost O(n + f).
    pub fn new(positions: Vec<[f64; 3]>, faces: Vec<[u32; 3]>) -> Result<Self> {
        if positions.is_empty() {
            return Err(MeshError::Empty {
                what: "no vertices",
            });
        }
        if positions.len() > u32::MAX as usize {
            return Err(MeshError::Empty {
                what: "more than 2^32-1 vertices",
            });
        }
        for (v, p) in positions.iter().enumerate() {
            if let Some(&value) = p.iter().find(|c| !c.is_finite()) {
                return Err(MeshError::NonFinite { vertex: v, value });
            }
        }
        let n = positions.len();
        for (f, t) in faces.iter().enumerate() {
            if let Some(&v) = t.iter().find(|&&v| v as usize >= n) {
                return Err(MeshError::IndexOutOfRange {
                    face: f,
                    vertex: v as i64,
                    n_vertices: n,
                });
            }
        }
        Ok(TriMesh {
            positions,
            faces,
            topology: OnceLock::new(),
        })
    }

    /// Vertex positions, in the mesh's own units.
    pub fn positions(&self) -> &[[f64; 3]] {
        &self.positions
    }

    /// Triangles as 0-based vertex indices.
    pub fn faces(&self) -> &[[u32; 3]] {
        &self.faces
    }

    /// Number of vertices `n`.
    pub fn n_vertices(&self) -> usize {
        self.positions.len()
    }

    /// Number of triangles.
    pub fn n_faces(&self) -> usize {
        self.faces.len()
    }

    /// The three corner positions of face `f`. Panics if `f` is out of range (programmer error).
    #[inline]
    pub fn face_corners(&self, f: usize) -> [[f64; 3]; 3] {
        let [a, b, c] = self.faces[f];
        [
            self.positions[a as usize],
            self.positions[b as usize],
            self.positions[c as usize],
        ]
    }

    /// Area of face `f` (half the norm of the cross product; 0 for degenerate faces).
    #[inline]
    pub fn face_area(&self, f: usize) -> f64 {
        let [a, b, c] = self.face_corners(f);
        0.5 * norm(cross(sub(b, a), sub(c, a)))
    }

    /// Areas of all faces. O(f).
    pub fn face_areas(&self) -> Vec<f64> {
        (0..self.n_faces()).map(|f| self.face_area(f)).collect()
    }

    /// Unit normal of face `f` (right-hand rule on its vertex order); `[0, 0, 0]` when degenerate.
    pub fn face_normal(&self, f: usize) -> [f64; 3] {
        let [a, b, c] = self.face_corners(f);
        let n = cross(sub(b, a), sub(c, a));
        let l = norm(n);
        if l > 0.0 {
            vec3::scale(n, 1.0 / l)
        } else {
            [0.0; 3]
        }
    }

    /// Unit normals of all faces. O(f).
    pub fn face_normals(&self) -> Vec<[f64; 3]> {
        (0..self.n_faces()).map(|f| self.face_normal(f)).collect()
    }

    /// Area-weighted vertex normals (unit; zero at vertices with no non-degenerate face). O(n + f).
    pub fn vertex_normals(&self) -> Vec<[f64; 3]> {
        let mut acc = vec![[0.0; 3]; self.n_vertices()];
        for (f, t) in self.faces.iter().enumerate() {
            let [a, b, c] = self.face_corners(f);
            let n = cross(sub(b, a), sub(c, a)); // length = 2 · area
            for &v in t {
                acc[v as usize] = vec3::add(acc[v as usize], n);
            }
        }
        for n in &mut acc {
            let l = norm(*n);
            if l > 0.0 {
                *n = vec3::scale(*n, 1.0 / l);
            }
        }
        acc
    }

    /// Lumped (barycentric) vertex areas `s_i = ⅓ Σ_{faces ∋ i} A_f` (paper §3, the diagonal of S).
    /// They sum to [`TriMesh::total_area`]; unreferenced vertices get 0. O(n + f).
    pub fn vertex_areas(&self) -> Vec<f64> {
        let mut s = vec![0.0; self.n_vertices()];
        for (f, t) in self.faces.iter().enumerate() {
            let a = self.face_area(f) / 3.0;
            for &v in t {
                s[v as usize] += a;
            }
        }
        s
    }

    /// Total surface area, in squared units. O(f).
    pub fn total_area(&self) -> f64 {
        // `+ 0.0`: the empty sum is -0.0
        (0..self.n_faces()).map(|f| self.face_area(f)).sum::<f64>() + 0.0
    }

    /// Bounding box of all vertices (referenced or not).
    pub fn bounding_box(&self) -> Aabb {
        let mut min = [f64::INFINITY; 3];
        let mut max = [f64::NEG_INFINITY; 3];
        for p in &self.positions {
            for k in 0..3 {
                min[k] = min[k].min(p[k]);
                max[k] = max[k].max(p[k]);
            }
        }
        Aabb { min, max }
    }

    /// Euclidean length of the segment between vertices `a` and `b`.
    #[inline]
    pub fn edge_length(&self, a: u32, b: u32) -> f64 {
        dist(self.positions[a as usize], self.positions[b as usize])
    }

    /// Lengths of the edges of [`Topology::edges`], in the same order. O(e).
    pub fn edge_lengths(&self) -> Vec<f64> {
        self.topology()
            .edges()
            .iter()
            .map(|&[a, b]| self.edge_length(a, b))
            .collect()
    }

    /// Mean edge length (0 for a mesh without edges).
    pub fn mean_edge_length(&self) -> f64 {
        let l = self.edge_lengths();
        if l.is_empty() {
            0.0
        } else {
            l.iter().sum::<f64>() / l.len() as f64
        }
    }

    /// Connectivity, computed once (O(f log f)) and cached.
    pub fn topology(&self) -> &Topology {
        self.topology
            .get_or_init(|| Topology::build(self.n_vertices(), &self.faces))
    }

    /// Area-weighted centroid of the surface (vertex mean when the area is zero).
    pub fn centroid(&self) -> [f64; 3] {
        let mut c = [0.0; 3];
        let mut total = 0.0;
        for f in 0..self.n_faces() {
            let a = self.face_area(f);
            let [p, q, r] = self.face_corners(f);
            for k in 0..3 {
                c[k] += a * (p[k] + q[k] + r[k]) / 3.0;
            }
            total += a;
        }
        if total > 0.0 {
            vec3::scale(c, 1.0 / total)
        } else {
            let n = self.n_vertices() as f64;
            let s = self
                .positions
                .iter()
                .fold([0.0; 3], |acc, p| vec3::add(acc, *p));
            vec3::scale(s, 1.0 / n)
        }
    }

    /// A copy centred at its area-weighted centroid and scaled to unit total area, with the
    /// [`Normalization`] that undoes it (lengths in the copy × `scale` = lengths in the user's units).
    ///
    /// # Errors
    /// [`MeshError::Empty`] when the total area is zero.
    pub fn normalized(&self) -> Result<(TriMesh, Normalization)> {
        let area = self.total_area();
        if area <= 0.0 || !area.is_finite() {
            return Err(MeshError::Empty {
                what: "zero total area",
            });
        }
        let scale = area.sqrt();
        let translation = self.centroid();
        let positions = self
            .positions
            .iter()
            .map(|&p| vec3::scale(sub(p, translation), 1.0 / scale))
            .collect();
        let mesh = TriMesh {
            positions,
            faces: self.faces.clone(),
            topology: self.topology.clone(),
        };
        Ok((mesh, Normalization { scale, translation }))
    }

    /// A copy with every position mapped by `f` (connectivity kept and its cache reused).
    ///
    /// # Errors
    /// [`MeshError::NonFinite`] when `f` produces a non-finite coordinate.
    pub fn map_positions(&self, f: impl Fn([f64; 3]) -> [f64; 3]) -> Result<TriMesh> {
        let positions: Vec<[f64; 3]> = self.positions.iter().map(|&p| f(p)).collect();
        for (v, p) in positions.iter().enumerate() {
            if let Some(&value) = p.iter().find(|c| !c.is_finite()) {
                return Err(MeshError::NonFinite { vertex: v, value });
            }
        }
        Ok(TriMesh {
            positions,
            faces: self.faces.clone(),
            topology: self.topology.clone(),
        })
    }

    /// The midpoint subdivision: every edge gets a vertex at its midpoint (vertex
    /// `n + e` for the `e`-th edge of [`Topology::edges`], sorted, so two meshes with the same
    /// face list get the same numbering) and every face becomes four. The surface is unchanged
    /// (no smoothing), so corresponding edges of two meshes give exactly corresponding new
    /// vertices: a larger pair with exact same-id truth. Vertices: n + e; faces: 4 f; O(f log e).
    ///
    /// # Errors
    /// [`MeshError`] only if the result fails validation (it cannot for a valid input; a
    /// degenerate face, whose corners coincide, is kept as one face).
    pub fn subdivided_midpoint(&self) -> Result<TriMesh> {
        let n = self.positions.len() as u32;
        let topo = self.topology();
        let mut positions = self.positions.clone();
        positions.extend(topo.edges().iter().map(|&[a, b]| {
            let (pa, pb) = (self.positions[a as usize], self.positions[b as usize]);
            [
                0.5 * (pa[0] + pb[0]),
                0.5 * (pa[1] + pb[1]),
                0.5 * (pa[2] + pb[2]),
            ]
        }));
        let mut faces = Vec::with_capacity(4 * self.faces.len());
        for (f, &[a, b, c]) in self.faces.iter().enumerate() {
            let e = topo.face_edges(f);
            if e.contains(&u32::MAX) {
                faces.push([a, b, c]);
                continue;
            }
            // edge k joins corners k and k + 1
            let (ab, bc, ca) = (n + e[0], n + e[1], n + e[2]);
            faces.push([a, ab, ca]);
            faces.push([ab, b, bc]);
            faces.push([ca, bc, c]);
            faces.push([ab, bc, ca]);
        }
        TriMesh::new(positions, faces)
    }

    /// Position in space of a surface point. Out-of-range indices are a programmer error (panic);
    /// use [`SurfacePoint::check`] on user data first.
    pub fn point_position(&self, p: &SurfacePoint) -> [f64; 3] {
        match *p {
            SurfacePoint::Vertex(v) => self.positions[v as usize],
            SurfacePoint::Face { face, bary } => {
                let c = self.face_corners(face as usize);
                let mut x = [0.0; 3];
                for k in 0..3 {
                    x[k] = bary[0] * c[0][k] + bary[1] * c[1][k] + bary[2] * c[2][k];
                }
                x
            }
        }
    }
}

/// Connectivity of a triangle mesh: unique undirected edges, edge–face incidence (any number of
/// faces per edge, so non-manifold meshes are represented), vertex–face and vertex–vertex adjacency.
///
/// All lists are in CSR form and sorted, so iteration order is deterministic.
#[derive(Clone, Debug)]
pub struct Topology {
    edges: Vec<[u32; 2]>,
    edge_face_offsets: Vec<u32>,
    edge_face_list: Vec<u32>,
    face_edges: Vec<[u32; 3]>,
    vertex_face_offsets: Vec<u32>,
    vertex_face_list: Vec<u32>,
    neighbor_offsets: Vec<u32>,
    neighbor_list: Vec<u32>,
}

fn csr_from_pairs(n: usize, mut pairs: Vec<(u32, u32)>) -> (Vec<u32>, Vec<u32>) {
    pairs.sort_unstable();
    let mut offsets = vec![0u32; n + 1];
    for &(a, _) in &pairs {
        offsets[a as usize + 1] += 1;
    }
    for i in 0..n {
        offsets[i + 1] += offsets[i];
    }
    (offsets, pairs.into_iter().map(|(_, b)| b).collect())
}

impl Topology {
    fn build(n: usize, faces: &[[u32; 3]]) -> Topology {
        // Half-edges keyed by their undirected edge.
        let mut half: Vec<([u32; 2], u32, u8)> = Vec::with_capacity(3 * faces.len());
        for (f, t) in faces.iter().enumerate() {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                if a == b {
                    continue; // a collapsed edge of a degenerate face is no edge
                }
                half.push(([a.min(b), a.max(b)], f as u32, k as u8));
            }
        }
        half.sort_unstable();
        let mut edges = Vec::new();
        let mut edge_face_offsets = vec![0u32];
        let mut edge_face_list = Vec::with_capacity(half.len());
        let mut face_edges = vec![[u32::MAX; 3]; faces.len()];
        for h in &half {
            if edges.last() != Some(&h.0) {
                edges.push(h.0);
                edge_face_offsets.push(*edge_face_offsets.last().unwrap());
            }
            let e = edges.len() - 1;
            *edge_face_offsets.last_mut().unwrap() += 1;
            edge_face_list.push(h.1);
            face_edges[h.1 as usize][h.2 as usize] = e as u32;
        }
        let mut vf = Vec::with_capacity(3 * faces.len());
        for (f, t) in faces.iter().enumerate() {
            for &v in t {
                vf.push((v, f as u32));
            }
        }
        vf.dedup();
        let (vertex_face_offsets, vertex_face_list) = csr_from_pairs(n, vf);
        let mut vv = Vec::with_capacity(2 * edges.len());
        for &[a, b] in &edges {
            vv.push((a, b));
            vv.push((b, a));
        }
        let (neighbor_offsets, neighbor_list) = csr_from_pairs(n, vv);
        Topology {
            edges,
            edge_face_offsets,
            edge_face_list,
            face_edges,
            vertex_face_offsets,
            vertex_face_list,
            neighbor_offsets,
            neighbor_list,
        }
    }

    /// Unique undirected edges `[a, b]` with `a < b`, sorted.
    pub fn edges(&self) -> &[[u32; 2]] {
        &self.edges
    }

    /// Number of unique edges.
    pub fn n_edges(&self) -> usize {
        self.edges.len()
    }

    /// Index of the edge between `a` and `b`, if there is one. O(log e).
    pub fn edge_index(&self, a: u32, b: u32) -> Option<usize> {
        self.edges.binary_search(&[a.min(b), a.max(b)]).ok()
    }

    /// Faces incident to edge `e` (1 on the boundary, 2 inside, more at non-manifold edges).
    pub fn edge_faces(&self, e: usize) -> &[u32] {
        &self.edge_face_list
            [self.edge_face_offsets[e] as usize..self.edge_face_offsets[e + 1] as usize]
    }

    /// The edges of face `f`: entry `k` joins corners `k` and `k+1 (mod 3)`. `u32::MAX` where the
    /// two corners coincide (a degenerate face).
    pub fn face_edges(&self, f: usize) -> [u32; 3] {
        self.face_edges[f]
    }

    /// Faces around vertex `v`, sorted.
    pub fn vertex_faces(&self, v: usize) -> &[u32] {
        &self.vertex_face_list
            [self.vertex_face_offsets[v] as usize..self.vertex_face_offsets[v + 1] as usize]
    }

    /// Vertices joined to `v` by an edge, sorted.
    pub fn neighbors(&self, v: usize) -> &[u32] {
        &self.neighbor_list
            [self.neighbor_offsets[v] as usize..self.neighbor_offsets[v + 1] as usize]
    }

    /// Whether edge `e` has exactly one incident face.
    pub fn is_boundary_edge(&self, e: usize) -> bool {
        self.edge_faces(e).len() == 1
    }

    /// Indices of the boundary edges (one incident face), ascending.
    pub fn boundary_edges(&self) -> Vec<usize> {
        (0..self.n_edges())
            .filter(|&e| self.is_boundary_edge(e))
            .collect()
    }

    /// Whether vertex `v` lies on a boundary edge.
    pub fn is_boundary_vertex(&self, v: usize) -> bool {
        self.neighbors(v).iter().any(|&w| {
            self.edge_index(v as u32, w)
                .is_some_and(|e| self.is_boundary_edge(e))
        })
    }

    /// Boundary loops as vertex cycles, following the faces' orientation. Each boundary edge is
    /// used once; at pinched (non-manifold) boundary vertices the walk takes the smallest unused
    /// continuation, so loops are deterministic. An open chain (possible only on non-manifold or
    /// inconsistently oriented meshes) is returned as it was walked.
    pub fn boundary_loops(&self, faces: &[[u32; 3]]) -> Vec<Vec<u32>> {
        // Directed boundary half-edges a -> b as they appear in their face.
        let mut out_edges: Vec<(u32, u32)> = Vec::new();
        for e in self.boundary_edges() {
            let f = self.edge_faces(e)[0] as usize;
            let k = self.face_edges[f].iter().position(|&x| x as usize == e);
            if let Some(k) = k {
                out_edges.push((faces[f][k], faces[f][(k + 1) % 3]));
            }
        }
        out_edges.sort_unstable();
        let mut used = vec![false; out_edges.len()];
        // cursor[lo]: no unused edge of the group starting at `lo` lies before it. Cursors only
        // move forward, so a pinched vertex with many boundary edges costs O(its edges) in all,
        // not O(its edges) per visit.
        let mut cursor: Vec<usize> = (0..out_edges.len()).collect();
        let mut loops = Vec::new();
        for start in 0..out_edges.len() {
            if used[start] {
                continue;
            }
            used[start] = true;
            let first = out_edges[start].0;
            let mut lp = vec![first];
            let mut cur = out_edges[start].1;
            while cur != first {
                lp.push(cur);
                let lo = out_edges.partition_point(|&(a, _)| a < cur);
                // `cur` may have no outgoing boundary edge (an open chain): then `lo` is the
                // start of another vertex's group or the end
                let mut i = cursor.get(lo).map_or(lo, |&c| c.max(lo));
                while i < out_edges.len() && out_edges[i].0 == cur && used[i] {
                    i += 1;
                }
                if lo < cursor.len() && out_edges[lo].0 == cur {
                    cursor[lo] = i;
                }
                let next = (i < out_edges.len() && out_edges[i].0 == cur).then_some(i);
                match next {
                    Some(i) => {
                        used[i] = true;
                        cur = out_edges[i].1;
                    }
                    None => break,
                }
            }
            loops.push(lp);
        }
        loops
    }

    /// Connected components of the faces (two faces are connected when they share a vertex).
    /// Returns a label per vertex (`u32::MAX` for vertices in no face), labels numbered by first
    /// appearance in vertex order, and the number of components. O(n + f α(n)).
    pub fn components(&self, n_vertices: usize, faces: &[[u32; 3]]) -> (Vec<u32>, usize) {
        let mut parent: Vec<u32> = (0..n_vertices as u32).collect();
        fn find(p: &mut [u32], mut x: u32) -> u32 {
            while p[x as usize] != x {
                p[x as usize] = p[p[x as usize] as usize];
                x = p[x as usize];
            }
            x
        }
        for t in faces {
            for k in 1..3 {
                let (a, b) = (find(&mut parent, t[0]), find(&mut parent, t[k]));
                if a != b {
                    parent[a.max(b) as usize] = a.min(b);
                }
            }
        }
        let mut label = vec![u32::MAX; n_vertices];
        let mut root_label = vec![u32::MAX; n_vertices];
        let mut count = 0usize;
        for v in 0..n_vertices {
            if self.vertex_faces(v).is_empty() {
                continue;
            }
            let r = find(&mut parent, v as u32) as usize;
            if root_label[r] == u32::MAX {
                root_label[r] = count as u32;
                count += 1;
            }
            label[v] = root_label[r];
        }
        (label, count)
    }
}

impl TriMesh {
    /// Boundary loops (see [`Topology::boundary_loops`]).
    pub fn boundary_loops(&self) -> Vec<Vec<u32>> {
        self.topology().boundary_loops(&self.faces)
    }

    /// Connected components (see [`Topology::components`]).
    pub fn components(&self) -> (Vec<u32>, usize) {
        self.topology().components(self.n_vertices(), &self.faces)
    }
}
