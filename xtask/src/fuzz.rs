//! `cargo xtask fuzz`: a structure-aware, seeded mutational fuzzer of every reader, on the
//! stable toolchain.
//!
//! Inputs per format (`off`, `ply`, `obj`, `vts`, `bary`, and `raw` bytes):
//! * **seeds** written by meshio's own writers (OFF, OBJ, PLY ASCII and binary little-endian,
//!   `map.txt`, `map.bary`) from its primitives (a sphere, a grid with boundary, two components,
//!   a non-manifold fan, a mesh with degenerate and duplicate faces), plus hand encoders for what
//!   the writers never produce (one-line OFF headers, comments, COFF colours, polygons, big-endian
//!   and `float`/`uint`/`short` PLY payloads, extra PLY elements, OBJ `v/t/n` and negative
//!   indices, CRLF);
//! * **structure mutations** of a seed mesh before encoding it (random, negative and
//!   out-of-range indices, NaN/∞/huge coordinates, repeated and collapsed corners, duplicate
//!   vertices and faces, non-manifold fans, holes, long polygons, empty meshes), so inputs get past
//!   the parsers into [`MeshReport`] and [`repair`];
//! * **text and byte mutations** on top (token replacement by boundary values, line duplication,
//!   deletion, swaps and splices, truncation, bit flips, inserted bytes, invalid UTF-8, NUL) and
//!   uniformly random bytes for `raw` (given to every reader).
//!
//! Every input goes through every reader of its format and, when read, through
//! [`MeshReport::of_raw`], [`RawMesh::into_mesh`], [`MeshReport::of`] and [`repair`] (default
//! options, `keep_largest_component`, and that with `weld_duplicate_vertices`), and their results are checked for consistency (a
//! validated mesh has in-range indices and finite coordinates, the report of a valid raw mesh
//! equals the report of the mesh, a repaired mesh has no degenerate or duplicate faces or
//! unreferenced vertices and index maps into the input, …). A failure is a panic (caught with
//! [`std::panic::catch_unwind`]), a broken check, an input running longer than `--timeout`
//! (a watchdog thread; the run stops, since a hung thread cannot be killed), or a peak
//! allocation above `--alloc-factor × input bytes + --alloc-slack` (measured by the counting
//! global allocator of [`crate::alloc`]). Failing inputs are written to `--out` and the task
//! exits 1.
//!
//! Deterministic: case `i` of a format is generated from `(--seed, format, i)` alone, so
//! `--replay i` reproduces one input and `--start` resumes a run.

use std::io::Write as _;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering::Relaxed};
use std::sync::{Mutex, mpsc};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use meshio::gt::{self, Base};
use meshio::{
    Format, MeshReport, PlyEncoding, RawMesh, RepairOptions, SurfacePoint, TriMesh, primitives,
    repair,
};

/// Largest input generated, in bytes.
const MAX_INPUT: usize = 256 * 1024;

/// Inputs at least this large enter [`Stats::max_ratio`].
const RATIO_MIN_INPUT: usize = 16 * 1024;

/// What to fuzz.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Target {
    /// ASCII OFF.
    Off,
    /// PLY, ASCII and binary (both byte orders).
    Ply,
    /// Wavefront OBJ.
    Obj,
    /// Vertex lists (`.vts`, SHREC'19 maps, our `map.txt`).
    Vts,
    /// Barycentric maps (`map.bary`, SHREC'16 `baryc_gt`).
    Bary,
    /// Random bytes, given to every reader.
    Raw,
    /// All of the above, one after the other.
    All,
}

impl Target {
    const EACH: [Target; 6] = [
        Target::Off,
        Target::Ply,
        Target::Obj,
        Target::Vts,
        Target::Bary,
        Target::Raw,
    ];

    fn name(self) -> &'static str {
        match self {
            Target::Off => "off",
            Target::Ply => "ply",
            Target::Obj => "obj",
            Target::Vts => "vts",
            Target::Bary => "bary",
            Target::Raw => "raw",
            Target::All => "all",
        }
    }

    fn id(self) -> u64 {
        Target::EACH.iter().position(|&t| t == self).unwrap_or(7) as u64
    }
}

