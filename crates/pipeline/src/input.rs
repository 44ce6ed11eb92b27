//! A mesh as a user gives it, checked and repaired for matching ([`MatchInput`]), and maps
//! computed on the repaired pair read back on the input's ids ([`InputIds`]): the one rule the
//! CLI's and the Python package's `match` follow.

use meshio::{MeshReport, RepairOptions, SurfacePoint, TriMesh};
use serde::Serialize;

use crate::{PipelineError, kept_vertex_of_original};

/// Why a mesh is not matched as given. Each front end adds the file or argument it came from
/// and how to ask for the repair (`--on-bad-mesh repair`, `on_bad_mesh="repair"`).
#[derive(Debug, thiserror::Error)]
pub enum InputError {
    /// No faces: a point cloud, or an empty file.
    #[error("the mesh has no faces (a point cloud?): matching needs a triangle mesh")]
    NoFaces,
    /// Degenerate or duplicate faces, or unreferenced vertices, and no repair asked for; the
    /// problems in words ([`MeshReport::problems`]).
    #[error("{}", .0.join("; "))]
    Problems(Vec<String>),
    /// Duplicate vertices (at the same position) that cut the mesh into pieces a weld would
    /// join, and no repair asked for.
    #[error(
        "{count} duplicate vertices (vertices at the same position, e.g. {examples:?}) cut the \
         mesh into {components} pieces that are {welded} when welded"
    )]
    DuplicatesCut {
        /// Duplicate vertices.
        count: usize,
        /// Some of them (0-based ids).
        examples: Vec<u64>,
        /// Components as given.
        components: usize,
        /// Components once welded.
        welded: usize,
    },
    /// The repair left nothing (or failed).
    #[error("repair: {0}")]
    Repair(#[from] meshio::MeshError),
}

/// A mesh checked for matching and, where needed, repaired: the problems removed (with
/// `repair`), the largest component kept (ties: the lowest vertex id), duplicate vertices
/// welded (with `repair`); with the way back to the input's ids.
#[derive(Clone, Debug)]
pub struct MatchInput {
    /// The mesh that is matched.
    pub mesh: TriMesh,
    /// The mesh as given.
    pub original: TriMesh,
    /// `vertex_map[new] = original` vertex; the identity when nothing was repaired.
    pub vertex_map: Vec<u32>,
    /// `face_map[new] = original` face; the identity when nothing was repaired.
    pub face_map: Vec<u32>,
    /// What was found in the mesh as given.
    pub report: MeshReport,
    /// Whether `mesh` differs from `original` (a repair ran).
    pub repaired: bool,
    /// Whether duplicate vertices were welded (a repair was asked for and there were some).
    pub welded: bool,
}

/// What `report.json` says about one input mesh (`"source_mesh"`, `"target_mesh"`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct InputSummary {
    /// Vertices as given.
    pub vertices: usize,
    /// Whether a repair ran.
    pub repaired: bool,
    /// The problems found, in words.
    pub problems: Vec<String>,
    /// Connected components as given.
    pub components: usize,
    /// Their vertex counts.
    pub component_sizes: Vec<usize>,
    /// Vertices matched (after the repair).
    pub matched_vertices: usize,
    /// Faces matched.
    pub matched_faces: usize,
    /// The Laplacian of the eigenbasis: `"cotangent"` or `"robust"`.
    pub laplacian: &'static str,
    /// Why the robust Laplacian was used, when it was.
    pub laplacian_reason: Option<String>,
}

