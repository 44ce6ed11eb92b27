//! The symmetric ground truth of the resampled sets: each full-resolution mesh's mirror
//! self-map (TOSCA from its TOSCA_r copy, SCAPE from its own mirror), and how accurate it is.

use super::*;

/// Per mesh its mirror self-map on the full-resolution mesh (or none) and a JSON report; plus
/// the dataset-level summary.
pub(super) type SelfMaps = (
    Vec<Option<Vec<SurfacePoint>>>,
    Vec<serde_json::Value>,
    serde_json::Value,
);

pub(super) fn no_self_maps(ds: &str, n: usize, why: String) -> SelfMaps {
    eprintln!("{ds}: {why}: no symmetric ground truth");
    let r = serde_json::json!({ "available": false, "reason": why });
    (vec![None; n], vec![r.clone(); n], r)
}

pub(super) fn mean(x: &[f64]) -> f64 {
    x.iter().sum::<f64>() / x.len().max(1) as f64
}

/// TOSCA: each hi-res pose's self-map from its TOSCA_r copy (see the module docs), and its
/// accuracy against the TOSCA_r symmetric truth of every pose of its class.
pub(super) fn tosca_self_maps(
    data: &Path,
    meshes: &[(String, String, PathBuf)],
    full: &[TriMesh],
) -> Result<SelfMaps> {
    let root = data.join("TOSCA_r");
    let n = meshes.len();
    if !root.join("off").is_dir() || !root.join("corres").is_dir() {
        return Ok(no_self_maps(
            "TOSCA",
            n,
            format!("TOSCA_r not found in {}", data.display()),
        ));
    }
    let mut sigmas: Vec<Option<Vec<SurfacePoint>>> = vec![None; n];
    let mut reports = vec![serde_json::Value::Null; n];
    // per pose with a TOSCA_r copy: its samples located on the hi-res mesh, and their mirrors
    type Samples = (Vec<SurfacePoint>, Vec<[f64; 3]>);
    let mut copies: Vec<Option<Samples>> = vec![None; n];
    let mut missing = Vec::new();
    for (i, (name, _, _)) in meshes.iter().enumerate() {
        let off = root.join("off").join(format!("{name}.off"));
        let vts = root.join("corres").join(format!("{name}.vts"));
        let sym = root.join("corres").join(format!("{name}.sym.vts"));
        if !(off.exists() && vts.exists() && sym.exists()) {
            reports[i] = serde_json::json!({
                "available": false,
                "reason": format!("no TOSCA_r copy of {name}"),
            });
            missing.push(name.clone());
            continue;
        }
        let r = meshio::read_mesh(&off)?;
        let a = meshio::gt::read_vts(&vts, r.n_vertices())?;
        let b = meshio::gt::read_vts(&sym, r.n_vertices())?;
        if a.len() != b.len() {
            bail!("{} and {} differ in length", vts.display(), sym.display());
        }
        let hi = &full[i];
        let loc = SurfaceLocator::new(hi);
        let unit = hi.total_area().sqrt();
        let frame = mirror::fit_frame(r.positions(), hi, &loc, 10)?;
        let x = |v: u32| frame.apply(r.positions()[v as usize]);
        let sm = SampledMirror::new(a.iter().zip(&b).map(|(&u, &w)| (x(u), x(w))))?;
        let sigma = mirror::dense_self_map(hi, &loc, |p| sm.image(p))?;
        let inv = Stats::of(&mirror::involution_errors(hi, &sigma), unit);
        let dist = Stats::of(&mirror::mirror_distances(hi, &sigma), unit);
        let samples = a
            .iter()
            .map(|&u| loc.closest(x(u)).map(|q| q.0).context("mesh has no faces"))
            .collect::<Result<Vec<_>>>()?;
        copies[i] = Some((samples, b.iter().map(|&w| x(w)).collect()));
        reports[i] = serde_json::json!({
            "available": true,
            "source": format!("TOSCA_r/off/{name}.off, corres/{name}.vts + {name}.sym.vts"),
            "samples": a.len(),
            "distinct_sample_vertices": sm.len(),
            "frame_fit": {
                "scale": frame.scale,
                "translation_over_sqrt_area": vec3::scale(frame.translation, 1.0 / unit),
                "mean_distance_before": frame.mean_before / unit,
                "max_distance_before": frame.max_before / unit,
                "mean_distance_after": frame.mean_after / unit,
                "max_distance_after": frame.max_after / unit,
            },
            "involution_error": inv,
            "mirror_distance": dist,
        });
        eprintln!(
            "TOSCA/{name}: mirror self-map from TOSCA_r (frame: scale {:.5}, closest-point distance \
             {:.5} -> {:.5} √area), involution error mean {:.4}, |σ(x) − x| mean {:.3}",
            frame.scale,
            frame.mean_before / unit,
            frame.mean_after / unit,
            inv.mean,
            dist.mean
        );
        sigmas[i] = Some(sigma);
    }
    // accuracy: pose A's self-map, carried by vertex ids to pose B, at B's TOSCA_r samples,
    // against B's TOSCA_r mirror samples (A = B: the carrying alone; A ≠ B: cross-validated)
    let mut per_class: BTreeMap<String, (Vec<f64>, Vec<f64>)> = BTreeMap::new();
    for b in 0..n {
        let Some((samples, mirrors)) = &copies[b] else {
            continue;
        };
        let unit = full[b].total_area().sqrt();
        let (mut own, mut other) = (Vec::new(), Vec::new());
        for a in 0..n {
            let Some(sa) = &sigmas[a] else { continue };
            if meshes[a].1 != meshes[b].1 || full[a].n_vertices() != full[b].n_vertices() {
                continue;
            }
            let mut err = Vec::with_capacity(samples.len());
            for (p, y) in samples.iter().zip(mirrors) {
                let mut est = [0.0; 3];
                for (v, w) in p.vertex_weights(full[b].faces()) {
                    let q = meshio::gt::same_id_position(
                        &sa[v as usize],
                        full[a].faces(),
                        full[b].positions(),
                    )?;
                    est = vec3::add(est, vec3::scale(q, w));
                }
                err.push(vec3::dist(est, *y));
            }
            let s = Stats::of(&err, unit);
            if a == b {
                own.push(s.mean);
            } else {
                other.push(s.mean);
            }
        }
        if let Some(o) = reports[b].as_object_mut() {
            o.insert(
                "accuracy_own_pose_mean".into(),
                serde_json::json!(mean(&own)),
            );
            o.insert(
                "accuracy_other_poses_mean".into(),
                serde_json::json!(if other.is_empty() {
                    None
                } else {
                    Some(mean(&other))
                }),
            );
        }
        let e = per_class.entry(meshes[b].1.clone()).or_default();
        e.0.extend(own);
        e.1.extend(other);
    }
    let all_own: Vec<f64> = per_class.values().flat_map(|v| v.0.clone()).collect();
    let all_other: Vec<f64> = per_class.values().flat_map(|v| v.1.clone()).collect();
    let field = |k: &str| -> Vec<f64> {
        reports
            .iter()
            .filter_map(|r| r.pointer(k).and_then(|v| v.as_f64()))
            .collect()
    };
    let frame_before = field("/frame_fit/mean_distance_before");
    let frame_after = field("/frame_fit/mean_distance_after");
    let scales = field("/frame_fit/scale");
    let summary = serde_json::json!({
        "available": true,
        "method": "per pose: TOSCA_r copy (frame fitted by scale + translation ICP), every hi-res \
                   vertex -> nearest TOSCA_r sample (A.vts) -> its mirror sample (A.sym.vts) -> \
                   closest point on the hi-res surface",
        "files": "<name>.mirror: σ(v) on the full-resolution mesh; <name>.sym.loc: σ(v) located \
                  on the simplified mesh; pair (A, B) symmetric truth = symloc_B[orig_A[a]]",
        "meshes_with_truth": sigmas.iter().filter(|s| s.is_some()).count(),
        "meshes_without_truth": missing,
        "frame_fit_mean_distance_before_mean": mean(&frame_before),
        "frame_fit_mean_distance_after_mean": mean(&frame_after),
        "frame_fit_scale_range": [
            scales.iter().copied().fold(f64::INFINITY, f64::min),
            scales.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        ],
        "involution_error_mean": mean(&field("/involution_error/mean")),
        "mirror_distance_mean": mean(&field("/mirror_distance/mean")),
        "accuracy_note": "mean Euclidean distance / √area, at each pose's TOSCA_r samples, between \
                          the hi-res self-map and the TOSCA_r .sym.vts truth: own pose = the \
                          self-map built from that pose; other poses = built from another pose of \
                          the class and carried by vertex ids (a cross-validation)",
        "accuracy_own_pose_mean": mean(&all_own),
        "accuracy_other_poses_mean": mean(&all_other),
        "accuracy_per_class": per_class
            .iter()
            .map(|(c, (o, x))| (c.clone(), serde_json::json!({
                "own_pose": mean(o),
                "other_poses": if x.is_empty() { None } else { Some(mean(x)) },
            })))
            .collect::<serde_json::Map<_, _>>(),
    });
    eprintln!(
        "TOSCA: self-map accuracy vs TOSCA_r .sym.vts: own pose {:.4}, other poses {:.4} √area \
         (mean); {} meshes without symmetric truth: {}",
        mean(&all_own),
        mean(&all_other),
        missing.len(),
        missing.join(", ")
    );
    Ok((sigmas, reports, summary))
}

