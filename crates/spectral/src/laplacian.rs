//! Cotangent stiffness matrix, lumped mass, and the diagnostics that say when the plain
//! cotangent formula is not to be trusted.

use faer::sparse::{SparseColMat, Triplet};
use meshio::{TriMesh, vec3};
use serde::{Deserialize, Serialize};

use crate::error::{Result, SpectralError};
use crate::intrinsic::{self, RobustOptions, RobustReport};

/// A face is treated as degenerate (zero area) by the plain cotangent Laplacian when
/// `2·area ≤ DEGENERATE_FACE_RATIO · (longest edge)²`, i.e. when its smallest angle is below
/// ≈1e-12 rad. Its cotangents would be (near) infinite; the face is skipped instead.
pub const DEGENERATE_FACE_RATIO: f64 = 1e-12;

/// Which discretization of the Laplace–Beltrami operator to build.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub enum LaplacianKind {
    /// The classical cotangent Laplacian on the mesh as given (Pinkall–Polthier / Meyer et al.),
    /// lumped mass `s_i = ⅓ Σ` adjacent face areas (paper §3). Degenerate faces are skipped.
    #[default]
    Cotangent,
    /// Intrinsic Delaunay Laplacian on mollified edge lengths (Sharp & Crane 2020), with the
    /// default [`RobustOptions`]; see [`crate::intrinsic`] for exactly what is handled.
    Robust,
}

/// A discrete Laplace–Beltrami operator: symmetric positive semi-definite stiffness `L`
/// (`L·1 = 0`, off-diagonals `−½(cot α + cot β)`) and a diagonal (lumped) mass `M`, so that the
/// generalized eigenproblem `L φ = λ M φ` approximates `−Δ φ = λ φ` in the mesh's own units
/// (λ in 1/length²).
#[derive(Clone, Debug)]
pub struct Laplacian {
    /// The stiffness matrix `L` (n × n, both triangles stored), in the mesh's units (unitless:
    /// cotangent weights are scale invariant).
    pub stiffness: SparseColMat<usize, f64>,
    /// The diagonal of the lumped mass matrix `M` (length n, squared length units); sums to the
    /// surface area (of the mollified intrinsic triangulation for [`LaplacianKind::Robust`]).
    pub mass: Vec<f64>,
}

impl Laplacian {
    /// Builds the operator of the given kind.
    ///
    /// Cost: O(n + f) for [`LaplacianKind::Cotangent`]; the robust kind adds the edge flips
    /// (O(f) flips in practice, each O(1)).
    ///
    /// # Errors
    /// [`SpectralError::EmptyMesh`] when the mesh has no face with three distinct corners.
    pub fn new(mesh: &TriMesh, kind: LaplacianKind) -> Result<Self> {
        match kind {
            LaplacianKind::Cotangent => cotangent(mesh),
            LaplacianKind::Robust => {
                Ok(intrinsic::robust_laplacian(mesh, &RobustOptions::default())?.0)
            }
        }
    }

    /// The robust (intrinsic Delaunay, mollified) operator with explicit options, plus a report
    /// of what was done (mollification δ, flips, cut edges).
    ///
    /// # Errors
    /// As [`Laplacian::new`].
    pub fn robust(mesh: &TriMesh, opts: &RobustOptions) -> Result<(Self, RobustReport)> {
        intrinsic::robust_laplacian(mesh, opts)
    }

    /// Number of vertices n.
    pub fn n(&self) -> usize {
        self.mass.len()
    }

    /// Total mass `Σ s_i` (the surface area).
    pub fn total_mass(&self) -> f64 {
        self.mass.iter().sum()
    }

    /// `‖L‖_∞` (largest absolute row sum), an upper bound of `‖L‖₂` for the symmetric `L`.
    pub fn stiffness_norm_inf(&self) -> f64 {
        let l = self.stiffness.as_ref();
        let mut best = 0.0f64;
        for j in 0..l.ncols() {
            let s: f64 = l.val_of_col(j).iter().map(|v| v.abs()).sum();
            best = best.max(s);
        }
        best
    }
}

/// Cotangent of the angle at `c` in the triangle (a, b, c), or `None` when the triangle is
/// degenerate (see [`DEGENERATE_FACE_RATIO`]).
fn face_cotangents(p: [[f64; 3]; 3]) -> Option<[f64; 3]> {
    let e = [
        vec3::sub(p[2], p[1]), // opposite corner 0
        vec3::sub(p[0], p[2]), // opposite corner 1
        vec3::sub(p[1], p[0]), // opposite corner 2
    ];
    let n = vec3::cross(e[2], vec3::scale(e[1], -1.0));
    let twice_area = vec3::norm(n);
    let longest = e.iter().map(|v| vec3::dot(*v, *v)).fold(0.0, f64::max);
    if twice_area.is_nan() || twice_area <= DEGENERATE_FACE_RATIO * longest {
        return None;
    }
    let mut cot = [0.0; 3];
    for c in 0..3 {
        // sides leaving corner c
        let u = vec3::sub(p[(c + 1) % 3], p[c]);
        let v = vec3::sub(p[(c + 2) % 3], p[c]);
        cot[c] = vec3::dot(u, v) / twice_area;
    }
    Some(cot)
}

