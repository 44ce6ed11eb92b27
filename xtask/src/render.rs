//! `cargo xtask render A.ply B.ply … --out picture.png`: a small z-buffer rasterizer for looking
//! at coloured meshes (the PLYs of `spatialmaps match --export`) side by side, without any
//! graphics stack. Orthographic view along the axis in which the first mesh is thinnest,
//! per-vertex colours interpolated over each triangle, Lambert shading with a head light.

use std::path::PathBuf;

use anyhow::{Context, Result};
use meshio::{TriMesh, vec3};

/// Arguments of `render`.
#[derive(clap::Args)]
pub struct Args {
    /// Coloured PLY files (drawn left to right).
    #[arg(required = true)]
    meshes: Vec<PathBuf>,
    /// Output PNG.
    #[arg(long)]
    out: PathBuf,
    /// Height of the picture in pixels (each mesh gets a square panel).
    #[arg(long, default_value_t = 600)]
    size: usize,
    /// Rotate the view about the vertical axis by this many degrees.
    #[arg(long, default_value_t = 0.0)]
    yaw: f64,
}

fn read_colored(path: &std::path::Path) -> Result<(TriMesh, Vec<[f64; 3]>)> {
    let mesh = meshio::read_mesh(path)?;
    let colors = read_ply_colors(path, mesh.n_vertices())
        .unwrap_or_else(|| vec![[0.8; 3]; mesh.n_vertices()]);
    Ok((mesh, colors))
}

/// Vertex colours of a PLY file, through ply-rs-bw's generic element reader.
fn read_ply_colors(path: &std::path::Path, n: usize) -> Option<Vec<[f64; 3]>> {
    use ply_rs_bw::parser::Parser;
    use ply_rs_bw::ply::{DefaultElement, Property};
    let mut f = std::io::BufReader::new(std::fs::File::open(path).ok()?);
    let ply = Parser::<DefaultElement>::new().read_ply(&mut f).ok()?;
    let verts = ply.payload.get("vertex")?;
    if verts.len() != n {
        return None;
    }
    verts
        .iter()
        .map(|e| {
            let ch = |k: &str| match e.get(k) {
                Some(Property::UChar(v)) => Some(*v as f64 / 255.0),
                _ => None,
            };
            Some([ch("red")?, ch("green")?, ch("blue")?])
        })
        .collect()
}

/// Runs `render`.
pub fn run(a: Args) -> Result<()> {
    let items: Vec<(TriMesh, Vec<[f64; 3]>)> = a
        .meshes
        .iter()
        .map(|p| read_colored(p).with_context(|| p.display().to_string()))
        .collect::<Result<_>>()?;
    let h = a.size;
    let w = h * items.len();
    let mut img = vec![[255u8; 3]; w * h];
    // view frame: looking along the first mesh's thinnest bounding-box axis, with a yaw
    let bb = items[0].0.bounding_box();
    let ext = [0, 1, 2].map(|k| bb.max[k] - bb.min[k]);
    let view_axis = (0..3)
        .min_by(|&x, &y| ext[x].total_cmp(&ext[y]))
        .unwrap_or(2);
    let up_axis = (0..3)
        .filter(|&k| k != view_axis)
        .max_by(|&x, &y| ext[x].total_cmp(&ext[y]))
        .unwrap_or(1);
    let mut dir = [0.0; 3];
    dir[view_axis] = 1.0;
    let mut up = [0.0; 3];
    up[up_axis] = 1.0;
    let yaw = a.yaw.to_radians();
    let right0 = vec3::cross(up, dir);
    let right = vec3::add(vec3::scale(right0, yaw.cos()), vec3::scale(dir, yaw.sin()));
    let dir = vec3::cross(right, up);
    for (panel, (mesh, colors)) in items.iter().enumerate() {
        let c = mesh.centroid();
        let proj: Vec<[f64; 3]> = mesh
            .positions()
            .iter()
            .map(|p| {
                let q = vec3::sub(*p, c);
                [vec3::dot(q, right), vec3::dot(q, up), vec3::dot(q, dir)]
            })
            .collect();
        let r = proj
            .iter()
            .map(|p| p[0].abs().max(p[1].abs()))
            .fold(0.0, f64::max)
            .max(f64::MIN_POSITIVE);
        let scale = 0.45 * h as f64 / r;
        let to_px = |p: [f64; 3]| {
            [
                panel as f64 * h as f64 + 0.5 * h as f64 + p[0] * scale,
                0.5 * h as f64 - p[1] * scale,
                p[2],
            ]
        };
        let mut zbuf = vec![f64::INFINITY; h * h];
        for (f, t) in mesh.faces().iter().enumerate() {
            let n = mesh.face_normal(f);
            let shade = 0.25 + 0.75 * vec3::dot(n, dir).abs();
            let v = t.map(|i| to_px(proj[i as usize]));
            let (xmin, xmax) = (
                v.iter()
                    .map(|p| p[0])
                    .fold(f64::INFINITY, f64::min)
                    .floor()
                    .max(panel as f64 * h as f64),
                v.iter()
                    .map(|p| p[0])
                    .fold(f64::NEG_INFINITY, f64::max)
                    .ceil()
                    .min(((panel + 1) * h) as f64 - 1.0),
            );
            let (ymin, ymax) = (
                v.iter()
                    .map(|p| p[1])
                    .fold(f64::INFINITY, f64::min)
                    .floor()
                    .max(0.0),
                v.iter()
                    .map(|p| p[1])
                    .fold(f64::NEG_INFINITY, f64::max)
                    .ceil()
                    .min(h as f64 - 1.0),
            );
            let area = (v[1][0] - v[0][0]) * (v[2][1] - v[0][1])
                - (v[2][0] - v[0][0]) * (v[1][1] - v[0][1]);
            if area.abs() < 1e-12 {
                continue;
            }
            let mut y = ymin;
            while y <= ymax {
                let mut x = xmin;
                while x <= xmax {
                    let (px, py) = (x + 0.5, y + 0.5);
                    let w0 =
                        ((v[1][0] - px) * (v[2][1] - py) - (v[2][0] - px) * (v[1][1] - py)) / area;
                    let w1 =
                        ((v[2][0] - px) * (v[0][1] - py) - (v[0][0] - px) * (v[2][1] - py)) / area;
                    let w2 = 1.0 - w0 - w1;
                    if w0 >= 0.0 && w1 >= 0.0 && w2 >= 0.0 {
                        // the camera looks along −dir: larger projected depth is nearer
                        let z = -(w0 * v[0][2] + w1 * v[1][2] + w2 * v[2][2]);
                        let (ix, iy) = (x as usize, y as usize);
                        let zi = iy * h + (ix - panel * h);
                        if z < zbuf[zi] {
                            zbuf[zi] = z;
                            let col = [0, 1, 2].map(|k| {
                                let c = w0 * colors[t[0] as usize][k]
                                    + w1 * colors[t[1] as usize][k]
                                    + w2 * colors[t[2] as usize][k];
                                (255.0 * (c * shade).clamp(0.0, 1.0)).round() as u8
                            });
                            img[iy * w + ix] = col;
                        }
                    }
                    x += 1.0;
                }
                y += 1.0;
            }
        }
    }
    let file = std::fs::File::create(&a.out).with_context(|| a.out.display().to_string())?;
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), w as u32, h as u32);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    let mut writer = enc.write_header()?;
    let flat: Vec<u8> = img.iter().flatten().copied().collect();
    writer.write_image_data(&flat)?;
    eprintln!("wrote {} ({w}×{h})", a.out.display());
    Ok(())
}
