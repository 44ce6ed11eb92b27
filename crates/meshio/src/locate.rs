//! Closest points on a mesh surface: an axis-aligned bounding-box tree over the triangles.

use crate::mesh::{TriMesh, vec3};
use crate::surface_point::SurfacePoint;

/// Closest point of triangle `(a, b, c)` to `p`, as barycentric weights (Ericson, *Real-Time
/// Collision Detection*, §5.1.5). Degenerate triangles give a point on their longest edge.
pub fn closest_point_on_triangle(p: [f64; 3], a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> [f64; 3] {
    use vec3::{dot, sub};
    let ab = sub(b, a);
    let ac = sub(c, a);
    let ap = sub(p, a);
    let d1 = dot(ab, ap);
    let d2 = dot(ac, ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return [1.0, 0.0, 0.0];
    }
    let bp = sub(p, b);
    let d3 = dot(ab, bp);
    let d4 = dot(ac, bp);
    if d3 >= 0.0 && d4 <= d3 {
        return [0.0, 1.0, 0.0];
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return [1.0 - v, v, 0.0];
    }
    let cp = sub(p, c);
    let d5 = dot(ab, cp);
    let d6 = dot(ac, cp);
    if d6 >= 0.0 && d5 <= d6 {
        return [0.0, 0.0, 1.0];
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return [1.0 - w, 0.0, w];
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return [0.0, 1.0 - w, w];
    }
    let denom = va + vb + vc;
    if denom.abs() < f64::MIN_POSITIVE || !denom.is_finite() {
        // degenerate: best of the three edges' endpoints-projections
        let seg = |x: [f64; 3], y: [f64; 3]| {
            let d = sub(y, x);
            let l = dot(d, d);
            if l > 0.0 {
                (dot(sub(p, x), d) / l).clamp(0.0, 1.0)
            } else {
                0.0
            }
        };
        let cands = [
            {
                let t = seg(a, b);
                [1.0 - t, t, 0.0]
            },
            {
                let t = seg(b, c);
                [0.0, 1.0 - t, t]
            },
            {
                let t = seg(a, c);
                [1.0 - t, 0.0, t]
            },
        ];
        let pos = |w: [f64; 3]| [0, 1, 2].map(|k| w[0] * a[k] + w[1] * b[k] + w[2] * c[k]);
        return *cands
            .iter()
            .min_by(|x, y| vec3::dist(pos(**x), p).total_cmp(&vec3::dist(pos(**y), p)))
            .unwrap_or(&cands[0]);
    }
    let v = vb / denom;
    let w = vc / denom;
    [1.0 - v - w, v, w]
}

#[derive(Clone, Debug)]
struct Node {
    min: [f64; 3],
    max: [f64; 3],
    /// leaf: faces `start..start+count` of `order`; inner: children `start`, `start+1`.
    start: u32,
    count: u32,
}

/// Answers "which surface point of this mesh is closest to x?" in O(log f) per query on typical
/// meshes, after an O(f log f) build. Exact (not approximate): the tree is searched with
/// box-distance pruning.
#[derive(Clone, Debug)]
pub struct SurfaceLocator {
    nodes: Vec<Node>,
    order: Vec<u32>,
    corners: Vec<[[f64; 3]; 3]>,
}

const LEAF: usize = 4;

impl SurfaceLocator {
    /// Builds the tree over the mesh's faces (degenerate faces included).
    pub fn new(mesh: &TriMesh) -> SurfaceLocator {
        let corners: Vec<[[f64; 3]; 3]> =
            (0..mesh.n_faces()).map(|f| mesh.face_corners(f)).collect();
        let centroids: Vec<[f64; 3]> = corners
            .iter()
            .map(|c| [0, 1, 2].map(|k| (c[0][k] + c[1][k] + c[2][k]) / 3.0))
            .collect();
        let mut order: Vec<u32> = (0..mesh.n_faces() as u32).collect();
        let mut nodes = Vec::with_capacity(2 * mesh.n_faces() / LEAF + 1);
        nodes.push(Node {
            min: [0.0; 3],
            max: [0.0; 3],
            start: 0,
            count: order.len() as u32,
        });
        let mut stack = vec![0usize];
        while let Some(ni) = stack.pop() {
            let (s, n) = (nodes[ni].start as usize, nodes[ni].count as usize);
            let mut min = [f64::INFINITY; 3];
            let mut max = [f64::NEG_INFINITY; 3];
            for &f in &order[s..s + n] {
                for p in &corners[f as usize] {
                    for k in 0..3 {
                        min[k] = min[k].min(p[k]);
                        max[k] = max[k].max(p[k]);
                    }
                }
            }
            nodes[ni].min = min;
            nodes[ni].max = max;
            if n <= LEAF {
                continue;
            }
            let axis = (0..3)
                .max_by(|&a, &b| (max[a] - min[a]).total_cmp(&(max[b] - min[b])))
                .unwrap_or(0);
            let slice = &mut order[s..s + n];
            slice.select_nth_unstable_by(n / 2, |&x, &y| {
                centroids[x as usize][axis]
                    .total_cmp(&centroids[y as usize][axis])
                    .then(x.cmp(&y))
            });
            let left = nodes.len();
            nodes.push(Node {
                min,
                max,
                start: s as u32,
                count: (n / 2) as u32,
            });
            nodes.push(Node {
                min,
                max,
                start: (s + n / 2) as u32,
                count: (n - n / 2) as u32,
            });
            nodes[ni].start = left as u32;
            nodes[ni].count = 0; // inner node marker
            stack.push(left);
            stack.push(left + 1);
        }
        SurfaceLocator {
            nodes,
            order,
            corners,
        }
    }

    fn box_dist2(n: &Node, p: [f64; 3]) -> f64 {
        let mut d = 0.0;
        for k in 0..3 {
            let e = (n.min[k] - p[k]).max(0.0).max(p[k] - n.max[k]);
            d += e * e;
        }
        d
    }

    /// The closest surface point to `x` and its Euclidean distance; `None` for a mesh without
    /// faces. Ties go to the lowest face index, so results are deterministic.
    pub fn closest(&self, x: [f64; 3]) -> Option<(SurfacePoint, f64)> {
        if self.order.is_empty() {
            return None;
        }
        let mut best = (f64::INFINITY, u32::MAX, [0.0; 3]);
        let mut stack = vec![0usize];
        while let Some(ni) = stack.pop() {
            let n = &self.nodes[ni];
            if Self::box_dist2(n, x) > best.0 {
                continue;
            }
            if n.count > 0 {
                for &f in &self.order[n.start as usize..(n.start + n.count) as usize] {
                    let [a, b, c] = self.corners[f as usize];
                    let w = closest_point_on_triangle(x, a, b, c);
                    let q = [0, 1, 2].map(|k| w[0] * a[k] + w[1] * b[k] + w[2] * c[k]);
                    let d2 = vec3::dot(vec3::sub(q, x), vec3::sub(q, x));
                    if d2 < best.0 || (d2 == best.0 && f < best.1) {
                        best = (d2, f, w);
                    }
                }
            } else {
                let (l, r) = (n.start as usize, n.start as usize + 1);
                let (dl, dr) = (
                    Self::box_dist2(&self.nodes[l], x),
                    Self::box_dist2(&self.nodes[r], x),
                );
                // visit the nearer child first (pushed last)
                if dl <= dr {
                    stack.push(r);
                    stack.push(l);
                } else {
                    stack.push(l);
                    stack.push(r);
                }
            }
        }
        Some((
            SurfacePoint::Face {
                face: best.1,
                bary: best.2,
            },
            best.0.sqrt(),
        ))
    }
}
