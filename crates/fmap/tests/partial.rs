//! Partial functional maps and partial ZoomOut on the demo creature: a planar cut of the bent
//! pose matched into the rest pose, scored against the exact correspondence of the sphere
//! parameterization.

mod common;

use fmap::partial::{
    PartialPair, PartialZoomOutOptions, PfmOptions, partial_fmap, partial_rank, partial_zoomout,
    region_from_map, trim_region_to_area,
};
use meshio::primitives::Creature;
use meshio::{SurfaceLocator, SurfacePoint, TriMesh, vec3};

struct Case {
    part: TriMesh,
    whole: TriMesh,
    /// true point on the whole of every part vertex
    truth: Vec<SurfacePoint>,
    /// true covered region of the whole
    region: Vec<bool>,
}

/// The bent creature cut by the plane x = −0.2 (the left arm and leg removed), and the rest pose.
fn case() -> Case {
    let rest = Creature { bend: [0.0; 6] };
    let posed = Creature {
        bend: [1.2, -1.0, 0.8, -0.7, 0.5, 0.0],
    };
    let (whole, whole_params) = rest.mesh(4, 1);
    let (full_part, part_params) = posed.mesh(4, 2);
    // cut on the sphere parameter (so the cut is the same on both poses)
    let keep: Vec<bool> = part_params
        .positions()
        .iter()
        .map(|u| u[0] > -0.2)
        .collect();
    let faces: Vec<[u32; 3]> = full_part
        .faces()
        .iter()
        .filter(|f| f.iter().all(|&v| keep[v as usize]))
        .copied()
        .collect();
    let mut new_id = vec![u32::MAX; full_part.n_vertices()];
    let mut pos = Vec::new();
    let mut params = Vec::new();
    for f in &faces {
        for &v in f {
            if new_id[v as usize] == u32::MAX {
                new_id[v as usize] = pos.len() as u32;
                pos.push(full_part.positions()[v as usize]);
                params.push(part_params.positions()[v as usize]);
            }
        }
    }
    let faces: Vec<[u32; 3]> = faces
        .iter()
        .map(|f| f.map(|v| new_id[v as usize]))
        .collect();
    let part = TriMesh::new(pos, faces).unwrap();
    let loc = SurfaceLocator::new(&whole_params);
    let truth = params.iter().map(|&u| loc.closest(u).unwrap().0).collect();
    let region = whole_params
        .positions()
        .iter()
        .map(|u| u[0] > -0.2)
        .collect();
    Case {
        part,
        whole,
        truth,
        region,
    }
}

fn opts() -> fmap::PipelineOptions {
    let mut o = common::small_opts();
    o.n_eigen = 60;
    o
}

fn iou(a: &[bool], b: &[bool]) -> f64 {
    let i = a.iter().zip(b).filter(|(x, y)| **x && **y).count();
    let u = a.iter().zip(b).filter(|(x, y)| **x || **y).count();
    i as f64 / u as f64
}

/// Mean Euclidean error of a vertex map / √(area of the whole).
fn error(c: &Case, map: &[u32]) -> f64 {
    let s = c.whole.total_area().sqrt();
    map.iter()
        .zip(&c.truth)
        .map(|(&v, t)| vec3::dist(c.whole.positions()[v as usize], c.whole.point_position(t)))
        .sum::<f64>()
        / map.len() as f64
        / s
}

#[test]
fn rank_follows_the_area_ratio() {
    let c = case();
    let pair = PartialPair::new(&c.part, &c.whole, &opts()).unwrap();
    let ratio = pair.area_ratio;
    assert!((0.4..0.9).contains(&ratio), "area ratio {ratio}");
    // the part is at the whole's scale: its area is the ratio (whole: 1)
    assert!((pair.part.mesh.total_area() - ratio).abs() < 1e-9);
    assert!((pair.whole.mesh.total_area() - 1.0).abs() < 1e-9);
    // Weyl: r ≈ k · A_P / A_W
    let r = partial_rank(&pair.part.basis, &pair.whole.basis, 40);
    let weyl = 40.0 * ratio;
    assert!(
        (r as f64 - weyl).abs() <= 0.25 * weyl,
        "rank {r}, Weyl estimate {weyl:.1}"
    );
}

