//! ZoomOut and point maps for large meshes, without an all-against-all search.
//!
//! The exact point map of a functional map ([`crate::point_map`]) compares every source vertex
//! with every target vertex: O(n_src n_tgt k), 120 s per ZoomOut on a pair of 52k-vertex
//! meshes. Above [`ZoomOutOptions::sampled_above`] vertices, [`zoomout_auto`] runs the
//! sub-sampled ZoomOut of Melzi et al. 2019 (§5, "spectral upsampling"): every iteration
//! searches the point map among [`ZoomOutOptions::n_samples`] farthest-point samples per shape
//! and fits the next map by least squares on the source samples (O(s² k) per iteration), and
//! only the final point map is computed at full resolution. That last search is **local**
//! ([`local_nearest`]): the vertices of each source sample's Voronoi cell are compared with the
//! target vertices in the cells of the [`ZoomOutOptions::local_cells`] target samples nearest
//! (in space) to the sample's image, O(n · c · s_cell · k) in all — linear in the vertex count.
//! It is exact wherever the exact nearest neighbour lies in that neighbourhood (a smooth map
//! from a good ZoomOut); a vertex whose exact neighbour is elsewhere — an isolated jump of the
//! exact map — gets the best vertex of the neighbourhood instead.
//!
//! Why not a k-d tree: the embedding has 100 dimensions at the end of ZoomOut, where k-d trees
//! (e.g. the `kiddo` crate) degrade to a scan of most of the data; and the blocked brute force
//! the small meshes use ([`crate::nearest_neighbors`]) is exact but quadratic.

use faer::{Mat, MatRef};
use meshio::TriMesh;
use meshio::vec3::dist;
use rayon::prelude::*;
use spectral::Basis;

use crate::error::{FmapError, Result};
use crate::map::{FunctionalMap, hcat, mat_mul, nearest_neighbors};
use crate::nn::Prepared;
use crate::refine::{ZoomOutOptions, guide_blocks, zoomout_with_descriptors};
use crate::search::farthest_points_with_owner;
use crate::search::sampled::{
    MapWeights, Pinv, Sampled, fit, sample_map, sample_maps, sampled_zoomout,
};

/// Farthest-point samples of a mesh with their Voronoi cells and sample neighbourhoods: the
/// structure of [`local_nearest`].
#[derive(Clone, Debug)]
pub struct Sampling {
    /// Sample vertices ([`crate::search::farthest_points`] order).
    pub ids: Vec<u32>,
    /// Cell of every sample: `cell_vertices[cell_ptr[s]..cell_ptr[s + 1]]` are the vertices
    /// whose Euclidean-nearest sample is `s`, ascending.
    pub cell_ptr: Vec<usize>,
    /// Concatenated cells.
    pub cell_vertices: Vec<u32>,
    /// For every sample, the `neighbours` samples nearest to it in space (itself first).
    pub near: Vec<Vec<u32>>,
}

impl Sampling {
    /// Samples `mesh` at `n_samples` farthest points, assigns every vertex to its nearest sample
    /// and lists each sample's `neighbours` nearest samples. O(n s + s² log s).
    pub fn new(mesh: &TriMesh, n_samples: usize, neighbours: usize) -> Sampling {
        let (ids, owner) = farthest_points_with_owner(mesh, n_samples);
        let s = ids.len();
        let mut cell_ptr = vec![0usize; s + 1];
        for &o in &owner {
            cell_ptr[o as usize + 1] += 1;
        }
        for i in 0..s {
            cell_ptr[i + 1] += cell_ptr[i];
        }
        let mut fill = cell_ptr.clone();
        let mut cell_vertices = vec![0u32; owner.len()];
        for (v, &o) in owner.iter().enumerate() {
            cell_vertices[fill[o as usize]] = v as u32;
            fill[o as usize] += 1;
        }
        let p = mesh.positions();
        let m = neighbours.clamp(1, s.max(1));
        let near = (0..s)
            .into_par_iter()
            .map(|a| {
                let pa = p[ids[a] as usize];
                let mut d: Vec<(f64, u32)> = (0..s)
                    .map(|b| (dist(pa, p[ids[b] as usize]), b as u32))
                    .collect();
                let cmp = |x: &(f64, u32), y: &(f64, u32)| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1));
                if m < d.len() {
                    d.select_nth_unstable_by(m - 1, cmp);
                    d.truncate(m);
                }
                d.sort_by(cmp);
                d.into_iter().map(|x| x.1).collect()
            })
            .collect();
        Sampling {
            ids,
            cell_ptr,
            cell_vertices,
            near,
        }
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.ids.len()
    }

    /// Whether there are no samples (an empty mesh).
    pub fn is_empty(&self) -> bool {
        self.ids.is_empty()
    }

    /// The vertices of the cell of sample `s`.
    pub fn cell(&self, s: usize) -> &[u32] {
        &self.cell_vertices[self.cell_ptr[s]..self.cell_ptr[s + 1]]
    }
}

