//! What the fuzzer checks of each input: every reader of its format, and the report and repair
//! of what they read, for consistency.

use super::*;

pub(super) fn report_json(r: &MeshReport) -> serde_json::Value {
    // through JSON: NaN areas compare equal (both null)
    serde_json::to_value(r).unwrap_or_default()
}

pub(super) fn check_mesh(m: &TriMesh, what: &str) -> Outcome {
    let n = m.n_vertices();
    if m.positions().iter().flatten().any(|c| !c.is_finite()) {
        return Err(format!("{what}: non-finite coordinate in a validated mesh"));
    }
    if m.faces().iter().flatten().any(|&v| v as usize >= n) {
        return Err(format!("{what}: index out of range in a validated mesh"));
    }
    Ok(true)
}

pub(super) fn strictly_increasing_below(v: &[u32], n: usize) -> bool {
    v.windows(2).all(|w| w[0] < w[1]) && v.last().is_none_or(|&x| (x as usize) < n)
}

pub(super) fn r_has_duplicates(m: &TriMesh) -> bool {
    MeshReport::of(m).duplicate_vertices.count > 0
}

pub(super) fn check_repair(m: &TriMesh, opts: &RepairOptions) -> Outcome {
    let Ok(rep) = repair(m, opts) else {
        return Ok(true);
    };
    check_mesh(&rep.mesh, "repair")?;
    if rep.mesh.n_vertices() != rep.vertex_map.len() || rep.mesh.n_faces() != rep.face_map.len() {
        return Err("repair: index maps do not match the repaired mesh".into());
    }
    if !strictly_increasing_below(&rep.vertex_map, m.n_vertices())
        || !strictly_increasing_below(&rep.face_map, m.n_faces())
    {
        return Err("repair: index maps are not increasing into the input".into());
    }
    for (f, &of) in rep.face_map.iter().enumerate() {
        // the same corners, or (welding) corners at the same positions
        let new = rep.mesh.faces()[f].map(|v| rep.mesh.positions()[v as usize]);
        let old = m.faces()[of as usize].map(|v| m.positions()[v as usize]);
        if new != old {
            return Err(format!("repair: face {f} is not input face {of}"));
        }
        let ids = rep.mesh.faces()[f].map(|v| rep.vertex_map[v as usize]);
        if !opts.weld_duplicate_vertices && ids != m.faces()[of as usize] {
            return Err(format!(
                "repair: face {f} has other corners than input face {of}"
            ));
        }
    }
    if opts.weld_duplicate_vertices && r_has_duplicates(&rep.mesh) {
        return Err("repair left duplicate vertices after welding".into());
    }
    let r = MeshReport::of(&rep.mesh);
    if opts.drop_duplicate_faces && r.duplicate_faces.count > 0 {
        return Err("repair left duplicate faces".into());
    }
    if opts.drop_unreferenced_vertices && r.unreferenced_vertices.count > 0 {
        return Err("repair left unreferenced vertices".into());
    }
    if opts.drop_degenerate_faces && r.degenerate_faces.count > 0 && r.bbox_diagonal.is_finite() {
        return Err("repair left degenerate faces".into());
    }
    if opts.keep_largest_component && r.components > 1 {
        return Err("keep_largest_component left several components".into());
    }
    Ok(true)
}

pub(super) fn exercise_mesh(input: &[u8], format: Format) -> Outcome {
    let path = Path::new(match format {
        Format::Off => "fuzz.off",
        Format::Ply => "fuzz.ply",
        Format::Obj => "fuzz.obj",
    });
    let raw: RawMesh = match meshio::read_raw_bytes(input, format, path) {
        Ok(r) => r,
        Err(e) => {
            let msg = e.to_string();
            if !msg.contains("fuzz.") {
                return Err(format!("error message without the file name: {msg}"));
            }
            return Ok(false);
        }
    };
    if raw.vertex_lines.len() != raw.positions.len() || raw.face_lines.len() != raw.faces.len() {
        return Err("raw mesh: line lists do not match the records".into());
    }
    let r = MeshReport::of_raw(&raw);
    if r.vertices != raw.positions.len() || (r.vertices > 0 && r.faces != raw.faces.len()) {
        return Err("report of raw: counts differ from the file".into());
    }
    let bad = r.non_finite_vertices.count + r.out_of_range_faces.count;
    match raw.clone().into_mesh() {
        Ok(m) => {
            if bad > 0 {
                return Err("into_mesh accepted what the report calls invalid".into());
            }
            check_mesh(&m, "into_mesh")?;
            let mut r2 = MeshReport::of(&m);
            r2.polygons_triangulated = raw.polygons_triangulated;
            if report_json(&r2) != report_json(&r) {
                return Err("MeshReport::of(mesh) differs from MeshReport::of_raw(raw)".into());
            }
            let _ = r.problems();
            let _ = m.boundary_loops();
            check_repair(&m, &RepairOptions::default())?;
            check_repair(
                &m,
                &RepairOptions {
                    keep_largest_component: true,
                    ..RepairOptions::default()
                },
            )?;
            check_repair(
                &m,
                &RepairOptions {
                    weld_duplicate_vertices: true,
                    keep_largest_component: true,
                    ..RepairOptions::default()
                },
            )?;
            Ok(true)
        }
        Err(_) if bad > 0 || raw.positions.is_empty() => Ok(true),
        Err(e) => Err(format!(
            "into_mesh refused a mesh the report calls valid: {e}"
        )),
    }
}

pub(super) fn exercise_vts(input: &[u8]) -> Outcome {
    let mut any = false;
    for base in [Base::Zero, Base::One] {
        for n in [0usize, 12, 1 << 20] {
            if let Ok(v) = gt::parse_vertex_list(input, Path::new("fuzz.vts"), base, n) {
                if v.iter().any(|&x| x as usize >= n) {
                    return Err(format!("vertex list accepted an index ≥ {n}"));
                }
                any = true;
            }
        }
    }
    Ok(any)
}

pub(super) fn exercise_bary(input: &[u8]) -> Outcome {
    let mut any = false;
    for base in [Base::Zero, Base::One] {
        for nf in [0usize, 20, 1 << 20] {
            if let Ok(pts) = gt::parse_bary_points(input, Path::new("fuzz.bary"), base, nf) {
                for p in &pts {
                    p.check(usize::MAX, nf)
                        .map_err(|e| format!("bary reader accepted a bad point: {e}"))?;
                    if let SurfacePoint::Face { bary, .. } = p
                        && (bary.iter().sum::<f64>() - 1.0).abs() > 1e-12
                    {
                        return Err("bary weights not renormalised".into());
                    }
                }
                any = true;
            }
        }
    }
    Ok(any)
}

pub(super) fn exercise(target: Target, input: &[u8]) -> Outcome {
    Ok(match target {
        Target::Off => exercise_mesh(input, Format::Off)?,
        Target::Ply => exercise_mesh(input, Format::Ply)?,
        Target::Obj => exercise_mesh(input, Format::Obj)?,
        Target::Vts => exercise_vts(input)?,
        Target::Bary => exercise_bary(input)?,
        Target::Raw | Target::All => {
            let mut any = false;
            for f in [Format::Off, Format::Ply, Format::Obj] {
                any |= exercise_mesh(input, f)?;
            }
            any |= exercise_vts(input)?;
            any |= exercise_bary(input)?;
            any
        }
    })
}

// ---------------------------------------------------------------------------------------------
// Driver
