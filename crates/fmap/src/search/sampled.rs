//! Shapes reduced to farthest-point samples, and ZoomOut on the samples (Melzi et al. 2019,
//! §5 "sub-sampled" variant): the point map is searched among target samples only and the
//! functional map is the least-squares fit on the source samples, so one iteration costs
//! O(s² k) instead of O(n² k).

use std::collections::HashMap;

use faer::linalg::matmul::matmul;
use faer::linalg::solvers::Solve;
use faer::{Accum, Mat, MatRef, Par, Side};
use meshio::TriMesh;
use meshio::vec3::{cross, dist, dot, norm, sub};

use crate::error::{FmapError, Result};
use crate::map::{FunctionalMap, mat_mul, nearest_neighbors};
use crate::pipeline::PreparedShape;

/// Euclidean farthest-point samples of `mesh`: the first is the vertex farthest from the
/// centroid, each next one the vertex farthest from those chosen (ties: smallest index). The
/// choice depends on positions only (not on the vertex order, up to exact ties) and is
/// invariant to rigid motions and scaling. Returns `min(k, n)` distinct vertices. O(n k).
pub fn farthest_points(mesh: &TriMesh, k: usize) -> Vec<u32> {
    farthest_points_with_owner(mesh, k).0
}

/// [`farthest_points`], also returning for every vertex the position (in the sample list) of
/// its Euclidean-nearest sample (ties: the earlier sample): the samples' Voronoi cells, a
/// by-product of the farthest-point sweep. O(n k).
pub fn farthest_points_with_owner(mesh: &TriMesh, k: usize) -> (Vec<u32>, Vec<u32>) {
    use rayon::prelude::*;
    let p = mesh.positions();
    let n = p.len();
    let k = k.min(n);
    if k == 0 {
        return (Vec::new(), vec![0; n]);
    }
    let c = mesh.centroid();
    let first = argmax((0..n).map(|i| dist(p[i], c)));
    // Fixed chunks of vertices swept in parallel: each chunk updates its nearest-sample
    // distances and reports its own farthest vertex; the chunks' answers are combined in chunk
    // order (ties: the smallest index), so the samples are those of the plain sweep for any
    // thread count.
    const CHUNK: usize = 4096;
    let mut d = vec![f64::INFINITY; n];
    let mut owner = vec![0u32; n];
    let mut out = Vec::with_capacity(k);
    let mut cur = first;
    for s in 0..k {
        out.push(cur as u32);
        let pc = p[cur];
        let sweep = |(ci, (dc, oc)): (usize, (&mut [f64], &mut [u32]))| {
            let base = ci * CHUNK;
            let mut best = (f64::NEG_INFINITY, base);
            for (j, (di, oi)) in dc.iter_mut().zip(oc.iter_mut()).enumerate() {
                let e = dist(p[base + j], pc);
                if e < *di {
                    *di = e;
                    *oi = s as u32;
                }
                if *di > best.0 {
                    best = (*di, base + j);
                }
            }
            best
        };
        let bests: Vec<(f64, usize)> = if n > 2 * CHUNK {
            d.par_chunks_mut(CHUNK)
                .zip(owner.par_chunks_mut(CHUNK))
                .enumerate()
                .map(sweep)
                .collect()
        } else {
            d.chunks_mut(CHUNK)
                .zip(owner.chunks_mut(CHUNK))
                .enumerate()
                .map(sweep)
                .collect()
        };
        // the first chunk holding the largest distance: the plain sweep's tie rule
        cur = bests[argmax(bests.iter().map(|b| b.0))].1;
    }
    (out, owner)
}

fn argmax(it: impl Iterator<Item = f64>) -> usize {
    let mut best = 0;
    let mut bv = f64::NEG_INFINITY;
    for (i, v) in it.enumerate() {
        if v > bv {
            bv = v;
            best = i;
        }
    }
    best
}

