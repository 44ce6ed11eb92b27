//! Geodesic lateration of a sub-vertex map (development tool):
//!
//! ```text
//! cargo run --release -p spatialmaps-coupling --example laterate -- SRC TGT MAP.bary OUT.bary [OPTIONS_JSON]
//! ```
//! `MAP.bary`: lines `face w0 w1 w2` (0-based faces), one per source vertex, as `match` writes.

use anyhow::{Context, bail};
use coupling::{LaterationOptions, laterate};
use meshio::gt::{Base, read_bary_map, write_bary_map};

fn main() -> anyhow::Result<()> {
    let a: Vec<String> = std::env::args().collect();
    if a.len() < 5 {
        bail!("usage: laterate SRC TGT MAP.bary OUT.bary [OPTIONS_JSON]");
    }
    let src = meshio::read_mesh(&a[1])?;
    let tgt = meshio::read_mesh(&a[2])?;
    let mut map = read_bary_map(&a[3], Base::Zero, src.n_vertices(), tgt.n_faces())?;
    // diagnostic: GT_VTS="A.vts B.vts" starts from the ground truth where it is known
    if let Ok(g) = std::env::var("GT_VTS") {
        let mut it = g.split_whitespace();
        let (pa, pb) = (it.next().context("GT_VTS")?, it.next().context("GT_VTS")?);
        let va = meshio::gt::read_vts(pa, src.n_vertices())?;
        let vb = meshio::gt::read_vts(pb, tgt.n_vertices())?;
        for (&x, &y) in va.iter().zip(&vb) {
            map.target[x as usize] = meshio::SurfacePoint::Vertex(y);
        }
    }
    let opts: LaterationOptions = match a.get(5) {
        Some(s) => serde_json::from_str(s).context("options")?,
        None => LaterationOptions::default(),
    };
    let t = std::time::Instant::now();
    let (out, rep) = laterate(&src, &tgt, &map.target, &opts)?;
    eprintln!(
        "{:.2} s, moves {:?}, residuals {:?}",
        t.elapsed().as_secs_f64(),
        rep.mean_move,
        rep.residual
    );
    let topo = tgt.topology();
    write_bary_map(&a[4], &out, tgt.faces(), |v| {
        topo.vertex_faces(v as usize).first().copied()
    })?;
    Ok(())
}
