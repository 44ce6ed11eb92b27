//! The one-call pipeline: normalize, eigenbases, WKS, (sparse matches), functional map, point
//! map, refinement.

use std::time::Instant;

use faer::Mat;
use meshio::{Normalization, TriMesh};
use serde::{Deserialize, Serialize};
use spectral::{Basis, EigOptions, Laplacian, LaplacianKind, SpectralError, WksOptions};

use crate::energy::{FmapOptions, FmapProblem, ShapeData, SolveStats};
use crate::error::{FmapError, Result};
use crate::map::{FunctionalMap, P2pRule, point_map};
use crate::matching::{MatcherOptions, game_theoretic_matches};
use crate::refine::{CpdOptions, IcpOptions, ZoomOutOptions, cpd, icp};
use crate::scale::zoomout_auto_with_descriptors;
use crate::search::{SearchOptions, SearchReport, search};

/// A shape prepared for matching: its unit-area copy, eigenbasis and descriptors.
#[derive(Clone, Debug)]
pub struct PreparedShape {
    /// The area-normalized mesh (unit total area, centered) everything is computed on.
    pub mesh: TriMesh,
    /// How `mesh` was obtained from the input (`scale`, `translation`).
    pub normalization: Normalization,
    /// Eigenbasis of `mesh` (M-orthonormal, `PipelineOptions::n_eigen` pairs).
    pub basis: Basis,
    /// WKS descriptors of `mesh` (n × q).
    pub descriptors: Mat<f64>,
    /// The Laplacian `basis` is an eigenbasis of (see [`PipelineOptions::laplacian`]).
    pub laplacian: LaplacianKind,
    /// Why [`LaplacianChoice::Auto`] chose the robust Laplacian (`None` when it did not).
    pub laplacian_reason: Option<String>,
}

/// Which Laplace–Beltrami discretization [`PreparedShape::new`] computes the eigenbasis of.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum LaplacianChoice {
    /// The cotangent Laplacian, unless it is unusable on the mesh: a face it has to skip as
    /// degenerate ([`spectral::DEGENERATE_FACE_RATIO`]: a needle or zero-area triangle), a
    /// vertex of zero lumped mass, or a failed eigensolve (factorization, convergence); the
    /// robust one then, with the reason recorded in [`PreparedShape::laplacian_reason`]. On
    /// every mesh where the cotangent Laplacian works this is [`LaplacianChoice::Cotangent`],
    /// bit for bit (default).
    #[default]
    Auto,
    /// Always the cotangent Laplacian ([`LaplacianKind::Cotangent`]).
    Cotangent,
    /// Always the robust (intrinsic Delaunay, mollified) Laplacian ([`LaplacianKind::Robust`]).
    Robust,
}

/// The eigenbasis of `mesh` under `opts.laplacian`, the kind used and why it was robust.
pub(crate) fn eigenbasis(
    mesh: &TriMesh,
    opts: &PipelineOptions,
) -> Result<(Basis, LaplacianKind, Option<String>)> {
    let robust = |reason: Option<String>| -> Result<(Basis, LaplacianKind, Option<String>)> {
        let lap = Laplacian::new(mesh, LaplacianKind::Robust)?;
        let basis = spectral::eigs(&lap, opts.n_eigen, &opts.eig)?;
        Ok((basis, LaplacianKind::Robust, reason))
    };
    match opts.laplacian {
        LaplacianChoice::Cotangent => Ok((
            spectral::basis(mesh, opts.n_eigen, &opts.eig)?,
            LaplacianKind::Cotangent,
            None,
        )),
        LaplacianChoice::Robust => robust(None),
        LaplacianChoice::Auto => {
            let d = spectral::diagnose(mesh);
            if d.degenerate_faces > 0 || d.zero_mass_vertices > 0 {
                return robust(Some(format!(
                    "the cotangent Laplacian is unusable: {} degenerate (needle or zero-area) \
                     faces, {} vertices of zero mass",
                    d.degenerate_faces, d.zero_mass_vertices
                )));
            }
            match spectral::basis(mesh, opts.n_eigen, &opts.eig) {
                Ok(b) => Ok((b, LaplacianKind::Cotangent, None)),
                Err(e @ (SpectralError::InvalidArgument(_) | SpectralError::EmptyMesh)) => {
                    Err(e.into())
                }
                Err(e) => robust(Some(format!(
                    "the cotangent Laplacian's eigensolve failed: {e}"
                ))),
            }
        }
    }
}

