//! `spatialmaps view SRC TGT --map FILE --out pair.html [ground truth]`: a map to look at.
//!
//! Writes one self-contained HTML file (no network: the meshes are inlined as base64 typed
//! arrays, the renderer is a z-buffered rasterizer in plain JavaScript on a 2-D canvas, so no
//! GPU is needed) with both meshes side by side in linked views. The target is coloured by position; every
//! source vertex takes the colour of its image on the target (the vertex, or the barycentric
//! blend of a sub-vertex point's face), so a good map shows the same smooth colouring on both.
//! With ground truth, a second mode colours the source by the normalized geodesic error of its
//! image (as `spatialmaps eval` measures it). Drag to rotate, wheel to zoom, double-click to
//! reset; `#error` in the address opens the error mode.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use meshio::{SurfacePoint, TriMesh};

use crate::eval_cmd::{TruthFiles, read_map};

/// The page, with `/*DATA*/` standing for the JSON of the pair.
const TEMPLATE: &str = include_str!("view.html");

/// Normalized error drawn in the darkest colour of the error map (and above).
const ERROR_SCALE_MAX: f64 = 0.1;

/// Arguments of `view`.
#[derive(clap::Args)]
pub struct Args {
    /// Source mesh.
    src: PathBuf,
    /// Target mesh.
    tgt: PathBuf,
    /// The map: a vertex list (line i = target vertex of source vertex i) or, with the
    /// extension `.bary`, lines `face w0 w1 w2` (the sub-vertex map of `match`).
    #[arg(long)]
    map: PathBuf,
    /// Indices in the map file are 1-based (default 0-based).
    #[arg(long)]
    map_one_based: bool,
    /// Where to write the page.
    #[arg(long)]
    out: PathBuf,
    /// Ground truth for the error colours: same vertex ids.
    #[arg(long, group = "truth")]
    gt_identity: bool,
    /// Ground truth: template files A.vts B.vts (1-based).
    #[arg(long, num_args = 2, value_names = ["A_VTS", "B_VTS"], group = "truth")]
    gt_vts: Option<Vec<PathBuf>>,
    /// Ground truth: a vertex list, line v = target vertex of source vertex v.
    #[arg(long, group = "truth")]
    gt_map: Option<PathBuf>,
    /// Ground truth: barycentric lines `face w0 w1 w2` per source vertex.
    #[arg(long, group = "truth")]
    gt_bary: Option<PathBuf>,
    /// Indices in --gt-map / --gt-bary are 0-based (default 1-based, as the SHREC files).
    #[arg(long)]
    gt_zero_based: bool,
    /// Which coordinate axis points up on the screen at the start.
    #[arg(long, value_enum, default_value_t = Up::Y)]
    up: Up,
    /// Page title (default: the two file names).
    #[arg(long)]
    title: Option<String>,
}

/// The up axis of the initial view.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Up {
    /// +x up.
    X,
    /// +y up (FAUST, SCAPE, SHREC'19).
    Y,
    /// +z up (TOSCA).
    Z,
}

