//! Fast marching on triangle meshes (Kimmel & Sethian 1998) with obtuse-angle unfolding.

use std::cmp::Ordering;
use std::collections::BinaryHeap;
use std::f64::consts::PI;

use meshio::{BARY_TOLERANCE, SurfacePoint, TriMesh, vec3};
use rayon::prelude::*;

use crate::error::GeodesicError;

mod plane;
pub(crate) use plane::solve_point_source;
use plane::{local_frame, norm2, solve_plane_wave, unfold_obtuse};

/// How a vertex value is computed from two settled vertices of a triangle.
///
/// Both rules work in the (possibly unfolded) plane of the triangle `(p, q, c)` with `c` at the
/// origin and fall back to the edge (Dijkstra) updates `T(p) + |pc|`, `T(q) + |qc|` when the
/// characteristic does not enter `c` through the segment `pq`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum UpdateRule {
    /// Circular wavefront: the virtual point source `s` with `|s − p| = T(p)`, `|s − q| = T(q)`
    /// on the far side of `pq` is reconstructed and `T(c) = |s − c|` (as in the "virtual source"
    /// variants of fast marching, e.g. Novotni & Klein 2002). Exact on planar meshes for point
    /// sources and much more accurate near a source than the plane wave. **Default.**
    #[default]
    PointSource,
    /// Plane wavefront: `T` is linear on the triangle with `|∇T| = 1` (the original update of
    /// Kimmel & Sethian 1998, eq. (4)): the larger root of a quadratic, accepted when it is at
    /// least `max(T(p), T(q))` and its characteristic lies inside the angle at `c`.
    PlaneWave,
}

/// Options of [`FastMarching`].
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FmmOptions {
    /// The triangle update. Default [`UpdateRule::PointSource`].
    pub update: UpdateRule,
    /// Split obtuse angles by unfolding (Kimmel & Sethian §4). Default `true`.
    pub unfold_obtuse: bool,
    /// Maximum number of triangles unfolded to find the virtual vertex of one obtuse angle; when
    /// the search fails (too many steps, a boundary or non-manifold edge) the obtuse triangle is
    /// used as it is. Default 24.
    pub max_unfold_steps: usize,
    /// Reopen an accepted vertex when a triangle update completed later (its second support
    /// vertex accepted after it) lowers its value by more than [`REOPEN_TOLERANCE`] (relative),
    /// and propagate the correction. This repairs the updates that are not causal — point
    /// sources close to a triangle, obtuse angles the unfolding could not split — at the price
    /// of a few extra heap operations; without it a vertex accepted too early keeps a value
    /// from edge updates only. Default `true` (`false` is the textbook one-pass method).
    pub reopen: bool,
    /// Keep the update through an obtuse triangle itself next to the two virtual triangles
    /// that split it. The split triangles give causal updates; the obtuse triangle gives the
    /// exact one-edge unfolding (a geodesic entering through the opposite edge, e.g. from a
    /// source in the neighbouring face), which the long virtual strip only approximates on a
    /// curved surface; reopening repairs its non-causality. On TOSCA_r this cuts the worst
    /// relative errors from ~100 % to < 10 % and the mean by a fifth. Default `true`.
    pub keep_obtuse: bool,
}

impl Default for FmmOptions {
    fn default() -> Self {
        FmmOptions {
            update: UpdateRule::PointSource,
            unfold_obtuse: true,
            max_unfold_steps: 24,
            reopen: true,
            keep_obtuse: true,
        }
    }
}

/// Relative improvement below which an accepted vertex is not reopened
/// ([`FmmOptions::reopen`]).
pub const REOPEN_TOLERANCE: f64 = 1e-12;

/// A march stops reopening vertices (and finishes as the one-pass method) once it has reopened
/// more than `REOPEN_BUDGET_FACTOR · accepted + REOPEN_BUDGET_MIN` times; on the shared meshes
/// it reopens far fewer (see [`Workspace::reopened`]), the budget only bounds the cost on
/// pathological input.
const REOPEN_BUDGET_FACTOR: usize = 4;
const REOPEN_BUDGET_MIN: usize = 1024;

