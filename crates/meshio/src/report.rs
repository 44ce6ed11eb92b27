//! Validation ([`MeshReport`]) and repair ([`repair`]) of real-world meshes.

use std::collections::HashMap;

use crate::error::{MeshError, Result};
use crate::io::RawMesh;
use crate::mesh::{TriMesh, vec3};

/// How many example indices a [`Finding`] keeps.
pub const MAX_EXAMPLES: usize = 5;

/// A count of one kind of problem, with the first few (0-based) indices where it occurs.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct Finding {
    /// How many.
    pub count: usize,
    /// Up to [`MAX_EXAMPLES`] indices (vertices, faces or edges as the field says), ascending.
    pub examples: Vec<u64>,
}

impl Finding {
    fn push(&mut self, index: u64) {
        self.count += 1;
        if self.examples.len() < MAX_EXAMPLES {
            self.examples.push(index);
        }
    }
}

/// Everything a matching pipeline needs to know about a mesh before trusting it.
///
/// Indices in `examples` are 0-based; edges are given as indices of their first face when the
/// mesh has no validated edge list (see each field). Build it with [`MeshReport::of`] for a
/// validated mesh or [`MeshReport::of_raw`] for a file's content as written.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct MeshReport {
    /// Number of vertices.
    pub vertices: usize,
    /// Number of triangles (after triangulating polygons).
    pub faces: usize,
    /// Number of unique edges.
    pub edges: usize,
    /// Total surface area, in squared units of the file.
    pub area: f64,
    /// Bounding-box diagonal, in the file's units.
    pub bbox_diagonal: f64,
    /// Polygons with more than three corners that were fan-triangulated.
    pub polygons_triangulated: usize,
    /// Vertices with a NaN or infinite coordinate (vertex indices).
    pub non_finite_vertices: Finding,
    /// Faces with an index outside `0..vertices` (face indices); they are left out of every other count.
    pub out_of_range_faces: Finding,
    /// Edges with exactly one face (edge indices into the sorted edge list).
    pub boundary_edges: Finding,
    /// Number of boundary loops.
    pub boundary_loops: usize,
    /// Connected components of the faces.
    pub components: usize,
    /// Vertex count of each component, largest first.
    pub component_sizes: Vec<usize>,
    /// Edges with more than two faces (edge indices).
    pub non_manifold_edges: Finding,
    /// Vertices whose faces form more than one fan (vertex indices).
    pub non_manifold_vertices: Finding,
    /// Faces of zero area or with a repeated corner (face indices). "Zero" means below
    /// `1e-14 · bbox_diagonal²`.
    pub degenerate_faces: Finding,
    /// Faces with the same three corners as an earlier face, in any order (face indices).
    pub duplicate_faces: Finding,
    /// Vertices in no face (vertex indices).
    pub unreferenced_vertices: Finding,
    /// Vertices at exactly the same position as a lower-indexed vertex (vertex indices; see
    /// [`coincident_vertices`]). Faces on two such copies are not connected through them.
    pub duplicate_vertices: Finding,
    /// Manifold edges whose two faces traverse them in the same direction (edge indices).
    pub inconsistently_oriented_edges: Finding,
    /// Smallest interior angle over non-degenerate faces, in degrees.
    pub min_angle_degrees: f64,
}

/// Relative area below which a face counts as degenerate (times the squared bbox diagonal).
pub const DEGENERATE_AREA: f64 = 1e-14;

impl MeshReport {
    /// Analyses a validated mesh. O(f log f).
    pub fn of(mesh: &TriMesh) -> MeshReport {
        analyze(mesh, 0, Finding::default(), Finding::default())
    }

