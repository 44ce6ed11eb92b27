//! The matchers the benchmarks run, behind one name each.

use std::collections::BTreeMap;

use meshio::{SurfacePoint, TriMesh};

/// Every method name the benchmarks know, in table order. `spatial` is the spatial map's
/// sub-vertex map, `spatial_vtx` its (arg-max) vertex map and `spatial_1to1` its one-to-one
/// vertex map (`coupling::SpatialMap::matched_vertex_map`); one run gives all three, starting
/// from ZoomOut, whose time they include.
pub const ALL: &[&str] = &[
    "fm",
    "fm_icp",
    "idpc",
    "cpd",
    "zoomout",
    "spatial",
    "spatial_vtx",
    "spatial_1to1",
];

/// A method's output on one pair.
pub struct Run {
    /// Predicted target point of every source vertex.
    pub points: Vec<SurfacePoint>,
    /// The vertex map, when the method gives one.
    pub vertex_map: Option<Vec<u32>>,
    /// Seconds per stage.
    pub seconds: BTreeMap<String, f64>,
    /// The pair's descriptor disagreement under the method's vertex map
    /// ([`fmap::descriptor_disagreement`]; `zoomout` only) or, for the spatial rows, under
    /// the ZoomOut map their start chose its guide from (when it chose pair by pair).
    pub descriptor_disagreement: Option<f64>,
    /// The descriptor weight the spatial rows' start used, when it chose pair by pair.
    pub descriptor_weight: Option<f64>,
    /// The adaptive reverse search's decision on the run's ZoomOut, when its rule was checked.
    pub reverse_search: Option<pipeline::ReverseChoice>,
}

/// Runs `methods` on one pair with `opts` through [`pipeline::run_methods`]: the eigenbases and
/// descriptors are computed once, the IDPC solve once for `idpc`, `fm_icp` and `cpd`, ZoomOut
/// once for `zoomout` and the spatial map (`spatial` and `spatial_vtx` are one run). Failures
/// are per method (as messages).
pub fn run_all(
    src: &TriMesh,
    tgt: &TriMesh,
    methods: &[String],
    opts: &pipeline::Options,
) -> Vec<(String, Result<Run, String>)> {
    let method_of = |name: &str| match name {
        "spatial_vtx" | "spatial_1to1" => Some(pipeline::Method::Spatial),
        n => pipeline::Method::ALL.into_iter().find(|m| m.name() == n),
    };
    let mut wanted: Vec<pipeline::Method> = Vec::new();
    for m in methods.iter().filter_map(|n| method_of(n)) {
        if !wanted.contains(&m) {
            wanted.push(m);
        }
    }
    let prep = opts.for_methods(&wanted, src.n_vertices().min(tgt.n_vertices()));
    let pair = match pipeline::PreparedPair::new(src, tgt, &prep.fmap) {
        Ok(p) => p,
        Err(e) => {
            return methods
                .iter()
                .map(|m| (m.clone(), Err(e.to_string())))
                .collect();
        }
    };
    let runs = pipeline::run_methods(&pair.source, &pair.target, &wanted, opts);
    methods
        .iter()
        .map(|name| {
            let r = match method_of(name) {
                None => Err(format!("unknown method {name}")),
                Some(m) => match &runs.iter().find(|(k, _)| *k == m).expect("requested").1 {
                    Err(e) => Err(e.to_string()),
                    Ok(run) => Ok(as_run(run, name, &pair)),
                },
            };
            (name.clone(), r)
        })
        .collect()
}

/// The benchmark's record of a pipeline run under the bench name `name`: the predicted points
/// (the vertex map's vertices for `spatial_vtx`, the one-to-one map's for `spatial_1to1`) and
/// the seconds per stage (the pair's eigenbases and descriptors included).
fn as_run(r: &pipeline::MethodRun, name: &str, pair: &pipeline::PreparedPair) -> Run {
    let tm = &r.timings;
    let mut seconds = BTreeMap::new();
    seconds.insert("eigen".to_string(), pair.eigen_seconds);
    seconds.insert("descriptors".to_string(), pair.descriptor_seconds);
    seconds.insert("matching".to_string(), tm.matching);
    seconds.insert("fm_solve".to_string(), tm.fm_solve);
    seconds.insert("p2p".to_string(), tm.p2p);
    seconds.insert("refine".to_string(), tm.refine);
    if r.other_seconds > 0.0 {
        seconds.insert("other".to_string(), r.other_seconds);
    }
    if let Some(s) = r.spatial_seconds {
        seconds.insert("spatial".to_string(), s);
    }
    let matched = r.spatial.as_ref().map(|s| &s.matched_vertex_map);
    let vmap = match (name, matched) {
        ("spatial_1to1", Some(m)) => m,
        _ => &r.vertex_map,
    };
    let vertices = || vmap.iter().map(|&v| SurfacePoint::Vertex(v)).collect();
    Run {
        points: match name {
            "spatial_vtx" | "spatial_1to1" => vertices(),
            _ => r.points.clone(),
        },
        vertex_map: Some(vmap.clone()),
        seconds,
        descriptor_weight: r.descriptor_guide.as_ref().map(|g| g.weight),
        reverse_search: r.reverse_search.clone(),
        descriptor_disagreement: match (&r.descriptor_guide, name) {
            (Some(g), _) => Some(g.disagreement),
            (None, "zoomout") => {
                pipeline::descriptor_disagreement(&pair.source, &pair.target, &r.vertex_map).ok()
            }
            _ => None,
        },
    }
}
