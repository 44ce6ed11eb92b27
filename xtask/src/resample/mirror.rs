//! Mirror (left-right) self-maps of full-resolution meshes, from which `resample` builds the
//! symmetric ground truth of the resampled TOSCA and SCAPE benchmarks.
//!
//! The data give the mirror only at sample points (TOSCA_r's `.vts`/`.sym.vts`, the SMPL template
//! of SHREC'19 carried by `smpl.vts`). A [`SampledMirror`] holds those (sample, mirror image)
//! pairs and extends them to every point of space by the nearest sample; [`dense_self_map`] then
//! gives every vertex of a full-resolution mesh its mirror as a surface point of the same mesh
//! (the closest point to the image). [`fit_frame`] checks that two copies of a shape share a
//! coordinate frame (up to a scale and translation it estimates), [`fit_mirror_plane`] finds the
//! symmetry plane of a mesh that is mirror symmetric in its rest pose (the SMPL template), and
//! [`involution_errors`] measures how far a self-map is from being its own inverse.

use std::collections::BTreeMap;

use anyhow::{Context, Result, bail};
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use meshio::{SurfaceLocator, SurfacePoint, TriMesh, vec3};

/// A mirror map known at sample points, extended to all of space by the nearest sample.
pub struct SampledMirror {
    tree: ImmutableKdTree<f64, 3>,
    images: Vec<[f64; 3]>,
}

impl SampledMirror {
    /// From `(sample position, position of its mirror image)` pairs. Samples at bitwise-identical
    /// positions (several class samples snapped to one vertex) are merged and their images
    /// averaged, in input order, so the result is deterministic. O(n log n).
    ///
    /// # Errors
    /// No pairs, or a non-finite coordinate.
    pub fn new(pairs: impl IntoIterator<Item = ([f64; 3], [f64; 3])>) -> Result<SampledMirror> {
        let mut index: BTreeMap<[u64; 3], usize> = BTreeMap::new();
        let mut pos: Vec<[f64; 3]> = Vec::new();
        let mut sum: Vec<[f64; 3]> = Vec::new();
        let mut count: Vec<f64> = Vec::new();
        for (x, y) in pairs {
            if x.iter().chain(&y).any(|c| !c.is_finite()) {
                bail!("non-finite sample coordinate {x:?} -> {y:?}");
            }
            let i = *index.entry(x.map(f64::to_bits)).or_insert_with(|| {
                pos.push(x);
                sum.push([0.0; 3]);
                count.push(0.0);
                pos.len() - 1
            });
            sum[i] = vec3::add(sum[i], y);
            count[i] += 1.0;
        }
        if pos.is_empty() {
            bail!("a sampled mirror needs at least one sample");
        }
        let images = sum
            .iter()
            .zip(&count)
            .map(|(s, &c)| vec3::scale(*s, 1.0 / c))
            .collect();
        let tree = ImmutableKdTree::<f64, 3>::new_from_slice(&pos).context("k-d tree")?;
        Ok(SampledMirror { tree, images })
    }

    /// Number of distinct sample positions.
    pub fn len(&self) -> usize {
        self.images.len()
    }

    /// The mirror image of the sample nearest to `x` (Euclidean). O(log n).
    pub fn image(&self, x: [f64; 3]) -> [f64; 3] {
        let nn = self
            .tree
            .query(&x)
            .nearest_one::<SquaredEuclidean<f64>>()
            .execute();
        self.images[nn.item as usize]
    }
}

/// Every vertex's mirror on `mesh`: the surface point closest to `image(x_v)`. O(n log f).
///
/// # Errors
/// A mesh without faces.
pub fn dense_self_map(
    mesh: &TriMesh,
    locator: &SurfaceLocator,
    image: impl Fn([f64; 3]) -> [f64; 3],
) -> Result<Vec<SurfacePoint>> {
    mesh.positions()
        .iter()
        .map(|&x| {
            locator
                .closest(image(x))
                .map(|(p, _)| p)
                .context("mesh has no faces")
        })
        .collect()
}

/// The self-map `sigma` (one surface point of `mesh` per vertex) at a surface point `p` of
/// `mesh`: the images of `p`'s corners interpolated with `p`'s weights (a position, not projected
/// back on the surface).
pub fn self_map_at(mesh: &TriMesh, sigma: &[SurfacePoint], p: &SurfacePoint) -> [f64; 3] {
    let mut x = [0.0; 3];
    for (v, w) in p.vertex_weights(mesh.faces()) {
        x = vec3::add(x, vec3::scale(mesh.point_position(&sigma[v as usize]), w));
    }
    x
}