    /// Analyses a file's content as written: non-finite coordinates and out-of-range indices are
    /// counted (not refused); faces with bad indices are then left out of the remaining analysis
    /// and non-finite coordinates are treated as 0 there.
    pub fn of_raw(raw: &RawMesh) -> MeshReport {
        let n = raw.positions.len();
        let mut non_finite = Finding::default();
        let positions: Vec<[f64; 3]> = raw
            .positions
            .iter()
            .enumerate()
            .map(|(v, p)| {
                if p.iter().all(|c| c.is_finite()) {
                    *p
                } else {
                    non_finite.push(v as u64);
                    [0.0; 3]
                }
            })
            .collect();
        let mut oor = Finding::default();
        let mut faces = Vec::with_capacity(raw.faces.len());
        for (f, t) in raw.faces.iter().enumerate() {
            if t.iter().all(|&v| v >= 0 && (v as u64) < n as u64) {
                faces.push([t[0] as u32, t[1] as u32, t[2] as u32]);
            } else {
                oor.push(f as u64);
            }
        }
        if n == 0 {
            return MeshReport {
                out_of_range_faces: oor,
                polygons_triangulated: raw.polygons_triangulated,
                ..Default::default()
            };
        }
        let mesh = TriMesh::new(positions, faces).expect("filtered to valid");
        let mut r = analyze(&mesh, raw.polygons_triangulated, non_finite, oor);
        r.faces = raw.faces.len();
        r
    }

    /// Whether the plain cotangent Laplacian is at risk on this mesh (non-manifold edges or
    /// vertices, degenerate faces, or angles under 1°): the robust (intrinsic Delaunay,
    /// mollified) Laplacian is then the safer choice.
    pub fn suggests_robust_laplacian(&self) -> bool {
        self.non_manifold_edges.count > 0
            || self.non_manifold_vertices.count > 0
            || self.degenerate_faces.count > 0
            || self.min_angle_degrees < 1.0
    }

    /// Degenerate and duplicate faces plus unreferenced vertices: what matching refuses
    /// unless asked to repair, and what [`RepairOptions::default`] removes. O(1).
    pub fn removable_count(&self) -> usize {
        self.degenerate_faces.count + self.duplicate_faces.count + self.unreferenced_vertices.count
    }

    /// Whether the mesh is a clean manifold: no errors, no degenerate or duplicate faces, no
    /// unreferenced or duplicate vertices, consistently oriented (boundary and several components allowed).
    pub fn is_clean(&self) -> bool {
        self.non_finite_vertices.count == 0
            && self.out_of_range_faces.count == 0
            && self.non_manifold_edges.count == 0
            && self.non_manifold_vertices.count == 0
            && self.degenerate_faces.count == 0
            && self.duplicate_faces.count == 0
            && self.unreferenced_vertices.count == 0
            && self.duplicate_vertices.count == 0
            && self.inconsistently_oriented_edges.count == 0
    }

    /// What keeps the mesh from being used as it is, one line each (empty when it can be):
    /// non-finite coordinates, out-of-range indices (a [`TriMesh`] cannot hold either), no
    /// vertices, no faces with valid indices (a point cloud has no surface to match).
    pub fn errors(&self) -> Vec<String> {
        let mut out = Vec::new();
        if self.vertices == 0 {
            out.push("no vertices".to_string());
        }
        let f = &self.non_finite_vertices;
        if f.count > 0 {
            out.push(format!(
                "{} vertices with non-finite coordinates (e.g. {:?})",
                f.count, f.examples
            ));
        }
        let f = &self.out_of_range_faces;
        if f.count > 0 {
            out.push(format!(
                "{} faces with out-of-range vertex indices (e.g. {:?})",
                f.count, f.examples
            ));
        }
        if self.vertices > 0 && self.faces == self.out_of_range_faces.count {
            out.push("no faces".to_string());
        }
        out
    }

    /// Whether [`MeshReport::errors`] is empty.
    pub fn is_usable(&self) -> bool {
        self.errors().is_empty()
    }

    /// One line per problem found (empty for a clean mesh), for humans.
    pub fn problems(&self) -> Vec<String> {
        let mut out = Vec::new();
        let mut add = |name: &str, f: &Finding| {
            if f.count > 0 {
                out.push(format!("{} {name} (e.g. {:?})", f.count, f.examples));
            }
        };
        add(
            "vertices with non-finite coordinates",
            &self.non_finite_vertices,
        );
        add("faces with out-of-range indices", &self.out_of_range_faces);
        add("non-manifold edges", &self.non_manifold_edges);
        add("non-manifold vertices", &self.non_manifold_vertices);
        add("degenerate faces", &self.degenerate_faces);
        add("duplicate faces", &self.duplicate_faces);
        add("unreferenced vertices", &self.unreferenced_vertices);
        add("duplicate vertices", &self.duplicate_vertices);
        add(
            "inconsistently oriented edges",
            &self.inconsistently_oriented_edges,
        );
        out
    }
}