/// SCAPE: one self-map of the SCAPE vertex ids from the SMPL fits of SHREC'19 (see the module
/// docs), carried to every SCAPE mesh.
pub(super) fn scape_self_maps(
    data: &Path,
    meshes: &[(String, String, PathBuf)],
    full: &[TriMesh],
) -> Result<SelfMaps> {
    let root = data.join("SHREC19");
    let n = meshes.len();
    let template_path = root.join("off").join("44.off");
    if !root.join("names.tsv").exists() || !template_path.exists() {
        return Ok(no_self_maps(
            "SCAPE",
            n,
            format!(
                "SHREC19 (names.tsv, off/44.off) not found in {}",
                data.display()
            ),
        ));
    }
    // the SMPL template's mirror
    let template = meshio::read_mesh(&template_path)?;
    let tunit = template.total_area().sqrt();
    let c = template.centroid();
    let tm = mirror::fit_mirror_plane(
        template.positions(),
        mirror::MirrorPlane {
            normal: [1.0, 0.0, 0.0],
            offset: c[0],
        },
        10,
    )?;
    eprintln!(
        "SCAPE: SMPL template mirror plane n = {:?}, offset {:.6}: mean reflection-to-vertex \
         distance {:.5} √area, involution exact on {:.1} % of vertices, mean error {:.5} √area",
        tm.plane.normal,
        tm.plane.offset,
        tm.mean_reflection_distance / tunit,
        100.0 * tm.involution_exact,
        tm.involution_mean / tunit
    );
    // the SHREC'19 copies of SCAPE meshes and their SMPL fits
    let names = std::fs::read_to_string(root.join("names.tsv"))?;
    let mut fits: Vec<(String, usize, Vec<u32>)> = Vec::new();
    let mut checks = Vec::new();
    for line in names.lines() {
        let mut t = line.split('\t');
        let (Some(id), Some(name)) = (t.next(), t.next()) else {
            continue;
        };
        let (id, name) = (id.trim(), name.trim());
        let Some(j) = meshes.iter().position(|m| m.0 == name) else {
            continue;
        };
        let sh = meshio::read_mesh(root.join("off").join(format!("{id}.off")))?;
        if sh.n_vertices() != full[j].n_vertices() {
            checks.push(
                serde_json::json!({"id": id, "name": name, "same_vertices": false,
                "reason": "vertex counts differ"}),
            );
            continue;
        }
        // same vertices in the same order up to a similarity: every edge's length ratio equal
        let ratios: Vec<f64> = full[j]
            .topology()
            .edges()
            .iter()
            .map(|&[a, b]| sh.edge_length(a, b) / full[j].edge_length(a, b).max(f64::MIN_POSITIVE))
            .collect();
        // (SHREC'19 coordinates are rounded to 1e-6: compare absolute length deviations)
        let rmean = mean(&ratios);
        let sh_unit = sh.total_area().sqrt();
        let spread = full[j]
            .topology()
            .edges()
            .iter()
            .map(|&[a, b]| (sh.edge_length(a, b) - rmean * full[j].edge_length(a, b)).abs())
            .fold(0.0, f64::max)
            / sh_unit;
        let same = spread < 1e-4;
        checks.push(
            serde_json::json!({"id": id, "name": name, "same_vertices": same,
            "edge_length_ratio": rmean, "edge_length_max_deviation_over_sqrt_area": spread}),
        );
        eprintln!(
            "SCAPE: SHREC19 {id} = {name}: edge-length ratio {rmean:.6}, largest edge-length \
             deviation {spread:.2e} √area ({})",
            if same {
                "same vertices"
            } else {
                "different, not used"
            }
        );
        if !same {
            continue;
        }
        let smpl = meshio::gt::read_vts(
            root.join("smpl").join(format!("{id}.smpl.vts")),
            sh.n_vertices(),
        )?;
        if smpl.len() != template.n_vertices() {
            bail!(
                "SHREC19 smpl/{id}.smpl.vts has {} lines for a template of {} vertices",
                smpl.len(),
                template.n_vertices()
            );
        }
        fits.push((format!("{id} ({name})"), j, smpl));
    }
    if fits.is_empty() {
        return Ok(no_self_maps(
            "SCAPE",
            n,
            "no SHREC19 copy of a SCAPE mesh".into(),
        ));
    }
    // every fit's self-map of the SCAPE ids, evaluated on the reference mesh
    let r = fits[0].1;
    let rmesh = &full[r];
    let rloc = SurfaceLocator::new(rmesh);
    let unit = rmesh.total_area().sqrt();
    let xr = rmesh.positions();
    let mut fit_maps: Vec<Vec<SurfacePoint>> = Vec::new();
    for (_, _, smpl) in &fits {
        let sm = SampledMirror::new(
            (0..smpl.len()).map(|k| (xr[smpl[k] as usize], xr[smpl[tm.map[k] as usize] as usize])),
        )?;
        fit_maps.push(mirror::dense_self_map(rmesh, &rloc, |p| sm.image(p))?);
    }
    let tol = 0.05 * unit;
    let sigma_r = (0..rmesh.n_vertices())
        .map(|v| {
            let cands: Vec<[f64; 3]> = fit_maps
                .iter()
                .map(|m| rmesh.point_position(&m[v]))
                .collect();
            let c = mirror::consensus(&cands, tol).context("no candidates")?;
            rloc.closest(c).map(|q| q.0).context("mesh has no faces")
        })
        .collect::<Result<Vec<SurfacePoint>>>()?;
    let mut fit_reports = Vec::new();
    for (k, (label, _, _)) in fits.iter().enumerate() {
        let d: Vec<f64> = (0..rmesh.n_vertices())
            .map(|v| {
                vec3::dist(
                    rmesh.point_position(&fit_maps[k][v]),
                    rmesh.point_position(&sigma_r[v]),
                )
            })
            .collect();
        let mut vs_others = serde_json::Map::new();
        for (l, (other, _, _)) in fits.iter().enumerate() {
            if l != k {
                let e: Vec<f64> = (0..rmesh.n_vertices())
                    .map(|v| {
                        vec3::dist(
                            rmesh.point_position(&fit_maps[k][v]),
                            rmesh.point_position(&fit_maps[l][v]),
                        )
                    })
                    .collect();
                vs_others.insert(other.clone(), serde_json::json!(Stats::of(&e, unit)));
            }
        }
        let inv = Stats::of(&mirror::involution_errors(rmesh, &fit_maps[k]), unit);
        eprintln!(
            "SCAPE: self-map from SHREC19 {label}: involution error mean {:.4}, distance to the \
             average {:.4} √area",
            inv.mean,
            Stats::of(&d, unit).mean
        );
        fit_reports.push(serde_json::json!({
            "fit": label,
            "involution_error": inv,
            "distance_to_average": Stats::of(&d, unit),
            "distance_to_other_fits": vs_others,
        }));
    }
    let inv_r = Stats::of(&mirror::involution_errors(rmesh, &sigma_r), unit);
    let dist_r = Stats::of(&mirror::mirror_distances(rmesh, &sigma_r), unit);
    eprintln!(
        "SCAPE: averaged self-map on {}: involution error mean {:.4} (p95 {:.4}), |σ(x) − x| mean {:.3} √area",
        meshes[r].0, inv_r.mean, inv_r.p95, dist_r.mean
    );
    // carried to every SCAPE mesh by vertex ids
    let mut sigmas = Vec::with_capacity(n);
    let mut reports = Vec::with_capacity(n);
    for (b, mesh) in full.iter().enumerate() {
        let loc = SurfaceLocator::new(mesh);
        let ub = mesh.total_area().sqrt();
        let sigma = if b == r {
            sigma_r.clone()
        } else {
            sigma_r
                .iter()
                .map(|p| {
                    let x = meshio::gt::same_id_position(p, rmesh.faces(), mesh.positions())?;
                    loc.closest(x).map(|q| q.0).context("mesh has no faces")
                })
                .collect::<Result<Vec<SurfacePoint>>>()?
        };
        reports.push(serde_json::json!({
            "available": true,
            "source": format!("the SCAPE self-map of {} carried by vertex ids", meshes[r].0),
            "involution_error": Stats::of(&mirror::involution_errors(mesh, &sigma), ub),
            "mirror_distance": Stats::of(&mirror::mirror_distances(mesh, &sigma), ub),
        }));
        sigmas.push(Some(sigma));
    }
    let field = |k: &str| -> Vec<f64> {
        reports
            .iter()
            .filter_map(|r| r.pointer(k).and_then(|v| v.as_f64()))
            .collect()
    };
    let summary = serde_json::json!({
        "available": true,
        "method": "SMPL template (SHREC19 44) mirror: plane fitted from x = const, template vertex \
                   -> vertex nearest its reflection; per SHREC19 copy of a SCAPE mesh, SCAPE vertex \
                   -> nearest template sample (smpl.vts, on the reference mesh) -> its mirror \
                   sample; the fits averaged (mirror::consensus, tolerance 0.05 √area) and located \
                   on the reference mesh; carried to every SCAPE mesh by vertex ids and located \
                   on its full-resolution surface",
        "files": "<name>.mirror: σ(v) on the full-resolution mesh; <name>.sym.loc: σ(v) located \
                  on the simplified mesh; pair (A, B) symmetric truth = symloc_B[orig_A[a]]",
        "reference_mesh": meshes[r].0,
        "template": {
            "vertices": template.n_vertices(),
            "plane_normal": tm.plane.normal,
            "plane_offset": tm.plane.offset,
            "mean_reflection_to_vertex_distance": tm.mean_reflection_distance / tunit,
            "involution_exact_share": tm.involution_exact,
            "involution_error_mean": tm.involution_mean / tunit,
        },
        "shrec19_copies": checks,
        "fits": fit_reports,
        "reference_involution_error": inv_r,
        "reference_mirror_distance": dist_r,
        "involution_error_mean": mean(&field("/involution_error/mean")),
        "mirror_distance_mean": mean(&field("/mirror_distance/mean")),
    });
    Ok((sigmas, reports, summary))
}