/// Arguments of `cargo xtask fuzz`.
#[derive(clap::Args)]
pub struct Args {
    /// Inputs per format.
    #[arg(long, default_value_t = 100_000)]
    cases: u64,
    /// Stop each format after this many seconds, even if fewer than --cases inputs ran.
    #[arg(long)]
    seconds: Option<f64>,
    /// Which format (all: each in turn).
    #[arg(long, value_enum, default_value_t = Target::All)]
    format: Target,
    /// Seed of the generator (case i of a format depends on this seed, the format and i only).
    #[arg(long, default_value_t = 0x5EED)]
    seed: u64,
    /// First case number (to resume a run or look at a range).
    #[arg(long, default_value_t = 0)]
    start: u64,
    /// Seconds one input may run before it counts as a hang.
    #[arg(long, default_value_t = 2.0)]
    timeout: f64,
    /// Allowed peak allocation per input byte ...
    #[arg(long, default_value_t = 128)]
    alloc_factor: usize,
    /// ... plus this many bytes.
    #[arg(long, default_value_t = 1 << 20)]
    alloc_slack: usize,
    /// Folder for failing inputs (default: results/fuzz in the workspace).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Write case N of --format (not all) to --out, run it alone and print the outcome.
    #[arg(long)]
    replay: Option<u64>,
    /// Also write the summary as JSON.
    #[arg(long)]
    json: Option<PathBuf>,
}

// ---------------------------------------------------------------------------------------------
// Deterministic randomness

/// SplitMix64: tiny, fast, good enough for mutation choices.
struct Rng(u64);

impl Rng {
    fn new(seed: u64, target: Target, case: u64) -> Rng {
        let mut r = Rng(seed ^ target.id().wrapping_mul(0xA076_1D64_78BD_642F));
        r.0 ^= case.wrapping_mul(0xE703_7ED1_A0B4_28DB);
        r.next();
        r
    }
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in `0..n` (`n > 0`).
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
    fn chance(&mut self, p: f64) -> bool {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64 <= p
    }
    fn pick<'a, T>(&mut self, v: &'a [T]) -> &'a T {
        &v[self.below(v.len())]
    }
}

// ---------------------------------------------------------------------------------------------
// Seeds

/// A polygon mesh with unchecked indices and coordinates: what the encoders write.
#[derive(Clone, Debug)]
struct Poly {
    positions: Vec<[f64; 3]>,
    faces: Vec<Vec<i64>>,
}