fn analyze(
    mesh: &TriMesh,
    polygons_triangulated: usize,
    non_finite_vertices: Finding,
    out_of_range_faces: Finding,
) -> MeshReport {
    let topo = mesh.topology();
    let faces = mesh.faces();
    let bbox = mesh.bounding_box();
    let diag = bbox.diagonal();
    let mut r = MeshReport {
        vertices: mesh.n_vertices(),
        faces: mesh.n_faces(),
        edges: topo.n_edges(),
        area: mesh.total_area(),
        bbox_diagonal: diag,
        polygons_triangulated,
        non_finite_vertices,
        out_of_range_faces,
        min_angle_degrees: 180.0,
        ..Default::default()
    };
    let eps_area = DEGENERATE_AREA * diag * diag;
    for (f, t) in faces.iter().enumerate() {
        let a = mesh.face_area(f);
        if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] || a <= eps_area {
            r.degenerate_faces.push(f as u64);
            continue;
        }
        let c = mesh.face_corners(f);
        for k in 0..3 {
            let u = vec3::sub(c[(k + 1) % 3], c[k]);
            let w = vec3::sub(c[(k + 2) % 3], c[k]);
            let cos = vec3::dot(u, w) / (vec3::norm(u) * vec3::norm(w));
            let ang = cos.clamp(-1.0, 1.0).acos().to_degrees();
            r.min_angle_degrees = r.min_angle_degrees.min(ang);
        }
    }
    if r.degenerate_faces.count == faces.len() {
        r.min_angle_degrees = 0.0;
    }
    let mut seen: HashMap<[u32; 3], u32> = HashMap::with_capacity(faces.len());
    for (f, t) in faces.iter().enumerate() {
        let mut key = *t;
        key.sort_unstable();
        if seen.insert(key, f as u32).is_some() {
            r.duplicate_faces.push(f as u64);
        }
    }
    for e in 0..topo.n_edges() {
        let ef = topo.edge_faces(e);
        match ef.len() {
            1 => r.boundary_edges.push(e as u64),
            2 => {
                let [a, b] = topo.edges()[e];
                let dir = |f: u32| {
                    let t = faces[f as usize];
                    (0..3).any(|k| t[k] == a && t[(k + 1) % 3] == b)
                };
                if dir(ef[0]) == dir(ef[1]) {
                    r.inconsistently_oriented_edges.push(e as u64);
                }
            }
            _ => r.non_manifold_edges.push(e as u64),
        }
    }
    r.boundary_loops = if r.boundary_edges.count > 0 {
        topo.boundary_loops(faces).len()
    } else {
        0
    };
    let (labels, count) = topo.components(mesh.n_vertices(), faces);
    r.components = count;
    let mut sizes = vec![0usize; count];
    for &l in &labels {
        if l != u32::MAX {
            sizes[l as usize] += 1;
        }
    }
    sizes.sort_unstable_by(|a, b| b.cmp(a));
    r.component_sizes = sizes;
    for (v, &c) in coincident_vertices(mesh.positions()).iter().enumerate() {
        if c as usize != v {
            r.duplicate_vertices.push(v as u64);
        }
    }
    for v in 0..mesh.n_vertices() {
        let vf = topo.vertex_faces(v);
        if vf.is_empty() {
            r.unreferenced_vertices.push(v as u64);
        } else if fans_around(v as u32, vf, faces) > 1 {
            r.non_manifold_vertices.push(v as u64);
        }
    }
    r
}