/// Standard base64 (RFC 4648, with padding).
pub fn base64(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for c in bytes.chunks(3) {
        let b = [c[0], *c.get(1).unwrap_or(&0), *c.get(2).unwrap_or(&0)];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for k in 0..4 {
            if k <= c.len() {
                s.push(A[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                s.push('=');
            }
        }
    }
    s
}

/// The colour of every source vertex: the target colour at its image (barycentric blend for a
/// face point).
pub fn pulled_colors(map: &[SurfacePoint], tgt: &TriMesh, tgt_colors: &[[u8; 3]]) -> Vec<[u8; 3]> {
    map.iter()
        .map(|p| match *p {
            SurfacePoint::Vertex(v) => tgt_colors[v as usize],
            SurfacePoint::Face { face, bary } => {
                let t = tgt.faces()[face as usize];
                [0, 1, 2].map(|c| {
                    let x: f64 = (0..3)
                        .map(|k| bary[k] * f64::from(tgt_colors[t[k] as usize][c]))
                        .sum();
                    x.round().clamp(0.0, 255.0) as u8
                })
            }
        })
        .collect()
}

/// The colour of a vertex with no error to show (no ground-truth point within
/// [`FILL_RINGS`] rings): grey.
pub const NO_ERROR_COLOR: [u8; 3] = [150, 150, 150];

/// Per-vertex colours of an error field: [`error_color`] of `error / max`, [`NO_ERROR_COLOR`]
/// where there is none. O(n).
pub fn error_colors(errors: &Errors, max: f64) -> Vec<[u8; 3]> {
    errors
        .per_vertex
        .iter()
        .map(|e| match e {
            Some(e) => error_color(e / max),
            None => NO_ERROR_COLOR,
        })
        .collect()
}

/// A sequential colour map (yellow → orange → dark red) at `t` in [0, 1].
pub fn error_color(t: f64) -> [u8; 3] {
    const STOPS: [[f64; 3]; 5] = [
        [255.0, 255.0, 204.0],
        [254.0, 217.0, 118.0],
        [253.0, 141.0, 60.0],
        [227.0, 26.0, 28.0],
        [128.0, 0.0, 38.0],
    ];
    let t = if t.is_nan() { 1.0 } else { t.clamp(0.0, 1.0) } * 4.0;
    let i = (t.floor() as usize).min(3);
    let f = t - i as f64;
    [0, 1, 2].map(|c| (STOPS[i][c] * (1.0 - f) + STOPS[i + 1][c] * f).round() as u8)
}

/// The errors of a map against ground truth, as `spatialmaps eval` computes them.
pub struct Errors {
    /// Per source vertex, the mean normalized error of the ground-truth points on it; a vertex
    /// without one takes the mean of its neighbours' (grown ring by ring, up to
    /// [`FILL_RINGS`] rings), so that sparse ground truth (5000 `.vts` points) is shown as a
    /// continuous field. `None` farther away.
    pub per_vertex: Vec<Option<f64>>,
    /// The mean over the ground-truth points (`eval`'s `mean`).
    pub mean: f64,
    /// Number of ground-truth points.
    pub points: usize,
}

/// Rings over which the error of the ground-truth points is spread to vertices without one.
pub const FILL_RINGS: usize = 8;

/// Fills the `None` entries with the mean of their known neighbours, one ring per round.
fn fill_from_neighbours(mesh: &TriMesh, values: &mut [Option<f64>], rounds: usize) {
    let topo = mesh.topology();
    for _ in 0..rounds {
        let mut next: Vec<(usize, f64)> = Vec::new();
        for (v, x) in values.iter().enumerate() {
            if x.is_some() {
                continue;
            }
            let known: Vec<f64> = topo
                .neighbors(v)
                .iter()
                .filter_map(|&u| values[u as usize])
                .collect();
            if !known.is_empty() {
                next.push((v, known.iter().sum::<f64>() / known.len() as f64));
            }
        }
        if next.is_empty() {
            break;
        }
        for (v, x) in next {
            values[v] = Some(x);
        }
    }
}

/// The errors of `map` against `truth` on `ev`'s target: [`eval::Evaluator::errors`] at every ground-truth point,
/// put on the source vertex of the point (its nearest vertex for a face point).
pub fn vertex_errors(
    src: &TriMesh,
    ev: &eval::Evaluator<'_>,
    map: &[SurfacePoint],
    truth: &meshio::Correspondence,
) -> Result<Errors> {
    let pred = eval::predictions(map, truth, src.faces())?;
    let e = ev.errors(&pred, &truth.target)?;
    let mut sum = vec![0.0; src.n_vertices()];
    let mut count = vec![0usize; src.n_vertices()];
    for (s, &e) in truth.source.iter().zip(&e) {
        let v = s.nearest_vertex(src.faces()) as usize;
        sum[v] += e;
        count[v] += 1;
    }
    let mut per_vertex: Vec<Option<f64>> = sum
        .iter()
        .zip(&count)
        .map(|(&s, &c)| (c > 0).then(|| s / c as f64))
        .collect();
    fill_from_neighbours(src, &mut per_vertex, FILL_RINGS);
    Ok(Errors {
        per_vertex,
        mean: eval::Summary::new(&e).mean,
        points: e.len(),
    })
}

fn f32_b64(m: &TriMesh) -> String {
    let mut b = Vec::with_capacity(12 * m.n_vertices());
    for p in m.positions() {
        for x in p {
            b.extend_from_slice(&(*x as f32).to_le_bytes());
        }
    }
    base64(&b)
}

fn tri_b64(m: &TriMesh) -> String {
    let mut b = Vec::with_capacity(12 * m.n_faces());
    for t in m.faces() {
        for v in t {
            b.extend_from_slice(&v.to_le_bytes());
        }
    }
    base64(&b)
}

fn rgb_b64(c: &[[u8; 3]]) -> String {
    base64(&c.iter().flatten().copied().collect::<Vec<u8>>())
}

/// Everything the page shows, as the JSON object the template reads.
pub struct Page<'a> {
    /// Source mesh.
    pub src: &'a TriMesh,
    /// Target mesh.
    pub tgt: &'a TriMesh,
    /// Source and target names.
    pub names: [String; 2],
    /// The map, one target point per source vertex.
    pub map: &'a [SurfacePoint],
    /// The errors, when ground truth was given.
    pub errors: Option<Errors>,
    /// Initial up axis.
    pub up: Up,
    /// Title.
    pub title: String,
}

impl Page<'_> {
    /// The page as HTML.
    pub fn html(&self) -> String {
        let tgt_colors = crate::match_cmd::position_colors(self.tgt);
        let src_colors = pulled_colors(self.map, self.tgt, &tgt_colors);
        let mut data = serde_json::json!({
            "title": self.title,
            "names": self.names,
            "up": match self.up { Up::X => 0, Up::Y => 1, Up::Z => 2 },
            "errorMax": ERROR_SCALE_MAX,
            "meshes": [
                {"n": self.src.n_vertices(), "m": self.src.n_faces(), "pos": f32_b64(self.src),
                 "tri": tri_b64(self.src), "col": rgb_b64(&src_colors)},
                {"n": self.tgt.n_vertices(), "m": self.tgt.n_faces(), "pos": f32_b64(self.tgt),
                 "tri": tri_b64(self.tgt), "col": rgb_b64(&tgt_colors)},
            ],
        });
        if let Some(errors) = &self.errors {
            let ecol = error_colors(errors, ERROR_SCALE_MAX);
            data["error"] = serde_json::json!({
                "col": rgb_b64(&ecol),
                "mean": errors.mean,
                "points": errors.points,
            });
        }
        // `</` cannot end the script element early: JSON strings escape it
        let json = data.to_string().replace("</", "<\\/");
        TEMPLATE
            .replace("/*TITLE*/", &html_escape(&self.title))
            .replace("/*DATA*/", &json)
    }
}