impl Poly {
    fn of(m: &TriMesh) -> Poly {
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
    meshes: Vec<Poly>,
    /// Files written by meshio's writers, per mesh format.
    off: Vec<Vec<u8>>,
    obj: Vec<Vec<u8>>,
    ply: Vec<Vec<u8>>,
    vts: Vec<Vec<u8>>,
    bary: Vec<Vec<u8>>,
}

fn seed_meshes() -> Vec<TriMesh> {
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

fn fmt_coord(x: f64, rng: &mut Rng) -> String {
    match rng.below(4) {
        0 => format!("{x}"),
        1 => format!("{x:e}"),
        2 => format!("{x:.3}"),
        _ => format!("{x:?}"),
    }
}

fn encode_off(p: &Poly, rng: &mut Rng) -> Vec<u8> {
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

fn encode_obj(p: &Poly, rng: &mut Rng) -> Vec<u8> {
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
fn encode_ply(p: &Poly, rng: &mut Rng) -> Vec<u8> {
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

const TOKENS: &[&str] = &[
    "0",
    "1",
    "-1",
    "2",
    "3",
    "4",
    "7",
    "255",
    "256",
    "65535",
    "65536",
    "2147483647",
    "2147483648",
    "-2147483648",
    "4294967295",
    "4294967296",
    "9223372036854775807",
    "9223372036854775808",
    "-9223372036854775808",
    "18446744073709551616",
    "99999999999999999999999999999",
    "1e308",
    "1e309",
    "-1e309",
    "1.7976931348623157e308",
    "4.9e-324",
    "1e-320",
    "nan",
    "NaN",
    "-nan",
    "inf",
    "-inf",
    "infinity",
    "0.0",
    "-0",
    "+1",
    "0x10",
    "1.5",
    "3.0",
    "1/2/3",
    "//",
    "",
    "#",
    "ply",
    "OFF",
    "COFF",
    "4OFF",
    "BINARY",
    "end_header",
    "element",
    "property",
    "list",
    "uchar",
    "char",
    "int",
    "uint",
    "float",
    "double",
    "float64",
    "vertex",
    "face",
    "vertex_indices",
    "format",
    "ascii",
    "binary_little_endian",
    "binary_big_endian",
    "v",
    "f",
    "vn",
    "\u{feff}",
    "é",
];

/// Token boundaries (maximal runs of non-whitespace bytes) of `b`.
fn tokens(b: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        while i < b.len() && b[i].is_ascii_whitespace() {
            i += 1;
        }
        let s = i;
        while i < b.len() && !b[i].is_ascii_whitespace() {
            i += 1;
        }
        if i > s {
            out.push((s, i));
        }
    }
    out
}

fn lines(b: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut s = 0;
    for (i, &c) in b.iter().enumerate() {
        if c == b'\n' {
            out.push((s, i + 1));
            s = i + 1;
        }
    }
    if s < b.len() {
        out.push((s, b.len()));
    }
    out
}

fn replacement_token(rng: &mut Rng, old: &[u8]) -> Vec<u8> {
    match rng.below(5) {
        0 => {
            // arithmetic on a number
            let s = std::str::from_utf8(old).unwrap_or("0");
            match s.parse::<i64>() {
                Ok(n) => {
                    let d = *rng.pick(&[1i64, -1, 2, -2, 1000, -1000, 1 << 20, 1 << 32]);
                    n.wrapping_add(d).to_string().into_bytes()
                }
                Err(_) => match s.parse::<f64>() {
                    Ok(x) => {
                        format!("{}", x * *rng.pick(&[-1.0, 1e-300, 1e300, 0.0, 2.0])).into_bytes()
                    }
                    Err(_) => TOKENS[rng.below(TOKENS.len())].as_bytes().to_vec(),
                },
            }
        }
        1 => rng.next().to_string().into_bytes(),
        2 => {
            // a long digit run
            let n = 1 + rng.below(400);
            (0..n).map(|k| b'0' + ((k * 7) % 10) as u8).collect()
        }
        _ => TOKENS[rng.below(TOKENS.len())].as_bytes().to_vec(),
    }
}

/// One text-level mutation.
fn mutate_text(b: &mut Vec<u8>, rng: &mut Rng, splice: &[u8]) {
    match rng.below(12) {
        0..=3 => {
            let t = tokens(b);
            if t.is_empty() {
                b.extend_from_slice(TOKENS[rng.below(TOKENS.len())].as_bytes());
                return;
            }
            // headers and counts come first: favour the first tokens
            let i = if rng.chance(0.4) {
                rng.below(t.len().min(12))
            } else {
                rng.below(t.len())
            };
            let (s, e) = t[i];
            let new = replacement_token(rng, &b[s..e]);
            b.splice(s..e, new);
        }
        4 => {
            let l = lines(b);
            if !l.is_empty() {
                let (s, e) = l[rng.below(l.len())];
                let line = b[s..e].to_vec();
                let times = if rng.chance(0.1) {
                    1 + rng.below(2000)
                } else {
                    1
                };
                for _ in 0..times {
                    b.splice(s..s, line.iter().copied());
                    if b.len() > MAX_INPUT {
                        break;
                    }
                }
            }
        }
        5 => {
            let l = lines(b);
            if !l.is_empty() {
                let (s, e) = l[rng.below(l.len())];
                b.drain(s..e);
            }
        }
        6 => {
            let l = lines(b);
            if l.len() >= 2 {
                let (i, j) = (rng.below(l.len()), rng.below(l.len()));
                let (a, c) = (l[i.min(j)], l[i.max(j)]);
                if a != c {
                    let mut out = b[..a.0].to_vec();
                    out.extend_from_slice(&b[c.0..c.1]);
                    out.extend_from_slice(&b[a.1..c.0]);
                    out.extend_from_slice(&b[a.0..a.1]);
                    out.extend_from_slice(&b[c.1..]);
                    *b = out;
                }
            }
        }
        7 => {
            // a line from another seed
            let l = lines(splice);
            if !l.is_empty() {
                let (s, e) = l[rng.below(l.len())];
                let at = lines(b)
                    .get(rng.below(lines(b).len().max(1)))
                    .map_or(0, |x| x.0);
                b.splice(at..at, splice[s..e].iter().copied());
            }
        }
        8 => {
            let n = rng.below(b.len() + 1);
            b.truncate(n);
        }
        9 => {
            let at = rng.below(b.len() + 1);
            let what: &[u8] = rng.pick::<&[u8]>(&[
                b"\n".as_slice(),
                b"\r".as_slice(),
                b"\0".as_slice(),
                b"\xff\xfe".as_slice(),
                b"#".as_slice(),
                b" ".as_slice(),
                b"\t".as_slice(),
                b"\n\n\n".as_slice(),
                b"\xc3".as_slice(),
            ]);
            b.splice(at..at, what.iter().copied());
        }
        _ => mutate_bytes(b, rng),
    }
}

/// One byte-level mutation.
fn mutate_bytes(b: &mut Vec<u8>, rng: &mut Rng) {
    if b.is_empty() {
        b.push(rng.next() as u8);
        return;
    }
    let i = rng.below(b.len());
    match rng.below(6) {
        0 => b[i] ^= 1 << rng.below(8),
        1 => b[i] = rng.next() as u8,
        2 => b.insert(i, rng.next() as u8),
        3 => {
            let e = (i + 1 + rng.below(16)).min(b.len());
            b.drain(i..e);
        }
        4 => {
            // an interesting 32-bit word (counts, indices)
            let w = *rng.pick(&[
                0u32,
                1,
                2,
                3,
                255,
                0xFFFF,
                0x7FFF_FFFF,
                0x8000_0000,
                u32::MAX,
            ]);
            let bytes = if rng.chance(0.5) {
                w.to_le_bytes()
            } else {
                w.to_be_bytes()
            };
            for (k, x) in bytes.iter().enumerate() {
                if i + k < b.len() {
                    b[i + k] = *x;
                }
            }
        }
        _ => {
            // NaN / infinity patterns of f32 and f64
            let pat: &[u8] = rng.pick::<&[u8]>(&[
                [0x7F, 0xC0, 0, 0].as_slice(),
                [0, 0, 0xC0, 0x7F].as_slice(),
                [0x7F, 0xF0, 0, 0, 0, 0, 0, 0].as_slice(),
                [0, 0, 0, 0, 0, 0, 0xF0, 0x7F].as_slice(),
                [0xFF; 8].as_slice(),
            ]);
            for (k, x) in pat.iter().enumerate() {
                if i + k < b.len() {
                    b[i + k] = *x;
                }
            }
        }
    }
}

/// One structure-level mutation of a polygon mesh.
fn mutate_poly(p: &mut Poly, rng: &mut Rng) {
    let n = p.positions.len() as i64;
    let any_index = |rng: &mut Rng| -> i64 {
        match rng.below(10) {
            0 => -1,
            1 => n,
            2 => n + rng.below(5) as i64,
            3 => *rng.pick(&[i32::MAX as i64, u32::MAX as i64, i64::MAX, i64::MIN]),
            _ => rng.below(n.max(1) as usize) as i64,
        }
    };
    match rng.below(14) {
        0 => {
            let f = (0..3).map(|_| any_index(rng)).collect();
            p.faces.push(f);
        }
        1 if !p.positions.is_empty() => {
            let v = rng.below(p.positions.len());
            let k = rng.below(3);
            p.positions[v][k] = *rng.pick(&[
                f64::NAN,
                f64::INFINITY,
                f64::NEG_INFINITY,
                1e308,
                -1e308,
                1e-310,
                0.0,
            ]);
        }
        2 if !p.faces.is_empty() => {
            // collapse a corner (repeated index)
            let f = rng.below(p.faces.len());
            if p.faces[f].len() >= 2 {
                p.faces[f][1] = p.faces[f][0];
            }
        }
        3 if !p.faces.is_empty() => {
            let f = p.faces[rng.below(p.faces.len())].clone();
            let mut g = f.clone();
            if !g.is_empty() {
                g.rotate_left(1);
            }
            p.faces.push(if rng.chance(0.5) { f } else { g });
        }
        4 if !p.positions.is_empty() => {
            // a duplicate vertex, used by some faces instead of the original
            let v = rng.below(p.positions.len());
            p.positions.push(p.positions[v]);
            let new = p.positions.len() as i64 - 1;
            for f in p.faces.iter_mut() {
                if rng.chance(0.5) {
                    for c in f.iter_mut() {
                        if *c == v as i64 {
                            *c = new;
                        }
                    }
                }
            }
        }
        5 if !p.faces.is_empty() => {
            // a hole
            let f = rng.below(p.faces.len());
            let e = (f + 1 + rng.below(4)).min(p.faces.len());
            p.faces.drain(f..e);
        }
        6 if p.positions.len() >= 2 => {
            // a non-manifold fan on an existing edge
            let f = p
                .faces
                .first()
                .filter(|f| f.len() >= 2)
                .cloned()
                .unwrap_or_else(|| vec![0, 1]);
            p.positions.push([0.3, 0.3, 0.9]);
            let new = p.positions.len() as i64 - 1;
            p.faces.push(vec![f[0], f[1], new]);
        }
        7 => {
            // a long polygon
            let k = 3 + rng.below(40);
            let f = (0..k).map(|_| any_index(rng)).collect();
            p.faces.push(f);
        }
        8 if !p.faces.is_empty() => {
            // a face with fewer than three corners
            let f = rng.below(p.faces.len());
            p.faces[f].truncate(rng.below(3));
        }
        9 => p.faces.clear(),
        10 => {
            p.positions.clear();
        }
        11 if !p.positions.is_empty() => {
            // a needle: a vertex moved onto the line of two others
            let f = p.faces.first().cloned().unwrap_or_default();
            if f.len() >= 3 && f.iter().all(|&v| (0..n).contains(&v)) {
                let (a, b) = (p.positions[f[0] as usize], p.positions[f[1] as usize]);
                let t = rng.below(1000) as f64 / 1000.0;
                p.positions[f[2] as usize] = [
                    a[0] + t * (b[0] - a[0]),
                    a[1] + t * (b[1] - a[1]),
                    a[2] + t * (b[2] - a[2]) + 1e-13,
                ];
            }
        }
        12 => {
            // many copies of one face (huge edge valence)
            if let Some(f) = p.faces.first().cloned() {
                for _ in 0..rng.below(300) {
                    p.faces.push(f.clone());
                }
            }
        }
        _ => {
            // random faces everywhere
            for _ in 0..rng.below(20) {
                let f = (0..3)
                    .map(|_| rng.below(n.max(1) as usize) as i64)
                    .collect();
                p.faces.push(f);
            }
        }
    }
}

/// Case `case` of `target`: the input bytes.
fn generate(target: Target, seed: u64, case: u64, seeds: &Seeds) -> Vec<u8> {
    let mut rng = Rng::new(seed, target, case);
    let mut b = match target {
        Target::Raw => {
            let cap = [16, 256, 4096][rng.below(3)];
            let n = rng.below(1 + cap);
            let mut b: Vec<u8> = (0..n).map(|_| rng.next() as u8).collect();
            if rng.chance(0.5) {
                // printable-ish bytes parse further
                for x in b.iter_mut() {
                    *x = b" 0123456789.-e\n#vf/"[(*x as usize) % 19];
                }
            }
            if rng.chance(0.3) {
                let pre: &[u8] = rng.pick::<&[u8]>(&[
                    b"OFF\n".as_slice(),
                    b"ply\nformat ascii 1.0\n".as_slice(),
                    b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n".as_slice(),
                    b"v ".as_slice(),
                ]);
                b.splice(0..0, pre.iter().copied());
            }
            return b;
        }
        Target::Vts => rng.pick(&seeds.vts).clone(),
        Target::Bary => rng.pick(&seeds.bary).clone(),
        Target::Off | Target::Ply | Target::Obj => {
            let written = match target {
                Target::Off => &seeds.off,
                Target::Obj => &seeds.obj,
                _ => &seeds.ply,
            };
            if rng.chance(0.3) {
                rng.pick(written).clone()
            } else {
                let mut p = rng.pick(&seeds.meshes).clone();
                if rng.chance(0.8) {
                    for _ in 0..1 + rng.below(4) {
                        mutate_poly(&mut p, &mut rng);
                    }
                }
                match target {
                    Target::Off => encode_off(&p, &mut rng),
                    Target::Obj => encode_obj(&p, &mut rng),
                    _ => encode_ply(&p, &mut rng),
                }
            }
        }
        Target::All => unreachable!("expanded by the caller"),
    };
    let splice_from = match target {
        Target::Vts => &seeds.vts,
        Target::Bary => &seeds.bary,
        Target::Obj => &seeds.obj,
        Target::Ply => &seeds.ply,
        _ => &seeds.off,
    };
    let splice = rng.pick(splice_from).clone();
    let edits = match rng.below(4) {
        0 => 0,
        1 => 1,
        2 => 1 + rng.below(3),
        _ => 1 + rng.below(8),
    };
    for _ in 0..edits {
        let header_end = b
            .windows(11)
            .position(|w| w == b"end_header\n")
            .map(|i| i + 11);
        match header_end {
            // binary PLY: mutate the header as text or the payload as bytes
            Some(h)
                if target == Target::Ply
                    && b.len() > h
                    && b[h..].iter().any(|&c| c > 127 || c == 0) =>
            {
                if rng.chance(0.5) {
                    let mut head = b[..h].to_vec();
                    mutate_text(&mut head, &mut rng, &splice);
                    b.splice(..h, head);
                } else {
                    mutate_bytes(&mut b, &mut rng);
                }
            }
            _ => mutate_text(&mut b, &mut rng, &splice),
        }
        if b.len() > MAX_INPUT {
            b.truncate(MAX_INPUT);
        }
    }
    b
}

// ---------------------------------------------------------------------------------------------
// What runs on each input

/// Outcome of one input: whether some reader accepted it.
type Outcome = std::result::Result<bool, String>;

fn report_json(r: &MeshReport) -> serde_json::Value {
    // through JSON: NaN areas compare equal (both null)
    serde_json::to_value(r).unwrap_or_default()
}

fn check_mesh(m: &TriMesh, what: &str) -> Outcome {
    let n = m.n_vertices();
    if m.positions().iter().flatten().any(|c| !c.is_finite()) {
        return Err(format!("{what}: non-finite coordinate in a validated mesh"));
    }
    if m.faces().iter().flatten().any(|&v| v as usize >= n) {
        return Err(format!("{what}: index out of range in a validated mesh"));
    }
    Ok(true)
}

fn strictly_increasing_below(v: &[u32], n: usize) -> bool {
    v.windows(2).all(|w| w[0] < w[1]) && v.last().is_none_or(|&x| (x as usize) < n)
}

fn r_has_duplicates(m: &TriMesh) -> bool {
    MeshReport::of(m).duplicate_vertices.count > 0
}

fn check_repair(m: &TriMesh, opts: &RepairOptions) -> Outcome {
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

fn exercise_mesh(input: &[u8], format: Format) -> Outcome {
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

fn exercise_vts(input: &[u8]) -> Outcome {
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

fn exercise_bary(input: &[u8]) -> Outcome {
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

fn exercise(target: Target, input: &[u8]) -> Outcome {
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

/// The case being run, for messages from the allocator: `format << 56 | case`, or `u64::MAX`.
static CURRENT: AtomicU64 = AtomicU64::new(u64::MAX);
/// Nanoseconds since [`EPOCH`] when the current case started (`u64::MAX` when idle).
static STARTED: AtomicU64 = AtomicU64::new(u64::MAX);
static EPOCH: Mutex<Option<Instant>> = Mutex::new(None);
static PANIC_MESSAGE: Mutex<String> = Mutex::new(String::new());

fn now_ns() -> u64 {
    let mut e = EPOCH.lock().unwrap_or_else(|e| e.into_inner());
    e.get_or_insert_with(Instant::now).elapsed().as_nanos() as u64
}

/// "`format` case `n`" of the input being run (for the allocator's messages).
pub fn current_case() -> String {
    let c = CURRENT.load(Relaxed);
    if c == u64::MAX {
        return "none".into();
    }
    let t = Target::EACH
        .get((c >> 56) as usize)
        .map_or("?", |t| t.name());
    format!("{t} #{}", c & ((1 << 56) - 1))
}

/// Counts of one format's run.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct Stats {
    /// Format name.
    pub format: String,
    /// Inputs run.
    pub cases: u64,
    /// Inputs some reader accepted.
    pub accepted: u64,
    /// Inputs every reader refused with an error.
    pub refused: u64,
    /// Failing inputs (panics, broken checks, over-allocation), with their case numbers.
    pub failures: Vec<(u64, String)>,
    /// Seconds of the run.
    pub seconds: f64,
    /// Inputs per second.
    pub per_second: f64,
    /// Total input bytes.
    pub bytes: u64,
    /// Largest input, bytes.
    pub max_input: usize,
    /// Largest peak allocation of one input, bytes.
    pub max_peak: usize,
    /// Largest ratio peak allocation / input bytes (inputs of at least [`RATIO_MIN_INPUT`] bytes;
    /// below, fixed costs such as read buffers dominate).
    pub max_ratio: f64,
    /// The case of `max_ratio`.
    pub max_ratio_case: u64,
    /// Slowest input, seconds.
    pub max_seconds: f64,
}

struct Limits {
    cases: u64,
    start: u64,
    seconds: Option<f64>,
    alloc_factor: usize,
    alloc_slack: usize,
}

fn run_format(target: Target, seed: u64, lim: &Limits, seeds: &Seeds) -> Stats {
    let mut st = Stats {
        format: target.name().into(),
        ..Stats::default()
    };
    let t0 = Instant::now();
    let mut last_print = Instant::now();
    for case in lim.start..lim.start + lim.cases {
        if lim.seconds.is_some_and(|s| t0.elapsed().as_secs_f64() >= s) {
            break;
        }
        let input = generate(target, seed, case, seeds);
        CURRENT.store(target.id() << 56 | case, Relaxed);
        let base = crate::alloc::current();
        crate::alloc::reset_peak();
        let t = Instant::now();
        STARTED.store(now_ns(), Relaxed);
        let r = catch_unwind(AssertUnwindSafe(|| exercise(target, &input)));
        STARTED.store(u64::MAX, Relaxed);
        let secs = t.elapsed().as_secs_f64();
        let peak = crate::alloc::peak().saturating_sub(base);
        st.cases += 1;
        st.bytes += input.len() as u64;
        st.max_input = st.max_input.max(input.len());
        st.max_peak = st.max_peak.max(peak);
        st.max_seconds = st.max_seconds.max(secs);
        if input.len() >= RATIO_MIN_INPUT {
            let ratio = peak as f64 / input.len() as f64;
            if ratio > st.max_ratio {
                st.max_ratio = ratio;
                st.max_ratio_case = case;
            }
        }
        match r {
            Ok(Ok(true)) => st.accepted += 1,
            Ok(Ok(false)) => st.refused += 1,
            Ok(Err(msg)) => st.failures.push((case, msg)),
            Err(_) => {
                let msg =
                    std::mem::take(&mut *PANIC_MESSAGE.lock().unwrap_or_else(|e| e.into_inner()));
                st.failures.push((case, format!("panic: {msg}")));
            }
        }
        let allowed = lim.alloc_factor.saturating_mul(input.len()) + lim.alloc_slack;
        if peak > allowed {
            st.failures.push((
                case,
                format!("allocated {peak} bytes for a {}-byte input", input.len()),
            ));
        }
        if last_print.elapsed() > Duration::from_secs(30) {
            last_print = Instant::now();
            eprintln!(
                "  {}: {} cases, {:.0}/s, {} failing",
                target.name(),
                st.cases,
                st.cases as f64 / t0.elapsed().as_secs_f64(),
                st.failures.len()
            );
        }
    }
    CURRENT.store(u64::MAX, Relaxed);
    st.seconds = t0.elapsed().as_secs_f64();
    st.per_second = st.cases as f64 / st.seconds.max(1e-9);
    st
}

fn save(out: &Path, target: Target, case: u64, input: &[u8]) -> Result<PathBuf> {
    std::fs::create_dir_all(out).with_context(|| out.display().to_string())?;
    let p = out.join(format!("{}-{case}.bin", target.name()));
    std::fs::write(&p, input).with_context(|| p.display().to_string())?;
    Ok(p)
}

/// Runs `cargo xtask fuzz`.
///
/// # Errors
/// Failing inputs (after writing them to `--out`), I/O errors.
pub fn run(a: Args) -> Result<()> {
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../results/fuzz"));
    let seed_dir =
        std::env::temp_dir().join(format!("spatialmaps-fuzz-seeds-{}", std::process::id()));
    let seeds = Seeds::new(&seed_dir)?;
    let _ = std::fs::remove_dir_all(&seed_dir);
    std::panic::set_hook(Box::new(|info| {
        let msg = info
            .payload()
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| info.payload().downcast_ref::<String>().cloned())
            .unwrap_or_default();
        let at = info.location().map(|l| l.to_string()).unwrap_or_default();
        if STARTED.load(Relaxed) == u64::MAX {
            // not inside an input's run: a bug of the fuzzer itself
            eprintln!(
                "fuzz: panic outside an input ({}): {msg} at {at}\n{}",
                current_case(),
                std::backtrace::Backtrace::force_capture()
            );
        }
        *PANIC_MESSAGE.lock().unwrap_or_else(|e| e.into_inner()) = format!("{msg} at {at}");
    }));
    if let Some(case) = a.replay {
        if a.format == Target::All {
            bail!("--replay needs one --format");
        }
        let input = generate(a.format, a.seed, case, &seeds);
        let p = save(&out, a.format, case, &input)?;
        let r = catch_unwind(AssertUnwindSafe(|| exercise(a.format, &input)));
        let msg = PANIC_MESSAGE
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .clone();
        println!("{}: {} bytes: {r:?} {msg}", p.display(), input.len());
        return Ok(());
    }
    let targets: Vec<Target> = match a.format {
        Target::All => Target::EACH.to_vec(),
        t => vec![t],
    };
    let lim = Limits {
        cases: a.cases,
        start: a.start,
        seconds: a.seconds,
        alloc_factor: a.alloc_factor,
        alloc_slack: a.alloc_slack,
    };
    let timeout = Duration::from_secs_f64(a.timeout);
    let seed = a.seed;
    // The worker runs the inputs; this thread is the watchdog.
    let (tx, rx) = mpsc::channel::<Stats>();
    let worker_targets = targets.clone();
    std::thread::Builder::new()
        .name("fuzz-worker".into())
        .spawn(move || {
            for t in worker_targets {
                let st = run_format(t, seed, &lim, &seeds);
                if tx.send(st).is_err() {
                    return;
                }
            }
        })
        .context("starting the worker thread")?;
    let seeds_for_saving = Seeds::new(&seed_dir)?;
    let _ = std::fs::remove_dir_all(&seed_dir);
    let mut all = Vec::new();
    while all.len() < targets.len() {
        match rx.recv_timeout(Duration::from_millis(100)) {
            Ok(st) => {
                eprintln!(
                    "{}: {} inputs in {:.1} s ({:.0}/s), {} accepted, {} failing",
                    st.format,
                    st.cases,
                    st.seconds,
                    st.per_second,
                    st.accepted,
                    st.failures.len()
                );
                all.push(st);
            }
            Err(mpsc::RecvTimeoutError::Timeout) => {
                let s = STARTED.load(Relaxed);
                if s != u64::MAX && now_ns().saturating_sub(s) > timeout.as_nanos() as u64 {
                    let c = CURRENT.load(Relaxed);
                    let t = Target::EACH[(c >> 56) as usize];
                    let case = c & ((1 << 56) - 1);
                    let input = generate(t, seed, case, &seeds_for_saving);
                    let p = save(&out, t, case, &input)?;
                    eprintln!(
                        "fuzz: HANG: {} case {case} runs longer than {:.1} s; input in {}",
                        t.name(),
                        a.timeout,
                        p.display()
                    );
                    let _ = std::io::stderr().flush();
                    std::process::exit(1);
                }
            }
            Err(mpsc::RecvTimeoutError::Disconnected) => bail!("the fuzz worker stopped"),
        }
    }
    println!(
        "| format | inputs | accepted | refused | failing | seconds | inputs/s | \
         max alloc / input (inputs ≥ 16 KiB) | slowest input |"
    );
    println!("|---|---:|---:|---:|---:|---:|---:|---:|---:|");
    let mut failing = 0;
    for st in &all {
        println!(
            "| {} | {} | {} | {} | {} | {:.1} | {:.0} | {:.1} (#{}) | {:.2} ms |",
            st.format,
            st.cases,
            st.accepted,
            st.refused,
            st.failures.len(),
            st.seconds,
            st.per_second,
            st.max_ratio,
            st.max_ratio_case,
            1e3 * st.max_seconds
        );
        let t = Target::EACH
            .iter()
            .copied()
            .find(|t| t.name() == st.format)
            .unwrap_or(Target::Raw);
        for (case, msg) in st.failures.iter().take(20) {
            let input = generate(t, seed, *case, &seeds_for_saving);
            let p = save(&out, t, *case, &input)?;
            eprintln!("FAIL {} #{case}: {msg} ({})", st.format, p.display());
        }
        failing += st.failures.len();
    }
    if let Some(j) = &a.json {
        std::fs::write(j, serde_json::to_string_pretty(&all)? + "\n")
            .with_context(|| j.display().to_string())?;
    }
    if failing > 0 {
        bail!("{failing} failing inputs (written to {})", out.display());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn seeds() -> Seeds {
        let d = std::env::temp_dir().join(format!("xtask-fuzz-test-{}", std::process::id()));
        let s = Seeds::new(&d).unwrap();
        let _ = std::fs::remove_dir_all(&d);
        s
    }

    #[test]
    fn generation_is_deterministic_and_varied() {
        let s = seeds();
        for t in Target::EACH {
            let a: Vec<Vec<u8>> = (0..50).map(|c| generate(t, 1, c, &s)).collect();
            let b: Vec<Vec<u8>> = (0..50).map(|c| generate(t, 1, c, &s)).collect();
            assert_eq!(a, b, "{}", t.name());
            let mut d = a.clone();
            d.sort();
            d.dedup();
            assert!(
                d.len() > 25,
                "{}: only {} distinct inputs",
                t.name(),
                d.len()
            );
            assert!(a.iter().all(|x| x.len() <= MAX_INPUT));
        }
    }

    #[test]
    fn unmutated_seeds_are_accepted_and_mutants_both_ways() {
        let s = seeds();
        for b in &s.off {
            assert_eq!(exercise(Target::Off, b), Ok(true));
        }
        for b in &s.ply {
            assert_eq!(exercise(Target::Ply, b), Ok(true));
        }
        for b in &s.obj {
            assert_eq!(exercise(Target::Obj, b), Ok(true));
        }
        for b in &s.vts {
            assert_eq!(exercise(Target::Vts, b), Ok(true));
        }
        for b in &s.bary {
            assert_eq!(exercise(Target::Bary, b), Ok(true));
        }
        // the mutator reaches past the parsers and also produces refused inputs
        for t in [
            Target::Off,
            Target::Ply,
            Target::Obj,
            Target::Vts,
            Target::Bary,
        ] {
            let (mut yes, mut no) = (0, 0);
            for c in 0..300 {
                match exercise(t, &generate(t, 7, c, &s)) {
                    Ok(true) => yes += 1,
                    Ok(false) => no += 1,
                    Err(e) => panic!("{} #{c}: {e}", t.name()),
                }
            }
            assert!(
                yes > 30 && no > 30,
                "{}: {yes} accepted, {no} refused",
                t.name()
            );
        }
    }

    #[test]
    fn hand_encoders_round_trip_through_the_readers() {
        let m = primitives::icosphere(1);
        let p = Poly::of(&m);
        for c in 0..40 {
            let mut rng = Rng::new(3, Target::Ply, c);
            for (fmt, bytes) in [
                (Format::Off, encode_off(&p, &mut rng)),
                (Format::Obj, encode_obj(&p, &mut rng)),
                (Format::Ply, encode_ply(&p, &mut rng)),
            ] {
                let raw = meshio::read_raw_bytes(&bytes, fmt, Path::new("x"))
                    .unwrap_or_else(|e| panic!("{fmt:?} case {c}: {e}"));
                let got = raw.into_mesh().unwrap();
                assert_eq!(got.faces(), m.faces(), "{fmt:?} case {c}");
                for (a, b) in got.positions().iter().zip(m.positions()) {
                    for k in 0..3 {
                        assert!((a[k] - b[k]).abs() < 1e-3, "{fmt:?} case {c}");
                    }
                }
            }
        }
    }
}