/// One triangle update as seen from one of its two support vertices.
#[derive(Clone, Copy, Debug)]
struct Stencil {
    /// The vertex being updated (at the origin of the local frame).
    target: u32,
    /// The other support vertex.
    other: u32,
    /// Position of this support vertex relative to the target, in the (unfolded) plane.
    this_pos: [f64; 2],
    /// Position of the other support vertex relative to the target.
    other_pos: [f64; 2],
}

/// Min-heap entry: smallest distance first, ties broken by the smaller vertex index.
#[derive(Clone, Copy, Debug)]
struct Entry {
    d: f64,
    v: u32,
}

impl PartialEq for Entry {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}
impl Eq for Entry {}
impl PartialOrd for Entry {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Entry {
    fn cmp(&self, other: &Self) -> Ordering {
        // reversed: BinaryHeap is a max-heap
        other.d.total_cmp(&self.d).then(other.v.cmp(&self.v))
    }
}

/// Reusable per-query buffers of a [`FastMarching`] solver: distances, states, heap, the list of
/// touched vertices (so a query resets only what it touched) and the accepted vertices in order.
///
/// Create one with [`FastMarching::workspace`]; use one per thread. After a march,
/// [`Workspace::distance`] and [`Workspace::visited`] describe its result until the next march.
/// A workspace made for another mesh is silently replaced by one of the right size.
#[derive(Clone, Debug)]
pub struct Workspace {
    dist: Vec<f64>,
    accepted_epoch: Vec<u32>,
    in_heap: Vec<bool>,
    label: Vec<u32>,
    epoch: u32,
    touched: Vec<u32>,
    order: Vec<u32>,
    reopened: usize,
    heap: BinaryHeap<Entry>,
}

impl Workspace {
    fn new(n: usize) -> Self {
        Workspace {
            dist: vec![f64::INFINITY; n],
            accepted_epoch: vec![0; n],
            in_heap: vec![false; n],
            label: vec![u32::MAX; n],
            epoch: 0,
            touched: Vec::new(),
            order: Vec::new(),
            reopened: 0,
            heap: BinaryHeap::new(),
        }
    }

    /// Distance of vertex `v` from the sources of the last march; `f64::INFINITY` when it was not
    /// reached (beyond the radius, past the stop condition, or in another component).
    /// Panics if `v` is out of range (programmer error).
    #[inline]
    pub fn distance(&self, v: u32) -> f64 {
        let v = v as usize;
        if self.accepted_epoch[v] == self.epoch {
            self.dist[v]
        } else {
            f64::INFINITY
        }
    }

    /// Vertices reached by the last march, in the order they were accepted (non-decreasing
    /// distance up to the method's non-causal corrections).
    pub fn visited(&self) -> &[u32] {
        &self.order
    }

    /// The full distance vector of the last march (`f64::INFINITY` where not reached). O(n).
    pub fn to_vec(&self) -> Vec<f64> {
        (0..self.dist.len() as u32)
            .map(|v| self.distance(v))
            .collect()
    }

    /// How many times the last march reopened an accepted vertex ([`FmmOptions::reopen`]); a
    /// diagnostic of how non-causal the mesh's triangles are.
    pub fn reopened(&self) -> usize {
        self.reopened
    }

    /// The raw distance buffer: the current field including values settled by earlier queries
    /// when the workspace is used incrementally.
    pub(crate) fn raw(&self) -> &[f64] {
        &self.dist
    }

    /// Makes the buffers fit a mesh of `n` vertices (a workspace made for another mesh is
    /// replaced by a fresh one rather than indexing out of bounds).
    pub(crate) fn fit(&mut self, n: usize) {
        if self.dist.len() != n {
            *self = Workspace::new(n);
        }
    }

    /// Starts a new query. With `reset`, the distances touched by the previous query go back to
    /// infinity (O(touched)); without, the previous field is kept as already settled values that
    /// the new query may only lower (incremental multi-source marching).
    pub(crate) fn begin(&mut self, reset: bool) {
        if reset {
            for &v in &self.touched {
                self.dist[v as usize] = f64::INFINITY;
            }
        }
        for &v in &self.touched {
            self.in_heap[v as usize] = false;
        }
        self.touched.clear();
        self.order.clear();
        self.reopened = 0;
        self.heap.clear();
        if self.epoch == u32::MAX {
            self.accepted_epoch.fill(0);
            self.epoch = 0;
        }
        self.epoch += 1;
    }