impl PreparedShape {
    /// Normalizes `mesh`, computes `n_eigen` eigenpairs (of the Laplacian chosen by
    /// [`PipelineOptions::laplacian`]) and the WKS descriptors.
    ///
    /// # Errors
    /// Mesh normalization (zero area), eigensolver and descriptor failures.
    pub fn new(mesh: &TriMesh, opts: &PipelineOptions) -> Result<(Self, f64, f64)> {
        let t = Instant::now();
        let (unit, normalization) = mesh.normalized()?;
        let (basis, laplacian, laplacian_reason) = eigenbasis(&unit, opts)?;
        let t_eig = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let descriptors = spectral::wks(&basis, &opts.wks)?;
        let t_descr = t.elapsed().as_secs_f64();
        Ok((
            PreparedShape {
                mesh: unit,
                normalization,
                basis,
                descriptors,
                laplacian,
                laplacian_reason,
            },
            t_eig,
            t_descr,
        ))
    }

    pub(crate) fn data(&self) -> ShapeData<'_> {
        ShapeData {
            basis: &self.basis,
            mesh: &self.mesh,
            descriptors: self.descriptors.as_ref(),
        }
    }
}

/// The matching methods the paper compares (§5 "Comparisons").
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Method {
    /// Classical functional map (Ovsjanikov et al. 2012): descriptor preservation + Laplacian
    /// commutativity only ([`PipelineOptions::fm_plain`]), k = `k`, nearest-neighbour point map.
    Fm,
    /// ICP refinement ([`icp`]) of the [`Method::Idpc`] map.
    FmIcp,
    /// Descriptor preservation via commutativity (Nogneng & Ovsjanikov 2017) with orientation
    /// (Ren et al. 2018): [`PipelineOptions::fm_full`], the reference pipeline's "fm" map.
    Idpc,
    /// Coherent point drift refinement (Rodolà et al. 2015) of the [`Method::Idpc`] map.
    Cpd,
    /// ZoomOut (Melzi et al. 2019) from the robust initialization ([`crate::search`],
    /// [`PipelineOptions::search`]), or from a fresh `k_zoomout_start` map with `fm_full` when
    /// the search is off or landmarks are given.
    ZoomOut,
}

impl Method {
    /// Lower-case name used in file names (`fm`, `fm_icp`, `idpc`, `cpd`, `zoomout`).
    pub fn name(&self) -> &'static str {
        match self {
            Method::Fm => "fm",
            Method::FmIcp => "fm_icp",
            Method::Idpc => "idpc",
            Method::Cpd => "cpd",
            Method::ZoomOut => "zoomout",
        }
    }

    /// Parses [`Method::name`].
    pub fn from_name(s: &str) -> Option<Method> {
        [
            Method::Fm,
            Method::FmIcp,
            Method::Idpc,
            Method::Cpd,
            Method::ZoomOut,
        ]
        .into_iter()
        .find(|m| m.name() == s)
    }

    /// The functional-map solve this method starts from ([`initial_fmap`]). Methods with the
    /// same value start from the same map: [`Method::Idpc`], [`Method::FmIcp`] and
    /// [`Method::Cpd`] all refine the `k`-sized [`PipelineOptions::fm_full`] map.
    pub fn initial_solve(&self) -> InitialSolve {
        match self {
            Method::Fm => InitialSolve::Plain,
            Method::ZoomOut => InitialSolve::ZoomOutStart,
            Method::FmIcp | Method::Idpc | Method::Cpd => InitialSolve::Full,
        }
    }

    /// Whether [`refine_fmap`] refines the map (ICP, CPD, ZoomOut: its time is
    /// [`Timings::refine`]) rather than only converting it to a point map ([`Timings::p2p`]).
    pub fn refines(&self) -> bool {
        !matches!(self, Method::Fm | Method::Idpc)
    }
}

