//! Tests of `bench_cli` (argument parsing, records, the reader on the shared data).

use super::*;
use clap::Parser;

#[derive(Parser)]
struct Cli {
    #[command(flatten)]
    a: Args,
}

#[test]
fn arguments_parse_as_the_other_benches() {
    let c = Cli::try_parse_from([
        "x",
        "--pairs",
        "3",
        "--methods",
        "zoomout",
        "--threads",
        "2",
        "--out",
        "o",
    ])
    .unwrap();
    assert_eq!(c.a.pairs, Some(3));
    assert_eq!(c.a.methods, vec!["zoomout".to_string()]);
    assert_eq!(c.a.threads, 2);
    assert_eq!(c.a.out.as_deref(), Some(Path::new("o")));
    let d = Cli::try_parse_from(["x"]).unwrap();
    assert_eq!(d.a.methods, vec!["zoomout".to_string(), "spatial".into()]);
    assert!(
        run(
            Suite::Shrec19,
            Cli::try_parse_from(["x", "--methods", "fm"]).unwrap().a
        )
        .is_err()
    );
}

/// Two disjoint icospheres (42 + 12 vertices): the truth into the small one is left out.
#[test]
fn truth_off_the_largest_component_is_left_out() {
    let big = meshio::primitives::icosphere(1);
    let small = meshio::primitives::icosphere(0);
    let nb = big.n_vertices() as u32;
    let mut v: Vec<[f64; 3]> = big.positions().to_vec();
    v.extend(small.positions().iter().map(|p| [p[0] + 5.0, p[1], p[2]]));
    let mut f: Vec<[u32; 3]> = big.faces().to_vec();
    f.extend(
        small
            .faces()
            .iter()
            .map(|t| [t[0] + nb, t[1] + nb, t[2] + nb]),
    );
    let two = TriMesh::new(v, f).unwrap();
    let n = two.n_vertices() as u32;
    let c = Correspondence {
        source: (0..n).map(SurfacePoint::Vertex).collect(),
        target: (0..n).map(|i| SurfacePoint::Vertex((i * 7) % n)).collect(),
    };
    let (kept, dropped) = restrict_to_largest(c, &two);
    let expect_drop = (0..n).filter(|i| (i * 7) % n >= nb).count();
    assert_eq!(dropped, expect_drop);
    assert_eq!(kept.len() + dropped, n as usize);
    assert!(
        kept.target
            .iter()
            .all(|p| matches!(p, SurfacePoint::Vertex(v) if *v < nb))
    );
    // one component: nothing left out
    let c = Correspondence {
        source: vec![SurfacePoint::Vertex(0)],
        target: vec![SurfacePoint::Vertex(3)],
    };
    assert_eq!(restrict_to_largest(c, &big).1, 0);
}

#[test]
fn every_kth_keeps_a_stride() {
    let c = Correspondence {
        source: (0..10).map(SurfacePoint::Vertex).collect(),
        target: (0..10).map(|i| SurfacePoint::Vertex(9 - i)).collect(),
    };
    let k = every_kth(c.clone(), 4); // stride ⌈10/4⌉ = 3: 0, 3, 6, 9
    assert_eq!(k.source, [0, 3, 6, 9].map(SurfacePoint::Vertex).to_vec());
    assert_eq!(k.target, [9, 6, 3, 0].map(SurfacePoint::Vertex).to_vec());
    assert_eq!(every_kth(c.clone(), 0).len(), 10);
    assert_eq!(every_kth(c, 10).len(), 10);
}

/// The shared data (skips when absent): 56 SHREC'19 pairs whose truth reads, and one TOSCA
/// pair per class, lowest pose first.
#[test]
fn shared_pairs_and_truth_read() {
    let data = crate::default_data();
    if !data.join("SHREC19/pairs.txt").exists() || !data.join("TOSCA").exists() {
        eprintln!(
            "skipping: ../shared/data/SHREC19 or TOSCA absent (see ../shared/data/README.md)"
        );
        return;
    }
    let pairs = pair_list(Suite::Shrec19, &data).unwrap();
    assert_eq!(pairs.len(), 56);
    // 44 (SMPL template, one piece) → 19 (2 components, [5050, 6])
    let (s, t) = ("44", "19");
    assert!(pairs.contains(&(s.into(), t.into())));
    let src = meshio::read_mesh(mesh_path(Suite::Shrec19, &data, s)).unwrap();
    let tgt = meshio::read_mesh(mesh_path(Suite::Shrec19, &data, t)).unwrap();
    let (gt, dropped) = truth(Suite::Shrec19, &data, s, t, &src, &tgt).unwrap();
    assert_eq!(gt.len() + dropped, src.n_vertices());
    assert!(dropped < src.n_vertices() / 100, "{dropped} left out");
    let tosca = pair_list(Suite::ToscaFull, &data).unwrap();
    assert_eq!(tosca.len(), 9);
    assert!(tosca.contains(&("gorilla5".into(), "gorilla8".into())));
    assert!(tosca.contains(&("david0".into(), "david10".into())));
    assert!(tosca.contains(&("michael0".into(), "michael3".into())));
    for (s, _) in &tosca {
        assert!(mesh_path(Suite::ToscaFull, &data, s).exists(), "{s}");
    }
}
