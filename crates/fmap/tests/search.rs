//! The robust initialization (`fmap::search`): mirror solutions are rejected, the truth scores
//! well without ground truth, and the search is deterministic.

mod common;

use fmap::search::{SearchOptions, Steering, score_vertex_map, search};
use fmap::{PipelineOptions, PreparedShape, ZoomOutOptions, zoomout};
use meshio::TriMesh;

/// A shape with exactly one reflective symmetry (y → −y, an intrinsic isometry) and no other:
/// an anisotropic icosphere with a symmetric pair of bumps and one bump on the mirror plane.
fn symmetric_blob(subdiv: u32) -> TriMesh {
    let bump = |p: [f64; 3], c: [f64; 3], h: f64| {
        let d2 = (p[0] - c[0]).powi(2) + (p[1] - c[1]).powi(2) + (p[2] - c[2]).powi(2);
        h * (-d2 / 0.12).exp()
    };
    meshio::primitives::icosphere(subdiv)
        .map_positions(|p| {
            let s = 1.0
                + bump(p, [0.5, 0.6, 0.6], 0.4)
                + bump(p, [0.5, -0.6, 0.6], 0.4)
                + bump(p, [-0.8, 0.0, -0.5], 0.6);
            [1.4 * p[0] * s, 0.9 * p[1] * s, 0.75 * p[2] * s]
        })
        .unwrap()
}

fn opts() -> PipelineOptions {
    PipelineOptions {
        n_eigen: 60,
        zoomout: ZoomOutOptions {
            k_final: 50,
            step: 5,
            ..Default::default()
        },
        ..Default::default()
    }
}

/// The vertex of `m` nearest to `p`.
fn nearest(m: &TriMesh, p: [f64; 3]) -> u32 {
    (0..m.n_vertices())
        .min_by(|&a, &b| {
            meshio::vec3::dist(m.positions()[a], p)
                .total_cmp(&meshio::vec3::dist(m.positions()[b], p))
        })
        .unwrap() as u32
}

struct Case {
    src: PreparedShape,
    tgt: PreparedShape,
    /// `truth[i]`: target vertex of source vertex i.
    truth: Vec<u32>,
    /// `mirror[i]`: target vertex of the mirror image of source vertex i (orientation-reversing,
    /// isometric).
    mirror: Vec<u32>,
}

fn case() -> Case {
    let m = symmetric_blob(4);
    let (copy, perm) = common::permuted_copy(&m, 7);
    let o = opts();
    let (src, _, _) = PreparedShape::new(&m, &o).unwrap();
    let (tgt, _, _) = PreparedShape::new(&copy, &o).unwrap();
    let reflect: Vec<u32> = m
        .positions()
        .iter()
        .map(|p| nearest(&m, [p[0], -p[1], p[2]]))
        .collect();
    let mirror = reflect.iter().map(|&r| perm[r as usize]).collect();
    Case {
        src,
        tgt,
        truth: perm,
        mirror,
    }
}

fn agreement(a: &[u32], b: &[u32]) -> f64 {
    a.iter().zip(b).filter(|(x, y)| x == y).count() as f64 / a.len() as f64
}

#[test]
fn truth_and_its_mirror_are_told_apart_by_orientation_only() {
    let c = case();
    let so = SearchOptions::default();
    let t = score_vertex_map(&c.src, &c.tgt, &c.truth, &so).unwrap();
    let m = score_vertex_map(&c.src, &c.tgt, &c.mirror, &so).unwrap();
    // both are isometries: distortion and descriptor mismatch are those of rounding the images
    // to the target's samples (a few percent)
    assert!(t.distortion < 0.05 && m.distortion < 0.05, "{t:?} {m:?}");
    assert!(t.descriptor < 0.05 && m.descriptor < 0.05, "{t:?} {m:?}");
    // orientation and chirality tell them apart
    assert!(t.orientation < 0.1, "{t:?}");
    assert!(m.orientation > 0.9, "{m:?}");
    assert!(t.chirality < 0.05, "{t:?}");
    assert!(m.chirality > 1.0, "{m:?}");
}

#[test]
fn search_picks_the_direct_map_not_its_mirror() {
    let c = case();
    let o = opts();
    let r = search(
        &c.src,
        &c.tgt,
        &o.fm_full,
        o.k_zoomout_start,
        &SearchOptions::default(),
    )
    .unwrap();
    // a mirrored solution was among the finalists (the test is not trivially passed)
    assert!(
        r.report
            .candidates
            .iter()
            .any(|cand| cand.finalist && cand.scores.orientation > 0.7),
        "no mirror candidate"
    );
    let winner = &r.report.candidates[r.report.winner];
    assert!(winner.scores.orientation < 0.3, "{winner:?}");
    let (_, map) = zoomout(&r.fmap, &c.src.basis, &c.tgt.basis, &o.zoomout).unwrap();
    let direct = agreement(&map, &c.truth);
    let mirrored = agreement(&map, &c.mirror);
    assert!(direct > 0.9, "direct {direct}, mirrored {mirrored}");
    assert!(
        r.report.margin.is_some_and(|m| m > 0.1),
        "{:?}",
        r.report.margin
    );
}