/// Which functional-map solve a [`Method`] starts from (see [`Method::initial_solve`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum InitialSolve {
    /// Size [`PipelineOptions::k`], energy [`PipelineOptions::fm_plain`] ([`Method::Fm`]).
    Plain,
    /// Size [`PipelineOptions::k`], energy [`PipelineOptions::fm_full`] ([`Method::Idpc`],
    /// [`Method::FmIcp`], [`Method::Cpd`]).
    Full,
    /// Size [`PipelineOptions::k_zoomout_start`], energy [`PipelineOptions::fm_full`]
    /// ([`Method::ZoomOut`]); with [`PipelineOptions::search`] on and no landmarks, the winner
    /// of the robust initialization search instead.
    ZoomOutStart,
}

impl InitialSolve {
    /// The map size `k` and the energy of this solve under `opts`.
    pub fn size_and_energy<'a>(&self, opts: &'a PipelineOptions) -> (usize, &'a FmapOptions) {
        match self {
            InitialSolve::Plain => (opts.k, &opts.fm_plain),
            InitialSolve::Full => (opts.k, &opts.fm_full),
            InitialSolve::ZoomOutStart => (opts.k_zoomout_start, &opts.fm_full),
        }
    }
}

/// Where the sparse matches (landmarks) come from.
#[derive(Clone, Debug, PartialEq)]
pub enum Landmarks {
    /// No landmarks (the reference pipeline's setting).
    None,
    /// The game-theoretic matcher ([`game_theoretic_matches`]) on the WKS descriptors.
    Auto(MatcherOptions),
    /// User pairs (source vertex, target vertex), 0-based.
    Given(Vec<(u32, u32)>),
}

/// Options of [`match_shapes`]; defaults follow the reference pipeline (see each field).
#[derive(Clone, Debug)]
pub struct PipelineOptions {
    /// Eigenpairs computed per shape (default 128, as the reference).
    pub n_eigen: usize,
    /// Eigensolver options (default [`EigOptions::default`]: σ = −0.01, tol 1e-10).
    pub eig: EigOptions,
    /// Which Laplacian the eigenbases are of (default [`LaplacianChoice::Auto`]: the cotangent
    /// one unless it is unusable on the mesh).
    pub laplacian: LaplacianChoice,
    /// WKS options (default [`WksOptions::reference_pipeline`]: 100 energies, every 2nd kept).
    pub wks: WksOptions,
    /// Functional map size for Fm / FmIcp / Idpc / Cpd (default 75).
    pub k: usize,
    /// ZoomOut start size (default 20).
    pub k_zoomout_start: usize,
    /// Energy of [`Method::Fm`] (default: w_descr 1, w_lap 0.1, no commutativity/orientation).
    pub fm_plain: FmapOptions,
    /// Energy of [`Method::Idpc`] and of the initial maps of FmIcp, Cpd, ZoomOut (default
    /// [`FmapOptions::default`], the reference pipeline's weights).
    pub fm_full: FmapOptions,
    /// Point-map rule (default pyFM's).
    pub rule: P2pRule,
    /// ICP options (default 10 iterations).
    pub icp: IcpOptions,
    /// ZoomOut options (default to 100 in steps of 5).
    pub zoomout: ZoomOutOptions,
    /// CPD options ([`CpdOptions::default`]).
    pub cpd: CpdOptions,
    /// Sparse matches entering every functional-map solve as landmark-conditioned WKS
    /// descriptors (default [`Landmarks::None`]).
    pub landmarks: Landmarks,
    /// WKS of the landmark descriptors (default 20 energies, every 4th kept: 5 per landmark).
    pub landmark_wks: WksOptions,
    /// The robust initialization of ZoomOut ([`crate::search`]; default on with
    /// [`SearchOptions::default`]). `None`: ZoomOut starts from the single descriptor-based
    /// solve, as published. Given or automatic landmarks bypass the search.
    pub search: Option<SearchOptions>,
}