/// For every row `i` of `query` (the vertices of the mesh sampled by `qs`), the nearest row of
/// `data` (vertices of the mesh sampled by `ds`) among the vertices of the cells of
/// `ds.near[guess[s]]`, `s` the sample whose cell holds `i` (`guess`: query sample → data
/// sample, e.g. a sampled point map). Exact double-precision nearest neighbour within that
/// candidate set (ties: smallest index). O(Σ_s |cell_s| · |candidates_s| · d), parallel over
/// the query cells, deterministic.
///
/// # Errors
/// [`FmapError::InvalidArgument`] for inconsistent sizes, or a query cell whose candidate
/// cells hold no vertex (a hand-built [`Sampling`]).
pub fn local_nearest(
    query: MatRef<'_, f64>,
    data: MatRef<'_, f64>,
    qs: &Sampling,
    ds: &Sampling,
    guess: &[u32],
) -> Result<Vec<u32>> {
    if query.ncols() != data.ncols()
        || query.nrows() != qs.cell_vertices.len()
        || data.nrows() != ds.cell_vertices.len()
        || guess.len() != qs.len()
        || guess.iter().any(|&g| g as usize >= ds.len())
    {
        return Err(FmapError::InvalidArgument(format!(
            "local_nearest: query {}×{} over {} sampled vertices, data {}×{} over {}, {} guesses \
             for {} samples (of {} data samples)",
            query.nrows(),
            query.ncols(),
            qs.cell_vertices.len(),
            data.nrows(),
            data.ncols(),
            ds.cell_vertices.len(),
            guess.len(),
            qs.len(),
            ds.len()
        )));
    }
    let d = query.ncols();
    // the data rows prepared once (f32 copy, norms), each cell's candidates gathered from them
    let prepared = Prepared::new(data);
    let per_cell: Vec<Result<(Vec<u32>, Vec<u32>)>> = (0..qs.len())
        .into_par_iter()
        .map(|s| {
            let rows = qs.cell(s);
            if rows.is_empty() {
                return Ok((Vec::new(), Vec::new()));
            }
            let mut cand: Vec<u32> = ds.near[guess[s] as usize]
                .iter()
                .flat_map(|&t| ds.cell(t as usize).iter().copied())
                .collect();
            if cand.is_empty() {
                return Err(FmapError::InvalidArgument(format!(
                    "local_nearest: no data vertex in the cells around data sample {}",
                    guess[s]
                )));
            }
            cand.sort_unstable();
            let q = Mat::from_fn(rows.len(), d, |i, c| query[(rows[i] as usize, c)]);
            Ok((rows.to_vec(), prepared.nearest_among(q.as_ref(), &cand)))
        })
        .collect();
    let mut out = vec![0u32; query.nrows()];
    for r in per_cell {
        let (rows, img) = r?;
        for (v, j) in rows.into_iter().zip(img) {
            out[v as usize] = j;
        }
    }
    Ok(out)
}