/// `|σ(σ(x_v)) − x_v|` for every vertex v (σ at a surface point by [`self_map_at`]): zero for
/// an exact involution.
pub fn involution_errors(mesh: &TriMesh, sigma: &[SurfacePoint]) -> Vec<f64> {
    mesh.positions()
        .iter()
        .zip(sigma)
        .map(|(&x, s)| vec3::dist(self_map_at(mesh, sigma, s), x))
        .collect()
}

/// `|σ(v) − x_v|` for every vertex: how far the symmetric truth is from the direct one.
pub fn mirror_distances(mesh: &TriMesh, sigma: &[SurfacePoint]) -> Vec<f64> {
    mesh.positions()
        .iter()
        .zip(sigma)
        .map(|(&x, s)| vec3::dist(mesh.point_position(s), x))
        .collect()
}

/// Mean, 95th percentile and maximum of a list of non-negative numbers (`NaN`s for an empty one).
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct Stats {
    /// Mean.
    pub mean: f64,
    /// 95th percentile (nearest rank).
    pub p95: f64,
    /// Maximum.
    pub max: f64,
}

impl Stats {
    /// Statistics of `x`, each divided by `unit` (e.g. √area).
    pub fn of(x: &[f64], unit: f64) -> Stats {
        if x.is_empty() {
            return Stats {
                mean: f64::NAN,
                p95: f64::NAN,
                max: f64::NAN,
            };
        }
        let mut s: Vec<f64> = x.iter().map(|v| v / unit).collect();
        s.sort_by(f64::total_cmp);
        let rank = ((0.95 * s.len() as f64).ceil() as usize).clamp(1, s.len()) - 1;
        Stats {
            mean: s.iter().sum::<f64>() / s.len() as f64,
            p95: s[rank],
            max: s[s.len() - 1],
        }
    }
}

/// A scale and translation `x ↦ scale·x + translation` that brings points onto a surface, and the
/// closest-point distances before and after.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct FrameFit {
    /// Estimated scale (1 when the frames agree).
    pub scale: f64,
    /// Estimated translation (0 when the frames agree), in the surface's units.
    pub translation: [f64; 3],
    /// Mean closest-point distance of the untransformed points.
    pub mean_before: f64,
    /// Largest closest-point distance of the untransformed points.
    pub max_before: f64,
    /// Mean closest-point distance after the transform.
    pub mean_after: f64,
    /// Largest closest-point distance after the transform.
    pub max_after: f64,
}

impl FrameFit {
    /// Applies the transform.
    pub fn apply(&self, x: [f64; 3]) -> [f64; 3] {
        vec3::add(vec3::scale(x, self.scale), self.translation)
    }
}

fn closest_all(points: &[[f64; 3]], surface: &SurfaceLocator) -> Result<Vec<([f64; 3], f64)>> {
    points
        .iter()
        .map(|&x| {
            let (_, d) = surface.closest(x).context("surface has no faces")?;
            Ok((x, d))
        })
        .collect()
}