#[test]
fn pfm_and_partial_zoomout_recover_region_and_map() {
    let c = case();
    let o = opts();
    let pair = PartialPair::new(&c.part, &c.whole, &o).unwrap();
    let pfm_opts = PfmOptions {
        k: 30,
        ..PfmOptions::default()
    };
    let pfm = partial_fmap(&pair, &pfm_opts, &o).unwrap();
    assert_eq!(pfm.fmap.k_target(), 30);
    assert_eq!(pfm.fmap.k_source(), pfm.rank);
    assert!(pfm.indicator.iter().all(|x| (0.0..=1.0).contains(x)));
    let e_pfm = error(&c, &pfm.map);
    let iou_pfm = iou(&pfm.region, &c.region);
    let zo = partial_zoomout(
        &pair,
        &pfm.map,
        30,
        &PartialZoomOutOptions {
            k_final: 50,
            ..Default::default()
        },
    )
    .unwrap();
    let e_zo = error(&c, &zo.map);
    let iou_zo = iou(&zo.region, &c.region);
    eprintln!("PFM error {e_pfm:.4} IoU {iou_pfm:.3}; ZoomOut error {e_zo:.4} IoU {iou_zo:.3}");
    // measured: PFM 0.0674 / IoU 0.649, partial ZoomOut 0.0542 / IoU 0.860 (the PFM indicator
    // is the weak part: it stays blurred at the cut, ZoomOut's closed image is sharper)
    assert!(e_pfm < 0.08, "PFM error {e_pfm}");
    assert!(e_zo < 0.065, "partial ZoomOut error {e_zo}");
    assert!(e_zo < e_pfm, "ZoomOut {e_zo} should refine PFM {e_pfm}");
    assert!(iou_pfm > 0.6, "PFM IoU {iou_pfm}");
    assert!(iou_zo > 0.8, "ZoomOut IoU {iou_zo}");
}

#[test]
fn a_part_larger_than_the_whole_is_refused() {
    let c = case();
    let e = PartialPair::new(&c.whole, &c.part, &opts()).unwrap_err();
    let msg = e.to_string();
    assert!(msg.contains("must be smaller"), "{msg}");
}

#[test]
fn region_closing_fills_gaps_and_keeps_the_rest() {
    let m = meshio::primitives::icosphere(3);
    // every second vertex of the upper half
    let upper: Vec<u32> = (0..m.n_vertices() as u32)
        .filter(|&v| m.positions()[v as usize][2] > 0.0)
        .collect();
    let sparse: Vec<u32> = upper.iter().copied().step_by(2).collect();
    let r = region_from_map(&m, &sparse, 2);
    let truth: Vec<bool> = m.positions().iter().map(|p| p[2] > 0.0).collect();
    let score = iou(&r, &truth);
    assert!(score > 0.85, "IoU {score}");
    // a map hitting everything gives everything
    let all: Vec<u32> = (0..m.n_vertices() as u32).collect();
    assert!(region_from_map(&m, &all, 2).iter().all(|&x| x));
}

#[test]
fn trimming_to_the_area_erodes_an_overgrown_region_from_its_boundary() {
    let m = meshio::primitives::icosphere(4);
    let va = m.vertex_areas();
    let area = |r: &[bool]| -> f64 { (0..r.len()).filter(|&v| r[v]).map(|v| va[v]).sum() };
    // the cap z > 0.2, and a region grown beyond it (z > -0.2): trimmed to the cap's area it
    // is the cap again, up to the last ring
    let truth: Vec<bool> = m.positions().iter().map(|p| p[2] > 0.2).collect();
    let grown: Vec<bool> = m.positions().iter().map(|p| p[2] > -0.2).collect();
    let t = trim_region_to_area(&m, &grown, area(&truth));
    assert!(
        area(&t) <= area(&truth) + 1e-15,
        "{} > {}",
        area(&t),
        area(&truth)
    );
    let (before, after) = (iou(&grown, &truth), iou(&t, &truth));
    assert!(
        after > 0.95 && after > before + 0.2,
        "IoU {before} -> {after}"
    );
    // only region vertices are kept, and trimming again changes nothing
    assert!((0..t.len()).all(|v| !t[v] || grown[v]));
    assert_eq!(trim_region_to_area(&m, &t, area(&truth)), t);
    // no smaller than the area, or no vertex outside: unchanged
    assert_eq!(trim_region_to_area(&m, &grown, 10.0), grown);
    let all = vec![true; m.n_vertices()];
    assert_eq!(trim_region_to_area(&m, &all, 0.1), all);
}