/// One shape restricted to its samples: the quantities the sampled ZoomOut and the scores need.
#[derive(Clone, Debug)]
pub(crate) struct Sampled {
    /// Sample vertices (indices into the full mesh).
    pub ids: Vec<u32>,
    /// Basis rows at the samples (s × k, all computed eigenpairs).
    pub phi: Mat<f64>,
    /// Biharmonic distances between samples (s × s).
    pub dist: Mat<f64>,
    /// Mean of the off-diagonal entries of `dist`.
    pub mean_dist: f64,
    /// Positions of the samples (area-normalized mesh).
    pub pos: Vec<[f64; 3]>,
    /// Unit vertex normals at the samples.
    pub normals: Vec<[f64; 3]>,
    /// Descriptor rows at the samples (s × q).
    pub descr: Mat<f64>,
    /// Chiral descriptor rows at the samples (s × p, [`spectral::chiral_descriptors`]).
    pub chiral: Mat<f64>,
    /// Small triangles of samples (each sample with pairs of its nearest sample neighbours) that
    /// are well aligned with the surface: the orientation test's probes.
    pub probes: Vec<[u32; 3]>,
}

impl Sampled {
    /// Samples `shape` at `n_samples` farthest points; biharmonic distances from `k_dist`
    /// eigenpairs. O(n s + s² k).
    pub fn new(
        shape: &PreparedShape,
        n_samples: usize,
        k_dist: usize,
        chiral_pairs: &[(usize, usize)],
        k_smooth: usize,
    ) -> Result<Sampled> {
        let ids = farthest_points(&shape.mesh, n_samples);
        let s = ids.len();
        if s < 8 {
            return Err(FmapError::InvalidArgument(format!(
                "robust initialization needs at least 8 samples, the mesh gives {s}"
            )));
        }
        let b = &shape.basis;
        let phi = Mat::from_fn(s, b.k(), |i, c| b.vectors[(ids[i] as usize, c)]);
        let emb = spectral::biharmonic_embedding(b, k_dist, 1e-8)?;
        let e = Mat::from_fn(s, emb.ncols(), |i, c| emb[(ids[i] as usize, c)]);
        let dist = pairwise_distances(e.as_ref());
        let mean_dist = off_diagonal_mean(dist.as_ref());
        let all_pos = shape.mesh.positions();
        let all_n = shape.mesh.vertex_normals();
        let pos: Vec<[f64; 3]> = ids.iter().map(|&v| all_pos[v as usize]).collect();
        let normals: Vec<[f64; 3]> = ids.iter().map(|&v| all_n[v as usize]).collect();
        let d = &shape.descriptors;
        let descr = Mat::from_fn(s, d.ncols(), |i, c| d[(ids[i] as usize, c)]);
        let probes = orientation_probes(&pos, &normals);
        let ch = spectral::chiral_descriptors(&shape.mesh, d.as_ref(), chiral_pairs)?;
        let ch = if k_smooth > 0 {
            low_pass(b, ch.as_ref(), k_smooth)
        } else {
            ch
        };
        let chiral = Mat::from_fn(s, ch.ncols(), |i, c| ch[(ids[i] as usize, c)]);
        Ok(Sampled {
            ids,
            phi,
            dist,
            mean_dist,
            pos,
            normals,
            descr,
            chiral,
            probes,
        })
    }

    /// The samples `ids` of a shape with basis rows `phi` only (what the sampled ZoomOut without
    /// descriptor steering needs; the other fields are empty).
    pub fn basis_only(ids: Vec<u32>, phi: Mat<f64>) -> Sampled {
        Sampled {
            ids,
            phi,
            dist: Mat::zeros(0, 0),
            mean_dist: 0.0,
            pos: Vec::new(),
            normals: Vec::new(),
            descr: Mat::zeros(0, 0),
            chiral: Mat::zeros(0, 0),
            probes: Vec::new(),
        }
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.ids.len()
    }
}

/// The projection of the columns of `f` (n × p) onto the first `k` eigenfunctions
/// (`Φ_k Φ_kᵀ M f`), each column rescaled to unit mass norm. O(n k p).
fn low_pass(b: &spectral::Basis, f: MatRef<'_, f64>, k: usize) -> Mat<f64> {
    let k = k.min(b.k());
    let phi = b.vectors.as_ref().subcols(0, k);
    let mf = Mat::from_fn(f.nrows(), f.ncols(), |i, c| b.mass[i] * f[(i, c)]);
    let coef = mat_mul(phi.transpose(), mf.as_ref());
    let mut out = mat_mul(phi, coef.as_ref());
    for c in 0..out.ncols() {
        let n2: f64 = (0..out.nrows())
            .map(|i| b.mass[i] * out[(i, c)].powi(2))
            .sum();
        if n2 > 0.0 {
            let s = 1.0 / n2.sqrt();
            for i in 0..out.nrows() {
                out[(i, c)] *= s;
            }
        }
    }
    out
}

