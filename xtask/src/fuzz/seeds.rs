//! The fuzzer's seed meshes and hand encoders: a seeded generator, polygon meshes, the
//! seed set written by meshio's writers, and OFF / OBJ / PLY encoders of what they never write.

use super::*;

/// SplitMix64: tiny, fast, good enough for mutation choices.
pub(super) struct Rng(u64);

impl Rng {
    pub(super) fn new(seed: u64, target: Target, case: u64) -> Rng {
        let mut r = Rng(seed ^ target.id().wrapping_mul(0xA076_1D64_78BD_642F));
        r.0 ^= case.wrapping_mul(0xE703_7ED1_A0B4_28DB);
        r.next();
        r
    }
    pub(super) fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in `0..n` (`n > 0`).
    pub(super) fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
    pub(super) fn chance(&mut self, p: f64) -> bool {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64 <= p
    }
    pub(super) fn pick<'a, T>(&mut self, v: &'a [T]) -> &'a T {
        &v[self.below(v.len())]
    }
}

// ---------------------------------------------------------------------------------------------
// Seeds

/// A polygon mesh with unchecked indices and coordinates: what the encoders write.
#[derive(Clone, Debug)]
pub(super) struct Poly {
    pub(super) positions: Vec<[f64; 3]>,
    pub(super) faces: Vec<Vec<i64>>,
}

impl Poly {
    pub(super) fn of(m: &TriMesh) -> Poly {
        Poly {
            positions: m.positions().to_vec(),
            faces: m
                .faces()
                .iter()
                .map(|t| t.iter().map(|&v| v as i64).collect())
                .collect(),
        }
    }
}

/// The seed inputs, built once.
pub struct Seeds {
    pub(super) meshes: Vec<Poly>,
    /// Files written by meshio's writers, per mesh format.
    pub(super) off: Vec<Vec<u8>>,
    pub(super) obj: Vec<Vec<u8>>,
    pub(super) ply: Vec<Vec<u8>>,
    pub(super) vts: Vec<Vec<u8>>,
    pub(super) bary: Vec<Vec<u8>>,
}

pub(super) fn seed_meshes() -> Vec<TriMesh> {
    let sphere = primitives::icosphere(0);
    let grid = primitives::grid(3, 3, 1.0);
    let two =
        primitives::disjoint_union(&[&primitives::icosphere(0), &primitives::grid(1, 1, 2.0)]);
    // three triangles on one edge (non-manifold edge), and a pinched vertex
    let fan = TriMesh::new(
        vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.5, 1.0, 0.0],
            [0.5, -1.0, 0.0],
            [0.5, 0.0, 1.0],
            [2.0, 1.0, 0.0],
            [2.0, -1.0, 0.0],
        ],
        vec![[0, 1, 2], [1, 0, 3], [0, 1, 4], [1, 5, 6]],
    )
    .expect("valid");
    // a degenerate (collinear) face, a repeated corner, a duplicate face, an unreferenced vertex
    let dirty = TriMesh::new(
        vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [2.0, 0.0, 0.0],
            [9.0, 9.0, 9.0],
        ],
        vec![[0, 1, 2], [2, 1, 0], [0, 1, 3], [0, 0, 2]],
    )
    .expect("valid");
    vec![sphere, grid, two, fan, dirty]
}

