//! `match --config`: the settings of the file reach the pipeline, and a bad one is refused
//! with the file named.

mod common;

use std::path::{Path, PathBuf};

use common::*;

/// The creature pair written to a fresh folder: (source, target, output folder, folder).
fn pair_files(name: &str) -> (PathBuf, PathBuf, PathBuf, PathBuf) {
    let d = tmp(name);
    let (src, tgt, _) = creature_pair(3, 3);
    (
        write(&src, &d, "s.off"),
        write(&tgt, &d, "t.off"),
        d.join("out"),
        d,
    )
}

fn search_report(cfg: &str, name: &str) -> serde_json::Value {
    let (s, t, o, d) = pair_files(name);
    let c = d.join("c.json");
    std::fs::write(&c, cfg).unwrap();
    match_ok(
        &s,
        &t,
        &o,
        &["--config", c.to_str().unwrap(), "--method", "zoomout"],
    );
    read_report(&o)["init_search"].clone()
}

#[test]
fn search_options_in_the_config_reach_the_search() {
    // no extension, no lift, no anchors: the 33 starts of the first batch, each refined two ways
    let first = search_report(
        r#"{"search": {"extend_margin": 0, "lift_margin": 0, "anchor_margin": 0}}"#,
        "cfg_first",
    );
    assert_eq!(first["extended"], false);
    assert_eq!(first["lifted"], false);
    assert_eq!(first["anchored"], false);
    assert_eq!(first["candidates"].as_array().unwrap().len(), 2 * 33);
    // the lift forced: 32 lifted starts more, each refined once
    let lifted = search_report(
        r#"{"search": {"extend_margin": 0, "lift_margin": 1e9, "anchor_margin": 0}}"#,
        "cfg_lifted",
    );
    assert_eq!(lifted["lifted"], true);
    let c = lifted["candidates"].as_array().unwrap();
    assert_eq!(c.len(), 2 * 33 + 32);
    assert!(
        c[2 * 33..]
            .iter()
            .all(|x| x["label"].as_str().unwrap().starts_with("lifted"))
    );
}

