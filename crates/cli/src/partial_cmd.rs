//! `spatialmaps match PART WHOLE --partial [--method spatial|pfm|zoomout-partial]`: a part
//! matched into a whole (paper §4.1) through [`pipeline::partial`].
//!
//! Documented behaviour on unusual input: a "part" whose area is not smaller than the whole's
//! is refused (swapped arguments or different units); a part of several components is matched
//! by its largest component (the others take the map of their nearest kept vertex, as for
//! `match`); a whole with boundaries is matched as it is (TOSCA's wholes have small holes), with
//! a note, since the method assumes the whole is complete.

use std::time::Instant;

use anyhow::{Context, Result, bail};

use crate::match_cmd::{Args, Input, MethodArg, bary_output, to_original_ids};
use pipeline::partial::{PartialMethod, PartialOptions, PartialReport, run_partial};

/// Runs the partial match (the inputs already loaded and checked by `match_cmd::run`).
pub fn run(
    a: &Args,
    src: &Input,
    tgt: &Input,
    opts: fmap::PipelineOptions,
    quiet: bool,
    t_all: Instant,
) -> Result<()> {
    if a.landmarks.is_some() || a.auto_landmarks {
        bail!("--partial does not take landmarks");
    }
    let method = match a.method {
        MethodArg::Pfm => PartialMethod::Pfm,
        MethodArg::ZoomoutPartial => PartialMethod::ZoomOutPartial,
        _ => PartialMethod::Spatial,
    };
    let mut popts = PartialOptions {
        fmap: opts,
        ..PartialOptions::default()
    };
    if let Some(path) = &a.spatial_options {
        if method != PartialMethod::Spatial {
            bail!("--spatial-options needs --method spatial");
        }
        let text = std::fs::read_to_string(path).with_context(|| path.display().to_string())?;
        popts.spatial = serde_json::from_str(&text)
            .with_context(|| format!("{}: not a SpatialMapOptions JSON object", path.display()))?;
    }
    popts.spatial.constraints = coupling::Constraints::Partial;
    let need = popts.pfm.k.max(popts.zoomout.k_final);
    if popts.fmap.n_eigen < need {
        popts.fmap.n_eigen = need;
    }
    if !quiet && tgt.report.boundary_edges.count > 0 {
        eprintln!(
            "note: {}: the whole has {} boundary edges; partial matching assumes the whole is \
             complete (holes in it are matched as they are)",
            a.tgt.display(),
            tgt.report.boundary_edges.count
        );
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(a.threads.max(1))
        .build()?;
    let (pair, run) = pool.install(|| -> Result<_> {
        let pair = fmap::partial::PartialPair::new(&src.mesh, &tgt.mesh, &popts.fmap)
            .map_err(|e| anyhow::anyhow!("{} → {}: {e}", a.src.display(), a.tgt.display()))?;
        let mut runs = run_partial(&pair, &[method], &popts);
        let (_, run) = runs.pop().context("no run")?;
        Ok((pair, run?))
    })?;
    let mut outputs: Vec<(std::path::PathBuf, Vec<u8>)> = Vec::new();
    if let Some(sm) = &run.spatial {
        outputs.push(bary_output(src, tgt, &sm.sub_vertex_map, &a.out)?);
    }
    let map = to_original_ids(src, tgt, &run.vertex_map)?;
    outputs.push((
        a.out.join("map.txt"),
        meshio::gt::format_vertex_map(&map).into_bytes(),
    ));
    // the covered region on the whole's input ids (vertices removed by repair: 0)
    let mut region = vec![0u8; tgt.n_original()];
    for (new, &old) in tgt.vertex_map.iter().enumerate() {
        region[old as usize] = u8::from(run.region[new]);
    }
    let mut text = String::with_capacity(2 * region.len());
    for r in &region {
        text.push_str(if *r == 1 { "1\n" } else { "0\n" });
    }
    outputs.push((a.out.join("region.txt"), text.into_bytes()));
    if a.export {
        outputs.extend(crate::match_cmd::export(
            &a.out,
            &src.original,
            &tgt.original,
            &map,
        )?);
    }
    let flags: Vec<bool> = region.iter().map(|&r| r == 1).collect();
    let common = PartialReport::new(&pair, &run, &popts, &flags, t_all.elapsed().as_secs_f64());
    let covered = common.covered_region.vertices;
    let mut report = serde_json::to_value(&common)?;
    let obj = report.as_object_mut().context("report object")?;
    obj.insert("source".into(), a.src.display().to_string().into());
    obj.insert("target".into(), a.tgt.display().to_string().into());
    obj.insert(
        "map".into(),
        "map.txt: line i = 0-based target vertex matched to source vertex i (input ids)".into(),
    );
    if let Some(cr) = obj
        .get_mut("covered_region")
        .and_then(|v| v.as_object_mut())
    {
        cr.insert(
            "file".into(),
            "region.txt: line v = 1 when target vertex v (input ids) is covered by the part".into(),
        );
        cr.insert("indicator".into(), serde_json::to_value(&region)?);
    }
    obj.insert(
        "source_mesh".into(),
        crate::match_cmd::input_summary(src, &pair.part),
    );
    obj.insert(
        "target_mesh".into(),
        crate::match_cmd::input_summary(tgt, &pair.whole),
    );
    let text = serde_json::to_string_pretty(&report)? + "\n";
    outputs.push((a.out.join("report.json"), text.into_bytes()));
    std::fs::create_dir_all(&a.out).with_context(|| a.out.display().to_string())?;
    for (path, bytes) in &outputs {
        meshio::write_atomic(path, bytes)?;
    }
    if !quiet {
        eprintln!(
            "{}: {} → {} in {:.1} s; the part covers {covered} of the {} target vertices \
             ({}); wrote {}",
            method.name(),
            a.src.display(),
            a.tgt.display(),
            t_all.elapsed().as_secs_f64(),
            region.len(),
            a.out.join("region.txt").display(),
            a.out.join("map.txt").display()
        );
    }
    Ok(())
}