impl Default for PipelineOptions {
    fn default() -> Self {
        PipelineOptions {
            n_eigen: 128,
            eig: EigOptions::default(),
            laplacian: LaplacianChoice::Auto,
            wks: WksOptions::reference_pipeline(),
            k: 75,
            k_zoomout_start: 20,
            fm_plain: FmapOptions {
                w_dcomm: 0.0,
                w_orient: 0.0,
                ..FmapOptions::default()
            },
            fm_full: FmapOptions::default(),
            rule: P2pRule::PyFm,
            icp: IcpOptions::default(),
            zoomout: ZoomOutOptions::default(),
            cpd: CpdOptions::default(),
            landmarks: Landmarks::None,
            landmark_wks: WksOptions {
                n_energies: 20,
                stride: 4,
                ..WksOptions::default()
            },
            search: Some(SearchOptions::default()),
        }
    }
}

/// Wall-clock seconds per stage.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Timings {
    /// Normalization + eigenbases of both shapes.
    pub eigen: f64,
    /// Descriptors of both shapes.
    pub descriptors: f64,
    /// Sparse matching (0 when none).
    pub matching: f64,
    /// Functional map assembly and solve.
    pub fm_solve: f64,
    /// Point-map extraction of the initial map.
    pub p2p: f64,
    /// Refinement (ICP / CPD / ZoomOut, including their point maps).
    pub refine: f64,
}

impl Timings {
    /// Sum of all stages.
    pub fn total(&self) -> f64 {
        self.eigen + self.descriptors + self.matching + self.fm_solve + self.p2p + self.refine
    }
}

/// Output of [`match_shapes`].
#[derive(Clone, Debug)]
pub struct MatchResult {
    /// The method that produced it.
    pub method: Method,
    /// Point map SOURCE → TARGET: `map[i]` is the target vertex of source vertex `i`.
    pub map: Vec<u32>,
    /// The final functional map (source → target; see [`FunctionalMap`]).
    pub fmap: FunctionalMap,
    /// Sparse matches (source vertex, target vertex) used as landmarks (empty when none).
    pub matches: Vec<(u32, u32)>,
    /// Prepared source shape (for reuse by later stages).
    pub source: PreparedShape,
    /// Prepared target shape.
    pub target: PreparedShape,
    /// Stage timings.
    pub timings: Timings,
    /// Convergence of the functional-map solve.
    pub solve: SolveStats,
}

/// Solves the functional map `SOURCE → TARGET` of size `k` with energy `opts`, the
/// reference way: the energy is set up for the pull-back (target → source, as pyFM with
/// mesh1 = target) and transposed.
///
/// # Errors
/// As [`FmapProblem::new`] and [`FmapProblem::solve`].
pub fn solve_fmap(
    src: &PreparedShape,
    tgt: &PreparedShape,
    k: usize,
    opts: &FmapOptions,
) -> Result<(FunctionalMap, SolveStats)> {
    let t0 = Instant::now();
    let problem = FmapProblem::new(&tgt.data(), &src.data(), k, k, opts)?;
    let t1 = t0.elapsed().as_secs_f64();
    let (x, stats) = problem.solve()?;
    if std::env::var("FMAP_PROF").is_ok() {
        eprintln!(
            "assemble {t1:.3} solve {:.3}",
            t0.elapsed().as_secs_f64() - t1
        );
    }
    Ok((FunctionalMap::from_pull_back(x.as_ref()), stats))
}

/// Sparse matches per `opts.landmarks` (empty for [`Landmarks::None`]).
///
/// # Errors
/// Matcher failures; [`FmapError::InvalidArgument`] for given pairs out of range.
pub fn sparse_matches(
    src: &PreparedShape,
    tgt: &PreparedShape,
    opts: &PipelineOptions,
) -> Result<Vec<(u32, u32)>> {
    match &opts.landmarks {
        Landmarks::None => Ok(Vec::new()),
        Landmarks::Auto(m) => game_theoretic_matches(
            &src.mesh,
            &tgt.mesh,
            src.descriptors.as_ref(),
            tgt.descriptors.as_ref(),
            m,
        ),
        Landmarks::Given(p) => {
            if let Some(bad) = p
                .iter()
                .find(|(a, b)| *a as usize >= src.basis.n() || *b as usize >= tgt.basis.n())
            {
                return Err(FmapError::InvalidArgument(format!(
                    "landmark pair {bad:?} out of range"
                )));
            }
            Ok(p.clone())
        }
    }
}