impl MatchInput {
    /// Checks `mesh` and repairs it for matching. Refused always: meshes without faces.
    /// Without `repair`, refused too: degenerate or duplicate faces, unreferenced vertices,
    /// and duplicate vertices that cut the mesh into pieces (other duplicates are matched as
    /// they are, e.g. the few coincident vertices of FAUST_r). With `repair`, these are
    /// removed (duplicates welded). A mesh of several components keeps its largest either
    /// way. O(f log f).
    ///
    /// # Errors
    /// [`InputError`] naming what is wrong.
    pub fn new(mesh: TriMesh, repair: bool) -> Result<MatchInput, InputError> {
        if mesh.n_faces() == 0 {
            return Err(InputError::NoFaces);
        }
        let report = MeshReport::of(&mesh);
        if !repair && report.removable_count() > 0 {
            return Err(InputError::Problems(report.problems()));
        }
        if !repair && report.duplicate_vertices.count > 0 && report.components > 1 {
            let welded = meshio::repair(
                &mesh,
                &RepairOptions {
                    weld_duplicate_vertices: true,
                    drop_degenerate_faces: false,
                    drop_duplicate_faces: false,
                    drop_unreferenced_vertices: false,
                    keep_largest_component: false,
                },
            )?;
            let pieces = MeshReport::of(&welded.mesh).components;
            if pieces < report.components {
                return Err(InputError::DuplicatesCut {
                    count: report.duplicate_vertices.count,
                    examples: report.duplicate_vertices.examples.clone(),
                    components: report.components,
                    welded: pieces,
                });
            }
        }
        let Some(opts) = RepairOptions::for_matching(&report, repair) else {
            return Ok(MatchInput {
                vertex_map: (0..mesh.n_vertices() as u32).collect(),
                face_map: (0..mesh.n_faces() as u32).collect(),
                original: mesh.clone(),
                mesh,
                report,
                repaired: false,
                welded: false,
            });
        };
        let rep = meshio::repair(&mesh, &opts)?;
        let welded = repair && report.duplicate_vertices.count > 0;
        Ok(MatchInput {
            welded,
            mesh: rep.mesh,
            vertex_map: rep.vertex_map,
            face_map: rep.face_map,
            original: mesh,
            report,
            repaired: true,
        })
    }

    /// Vertices of the mesh as given.
    pub fn n_original(&self) -> usize {
        self.original.n_vertices()
    }

    /// Whether the repair removed problems (degenerate, duplicate faces, unreferenced or
    /// welded vertices), not only other components.
    pub fn removed_problems(&self) -> bool {
        self.repaired && (self.report.removable_count() > 0 || self.welded)
    }

    /// For every input vertex, the matched vertex that stands for it
    /// ([`kept_vertex_of_original`]: itself, or for a removed vertex the nearest kept one).
    /// O(n) plus O(r · n) for r removed vertices.
    ///
    /// # Errors
    /// As [`kept_vertex_of_original`].
    pub fn kept_index_of_original(&self) -> crate::Result<Vec<u32>> {
        if !self.repaired {
            return Ok((0..self.n_original() as u32).collect());
        }
        kept_vertex_of_original(&self.original, &self.mesh, &self.vertex_map)
    }

    /// What `report.json` lists for this input, with the Laplacian its prepared `shape` used.
    pub fn summary(&self, shape: &fmap::PreparedShape) -> InputSummary {
        InputSummary {
            vertices: self.n_original(),
            repaired: self.repaired,
            problems: self.report.problems(),
            components: self.report.components,
            component_sizes: self.report.component_sizes.clone(),
            matched_vertices: self.mesh.n_vertices(),
            matched_faces: self.mesh.n_faces(),
            laplacian: match shape.laplacian {
                spectral::LaplacianKind::Cotangent => "cotangent",
                spectral::LaplacianKind::Robust => "robust",
            },
            laplacian_reason: shape.laplacian_reason.clone(),
        }
    }
}

/// Maps computed on a matched (possibly repaired) pair, read on the input ids: every input
/// source vertex takes the image of the matched vertex standing for it
/// ([`MatchInput::kept_index_of_original`]), target vertices and faces are renumbered to the
/// input's.
pub struct InputIds<'a> {
    kept: Vec<u32>,
    tgt: &'a MatchInput,
}

impl<'a> InputIds<'a> {
    /// The renumbering of the pair `src → tgt`. O(n) plus O(r · n) for r removed source
    /// vertices.
    ///
    /// # Errors
    /// As [`MatchInput::kept_index_of_original`].
    pub fn new(src: &MatchInput, tgt: &'a MatchInput) -> Result<Self, PipelineError> {
        Ok(InputIds {
            kept: src.kept_index_of_original()?,
            tgt,
        })
    }

    /// For every input source vertex, the matched source vertex that stands for it.
    pub fn kept(&self) -> &[u32] {
        &self.kept
    }

    /// A vertex map on the matched pair (one target vertex per matched source vertex) → one
    /// on the input ids (one per input source vertex). Panics if `map` is shorter than the
    /// matched source or names a vertex outside the matched target (maps of this pair never
    /// do).
    pub fn vertex_map(&self, map: &[u32]) -> Vec<u32> {
        self.kept
            .iter()
            .map(|&k| self.tgt.vertex_map[map[k as usize] as usize])
            .collect()
    }