/// Fits `x ↦ s·x + t` bringing `points` onto the surface of `mesh` (ICP without rotation: closest
/// points, then the least-squares scale and translation over the 90 % closest pairs, repeated
/// `iterations` times; a step is kept only when it lowers the mean distance, so the identity is
/// returned when it is already best). O(iterations · n log f).
///
/// # Errors
/// Empty `points` or a mesh without faces.
pub fn fit_frame(
    points: &[[f64; 3]],
    mesh: &TriMesh,
    surface: &SurfaceLocator,
    iterations: usize,
) -> Result<FrameFit> {
    if points.is_empty() {
        bail!("no points to fit a frame to");
    }
    let mean_max = |d: &[([f64; 3], f64)]| {
        (
            d.iter().map(|x| x.1).sum::<f64>() / d.len() as f64,
            d.iter().map(|x| x.1).fold(0.0, f64::max),
        )
    };
    let before = closest_all(points, surface)?;
    let (mean_before, max_before) = mean_max(&before);
    let mut fit = FrameFit {
        scale: 1.0,
        translation: [0.0; 3],
        mean_before,
        max_before,
        mean_after: mean_before,
        max_after: max_before,
    };
    for _ in 0..iterations {
        let moved: Vec<[f64; 3]> = points.iter().map(|&x| fit.apply(x)).collect();
        // closest points of the current estimate, the 90 % nearest kept
        let mut pairs: Vec<([f64; 3], [f64; 3], f64)> = Vec::with_capacity(points.len());
        for (x, m) in points.iter().zip(&moved) {
            let (sp, d) = surface.closest(*m).context("surface has no faces")?;
            pairs.push((*x, mesh.point_position(&sp), d));
        }
        pairs.sort_by(|a, b| a.2.total_cmp(&b.2));
        pairs.truncate(((pairs.len() as f64 * 0.9).ceil() as usize).max(1));
        let n = pairs.len() as f64;
        let xm = vec3::scale(
            pairs.iter().fold([0.0; 3], |s, p| vec3::add(s, p.0)),
            1.0 / n,
        );
        let cm = vec3::scale(
            pairs.iter().fold([0.0; 3], |s, p| vec3::add(s, p.1)),
            1.0 / n,
        );
        let (mut num, mut den) = (0.0, 0.0);
        for (x, c, _) in &pairs {
            let (dx, dc) = (vec3::sub(*x, xm), vec3::sub(*c, cm));
            num += vec3::dot(dx, dc);
            den += vec3::dot(dx, dx);
        }
        if den <= 0.0 {
            break;
        }
        let s = num / den;
        let cand = FrameFit {
            scale: s,
            translation: vec3::sub(cm, vec3::scale(xm, s)),
            ..fit
        };
        let moved: Vec<[f64; 3]> = points.iter().map(|&x| cand.apply(x)).collect();
        let (mean, max) = mean_max(&closest_all(&moved, surface)?);
        if mean >= fit.mean_after {
            break;
        }
        fit = FrameFit {
            mean_after: mean,
            max_after: max,
            ..cand
        };
    }
    Ok(fit)
}

/// A plane `{x : normal·x = offset}` (unit normal).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct MirrorPlane {
    /// Unit normal.
    pub normal: [f64; 3],
    /// Signed distance of the plane from the origin along `normal`.
    pub offset: f64,
}

impl MirrorPlane {
    /// The reflection of `x` across the plane.
    pub fn reflect(&self, x: [f64; 3]) -> [f64; 3] {
        let h = vec3::dot(self.normal, x) - self.offset;
        vec3::sub(x, vec3::scale(self.normal, 2.0 * h))
    }
}

/// A mesh's vertex mirror map under a symmetry plane and its quality.
#[derive(Clone, Debug)]
pub struct VertexMirror {
    /// The plane.
    pub plane: MirrorPlane,
    /// Vertex v ↦ the vertex nearest to the reflection of v.
    pub map: Vec<u32>,
    /// Mean distance from a reflected vertex to its nearest vertex.
    pub mean_reflection_distance: f64,
    /// Share of vertices with `map[map[v]] == v`.
    pub involution_exact: f64,
    /// Mean `|x_{map[map[v]]} − x_v|`.
    pub involution_mean: f64,
}

fn vertex_mirror(
    positions: &[[f64; 3]],
    tree: &ImmutableKdTree<f64, 3>,
    plane: MirrorPlane,
) -> VertexMirror {
    let mut map = Vec::with_capacity(positions.len());
    let mut dist = 0.0;
    for &x in positions {
        let nn = tree
            .query(&plane.reflect(x))
            .nearest_one::<SquaredEuclidean<f64>>()
            .execute();
        map.push(nn.item);
        dist += nn.distance.sqrt();
    }
    let n = positions.len().max(1) as f64;
    let exact = (0..map.len())
        .filter(|&v| map[map[v] as usize] as usize == v)
        .count();
    let inv: f64 = (0..map.len())
        .map(|v| vec3::dist(positions[map[map[v] as usize] as usize], positions[v]))
        .sum();
    VertexMirror {
        plane,
        map,
        mean_reflection_distance: dist / n,
        involution_exact: exact as f64 / n,
        involution_mean: inv / n,
    }
}