/// Copies of the shapes whose descriptors are the plain WKS followed by the landmark WKS of
/// `matches`; returns them with the number of plain columns (operators use those only).
///
/// # Errors
/// Descriptor failures.
pub fn with_landmark_descriptors(
    src: &PreparedShape,
    tgt: &PreparedShape,
    matches: &[(u32, u32)],
    opts: &PipelineOptions,
) -> Result<(PreparedShape, PreparedShape, usize)> {
    let p = src.descriptors.ncols();
    let ls: Vec<usize> = matches.iter().map(|m| m.0 as usize).collect();
    let lt: Vec<usize> = matches.iter().map(|m| m.1 as usize).collect();
    let aug = |s: &PreparedShape, l: &[usize]| -> Result<PreparedShape> {
        let extra = spectral::wks_landmarks(&s.basis, l, &opts.landmark_wks)?;
        let mut d = Mat::<f64>::zeros(s.basis.n(), p + extra.ncols());
        d.as_mut()
            .subcols_mut(0, p)
            .copy_from(s.descriptors.as_ref());
        d.as_mut()
            .subcols_mut(p, extra.ncols())
            .copy_from(extra.as_ref());
        Ok(PreparedShape {
            descriptors: d,
            ..s.clone()
        })
    };
    Ok((aug(src, &ls)?, aug(tgt, &lt)?, p))
}

/// Output of [`match_prepared`]: the functional map, the point map, the sparse matches, the
/// stage timings and the solver record.
pub type Prepared = (
    FunctionalMap,
    Vec<u32>,
    Vec<(u32, u32)>,
    Timings,
    SolveStats,
);

fn check_size(src: &PreparedShape, tgt: &PreparedShape, k: usize) -> Result<()> {
    if k > src.basis.k() || k > tgt.basis.k() {
        return Err(FmapError::InvalidArgument(format!(
            "k = {k} exceeds the computed eigenpairs"
        )));
    }
    Ok(())
}

/// The functional map `method` starts from: the [`Method::initial_solve`] solve (size and
/// energy from `opts`), with the sparse `matches` (from [`sparse_matches`]; empty for none)
/// entering as landmark-conditioned descriptors.
///
/// The first half of [`match_prepared`]; [`refine_fmap`] is the second. Methods with the same
/// [`Method::initial_solve`] can share one result (IDPC, FM+ICP and CPD share the `k = 75`
/// map by default). Cost: one [`FmapProblem`] assembly and CG solve.
///
/// # Errors
/// [`FmapError::InvalidArgument`] when the size exceeds the computed eigenpairs; descriptor
/// and solver failures.
pub fn initial_fmap(
    src: &PreparedShape,
    tgt: &PreparedShape,
    solve: InitialSolve,
    matches: &[(u32, u32)],
    opts: &PipelineOptions,
) -> Result<(FunctionalMap, SolveStats)> {
    initial_fmap_searched(src, tgt, solve, matches, opts).map(|(fm, st, _)| (fm, st))
}

/// [`initial_fmap`], also returning the report of the robust initialization search when it
/// ran ([`InitialSolve::ZoomOutStart`] with [`PipelineOptions::search`] on and no `matches`).
/// The searched map is `k_coarse × k_coarse` ([`SearchOptions::k_coarse`]).
///
/// # Errors
/// As [`initial_fmap`] and [`search`].
pub fn initial_fmap_searched(
    src: &PreparedShape,
    tgt: &PreparedShape,
    solve: InitialSolve,
    matches: &[(u32, u32)],
    opts: &PipelineOptions,
) -> Result<(FunctionalMap, SolveStats, Option<SearchReport>)> {
    let (k, fm_opts) = solve.size_and_energy(opts);
    check_size(src, tgt, k)?;
    if let (InitialSolve::ZoomOutStart, Some(so), true) =
        (solve, opts.search.as_ref(), matches.is_empty())
    {
        // the search stops where ZoomOut ends (short ZoomOuts: small meshes, tests)
        let kf = opts.zoomout.k_final;
        let mut so = so.clone();
        so.k_coarse = so.k_coarse.min(kf);
        so.k_prune = so.k_prune.min(kf);
        so.fine_until = so.fine_until.min(kf);
        let r = search(src, tgt, fm_opts, k, &so)?;
        return Ok((r.fmap, r.solve, Some(r.report)));
    }
    let (fm, st) = if matches.is_empty() {
        solve_fmap(src, tgt, k, fm_opts)?
    } else {
        let (s2, t2, p) = with_landmark_descriptors(src, tgt, matches, opts)?;
        let o = FmapOptions {
            operator_descriptors: Some(p),
            ..fm_opts.clone()
        };
        solve_fmap(&s2, &t2, k, &o)?
    };
    Ok((fm, st, None))
}