    /// The index of the source nearest to `v` in the last march (the source's position in the
    /// caller's list; for [`FastMarching::farthest_point_sampling`] the sample's rank), i.e. the
    /// geodesic Voronoi cell of `v`; `None` when `v` was not reached.
    pub fn nearest_source(&self, v: u32) -> Option<u32> {
        (self.distance(v).is_finite()).then(|| self.label[v as usize])
    }

    /// Lowers the value of `v` to `d` (reached from source `label`) if it is smaller. An
    /// accepted vertex is reopened only with `reopen` and an improvement above
    /// [`REOPEN_TOLERANCE`] (relative).
    #[inline]
    pub(crate) fn relax(&mut self, v: u32, d: f64, label: u32, reopen: bool) {
        let vi = v as usize;
        let cur = self.dist[vi];
        let accepted = self.accepted_epoch[vi] == self.epoch;
        if accepted {
            if !(reopen && d < cur - REOPEN_TOLERANCE * cur) {
                return;
            }
        } else if d.partial_cmp(&cur) != Some(Ordering::Less) {
            return; // not an improvement (NaN never is)
        }
        if !self.in_heap[vi] {
            self.in_heap[vi] = true;
            if !accepted {
                self.touched.push(v);
            }
        }
        self.dist[vi] = d;
        self.label[vi] = label;
        self.heap.push(Entry { d, v });
    }
}

/// How far, in [`FastMarching`] reaches (its longest edge or stencil support), a march with
/// targets goes on after it has accepted all of them.
const PAST_REACH: f64 = 1.0;

/// When a march stops.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Stop<'a> {
    /// Stop before accepting a vertex farther than this.
    pub radius: f64,
    /// Stop once all these vertices are accepted and the front has passed the largest of their
    /// distances by [`PAST_REACH`] reaches (a reopened vertex can lower an accepted value
    /// after its acceptance; past that margin the values equalled the full march's in every
    /// test, which is measured, not proven); ignored when empty.
    pub targets: &'a [u32],
    /// Stop once this many vertices are accepted (`usize::MAX`: no limit).
    pub max_accept: usize,
}

impl Stop<'_> {
    pub(crate) const NONE: Stop<'static> = Stop {
        radius: f64::INFINITY,
        targets: &[],
        max_accept: usize::MAX,
    };
}

/// A fast-marching solver for one mesh: precomputed triangle stencils (with the virtual
/// triangles of unfolded obtuse angles) and edge lengths, reused by any number of queries.
///
/// Built in O(f · max_unfold_steps) time and O(n + f) memory. One query costs
/// O(m log m) where m is the number of vertices (and their incident stencils) it visits; its
/// buffers live in a [`Workspace`] that is reset in O(m), so many small radius-limited queries
/// cost in proportion to what they visit. The solver is `Sync`: share it between threads, with
/// one [`Workspace`] per thread.
///
/// Distances are in the mesh's own units. Vertices in a component without a source (and
/// vertices in no face) get `f64::INFINITY`.
///
/// # Known limitations
/// Fast marching is first-order: it is not the exact polyhedral distance (MMP); on the shared
/// ~5k-vertex meshes the mean relative error is a fraction of a percent (see the crate docs).
/// Non-manifold edges and boundaries stop the unfolding of obtuse angles (the obtuse triangle is
/// then used as it is, which may be non-causal there).
#[derive(Clone, Debug)]
pub struct FastMarching {
    positions: Vec<[f64; 3]>,
    faces: Vec<[u32; 3]>,
    options: FmmOptions,
    neighbor_offsets: Vec<u32>,
    neighbors: Vec<(u32, f64)>,
    stencil_offsets: Vec<u32>,
    stencils: Vec<Stencil>,
    /// The longest edge or stencil support distance: how far below the front a reopened
    /// vertex's update can reach (see [`Stop::targets`]).
    reach: f64,
    n_obtuse: usize,
    n_unfolded: usize,
}

