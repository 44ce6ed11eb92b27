//! summary.md and curves.svg of `bench-shrec19` / `bench-tosca-full` (see `bench_cli.rs`).

use std::path::Path;

use anyhow::Result;

use crate::bench_cli::{FAILURE_ABOVE, Record, Suite};

fn mib(b: Option<u64>) -> String {
    b.map(|b| format!("{:.0}", b as f64 / (1u64 << 20) as f64))
        .unwrap_or_else(|| "–".into())
}

fn opt(x: Option<f64>, digits: usize) -> String {
    x.map(|x| format!("{x:.digits$}"))
        .unwrap_or_else(|| "–".into())
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        return f64::NAN;
    }
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// `…/SHREC19/off/2.off` → `SHREC19/off/2.off` (no machine paths in the summary).
fn data_relative(s: &str) -> String {
    s.split(' ')
        .map(|w| {
            ["SHREC19/", "TOSCA/"]
                .iter()
                .find_map(|d| w.find(d).map(|k| &w[k..]))
                .unwrap_or(w)
        })
        .collect::<Vec<_>>()
        .join(" ")
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

/// The methods of `records`, in first-appearance order.
fn methods(records: &[Record]) -> Vec<String> {
    let mut m: Vec<String> = Vec::new();
    for r in records {
        if !m.contains(&r.method) {
            m.push(r.method.clone());
        }
    }
    m
}

/// Writes `out/summary.md` and `out/curves.svg` from the records.
///
/// # Errors
/// I/O.
pub fn write_summary(suite: Suite, out: &Path, records: &[Record]) -> Result<()> {
    let ms = methods(records);
    let mut s = format!(
        "# {} — `spatialmaps match` per pair\n\nCommand: `{}`  \nErrors: geodesic distance on the target between the predicted and the true point, divided by √(target area), over every source vertex whose true target lies on the target's largest component. Failures: pairs with mean error > {FAILURE_ABOVE}. Seconds: wall clock of the whole `match` process (reading, eigenbases, everything), one process at a time, on a shared machine. Peak: `peak_resident_bytes` of report.json.\n\n",
        match suite {
            Suite::Shrec19 => "SHREC'19 (shared pairs, full resolution)",
            Suite::ToscaFull => "TOSCA full resolution, one pair per class",
        },
        std::env::args().collect::<Vec<_>>().join(" ")
    );
    s.push_str("| method | pairs ok | mean error | median of pair means | mean of pair medians | failures (> 0.08) | mean without failures | vertex-map mean | s / pair (mean) | s / pair (median) | max peak MiB | refused, then repaired |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    for m in &ms {
        let all: Vec<&Record> = records.iter().filter(|r| &r.method == m).collect();
        let ok: Vec<&Record> = all.iter().copied().filter(|r| r.mean.is_some()).collect();
        let means: Vec<f64> = ok.iter().filter_map(|r| r.mean).collect();
        let meds: Vec<f64> = ok.iter().filter_map(|r| r.median).collect();
        let good: Vec<f64> = means
            .iter()
            .copied()
            .filter(|&e| e <= FAILURE_ABOVE)
            .collect();
        let vm: Vec<f64> = ok.iter().filter_map(|r| r.vertex_mean).collect();
        let mut secs: Vec<f64> = ok.iter().map(|r| r.wall_seconds).collect();
        let peak = ok.iter().filter_map(|r| r.peak_resident_bytes).max();
        s.push_str(&format!(
            "| {m} | {} / {} | {:.4} | {:.4} | {:.4} | {} | {:.4} | {} | {:.1} | {:.1} | {} | {} |\n",
            ok.len(),
            all.len(),
            mean(&means),
            median(&mut means.clone()),
            mean(&meds),
            means.len() - good.len(),
            mean(&good),
            if vm.is_empty() {
                "–".into()
            } else {
                format!("{:.4}", mean(&vm))
            },
            mean(&secs),
            median(&mut secs),
            mib(peak),
            all.iter().filter(|r| r.refused.is_some()).count(),
        ));
    }
    s.push_str("\n## Per pair\n\n| pair | vertices | method | mean | median | vertex-map mean | wall s | eigen s | refine s | spatial s | peak MiB | estimate MiB | scored (left out) | notes |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    for r in records {
        let t = |k: &str| opt(r.timings.get(k).copied().flatten(), 2);
        let mut notes: Vec<String> = Vec::new();
        if let Some(x) = &r.refused {
            notes.push(format!("refused: {}", data_relative(x)));
        }
        if let Some(e) = &r.error {
            notes.push(format!("error: {e}"));
        }
        if !r.notes.is_empty() {
            notes.push(format!("{} note(s)", r.notes.len()));
        }
        s.push_str(&format!(
            "| {}→{} | {} / {} | {} | {} | {} | {} | {:.1} | {} | {} | {} | {} | {} | {} ({}) | {} |\n",
            r.source,
            r.target,
            r.vertices.0,
            r.vertices.1,
            r.method,
            opt(r.mean, 4),
            opt(r.median, 4),
            opt(r.vertex_mean, 4),
            r.wall_seconds,
            t("eigen"),
            t("refine"),
            t("spatial"),
            mib(r.peak_resident_bytes),
            mib(r.memory_estimate_bytes),
            r.scored.0,
            r.scored.1,
            data_relative(&notes.join("; ")).replace('|', "/"),
        ));
    }
    let mut notes: Vec<String> = records
        .iter()
        .flat_map(|r| r.notes.iter().cloned())
        .collect();
    notes.sort();
    notes.dedup();
    if !notes.is_empty() {
        s.push_str("\n## What the CLI said about the meshes (distinct `note:` lines)\n\n");
        for n in notes {
            s.push_str(&format!("* {}\n", data_relative(&n).replace('|', "/")));
        }
    }
    meshio::write_atomic(&out.join("summary.md"), s.as_bytes())?;
    let thresholds: Vec<f64> = (0..=50).map(|i| i as f64 * 0.005).collect();
    let mut curves = Vec::new();
    for m in &ms {
        let ok: Vec<&Record> = records
            .iter()
            .filter(|r| &r.method == m && r.curve.len() == thresholds.len())
            .collect();
        if ok.is_empty() {
            continue;
        }
        let per_pair: Vec<&[f64]> = ok.iter().map(|r| r.curve.as_slice()).collect();
        curves.push((m.clone(), crate::bench::mean_curve(&thresholds, &per_pair)));
    }
    let refs: Vec<(String, &eval::Curve)> = curves.iter().map(|(n, c)| (n.clone(), c)).collect();
    let title = format!(
        "{} ({} runs, direct ground truth)",
        suite_title(suite),
        records.len()
    );
    meshio::write_atomic(
        &out.join("curves.svg"),
        eval::svg::curves(&title, &refs).as_bytes(),
    )?;
    Ok(())
}

fn suite_title(suite: Suite) -> &'static str {
    match suite {
        Suite::Shrec19 => "SHREC'19",
        Suite::ToscaFull => "TOSCA full resolution",
    }
}
