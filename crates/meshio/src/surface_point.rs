//! Points on a mesh surface: a vertex, or a point inside a face given by barycentric weights.

use crate::error::MeshError;

/// A point on a triangle mesh.
///
/// `Face { face, bary }` is the point `Σ_k bary[k] · p[faces[face][k]]`; the weights are expected
/// non-negative and summing to one ([`SurfacePoint::check`] verifies it for user data). This is the
/// type of sub-vertex correspondences and of sub-vertex ground truth.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum SurfacePoint {
    /// A mesh vertex (0-based).
    Vertex(u32),
    /// A point inside face `face` (0-based) with barycentric weights on its three corners.
    Face {
        /// 0-based face index.
        face: u32,
        /// Weights of the face's corners, in the face's vertex order.
        bary: [f64; 3],
    },
}

/// Tolerance on `Σ bary = 1` and `bary ≥ 0` accepted by [`SurfacePoint::check`].
pub const BARY_TOLERANCE: f64 = 1e-6;

impl SurfacePoint {
    /// Checks that the point refers to an existing vertex or face and that barycentric weights are
    /// finite, ≥ −[`BARY_TOLERANCE`] and sum to 1 within it.
    ///
    /// # Errors
    /// A human-readable reason.
    pub fn check(&self, n_vertices: usize, n_faces: usize) -> Result<(), String> {
        match *self {
            SurfacePoint::Vertex(v) if (v as usize) < n_vertices => Ok(()),
            SurfacePoint::Vertex(v) => Err(format!(
                "vertex {v} out of range (the mesh has {n_vertices} vertices)"
            )),
            SurfacePoint::Face { face, .. } if face as usize >= n_faces => Err(format!(
                "face {face} out of range (the mesh has {n_faces} faces)"
            )),
            SurfacePoint::Face { bary, .. } => {
                let s: f64 = bary.iter().sum();
                if bary.iter().any(|w| !w.is_finite() || *w < -BARY_TOLERANCE)
                    || (s - 1.0).abs() > BARY_TOLERANCE
                {
                    Err(format!(
                        "barycentric weights {bary:?} are not a convex combination"
                    ))
                } else {
                    Ok(())
                }
            }
        }
    }

    /// The vertex carrying the largest weight (the point itself for a vertex).
    pub fn nearest_vertex(&self, faces: &[[u32; 3]]) -> u32 {
        match *self {
            SurfacePoint::Vertex(v) => v,
            SurfacePoint::Face { face, bary } => {
                let k = (0..3)
                    .max_by(|&a, &b| bary[a].total_cmp(&bary[b]).then(b.cmp(&a)))
                    .unwrap_or(0);
                faces[face as usize][k]
            }
        }
    }

    /// The point as weights on vertices: one `(vertex, 1)` or the face's three corners.
    pub fn vertex_weights(&self, faces: &[[u32; 3]]) -> Vec<(u32, f64)> {
        match *self {
            SurfacePoint::Vertex(v) => vec![(v, 1.0)],
            SurfacePoint::Face { face, bary } => {
                let t = faces[face as usize];
                (0..3).map(|k| (t[k], bary[k])).collect()
            }
        }
    }
}

/// A correspondence between two meshes as paired surface points: `source[k]` on the source mesh
/// corresponds to `target[k]` on the target mesh. All indices are 0-based.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Correspondence {
    /// Points on the source mesh.
    pub source: Vec<SurfacePoint>,
    /// The matching points on the target mesh.
    pub target: Vec<SurfacePoint>,
}

impl Correspondence {
    /// Number of pairs.
    pub fn len(&self) -> usize {
        self.source.len()
    }

    /// Whether there are no pairs.
    pub fn is_empty(&self) -> bool {
        self.source.is_empty()
    }

    /// Checks every point against the two meshes' sizes.
    ///
    /// # Errors
    /// [`MeshError::Correspondence`] naming the first bad pair (line = pair index + 1).
    pub fn check(
        &self,
        source_size: (usize, usize),
        target_size: (usize, usize),
        path: &std::path::Path,
    ) -> Result<(), MeshError> {
        if self.source.len() != self.target.len() {
            return Err(MeshError::Correspondence {
                path: path.to_path_buf(),
                line: 0,
                message: format!(
                    "{} source points but {} target points",
                    self.source.len(),
                    self.target.len()
                ),
            });
        }
        for (k, (s, t)) in self.source.iter().zip(&self.target).enumerate() {
            let bad = s
                .check(source_size.0, source_size.1)
                .map_err(|e| format!("source: {e}"))
                .and_then(|_| {
                    t.check(target_size.0, target_size.1)
                        .map_err(|e| format!("target: {e}"))
                });
            if let Err(message) = bad {
                return Err(MeshError::Correspondence {
                    path: path.to_path_buf(),
                    line: k + 1,
                    message,
                });
            }
        }
        Ok(())
    }
}
