//! The top-level entry point [`spatial_map`]: support, energy, initial point, FISTA, maps out.
//! Its options are in `options.rs`, its result in `output.rs`.

use std::sync::Arc;
use std::time::Instant;

use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, MatRef, Par};
use meshio::TriMesh;
use optim::{
    IterLog, MultiSimplexProjection, Projection, SparsePattern, TransportProjection, fista,
    sinkhorn_scale,
};

use crate::error::{CouplingError, Result};
use crate::geometry::{GeodesicKernel, ShapeGeometry};
use crate::maps::{SubVertexRule, assigned_vertex_map, sub_vertex_map, vertex_map};
use crate::options::{
    Constraints, InitOptions, Initialization, SpatialMapOptions, SubVertexMethod,
};
use crate::output::{SpatialMap, SpatialMapReport, StageTimings};
use crate::readout::spectral_sub_vertex_map;
use crate::support::{Support, build_support};
use crate::terms::{DataTerm, DistortionTerm, Energy, HingeTerm, VarianceSide, VarianceTerm};

fn check_finite(what: &'static str, m: MatRef<'_, f64>) -> Result<()> {
    for j in 0..m.ncols() {
        for i in 0..m.nrows() {
            if !m[(i, j)].is_finite() {
                return Err(CouplingError::InvalidInput {
                    what,
                    reason: format!("entry ({i}, {j}) is not finite"),
                });
            }
        }
    }
    Ok(())
}

/// Row-major descriptor values with every column scaled to unit mass norm `Σ_x s_x f(x)² = 1`
/// (columns of zero norm are kept as zeros).
fn normalized_descriptors(d: MatRef<'_, f64>, s: &[f64]) -> Vec<f64> {
    let (n, q) = (d.nrows(), d.ncols());
    let mut out = vec![0.0; n * q];
    for j in 0..q {
        let nrm: f64 = (0..n)
            .map(|x| s[x] * d[(x, j)] * d[(x, j)])
            .sum::<f64>()
            .sqrt();
        let inv = if nrm > 0.0 { 1.0 / nrm } else { 0.0 };
        for x in 0..n {
            out[x * q + j] = d[(x, j)] * inv;
        }
    }
    out
}

/// Mass norms `(Σ_x s_x d(x, j)²)^{1/2}` of the columns of `d`.
fn column_norms(d: MatRef<'_, f64>, s: &[f64]) -> Vec<f64> {
    (0..d.ncols())
        .map(|j| {
            (0..d.nrows())
                .map(|x| s[x] * d[(x, j)] * d[(x, j)])
                .sum::<f64>()
                .sqrt()
        })
        .collect()
}

/// Row-major descriptor values with column j divided by `norms[j]` (zero norms give zeros).
fn scaled_descriptors(d: MatRef<'_, f64>, norms: &[f64]) -> Vec<f64> {
    let (n, q) = (d.nrows(), d.ncols());
    let mut out = vec![0.0; n * q];
    for (j, &nrm) in norms.iter().enumerate() {
        let inv = if nrm > 0.0 { 1.0 / nrm } else { 0.0 };
        for x in 0..n {
            out[x * q + j] = d[(x, j)] * inv;
        }
    }
    out
}

/// Rows per block of the nearest-neighbour products.
const NN_BLOCK: usize = 256;

/// For every target vertex `a`, the source vertex `b` minimizing `‖Ψ[a] − C Φ[b]ᵀ‖²`
/// (ties: smallest b), by blocks of target rows against all source rows (one GEMM per block).
/// O(m n k) time, O(NN_BLOCK · n) memory.
pub fn spectral_inverse_map(
    phi: MatRef<'_, f64>,
    psi: MatRef<'_, f64>,
    c: MatRef<'_, f64>,
) -> Vec<u32> {
    let (n, m) = (phi.nrows(), psi.nrows());
    // transported source embedding X = Φ Cᵀ (n × k_t)
    let mut x = Mat::<f64>::zeros(n, c.nrows());
    matmul(
        x.as_mut(),
        Accum::Replace,
        phi,
        c.transpose(),
        1.0,
        Par::Seq,
    );
    let xn: Vec<f64> = (0..n)
        .map(|b| (0..x.ncols()).map(|j| x[(b, j)] * x[(b, j)]).sum())
        .collect();
    let mut out = vec![0u32; m];
    let mut g = Mat::<f64>::zeros(NN_BLOCK.min(m), n);
    let mut start = 0;
    while start < m {
        let len = NN_BLOCK.min(m - start);
        let mut gb = g.as_mut().subrows_mut(0, len);
        matmul(
            gb.as_mut(),
            Accum::Replace,
            psi.subrows(start, len),
            x.transpose(),
            1.0,
            Par::Seq,
        );
        for i in 0..len {
            let mut best = (f64::INFINITY, 0u32);
            for b in 0..n {
                let d = xn[b] - 2.0 * gb[(i, b)];
                if d < best.0 {
                    best = (d, b as u32);
                }
            }
            out[start + i] = best.1;
        }
        start += len;
    }
    out
}

