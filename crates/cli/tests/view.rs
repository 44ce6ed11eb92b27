//! `spatialmaps view` renders in a real browser: headless Chromium opens the page offline and
//! takes screenshots, which must show both meshes (not a blank page), in the map's colours, and
//! with ground truth the error colours on the source only.
//!
//! Needs Chromium (`chromium`, `chromium-browser` or `google-chrome` on PATH, or `$CHROMIUM`);
//! without it the test prints `SKIPPED: …` and passes, unless `SPATIALMAPS_REQUIRE_BROWSER` is
//! set (`.ci/run` installs Debian's `chromium` and sets it).

use std::path::{Path, PathBuf};
use std::process::Command;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("spatialmaps-view-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn chromium() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("CHROMIUM") {
        return Some(PathBuf::from(p));
    }
    let path = std::env::var_os("PATH")?;
    for dir in std::env::split_paths(&path) {
        for name in ["chromium", "chromium-browser", "google-chrome"] {
            let p = dir.join(name);
            if p.is_file() {
                return Some(p);
            }
        }
    }
    None
}

/// An RGB screenshot.
struct Shot {
    w: usize,
    h: usize,
    rgb: Vec<[u8; 3]>,
}

impl Shot {
    fn pixel(&self, x: usize, y: usize) -> [u8; 3] {
        self.rgb[y * self.w + x]
    }

    /// Pixels of the region that are not the white background, and their distinct colours
    /// (quantized to 4 bits per channel).
    fn content(&self, x0: usize, x1: usize, y0: usize) -> (usize, usize) {
        let mut n = 0;
        let mut colours = std::collections::HashSet::new();
        for y in y0..self.h {
            for x in x0..x1 {
                let p = self.pixel(x, y);
                if p.iter().any(|&c| c < 235) {
                    n += 1;
                    colours.insert(p.map(|c| c >> 4));
                }
            }
        }
        (n, colours.len())
    }

    /// Mean per-channel absolute difference with `other` over a region.
    fn diff(&self, other: &Shot, x0: usize, x1: usize, y0: usize) -> f64 {
        let mut s = 0.0;
        for y in y0..self.h {
            for x in x0..x1 {
                let (a, b) = (self.pixel(x, y), other.pixel(x, y));
                s += (0..3)
                    .map(|k| (a[k] as f64 - b[k] as f64).abs())
                    .sum::<f64>();
            }
        }
        s / (3 * (x1 - x0) * (self.h - y0)) as f64
    }
}

fn screenshot(browser: &Path, page: &Path, fragment: &str, dir: &Path) -> Shot {
    let out = dir.join(format!("shot{}.png", fragment.replace('#', "-")));
    let profile = dir.join(format!("profile{}", fragment.replace('#', "-")));
    let url = format!("file://{}{fragment}", page.display());
    let st = Command::new(browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--hide-scrollbars",
            "--force-device-scale-factor=1",
            "--window-size=1000,500",
            "--virtual-time-budget=10000",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .arg(format!("--screenshot={}", out.display()))
        .arg(url)
        .output()
        .expect("start chromium");
    assert!(
        out.exists(),
        "no screenshot; chromium said: {}",
        String::from_utf8_lossy(&st.stderr)
    );
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&out).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    let (w, h) = (info.width as usize, info.height as usize);
    let ch = info.color_type.samples();
    assert!(ch >= 3, "colour screenshot");
    let rgb = buf[..w * h * ch]
        .chunks(ch)
        .map(|p| [p[0], p[1], p[2]])
        .collect();
    Shot { w, h, rgb }
}

#[test]
fn view_page_renders_both_meshes_and_the_error_in_headless_chromium() {
    let d = tmp("render");
    // the demo pair, a map with small errors (the vertex nearest to the true point, one in
    // seven shifted to a neighbour), and the exact truth as a barycentric file
    let (src, tgt, truth) = meshio::primitives::demo_pair(3);
    meshio::write_mesh(&src, d.join("src.off")).unwrap();
    meshio::write_mesh(&tgt, d.join("tgt.off")).unwrap();
    let topo = tgt.topology();
    meshio::gt::write_bary_map(d.join("truth.bary"), &truth.target, tgt.faces(), |v| {
        topo.vertex_faces(v as usize).first().copied()
    })
    .unwrap();
    let map: Vec<u32> = truth
        .target
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let v = p.nearest_vertex(tgt.faces());
            if i % 7 == 0 {
                topo.neighbors(v as usize)[0]
            } else {
                v
            }
        })
        .collect();
    meshio::gt::write_vertex_map(d.join("map.txt"), &map).unwrap();
    let page = d.join("pair.html");
    let st = Command::new(env!("CARGO_BIN_EXE_spatialmaps"))
        .arg("view")
        .args([d.join("src.off"), d.join("tgt.off")])
        .arg("--map")
        .arg(d.join("map.txt"))
        .arg("--gt-bary")
        .arg(d.join("truth.bary"))
        .arg("--gt-zero-based")
        .arg("--out")
        .arg(&page)
        .output()
        .unwrap();
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    let html = std::fs::read_to_string(&page).unwrap();
    for needle in ["http://", "https://", "src=", "url("] {
        assert!(!html.contains(needle), "the page refers to `{needle}`");
    }

    let Some(browser) = chromium() else {
        // CI installs the browser and sets this, so that the test cannot pass unseen
        assert!(
            std::env::var_os("SPATIALMAPS_REQUIRE_BROWSER").is_none(),
            "SPATIALMAPS_REQUIRE_BROWSER is set but no chromium was found"
        );
        println!("SKIPPED: chromium not found (install Debian's chromium, or set CHROMIUM)");
        return;
    };
    let maps = screenshot(&browser, &page, "", &d);
    let errors = screenshot(&browser, &page, "#error", &d);
    let (w, top) = (maps.w, 60); // below the tool bar
    let half = w / 2;
    for (name, shot) in [("map colours", &maps), ("error", &errors)] {
        let (left, lc) = shot.content(0, half, top);
        let (right, rc) = shot.content(half, w, top);
        let area = (half * (shot.h - top)) as f64;
        // each mesh covers a good part of its view, with shading and colour variation
        assert!(
            left as f64 > 0.05 * area,
            "{name}: source drawn ({left} px)"
        );
        assert!(
            right as f64 > 0.05 * area,
            "{name}: target drawn ({right} px)"
        );
        assert!(lc > 40 && rc > 40, "{name}: colours {lc} / {rc}");
    }
    // the error mode recolours the source and leaves the target as it was
    assert!(errors.diff(&maps, 0, half, top) > 5.0, "source recoloured");
    assert!(
        errors.diff(&maps, half + 2, w, top) < 0.5,
        "target unchanged"
    );
    // the map is good, so the source shows the target's colours: the mean colour of both
    // views is close in map mode (colours pulled through the map)
    let mean = |s: &Shot, x0: usize, x1: usize| {
        let mut acc = [0.0f64; 3];
        let mut n = 0.0;
        for y in top..s.h {
            for x in x0..x1 {
                let p = s.pixel(x, y);
                if p.iter().any(|&c| c < 235) {
                    for k in 0..3 {
                        acc[k] += p[k] as f64;
                    }
                    n += 1.0;
                }
            }
        }
        acc.map(|a| a / n)
    };
    let (ml, mr) = (mean(&maps, 0, half), mean(&maps, half, w));
    for k in 0..3 {
        assert!(
            (ml[k] - mr[k]).abs() < 40.0,
            "channel {k}: {ml:?} vs {mr:?}"
        );
    }
}
