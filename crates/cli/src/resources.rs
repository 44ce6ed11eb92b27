//! Memory a match needs, estimated from the vertex counts and the options before the heavy
//! stages, and the memory the machine has available.
//!
//! The estimate follows the data structures — per shape the eigenbasis and the Lanczos
//! workspace (`n × (2k + 24)` doubles for k eigenfunctions), the mesh, topology and descriptors
//! (per vertex), the sparse Cholesky factor (≈ `n log₂ n`), the dense eigenproblem for n up to
//! the dense threshold (`3 n²` doubles); for the spatial map the support, local geodesic
//! distances and energy terms (per source vertex) — with coefficients set 1.5–2× above the
//! peak resident sizes measured with `/usr/bin/time -v` (one thread, default settings):
//!
//! | pair | method | measured | estimate |
//! |---|---|---:|---:|
//! | FAUST_r 5k / 5k | zoomout | 58 MiB | 96 MiB |
//! | TOSCA cat 27.9k / 27.9k | zoomout | 260 MiB | 392 MiB |
//! | FAUST_r 5k / 5k | spatial | 141 MiB | 213 MiB |
//! | SCAPE 12.5k / 12.5k | spatial | 244 MiB | 486 MiB |
//! | TOSCA david 52.6k / 52.6k | zoomout | 460 MiB | 712 MiB |
//! | TOSCA david 52.6k / 52.6k | spatial | 907 MiB | 1944 MiB |
//! | david subdivided 210k / 210k | spatial (`cargo xtask bench-scale`) | 3898 MiB | 7688 MiB |
//! | SHREC'19 44 → 31, 6.9k / 52.6k | spatial (`spatialmaps match --threads 1`) | 1657 MiB | 2977 MiB |
//! | SHREC'19 31 → 44, 52.6k / 6.9k | spatial | 1787 MiB | 2977 MiB |
//! | SHREC'19 19 → 30, 5.1k / 45.7k | spatial | 897 MiB | 2719 MiB |
//! | SHREC'19 44 → 19, 6.9k / 5.1k | spatial (`cargo xtask bench-shrec19 --threads 2`) | 327 MiB | 392 MiB |
//! | SHREC'19 31 → 44, 52.6k / 6.9k | spatial (the same run) | 1801 MiB | 2977 MiB |
//!
//! Pairs of different resolutions need more than the finer mesh alone (the SHREC'19 rows: a
//! column of the support holds as many of the finer mesh's vertices as the resolution ratio
//! says); the estimate multiplies the spatial term by the cube root of that ratio, which
//! over-estimates the three mismatched pairs by 1.7–3× rather than let them exceed it.
//!
//! The SHREC'19 rows were measured with the variance's moment form for long columns
//! (`coupling::VarianceTerm::with_moments`); with the pair form everywhere the same pairs
//! peaked at 5794 MiB (44 → 31, one thread, the same day), 4181 and 1842 MiB (two threads,
//! `cargo xtask bench-shrec19`), and the estimate then took the whole ratio. It assumes the
//! default `variance_exact_max`; with the pair form everywhere (`usize::MAX`) such pairs can
//! exceed it.

use anyhow::{Result, bail};

/// Environment variable that overrides the available memory (bytes; a `K`, `M` or `G` suffix
/// multiplies by 2¹⁰, 2²⁰, 2³⁰), for tests and for running beside other jobs.
pub const MEM_AVAILABLE_ENV: &str = "SPATIALMAPS_MEM_AVAILABLE";

/// Fixed cost of a run (binary, libraries, allocator arenas, the thread pool's buffers),
/// bytes. 128 MiB: the smallest SHREC'19 pairs with two threads (44 → 19, 6.9k / 5.1k:
/// 327 MiB) exceeded an estimate built on 32 MiB (296 MiB).
const BASE: f64 = 128.0 * (1 << 20) as f64;
/// Bytes per vertex independent of the basis size (mesh, topology, descriptors, maps).
const PER_VERTEX: f64 = 2048.0;
/// Bytes per vertex and unit of `2k + 24` (basis, Lanczos workspace, projections).
const PER_VERTEX_EIGEN: f64 = 16.0;
/// Bytes per vertex and log₂(n) (Cholesky factor).
const PER_VERTEX_LOG: f64 = 16.0;
/// Bytes of the spatial map (support, local distances, energy terms) per vertex of the finer
/// mesh, times the cube root of the resolution ratio (finer / coarser vertex count).
const PER_SOURCE_SPATIAL: f64 = 24.0 * 1024.0;

/// Estimated peak memory of matching `n_src` to `n_tgt` vertices, bytes.
pub fn estimate(n_src: usize, n_tgt: usize, opts: &fmap::PipelineOptions, spatial: bool) -> u64 {
    let k = opts.n_eigen as f64;
    let shape = |n: usize| -> f64 {
        let nf = n as f64;
        let mut b = nf * (PER_VERTEX + PER_VERTEX_EIGEN * (2.0 * k + 24.0));
        b += PER_VERTEX_LOG * nf * nf.max(2.0).log2();
        if n <= opts.eig.dense_threshold {
            b += 3.0 * 8.0 * nf * nf;
        }
        b
    };
    let mut total = BASE + shape(n_src) + shape(n_tgt);
    if spatial {
        // the support and the local distances grow with the finer mesh and, when the two
        // resolutions differ, with their ratio (balls measured in the coarser mesh's edges
        // hold that many more vertices of the finer one; the long columns' variance is
        // linear in them, so the growth is well below the ratio: fitted to the table above)
        let (lo, hi) = (n_src.min(n_tgt).max(1) as f64, n_src.max(n_tgt) as f64);
        total += PER_SOURCE_SPATIAL * hi * (hi / lo).cbrt();
    }
    total as u64
}