impl FastMarching {
    /// Precomputes the solver for `mesh` with default options. O(f).
    pub fn new(mesh: &TriMesh) -> Self {
        Self::with_options(mesh, FmmOptions::default())
    }

    /// Precomputes the solver for `mesh`: edge lengths, and for every corner of every
    /// non-degenerate face a triangle stencil; obtuse corners are split by unfolding into two
    /// virtual triangles with acute angles at the corner (Kimmel & Sethian 1998, §4) when the
    /// search succeeds within `options.max_unfold_steps` triangles.
    ///
    /// Degenerate faces (repeated vertices, zero-length edges, zero area) contribute only their
    /// edges. Cost O(f · max_unfold_steps), memory O(n + f).
    pub fn with_options(mesh: &TriMesh, options: FmmOptions) -> Self {
        let n = mesh.n_vertices();
        let pos = mesh.positions();
        let faces = mesh.faces();
        let topo = mesh.topology();

        let mut neighbor_offsets = Vec::with_capacity(n + 1);
        neighbor_offsets.push(0u32);
        let mut neighbors = Vec::with_capacity(2 * topo.n_edges());
        for v in 0..n {
            for &w in topo.neighbors(v) {
                neighbors.push((w, mesh.edge_length(v as u32, w)));
            }
            neighbor_offsets.push(neighbors.len() as u32);
        }

        // (support vertex, stencil) pairs, bucketed afterwards
        let mut raw: Vec<(u32, Stencil)> = Vec::with_capacity(6 * faces.len());
        let mut push = |c: u32, p: u32, q: u32, pp: [f64; 2], qq: [f64; 2]| {
            raw.push((
                p,
                Stencil {
                    target: c,
                    other: q,
                    this_pos: pp,
                    other_pos: qq,
                },
            ));
            raw.push((
                q,
                Stencil {
                    target: c,
                    other: p,
                    this_pos: qq,
                    other_pos: pp,
                },
            ));
        };
        let mut n_obtuse = 0;
        let mut n_unfolded = 0;
        for (f, t) in faces.iter().enumerate() {
            if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
                continue;
            }
            for k in 0..3 {
                let (c, a, b) = (t[k], t[(k + 1) % 3], t[(k + 2) % 3]);
                let Some((pa, pb, theta)) =
                    local_frame(pos[c as usize], pos[a as usize], pos[b as usize])
                else {
                    continue;
                };
                if theta > PI / 2.0 {
                    n_obtuse += 1;
                    if options.unfold_obtuse
                        && let Some((u, pu)) = unfold_obtuse(
                            mesh,
                            f as u32,
                            c,
                            a,
                            b,
                            pa,
                            pb,
                            theta,
                            options.max_unfold_steps,
                        )
                    {
                        n_unfolded += 1;
                        push(c, a, u, pa, pu);
                        push(c, u, b, pu, pb);
                        if !options.keep_obtuse {
                            continue;
                        }
                    }
                }
                push(c, a, b, pa, pb);
            }
        }
        // counting sort by support vertex keeps the construction order within a bucket
        let mut stencil_offsets = vec![0u32; n + 1];
        for (s, _) in &raw {
            stencil_offsets[*s as usize + 1] += 1;
        }
        for i in 0..n {
            stencil_offsets[i + 1] += stencil_offsets[i];
        }
        let mut fill = stencil_offsets.clone();
        let placeholder = Stencil {
            target: 0,
            other: 0,
            this_pos: [0.0; 2],
            other_pos: [0.0; 2],
        };
        let mut stencils = vec![placeholder; raw.len()];
        for (s, st) in raw {
            let slot = &mut fill[s as usize];
            stencils[*slot as usize] = st;
            *slot += 1;
        }
        let reach = stencils
            .iter()
            .map(|st| norm2(st.this_pos).max(norm2(st.other_pos)))
            .chain(neighbors.iter().map(|&(_, len)| len))
            .fold(0.0, f64::max);
        FastMarching {
            positions: pos.to_vec(),
            faces: faces.to_vec(),
            options,
            neighbor_offsets,
            neighbors,
            stencil_offsets,
            stencils,
            reach,
            n_obtuse,
            n_unfolded,
        }
    }

    /// Number of vertices of the mesh.
    pub fn n_vertices(&self) -> usize {
        self.positions.len()
    }

    /// Number of faces of the mesh.
    pub fn n_faces(&self) -> usize {
        self.faces.len()
    }

    /// The options the solver was built with.
    pub fn options(&self) -> &FmmOptions {
        &self.options
    }

    /// `(obtuse corners, obtuse corners split by unfolding)`: a diagnostic of the mesh quality.
    pub fn obtuse_stats(&self) -> (usize, usize) {
        (self.n_obtuse, self.n_unfolded)
    }

    pub(crate) fn positions(&self) -> &[[f64; 3]] {
        &self.positions
    }

    pub(crate) fn faces(&self) -> &[[u32; 3]] {
        &self.faces
    }

    /// Fresh buffers for queries on this mesh (O(n) memory: one per thread).
    pub fn workspace(&self) -> Workspace {
        Workspace::new(self.n_vertices())
    }

    /// Checks a list of sources against the mesh.
    ///
    /// # Errors
    /// [`GeodesicError::VertexOutOfRange`], [`GeodesicError::FaceOutOfRange`],
    /// [`GeodesicError::InvalidBarycentric`] for the first bad source.
    pub fn check_sources(&self, sources: &[SurfacePoint]) -> Result<(), GeodesicError> {
        for (index, s) in sources.iter().enumerate() {
            check_point(self.n_vertices(), self.n_faces(), index, s)?;
        }
        Ok(())
    }

    /// Seeds a (checked) source: 0 at a vertex, or the exact in-plane Euclidean distances from
    /// a face point to the face's three corners.
    pub(crate) fn seed(&self, ws: &mut Workspace, s: &SurfacePoint, label: u32) {
        match *s {
            SurfacePoint::Vertex(v) => ws.relax(v, 0.0, label, false),
            SurfacePoint::Face { face, bary } => {
                let x = point_in_face(&self.positions, self.faces[face as usize], bary);
                for &c in &self.faces[face as usize] {
                    ws.relax(c, vec3::dist(x, self.positions[c as usize]), label, false);
                }
            }
        }
    }

    /// The marching loop on an already seeded workspace.
    pub(crate) fn run(&self, ws: &mut Workspace, stop: Stop<'_>) {
        let mut remaining: Vec<u32> = stop.targets.to_vec();
        remaining.sort_unstable();
        remaining.dedup();
        let use_targets = !remaining.is_empty();
        // once every target is accepted the march goes on past their largest distance by
        // PAST_REACH reaches: a vertex popped later can still lower them by reopening until
        // then, and stopping at once would make a target's value depend on the other targets
        let mut past: f64 = f64::INFINITY;
        let mut reopen = self.options.reopen;
        while let Some(Entry { d, v }) = ws.heap.pop() {
            let vi = v as usize;
            if !ws.in_heap[vi] || d > ws.dist[vi] {
                continue; // stale entry (lazy deletion)
            }
            if d > stop.radius || d > past {
                break;
            }
            ws.in_heap[vi] = false;
            let lv = ws.label[vi];
            let first_time = ws.accepted_epoch[vi] != ws.epoch;
            if first_time {
                ws.accepted_epoch[vi] = ws.epoch;
                ws.order.push(v);
                if ws.order.len() >= stop.max_accept {
                    break;
                }
            } else {
                ws.reopened += 1;
                // guard against pathological meshes: past the budget, finish as one pass
                if ws.reopened > REOPEN_BUDGET_FACTOR * ws.order.len() + REOPEN_BUDGET_MIN {
                    reopen = false;
                }
            }
            if use_targets
                && first_time
                && let Ok(k) = remaining.binary_search(&v)
            {
                remaining.remove(k);
                if remaining.is_empty() {
                    let far = stop
                        .targets
                        .iter()
                        .map(|&t| ws.dist[t as usize])
                        .fold(0.0, f64::max);
                    past = far + PAST_REACH * self.reach;
                }
            }
            let (lo, hi) = (
                self.neighbor_offsets[vi] as usize,
                self.neighbor_offsets[vi + 1] as usize,
            );
            for &(w, len) in &self.neighbors[lo..hi] {
                ws.relax(w, d + len, lv, reopen);
            }
            let (lo, hi) = (
                self.stencil_offsets[vi] as usize,
                self.stencil_offsets[vi + 1] as usize,
            );
            for st in &self.stencils[lo..hi] {
                let c = st.target as usize;
                if !reopen && ws.accepted_epoch[c] == ws.epoch {
                    continue;
                }
                let o = st.other as usize;
                let to = ws.dist[o];
                let edge = d + norm2(st.this_pos);
                // a triangle update needs both supports settled and on the same source's front
                // (mixing two fronts in one planar solve underestimates near Voronoi boundaries)
                if !ws.in_heap[o] && to.is_finite() && ws.label[o] == lv {
                    let solved = match self.options.update {
                        UpdateRule::PointSource => {
                            solve_point_source(st.this_pos, st.other_pos, d, to)
                        }
                        UpdateRule::PlaneWave => solve_plane_wave(st.this_pos, st.other_pos, d, to),
                    };
                    match solved {
                        Some(t) => ws.relax(st.target, t, lv, reopen),
                        None => {
                            ws.relax(st.target, edge, lv, reopen);
                            ws.relax(st.target, to + norm2(st.other_pos), lv, reopen);
                        }
                    }
                } else {
                    ws.relax(st.target, edge, lv, reopen);
                }
            }
        }
    }

    /// Marches from `sources` (distance to the nearest), stopping before any vertex farther than
    /// `radius` (`None` = no limit). The result is in `ws` ([`Workspace::distance`],
    /// [`Workspace::visited`]); cost proportional to the visited region.
    ///
    /// # Errors
    /// A bad source ([`FastMarching::check_sources`]), [`GeodesicError::NoSources`] for an
    /// empty list, [`GeodesicError::InvalidRadius`] for a negative or NaN radius.
    pub fn march(
        &self,
        ws: &mut Workspace,
        sources: &[SurfacePoint],
        radius: Option<f64>,
    ) -> Result<(), GeodesicError> {
        let radius = check_radius(radius)?;
        if sources.is_empty() {
            return Err(GeodesicError::NoSources);
        }
        self.check_sources(sources)?;
        ws.fit(self.n_vertices());
        ws.begin(true);
        for (k, s) in sources.iter().enumerate() {
            self.seed(ws, s, k as u32);
        }
        self.run(
            ws,
            Stop {
                radius,
                targets: &[],
                max_accept: usize::MAX,
            },
        );
        Ok(())
    }

    /// Geodesic distances (mesh units) from `sources` to every vertex; `f64::INFINITY` beyond
    /// `radius` or where unreachable. Allocates a workspace (use [`FastMarching::march`] to reuse
    /// one). O(n log n).
    ///
    /// # Errors
    /// As [`FastMarching::march`].
    pub fn distances(
        &self,
        sources: &[SurfacePoint],
        radius: Option<f64>,
    ) -> Result<Vec<f64>, GeodesicError> {
        let mut ws = self.workspace();
        self.march(&mut ws, sources, radius)?;
        Ok(ws.to_vec())
    }

    /// One distance field per source, computed in parallel (rayon, one workspace per worker):
    /// entry `k` is [`FastMarching::distances`] from `sources[k]` alone. Memory O(n · #sources).
    ///
    /// # Errors
    /// As [`FastMarching::march`]; every source is checked before any work starts.
    pub fn par_distances(
        &self,
        sources: &[SurfacePoint],
        radius: Option<f64>,
    ) -> Result<Vec<Vec<f64>>, GeodesicError> {
        check_radius(radius)?;
        self.check_sources(sources)?;
        sources
            .par_iter()
            .map_init(
                || self.workspace(),
                |ws, s| {
                    self.march(ws, std::slice::from_ref(s), radius)
                        .map(|()| ws.to_vec())
                },
            )
            .collect::<Result<Vec<_>, _>>()
    }

    /// Vertices within `radius` of vertex `v` with their distances, sorted by vertex index
    /// (`v` itself included with 0), at most the `max_count` nearest (the march stops there).
    /// Cost proportional to the ball.
    pub(crate) fn ball(
        &self,
        ws: &mut Workspace,
        v: u32,
        radius: f64,
        max_count: usize,
    ) -> Vec<(u32, f64)> {
        ws.begin(true);
        ws.relax(v, 0.0, 0, false);
        self.run(
            ws,
            Stop {
                radius,
                targets: &[],
                max_accept: max_count.max(1),
            },
        );
        let mut row: Vec<(u32, f64)> = ws.order.iter().map(|&w| (w, ws.dist[w as usize])).collect();
        row.sort_unstable_by_key(|e| e.0);
        row
    }
}

