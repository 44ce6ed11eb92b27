//! The robust Laplacian: intrinsic mollification + intrinsic Delaunay edge flips on the tufted
//! cover (after Sharp & Crane 2020, "A Laplacian for Nonmanifold Triangle Meshes").
//!
//! What is done, exactly:
//! 1. **Faces** with a repeated corner index are dropped (they have no geometry). Every other
//!    face is kept, including zero-area ones.
//! 2. **Tufted cover**: every face gets two sheets (front with the face's orientation, back
//!    reversed). Around every edge the incident faces are sorted by the angle of their apex about
//!    the edge axis, and the side of each face that faces the next one (cyclically) is glued to
//!    it. A manifold edge glues front–front and back–back; a boundary edge glues a face's front
//!    to its own back; an edge with k > 2 faces is glued as a fan in angular order; faces of
//!    inconsistent orientation are glued correctly without reorienting anything. The cover is a
//!    closed (possibly non-manifold-vertex) Δ-complex, so every edge can be flipped.
//! 3. **Mollification** of the edge lengths: with ε = `mollify_factor · mean edge length`,
//!    δ = max(0, max over faces and corners of ε − (l_i + l_j − l_k)) is added to every length,
//!    so every triangle inequality holds with margin ≥ ε (zero-area and zero-length cases
//!    included).
//! 4. **Intrinsic Delaunay flips** (Lawson's algorithm on lengths only): an edge whose opposite
//!    angles sum to more than π (cot α + cot β < −`flip_tolerance`) is replaced by the other
//!    diagonal of its (planar-unfolded) quad, until none is left or `max_flips` is reached.
//! 5. **Operator**: cotangent weights from the intrinsic lengths, L = ½ L_cover, lumped mass
//!    M = ½ M_cover (⅓ of each intrinsic face area). On a clean closed manifold with Delaunay
//!    edges this equals the cotangent Laplacian up to the mollification δ.
//!
//! Not handled: vertices that are only in dropped faces (they keep zero mass, which
//! [`crate::eigs`] reports as [`crate::SpectralError::ZeroMass`]); the geometry of the
//! intrinsic triangulation is not exposed (no common-subdivision / point location); the cover is
//! not reduced back to one sheet, so the flips may differ between the two sheets near boundaries.

use meshio::{TriMesh, vec3};
use serde::{Deserialize, Serialize};

use crate::error::{Result, SpectralError};
use crate::laplacian::{Laplacian, assemble};

const NONE: u32 = u32::MAX;

/// Options of the robust Laplacian.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RobustOptions {
    /// ε / mean edge length of the mollification (default 1e-6, as in Sharp & Crane).
    pub mollify_factor: f64,
    /// An edge is flipped when `cot α + cot β < −flip_tolerance` (default 1e-12).
    pub flip_tolerance: f64,
    /// Upper bound on the number of flips, as a multiple of the number of cover edges
    /// (default 50; Lawson's algorithm needs far fewer in practice).
    pub max_flips_per_edge: usize,
}

impl Default for RobustOptions {
    fn default() -> Self {
        RobustOptions {
            mollify_factor: 1e-6,
            flip_tolerance: 1e-12,
            max_flips_per_edge: 50,
        }
    }
}

/// What the robust construction did.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RobustReport {
    /// Faces dropped for a repeated corner index.
    pub dropped_faces: usize,
    /// The mollification δ added to every edge length (mesh units).
    pub delta: f64,
    /// Edge flips performed on the tufted cover.
    pub flips: usize,
    /// Whether the flip loop stopped at the cap (then some edge may be non-Delaunay).
    pub hit_flip_limit: bool,
    /// Edges with more than two faces, glued as fans.
    pub non_manifold_edges: usize,
    /// Boundary edges (glued front to back).
    pub boundary_edges: usize,
}

/// Corner-based Δ-complex: face s has corners `tri[s]`, halfedge 3s+k goes from corner k to
/// corner k+1 and is opposite corner k+2.
struct Cover {
    tri: Vec<[u32; 3]>,
    twin: Vec<u32>,
    len: Vec<f64>,
}

#[inline]
fn next(h: usize) -> usize {
    3 * (h / 3) + (h % 3 + 1) % 3
}
#[inline]
fn prev(h: usize) -> usize {
    3 * (h / 3) + (h % 3 + 2) % 3
}

/// Area of a triangle from its side lengths (Kahan's stable Heron formula).
pub(crate) fn heron(a: f64, b: f64, c: f64) -> f64 {
    let mut s = [a, b, c];
    s.sort_by(|x, y| y.total_cmp(x));
    let [a, b, c] = s;
    let p = (a + (b + c)) * (c - (a - b)) * (c + (a - b)) * (a + (b - c));
    0.25 * p.max(0.0).sqrt()
}

/// Cotangent of the angle opposite side `c` in a triangle with sides a, b, c.
#[inline]
fn cot_opposite(a: f64, b: f64, c: f64, area: f64) -> f64 {
    (a * a + b * b - c * c) / (4.0 * area)
}