#[test]
fn search_is_deterministic() {
    let c = case();
    let o = opts();
    let so = SearchOptions::default();
    let a = search(&c.src, &c.tgt, &o.fm_full, o.k_zoomout_start, &so).unwrap();
    let b = search(&c.src, &c.tgt, &o.fm_full, o.k_zoomout_start, &so).unwrap();
    assert_eq!(a.report.candidates, b.report.candidates);
    assert_eq!(a.report.winner, b.report.winner);
    assert_eq!(a.fmap.c, b.fmap.c);
}

#[test]
fn too_few_eigenpairs_are_refused() {
    let c = case();
    let o = opts();
    let so = SearchOptions {
        k_coarse: 500,
        ..Default::default()
    };
    let e = search(&c.src, &c.tgt, &o.fm_full, o.k_zoomout_start, &so).unwrap_err();
    assert!(e.to_string().contains("eigenpairs"), "{e}");
}

#[test]
fn a_small_margin_extends_the_search_with_more_sign_flips() {
    let c = case();
    let o = opts();
    let never = SearchOptions {
        extend_margin: 0.0,
        lift_k: 0,
        anchor_count: 0,
        ..Default::default()
    };
    let always = SearchOptions {
        extend_margin: f64::INFINITY,
        lift_k: 0,
        anchor_count: 0,
        ..Default::default()
    };
    let a = search(&c.src, &c.tgt, &o.fm_full, o.k_zoomout_start, &never).unwrap();
    let b = search(&c.src, &c.tgt, &o.fm_full, o.k_zoomout_start, &always).unwrap();
    assert!(!a.report.extended && b.report.extended);
    // 1 descriptor start and 32 sign patterns, then the 96 patterns of 8 that flip φ6 or φ7;
    // each under the two steerings
    assert_eq!(a.report.candidates.len(), 2 * 33);
    assert_eq!(b.report.candidates.len(), 2 * (33 + 96));
    // the first candidates are those of the search that did not extend
    assert_eq!(a.report.candidates[..], b.report.candidates[..2 * 33]);
    assert!(
        b.report.candidates[2 * 33..]
            .iter()
            .all(|cand| cand.label.len() == "signs".len() + 7
                || cand.label.starts_with("signs") && cand.label.contains('@'))
    );
    // the winner is the best of all
    let best = b
        .report
        .candidates
        .iter()
        .map(|cand| cand.total)
        .fold(f64::INFINITY, f64::min);
    assert_eq!(b.report.candidates[b.report.winner].total, best);
}

#[test]
fn an_uncertain_winner_adds_the_lifted_sign_starts() {
    let c = case();
    let o = opts();
    let so = SearchOptions {
        extend_margin: 0.0,
        lift_margin: f64::INFINITY,
        anchor_margin: 0.0,
        ..Default::default()
    };
    let r = search(&c.src, &c.tgt, &o.fm_full, o.k_zoomout_start, &so).unwrap();
    // 66 first starts, then one lifted solve per sign pattern of 6, each refined once (plain)
    assert_eq!(r.report.candidates.len(), 2 * 33 + 32);
    assert!(r.report.lifted);
    let lifted = &r.report.candidates[2 * 33..];
    assert!(
        lifted
            .iter()
            .all(|cand| cand.label.starts_with("lifted") && cand.steering == Steering::default())
    );
    assert_eq!(lifted[0].label, "lifted+++++");
    // each lifted start holds its pattern: the direct map's pattern ends on the direct map,
    // so the search still picks it over the mirror
    let winner = &r.report.candidates[r.report.winner];
    assert!(winner.scores.orientation < 0.3, "{winner:?}");
    let (_, map) = zoomout(&r.fmap, &c.src.basis, &c.tgt.basis, &o.zoomout).unwrap();
    assert!(agreement(&map, &c.truth) > 0.9);
    // and the lifted starts reach different maps (they are not all the descriptor solve)
    let distinct: std::collections::BTreeSet<u64> = lifted
        .iter()
        .map(|cand| (cand.scores.distortion * 1e6) as u64)
        .collect();
    assert!(distinct.len() > 2, "{distinct:?}");
}

