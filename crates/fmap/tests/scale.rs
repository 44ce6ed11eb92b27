//! ZoomOut at scale (`fmap::zoomout_sampled`, `fmap::local_nearest`): the local search is the
//! exact nearest neighbour when its neighbourhoods cover everything, the sub-sampled ZoomOut
//! recovers a known map as the exact one does, and the automatic choice follows the threshold.

mod common;

use common::blob;
use faer::Mat;
use fmap::{
    FunctionalMap, PipelineOptions, PreparedShape, Sampling, ZoomOutOptions, fmap_from_point_map,
    local_nearest, nearest_neighbors, uses_sampled_zoomout, zoomout, zoomout_auto, zoomout_sampled,
};

fn prepared(subdiv: u32) -> PreparedShape {
    let opts = PipelineOptions {
        n_eigen: 40,
        ..Default::default()
    };
    PreparedShape::new(&blob(subdiv), &opts).unwrap().0
}

#[test]
fn sampling_cells_partition_the_vertices() {
    let s = prepared(3);
    let smp = Sampling::new(&s.mesh, 50, 6);
    assert_eq!(smp.len(), 50);
    let mut seen = vec![false; s.mesh.n_vertices()];
    for c in 0..smp.len() {
        // every sample is in its own cell, cells are ascending, disjoint and cover everything
        assert!(smp.cell(c).contains(&smp.ids[c]));
        assert!(smp.cell(c).windows(2).all(|w| w[0] < w[1]));
        for &v in smp.cell(c) {
            assert!(!seen[v as usize]);
            seen[v as usize] = true;
        }
        assert_eq!(smp.near[c].len(), 6);
        assert_eq!(smp.near[c][0] as usize, c);
    }
    assert!(seen.iter().all(|&x| x));
}

#[test]
fn local_nearest_is_exact_when_the_neighbourhoods_cover_the_data() {
    let s = prepared(3);
    let t = prepared(2);
    let k = 12;
    let q = s.basis.vectors.as_ref().subcols(0, k);
    let d = t.basis.vectors.as_ref().subcols(0, k);
    let qs = Sampling::new(&s.mesh, 30, 30);
    // every target sample's neighbourhood is all target samples
    let ds = Sampling::new(&t.mesh, 20, 20);
    let guess: Vec<u32> = (0..qs.len() as u32).map(|i| i % 20).collect();
    let local = local_nearest(q, d, &qs, &ds, &guess).unwrap();
    assert_eq!(local, nearest_neighbors(q, d).unwrap());
    // inconsistent sizes are typed errors
    assert!(local_nearest(q, d, &ds, &qs, &guess).is_err());
    let bad = Mat::<f64>::zeros(q.nrows(), k + 1);
    assert!(local_nearest(bad.as_ref(), d, &qs, &ds, &guess).is_err());
}

#[test]
fn local_nearest_is_the_brute_force_over_each_cells_candidates() {
    let s = prepared(3);
    let t = prepared(3);
    let k = 20;
    let q = s.basis.vectors.as_ref().subcols(0, k);
    let d = t.basis.vectors.as_ref().subcols(0, k);
    let qs = Sampling::new(&s.mesh, 40, 3);
    let ds = Sampling::new(&t.mesh, 40, 3);
    // scattered guesses: most candidate sets do not hold the global nearest neighbour
    let guess: Vec<u32> = (0..qs.len() as u32).map(|i| (i * 7) % 40).collect();
    let local = local_nearest(q, d, &qs, &ds, &guess).unwrap();
    for a in 0..qs.len() {
        let mut cand: Vec<u32> = ds.near[guess[a] as usize]
            .iter()
            .flat_map(|&c| ds.cell(c as usize).iter().copied())
            .collect();
        cand.sort_unstable();
        let x = Mat::from_fn(cand.len(), k, |i, c| d[(cand[i] as usize, c)]);
        for &v in qs.cell(a) {
            let row = Mat::from_fn(1, k, |_, c| q[(v as usize, c)]);
            let want = fmap::nearest_neighbors_exhaustive(row.as_ref(), x.as_ref()).unwrap();
            assert_eq!(local[v as usize], cand[want[0] as usize], "vertex {v}");
        }
    }
}

#[test]
fn sampled_zoomout_recovers_the_identity_like_the_exact_one() {
    let s = prepared(4); // 2562 vertices
    let id: Vec<u32> = (0..s.mesh.n_vertices() as u32).collect();
    // a perturbed start: the identity map of size 10 with its off-diagonal noise
    let mut fm = fmap_from_point_map(&id, &s.basis, &s.basis, 10, 10).unwrap();
    for i in 0..10 {
        for j in 0..10 {
            if i != j {
                fm.c[(i, j)] += 0.05 * (((i * 7 + j * 3) % 5) as f64 - 2.0) / 2.0;
            }
        }
    }
    let fm = FunctionalMap::new(fm.c);
    let zo = ZoomOutOptions {
        k_final: 30,
        step: 5,
        n_samples: 600,
        local_cells: 16,
        ..Default::default()
    };
    let (c_ex, map_ex) = zoomout(&fm, &s.basis, &s.basis, &zo).unwrap();
    let (c_sa, map_sa) =
        zoomout_sampled(&fm, (&s.mesh, &s.basis), (&s.mesh, &s.basis), &zo).unwrap();
    assert_eq!(c_sa.k_source(), c_ex.k_source());
    let hits = |m: &[u32]| {
        m.iter()
            .enumerate()
            .filter(|(i, v)| **v as usize == *i)
            .count()
    };
    let n = id.len();
    assert!(hits(&map_ex) as f64 > 0.99 * n as f64, "{}", hits(&map_ex));
    assert!(hits(&map_sa) as f64 > 0.99 * n as f64, "{}", hits(&map_sa));
    // a non-square start is refused by the sampled variant, and taken by zoomout_auto
    let rect = FunctionalMap::new(Mat::from_fn(10, 12, |i, j| f64::from(u8::from(i == j))));
    assert!(zoomout_sampled(&rect, (&s.mesh, &s.basis), (&s.mesh, &s.basis), &zo).is_err());
    let forced = ZoomOutOptions {
        sampled_above: 0,
        ..zo.clone()
    };
    assert!(zoomout_auto(&rect, (&s.mesh, &s.basis), (&s.mesh, &s.basis), &forced).is_ok());
    // the automatic choice: exact below the threshold, bit for bit
    let (c_auto, map_auto) =
        zoomout_auto(&fm, (&s.mesh, &s.basis), (&s.mesh, &s.basis), &zo).unwrap();
    assert_eq!(map_auto, map_ex);
    assert_eq!(c_auto.c, c_ex.c);
    let (_, map_forced) =
        zoomout_auto(&fm, (&s.mesh, &s.basis), (&s.mesh, &s.basis), &forced).unwrap();
    assert_eq!(map_forced, map_sa);
}

#[test]
fn the_threshold_is_on_the_larger_mesh() {
    let o = ZoomOutOptions::default();
    assert!(!uses_sampled_zoomout(5000, 5000, &o));
    assert!(!uses_sampled_zoomout(10_000, 9000, &o));
    assert!(uses_sampled_zoomout(10_001, 5000, &o));
    assert!(uses_sampled_zoomout(5000, 52_565, &o));
    let never = ZoomOutOptions {
        sampled_above: usize::MAX,
        ..o
    };
    assert!(!uses_sampled_zoomout(1 << 30, 1 << 30, &never));
}
