//! `match`'s inputs: the meshes read, checked and repaired ([`Input`], [`load`]), the maps
//! given on the command line (`--landmarks`, `--init-map`), and the way back to the user's
//! vertex and face ids for the outputs.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use meshio::{MeshReport, RepairOptions, TriMesh};

use super::OnBadMesh;

/// A validated (possibly repaired) input mesh and the way back to the user's ids.
pub(crate) struct Input {
    pub(crate) mesh: TriMesh,
    /// `vertex_map[new] = original`, identity when nothing was repaired.
    pub(crate) vertex_map: Vec<u32>,
    pub(crate) n_original: usize,
    /// The mesh as read (before any repair).
    pub(crate) original: TriMesh,
    /// `face_map[new] = original` face, identity when nothing was repaired.
    pub(crate) face_map: Vec<u32>,
    pub(crate) report: MeshReport,
    pub(crate) repaired: bool,
}

impl Input {
    /// What report.json says about this input.
    pub(crate) fn json(&self, shape: &fmap::PreparedShape) -> serde_json::Value {
        serde_json::json!({
            "vertices": self.n_original,
            "repaired": self.repaired,
            "problems": self.report.problems(),
            "components": self.report.components,
            "component_sizes": self.report.component_sizes,
            "matched_vertices": self.mesh.n_vertices(),
            "matched_faces": self.mesh.n_faces(),
            "laplacian": match shape.laplacian {
                spectral::LaplacianKind::Cotangent => "cotangent",
                spectral::LaplacianKind::Robust => "robust",
            },
            "laplacian_reason": shape.laplacian_reason,
        })
    }
}

/// Reads a mesh for matching. Refused: unreadable files (with line numbers), meshes without
/// faces, and — unless `on_bad` is [`OnBadMesh::Repair`] — degenerate or duplicate faces,
/// unreferenced vertices, and duplicate vertices that cut the mesh into pieces (others are
/// matched as they are; repair welds them all). Of a mesh with several components the largest is kept
/// (ties: the one with the lowest vertex id); the others are reported on standard error and in
/// report.json, and their vertices take the map of the nearest kept vertex.
pub(crate) fn load(path: &Path, on_bad: OnBadMesh, quiet: bool) -> Result<Input> {
    let mesh = meshio::read_mesh(path)?;
    if mesh.n_faces() == 0 {
        bail!(
            "{}: the mesh has no faces (a point cloud?): matching needs a triangle mesh",
            path.display()
        );
    }
    let report = MeshReport::of(&mesh);
    let blocking = report.degenerate_faces.count
        + report.duplicate_faces.count
        + report.unreferenced_vertices.count;
    let n_original = mesh.n_vertices();
    if blocking > 0 && on_bad == OnBadMesh::Refuse {
        bail!(
            "{}: {} — rerun with --on-bad-mesh repair to remove them",
            path.display(),
            report.problems().join("; ")
        );
    }
    // Duplicate vertices are matched as they are (a few coincident vertices are common, e.g.
    // in FAUST_r), unless they cut the mesh into pieces: welding is then the fix.
    if on_bad == OnBadMesh::Refuse && report.duplicate_vertices.count > 0 && report.components > 1 {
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
            bail!(
                "{}: {} duplicate vertices (vertices at the same position, e.g. {:?}) cut the \
                 mesh into {} pieces that are {} when welded — rerun with --on-bad-mesh \
                 repair to weld them",
                path.display(),
                report.duplicate_vertices.count,
                report.duplicate_vertices.examples,
                report.components,
                pieces
            );
        }
    }
    if !quiet && !report.problems().is_empty() && blocking == 0 {
        eprintln!(
            "note: {}: {} (matching anyway)",
            path.display(),
            report.problems().join("; ")
        );
    }
    let weld = on_bad == OnBadMesh::Repair && report.duplicate_vertices.count > 0;
    let Some(opts) = RepairOptions::for_matching(&report, on_bad == OnBadMesh::Repair) else {
        return Ok(Input {
            vertex_map: (0..n_original as u32).collect(),
            original: mesh.clone(),
            face_map: (0..mesh.n_faces() as u32).collect(),
            mesh,
            n_original,
            report,
            repaired: false,
        });
    };
    let rep =
        meshio::repair(&mesh, &opts).with_context(|| format!("{}: repair", path.display()))?;
    if !quiet {
        let after = MeshReport::of(&rep.mesh);
        let mut what = Vec::new();
        if blocking > 0 || weld {
            what.push("removed the problems above".to_string());
        }
        let count = report.components;
        if count > after.components {
            what.push(format!(
                "kept the largest of {count} components ({} vertices; the vertices of the \
                 others take the map of their nearest kept vertex)",
                rep.mesh.n_vertices()
            ));
        }
        eprintln!(
            "note: {}: {}: {} → {} vertices, {} → {} faces",
            path.display(),
            what.join(", "),
            mesh.n_vertices(),
            rep.mesh.n_vertices(),
            mesh.n_faces(),
            rep.mesh.n_faces()
        );
    }
    Ok(Input {
        mesh: rep.mesh,
        vertex_map: rep.vertex_map,
        face_map: rep.face_map,
        original: mesh,
        n_original,
        report,
        repaired: true,
    })
}