/// Validates one surface point (typed error with its position `index` in the caller's list).
pub(crate) fn check_point(
    n_vertices: usize,
    n_faces: usize,
    index: usize,
    s: &SurfacePoint,
) -> Result<(), GeodesicError> {
    match *s {
        SurfacePoint::Vertex(v) if (v as usize) < n_vertices => Ok(()),
        SurfacePoint::Vertex(vertex) => Err(GeodesicError::VertexOutOfRange {
            index,
            vertex,
            n_vertices,
        }),
        SurfacePoint::Face { face, .. } if face as usize >= n_faces => {
            Err(GeodesicError::FaceOutOfRange {
                index,
                face,
                n_faces,
            })
        }
        SurfacePoint::Face { bary, .. } => {
            let sum: f64 = bary.iter().sum();
            if bary.iter().any(|w| !w.is_finite() || *w < -BARY_TOLERANCE)
                || (sum - 1.0).abs().is_nan()
                || (sum - 1.0).abs() > BARY_TOLERANCE
            {
                Err(GeodesicError::InvalidBarycentric { index, bary })
            } else {
                Ok(())
            }
        }
    }
}

/// `radius` as a number (`+∞` for `None`).
pub(crate) fn check_radius(radius: Option<f64>) -> Result<f64, GeodesicError> {
    match radius {
        None => Ok(f64::INFINITY),
        Some(r) if r >= 0.0 => Ok(r),
        Some(radius) => Err(GeodesicError::InvalidRadius { radius }),
    }
}