    /// Surface points on the matched target (one per matched source vertex) → points on the
    /// input target's faces and vertices (one per input source vertex). Panics as
    /// [`InputIds::vertex_map`].
    pub fn points(&self, points: &[SurfacePoint]) -> Vec<SurfacePoint> {
        self.kept
            .iter()
            .map(|&v| match points[v as usize] {
                SurfacePoint::Face { face, bary } => SurfacePoint::Face {
                    face: self.tgt.face_map[face as usize],
                    bary,
                },
                SurfacePoint::Vertex(t) => SurfacePoint::Vertex(self.tgt.vertex_map[t as usize]),
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A unit square of two triangles (vertices 0–3) and, with `far`, a triangle far away
    /// (vertices 4–6).
    fn square(far: bool) -> TriMesh {
        let mut pos = vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
        ];
        let mut faces = vec![[0, 1, 2], [0, 2, 3]];
        if far {
            pos.extend([[5.0, 5.0, 0.0], [6.0, 5.0, 0.0], [5.0, 6.0, 0.0]]);
            faces.push([4, 5, 6]);
        }
        TriMesh::new(pos, faces).unwrap()
    }

    /// The square with its two triangles sharing no vertex (a diagonal cut by duplicates).
    fn cut_square() -> TriMesh {
        TriMesh::new(
            vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [1.0, 1.0, 0.0],
                [0.0, 0.0, 0.0],
                [1.0, 1.0, 0.0],
                [0.0, 1.0, 0.0],
            ],
            vec![[0, 1, 2], [3, 4, 5]],
        )
        .unwrap()
    }

    #[test]
    fn a_clean_mesh_is_matched_as_given() {
        let m = square(false);
        let i = MatchInput::new(m.clone(), false).unwrap();
        assert!(!i.repaired && !i.welded && !i.removed_problems());
        assert_eq!(i.mesh.positions(), m.positions());
        assert_eq!(i.vertex_map, vec![0, 1, 2, 3]);
        assert_eq!(i.face_map, vec![0, 1]);
        assert_eq!(i.kept_index_of_original().unwrap(), vec![0, 1, 2, 3]);
    }

    #[test]
    fn the_largest_component_is_kept_with_or_without_repair() {
        for repair in [false, true] {
            let i = MatchInput::new(square(true), repair).unwrap();
            assert!(i.repaired && !i.removed_problems());
            assert_eq!(i.mesh.n_vertices(), 4);
            assert_eq!(i.n_original(), 7);
            // the far triangle's vertices stand for their nearest kept vertex, (1, 1)
            assert_eq!(i.kept_index_of_original().unwrap()[4..], [2, 2, 2]);
        }
    }

    #[test]
    fn problems_are_refused_unless_repaired() {
        // an unreferenced vertex
        let m = TriMesh::new(
            [square(false).positions(), &[[9.0, 9.0, 9.0]]].concat(),
            square(false).faces().to_vec(),
        )
        .unwrap();
        let e = MatchInput::new(m.clone(), false).unwrap_err();
        assert!(
            matches!(&e, InputError::Problems(p) if !p.is_empty()),
            "{e}"
        );
        let i = MatchInput::new(m, true).unwrap();
        assert!(i.repaired && i.removed_problems());
        assert_eq!(i.vertex_map, vec![0, 1, 2, 3]);
        let none = TriMesh::new(vec![[0.0; 3]], vec![]).unwrap();
        assert!(matches!(
            MatchInput::new(none, true),
            Err(InputError::NoFaces)
        ));
    }

    #[test]
    fn duplicates_that_cut_the_mesh_are_refused_then_welded() {
        let e = MatchInput::new(cut_square(), false).unwrap_err();
        let InputError::DuplicatesCut {
            count,
            components,
            welded,
            ..
        } = e
        else {
            panic!("{e}");
        };
        assert_eq!((count, components, welded), (2, 2, 1));
        let i = MatchInput::new(cut_square(), true).unwrap();
        assert!(i.welded && i.removed_problems());
        assert_eq!(i.mesh.n_vertices(), 4);
        assert_eq!(i.mesh.n_faces(), 2);
        // the welded-away copies stand for the vertex at their position
        let kept = i.kept_index_of_original().unwrap();
        for v in 0..6 {
            assert_eq!(
                i.mesh.positions()[kept[v] as usize],
                cut_square().positions()[v]
            );
        }
        // maps on the matched pair read back on the input ids
        let tgt = MatchInput::new(cut_square(), true).unwrap();
        let ids = InputIds::new(&i, &tgt).unwrap();
        let identity: Vec<u32> = (0..4).collect();
        let back = ids.vertex_map(&identity);
        for v in 0..6 {
            assert_eq!(
                tgt.original.positions()[back[v] as usize],
                cut_square().positions()[v]
            );
        }
    }
}