impl Cover {
    fn cot_at(&self, h: usize) -> f64 {
        // cotangent of the angle opposite halfedge h in its face
        let (c, a, b) = (self.len[h], self.len[next(h)], self.len[prev(h)]);
        cot_opposite(a, b, c, heron(a, b, c))
    }

    fn tail(&self, h: usize) -> u32 {
        self.tri[h / 3][h % 3]
    }

    /// Flips the edge of halfedge h if it is not Delaunay and the configuration allows it.
    fn try_flip(&mut self, h: usize, tol: f64) -> Option<(usize, usize)> {
        let t = self.twin[h];
        if t == NONE {
            return None;
        }
        let t = t as usize;
        let (f1, f2) = (h / 3, t / 3);
        if f1 == f2 {
            return None;
        }
        if self.cot_at(h) + self.cot_at(t) >= -tol {
            return None;
        }
        let (hbc, hca, had, hdb) = (next(h), prev(h), next(t), prev(t));
        let outer = [hbc, hca, had, hdb];
        let tw: [u32; 4] = outer.map(|x| self.twin[x]);
        if tw.contains(&NONE) {
            return None;
        }
        let a = self.tail(h);
        let b = self.tail(t);
        let c = self.tail(hca);
        let d = self.tail(hdb);
        let ol: [f64; 4] = outer.map(|x| self.len[x]);
        let (lab, lbc, lca, lad, ldb) = (self.len[h], ol[0], ol[1], ol[2], ol[3]);
        // Unfold: a = (0,0), b = (lab,0), c above, d below.
        let xc = (lab * lab + lca * lca - lbc * lbc) / (2.0 * lab);
        let yc = 2.0 * heron(lab, lbc, lca) / lab;
        let xd = (lab * lab + lad * lad - ldb * ldb) / (2.0 * lab);
        let yd = -2.0 * heron(lab, lad, ldb) / lab;
        let lcd = ((xc - xd).powi(2) + (yc - yd).powi(2)).sqrt();
        // New faces f1 = (c, a, d), f2 = (d, b, c): the old outer halfedges b→c, c→a, a→d, d→b
        // move to the slots 3f2+1, 3f1, 3f1+1, 3f2. Outer edges may be glued to each other
        // (e.g. a face glued to its own back sheet), hence the map on twins too.
        let new_slot = [3 * f2 + 1, 3 * f1, 3 * f1 + 1, 3 * f2];
        let map = |x: usize| -> usize {
            outer
                .iter()
                .position(|&o| o == x)
                .map_or(x, |i| new_slot[i])
        };
        self.tri[f1] = [c, a, d];
        self.tri[f2] = [d, b, c];
        for i in 0..4 {
            let slot = new_slot[i];
            let tnew = map(tw[i] as usize);
            self.len[slot] = ol[i];
            self.twin[slot] = tnew as u32;
            if !outer.contains(&(tw[i] as usize)) {
                self.twin[tnew] = slot as u32;
            }
        }
        let (n12, n22) = (3 * f1 + 2, 3 * f2 + 2);
        self.len[n12] = lcd;
        self.len[n22] = lcd;
        self.twin[n12] = n22 as u32;
        self.twin[n22] = n12 as u32;
        Some((f1, f2))
    }
}

