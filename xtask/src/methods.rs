//! The matchers the benchmarks run, behind one name each.

use std::collections::BTreeMap;
use std::time::Instant;

use meshio::{SurfacePoint, TriMesh};

/// Every method name the benchmarks know, in table order.
pub const ALL: &[&str] = &["fm", "fm_icp", "idpc", "cpd", "zoomout"];

/// A method's output on one pair.
pub struct Run {
    /// Predicted target point of every source vertex.
    pub points: Vec<SurfacePoint>,
    /// The vertex map, when the method gives one.
    pub vertex_map: Option<Vec<u32>>,
    /// Seconds per stage.
    pub seconds: BTreeMap<String, f64>,
}

/// Runs `methods` on one pair, sharing the eigenbases and descriptors between them. Failures are
/// per method (as messages), so one failing method does not lose the others.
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
    methods
        .iter()
        .map(|name| {
            let r = match &prep {
                Err(e) => Err(e.clone()),
                Ok((s, t, eig, descr)) => run_one(name, s, t, *eig, *descr, &opts),
            };
            (name.clone(), r)
        })
        .collect()
}

fn run_one(
    name: &str,
    s: &fmap::PreparedShape,
    t: &fmap::PreparedShape,
    eig: f64,
    descr: f64,
    opts: &fmap::PipelineOptions,
) -> Result<Run, String> {
    let method = fmap::Method::from_name(name).ok_or_else(|| format!("unknown method {name}"))?;
    let t0 = Instant::now();
    let (_, map, _matches, tm, _) =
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
    Ok(Run {
        points: map.iter().map(|&v| SurfacePoint::Vertex(v)).collect(),
        vertex_map: Some(map),
        seconds,
    })
}