/// Finishes `method` from its initial functional map `initial` (from [`initial_fmap`] with
/// [`Method::initial_solve`]): the point map for [`Method::Fm`] / [`Method::Idpc`] (the map is
/// returned unchanged), [`icp`], [`cpd`] or [`zoomout_auto`](crate::zoomout_auto) (sub-sampled above
/// [`ZoomOutOptions::sampled_above`] vertices; with the shapes' descriptors for a
/// [`ZoomOutOptions::descriptor_guide`], [`zoomout_auto_with_descriptors`]) otherwise. Returns the final
/// functional map and the point map (`map[i]` = target vertex of source vertex `i`).
///
/// `match_prepared(s, t, method, opts)` is exactly `sparse_matches`, `initial_fmap` and this.
///
/// # Errors
/// As [`point_map`], [`icp`], [`cpd`], [`zoomout`](crate::zoomout) (e.g. a map larger than the bases).
pub fn refine_fmap(
    src: &PreparedShape,
    tgt: &PreparedShape,
    initial: FunctionalMap,
    method: Method,
    opts: &PipelineOptions,
) -> Result<(FunctionalMap, Vec<u32>)> {
    match method {
        Method::Fm | Method::Idpc => {
            let map = point_map(&initial, &src.basis, &tgt.basis, opts.rule)?;
            Ok((initial, map))
        }
        Method::FmIcp => icp(&initial, &src.basis, &tgt.basis, &opts.icp),
        Method::ZoomOut => zoomout_auto_with_descriptors(
            &initial,
            (&src.mesh, &src.basis),
            (&tgt.mesh, &tgt.basis),
            Some((src.descriptors.as_ref(), tgt.descriptors.as_ref())),
            &opts.zoomout,
        ),
        Method::Cpd => cpd(&initial, &src.basis, &tgt.basis, opts.rule, &opts.cpd),
    }
}

/// Runs one method on prepared shapes (the timings of the eigen/descriptor stages are zero):
/// [`sparse_matches`], [`initial_fmap`], [`refine_fmap`].
///
/// # Errors
/// As the stages.
pub fn match_prepared(
    src: &PreparedShape,
    tgt: &PreparedShape,
    method: Method,
    opts: &PipelineOptions,
) -> Result<Prepared> {
    let mut tm = Timings::default();
    let solve = method.initial_solve();
    check_size(src, tgt, solve.size_and_energy(opts).0)?;
    let t = Instant::now();
    let matches = sparse_matches(src, tgt, opts)?;
    tm.matching = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let (fm, stats) = initial_fmap(src, tgt, solve, &matches, opts)?;
    tm.fm_solve = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let (fm, map) = refine_fmap(src, tgt, fm, method, opts)?;
    if method.refines() {
        tm.refine = t.elapsed().as_secs_f64();
    } else {
        tm.p2p = t.elapsed().as_secs_f64();
    }
    Ok((fm, map, matches, tm, stats))
}

/// The whole pipeline on two meshes (any units; both are area-normalized internally).
///
/// # Errors
/// Mesh, eigensolver, descriptor and solver failures, typed.
pub fn match_shapes(
    src: &TriMesh,
    tgt: &TriMesh,
    method: Method,
    opts: &PipelineOptions,
) -> Result<MatchResult> {
    let (s, e1, d1) = PreparedShape::new(src, opts)?;
    let (t, e2, d2) = PreparedShape::new(tgt, opts)?;
    let (fmap, map, matches, mut timings, solve) = match_prepared(&s, &t, method, opts)?;
    timings.eigen = e1 + e2;
    timings.descriptors = d1 + d2;
    Ok(MatchResult {
        method,
        map,
        fmap,
        matches,
        source: s,
        target: t,
        timings,
        solve,
    })
}