fn validate(opts: &SpatialMapOptions) -> Result<()> {
    let bad = |name, reason| Err(CouplingError::InvalidOptions { name, reason });
    for (name, w) in [
        ("w_data", opts.w_data),
        ("alpha", opts.alpha),
        ("beta1", opts.beta1),
        ("beta2", opts.beta2),
        ("gamma", opts.gamma),
        ("gamma_rows", opts.gamma_rows),
    ] {
        if !(w >= 0.0 && w.is_finite()) {
            return bad(name, "weights must be finite and >= 0");
        }
    }
    if !(opts.distance_factor >= opts.support.candidate_factor && opts.distance_factor.is_finite())
    {
        return bad(
            "distance_factor",
            "must be finite and >= support.candidate_factor",
        );
    }
    if !(opts.kernel_radius_edges > 0.0 && opts.kernel_radius_edges.is_finite()) {
        return bad("kernel_radius_edges", "must be finite and > 0");
    }
    if !(opts.kernel_sigma_ratio > 0.0 && opts.kernel_sigma_ratio.is_finite()) {
        return bad("kernel_sigma_ratio", "must be finite and > 0");
    }
    if !(opts.matched_penalty >= 0.0 && opts.matched_penalty.is_finite()) {
        return bad("matched_penalty", "must be finite and >= 0");
    }
    if !(0.0..=1.0).contains(&opts.matched_coverage) {
        return bad("matched_coverage", "must be in [0, 1]");
    }
    if opts.row_stages == 0 || !(opts.row_growth > 0.0 && opts.row_growth.is_finite()) {
        return bad(
            "row_stages/row_growth",
            "need >= 1 stage and a finite growth > 0",
        );
    }
    if let Some(l) = opts.large_support
        && (l.max_iter == 0 || !(l.lipschitz_shrink > 0.0 && l.lipschitz_shrink <= 1.0))
    {
        return bad(
            "large_support",
            "needs max_iter >= 1 and lipschitz_shrink in (0, 1]",
        );
    }
    if !(opts.init.floor > 0.0 && opts.init.floor.is_finite()) {
        return bad("init.floor", "must be finite and > 0");
    }
    if !(opts.init.proximity_edges >= 0.0 && opts.init.proximity_edges.is_finite()) {
        return bad("init.proximity_edges", "must be finite and >= 0");
    }
    Ok(())
}

/// Everything the energy needs, built once: geometry of both unit-area shapes, the support and
/// the terms. Exposed so benches and tests can evaluate the energy without optimizing.
pub struct Problem {
    /// Source geometry (unit area).
    pub source: ShapeGeometry,
    /// Target geometry (unit area).
    pub target: ShapeGeometry,
    /// The support and U₀.
    pub support: Support,
    /// The pattern (shared with the terms and projections).
    pub pattern: Arc<SparsePattern>,
    /// The weighted energy.
    pub energy: Energy,
    /// Kernel σ (area-normalized units).
    pub kernel_sigma: f64,
    /// Kernel R.
    pub kernel_radius: f64,
    /// Segments (target variance's columns, source variance's rows) in the Euclidean moment
    /// form ([`VarianceTerm::n_moment_segments`]; 0 for a variance with weight 0).
    pub variance_moment_segments: [usize; 2],
    /// Seconds spent in geometry, support and terms.
    pub timings: StageTimings,
}