/// Basis rows of `b` at the samples (s × k, all eigenpairs).
fn rows_at(b: &Basis, ids: &[u32]) -> Mat<f64> {
    rows_of(b.vectors.as_ref(), ids)
}

/// The rows `ids` of `m`.
fn rows_of(m: MatRef<'_, f64>, ids: &[u32]) -> Mat<f64> {
    Mat::from_fn(ids.len(), m.ncols(), |i, c| m[(ids[i] as usize, c)])
}

/// Whether [`zoomout_auto`] takes the sub-sampled path for these vertex counts.
pub fn uses_sampled_zoomout(n_src: usize, n_tgt: usize, opts: &ZoomOutOptions) -> bool {
    n_src.max(n_tgt) > opts.sampled_above && opts.n_samples >= 8
}

/// ZoomOut that scales: [`zoomout`](crate::zoomout) (exact, all-against-all point maps) up to
/// [`ZoomOutOptions::sampled_above`] vertices, the sub-sampled ZoomOut ([`zoomout_sampled`])
/// above. Same inputs and outputs as [`zoomout`](crate::zoomout).
///
/// # Errors
/// As [`zoomout`](crate::zoomout) / [`zoomout_sampled`].
pub fn zoomout_auto(
    fm: &FunctionalMap,
    src: (&TriMesh, &Basis),
    tgt: (&TriMesh, &Basis),
    opts: &ZoomOutOptions,
) -> Result<(FunctionalMap, Vec<u32>)> {
    zoomout_auto_with_descriptors(fm, src, tgt, None, opts)
}

/// [`zoomout_auto`] with the shapes' descriptors for a [`ZoomOutOptions::descriptor_guide`]:
/// [`zoomout_with_descriptors`] on the exact path, [`zoomout_sampled_with_descriptors`] on the
/// sub-sampled one.
///
/// # Errors
/// As those two.
pub fn zoomout_auto_with_descriptors(
    fm: &FunctionalMap,
    src: (&TriMesh, &Basis),
    tgt: (&TriMesh, &Basis),
    descriptors: Option<(MatRef<'_, f64>, MatRef<'_, f64>)>,
    opts: &ZoomOutOptions,
) -> Result<(FunctionalMap, Vec<u32>)> {
    if uses_sampled_zoomout(src.1.n(), tgt.1.n(), opts) && fm.k_source() == fm.k_target() {
        zoomout_sampled_with_descriptors(fm, src, tgt, descriptors, opts)
    } else {
        zoomout_with_descriptors(fm, src.1, tgt.1, descriptors, opts)
    }
}

/// The sub-sampled ZoomOut (Melzi et al. 2019, §5): from the square map `fm`, sizes grow by
/// `opts.step` up to `opts.k_final` exactly as [`zoomout`](crate::zoomout) does, but each point map is searched
/// among `opts.n_samples` farthest-point samples per shape (pyFM's rule) and each map is the
/// least-squares fit `C = (Φ_s⁺ Ψ[map])ᵀ` on the source samples; the final map's point map is
/// computed at full resolution by [`local_nearest`] around the final sample map. The steps from
/// [`ZoomOutOptions::bijective_from`] on also fit the inverse sample map. Cost:
/// O(n s) sampling, O(s² k) per iteration, O(n c k) for the final map (c ≈ `local_cells` ×
/// the mean cell size): linear in the vertex count.
///
/// # Errors
/// [`FmapError::InvalidArgument`] for a non-square map, `step = 0`, a size beyond the bases,
/// fewer than 8 samples or a [`ZoomOutOptions::descriptor_guide`] (use
/// [`zoomout_sampled_with_descriptors`]); [`FmapError::LinearAlgebra`] when the sample basis is
/// rank-deficient (too few samples for `k_final`).
pub fn zoomout_sampled(
    fm: &FunctionalMap,
    src: (&TriMesh, &Basis),
    tgt: (&TriMesh, &Basis),
    opts: &ZoomOutOptions,
) -> Result<(FunctionalMap, Vec<u32>)> {
    zoomout_sampled_with_descriptors(fm, src, tgt, None, opts)
}

