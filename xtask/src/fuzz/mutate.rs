//! The fuzzer's mutations: of a mesh's structure before encoding, of text and of bytes after,
//! and the generation of case `i` of a target from them.

use super::*;

pub(super) const TOKENS: &[&str] = &[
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
pub(super) fn tokens(b: &[u8]) -> Vec<(usize, usize)> {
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

pub(super) fn lines(b: &[u8]) -> Vec<(usize, usize)> {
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

pub(super) fn replacement_token(rng: &mut Rng, old: &[u8]) -> Vec<u8> {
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
pub(super) fn mutate_text(b: &mut Vec<u8>, rng: &mut Rng, splice: &[u8]) {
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
pub(super) fn mutate_bytes(b: &mut Vec<u8>, rng: &mut Rng) {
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
pub(super) fn mutate_poly(p: &mut Poly, rng: &mut Rng) {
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
pub(super) fn generate(target: Target, seed: u64, case: u64, seeds: &Seeds) -> Vec<u8> {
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
pub(super) type Outcome = std::result::Result<bool, String>;