/// The partial-aware search on the cut creature: its winner is globally right (the true map
/// scores at least as well as the winner, and a mirrored start, the left–right reflection of
/// the truth, scores worse through its reversed orientation).
#[test]
fn partial_search_finds_the_right_start_and_scores_the_mirror_worse() {
    use fmap::partial_search::{ExtraStart, PartialSearchOptions, partial_search_with};
    let c = case();
    let o = opts();
    let pair = PartialPair::new(&c.part, &c.whole, &o).unwrap();
    let near: Vec<u32> = c
        .truth
        .iter()
        .map(|t| {
            let p = c.whole.point_position(t);
            (0..c.whole.n_vertices() as u32)
                .min_by(|&a, &b| {
                    vec3::dist(c.whole.positions()[a as usize], p)
                        .total_cmp(&vec3::dist(c.whole.positions()[b as usize], p))
                })
                .unwrap()
        })
        .collect();
    // the creature's rest pose is symmetric under y → −y: the mirror of the true map
    let mirror: Vec<u32> = near
        .iter()
        .map(|&v| {
            let mut p = c.whole.positions()[v as usize];
            p[1] = -p[1];
            (0..c.whole.n_vertices() as u32)
                .min_by(|&a, &b| {
                    vec3::dist(c.whole.positions()[a as usize], p)
                        .total_cmp(&vec3::dist(c.whole.positions()[b as usize], p))
                })
                .unwrap()
        })
        .collect();
    let extra = [("truth", near.clone()), ("mirror", mirror)].map(|(l, m)| ExtraStart {
        label: l.into(),
        map: m,
        refine: false,
        compete: false,
    });
    let so = PartialSearchOptions {
        k_end: 30,
        ..PartialSearchOptions::default()
    };
    let r = partial_search_with(&pair, &o, &so, &extra).unwrap();
    let n = r.report.candidates.len();
    assert!(r.report.winner < n - 2, "an extra start won");
    let (truth, mirror) = (&r.report.candidates[n - 2], &r.report.candidates[n - 1]);
    let win = &r.report.candidates[r.report.winner];
    eprintln!(
        "winner {} total {:.3}; truth {:.3} {:?}; mirror {:.3} {:?}; margin {:?}",
        win.label,
        win.total,
        truth.total,
        truth.scores,
        mirror.total,
        mirror.scores,
        r.report.margin
    );
    let e = error(&c, &r.map);
    assert!(e < 0.1, "the winner's map is globally wrong: error {e}");
    assert!(truth.scores.orientation < 0.25 && mirror.scores.orientation > 0.75);
    assert!(mirror.total > truth.total + 0.2);
    assert!(r.report.margin.is_none_or(|m| m >= 0.0));
    assert_eq!(r.map.len(), c.part.n_vertices());
}

/// The anchor-triplet candidates alone (no spectral candidate) find a globally right start on
/// the cut creature; with every family off the search says so.
#[test]
fn anchor_triplets_alone_find_a_right_start() {
    use fmap::partial_search::{PartialSearchOptions, partial_search};
    let c = case();
    let o = opts();
    let pair = PartialPair::new(&c.part, &c.whole, &o).unwrap();
    let so = PartialSearchOptions {
        k_end: 30,
        full_candidates: false,
        sign_k: 0,
        ..PartialSearchOptions::default()
    };
    let r = partial_search(&pair, &o, &so).unwrap();
    let n = r.report.candidates.len();
    assert!((1..=so.anchor_keep).contains(&n), "{n} candidates");
    assert!(
        r.report
            .candidates
            .iter()
            .all(|c| c.label.starts_with("anchors:"))
    );
    let mut labels: Vec<&str> = r
        .report
        .candidates
        .iter()
        .map(|c| c.label.as_str())
        .collect();
    labels.sort_unstable();
    labels.dedup();
    assert_eq!(labels.len(), n, "a triplet kept twice");
    let e = error(&c, &r.map);
    assert!(e < 0.1, "the anchors' winner is globally wrong: error {e}");
    let off = PartialSearchOptions {
        anchor_part: 2,
        ..so
    };
    let msg = partial_search(&pair, &o, &off).unwrap_err().to_string();
    assert!(msg.contains("no candidates"), "{msg}");
}
