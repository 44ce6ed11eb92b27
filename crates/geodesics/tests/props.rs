//! Property tests: random surface-point sources never panic and give sane fields.

use geodesics::{FastMarching, GeodesicError};
use meshio::{SurfacePoint, primitives};
use proptest::prelude::*;

fn bary_strategy() -> impl Strategy<Value = [f64; 3]> {
    (0.0f64..1.0, 0.0f64..1.0).prop_map(|(u, v)| {
        let (u, v) = if u + v > 1.0 {
            (1.0 - u, 1.0 - v)
        } else {
            (u, v)
        };
        [1.0 - u - v, u, v]
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn random_surface_point_sources_give_finite_nonnegative_distances(
        face in 0u32..320,
        bary in bary_strategy(),
        radius in prop::option::of(0.0f64..2.0),
    ) {
        let s = primitives::icosphere(2);
        let fm = FastMarching::new(&s);
        let src = SurfacePoint::Face { face, bary };
        let d = fm.distances(&[src], radius).unwrap();
        let x = s.point_position(&src);
        for (v, p) in s.positions().iter().enumerate() {
            prop_assert!(d[v] >= 0.0);
            match radius {
                None => prop_assert!(d[v].is_finite()),
                Some(r) => prop_assert!(d[v] <= r || d[v].is_infinite()),
            }
            if d[v].is_finite() {
                // never shorter than the straight segment in space
                prop_assert!(d[v] >= meshio::vec3::dist(x, *p) - 1e-12);
            }
        }
        // the source face's corners carry the exact in-plane distances
        for &c in &s.faces()[face as usize] {
            let e = meshio::vec3::dist(x, s.positions()[c as usize]);
            if radius.is_none_or(|r| e <= r) {
                prop_assert!((d[c as usize] - e).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn arbitrary_user_points_never_panic(
        face in any::<u32>(),
        vertex in any::<u32>(),
        bary in prop::array::uniform3(prop::num::f64::ANY),
        radius in prop::num::f64::ANY,
    ) {
        let s = primitives::icosphere(1);
        let fm = FastMarching::new(&s);
        let srcs = [SurfacePoint::Face { face, bary }, SurfacePoint::Vertex(vertex)];
        match fm.distances(&srcs, Some(radius)) {
            Ok(d) => prop_assert!(d.iter().all(|x| *x >= 0.0)),
            Err(e) => {
                let expected = matches!(
                    e,
                    GeodesicError::FaceOutOfRange { .. }
                        | GeodesicError::VertexOutOfRange { .. }
                        | GeodesicError::InvalidBarycentric { .. }
                        | GeodesicError::InvalidRadius { .. }
                );
                prop_assert!(expected, "unexpected error {}", e);
            }
        }
        let mut ws = fm.workspace();
        let _ = fm.surface_distance(&mut ws, &srcs[1], &srcs[0]);
    }
}