/// Refuses, in words, a mesh with fewer vertices than the eigenbasis has functions.
pub(crate) fn check_size(path: &Path, input: &Input, opts: &fmap::PipelineOptions) -> Result<()> {
    let n = input.mesh.n_vertices();
    if n >= opts.n_eigen {
        return Ok(());
    }
    let m = n.max(1);
    let what = if input.mesh.n_vertices() < input.n_original {
        format!(
            "{n} vertices (of {} in the file) are matched",
            input.n_original
        )
    } else {
        format!("it has {n} vertices")
    };
    bail!(
        "{}: too small to match: {what}, but matching computes {} eigenfunctions per shape and \
         needs at least as many vertices; use a finer mesh, or fewer eigenfunctions with \
         --config FILE.json, e.g. {{\"n_eigen\": {m}, \"k\": {k}, \"k_zoomout_start\": {s}, \
         \"zoomout_k_final\": {m}}}",
        path.display(),
        opts.n_eigen,
        k = opts.k.min(m),
        s = opts.k_zoomout_start.min(m),
    )
}

pub(crate) fn read_landmarks(path: &Path, src: &Input, tgt: &Input) -> Result<Vec<(u32, u32)>> {
    let text = std::fs::read_to_string(path).with_context(|| path.display().to_string())?;
    let (is, it) = (
        pipeline::kept_ids(&src.vertex_map, src.n_original)?,
        pipeline::kept_ids(&tgt.vertex_map, tgt.n_original)?,
    );
    let mut out = Vec::new();
    for (k, line) in text.lines().enumerate() {
        let line = line.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let v: Vec<&str> = line.split_whitespace().collect();
        let parse = |t: Option<&&str>| t.and_then(|t| t.parse::<usize>().ok());
        let (Some(a), Some(b)) = (parse(v.first()), parse(v.get(1))) else {
            bail!(
                "{}:{}: expected `source_vertex target_vertex`",
                path.display(),
                k + 1
            );
        };
        let (Some(Some(na)), Some(Some(nb))) = (is.get(a), it.get(b)) else {
            bail!(
                "{}:{}: vertex out of range or removed by repair ({} source, {} target vertices)",
                path.display(),
                k + 1,
                src.n_original,
                tgt.n_original
            );
        };
        out.push((*na, *nb));
    }
    if out.is_empty() {
        bail!("{}: no landmark pairs", path.display());
    }
    Ok(out)
}

/// For every original source vertex, the kept (repaired-mesh) vertex that stands for it: itself,
/// or for a removed vertex the nearest kept vertex in space
/// ([`pipeline::kept_vertex_of_original`]).
pub(crate) fn kept_index_of_original(src: &Input) -> Result<Vec<u32>> {
    if !src.repaired {
        return Ok((0..src.n_original as u32).collect());
    }
    Ok(pipeline::kept_vertex_of_original(
        &src.original,
        &src.mesh,
        &src.vertex_map,
    )?)
}

/// Reads `--init-map`: a vertex map (`.bary`: a barycentric map, each point at its corner of
/// largest weight) on the input ids, returned on the kept (repaired) ids of both meshes.
pub(crate) fn read_init_map(path: &Path, src: &Input, tgt: &Input) -> Result<Vec<u32>> {
    let is_bary = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("bary"));
    let on_original: Vec<u32> = if is_bary {
        let faces = tgt.original.faces();
        let c =
            meshio::gt::read_bary_map(path, meshio::gt::Base::Zero, src.n_original, faces.len())?;
        c.target
            .iter()
            .map(|p| match *p {
                meshio::SurfacePoint::Vertex(v) => v,
                meshio::SurfacePoint::Face { face, bary } => {
                    let corner = (0..3)
                        .max_by(|&x, &y| bary[x].total_cmp(&bary[y]))
                        .unwrap_or(0);
                    faces[face as usize][corner]
                }
            })
            .collect()
    } else {
        let m = meshio::gt::read_vertex_list(path, meshio::gt::Base::Zero, tgt.n_original)?;
        if m.len() != src.n_original {
            bail!(
                "{}: {} lines for a source mesh of {} vertices (one target vertex per source vertex)",
                path.display(),
                m.len(),
                src.n_original
            );
        }
        m
    };
    let tgt_kept = kept_index_of_original(tgt)?;
    Ok(src
        .vertex_map
        .iter()
        .map(|&orig| tgt_kept[on_original[orig as usize] as usize])
        .collect())
}

/// `DIR/map.bary` of a sub-vertex map on the input ids: faces of the (repaired) target →
/// original faces; removed source vertices take the point of the nearest kept vertex.
pub(crate) fn bary_output(
    src: &Input,
    tgt: &Input,
    sub_vertex_map: &[meshio::SurfacePoint],
    out: &Path,
) -> Result<(PathBuf, Vec<u8>)> {
    let pts: Vec<meshio::SurfacePoint> = kept_index_of_original(src)?
        .iter()
        .map(|&v| match sub_vertex_map[v as usize] {
            meshio::SurfacePoint::Face { face, bary } => meshio::SurfacePoint::Face {
                face: tgt.face_map[face as usize],
                bary,
            },
            meshio::SurfacePoint::Vertex(t) => {
                meshio::SurfacePoint::Vertex(tgt.vertex_map[t as usize])
            }
        })
        .collect();
    let topo = tgt.original.topology();
    let path = out.join("map.bary");
    let text = meshio::gt::format_bary_map(&path, &pts, tgt.original.faces(), |v| {
        topo.vertex_faces(v as usize).first().copied()
    })?;
    Ok((path, text.into_bytes()))
}

/// The map on the user's original ids: every original source vertex gets the (original) target
/// vertex of the kept source vertex that stands for it.
pub(crate) fn to_original_ids(src: &Input, tgt: &Input, map: &[u32]) -> Result<Vec<u32>> {
    Ok(kept_index_of_original(src)?
        .iter()
        .map(|&k| tgt.vertex_map[map[k as usize] as usize])
        .collect())
}