impl Problem {
    /// Normalizes both meshes, computes their local geodesic distances, builds the support from
    /// the initialization and the energy terms. See [`spatial_map`] for the inputs.
    ///
    /// # Errors
    /// As [`spatial_map`].
    pub fn new(
        src: &TriMesh,
        tgt: &TriMesh,
        init: &Initialization<'_>,
        opts: &SpatialMapOptions,
    ) -> Result<Self> {
        validate(opts)?;
        let (n, m) = (src.n_vertices(), tgt.n_vertices());
        let dims_ok = init.source_basis.nrows() == n
            && init.target_basis.nrows() == m
            && init.fmap.ncols() <= init.source_basis.ncols()
            && init.fmap.nrows() <= init.target_basis.ncols()
            && init.fmap.ncols() > 0
            && init.fmap.nrows() > 0
            && init.source_descriptors.nrows() == n
            && init.target_descriptors.nrows() == m
            && init.source_descriptors.ncols() == init.target_descriptors.ncols()
            && init.source_descriptors.ncols() > 0;
        if !dims_ok {
            return Err(CouplingError::InvalidInput {
                what: "initialization",
                reason: format!(
                    "n = {n}, m = {m}; Φ {}×{}, Ψ {}×{}, C {}×{}, F {}×{}, G {}×{}",
                    init.source_basis.nrows(),
                    init.source_basis.ncols(),
                    init.target_basis.nrows(),
                    init.target_basis.ncols(),
                    init.fmap.nrows(),
                    init.fmap.ncols(),
                    init.source_descriptors.nrows(),
                    init.source_descriptors.ncols(),
                    init.target_descriptors.nrows(),
                    init.target_descriptors.ncols()
                ),
            });
        }
        for (what, mat) in [
            ("source_basis", init.source_basis),
            ("target_basis", init.target_basis),
            ("fmap", init.fmap),
            ("source_descriptors", init.source_descriptors),
            ("target_descriptors", init.target_descriptors),
        ] {
            check_finite(what, mat)?;
        }
        let mut timings = StageTimings::default();
        let t = Instant::now();
        let (tgt_u, tgt_norm) = tgt.normalized().map_err(|source| CouplingError::Mesh {
            which: "target",
            source,
        })?;
        // partial matching (§4.1): the part keeps its area share of the whole (it is scaled by
        // the whole's factor, not to unit area), so the covered rows of U s_N are ≈ 1
        let partial = opts.constraints == Constraints::Partial;
        let src_u = if partial {
            let area = src.total_area();
            if area.is_nan() || area <= 0.0 {
                return Err(CouplingError::InvalidInput {
                    what: "source",
                    reason: "zero area".into(),
                });
            }
            let c = src.centroid();
            let inv = 1.0 / tgt_norm.scale;
            src.map_positions(|p| {
                [
                    (p[0] - c[0]) * inv,
                    (p[1] - c[1]) * inv,
                    (p[2] - c[2]) * inv,
                ]
            })
            .map_err(|source| CouplingError::Mesh {
                which: "source",
                source,
            })?
        } else {
            src.normalized()
                .map_err(|source| CouplingError::Mesh {
                    which: "source",
                    source,
                })?
                .0
        };
        let h_n = src_u.mean_edge_length();
        let h_m = tgt_u.mean_edge_length();
        let kernel_radius = opts.kernel_radius_edges * 0.5 * (h_n + h_m);
        let kernel_sigma = opts.kernel_sigma_ratio * kernel_radius;
        let rho = |h: f64| {
            (opts.distance_factor * opts.support.radius_edges * h).max(kernel_radius * 1.000001)
        };
        let cap = |n: usize| {
            if n > opts.cap_above {
                opts.max_ball_vertices
            } else {
                usize::MAX
            }
        };
        let source = ShapeGeometry::with_cap(src_u, rho(h_n), cap(n), "source")?;
        let target = ShapeGeometry::with_cap(tgt_u, rho(h_m), cap(m), "target")?;
        timings.geometry = t.elapsed().as_secs_f64();

        let t = Instant::now();
        let ks = init.fmap.ncols();
        let kt = init.fmap.nrows();
        let mut psi_c = Mat::<f64>::zeros(m, ks);
        matmul(
            psi_c.as_mut(),
            Accum::Replace,
            init.target_basis.subcols(0, kt),
            init.fmap,
            1.0,
            Par::Seq,
        );
        let inverse = match init.inverse_map {
            Some(q) => q.to_vec(),
            None => spectral_inverse_map(
                init.source_basis.subcols(0, ks),
                init.target_basis.subcols(0, kt),
                init.fmap,
            ),
        };
        let support = build_support(
            &source,
            &target,
            init.source_basis.subcols(0, ks),
            psi_c.as_ref(),
            init.point_map,
            &inverse,
            &opts.support,
        )?;
        timings.support = t.elapsed().as_secs_f64();

        let t = Instant::now();
        let pattern = Arc::new(support.pattern.clone());
        let s_n = source.areas.clone();
        let s_m = target.areas.clone();
        let q = init.source_descriptors.ncols();
        // partial: both divided by the whole's column norms (equal values at corresponding
        // points stay equal); otherwise each shape's own
        let (f, g) = if partial {
            let norms = column_norms(init.target_descriptors, &s_m);
            (
                scaled_descriptors(init.source_descriptors, &norms),
                scaled_descriptors(init.target_descriptors, &norms),
            )
        } else {
            (
                normalized_descriptors(init.source_descriptors, &s_n),
                normalized_descriptors(init.target_descriptors, &s_m),
            )
        };
        let mut energy = Energy::new();
        energy.push(
            opts.w_data,
            Box::new(DataTerm::new(&pattern, &s_n, &s_m, &f, &g, q)?),
        );
        if opts.alpha > 0.0 {
            let k_n = GeodesicKernel::new(&source.distances, kernel_sigma, kernel_radius)?;
            let k_m = GeodesicKernel::new(&target.distances, kernel_sigma, kernel_radius)?;
            energy.push(
                opts.alpha,
                Box::new(DistortionTerm::new(
                    pattern.clone(),
                    s_n.clone(),
                    s_m.clone(),
                    k_n,
                    k_m,
                )?),
            );
        }
        // the two variances (eq. 18 on the target, eq. 19 on the source)
        let mut variance_moment_segments = [0usize; 2];
        for (i, (weight, side, geometry)) in [
            (opts.beta1, VarianceSide::Target, &target),
            (opts.beta2, VarianceSide::Source, &source),
        ]
        .into_iter()
        .enumerate()
        {
            if weight > 0.0 {
                let term = VarianceTerm::with_moments(
                    side,
                    &pattern,
                    &s_n,
                    &s_m,
                    &geometry.distances,
                    geometry.mesh.positions(),
                    opts.variance_exact_max,
                )?;
                variance_moment_segments[i] = term.n_moment_segments();
                energy.push(weight, Box::new(term));
            }
        }
        if opts.constraints == Constraints::Partial && opts.gamma > 0.0 {
            energy.push(
                opts.gamma,
                Box::new(HingeTerm::new(pattern.clone(), s_n.clone(), s_m.clone())?),
            );
        }
        timings.terms = t.elapsed().as_secs_f64();
        Ok(Self {
            source,
            target,
            support,
            pattern,
            energy,
            kernel_sigma,
            kernel_radius,
            variance_moment_segments,
            timings,
        })
    }

