//! Chiral (orientation-sensitive) descriptors.
//!
//! Intrinsic descriptors such as the WKS are the same on a shape and on its mirror image, so a
//! map built from them cannot tell left from right. For two scalar fields `f`, `g` on an
//! oriented surface with unit normal `n`, the field
//!
//! `χ(f, g) = n · (∇f × ∇g)`
//!
//! (the signed area element of the map `x ↦ (f(x), g(x))`) is unchanged by orientation-preserving
//! isometries and changes sign under orientation-reversing ones. Built from pairs of intrinsic
//! descriptors it is a pointwise descriptor that tells left from right and flags locally
//! mirrored regions of a map: the pointwise counterpart of the orientation term of Ren et al.
//! 2018 (which uses the same operator `n × ∇`). It is extrinsic only through the orientation of
//! the normals, which must be consistent on both meshes (outward on closed meshes).

use faer::{Mat, MatRef};
use meshio::TriMesh;
use meshio::vec3::{cross, dot, norm, scale, sub};

use crate::error::{Result, SpectralError};

/// `χ(d_a, d_b)` for each pair `(a, b)` of columns of `descriptors` (n × q, rows = vertices of
/// `mesh`), one column per pair, each column scaled to unit mass norm (`Σ_i s_i χ_i² = 1` with
/// the lumped areas `s_i`) so that columns are comparable across meshes of any size.
///
/// The gradient of a column is the piecewise-linear one per face; a vertex takes the
/// area-weighted mean of its faces' values. Degenerate (zero-area) faces are skipped.
/// Output n × pairs. Cost O(f · pairs).
///
/// # Errors
/// [`SpectralError::InvalidArgument`] when `descriptors` does not have one row per vertex or a
/// pair index is out of range.
pub fn chiral_descriptors(
    mesh: &TriMesh,
    descriptors: MatRef<'_, f64>,
    pairs: &[(usize, usize)],
) -> Result<Mat<f64>> {
    let n = mesh.n_vertices();
    if descriptors.nrows() != n {
        return Err(SpectralError::InvalidArgument(format!(
            "chiral descriptors: {} descriptor rows for {n} vertices",
            descriptors.nrows()
        )));
    }
    let q = descriptors.ncols();
    if let Some(&(a, b)) = pairs.iter().find(|&&(a, b)| a >= q || b >= q) {
        return Err(SpectralError::InvalidArgument(format!(
            "chiral descriptors: pair ({a}, {b}) out of range for {q} columns"
        )));
    }
    let p = mesh.positions();
    let mut out = Mat::<f64>::zeros(n, pairs.len());
    let mut weight = vec![0.0; n];
    for &[i, j, k] in mesh.faces() {
        let (i, j, k) = (i as usize, j as usize, k as usize);
        let nr = cross(sub(p[j], p[i]), sub(p[k], p[i]));
        let twice_area = norm(nr);
        if twice_area <= 0.0 || !twice_area.is_finite() {
            continue;
        }
        let nu = scale(nr, 1.0 / twice_area);
        // ∇φ_v = n × (opposite edge, counter-clockwise) / (2A)
        let g = |a: [f64; 3], b: [f64; 3]| scale(cross(nu, sub(b, a)), 1.0 / twice_area);
        let (gi, gj, gk) = (g(p[j], p[k]), g(p[k], p[i]), g(p[i], p[j]));
        let grad = |c: usize| -> [f64; 3] {
            let (fi, fj, fk) = (
                descriptors[(i, c)],
                descriptors[(j, c)],
                descriptors[(k, c)],
            );
            [
                fi * gi[0] + fj * gj[0] + fk * gk[0],
                fi * gi[1] + fj * gj[1] + fk * gk[1],
                fi * gi[2] + fj * gj[2] + fk * gk[2],
            ]
        };
        let area = 0.5 * twice_area;
        for (col, &(a, b)) in pairs.iter().enumerate() {
            let chi = dot(nu, cross(grad(a), grad(b)));
            for v in [i, j, k] {
                out[(v, col)] += area * chi;
            }
        }
        for v in [i, j, k] {
            weight[v] += area;
        }
    }
    let mass = mesh.vertex_areas();
    for col in 0..pairs.len() {
        let mut norm2 = 0.0;
        for v in 0..n {
            if weight[v] > 0.0 {
                out[(v, col)] /= weight[v];
            }
            norm2 += mass[v] * out[(v, col)] * out[(v, col)];
        }
        if norm2 > 0.0 {
            let s = 1.0 / norm2.sqrt();
            for v in 0..n {
                out[(v, col)] *= s;
            }
        }
    }
    Ok(out)
}