fn parse_size(s: &str) -> Option<u64> {
    let s = s.trim();
    let (num, mult) = match s.chars().last()? {
        'K' | 'k' => (&s[..s.len() - 1], 1u64 << 10),
        'M' | 'm' => (&s[..s.len() - 1], 1 << 20),
        'G' | 'g' => (&s[..s.len() - 1], 1 << 30),
        _ => (s, 1),
    };
    num.trim().parse::<u64>().ok()?.checked_mul(mult)
}

/// Memory available for a match, bytes: [`MEM_AVAILABLE_ENV`] when set, else `MemAvailable` of
/// `/proc/meminfo`; `None` when neither can be read (then nothing is refused).
///
/// # Errors
/// A malformed [`MEM_AVAILABLE_ENV`].
pub fn available() -> Result<Option<u64>> {
    if let Ok(v) = std::env::var(MEM_AVAILABLE_ENV) {
        return match parse_size(&v) {
            Some(b) => Ok(Some(b)),
            None => bail!("{MEM_AVAILABLE_ENV}={v}: expected bytes, e.g. 8G or 500M"),
        };
    }
    let Ok(text) = std::fs::read_to_string("/proc/meminfo") else {
        return Ok(None);
    };
    Ok(text
        .lines()
        .find_map(|l| l.strip_prefix("MemAvailable:"))
        .and_then(|rest| rest.trim().strip_suffix("kB"))
        .and_then(|kb| kb.trim().parse::<u64>().ok())
        .map(|kb| kb * 1024))
}

/// Peak resident set size of this process so far (`VmHWM` of `/proc/self/status`), bytes;
/// `None` where that file cannot be read (not Linux).
pub fn peak_resident() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/self/status").ok()?;
    text.lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|rest| rest.trim().strip_suffix("kB"))
        .and_then(|kb| kb.trim().parse::<u64>().ok())
        .map(|kb| kb * 1024)
}

/// Human-readable bytes (MiB or GiB).
pub fn human(bytes: u64) -> String {
    let mib = bytes as f64 / (1u64 << 20) as f64;
    if mib >= 1024.0 {
        format!("{:.1} GiB", mib / 1024.0)
    } else {
        format!("{mib:.0} MiB")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn estimate_covers_the_measured_peaks() {
        // the table of the module documentation, MiB
        let o = fmap::PipelineOptions::default();
        let mib = |n_src, n_tgt, spatial| estimate(n_src, n_tgt, &o, spatial) >> 20;
        assert!(mib(5000, 5000, false) >= 58);
        assert!(mib(27894, 27894, false) >= 260);
        assert!(mib(5000, 5000, true) >= 141);
        assert!(mib(12500, 12500, true) >= 244);
        assert!(mib(52565, 52565, false) >= 460);
        assert!(mib(52565, 52565, true) >= 907);
        assert!(mib(210_163, 210_163, true) >= 3898);
        assert!(mib(52565, 52565, true) <= 2300);
        assert!(mib(210_163, 210_163, true) <= 2 * 3898 + 400);
        // and not by more than a factor 2.5 (not to refuse what fits)
        assert!(mib(27894, 27894, false) <= 650);
        assert!(mib(12500, 12500, true) <= 610);
        // pairs of different resolutions (SHREC'19, `spatialmaps match --threads 1`, with the
        // variance's moment form for long columns)
        assert!(mib(6890, 52565, true) >= 1657);
        assert!(mib(52565, 6890, true) >= 1787);
        assert!(mib(5056, 45659, true) >= 897);
        // two threads (`cargo xtask bench-shrec19 --threads 2`, 21 Dec)
        assert!(mib(6890, 5056, true) >= 327);
        assert!(mib(5056, 6890, true) >= 298);
        assert!(mib(52565, 6890, true) >= 1801);
        // peaks measured with the pair form (two threads): the moment form only lowers them
        assert!(mib(6890, 45659, true) >= 1137);
        assert!(mib(15910, 52565, true) >= 1077);
        assert!(mib(6890, 52565, true) <= 2 * 1657);
        assert!(mib(5056, 45659, true) <= 3 * 897 + 100);
    }

    #[test]
    fn sizes_parse_with_suffixes() {
        assert_eq!(parse_size("123"), Some(123));
        assert_eq!(parse_size("2K"), Some(2048));
        assert_eq!(parse_size(" 3 M"), Some(3 << 20));
        assert_eq!(parse_size("1g"), Some(1 << 30));
        assert_eq!(parse_size("lots"), None);
        assert_eq!(parse_size(""), None);
    }

    #[test]
    fn estimate_grows_with_size_and_options() {
        let o = fmap::PipelineOptions::default();
        let small = estimate(5000, 5000, &o, false);
        let big = estimate(50_000, 50_000, &o, false);
        // the per-vertex parts grow at least linearly (the fixed cost aside)
        let base = BASE as u64;
        assert!(big - base > 6 * (small - base), "{small} {big}");
        assert!(estimate(5000, 5000, &o, true) > small);
        let fewer = fmap::PipelineOptions {
            n_eigen: 30,
            ..o.clone()
        };
        assert!(estimate(50_000, 50_000, &fewer, false) < big);
    }
}