#[test]
fn a_bad_search_object_is_refused_with_the_file_named() {
    let (s, t, o, d) = pair_files("cfg_bad");
    let c = d.join("bad.json");
    std::fs::write(&c, r#"{"search": {"lift_margin": "large"}}"#).unwrap();
    let out = run_match(&s, &t, &o, &["--config", c.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bad.json") && err.contains("search"), "{err}");
}

#[test]
fn the_bijective_settings_reach_the_report_and_a_bad_one_is_refused() {
    let (s, t, o, d) = pair_files("cfg_bij");
    let c = d.join("c.json");
    std::fs::write(
        &c,
        r#"{"spatial_zoomout_bijective": false, "zoomout_bijective_from": 50}"#,
    )
    .unwrap();
    match_ok(
        &s,
        &t,
        &o,
        &["--config", c.to_str().unwrap(), "--method", "zoomout"],
    );
    let p = read_report(&o)["parameters"].clone();
    assert_eq!(p["spatial_zoomout_bijective"], false);
    assert_eq!(p["zoomout_bijective_from"], 50);
    // the defaults: the continuation bijective, ZoomOut itself not
    let o2 = d.join("out2");
    match_ok(&s, &t, &o2, &["--method", "zoomout"]);
    let p = read_report(&o2)["parameters"].clone();
    assert_eq!(p["spatial_zoomout_bijective"], true);
    assert!(p["zoomout_bijective_from"].is_null());
    // a number where a boolean is expected: refused, the file and the key named
    let bad = d.join("bad.json");
    std::fs::write(&bad, r#"{"spatial_zoomout_bijective": 1}"#).unwrap();
    let out = run_match(
        &s,
        &t,
        &d.join("out3"),
        &["--config", bad.to_str().unwrap()],
    );
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("bad.json") && err.contains("spatial_zoomout_bijective"),
        "{err}"
    );
}

#[test]
fn the_descriptor_weight_reaches_the_report_changes_the_map_and_a_bad_one_is_refused() {
    let (s, t, o, d) = pair_files("cfg_descr");
    // the default: weight 1 where the descriptors agree (threshold 0.08)
    match_ok(&s, &t, &o, &[]);
    let r = read_report(&o);
    assert_eq!(r["parameters"]["spatial_zoomout_descriptors"], 1.0);
    assert_eq!(
        r["parameters"]["spatial_zoomout_guide_max_disagreement"],
        0.08
    );
    assert!(r["descriptor_guide"]["disagreement"].is_f64(), "{r}");
    let c = d.join("c.json");
    std::fs::write(&c, r#"{"spatial_zoomout_descriptors": 0}"#).unwrap();
    let o2 = d.join("out2");
    match_ok(&s, &t, &o2, &["--config", c.to_str().unwrap()]);
    let r2 = read_report(&o2);
    assert_eq!(r2["parameters"]["spatial_zoomout_descriptors"], 0.0);
    // weight 0: nothing decided
    assert!(r2["descriptor_guide"].is_null(), "{r2}");
    for text in [
        r#"{"spatial_zoomout_descriptors": -1}"#,
        r#"{"spatial_zoomout_descriptors": "one"}"#,
    ] {
        assert_refused(&s, &t, &d, text, "spatial_zoomout_descriptors");
    }
}

#[test]
fn the_adaptive_guide_reaches_the_report_and_decides_by_the_disagreement() {
    // spatial_zoomout_guide_max_disagreement: at 0 no pair's descriptors agree well enough
    // (the unguided map), far above every pair's disagreement the guided one; report.json
    // names the threshold, the pair's disagreement and the weight used
    let (s, t, _, d) = pair_files("cfg_adapt");
    let run = |name: &str, cfg: &str| {
        let c = d.join(format!("{name}.json"));
        std::fs::write(&c, cfg).unwrap();
        let o = d.join(name);
        match_ok(&s, &t, &o, &["--config", c.to_str().unwrap()]);
        let map = std::fs::read_to_string(o.join("map.txt")).unwrap();
        (read_report(&o), map)
    };
    let (_, unguided) = run("off", r#"{"spatial_zoomout_descriptors": 0}"#);
    let (_, guided) = run(
        "on",
        r#"{"spatial_zoomout_descriptors": 1, "spatial_zoomout_guide_max_disagreement": null}"#,
    );
    assert_ne!(unguided, guided);
    for (name, t, want, weight) in [("t0", 0.0, &unguided, 0.0), ("t9", 1e9, &guided, 1.0)] {
        let (r, map) = run(
            name,
            &format!(
                r#"{{"spatial_zoomout_descriptors": 1, "spatial_zoomout_guide_max_disagreement": {t}}}"#
            ),
        );
        assert_eq!(&map, want, "{name}");
        assert_eq!(r["parameters"]["spatial_zoomout_guide_max_disagreement"], t);
        let g = &r["descriptor_guide"];
        assert_eq!(g["weight"], weight, "{g}");
        assert_eq!(g["max_disagreement"], t, "{g}");
        let dis = g["disagreement"].as_f64().unwrap();
        assert!(dis > 0.0 && dis < 1.0, "{g}");
        // the spatial map's own vertex map agrees with the descriptors as well
        let own = r["descriptor_disagreement"].as_f64().unwrap();
        assert!(own > 0.0 && own < 1.0, "{own}");
    }
    for text in [
        r#"{"spatial_zoomout_guide_max_disagreement": -1}"#,
        r#"{"spatial_zoomout_guide_max_disagreement": "low"}"#,
    ] {
        assert_refused(&s, &t, &d, text, "spatial_zoomout_guide_max_disagreement");
    }
}

#[test]
fn the_reverse_rule_reaches_the_report_and_a_bad_one_is_refused() {
    // reverse_search: the default rule, a partial object (the other number its default), or
    // null (off); report.json records the rule and, on ZoomOut runs from the search, the
    // decision
    let (s, t, o, d) = pair_files("cfg_rev");
    let zoomout = ["--method", "zoomout"];
    match_ok(&s, &t, &o, &zoomout);
    let r = read_report(&o);
    assert_eq!(r["parameters"]["reverse_search"]["max_margin"], 0.1, "{r}");
    assert_eq!(r["parameters"]["reverse_search"]["min_disagreement"], 0.08);
    let c = &r["reverse_search"];
    assert!(c["ran"].is_boolean() && c["changed"].is_boolean(), "{c}");
    let c = d.join("c.json");
    std::fs::write(&c, r#"{"reverse_search": {"max_margin": 0.2}}"#).unwrap();
    let o2 = d.join("out2");
    match_ok(
        &s,
        &t,
        &o2,
        &["--method", "zoomout", "--config", c.to_str().unwrap()],
    );
    let r2 = read_report(&o2);
    assert_eq!(r2["parameters"]["reverse_search"]["max_margin"], 0.2);
    assert_eq!(r2["parameters"]["reverse_search"]["min_disagreement"], 0.08);
    std::fs::write(&c, r#"{"reverse_search": null}"#).unwrap();
    let o3 = d.join("out3");
    match_ok(
        &s,
        &t,
        &o3,
        &["--method", "zoomout", "--config", c.to_str().unwrap()],
    );
    let r3 = read_report(&o3);
    assert!(r3["parameters"]["reverse_search"].is_null(), "{r3}");
    assert!(r3["reverse_search"].is_null(), "{r3}");
    for text in [
        r#"{"reverse_search": {"max_margin": -1}}"#,
        r#"{"reverse_search": {"min_disagreement": "high"}}"#,
        r#"{"reverse_search": {"margin": 0.1}}"#,
        r#"{"reverse_search": 0.1}"#,
    ] {
        assert_refused(&s, &t, &d, text, "reverse_search");
    }
}

/// `match --config` with the file `text` exits with 1 and an error naming the file and `key`.
fn assert_refused(s: &Path, t: &Path, d: &Path, text: &str, key: &str) {
    let bad = d.join("bad.json");
    std::fs::write(&bad, text).unwrap();
    let out = run_match(
        s,
        t,
        &d.join("out_bad"),
        &["--config", bad.to_str().unwrap()],
    );
    assert_eq!(out.status.code(), Some(1), "{text}");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bad.json") && err.contains(key), "{err}");
}
