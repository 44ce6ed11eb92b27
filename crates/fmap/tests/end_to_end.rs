//! End-to-end: ZoomOut on a shared TOSCA_r pair, scored with the project's own geodesics.

use std::path::PathBuf;

use fmap::{Method, PipelineOptions, match_shapes};
use geodesics::FastMarching;
use meshio::SurfacePoint;

#[test]
fn zoomout_on_tosca_cat0_cat2_has_small_mean_geodesic_error() {
    let data = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/TOSCA_r");
    if !data.join("off/cat0.off").exists() {
        println!("SKIPPED: {} not found (shared data absent)", data.display());
        return;
    }
    let src = meshio::read_mesh(data.join("off/cat0.off")).unwrap();
    let tgt = meshio::read_mesh(data.join("off/cat2.off")).unwrap();
    let va = meshio::gt::read_vts(data.join("corres/cat0.vts"), src.n_vertices()).unwrap();
    let vb = meshio::gt::read_vts(data.join("corres/cat2.vts"), tgt.n_vertices()).unwrap();
    let r = match_shapes(&src, &tgt, Method::ZoomOut, &PipelineOptions::default()).unwrap();
    assert_eq!(r.map.len(), src.n_vertices());
    let fm = FastMarching::new(&tgt);
    let sqrt_area = tgt.total_area().sqrt();
    // 200 evenly spaced ground-truth samples
    let n = 200.min(va.len());
    let mut sum = 0.0;
    for s in 0..n {
        let k = s * va.len() / n;
        let d = fm.distances(&[SurfacePoint::Vertex(vb[k])], None).unwrap();
        sum += d[r.map[va[k] as usize] as usize] / sqrt_area;
    }
    let mean = sum / n as f64;
    println!("cat0 -> cat2 ZoomOut mean geodesic error {mean:.4} (fast marching, {n} samples)");
    assert!(mean < 0.08, "mean error {mean}");
}