/// Builds the robust Laplacian (see the module documentation).
pub(crate) fn robust_laplacian(
    mesh: &TriMesh,
    opts: &RobustOptions,
) -> Result<(Laplacian, RobustReport)> {
    let pos = mesh.positions();
    let faces: Vec<[u32; 3]> = mesh
        .faces()
        .iter()
        .copied()
        .filter(|t| t[0] != t[1] && t[1] != t[2] && t[0] != t[2])
        .collect();
    let mut report = RobustReport {
        dropped_faces: mesh.n_faces() - faces.len(),
        ..Default::default()
    };
    if faces.is_empty() {
        return Err(SpectralError::EmptyMesh);
    }
    let nf = faces.len();
    // Sheets: 2f = front (a,b,c), 2f+1 = back (a,c,b).
    let mut tri = Vec::with_capacity(2 * nf);
    for t in &faces {
        tri.push(*t);
        tri.push([t[0], t[2], t[1]]);
    }
    let nh = 3 * tri.len();
    let mut len = vec![0.0; nh];
    for h in 0..nh {
        let (u, v) = (tri[h / 3][h % 3], tri[h / 3][(h % 3 + 1) % 3]);
        len[h] = vec3::dist(pos[u as usize], pos[v as usize]);
    }
    // Group halfedges by undirected edge: (min, max, face, plus?) where plus = direction min→max.
    let mut groups: Vec<(u32, u32, u32, usize)> = Vec::with_capacity(nh);
    for h in 0..nh {
        let (u, v) = (tri[h / 3][h % 3], tri[h / 3][(h % 3 + 1) % 3]);
        groups.push((u.min(v), u.max(v), (h / 6) as u32, h));
    }
    groups.sort_unstable();
    let mut twin = vec![NONE; nh];
    let mut i = 0;
    let mut edge_lengths_sum = 0.0;
    let mut n_edges = 0usize;
    while i < groups.len() {
        let (a, b) = (groups[i].0, groups[i].1);
        let mut j = i;
        while j < groups.len() && groups[j].0 == a && groups[j].1 == b {
            j += 1;
        }
        n_edges += 1;
        edge_lengths_sum += len[groups[i].3];
        // Per face: its + halfedge (a→b) and − halfedge (b→a); each face appears twice.
        let mut per_face: Vec<(u32, usize, usize)> = Vec::new();
        let mut g = i;
        while g < j {
            let f = groups[g].2;
            let (mut plus, mut minus) = (usize::MAX, usize::MAX);
            while g < j && groups[g].2 == f {
                let h = groups[g].3;
                if tri[h / 3][h % 3] == a {
                    plus = h;
                } else {
                    minus = h;
                }
                g += 1;
            }
            if plus != usize::MAX && minus != usize::MAX {
                per_face.push((f, plus, minus));
            }
        }
        let k = per_face.len();
        if k == 1 {
            report.boundary_edges += 1;
        }
        if k > 2 {
            report.non_manifold_edges += 1;
            let pa = pos[a as usize];
            let u = vec3::sub(pos[b as usize], pa);
            let un = vec3::norm(u);
            let u = if un > 0.0 {
                vec3::scale(u, 1.0 / un)
            } else {
                [1.0, 0.0, 0.0]
            };
            let apex = |f: u32| -> [f64; 3] {
                let t = faces[f as usize];
                let c = *t.iter().find(|&&x| x != a && x != b).unwrap_or(&t[0]);
                let w = vec3::sub(pos[c as usize], pa);
                vec3::sub(w, vec3::scale(u, vec3::dot(w, u)))
            };
            let e1 = apex(per_face[0].0);
            let e1n = vec3::norm(e1);
            let e1 = if e1n > 0.0 {
                vec3::scale(e1, 1.0 / e1n)
            } else {
                e1
            };
            let e2 = vec3::cross(u, e1);
            let mut keyed: Vec<(f64, u32, usize, usize)> = per_face
                .iter()
                .map(|&(f, p, m)| {
                    let w = apex(f);
                    (vec3::dot(w, e2).atan2(vec3::dot(w, e1)), f, p, m)
                })
                .collect();
            keyed.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
            per_face = keyed.into_iter().map(|(_, f, p, m)| (f, p, m)).collect();
        }
        for q in 0..k {
            let plus = per_face[q].1;
            let minus = per_face[(q + 1) % k].2;
            twin[plus] = minus as u32;
            twin[minus] = plus as u32;
        }
        i = j;
    }
    // Mollification.
    let mean = if n_edges > 0 {
        edge_lengths_sum / n_edges as f64
    } else {
        0.0
    };
    let eps = opts.mollify_factor * mean;
    let mut delta = 0.0f64;
    for s in (0..tri.len()).step_by(2) {
        let l = [len[3 * s], len[3 * s + 1], len[3 * s + 2]];
        for k in 0..3 {
            delta = delta.max(eps - (l[(k + 1) % 3] + l[(k + 2) % 3] - l[k]));
        }
    }
    report.delta = delta;
    len.iter_mut().for_each(|l| *l += delta);

    let mut cover = Cover { tri, twin, len };
    // Lawson flips.
    let max_flips = opts.max_flips_per_edge.saturating_mul(nh / 2).max(1000);
    let mut stack: Vec<usize> = (0..nh).rev().collect();
    while let Some(h) = stack.pop() {
        if report.flips >= max_flips {
            report.hit_flip_limit = true;
            break;
        }
        if let Some((f1, f2)) = cover.try_flip(h, opts.flip_tolerance) {
            report.flips += 1;
            for f in [f1, f2] {
                stack.extend([3 * f, 3 * f + 1, 3 * f + 2]);
            }
        }
    }
    // Assemble ½ of the cover's operator.
    let n = mesh.n_vertices();
    let mut mass = vec![0.0; n];
    let mut pairs: Vec<([u32; 2], f64)> = Vec::with_capacity(nh);
    for s in 0..cover.tri.len() {
        let l = [cover.len[3 * s], cover.len[3 * s + 1], cover.len[3 * s + 2]];
        let area = heron(l[0], l[1], l[2]);
        for k in 0..3 {
            mass[cover.tri[s][k] as usize] += 0.5 * area / 3.0;
            let (u, v) = (cover.tri[s][k], cover.tri[s][(k + 1) % 3]);
            if u == v {
                continue;
            }
            let cot = cot_opposite(l[(k + 1) % 3], l[(k + 2) % 3], l[k], area);
            // ½ (cover halving) · ½ (cotan formula); each cover edge is seen from both sides.
            pairs.push(([u.min(v), u.max(v)], 0.25 * cot));
        }
    }
    pairs.sort_by_key(|x| x.0);
    let mut edges: Vec<[u32; 2]> = Vec::new();
    let mut weights: Vec<f64> = Vec::new();
    for (e, w) in pairs {
        if edges.last() == Some(&e) {
            *weights.last_mut().expect("nonempty") += w;
        } else {
            edges.push(e);
            weights.push(w);
        }
    }
    let stiffness = assemble(n, &edges, &weights);
    Ok((Laplacian { stiffness, mass }, report))
}