    /// The positive kernel of the initial point (see [`InitOptions`]), CSC order.
    pub fn initial_kernel(&self, init: &InitOptions) -> Vec<f64> {
        let p = &self.pattern;
        let w = init.proximity_edges * self.target.mean_edge;
        let mut k = vec![0.0; p.nnz()];
        for b in 0..p.ncols() {
            let r = p.col_range(b);
            let colmax = r
                .clone()
                .map(|q| self.support.u0[q])
                .fold(f64::NEG_INFINITY, f64::max);
            for q in r {
                let rel = if colmax > 0.0 {
                    (self.support.u0[q] / colmax).max(0.0)
                } else {
                    0.0
                };
                let prox = if w > 0.0 {
                    let d = self.support.dist_to_init[q];
                    (-d * d / (2.0 * w * w)).exp()
                } else {
                    1.0
                };
                // keep strictly positive even where the proximity factor underflows
                k[q] = ((init.floor + rel) * prox).max(1e-300);
            }
        }
        k
    }
}

/// Computes the spatial map (paper §4, eq. 20, or eq. 23, see [`Constraints`]) from `src` to
/// `tgt`: builds the support from the spectral initialization (§4.2), the energy
/// `w_data E_data + α E_dist + β₁ V_M + β₂ V_N (+ γ H)`, the initial point (U₀ on the support
/// made positive and Sinkhorn-scaled), minimizes with FISTA over the transport polytope (or the
/// multi-simplex), and extracts the vertex and sub-vertex maps. Both meshes are area-normalized
/// internally; every area-dependent output refers to the unit-area copies. `progress` is called
/// with every iteration's log line.
///
/// Cost: geometry O(n · ball_ρ log) per shape; one energy + gradient O(nnz × ball size);
/// memory O(nnz × support size) for the variance blocks; no dense m × n or n × n anywhere.
///
/// # Errors
/// [`CouplingError::InvalidInput`] (sizes, non-finite values, a point map out of range),
/// [`CouplingError::InvalidOptions`], [`CouplingError::Mesh`] (zero-area mesh),
/// [`CouplingError::Geodesics`], [`CouplingError::Projection`] (e.g. an infeasible support:
/// a target component that no image reaches), [`CouplingError::Optim`].
pub fn spatial_map(
    src: &TriMesh,
    tgt: &TriMesh,
    init: &Initialization<'_>,
    opts: &SpatialMapOptions,
    progress: Option<&mut dyn FnMut(&IterLog)>,
) -> Result<SpatialMap> {
    let t_total = Instant::now();
    let mut problem = Problem::new(src, tgt, init, opts)?;
    let mut timings = problem.timings;

    let t = Instant::now();
    let s_n = problem.source.areas.clone();
    let s_m = problem.target.areas.clone();
    let pattern = problem.pattern.clone();
    let kernel = problem.initial_kernel(&opts.init);
    let column_normalized = |mut x: Vec<f64>| {
        let rows = pattern.row_idx();
        for b in 0..pattern.ncols() {
            let r = pattern.col_range(b);
            let s: f64 = r.clone().map(|q| x[q] * s_m[rows[q] as usize]).sum();
            for q in r {
                x[q] /= s;
            }
        }
        x
    };
    let mut constraints = opts.constraints;
    let mut transport = None;
    let mut x0 = kernel.clone();
    if matches!(constraints, Constraints::Full | Constraints::Auto) {
        // any failure to find a feasible point on the support (empty row, unbalanced
        // component, Hall obstruction, no convergence) sends Auto to SoftRows
        let attempt =
            (|| -> std::result::Result<(TransportProjection, Vec<f64>), optim::ProjectionError> {
                let mut proj = TransportProjection::new(
                    pattern.clone(),
                    s_n.clone(),
                    s_m.clone(),
                    opts.transport,
                )?;
                let start = match sinkhorn_scale(&pattern, &s_n, &s_m, &kernel, &opts.init.sinkhorn)
                {
                    Ok(r) => r.values,
                    Err(optim::ProjectionError::NotConverged { .. }) => kernel.clone(),
                    Err(e) => return Err(e),
                };
                let mut x = vec![0.0; start.len()];
                proj.project(&start, &mut x)?;
                Ok((proj, x))
            })();
        match attempt {
            Ok((proj, x)) => {
                x0 = x;
                constraints = Constraints::Full;
                transport = Some(proj);
            }
            Err(e) if constraints == Constraints::Full => return Err(e.into()),
            Err(_) => constraints = Constraints::SoftRows,
        }
    }
    if constraints != Constraints::Full {
        x0 = column_normalized(kernel);
    }
    if constraints == Constraints::SoftRows && opts.gamma_rows > 0.0 {
        problem.energy.push(
            opts.gamma_rows,
            Box::new(HingeTerm::two_sided(
                pattern.clone(),
                s_n.clone(),
                s_m.clone(),
            )?),
        );
    }
    timings.init = t.elapsed().as_secs_f64();

    let t = Instant::now();
    let stages = if constraints == Constraints::SoftRows && opts.gamma_rows > 0.0 {
        opts.row_stages
    } else {
        1
    };
    let mut progress = progress;
    let mut x = x0;
    let mut log: Vec<IterLog> = Vec::new();
    let mut initial_energy = None;
    let mut res = None;
    let mut violation = 0.0;
    let mut schedule = opts.fista;
    if let Some(l) = opts.large_support
        && pattern.nnz() > l.above_entries
    {
        schedule.max_iter = l.max_iter;
        schedule.lipschitz_shrink = l.lipschitz_shrink;
    }
    for stage in 0..stages {
        let mut fopts = schedule;
        if stages > 1 {
            fopts.max_iter =
                schedule.max_iter / stages + usize::from(stage < schedule.max_iter % stages);
            problem.energy.set_weight(
                "row_mass",
                opts.gamma_rows * opts.row_growth.powi(stage as i32),
            );
        }
        if stage > 0 && opts.row_multipliers {
            problem.energy.update_multipliers(&x);
        }
        let offset = log.last().map_or(0, |l| l.iter);
        let t_offset = log.last().map_or(0.0, |l| l.seconds);
        let mut shifted = |l: &IterLog| {
            if stage > 0 && l.iter == 0 {
                return; // the previous stage's last line
            }
            if let Some(cb) = progress.as_deref_mut() {
                let mut l = l.clone();
                l.iter += offset;
                l.seconds += t_offset;
                cb(&l);
            }
        };
        let (mut r, v) = match transport.as_mut() {
            Some(proj) => {
                let r = fista(&mut problem.energy, proj, &x, &fopts, Some(&mut shifted))?;
                let v = proj.violation(&r.x);
                (r, v)
            }
            None => {
                let mut proj = MultiSimplexProjection::new(pattern.clone(), s_m.clone())?;
                let r = fista(
                    &mut problem.energy,
                    &mut proj,
                    &x,
                    &fopts,
                    Some(&mut shifted),
                )?;
                let v = proj.violation(&r.x);
                (r, v)
            }
        };
        // stage 0 contributes its starting point; later stages start where the last ended
        for mut l in r.log.iter().skip(usize::from(stage > 0)).cloned() {
            l.iter += offset;
            l.seconds += t_offset;
            log.push(l);
        }
        x = std::mem::take(&mut r.x); // the next stage's start, and the result after the last
        violation = v;
        initial_energy.get_or_insert(r.initial_energy);
        res = Some(r);
    }
    let mut res = res.expect("at least one stage");
    res.x = x;
    res.initial_energy = initial_energy.expect("at least one stage");
    res.iterations = log.last().map_or(0, |l| l.iter);
    res.log = log;
    let row_residual = optim::transport_polytope_violation(&pattern, &s_n, &s_m, &res.x);
    timings.optimize = t.elapsed().as_secs_f64();

    let t = Instant::now();
    let vmap = vertex_map(&pattern, &res.x, &s_m);
    let rule = match opts.sub_vertex {
        SubVertexMethod::HeaviestFace => SubVertexRule::HeaviestFace,
        SubVertexMethod::ProjectedMean | SubVertexMethod::Spectral => {
            SubVertexRule::ProjectedMean {
                cluster_radius: problem.support.stats.radius_target,
            }
        }
    };
    let coupled = sub_vertex_map(
        &pattern,
        &res.x,
        &s_m,
        &problem.target.mesh,
        &problem.target.distances,
        rule,
    );
    // the spectral read-off is not measured on parts; where it cannot be made (a degenerate
    // basis), the coupling's own points are kept and the report says so
    let spectral =
        opts.sub_vertex == SubVertexMethod::Spectral && constraints != Constraints::Partial;
    let h_m = problem.target.mean_edge;
    // the read-off and the one-to-one rounding are independent: side by side when threads allow
    let read_off = || match spectral {
        true => match spectral_sub_vertex_map(
            init.source_basis,
            init.target_basis,
            init.fmap.ncols(),
            init.fmap.nrows(),
            &vmap,
            Some(&s_n),
            &problem.target.mesh,
            1,
        ) {
            Ok(points) => (points, SubVertexMethod::Spectral),
            Err(_) => (coupled.clone(), SubVertexMethod::ProjectedMean),
        },
        false if opts.sub_vertex == SubVertexMethod::Spectral => {
            (coupled.clone(), SubVertexMethod::ProjectedMean)
        }
        false => (coupled.clone(), opts.sub_vertex),
    };
    let one_to_one = || {
        assigned_vertex_map(
            &coupled,
            &problem.target.mesh,
            &problem.target.distances,
            opts.matched_penalty * h_m * h_m,
            opts.matched_coverage,
        )
    };
    let ((sub, readout), matched) = rayon::join(read_off, one_to_one);
    timings.extract = t.elapsed().as_secs_f64();
    timings.total = t_total.elapsed().as_secs_f64();
    let report = SpatialMapReport {
        support: problem.support.stats.clone(),
        initial_energy: res.initial_energy,
        energy: res.energy,
        iterations: res.iterations,
        fista_max_iter: schedule.max_iter,
        stop: res.stop,
        constraints,
        sub_vertex: readout,
        violation,
        transport_violation: row_residual,
        weights: problem
            .energy
            .weights()
            .into_iter()
            .map(|(k, w)| (k.to_string(), w))
            .collect(),
        kernel_sigma: problem.kernel_sigma,
        kernel_radius: problem.kernel_radius,
        distance_radius: problem.target.distances.radius(),
        capped_balls: [
            problem.source.distances.capped_rows(),
            problem.target.distances.capped_rows(),
        ],
        variance_moment_segments: problem.variance_moment_segments,
        log: res.log,
        matched_penalty: matched.penalty / (h_m * h_m),
        matched_coverage: matched.coverage,
        timings,
    };
    Ok(SpatialMap {
        pattern,
        coupling: res.x,
        target_areas: s_m,
        source_areas: s_n,
        vertex_map: vmap,
        matched_vertex_map: matched.map,
        sub_vertex_map: sub,
        report,
    })
}
