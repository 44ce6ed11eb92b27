//! `match(..., partial=True)`: a part matched into a whole through [`pipeline::partial`], as
//! `spatialmaps match PART WHOLE --partial --method pfm|zoomout-partial|spatial` (the same
//! options, report fields and behaviour on unusual input: a "part" not smaller than the whole
//! is refused; landmarks are not taken).

use std::time::Instant;

use meshio::TriMesh;
use pipeline::partial::{PartialMethod, PartialOptions, PartialReport, run_partial};

use crate::errors::{Error, Kind, Result};
use crate::matching::{InputIds, Output, Request, fmap_options, load, summary};

/// The partial method of a `method` name: `spatial` (the default of `match`), `pfm`,
/// `zoomout-partial` (or `zoomout_partial`).
fn method(name: &str) -> Result<PartialMethod> {
    match name {
        "spatial" | "spatial_partial" => Ok(PartialMethod::Spatial),
        "pfm" => Ok(PartialMethod::Pfm),
        "zoomout-partial" | "zoomout_partial" => Ok(PartialMethod::ZoomOutPartial),
        other => Err(Error::input(format!(
            "partial=True needs method \"spatial\", \"pfm\" or \"zoomout-partial\", not {other:?}"
        ))),
    }
}

/// Runs the partial match (see the module doc); the source is the part, the target the whole.
///
/// # Errors
/// [`Kind::Input`] for refused meshes, landmarks, unknown methods or options and a part not
/// smaller than the whole; the pipeline's failures as [`Kind::Computation`].
pub fn run(src: TriMesh, tgt: TriMesh, r: &Request) -> Result<Output> {
    let t_all = Instant::now();
    let method = method(&r.method)?;
    if r.landmarks.is_some() || r.auto_landmarks {
        return Err(Error::input("partial=True does not take landmarks"));
    }
    let src = load(src, "source", r.on_bad_mesh)?;
    let tgt = load(tgt, "target", r.on_bad_mesh)?;
    let mut popts = PartialOptions {
        fmap: fmap_options(r),
        ..PartialOptions::default()
    };
    if let Some(text) = &r.spatial_options {
        if method != PartialMethod::Spatial {
            return Err(Error::input("spatial_options needs method=\"spatial\""));
        }
        popts.spatial = serde_json::from_str(text).map_err(|e| {
            Error::input(format!(
                "spatial_options: not a SpatialMapOptions JSON object: {e}"
            ))
        })?;
    }
    popts.spatial.constraints = coupling::Constraints::Partial;
    let need = popts.pfm.k.max(popts.zoomout.k_final);
    if popts.fmap.n_eigen < need {
        popts.fmap.n_eigen = need;
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(r.threads.max(1))
        .build()
        .map_err(|e| Error::new(Kind::Computation, format!("thread pool: {e}")))?;
    let (pair, run) = pool.install(|| -> Result<_> {
        let pair = fmap::partial::PartialPair::new(&src.mesh, &tgt.mesh, &popts.fmap).map_err(
            |e| match e {
                fmap::FmapError::InvalidArgument(m) => Error::input(m),
                e => Error::new(Kind::Computation, e.to_string()),
            },
        )?;
        let mut runs = run_partial(&pair, &[method], &popts);
        let (_, run) = runs
            .pop()
            .ok_or_else(|| Error::new(Kind::Computation, "no run"))?;
        let run = run.map_err(|e| Error::new(Kind::Computation, e.to_string()))?;
        Ok((pair, run))
    })?;
    let ids = InputIds::new(&src, &tgt)?;
    let to_original = |map: &[u32]| ids.vertex_map(map);
    let vertex_map = to_original(&run.vertex_map);
    let points = ids.points(&run.points);
    let mut region = vec![false; tgt.n_original()];
    for (new, &old) in tgt.vertex_map.iter().enumerate() {
        region[old as usize] = run.region[new];
    }
    let c = run.fmap.c.as_ref();
    let mut fm = Vec::with_capacity(c.nrows() * c.ncols());
    for i in 0..c.nrows() {
        for j in 0..c.ncols() {
            fm.push(c[(i, j)]);
        }
    }
    let common = PartialReport::new(&pair, &run, &popts, &region, t_all.elapsed().as_secs_f64());
    let mut report =
        serde_json::to_value(&common).map_err(|e| Error::new(Kind::Computation, e.to_string()))?;
    if let Some(obj) = report.as_object_mut() {
        obj.insert("source_mesh".into(), summary(&src, &pair.part)?);
        obj.insert("target_mesh".into(), summary(&tgt, &pair.whole)?);
    }
    Ok(Output {
        vertex_map,
        points,
        one_to_one: run
            .spatial
            .as_ref()
            .map(|sm| to_original(&sm.matched_vertex_map)),
        soft_map: None,
        fmap: (fm, c.nrows(), c.ncols()),
        report,
        target: tgt.original,
        region: Some(region),
    })
}
