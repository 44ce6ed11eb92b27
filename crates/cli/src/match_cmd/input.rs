//! `match`'s inputs: the meshes read, checked and repaired ([`Input`], [`load`]), the maps
//! given on the command line (`--landmarks`, `--init-map`), and the way back to the user's
//! vertex and face ids for the outputs.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use meshio::MeshReport;

use super::OnBadMesh;

/// A validated (possibly repaired) input mesh and the way back to the user's ids
/// ([`pipeline::MatchInput`], the rule the Python package follows too).
pub(crate) type Input = pipeline::MatchInput;

/// What report.json says about an input (`"source_mesh"`, `"target_mesh"`).
pub(crate) fn summary(input: &Input, shape: &fmap::PreparedShape) -> serde_json::Value {
    serde_json::to_value(input.summary(shape)).expect("a summary serializes")
}

/// Reads a mesh for matching ([`pipeline::MatchInput::new`]). Refused: unreadable files (with
/// line numbers), meshes without faces, and — unless `on_bad` is [`OnBadMesh::Repair`] —
/// degenerate or duplicate faces, unreferenced vertices, and duplicate vertices that cut the
/// mesh into pieces (others are matched as they are; repair welds them all). Of a mesh with
/// several components the largest is kept (ties: the one with the lowest vertex id); the others
/// are reported on standard error and in report.json, and their vertices take the map of the
/// nearest kept vertex.
pub(crate) fn load(path: &Path, on_bad: OnBadMesh, quiet: bool) -> Result<Input> {
    let mesh = meshio::read_mesh(path)?;
    let n_faces = mesh.n_faces();
    let n_vertices = mesh.n_vertices();
    let input = match pipeline::MatchInput::new(mesh, on_bad == OnBadMesh::Repair) {
        Ok(i) => i,
        Err(e @ pipeline::InputError::NoFaces) | Err(e @ pipeline::InputError::Repair(_)) => {
            bail!("{}: {e}", path.display())
        }
        Err(e @ pipeline::InputError::Problems(_)) => bail!(
            "{}: {e} — rerun with --on-bad-mesh repair to remove them",
            path.display()
        ),
        Err(e @ pipeline::InputError::DuplicatesCut { .. }) => bail!(
            "{}: {e} — rerun with --on-bad-mesh repair to weld them",
            path.display()
        ),
    };
    if quiet {
        return Ok(input);
    }
    let problems = input.report.problems();
    if !problems.is_empty() && input.report.removable_count() == 0 {
        eprintln!(
            "note: {}: {} (matching anyway)",
            path.display(),
            problems.join("; ")
        );
    }
    if input.repaired {
        let mut what = Vec::new();
        if input.removed_problems() {
            what.push("removed the problems above".to_string());
        }
        let count = input.report.components;
        if count > MeshReport::of(&input.mesh).components {
            what.push(format!(
                "kept the largest of {count} components ({} vertices; the vertices of the \
                 others take the map of their nearest kept vertex)",
                input.mesh.n_vertices()
            ));
        }
        eprintln!(
            "note: {}: {}: {} → {} vertices, {} → {} faces",
            path.display(),
            what.join(", "),
            n_vertices,
            input.mesh.n_vertices(),
            n_faces,
            input.mesh.n_faces()
        );
    }
    Ok(input)
}

/// Refuses, in words, a mesh with fewer vertices than the eigenbasis has functions.
pub(crate) fn check_size(path: &Path, input: &Input, opts: &fmap::PipelineOptions) -> Result<()> {
    let n = input.mesh.n_vertices();
    if n >= opts.n_eigen {
        return Ok(());
    }
    let m = n.max(1);
    let what = if input.mesh.n_vertices() < input.n_original() {
        format!(
            "{n} vertices (of {} in the file) are matched",
            input.n_original()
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
        pipeline::kept_ids(&src.vertex_map, src.n_original())?,
        pipeline::kept_ids(&tgt.vertex_map, tgt.n_original())?,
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
                src.n_original(),
                tgt.n_original()
            );
        };
        out.push((*na, *nb));
    }
    if out.is_empty() {
        bail!("{}: no landmark pairs", path.display());
    }
    Ok(out)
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
            meshio::gt::read_bary_map(path, meshio::gt::Base::Zero, src.n_original(), faces.len())?;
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
        let m = meshio::gt::read_vertex_list(path, meshio::gt::Base::Zero, tgt.n_original())?;
        if m.len() != src.n_original() {
            bail!(
                "{}: {} lines for a source mesh of {} vertices (one target vertex per source vertex)",
                path.display(),
                m.len(),
                src.n_original()
            );
        }
        m
    };
    let tgt_kept = tgt.kept_index_of_original()?;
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
    let pts = pipeline::InputIds::new(src, tgt)?.points(sub_vertex_map);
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
    Ok(pipeline::InputIds::new(src, tgt)?.vertex_map(map))
}