/// [`zoomout_sampled`] whose point maps follow [`ZoomOutOptions::descriptor_guide`] (the
/// sub-sampled form of [`crate::zoomout_with_descriptors`]): the sample point maps (and inverse
/// maps) of the steps from the guide's size on, and the final full-resolution point map when
/// ZoomOut ends there, are searched in the joint space of the embedding and the descriptor
/// rows scaled as [`crate::DescriptorGuide`] says. Without a guide in `opts` the descriptors
/// are not read and this is [`zoomout_sampled`], bit for bit.
///
/// # Errors
/// As [`zoomout_sampled`]; [`FmapError::InvalidArgument`] when a guide is set and
/// `descriptors` is `None` or of the wrong shape, or the weight is negative or not finite.
pub fn zoomout_sampled_with_descriptors(
    fm: &FunctionalMap,
    src: (&TriMesh, &Basis),
    tgt: (&TriMesh, &Basis),
    descriptors: Option<(MatRef<'_, f64>, MatRef<'_, f64>)>,
    opts: &ZoomOutOptions,
) -> Result<(FunctionalMap, Vec<u32>)> {
    let (ms, bs) = src;
    let (mt, bt) = tgt;
    if opts.step == 0 {
        return Err(FmapError::InvalidArgument(
            "zoomout: step must be ≥ 1".into(),
        ));
    }
    let k0 = fm.k_source();
    if fm.k_target() != k0 {
        return Err(FmapError::InvalidArgument(format!(
            "sampled zoomout needs a square map, got {}×{k0}",
            fm.k_target()
        )));
    }
    let k_end = opts.reached_size(k0);
    if k_end > bs.k() || k_end > bt.k() || ms.n_vertices() != bs.n() || mt.n_vertices() != bt.n() {
        return Err(FmapError::InvalidArgument(format!(
            "sampled zoomout to {k_end} on bases of {} and {} eigenpairs over {} and {} \
             vertices (meshes of {} and {})",
            bs.k(),
            bt.k(),
            bs.n(),
            bt.n(),
            ms.n_vertices(),
            mt.n_vertices()
        )));
    }
    if opts.n_samples < 8 {
        return Err(FmapError::InvalidArgument(format!(
            "sampled zoomout needs at least 8 samples, got {}",
            opts.n_samples
        )));
    }
    let guide = guide_blocks(opts, descriptors, bs, bt, k_end)?;
    let ss = Sampling::new(ms, opts.n_samples, opts.local_cells);
    let ts = Sampling::new(mt, opts.n_samples, opts.local_cells);
    let mut s_src = Sampled::basis_only(ss.ids.clone(), rows_at(bs, &ss.ids));
    let mut s_tgt = Sampled::basis_only(ts.ids.clone(), rows_at(bt, &ts.ids));
    if let Some(g) = &guide {
        s_src.descr = rows_of(g.source.as_ref(), &ss.ids);
        s_tgt.descr = rows_of(g.target.as_ref(), &ts.ids);
    }
    let mut pinv = Pinv::new();
    let bijective = opts.bijective_from.filter(|&b| b < k_end);
    let guided = guide.as_ref().map(|g| g.from).filter(|&g| g <= k_end);
    let (c, sample_map) = if bijective.is_some() || guided.is_some() {
        thresholded_sampled_zoomout(
            fm.c.clone(),
            (&s_src, &s_tgt),
            &mut pinv,
            (k_end, opts.step),
            bijective,
            guided,
        )?
    } else {
        sampled_zoomout(
            fm.c.as_ref(),
            &s_src,
            &s_tgt,
            &mut pinv,
            k_end,
            0,
            opts.step,
            MapWeights::default(),
            None,
        )?
    };
    let k = c.k_source();
    // pyFM's rule at full resolution: source vertex i → the target vertex whose pulled-back
    // delta (Ψ C)[j] is nearest to Φ[i] (with the descriptor rows appended when guided)
    let emb_t = mat_mul(bt.vectors.as_ref().subcols(0, k), c.c.as_ref());
    let phi_s = bs.vectors.as_ref().subcols(0, k);
    let map = match guide.as_ref().and_then(|g| g.at(k)) {
        Some((ds, dt)) => local_nearest(
            hcat(phi_s, ds).as_ref(),
            hcat(emb_t.as_ref(), dt).as_ref(),
            &ss,
            &ts,
            &sample_map,
        )?,
        None => local_nearest(phi_s, emb_t.as_ref(), &ss, &ts, &sample_map)?,
    };
    Ok((c, map))
}