/// Number of edge-connected fans of faces around `v` (1 for a manifold vertex).
fn fans_around(v: u32, vf: &[u32], faces: &[[u32; 3]]) -> usize {
    // Tiny union-find over the faces around v: two faces join if they share an edge through v.
    let m = vf.len();
    let mut parent: Vec<usize> = (0..m).collect();
    fn find(p: &mut [usize], mut x: usize) -> usize {
        while p[x] != x {
            p[x] = p[p[x]];
            x = p[x];
        }
        x
    }
    let others = |f: u32| -> [u32; 2] {
        let t = faces[f as usize];
        let mut o = [u32::MAX; 2];
        let mut k = 0;
        for &w in &t {
            if w != v && k < 2 {
                o[k] = w;
                k += 1;
            }
        }
        o
    };
    let mut by_vertex: HashMap<u32, usize> = HashMap::with_capacity(2 * m);
    for (i, &f) in vf.iter().enumerate() {
        for w in others(f) {
            if w == u32::MAX {
                continue;
            }
            if let Some(&j) = by_vertex.get(&w) {
                let (a, b) = (find(&mut parent, i), find(&mut parent, j));
                if a != b {
                    parent[a] = b;
                }
            } else {
                by_vertex.insert(w, i);
            }
        }
    }
    (0..m).filter(|&i| find(&mut parent, i) == i).count()
}

/// What [`repair`] may change.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct RepairOptions {
    /// Drop faces of (near) zero area or with a repeated corner. Default `true`.
    pub drop_degenerate_faces: bool,
    /// Drop faces with the same corners as an earlier face. Default `true`.
    pub drop_duplicate_faces: bool,
    /// Drop vertices in no face (after the face removals). Default `true`.
    pub drop_unreferenced_vertices: bool,
    /// Keep only the component with the most vertices. Default `false`.
    pub keep_largest_component: bool,
    /// Merge vertices at exactly the same position into the lowest-indexed one (seams of
    /// exported meshes, triangle soups). Default `false`.
    #[serde(default)]
    pub weld_duplicate_vertices: bool,
}

impl Default for RepairOptions {
    fn default() -> Self {
        RepairOptions {
            drop_degenerate_faces: true,
            drop_duplicate_faces: true,
            drop_unreferenced_vertices: true,
            keep_largest_component: false,
            weld_duplicate_vertices: false,
        }
    }
}

impl RepairOptions {
    /// The repair of a mesh about to be matched (the CLI's `match` and the Python `match`):
    /// the problems removed, the largest component kept, and duplicate vertices welded only
    /// when the user asked for repairs (`weld`). `None` when `report` (of that mesh) finds
    /// nothing this would change, so the mesh can be matched as it is. O(1).
    pub fn for_matching(report: &MeshReport, weld: bool) -> Option<RepairOptions> {
        let blocking = report.removable_count();
        let welds = weld && report.duplicate_vertices.count > 0;
        (blocking > 0 || welds || report.components > 1).then_some(RepairOptions {
            weld_duplicate_vertices: weld,
            keep_largest_component: true,
            ..RepairOptions::default()
        })
    }
}

/// A repaired mesh and how its elements relate to the input's.
#[derive(Clone, Debug)]
pub struct Repaired {
    /// The repaired mesh.
    pub mesh: TriMesh,
    /// `vertex_map[new] = original` vertex index.
    pub vertex_map: Vec<u32>,
    /// `face_map[new] = original` face index.
    pub face_map: Vec<u32>,
}

impl Repaired {
    /// `original → new` vertex index (`None` for removed vertices).
    pub fn inverse_vertex_map(&self, n_original: usize) -> Vec<Option<u32>> {
        let mut inv = vec![None; n_original];
        for (new, &old) in self.vertex_map.iter().enumerate() {
            inv[old as usize] = Some(new as u32);
        }
        inv
    }

    /// Whether anything was removed.
    pub fn changed(&self, original: &TriMesh) -> bool {
        self.vertex_map.len() != original.n_vertices() || self.face_map.len() != original.n_faces()
    }
}

/// For every vertex, the lowest-indexed vertex at exactly the same position (itself when none).
/// `-0.0` and `0.0` count as the same coordinate. O(n log n).
pub fn coincident_vertices(positions: &[[f64; 3]]) -> Vec<u32> {
    let key = |p: &[f64; 3]| p.map(|c| if c == 0.0 { 0u64 } else { c.to_bits() });
    let mut order: Vec<u32> = (0..positions.len() as u32).collect();
    order.sort_unstable_by_key(|&v| (key(&positions[v as usize]), v));
    let mut first = (0..positions.len() as u32).collect::<Vec<u32>>();
    for w in order.windows(2) {
        let (a, b) = (w[0] as usize, w[1] as usize);
        if key(&positions[a]) == key(&positions[b]) {
            first[b] = first[a];
        }
    }
    first
}