impl Seeds {
    /// Writes the seed meshes and maps with meshio's writers into `dir` and reads them back.
    ///
    /// # Errors
    /// I/O errors.
    pub fn new(dir: &Path) -> Result<Seeds> {
        std::fs::create_dir_all(dir).with_context(|| dir.display().to_string())?;
        let mut s = Seeds {
            meshes: Vec::new(),
            off: Vec::new(),
            obj: Vec::new(),
            ply: Vec::new(),
            vts: Vec::new(),
            bary: Vec::new(),
        };
        for (i, m) in seed_meshes().iter().enumerate() {
            let p = |ext: &str| dir.join(format!("seed{i}.{ext}"));
            meshio::write_mesh(m, p("off"))?;
            meshio::write_mesh(m, p("obj"))?;
            meshio::write_ply(m, None, PlyEncoding::Ascii, p("a.ply"))?;
            meshio::write_ply(m, None, PlyEncoding::BinaryLittleEndian, p("b.ply"))?;
            let read = |q: PathBuf| std::fs::read(&q).with_context(|| q.display().to_string());
            s.off.push(read(p("off"))?);
            s.obj.push(read(p("obj"))?);
            s.ply.push(read(p("a.ply"))?);
            s.ply.push(read(p("b.ply"))?);
            let map: Vec<u32> = (0..m.n_vertices() as u32).rev().collect();
            gt::write_vertex_map(p("txt"), &map)?;
            s.vts.push(read(p("txt"))?);
            let topo = m.topology();
            let pts: Vec<SurfacePoint> = (0..m.n_faces() as u32)
                .map(|f| SurfacePoint::Face {
                    face: f,
                    bary: [0.25, 0.25, 0.5],
                })
                .chain((0..m.n_vertices() as u32).map(SurfacePoint::Vertex))
                .filter(|p| match p {
                    SurfacePoint::Vertex(v) => !topo.vertex_faces(*v as usize).is_empty(),
                    _ => true,
                })
                .collect();
            gt::write_bary_map(p("bary"), &pts, m.faces(), |v| {
                topo.vertex_faces(v as usize).first().copied()
            })?;
            s.bary.push(read(p("bary"))?);
            s.meshes.push(Poly::of(m));
        }
        s.vts
            .push(b"# one-based\n1\n2\n3\n\n12 # last\n7\r\n".to_vec());
        s.bary
            .push(b"0 1 0 0\n1 0.5 0.5 0\n# c\n2 0.2 0.3 0.5   \n19 0 0 1\r\n".to_vec());
        Ok(s)
    }
}

// ---------------------------------------------------------------------------------------------
// Encoders

pub(super) fn fmt_coord(x: f64, rng: &mut Rng) -> String {
    match rng.below(4) {
        0 => format!("{x}"),
        1 => format!("{x:e}"),
        2 => format!("{x:.3}"),
        _ => format!("{x:?}"),
    }
}

pub(super) fn encode_off(p: &Poly, rng: &mut Rng) -> Vec<u8> {
    let mut s = String::new();
    let colours = rng.chance(0.2);
    let kw = if colours {
        "COFF"
    } else {
        *rng.pick(&["OFF", "OFF", "NOFF", "STOFF"])
    };
    if rng.chance(0.2) {
        s.push_str("# generated\n");
    }
    if rng.chance(0.3) {
        s.push_str(&format!("{kw} {} {} 0\n", p.positions.len(), p.faces.len()));
    } else {
        s.push_str(&format!(
            "{kw}\n{} {} {}\n",
            p.positions.len(),
            p.faces.len(),
            rng.below(3) * 7
        ));
    }
    for x in &p.positions {
        s.push_str(&format!(
            "{} {} {}",
            fmt_coord(x[0], rng),
            fmt_coord(x[1], rng),
            fmt_coord(x[2], rng)
        ));
        if colours || kw == "NOFF" {
            s.push_str(" 0.5 0.5 0.5");
        }
        if colours {
            s.push_str(" 1");
        }
        s.push('\n');
        if rng.chance(0.02) {
            s.push_str("  # comment\n\n");
        }
    }
    for f in &p.faces {
        s.push_str(&f.len().to_string());
        for v in f {
            s.push_str(&format!(" {v}"));
        }
        if rng.chance(0.05) {
            s.push_str(" 255 0 0");
        }
        s.push_str(if rng.chance(0.05) { "\r\n" } else { "\n" });
    }
    s.into_bytes()
}