/// The anchor-triplet starts alone (no spectral start) reach the direct map and not its mirror:
/// a triplet fixes the orientation, so the mirrored triplets give mirrored maps, which the
/// orientation score rejects. With every family off the search says so.
#[test]
fn anchor_triplets_alone_find_the_direct_map() {
    let c = case();
    let o = opts();
    let so = SearchOptions {
        sign_k: 0,
        descriptor_orientations: vec![],
        extend_sign_k: 0,
        lift_k: 0,
        anchor_count: 8,
        anchor_margin: f64::INFINITY,
        ..Default::default()
    };
    let r = search(&c.src, &c.tgt, &o.fm_full, o.k_zoomout_start, &so).unwrap();
    assert!(r.report.anchored);
    let n = r.report.candidates.len();
    // every kept triplet, once per steering (on this blob few triplets agree)
    assert!(
        n >= so.steering.len() && n <= so.anchor_keep * so.steering.len(),
        "{n}"
    );
    assert!(
        r.report
            .candidates
            .iter()
            .all(|cand| cand.label.starts_with("anchors:"))
    );
    // a mirrored triplet is among them (the choice is not trivial) ...
    assert!(
        r.report
            .candidates
            .iter()
            .any(|cand| cand.scores.orientation > 0.7),
        "no mirror candidate"
    );
    // ... and the direct one wins
    let winner = &r.report.candidates[r.report.winner];
    assert!(winner.scores.orientation < 0.3, "{winner:?}");
    let (_, map) = zoomout(&r.fmap, &c.src.basis, &c.tgt.basis, &o.zoomout).unwrap();
    assert!(agreement(&map, &c.truth) > 0.9);
    let off = SearchOptions {
        anchor_count: 2,
        ..so.clone()
    };
    let msg = search(&c.src, &c.tgt, &o.fm_full, o.k_zoomout_start, &off)
        .unwrap_err()
        .to_string();
    assert!(msg.contains("no candidates"), "{msg}");
    // anchors configured but no triplet found: said so after the stage
    let none = SearchOptions {
        anchor_matches: 0,
        ..so
    };
    let msg = search(&c.src, &c.tgt, &o.fm_full, o.k_zoomout_start, &none)
        .unwrap_err()
        .to_string();
    assert!(msg.contains("no anchor triplet"), "{msg}");
}

/// The reverse search (made here whatever the margin): the direct map and its inverse undo
/// each other (a small cycle error), so the joint choice keeps the direct map, and the chosen
/// pair's joint score is no higher than the forward winner's.
#[test]
fn the_reverse_search_pairs_the_direct_map_with_its_inverse() {
    let c = case();
    let o = opts();
    let base = SearchOptions {
        reverse_margin: 0.0,
        ..Default::default()
    };
    let plain = search(&c.src, &c.tgt, &o.fm_full, o.k_zoomout_start, &base).unwrap();
    assert!(plain.report.reverse.is_none());
    let so = SearchOptions {
        reverse_margin: f64::INFINITY,
        ..Default::default()
    };
    let r = search(&c.src, &c.tgt, &o.fm_full, o.k_zoomout_start, &so).unwrap();
    let rev = r.report.reverse.as_ref().expect("the reverse search ran");
    // the forward search is the plain one, and the joint choice keeps its winner: its pairing
    // is the best joint score
    assert_eq!(rev.forward_winner, plain.report.winner);
    assert_eq!(r.report.winner, plain.report.winner);
    assert_eq!(rev.joint, rev.forward_joint, "{rev:?}");
    let winner = &r.report.candidates[r.report.winner];
    assert!(winner.scores.orientation < 0.3, "{winner:?}");
    let (_, map) = zoomout(&r.fmap, &c.src.basis, &c.tgt.basis, &o.zoomout).unwrap();
    assert!(agreement(&map, &c.truth) > 0.9);
    // the direct map and the reverse's direct map undo each other: a cycle error of a tenth of
    // the mean sample distance or less (the rounding of images to samples)
    assert!(rev.cycle < 0.1, "{rev:?}");
    // the forward winner is paired with the reverse search's own winner (direct too)
    assert_eq!(rev.paired, rev.winner, "{rev:?}");
    // deterministic (but for the seconds)
    let again = search(&c.src, &c.tgt, &o.fm_full, o.k_zoomout_start, &so).unwrap();
    assert_eq!(again.report.candidates, r.report.candidates);
    assert_eq!(again.report.winner, r.report.winner);
    let timeless = |v: &fmap::search::ReverseReport| fmap::search::ReverseReport {
        seconds: 0.0,
        ..v.clone()
    };
    assert_eq!(
        timeless(again.report.reverse.as_ref().unwrap()),
        timeless(rev)
    );
}

/// Options written before the reverse stage existed read back with its defaults.
#[test]
fn search_options_without_the_reverse_fields_take_the_defaults() {
    let mut v = serde_json::to_value(SearchOptions::default()).unwrap();
    let m = v.as_object_mut().unwrap();
    m.remove("reverse_margin");
    m.remove("w_cycle");
    let back: SearchOptions = serde_json::from_value(v).unwrap();
    assert_eq!(back, SearchOptions::default());
    // off by default, the cycle at weight 1
    assert_eq!((back.reverse_margin, back.w_cycle), (0.0, 1.0));
}

/// A bad cycle weight is refused when the reverse search is on (and ignored when it is off).
#[test]
fn a_bad_cycle_weight_is_refused() {
    let c = case();
    let o = opts();
    let bad = SearchOptions {
        reverse_margin: 0.1,
        w_cycle: f64::NAN,
        ..Default::default()
    };
    let msg = search(&c.src, &c.tgt, &o.fm_full, o.k_zoomout_start, &bad)
        .unwrap_err()
        .to_string();
    assert!(msg.contains("w_cycle"), "{msg}");
    let off = SearchOptions {
        reverse_margin: 0.0,
        ..bad
    };
    assert!(search(&c.src, &c.tgt, &o.fm_full, o.k_zoomout_start, &off).is_ok());
}