/// Removes what [`RepairOptions`] asks for and returns the index maps to the input, so results
/// computed on the repaired mesh can be reported on the user's original ids. O(f log f).
///
/// With [`RepairOptions::weld_duplicate_vertices`], the faces first refer to the lowest-indexed
/// vertex at each position ([`coincident_vertices`]); a face that collapses is then degenerate
/// and a face that becomes equal to another a duplicate. `vertex_map` names the kept vertex (the
/// lowest index of its position); welded-away vertices are removed.
///
/// # Errors
/// [`MeshError::Empty`] when nothing is left.
pub fn repair(mesh: &TriMesh, opts: &RepairOptions) -> Result<Repaired> {
    let diag = mesh.bounding_box().diagonal();
    let canon: Vec<u32> = if opts.weld_duplicate_vertices {
        coincident_vertices(mesh.positions())
    } else {
        (0..mesh.n_vertices() as u32).collect()
    };
    let tri: Vec<[u32; 3]> = mesh
        .faces()
        .iter()
        .map(|t| t.map(|v| canon[v as usize]))
        .collect();
    let mut drop_face = vec![false; mesh.n_faces()];
    if opts.drop_degenerate_faces {
        for (f, t) in tri.iter().enumerate() {
            if t[0] == t[1]
                || t[1] == t[2]
                || t[0] == t[2]
                || mesh.face_area(f) <= DEGENERATE_AREA * diag * diag
            {
                drop_face[f] = true;
            }
        }
    }
    if opts.drop_duplicate_faces {
        let mut seen = std::collections::HashSet::with_capacity(mesh.n_faces());
        for (f, t) in tri.iter().enumerate() {
            let mut key = *t;
            key.sort_unstable();
            if !seen.insert(key) {
                drop_face[f] = true;
            }
        }
    }
    let mut faces: Vec<u32> = (0..mesh.n_faces() as u32)
        .filter(|&f| !drop_face[f as usize])
        .collect();
    if opts.keep_largest_component && !faces.is_empty() {
        let kept: Vec<[u32; 3]> = faces.iter().map(|&f| tri[f as usize]).collect();
        let tmp = TriMesh::new(mesh.positions().to_vec(), kept)?;
        let (labels, count) = tmp.components();
        let mut sizes = vec![0usize; count];
        for &l in &labels {
            if l != u32::MAX {
                sizes[l as usize] += 1;
            }
        }
        // largest, ties to the lowest label (first in vertex order): deterministic
        let best = (0..count)
            .max_by(|&a, &b| sizes[a].cmp(&sizes[b]).then(b.cmp(&a)))
            .unwrap_or(0) as u32;
        faces.retain(|&f| labels[tri[f as usize][0] as usize] == best);
    }
    let mut used = vec![!opts.drop_unreferenced_vertices; mesh.n_vertices()];
    if opts.weld_duplicate_vertices {
        for (v, &c) in canon.iter().enumerate() {
            if c as usize != v {
                used[v] = false;
            }
        }
    }
    for &f in &faces {
        for &v in &tri[f as usize] {
            used[v as usize] = true;
        }
    }
    let vertex_map: Vec<u32> = (0..mesh.n_vertices() as u32)
        .filter(|&v| used[v as usize])
        .collect();
    if vertex_map.is_empty() {
        return Err(MeshError::Empty {
            what: "nothing left after repair",
        });
    }
    let mut new_id = vec![u32::MAX; mesh.n_vertices()];
    for (new, &old) in vertex_map.iter().enumerate() {
        new_id[old as usize] = new as u32;
    }
    let positions = vertex_map
        .iter()
        .map(|&v| mesh.positions()[v as usize])
        .collect();
    let new_faces = faces
        .iter()
        .map(|&f| tri[f as usize].map(|v| new_id[v as usize]))
        .collect();
    Ok(Repaired {
        mesh: TriMesh::new(positions, new_faces)?,
        vertex_map,
        face_map: faces,
    })
}