/// The sampled ZoomOut iteration of [`zoomout_sampled`] with thresholds: the steps from size
/// `bijective` on are bijective ([`ZoomOutOptions::bijective_from`]: the next map is the mean
/// of the least-squares fit of the sample map on the source samples and the transposed fit of
/// the inverse sample map on the target samples, `Ψ_s C ≈ Φ_s[T⁻¹]`), and the point maps of
/// the steps from size `guided` on, and the final sample map when `k_end` is at least that, are
/// searched with the samples' (already scaled) descriptor rows appended
/// ([`ZoomOutOptions::descriptor_guide`]). Returns the map at `k_end` and its sample point map.
/// O(s² k) per step, twice that for a bijective one.
fn thresholded_sampled_zoomout(
    mut c: Mat<f64>,
    (src, tgt): (&Sampled, &Sampled),
    pinv_src: &mut Pinv,
    (k_end, step): (usize, usize),
    bijective: Option<usize>,
    guided: Option<usize>,
) -> Result<(FunctionalMap, Vec<u32>)> {
    let weights = |k: usize| MapWeights {
        descr: if guided.is_some_and(|g| k >= g) {
            1.0
        } else {
            0.0
        },
        chiral: 0.0,
    };
    let mut pinv_tgt = Pinv::new();
    let mut k = c.ncols();
    while k < k_end {
        let inverse = bijective.is_some_and(|b| k >= b);
        let (map, inv) = sample_maps(c.as_ref(), src, tgt, weights(k), inverse)?;
        k = (k + step).min(k_end);
        c = fit(&map, src, tgt, pinv_src, k)?;
        if let Some(inv) = inv {
            let back = fit(&inv, tgt, src, &mut pinv_tgt, k)?;
            c = Mat::from_fn(k, k, |i, j| 0.5 * (c[(i, j)] + back[(j, i)]));
        }
    }
    let map = sample_map(c.as_ref(), src, tgt, weights(k))?;
    Ok((FunctionalMap::new(c), map))
}

