//! The matchers the benchmarks run, behind one name each.

use std::collections::BTreeMap;
use std::time::Instant;

use meshio::{SurfacePoint, TriMesh};

/// Every method name the benchmarks know, in table order. `spatial` is the spatial map's
/// sub-vertex map and `spatial_vtx` its vertex map (one run gives both); both start from
/// ZoomOut, whose time they include.
pub const ALL: &[&str] = &[
    "fm",
    "fm_icp",
    "idpc",
    "cpd",
    "zoomout",
    "spatial",
    "spatial_vtx",
];

/// A method's output on one pair.
pub struct Run {
    /// Predicted target point of every source vertex.
    pub points: Vec<SurfacePoint>,
    /// The vertex map, when the method gives one.
    pub vertex_map: Option<Vec<u32>>,
    /// Seconds per stage.
    pub seconds: BTreeMap<String, f64>,
}

struct FmapRun {
    c: faer::Mat<f64>,
    map: Vec<u32>,
    seconds: BTreeMap<String, f64>,
}

/// Runs `methods` on one pair, sharing the eigenbases and descriptors between them (and
/// ZoomOut between `zoomout` and the spatial map). Failures are per method (as messages).
pub fn run_all(
    src: &TriMesh,
    tgt: &TriMesh,
    methods: &[String],
) -> Vec<(String, Result<Run, String>)> {
    let opts = fmap::PipelineOptions::default();
    let prep = (|| -> Result<_, String> {
        let (s, e1, d1) =
            fmap::PreparedShape::new(src, &opts).map_err(|e| format!("source: {e}"))?;
        let (t, e2, d2) =
            fmap::PreparedShape::new(tgt, &opts).map_err(|e| format!("target: {e}"))?;
        Ok((s, t, e1 + e2, d1 + d2))
    })();
    let (s, t, eig, descr) = match prep {
        Ok(p) => p,
        Err(e) => {
            return methods
                .iter()
                .map(|m| (m.clone(), Err(e.clone())))
                .collect();
        }
    };
    let mut zoomout: Option<Result<FmapRun, String>> = None;
    let mut spatial: Option<Result<(Run, Run), String>> = None;
    let mut out = Vec::new();
    for name in methods {
        let r = match name.as_str() {
            "spatial" | "spatial_vtx" => {
                if spatial.is_none() {
                    let zo = zoomout.get_or_insert_with(|| {
                        run_fmap(fmap::Method::ZoomOut, &s, &t, eig, descr, &opts)
                    });
                    spatial = Some(match zo {
                        Ok(zo) => run_spatial(&s, &t, zo),
                        Err(e) => Err(format!("zoomout (initialization): {e}")),
                    });
                }
                match spatial.as_ref().expect("just set") {
                    Ok((sub, vtx)) => Ok(if name == "spatial" {
                        clone_run(sub)
                    } else {
                        clone_run(vtx)
                    }),
                    Err(e) => Err(e.clone()),
                }
            }
            other => match fmap::Method::from_name(other) {
                None => Err(format!("unknown method {other}")),
                Some(fmap::Method::ZoomOut) => {
                    let zo = zoomout.get_or_insert_with(|| {
                        run_fmap(fmap::Method::ZoomOut, &s, &t, eig, descr, &opts)
                    });
                    zo.as_ref().map(as_run).map_err(|e| e.clone())
                }
                Some(m) => run_fmap(m, &s, &t, eig, descr, &opts)
                    .as_ref()
                    .map(as_run)
                    .map_err(|e| e.clone()),
            },
        };
        out.push((name.clone(), r));
    }
    out
}

fn clone_run(r: &Run) -> Run {
    Run {
        points: r.points.clone(),
        vertex_map: r.vertex_map.clone(),
        seconds: r.seconds.clone(),
    }
}

fn as_run(r: &FmapRun) -> Run {
    Run {
        points: r.map.iter().map(|&v| SurfacePoint::Vertex(v)).collect(),
        vertex_map: Some(r.map.clone()),
        seconds: r.seconds.clone(),
    }
}

fn run_fmap(
    method: fmap::Method,
    s: &fmap::PreparedShape,
    t: &fmap::PreparedShape,
    eig: f64,
    descr: f64,
    opts: &fmap::PipelineOptions,
) -> Result<FmapRun, String> {
    let t0 = Instant::now();
    let (fm, map, _matches, tm, _) =
        fmap::match_prepared(s, t, method, opts).map_err(|e| e.to_string())?;
    let wall = t0.elapsed().as_secs_f64();
    let mut seconds = BTreeMap::new();
    seconds.insert("eigen".to_string(), eig);
    seconds.insert("descriptors".to_string(), descr);
    seconds.insert("matching".to_string(), tm.matching);
    seconds.insert("fm_solve".to_string(), tm.fm_solve);
    seconds.insert("p2p".to_string(), tm.p2p);
    seconds.insert("refine".to_string(), tm.refine);
    let staged = tm.matching + tm.fm_solve + tm.p2p + tm.refine;
    if wall > staged {
        seconds.insert("other".to_string(), wall - staged);
    }
    Ok(FmapRun {
        c: fm.c,
        map,
        seconds,
    })
}

/// The spatial map from ZoomOut's functional and point maps; returns the sub-vertex run and the
/// vertex-map run.
fn run_spatial(
    s: &fmap::PreparedShape,
    t: &fmap::PreparedShape,
    zo: &FmapRun,
) -> Result<(Run, Run), String> {
    let t0 = Instant::now();
    let init = coupling::Initialization {
        source_basis: s.basis.vectors.as_ref(),
        target_basis: t.basis.vectors.as_ref(),
        fmap: zo.c.as_ref(),
        point_map: &zo.map,
        inverse_map: None,
        source_descriptors: s.descriptors.as_ref(),
        target_descriptors: t.descriptors.as_ref(),
    };
    let sm = coupling::spatial_map(
        &s.mesh,
        &t.mesh,
        &init,
        &coupling::SpatialMapOptions::default(),
        None,
    )
    .map_err(|e| e.to_string())?;
    let mut seconds = zo.seconds.clone();
    seconds.insert("spatial".to_string(), t0.elapsed().as_secs_f64());
    let sub = Run {
        points: sm.sub_vertex_map.clone(),
        vertex_map: Some(sm.vertex_map.clone()),
        seconds: seconds.clone(),
    };
    let vtx = Run {
        points: sm
            .vertex_map
            .iter()
            .map(|&v| SurfacePoint::Vertex(v))
            .collect(),
        vertex_map: Some(sm.vertex_map),
        seconds,
    };
    Ok((sub, vtx))
}