/// Finds the symmetry plane of a mirror-symmetric point set, starting from `initial`: match every
/// point to the point nearest its reflection, take as normal the dominant direction of the
/// differences (power iteration on their 3 × 3 scatter matrix) and as offset the mean of the
/// midpoints' heights, and repeat while the mean reflection distance decreases (at most
/// `iterations` times). O(iterations · n log n).
///
/// # Errors
/// Fewer than two points, a non-unit initial normal.
pub fn fit_mirror_plane(
    positions: &[[f64; 3]],
    initial: MirrorPlane,
    iterations: usize,
) -> Result<VertexMirror> {
    if positions.len() < 2 {
        bail!("a mirror plane needs at least two points");
    }
    if (vec3::norm(initial.normal) - 1.0).abs() > 1e-9 {
        bail!(
            "the initial normal {:?} is not a unit vector",
            initial.normal
        );
    }
    let tree = ImmutableKdTree::<f64, 3>::new_from_slice(positions).context("k-d tree")?;
    let mut best = vertex_mirror(positions, &tree, initial);
    for _ in 0..iterations {
        let mut c = [[0.0f64; 3]; 3];
        let mut mid = Vec::with_capacity(positions.len());
        for (v, &m) in best.map.iter().enumerate() {
            let (x, y) = (positions[v], positions[m as usize]);
            let d = vec3::sub(x, y);
            for i in 0..3 {
                for j in 0..3 {
                    c[i][j] += d[i] * d[j];
                }
            }
            mid.push(vec3::scale(vec3::add(x, y), 0.5));
        }
        let mut n = best.plane.normal;
        for _ in 0..200 {
            let y = [0, 1, 2].map(|i| c[i][0] * n[0] + c[i][1] * n[1] + c[i][2] * n[2]);
            let l = vec3::norm(y);
            if l == 0.0 {
                break;
            }
            n = vec3::scale(y, 1.0 / l);
        }
        if vec3::dot(n, best.plane.normal) < 0.0 {
            n = vec3::scale(n, -1.0);
        }
        let offset = mid.iter().map(|&m| vec3::dot(n, m)).sum::<f64>() / mid.len() as f64;
        let cand = vertex_mirror(positions, &tree, MirrorPlane { normal: n, offset });
        if cand.mean_reflection_distance >= best.mean_reflection_distance {
            break;
        }
        best = cand;
    }
    Ok(best)
}

/// A robust average of candidate positions of one point: the candidates within `tolerance` of
/// the medoid (the candidate with the least summed distance to the others; ties to the first),
/// averaged. With three candidates of which one is an outlier, that is the mean of the other two.
pub fn consensus(candidates: &[[f64; 3]], tolerance: f64) -> Option<[f64; 3]> {
    let medoid = (0..candidates.len()).min_by(|&a, &b| {
        let s = |i: usize| -> f64 {
            candidates
                .iter()
                .map(|&c| vec3::dist(c, candidates[i]))
                .sum()
        };
        s(a).total_cmp(&s(b)).then(a.cmp(&b))
    })?;
    let m = candidates[medoid];
    let near: Vec<[f64; 3]> = candidates
        .iter()
        .copied()
        .filter(|&c| vec3::dist(c, m) <= tolerance)
        .collect();
    let sum = near.iter().fold([0.0; 3], |s, &c| vec3::add(s, c));
    Some(vec3::scale(sum, 1.0 / near.len() as f64))
}

#[cfg(test)]
mod tests {
    use super::*;
    use meshio::primitives;

    /// An icosphere stretched into an ellipsoid and bent so that x ↦ −x is its only mirror.
    fn symmetric_mesh() -> TriMesh {
        primitives::icosphere(3)
            .map_positions(|p| {
                [
                    2.0 * p[0],
                    p[1] + 0.3 * p[0] * p[0],
                    0.5 * p[2] + 0.2 * p[1],
                ]
            })
            .unwrap()
    }

    const X_MIRROR: MirrorPlane = MirrorPlane {
        normal: [1.0, 0.0, 0.0],
        offset: 0.0,
    };

    #[test]
    fn exact_mirror_gives_an_exact_involutive_self_map() {
        let m = symmetric_mesh();
        let loc = SurfaceLocator::new(&m);
        // samples: every 3rd vertex with its exact mirror image
        let pairs = m
            .positions()
            .iter()
            .step_by(3)
            .map(|&x| (x, X_MIRROR.reflect(x)));
        let sm = SampledMirror::new(pairs).unwrap();
        // evaluated at the samples themselves the self-map is exact
        let sigma = dense_self_map(&m, &loc, |x| X_MIRROR.reflect(x)).unwrap();
        let unit = m.total_area().sqrt();
        for (v, s) in sigma.iter().enumerate() {
            let want = X_MIRROR.reflect(m.positions()[v]);
            assert!(vec3::dist(m.point_position(s), want) < 1e-9 * unit);
        }
        let inv = Stats::of(&involution_errors(&m, &sigma), unit);
        assert!(inv.max < 1e-9, "{inv:?}");
        // from samples: exact at the samples, off by at most the sample spacing elsewhere
        let sigma = dense_self_map(&m, &loc, |x| sm.image(x)).unwrap();
        let spacing = 3.0 * m.mean_edge_length();
        for (v, s) in sigma.iter().enumerate() {
            let want = X_MIRROR.reflect(m.positions()[v]);
            let err = vec3::dist(m.point_position(s), want);
            if v % 3 == 0 {
                assert!(err < 1e-9 * unit);
            } else {
                assert!(err < spacing, "vertex {v}: {err}");
            }
        }
        // symmetric truth far from the direct one on the mirrored parts
        let d = Stats::of(&mirror_distances(&m, &sigma), unit);
        assert!(d.mean > 0.3, "{d:?}");
    }

