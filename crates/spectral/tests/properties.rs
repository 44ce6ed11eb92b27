//! Randomized properties (proptest) of both Laplacians on perturbed meshes.

use meshio::{TriMesh, primitives};
use proptest::prelude::*;
use spectral::{Laplacian, LaplacianKind, RobustOptions};

fn perturbed_sphere(offsets: &[(f64, f64, f64)]) -> TriMesh {
    let s = primitives::icosphere(1);
    let pos: Vec<[f64; 3]> = s
        .positions()
        .iter()
        .zip(offsets.iter().cycle())
        .map(|(p, o)| [p[0] + o.0, p[1] + o.1, p[2] + o.2])
        .collect();
    TriMesh::new(pos, s.faces().to_vec()).unwrap()
}

fn entries(lap: &Laplacian) -> Vec<(usize, usize, f64)> {
    let l = lap.stiffness.as_ref();
    let mut out = Vec::new();
    for j in 0..l.ncols() {
        for (&i, &v) in l.row_idx_of_col_raw(j).iter().zip(l.val_of_col(j)) {
            out.push((i, j, v));
        }
    }
    out
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn both_laplacians_are_symmetric_with_zero_row_sums(
        offsets in prop::collection::vec((-0.3f64..0.3, -0.3f64..0.3, -0.3f64..0.3), 42)
    ) {
        let mesh = perturbed_sphere(&offsets);
        for kind in [LaplacianKind::Cotangent, LaplacianKind::Robust] {
            let lap = Laplacian::new(&mesh, kind).unwrap();
            let norm = lap.stiffness_norm_inf();
            let mut rows = vec![0.0; lap.n()];
            let e = entries(&lap);
            let mut map = std::collections::HashMap::new();
            for &(i, j, v) in &e {
                rows[i] += v;
                map.insert((i, j), v);
            }
            for &(i, j, v) in &e {
                prop_assert_eq!(map.get(&(j, i)).copied().map(f64::to_bits), Some(v.to_bits()));
            }
            for r in rows {
                prop_assert!(r.abs() <= 1e-12 * norm);
            }
            prop_assert!((lap.total_mass() - mesh.total_area()).abs() <= 1e-4 * mesh.total_area());
        }
    }

    #[test]
    fn robust_weights_are_nonnegative_on_closed_meshes(
        offsets in prop::collection::vec((-0.4f64..0.4, -0.4f64..0.4, -0.4f64..0.4), 42)
    ) {
        let mesh = perturbed_sphere(&offsets);
        let (lap, report) = Laplacian::robust(&mesh, &RobustOptions::default()).unwrap();
        prop_assert!(!report.hit_flip_limit);
        let scale = lap.stiffness_norm_inf();
        for (i, j, v) in entries(&lap) {
            if i != j {
                prop_assert!(v <= 1e-12 * scale, "L[{},{}] = {}", i, j, v);
            }
        }
    }
}