/// The point of a face with (checked) barycentric weights, clamped to ≥ 0 and renormalized.
pub(crate) fn point_in_face(pos: &[[f64; 3]], t: [u32; 3], bary: [f64; 3]) -> [f64; 3] {
    let w = bary.map(|x| x.max(0.0));
    let s: f64 = w.iter().sum();
    let w = if s > 0.0 {
        w.map(|x| x / s)
    } else {
        [1.0, 0.0, 0.0]
    };
    let mut x = [0.0; 3];
    for k in 0..3 {
        let p = pos[t[k] as usize];
        for i in 0..3 {
            x[i] += w[k] * p[i];
        }
    }
    x
}

/// Geodesic distances (mesh units) from `sources` (distance to the nearest) to every vertex of
/// `mesh`, by fast marching with default [`FmmOptions`]; `f64::INFINITY` beyond `radius` (when
/// given) and in components without a source. The one-off form of [`FastMarching::distances`]
/// (it builds the solver, O(f), then marches, O(n log n)); this is what the CLI's
/// `geodesics` subcommand calls.
///
/// # Errors
/// [`GeodesicError::NoSources`], [`GeodesicError::InvalidRadius`], or a bad source
/// (out-of-range vertex or face, invalid barycentric weights).
pub fn distances(
    mesh: &TriMesh,
    sources: &[SurfacePoint],
    radius: Option<f64>,
) -> Result<Vec<f64>, GeodesicError> {
    let r = check_radius(radius)?;
    if sources.is_empty() {
        return Err(GeodesicError::NoSources);
    }
    for (index, s) in sources.iter().enumerate() {
        check_point(mesh.n_vertices(), mesh.n_faces(), index, s)?;
    }
    FastMarching::new(mesh).distances(sources, Some(r))
}
