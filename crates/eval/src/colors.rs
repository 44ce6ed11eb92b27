//! Colours of an error field on the source mesh, for pictures of where a map is wrong (the
//! paper's Fig. 2: a map's errors drawn on the shape, before and after refinement).

use meshio::{SurfacePoint, TriMesh};

/// Colour of a vertex that has no ground-truth point (grey).
pub const NO_TRUTH: [u8; 3] = [150, 150, 150];

/// The stops of the colour scale (ColorBrewer's sequential YlOrRd): error 0 is pale yellow,
/// `max` and above dark red.
const STOPS: [[f64; 3]; 5] = [
    [255.0, 255.0, 204.0],
    [254.0, 204.0, 92.0],
    [253.0, 141.0, 60.0],
    [227.0, 26.0, 28.0],
    [128.0, 0.0, 38.0],
];

/// The colour of error `e` on a scale from 0 to `max` (linear between the five stops of
/// ColorBrewer's YlOrRd; errors at or above `max`, infinite ones included, get the last stop;
/// negative or NaN errors the first). `max ≤ 0` or non-finite: every finite error above 0 is
/// at the top. O(1).
pub fn error_color(e: f64, max: f64) -> [u8; 3] {
    let t = if e.is_nan() || e <= 0.0 {
        0.0
    } else if !(max.is_finite() && max > 0.0) {
        1.0
    } else {
        (e / max).min(1.0)
    };
    let x = t * (STOPS.len() - 1) as f64;
    let i = (x.floor() as usize).min(STOPS.len() - 2);
    let f = x - i as f64;
    [0, 1, 2].map(|c| (STOPS[i][c] + f * (STOPS[i + 1][c] - STOPS[i][c])).round() as u8)
}

/// Per-vertex colours of the source mesh from the errors of its ground-truth points:
/// `errors[k]` belongs to the source point `points[k]` (a vertex, or a face point, which
/// colours the nearest corner of its face). A vertex with several points takes the largest of
/// their errors; a vertex with none is [`NO_TRUTH`] grey. Points that are not on the mesh are
/// skipped. O(n + points).
///
/// Returns `None` when `points` and `errors` differ in length.
pub fn vertex_error_colors(
    source: &TriMesh,
    points: &[SurfacePoint],
    errors: &[f64],
    max: f64,
) -> Option<Vec<[u8; 3]>> {
    if points.len() != errors.len() {
        return None;
    }
    let n = source.n_vertices();
    let faces = source.faces();
    let mut worst: Vec<Option<f64>> = vec![None; n];
    for (p, &e) in points.iter().zip(errors) {
        let v = match *p {
            SurfacePoint::Vertex(v) => v as usize,
            SurfacePoint::Face { face, .. } if (face as usize) < faces.len() => {
                p.nearest_vertex(faces) as usize
            }
            SurfacePoint::Face { .. } => continue,
        };
        if v < n {
            let e = if e.is_nan() { f64::INFINITY } else { e };
            worst[v] = Some(worst[v].map_or(e, |w: f64| w.max(e)));
        }
    }
    Some(
        worst
            .into_iter()
            .map(|w| w.map_or(NO_TRUTH, |e| error_color(e, max)))
            .collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_scale_runs_from_pale_yellow_to_dark_red_and_darkens_monotonically() {
        assert_eq!(error_color(0.0, 0.1), [255, 255, 204]);
        assert_eq!(error_color(0.1, 0.1), [128, 0, 38]);
        assert_eq!(error_color(5.0, 0.1), [128, 0, 38]);
        assert_eq!(error_color(f64::INFINITY, 0.1), [128, 0, 38]);
        assert_eq!(error_color(-1.0, 0.1), [255, 255, 204]);
        assert_eq!(error_color(f64::NAN, 0.1), [255, 255, 204]);
        // the middle stop exactly, and a point between stops
        assert_eq!(error_color(0.05, 0.1), [253, 141, 60]);
        assert_eq!(error_color(0.0125, 0.1), [255, 230, 148]);
        // brightness (sum of channels) never rises with the error
        let mut last = u32::MAX;
        for k in 0..=200 {
            let c = error_color(k as f64 * 0.001, 0.1);
            let s = c.iter().map(|&x| x as u32).sum::<u32>();
            assert!(s <= last, "at {k}: {s} > {last}");
            last = s;
        }
    }

    #[test]
    fn vertices_take_the_worst_error_of_their_points_and_grey_without_any() {
        let m = TriMesh::new(
            vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [0.0, 1.0, 0.0],
                [1.0, 1.0, 0.0],
            ],
            vec![[0, 1, 2], [1, 3, 2]],
        )
        .unwrap();
        let points = [
            SurfacePoint::Vertex(0),
            SurfacePoint::Vertex(0),
            SurfacePoint::Face {
                face: 1,
                bary: [0.1, 0.8, 0.1],
            },
            SurfacePoint::Face {
                face: 7,
                bary: [1.0, 0.0, 0.0],
            },
        ];
        let c = vertex_error_colors(&m, &points, &[0.0, 0.1, 0.05, 0.0], 0.1).unwrap();
        assert_eq!(c[0], error_color(0.1, 0.1));
        assert_eq!(c[1], NO_TRUTH);
        assert_eq!(c[2], NO_TRUTH);
        assert_eq!(c[3], error_color(0.05, 0.1));
        assert!(vertex_error_colors(&m, &points, &[0.0], 0.1).is_none());
    }
}