fn html_escape(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '&' => o.push_str("&amp;"),
            '"' => o.push_str("&quot;"),
            c => o.push(c),
        }
    }
    o
}

fn stem(p: &Path) -> String {
    p.file_stem()
        .unwrap_or_default()
        .to_string_lossy()
        .into_owned()
}

/// Runs `view`.
pub fn run(a: Args, quiet: bool) -> Result<()> {
    let src = meshio::read_mesh(&a.src)?;
    let tgt = meshio::read_mesh(&a.tgt)?;
    let map = read_map(&a.map, a.map_one_based, src.n_vertices(), &tgt)?;
    let truth = TruthFiles {
        identity: a.gt_identity,
        vts: a.gt_vts.as_deref(),
        map: a.gt_map.as_deref(),
        bary: a.gt_bary.as_deref(),
        zero_based: a.gt_zero_based,
        sym: None,
    };
    let errors = if truth.given() {
        let (direct, _) = truth.read(&src, &tgt)?;
        Some(vertex_errors(
            &src,
            &eval::Evaluator::new(&tgt),
            &map,
            &direct,
        )?)
    } else {
        None
    };
    let names = [stem(&a.src), stem(&a.tgt)];
    let title = a
        .title
        .clone()
        .unwrap_or_else(|| format!("{} → {}", names[0], names[1]));
    let page = Page {
        src: &src,
        tgt: &tgt,
        names,
        map: &map,
        errors,
        up: a.up,
        title,
    };
    let html = page.html();
    meshio::write_atomic(&a.out, html.as_bytes()).with_context(|| a.out.display().to_string())?;
    if !quiet {
        let mut msg = format!(
            "wrote {} ({:.1} MB): open it in a browser",
            a.out.display(),
            html.len() as f64 / 1e6
        );
        if let Some(e) = &page.errors {
            let _ = write!(
                msg,
                "; mean error {:.4} over {} points (#error shows it)",
                e.mean, e.points
            );
        }
        eprintln!("{msg}");
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_the_rfc_4648_examples() {
        for (plain, enc) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(plain.as_bytes()), enc);
        }
    }

    #[test]
    fn error_colors_run_from_light_to_dark() {
        let lum = |c: [u8; 3]| 0.3 * c[0] as f64 + 0.59 * c[1] as f64 + 0.11 * c[2] as f64;
        let mut last = f64::INFINITY;
        for i in 0..=20 {
            let l = lum(error_color(i as f64 / 20.0));
            assert!(l < last, "{i}");
            last = l;
        }
        assert_eq!(error_color(-1.0), error_color(0.0));
        assert_eq!(error_color(7.0), error_color(1.0));
    }

    #[test]
    fn identity_map_pulls_back_the_target_colours_exactly() {
        let m = meshio::primitives::icosphere(1);
        let c = crate::match_cmd::position_colors(&m);
        let map: Vec<SurfacePoint> = (0..m.n_vertices() as u32)
            .map(SurfacePoint::Vertex)
            .collect();
        assert_eq!(pulled_colors(&map, &m, &c), c);
        // a face point at a corner takes that corner's colour
        let t = m.faces()[0];
        let p = [SurfacePoint::Face {
            face: 0,
            bary: [0.0, 1.0, 0.0],
        }];
        assert_eq!(pulled_colors(&p, &m, &c), vec![c[t[1] as usize]]);
    }

    #[test]
    fn errors_spread_to_vertices_without_ground_truth_ring_by_ring() {
        let m = meshio::primitives::icosphere(2);
        let mut values = vec![None; m.n_vertices()];
        values[0] = Some(1.0);
        fill_from_neighbours(&m, &mut values, 1);
        let ring: Vec<usize> = m
            .topology()
            .neighbors(0)
            .iter()
            .map(|&v| v as usize)
            .collect();
        for v in 0..m.n_vertices() {
            let expected = (v == 0 || ring.contains(&v)).then_some(1.0);
            assert_eq!(values[v], expected, "vertex {v}");
        }
        fill_from_neighbours(&m, &mut values, 100);
        assert!(values.iter().all(|x| *x == Some(1.0)));
    }

    #[test]
    fn page_is_self_contained() {
        let m = meshio::primitives::icosphere(1);
        let map: Vec<SurfacePoint> = (0..m.n_vertices() as u32)
            .map(SurfacePoint::Vertex)
            .collect();
        let page = Page {
            src: &m,
            tgt: &m,
            names: ["a</script>".into(), "b".into()],
            map: &map,
            errors: Some(Errors {
                per_vertex: vec![Some(0.0); m.n_vertices()],
                mean: 0.0,
                points: m.n_vertices(),
            }),
            up: Up::Y,
            title: "<t>".into(),
        };
        let html = page.html();
        assert!(!html.contains("/*DATA*/"));
        assert_eq!(
            html.matches("</script>").count(),
            1,
            "the name cannot end the script"
        );
        for needle in ["http://", "https://", "src=", "import ", "@import", "url("] {
            assert!(!html.contains(needle), "{needle}");
        }
    }
}