/// Euclidean distances between the rows of `e` (s × d), by the Gram matrix. O(s² d).
fn pairwise_distances(e: MatRef<'_, f64>) -> Mat<f64> {
    let s = e.nrows();
    let g = mat_mul(e, e.transpose());
    Mat::from_fn(s, s, |i, j| {
        if i == j {
            0.0
        } else {
            (g[(i, i)] + g[(j, j)] - 2.0 * g[(i, j)]).max(0.0).sqrt()
        }
    })
}

fn off_diagonal_mean(d: MatRef<'_, f64>) -> f64 {
    let s = d.nrows();
    let mut sum = 0.0;
    for j in 0..s {
        for i in 0..s {
            sum += d[(i, j)];
        }
    }
    sum / (s * (s - 1)).max(1) as f64
}

/// Nearest sample neighbours used per probe sample.
const PROBE_NEIGHBOURS: usize = 4;
/// A probe triangle counts when its normal is within this cosine of the surface normal.
const PROBE_ALIGNMENT: f64 = 0.5;

/// Triangles `(a, b, c)` of samples, `b` and `c` among the `PROBE_NEIGHBOURS` nearest samples
/// of `a`, whose plane is close to the tangent plane at `a`, oriented so that
/// `n_a · ((b − a) × (c − a)) > 0`.
pub(crate) fn orientation_probes(pos: &[[f64; 3]], normals: &[[f64; 3]]) -> Vec<[u32; 3]> {
    let s = pos.len();
    let mut out = Vec::new();
    for a in 0..s {
        let mut nb: Vec<(f64, usize)> = (0..s)
            .filter(|&j| j != a)
            .map(|j| (dist(pos[a], pos[j]), j))
            .collect();
        let m = PROBE_NEIGHBOURS.min(nb.len());
        nb.select_nth_unstable_by(m - 1, |x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
        nb.truncate(m);
        nb.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
        for u in 0..m {
            for v in u + 1..m {
                let (b, c) = (nb[u].1, nb[v].1);
                let cr = cross(sub(pos[b], pos[a]), sub(pos[c], pos[a]));
                let len = norm(cr);
                if len == 0.0 {
                    continue;
                }
                let cosv = dot(cr, normals[a]) / len;
                if cosv.abs() < PROBE_ALIGNMENT {
                    continue;
                }
                if cosv > 0.0 {
                    out.push([a as u32, b as u32, c as u32]);
                } else {
                    out.push([a as u32, c as u32, b as u32]);
                }
            }
        }
    }
    out
}

/// Share of the probe triangles ([`orientation_probes`] of the source samples) whose image
/// under `map` (source sample → target sample) is reversed against the target's normals
/// (`pos`, `normals` of the target samples): ≈ 1 for a mirror flip. Probes with two equal
/// images are skipped; 0.5 when none is left. O(#probes).
pub(crate) fn reversed_share(
    map: &[u32],
    probes: &[[u32; 3]],
    pos: &[[f64; 3]],
    normals: &[[f64; 3]],
) -> f64 {
    let (mut reversed, mut counted) = (0usize, 0usize);
    for &[a, b, c] in probes {
        let (ta, tb, tc) = (map[a as usize], map[b as usize], map[c as usize]);
        if ta == tb || tb == tc || ta == tc {
            continue;
        }
        let (pa, pb, pc) = (pos[ta as usize], pos[tb as usize], pos[tc as usize]);
        counted += 1;
        if dot(cross(sub(pb, pa), sub(pc, pa)), normals[ta as usize]) < 0.0 {
            reversed += 1;
        }
    }
    if counted == 0 {
        0.5
    } else {
        reversed as f64 / counted as f64
    }
}

/// Least-squares pseudo-inverses of the source sample basis, one per size, shared by every
/// candidate of a pair.
pub(crate) struct Pinv {
    by_k: Vec<Option<Mat<f64>>>,
}

impl Pinv {
    pub fn new() -> Pinv {
        Pinv { by_k: Vec::new() }
    }

    /// `(AᵀA)⁻¹Aᵀ` with `A = phi[:, :k]` (k × s), computed once per `k`.
    fn get(&mut self, phi: MatRef<'_, f64>, k: usize) -> Result<&Mat<f64>> {
        if self.by_k.len() <= k {
            self.by_k.resize(k + 1, None);
        }
        if self.by_k[k].is_none() {
            let a = phi.subcols(0, k);
            let g = mat_mul(a.transpose(), a);
            let llt = g.llt(Side::Lower).map_err(|e| {
                FmapError::LinearAlgebra(format!(
                    "sampled ZoomOut: the sample basis of size {k} is rank-deficient ({e:?}); use more samples"
                ))
            })?;
            let mut x = a.transpose().to_owned();
            llt.solve_in_place(x.as_mut());
            self.by_k[k] = Some(x);
        }
        Ok(self.by_k[k].as_ref().expect("just set"))
    }
}

/// The sample point map of `c` (`k_t × k_s`, source → target) by pyFM's rule: source sample `i`
/// goes to the target sample whose pulled-back delta `Φ_t[j, :k_t] c` is nearest to
/// `Φ_s[i, :k_s]`.
///
/// With `w_descr > 0` the search is in the joint space of the embedding and the descriptors
/// scaled by `w_descr` (the descriptors steer the map where the low-frequency embedding is
/// ambiguous, e.g. front and back of a body).
pub(crate) fn sample_map(
    c: MatRef<'_, f64>,
    src: &Sampled,
    tgt: &Sampled,
    w: MapWeights,
) -> Result<Vec<u32>> {
    Ok(sample_maps(c, src, tgt, w, false)?.0)
}

/// [`sample_map`] and, with `inverse`, the inverse sample map of `c` (target sample `j` → the
/// source sample nearest to its pulled-back delta, in the same space), from one embedding and
/// one set of joint rows.
pub(crate) fn sample_maps(
    c: MatRef<'_, f64>,
    src: &Sampled,
    tgt: &Sampled,
    w: MapWeights,
    inverse: bool,
) -> Result<(Vec<u32>, Option<Vec<u32>>)> {
    let (kt, ks) = (c.nrows(), c.ncols());
    let emb = mat_mul(tgt.phi.as_ref().subcols(0, kt), c);
    let joint;
    let (query, data) = if w.descr <= 0.0 && w.chiral <= 0.0 {
        (src.phi.as_ref().subcols(0, ks), emb.as_ref())
    } else {
        joint = joint_rows(src, tgt, ks, emb.as_ref(), w);
        (joint.0.as_ref(), joint.1.as_ref())
    };
    let map = nearest_neighbors(query, data)?;
    let inv = if inverse {
        Some(nearest_neighbors(data, query)?)
    } else {
        None
    };
    Ok((map, inv))
}

/// The rows of [`sample_map`]'s joint search: the source samples' `Φ_s[:, :ks]` and the target
/// samples' pulled-back deltas `emb`, each followed by the descriptor and chiral blocks scaled
/// by their weights (a block of weight zero is left out: it adds nothing to any distance).
fn joint_rows(
    src: &Sampled,
    tgt: &Sampled,
    ks: usize,
    emb: MatRef<'_, f64>,
    w: MapWeights,
) -> (Mat<f64>, Mat<f64>) {
    let q = if w.descr != 0.0 { src.descr.ncols() } else { 0 };
    let p = if w.chiral != 0.0 {
        src.chiral.ncols()
    } else {
        0
    };
    let row = |phi: &dyn Fn(usize, usize) -> f64, set: &Sampled, i: usize, j: usize| -> f64 {
        if j < ks {
            phi(i, j)
        } else if j < ks + q {
            w.descr * set.descr[(i, j - ks)]
        } else {
            w.chiral * set.chiral[(i, j - ks - q)]
        }
    };
    let query = Mat::from_fn(src.len(), ks + q + p, |i, j| {
        row(&|i, j| src.phi[(i, j)], src, i, j)
    });
    let data = Mat::from_fn(tgt.len(), ks + q + p, |i, j| {
        row(&|i, j| emb[(i, j)], tgt, i, j)
    });
    (query, data)
}

/// Weights of the descriptors in the sampled point-map search (0 and 0: the embedding only).
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct MapWeights {
    /// Weight of the intrinsic descriptors.
    pub descr: f64,
    /// Weight of the chiral descriptors.
    pub chiral: f64,
}

/// The inverse sample map of `c`: target sample `j` goes to the source sample nearest to its
/// pulled-back delta (the embedding only).
pub(crate) fn inverse_sample_map(
    c: MatRef<'_, f64>,
    src: &Sampled,
    tgt: &Sampled,
) -> Result<Vec<u32>> {
    let (kt, ks) = (c.nrows(), c.ncols());
    let emb = mat_mul(tgt.phi.as_ref().subcols(0, kt), c);
    nearest_neighbors(emb.as_ref(), src.phi.as_ref().subcols(0, ks))
}

/// The outcomes of earlier [`sampled_zoomout`] runs between one pair of sample sets, keyed
/// by every state they passed through. A run's future depends only on its current sample point
/// map, its size `k`, the weights and the schedule; so a run that reaches a state an earlier run
/// passed through ends where that run ended, and is not computed again. Many sign-flip
/// candidates of the search collapse onto the same map after a few steps.
#[derive(Default)]
pub(crate) struct RunMemo {
    /// State → index in `outcomes`.
    seen: HashMap<RunState, usize>,
    outcomes: Vec<(FunctionalMap, Vec<u32>)>,
    /// Runs answered from the memo.
    pub hits: usize,
}

/// A run's state: (weights' bits, k_end, fine_until, step, k, sample point map).
type RunState = (u64, u64, usize, usize, usize, usize, Vec<u32>);

/// Sampled ZoomOut from `c0` (square, `k0 × k0`) up to `k_end`: `k` grows by 1 up to
/// `fine_until`, then by `step`. Returns the final map (`k_end × k_end`, or the largest size the
/// schedule reaches) and its sample point map. With a `memo`, a run that reaches a state an
/// earlier run passed through returns that run's outcome (the same result as computing it).
#[allow(clippy::too_many_arguments)]
pub(crate) fn sampled_zoomout(
    c0: MatRef<'_, f64>,
    src: &Sampled,
    tgt: &Sampled,
    pinv: &mut Pinv,
    k_end: usize,
    fine_until: usize,
    step: usize,
    w: MapWeights,
    memo: Option<&mut RunMemo>,
) -> Result<(FunctionalMap, Vec<u32>)> {
    let mut c = c0.to_owned();
    let mut k = c.ncols();
    let k_end = k_end.min(src.phi.ncols()).min(tgt.phi.ncols());
    // the states this run passes through (only kept with a memo), and the earlier run it
    // joins, if any
    let mut visited = Vec::new();
    let mut joined = None;
    while k < k_end {
        let map = sample_map(c.as_ref(), src, tgt, w)?;
        if let Some(m) = memo.as_deref() {
            let key = (
                w.descr.to_bits(),
                w.chiral.to_bits(),
                k_end,
                fine_until,
                step,
                k,
                map.clone(),
            );
            if let Some(&r) = m.seen.get(&key) {
                joined = Some(r);
                break;
            }
            visited.push(key);
        }
        let inc = if k < fine_until { 1 } else { step.max(1) };
        k = (k + inc).min(k_end);
        c = fit(&map, src, tgt, pinv, k)?;
    }
    let Some(m) = memo else {
        let map = sample_map(c.as_ref(), src, tgt, MapWeights::default())?;
        return Ok((FunctionalMap::new(c), map));
    };
    let r = match joined {
        Some(r) => {
            m.hits += 1;
            r
        }
        None => {
            let map = sample_map(c.as_ref(), src, tgt, MapWeights::default())?;
            m.outcomes.push((FunctionalMap::new(c), map));
            m.outcomes.len() - 1
        }
    };
    for v in visited {
        m.seen.insert(v, r);
    }
    Ok(m.outcomes[r].clone())
}

/// The `k × k` functional map fitting the sample map `map` in the least-squares sense:
/// `c = (A⁺ Φ_t[map, :k])ᵀ` with `A = Φ_s[:, :k]` at the source samples.
pub(crate) fn fit(
    map: &[u32],
    src: &Sampled,
    tgt: &Sampled,
    pinv: &mut Pinv,
    k: usize,
) -> Result<Mat<f64>> {
    let p = pinv.get(src.phi.as_ref(), k)?;
    let b = Mat::from_fn(map.len(), k, |i, c| tgt.phi[(map[i] as usize, c)]);
    let mut pull = Mat::<f64>::zeros(k, k);
    matmul(
        pull.as_mut(),
        Accum::Replace,
        p.as_ref(),
        b.as_ref(),
        1.0,
        Par::Seq,
    );
    Ok(pull.transpose().to_owned())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The plain O(n k) sweep with distances, as the function was first written.
    fn reference(mesh: &TriMesh, k: usize) -> (Vec<u32>, Vec<u32>) {
        let p = mesh.positions();
        let c = mesh.centroid();
        let mut cur = argmax(p.iter().map(|&q| dist(q, c)));
        let mut d = vec![f64::INFINITY; p.len()];
        let mut owner = vec![0u32; p.len()];
        let mut out = Vec::new();
        for s in 0..k {
            out.push(cur as u32);
            for ((di, oi), &q) in d.iter_mut().zip(owner.iter_mut()).zip(p) {
                let e = dist(q, p[cur]);
                if e < *di {
                    *di = e;
                    *oi = s as u32;
                }
            }
            cur = argmax(d.iter().copied());
        }
        (out, owner)
    }

    #[test]
    fn chunked_sweep_equals_the_plain_one_for_any_thread_count() {
        // a torus of 12 800 vertices (above the parallel threshold), squashed so that the
        // distances have no symmetric ties
        let mut mesh = meshio::primitives::torus(1.0, 0.3, 160, 80);
        let pos: Vec<[f64; 3]> = mesh
            .positions()
            .iter()
            .map(|q| [q[0] * 1.3 + 0.01 * q[1] * q[1], q[1] * 0.8, q[2] * 1.1])
            .collect();
        mesh = TriMesh::new(pos, mesh.faces().to_vec()).unwrap();
        let want = reference(&mesh, 300);
        for threads in [1, 2, 3] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let got = pool.install(|| farthest_points_with_owner(&mesh, 300));
            assert_eq!(got, want, "{threads} threads");
        }
    }

    #[test]
    fn memoized_runs_equal_the_plain_ones_and_repeats_are_answered() {
        // an ellipsoid and a bent copy, 642 vertices each; 16 sign-flip starts of size 5
        let o = crate::PipelineOptions {
            n_eigen: 30,
            ..Default::default()
        };
        let a = meshio::primitives::icosphere(3)
            .map_positions(|p| [1.5 * p[0], p[1], 0.7 * p[2]])
            .unwrap();
        let b = a
            .map_positions(|p| [p[0], p[1] + 0.2 * p[0] * p[0], p[2]])
            .unwrap();
        let (sa, _, _) = PreparedShape::new(&a, &o).unwrap();
        let (sb, _, _) = PreparedShape::new(&b, &o).unwrap();
        let ss = Sampled::new(&sa, 120, 20, &[], 0).unwrap();
        let st = Sampled::new(&sb, 120, 20, &[], 0).unwrap();
        let mut pinv = Pinv::new();
        let mut memo = RunMemo::default();
        let w = MapWeights::default();
        for (n, bits) in (0..16u32).chain([3, 9]).enumerate() {
            let c0 = crate::search::sign_matrix(5, bits);
            let plain =
                sampled_zoomout(c0.as_ref(), &ss, &st, &mut pinv, 20, 12, 2, w, None).unwrap();
            let hits = memo.hits;
            let memoized = sampled_zoomout(
                c0.as_ref(),
                &ss,
                &st,
                &mut pinv,
                20,
                12,
                2,
                w,
                Some(&mut memo),
            )
            .unwrap();
            assert_eq!(plain.0.c, memoized.0.c, "signs {bits:b}");
            assert_eq!(plain.1, memoized.1, "signs {bits:b}");
            if n >= 16 {
                // a repeated start is answered from the memo
                assert_eq!(memo.hits, hits + 1, "signs {bits:b}");
            }
        }
        assert!(memo.hits >= 2, "{}", memo.hits);
    }
}