/// Per-edge cotangent weights `w_e = ½ Σ cot` (indexed like [`meshio::Topology::edges`]) and
/// the number of faces skipped as degenerate.
pub(crate) fn cotan_edge_weights(mesh: &TriMesh) -> (Vec<f64>, usize) {
    let topo = mesh.topology();
    let mut w = vec![0.0; topo.n_edges()];
    let mut skipped = 0;
    for (f, t) in mesh.faces().iter().enumerate() {
        if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
            skipped += 1;
            continue;
        }
        let Some(cot) = face_cotangents(mesh.face_corners(f)) else {
            skipped += 1;
            continue;
        };
        let fe = topo.face_edges(f);
        for k in 0..3 {
            // edge k joins corners k and k+1, opposite corner k+2
            w[fe[k] as usize] += 0.5 * cot[(k + 2) % 3];
        }
    }
    (w, skipped)
}

/// Assembles the symmetric stiffness matrix from unique undirected edges and their weights;
/// the diagonal is the negated off-diagonal row sum, so `L·1 = 0` up to rounding and `L` is
/// exactly (bitwise) symmetric. Edges with `a == b` are ignored.
pub(crate) fn assemble(n: usize, edges: &[[u32; 2]], weights: &[f64]) -> SparseColMat<usize, f64> {
    let mut diag = vec![0.0; n];
    let mut trip = Vec::with_capacity(2 * edges.len() + n);
    for (&[a, b], &w) in edges.iter().zip(weights) {
        if a == b {
            continue;
        }
        let (a, b) = (a as usize, b as usize);
        trip.push(Triplet::new(a, b, -w));
        trip.push(Triplet::new(b, a, -w));
        diag[a] += w;
        diag[b] += w;
    }
    for (i, d) in diag.iter().enumerate() {
        trip.push(Triplet::new(i, i, *d));
    }
    SparseColMat::try_new_from_triplets(n, n, &trip).expect("indices in range by construction")
}

fn cotangent(mesh: &TriMesh) -> Result<Laplacian> {
    let (w, skipped) = cotan_edge_weights(mesh);
    if skipped == mesh.n_faces() {
        return Err(SpectralError::EmptyMesh);
    }
    let stiffness = assemble(mesh.n_vertices(), mesh.topology().edges(), &w);
    Ok(Laplacian {
        stiffness,
        mass: mesh.vertex_areas(),
    })
}

/// What is wrong with a mesh from the point of view of the plain cotangent Laplacian.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LaplacianDiagnostics {
    /// Faces with repeated corners or (near) zero area (see [`DEGENERATE_FACE_RATIO`]).
    pub degenerate_faces: usize,
    /// Edges with more than two incident faces.
    pub non_manifold_edges: usize,
    /// Edges whose cotangent weight `½(cot α + cot β)` is negative (non-Delaunay edges).
    pub negative_weight_edges: usize,
    /// Number of undirected edges.
    pub edges: usize,
    /// Faces with an angle larger than 90°.
    pub obtuse_faces: usize,
    /// The most negative edge weight (0 when none is negative).
    pub min_weight: f64,
    /// Vertices with zero lumped mass (unreferenced or only in degenerate faces).
    pub zero_mass_vertices: usize,
}

impl LaplacianDiagnostics {
    /// Whether the robust (intrinsic Delaunay) Laplacian should be used: any degenerate face, any
    /// non-manifold edge, any zero-mass vertex, or more than 1 % of edges with a negative
    /// cotangent weight. (Negative weights do not make `L` indefinite, but they break the
    /// maximum principle and signal a poor triangulation.)
    pub fn needs_robust(&self) -> bool {
        self.degenerate_faces > 0
            || self.non_manifold_edges > 0
            || self.zero_mass_vertices > 0
            || (self.negative_weight_edges as f64) > 0.01 * self.edges as f64
    }
}

/// Inspects a mesh for the conditions that break the plain cotangent formula. O(n + f).
pub fn diagnose(mesh: &TriMesh) -> LaplacianDiagnostics {
    let topo = mesh.topology();
    let (w, degenerate_faces) = cotan_edge_weights(mesh);
    let mut d = LaplacianDiagnostics {
        degenerate_faces,
        edges: topo.n_edges(),
        ..Default::default()
    };
    for e in 0..topo.n_edges() {
        if topo.edge_faces(e).len() > 2 {
            d.non_manifold_edges += 1;
        }
        if w[e] < 0.0 {
            d.negative_weight_edges += 1;
            d.min_weight = d.min_weight.min(w[e]);
        }
    }
    for f in 0..mesh.n_faces() {
        if let Some(cot) = face_cotangents(mesh.face_corners(f))
            && cot.iter().any(|&c| c < 0.0)
        {
            d.obtuse_faces += 1;
        }
    }
    d.zero_mass_vertices = mesh
        .vertex_areas()
        .iter()
        .filter(|&&m| m.is_nan() || m <= 0.0)
        .count();
    d
}

/// Shorthand for `diagnose(mesh).needs_robust()`.
pub fn needs_robust(mesh: &TriMesh) -> bool {
    diagnose(mesh).needs_robust()
}