pub(super) fn encode_obj(p: &Poly, rng: &mut Rng) -> Vec<u8> {
    let mut s = String::new();
    if rng.chance(0.3) {
        s.push_str("# obj\nmtllib a.mtl\no thing\n");
    }
    for x in &p.positions {
        s.push_str(&format!(
            "v {} {} {}\n",
            fmt_coord(x[0], rng),
            fmt_coord(x[1], rng),
            fmt_coord(x[2], rng)
        ));
        if rng.chance(0.05) {
            s.push_str("vn 0 0 1\nvt 0.5 0.5\n");
        }
    }
    let n = p.positions.len() as i64;
    let style = rng.below(4);
    for f in &p.faces {
        s.push('f');
        for &v in f {
            let idx = if style == 3 && (0..n).contains(&v) {
                v.wrapping_sub(n) // relative
            } else {
                v.wrapping_add(1) // mutated indices may be i64::MAX
            };
            match style {
                1 => s.push_str(&format!(" {idx}/{idx}")),
                2 => s.push_str(&format!(" {idx}//{idx}")),
                _ => s.push_str(&format!(" {idx}")),
            }
        }
        s.push('\n');
        if rng.chance(0.02) {
            s.push_str("g group\ns off\nusemtl m\n");
        }
    }
    s.into_bytes()
}

/// PLY with a random encoding, coordinate type and index type; `extra` elements sometimes.
pub(super) fn encode_ply(p: &Poly, rng: &mut Rng) -> Vec<u8> {
    let enc = *rng.pick(&["ascii", "binary_little_endian", "binary_big_endian"]);
    let coord = *rng.pick(&["float", "double"]);
    let (count_t, index_t) = *rng.pick(&[
        ("uchar", "int"),
        ("uchar", "uint"),
        ("uint8", "int32"),
        ("ushort", "short"),
        ("int", "int"),
        ("uchar", "ushort"),
    ]);
    let colours = rng.chance(0.2);
    let extra = rng.chance(0.2);
    let index_name = if rng.chance(0.2) {
        "vertex_index"
    } else {
        "vertex_indices"
    };
    let mut h = format!("ply\nformat {enc} 1.0\ncomment fuzz seed\n");
    h.push_str(&format!("element vertex {}\n", p.positions.len()));
    for a in ["x", "y", "z"] {
        h.push_str(&format!("property {coord} {a}\n"));
    }
    if colours {
        h.push_str("property uchar red\nproperty uchar green\nproperty uchar blue\n");
    }
    h.push_str(&format!("element face {}\n", p.faces.len()));
    h.push_str(&format!("property list {count_t} {index_t} {index_name}\n"));
    if extra {
        h.push_str("element edge 1\nproperty int vertex1\nproperty int vertex2\n");
    }
    h.push_str("end_header\n");
    let mut out = h.into_bytes();
    let be = enc == "binary_big_endian";
    let put = |out: &mut Vec<u8>, ty: &str, v: f64| {
        macro_rules! w {
            ($t:ty) => {{
                let x = v as $t;
                out.extend_from_slice(&if be { x.to_be_bytes() } else { x.to_le_bytes() });
            }};
        }
        match ty {
            "float" => w!(f32),
            "double" => w!(f64),
            "uchar" | "uint8" => w!(u8),
            "ushort" => w!(u16),
            "short" => w!(i16),
            "int" | "int32" => w!(i32),
            "uint" => w!(u32),
            _ => {}
        }
    };
    if enc == "ascii" {
        let mut s = String::new();
        for x in &p.positions {
            s.push_str(&format!(
                "{} {} {}",
                fmt_coord(x[0], rng),
                fmt_coord(x[1], rng),
                fmt_coord(x[2], rng)
            ));
            if colours {
                s.push_str(" 10 20 30");
            }
            s.push('\n');
        }
        for f in &p.faces {
            s.push_str(&f.len().to_string());
            for v in f {
                s.push_str(&format!(" {v}"));
            }
            s.push('\n');
        }
        if extra {
            s.push_str("0 1\n");
        }
        out.extend_from_slice(s.as_bytes());
    } else {
        for x in &p.positions {
            for &c in x {
                put(&mut out, coord, c);
            }
            if colours {
                for c in [10.0, 20.0, 30.0] {
                    put(&mut out, "uchar", c);
                }
            }
        }
        for f in &p.faces {
            put(&mut out, count_t, f.len() as f64);
            for &v in f {
                put(&mut out, index_t, v as f64);
            }
        }
        if extra {
            put(&mut out, "int", 0.0);
            put(&mut out, "int", 1.0);
        }
    }
    out
}

// ---------------------------------------------------------------------------------------------
// Mutators