    #[test]
    fn mirror_plane_is_found_from_a_tilted_start() {
        // the symmetric mesh moved: plane normal (cos a, sin a, 0), offset 0.7
        let a: f64 = 0.3;
        let (c, s) = (a.cos(), a.sin());
        let m = symmetric_mesh()
            .map_positions(|p| {
                [
                    c * p[0] - s * p[1] + 0.7 * c,
                    s * p[0] + c * p[1] + 0.7 * s,
                    p[2],
                ]
            })
            .unwrap();
        let start = MirrorPlane {
            normal: [
                (c + 0.01) / (c + 0.01).hypot(s),
                s / (c + 0.01).hypot(s),
                0.0,
            ],
            offset: 0.69,
        };
        let vm = fit_mirror_plane(m.positions(), start, 20).unwrap();
        let n = vm.plane.normal;
        assert!(
            (n[0] - c).abs() < 1e-9 && (n[1] - s).abs() < 1e-9 && n[2].abs() < 1e-9,
            "{n:?}"
        );
        assert!((vm.plane.offset - 0.7).abs() < 1e-9);
        assert_eq!(vm.involution_exact, 1.0);
        assert!(vm.mean_reflection_distance < 1e-9);
        // the vertex map is an involution and a bijection
        let mut seen = vec![false; vm.map.len()];
        for &t in &vm.map {
            seen[t as usize] = true;
        }
        assert!(seen.iter().all(|&b| b));
    }

    #[test]
    fn frame_fit_recovers_scale_and_translation_and_keeps_identity() {
        let m = symmetric_mesh();
        let loc = SurfaceLocator::new(&m);
        // points on the surface (vertices), then moved by the inverse of (s, t)
        let (s, t) = (1.01, [0.02, -0.01, 0.005]);
        let pts: Vec<[f64; 3]> = m
            .positions()
            .iter()
            .map(|&x| vec3::scale(vec3::sub(x, t), 1.0 / s))
            .collect();
        let f = fit_frame(&pts, &m, &loc, 50).unwrap();
        assert!(f.mean_before > 0.005, "{f:?}");
        // point-to-point ICP slides slowly along the surface: 90 % of the offset recovered
        assert!((f.scale - s).abs() < 1e-3, "{f:?}");
        assert!(vec3::dist(f.translation, t) < 0.1 * vec3::norm(t), "{f:?}");
        assert!(f.mean_after < 0.05 * f.mean_before, "{f:?}");
        // already in frame: identity, zero distance
        let f = fit_frame(m.positions(), &m, &loc, 5).unwrap();
        assert_eq!(f.scale, 1.0);
        assert_eq!(f.translation, [0.0; 3]);
        assert!(f.mean_after < 1e-12);
    }

    #[test]
    fn sampled_mirror_merges_duplicate_samples() {
        let sm = SampledMirror::new([
            ([0.0, 0.0, 0.0], [1.0, 0.0, 0.0]),
            ([0.0, 0.0, 0.0], [3.0, 0.0, 0.0]),
            ([5.0, 0.0, 0.0], [-5.0, 0.0, 0.0]),
        ])
        .unwrap();
        assert_eq!(sm.len(), 2);
        assert_eq!(sm.image([0.4, 0.0, 0.0]), [2.0, 0.0, 0.0]);
        assert_eq!(sm.image([4.0, 1.0, 0.0]), [-5.0, 0.0, 0.0]);
        assert!(SampledMirror::new(std::iter::empty()).is_err());
    }

    #[test]
    fn consensus_drops_the_outlier() {
        let c = [[0.0, 0.0, 0.0], [0.2, 0.0, 0.0], [5.0, 0.0, 0.0]];
        assert_eq!(consensus(&c, 1.0), Some([0.1, 0.0, 0.0]));
        let c = [[0.0, 0.0, 0.0], [0.3, 0.0, 0.0], [0.6, 0.0, 0.0]];
        let m = consensus(&c, 1.0).unwrap();
        assert!((m[0] - 0.3).abs() < 1e-15);
        assert_eq!(consensus(&[], 1.0), None);
    }
}
