//! From the mesh a front end matched (repaired: problems removed, the largest component kept,
//! duplicates welded) back to the mesh it was given: the one rule the CLI's and the Python
//! package's `match` use to give a map on the input's vertex ids.

use faer::Mat;
use meshio::TriMesh;

use crate::Result;

/// For every vertex of `original` (the mesh as given), the vertex of `kept` (the repaired mesh
/// the pair was matched on) that stands for it: the vertex itself when it was kept
/// (`vertex_map[new] = original id`), else the kept vertex nearest to it in space (ties: the
/// smallest id; exact, [`fmap::nearest_neighbors`]). A removed vertex (another component, a
/// welded duplicate, an unreferenced one) so takes the map of its nearest kept vertex.
/// O(n) plus O(r · n) for the r removed vertices.
///
/// # Errors
/// [`PipelineError::Fmap`](crate::PipelineError::Fmap) when `kept` has no vertex while some
/// vertex was removed, or `vertex_map` names an original vertex out of range.
pub fn kept_vertex_of_original(
    original: &TriMesh,
    kept: &TriMesh,
    vertex_map: &[u32],
) -> Result<Vec<u32>> {
    let n = original.n_vertices();
    let mut inv = kept_ids(vertex_map, n)?;
    let removed: Vec<usize> = (0..n).filter(|&v| inv[v].is_none()).collect();
    if !removed.is_empty() {
        let (op, kp) = (original.positions(), kept.positions());
        let query = Mat::from_fn(removed.len(), 3, |i, c| op[removed[i]][c]);
        let data = Mat::from_fn(kp.len(), 3, |i, c| kp[i][c]);
        let nearest = fmap::nearest_neighbors(query.as_ref(), data.as_ref())?;
        for (&v, j) in removed.iter().zip(nearest) {
            inv[v] = Some(j);
        }
    }
    Ok(inv
        .into_iter()
        .map(|v| v.expect("every vertex set"))
        .collect())
}

/// The inverse of a repair's vertex map (`vertex_map[new] = original id`): for each of the
/// `n_original` input vertices its kept id, `None` for a removed vertex. O(n).
///
/// # Errors
/// [`PipelineError::Fmap`](crate::PipelineError::Fmap) when `vertex_map` names an original
/// vertex out of range.
pub fn kept_ids(vertex_map: &[u32], n_original: usize) -> Result<Vec<Option<u32>>> {
    let mut inv: Vec<Option<u32>> = vec![None; n_original];
    for (new, &old) in vertex_map.iter().enumerate() {
        let slot = inv.get_mut(old as usize).ok_or_else(|| {
            fmap::FmapError::InvalidArgument(format!(
                "kept vertex {new} stands for original vertex {old}, of {n_original}"
            ))
        })?;
        *slot = Some(new as u32);
    }
    Ok(inv)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kept_vertices_stand_for_themselves_and_removed_ones_for_their_nearest() {
        // two components: a unit square (kept, renumbered) and a far triangle (removed)
        let original = TriMesh::new(
            vec![
                [5.0, 5.0, 0.0],
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [1.0, 1.0, 0.0],
                [0.0, 1.0, 0.0],
                [6.0, 5.0, 0.0],
                [5.0, 6.0, 0.0],
            ],
            vec![[1, 2, 3], [1, 3, 4], [0, 5, 6]],
        )
        .unwrap();
        let vertex_map = [1u32, 2, 3, 4];
        let kept = TriMesh::new(
            vertex_map
                .iter()
                .map(|&v| original.positions()[v as usize])
                .collect(),
            vec![[0, 1, 2], [0, 2, 3]],
        )
        .unwrap();
        let k = kept_vertex_of_original(&original, &kept, &vertex_map).unwrap();
        // kept 0..3 are originals 1..4; the removed 0, 5 and 6 are nearest to (1, 1) = kept 2
        assert_eq!(k, vec![2, 0, 1, 2, 3, 2, 2]);
        let all: Vec<u32> = (0..7).collect();
        assert_eq!(
            kept_vertex_of_original(&original, &original, &all).unwrap(),
            all
        );
        assert!(kept_vertex_of_original(&original, &kept, &[1, 2, 3, 9]).is_err());
        assert_eq!(
            kept_ids(&vertex_map, 7).unwrap(),
            vec![None, Some(0), Some(1), Some(2), Some(3), None, None]
        );
    }
}