/// The inverse point map of `c` (`k_t × k_s`) by the spatial map's rule
/// ([`coupling`-style](crate::map::point_map)): target vertex `a` → the source vertex `b`
/// minimizing `‖Ψ[a, :k_t] − (Φ[:, :k_s] Cᵀ)[b]‖`, searched exactly among the samples first
/// (`n_samples` per shape) and then locally at full resolution ([`local_nearest`]). Linear in
/// the vertex counts; for meshes below the sampling threshold use the exact search.
///
/// # Errors
/// [`FmapError::InvalidArgument`] for a map larger than the bases, fewer than 8 samples or
/// inconsistent mesh and basis sizes.
pub fn inverse_point_map_sampled(
    c: MatRef<'_, f64>,
    src: (&TriMesh, &Basis),
    tgt: (&TriMesh, &Basis),
    n_samples: usize,
    local_cells: usize,
) -> Result<Vec<u32>> {
    let (ms, bs) = src;
    let (mt, bt) = tgt;
    let (kt, ks) = (c.nrows(), c.ncols());
    if ks > bs.k() || kt > bt.k() || ms.n_vertices() != bs.n() || mt.n_vertices() != bt.n() {
        return Err(FmapError::InvalidArgument(format!(
            "inverse map: a {kt}×{ks} map on bases of {} and {} eigenpairs",
            bs.k(),
            bt.k()
        )));
    }
    if n_samples < 8 {
        return Err(FmapError::InvalidArgument(format!(
            "inverse map: at least 8 samples needed, got {n_samples}"
        )));
    }
    let ss = Sampling::new(ms, n_samples, local_cells);
    let ts = Sampling::new(mt, n_samples, local_cells);
    // transported source embedding X = Φ Cᵀ (n × k_t)
    let x = mat_mul(bs.vectors.as_ref().subcols(0, ks), c.transpose());
    let psi = bt.vectors.as_ref().subcols(0, kt);
    let xs = Mat::from_fn(ss.len(), kt, |i, j| x[(ss.ids[i] as usize, j)]);
    let ps = Mat::from_fn(ts.len(), kt, |i, j| psi[(ts.ids[i] as usize, j)]);
    let guess = nearest_neighbors(ps.as_ref(), xs.as_ref())?;
    local_nearest(psi, x.as_ref(), &ts, &ss, &guess)
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::linalg::solvers::SolveLstsq;

    /// Deterministic values in (−1, 1).
    fn lcg(seed: &mut u64) -> f64 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((*seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }

    /// Unstructured sample bases (60 source, 50 target samples, 12 columns) and an 8 × 8 start
    /// far from orthogonal, drawn from `seed`.
    fn unstructured_samples(seed: &mut u64) -> (Mat<f64>, Mat<f64>, Mat<f64>) {
        let phi = Mat::from_fn(60, 12, |_, _| lcg(seed));
        let psi = Mat::from_fn(50, 12, |_, _| lcg(seed));
        let c0 = Mat::from_fn(8, 8, |i, j| f64::from(u8::from(i == j)) + 0.4 * lcg(seed));
        (phi, psi, c0)
    }

    /// The least-squares solution of `a x = b` by QR (independent of [`Pinv`]'s normal
    /// equations).
    fn lstsq(a: MatRef<'_, f64>, b: MatRef<'_, f64>) -> Mat<f64> {
        a.qr().solve_lstsq(b)
    }

    #[test]
    fn a_sampled_bijective_step_is_the_mean_of_the_two_least_squares_fits() {
        // unstructured sample bases (60 source, 50 target samples, 12 columns) and a start
        // far from orthogonal: the forward and inverse fits differ, and a transposition or
        // a swapped role would show
        let mut seed = 3;
        let (phi, psi, c0) = unstructured_samples(&mut seed);
        let src = Sampled::basis_only((0..60).collect(), phi.clone());
        let tgt = Sampled::basis_only((0..50).collect(), psi.clone());
        let (k0, k1) = (8, 11);
        let mut pinv = Pinv::new();
        let (c, map) = thresholded_sampled_zoomout(
            c0.clone(),
            (&src, &tgt),
            &mut pinv,
            (k1, 3),
            Some(k0),
            None,
        )
        .unwrap();
        // by hand: T from Φ_s against Ψ_t C, T⁻¹ the other way, in the same embedding
        let emb = mat_mul(psi.as_ref().subcols(0, k0), c0.as_ref());
        let fwd =
            crate::nearest_neighbors_exhaustive(phi.as_ref().subcols(0, k0), emb.as_ref()).unwrap();
        let inv =
            crate::nearest_neighbors_exhaustive(emb.as_ref(), phi.as_ref().subcols(0, k0)).unwrap();
        // forward: Φ_s Cᵀ ≈ Ψ_t[T]; inverse: Ψ_t C ≈ Φ_s[T⁻¹] (both k1 × k1)
        let psi_t = Mat::from_fn(60, k1, |i, j| psi[(fwd[i] as usize, j)]);
        let c_fwd = lstsq(phi.as_ref().subcols(0, k1), psi_t.as_ref());
        let phi_inv = Mat::from_fn(50, k1, |i, j| phi[(inv[i] as usize, j)]);
        let c_inv = lstsq(psi.as_ref().subcols(0, k1), phi_inv.as_ref());
        let mut worst = 0.0f64;
        let mut gap = 0.0f64;
        for a in 0..k1 {
            for b in 0..k1 {
                let want = 0.5 * (c_fwd[(b, a)] + c_inv[(a, b)]);
                worst = worst.max((c.c[(a, b)] - want).abs());
                gap = gap.max((c_fwd[(b, a)] - c_inv[(a, b)]).abs());
            }
        }
        assert!(worst < 1e-10, "largest deviation {worst:e}");
        assert!(
            gap > 1e-2,
            "the two fits agree ({gap:e}): the test would not see a swap"
        );
        // the sample map returned is the forward map of the returned functional map
        let emb1 = mat_mul(psi.as_ref().subcols(0, k1), c.c.as_ref());
        let want_map =
            crate::nearest_neighbors_exhaustive(phi.as_ref().subcols(0, k1), emb1.as_ref())
                .unwrap();
        assert_eq!(map, want_map);
    }

    #[test]
    fn a_sampled_guided_step_searches_the_joint_space() {
        // descriptor rows (already scaled) appended to both sides of the sample searches from
        // the guide's size on: one bijective and guided step against the joint brute force
        let mut seed = 5;
        let (phi, psi, c0) = unstructured_samples(&mut seed);
        let mut src = Sampled::basis_only((0..60).collect(), phi.clone());
        let mut tgt = Sampled::basis_only((0..50).collect(), psi.clone());
        src.descr = Mat::from_fn(60, 3, |_, _| lcg(&mut seed));
        tgt.descr = Mat::from_fn(50, 3, |_, _| lcg(&mut seed));
        let (k0, k1) = (8, 11);
        let run = |guided: Option<usize>| {
            let mut pinv = Pinv::new();
            thresholded_sampled_zoomout(
                c0.clone(),
                (&src, &tgt),
                &mut pinv,
                (k1, 3),
                Some(k0),
                guided,
            )
            .unwrap()
        };
        let (c, map) = run(Some(k0));
        let joint = |a: MatRef<'_, f64>, d: &Mat<f64>| hcat(a, d.as_ref());
        let emb = mat_mul(psi.as_ref().subcols(0, k0), c0.as_ref());
        let q = joint(phi.as_ref().subcols(0, k0), &src.descr);
        let d = joint(emb.as_ref(), &tgt.descr);
        let fwd = crate::nearest_neighbors_exhaustive(q.as_ref(), d.as_ref()).unwrap();
        let inv = crate::nearest_neighbors_exhaustive(d.as_ref(), q.as_ref()).unwrap();
        let psi_t = Mat::from_fn(60, k1, |i, j| psi[(fwd[i] as usize, j)]);
        let c_fwd = lstsq(phi.as_ref().subcols(0, k1), psi_t.as_ref());
        let phi_inv = Mat::from_fn(50, k1, |i, j| phi[(inv[i] as usize, j)]);
        let c_inv = lstsq(psi.as_ref().subcols(0, k1), phi_inv.as_ref());
        let mut worst = 0.0f64;
        for a in 0..k1 {
            for b in 0..k1 {
                let want = 0.5 * (c_fwd[(b, a)] + c_inv[(a, b)]);
                worst = worst.max((c.c[(a, b)] - want).abs());
            }
        }
        assert!(worst < 1e-10, "largest deviation {worst:e}");
        let emb1 = mat_mul(psi.as_ref().subcols(0, k1), c.c.as_ref());
        let want_map = crate::nearest_neighbors_exhaustive(
            joint(phi.as_ref().subcols(0, k1), &src.descr).as_ref(),
            joint(emb1.as_ref(), &tgt.descr).as_ref(),
        )
        .unwrap();
        assert_eq!(map, want_map);
        // the guide changes the run; a guide beyond k_end is the unguided run, bit for bit
        let (c_plain, map_plain) = run(None);
        assert!(c_plain.c != c.c || map_plain != map);
        let (c_late, map_late) = run(Some(k1 + 1));
        assert_eq!(c_late.c, c_plain.c);
        assert_eq!(map_late, map_plain);
    }
}
