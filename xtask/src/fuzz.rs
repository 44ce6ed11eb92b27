//! `cargo xtask fuzz`: a structure-aware, seeded mutational fuzzer of every reader, on the
//! stable toolchain.
//!
//! Inputs per format (`off`, `ply`, `obj`, `vts`, `bary`, and `raw` bytes):
//! * **seeds** written by meshio's own writers (OFF, OBJ, PLY ASCII and binary little-endian,
//!   `map.txt`, `map.bary`) from its primitives (a sphere, a grid with boundary, two components,
//!   a non-manifold fan, a mesh with degenerate and duplicate faces), plus hand encoders for what
//!   the writers never produce (one-line OFF headers, comments, COFF colours, polygons, big-endian
//!   and `float`/`uint`/`short` PLY payloads, extra PLY elements, OBJ `v/t/n` and negative
//!   indices, CRLF);
//! * **structure mutations** of a seed mesh before encoding it (random, negative and
//!   out-of-range indices, NaN/∞/huge coordinates, repeated and collapsed corners, duplicate
//!   vertices and faces, non-manifold fans, holes, long polygons, empty meshes), so inputs get past
//!   the parsers into [`MeshReport`] and [`repair`];
//! * **text and byte mutations** on top (token replacement by boundary values, line duplication,
//!   deletion, swaps and splices, truncation, bit flips, inserted bytes, invalid UTF-8, NUL) and
//!   uniformly random bytes for `raw` (given to every reader).
//!
//! Every input goes through every reader of its format and, when read, through
//! [`MeshReport::of_raw`], [`RawMesh::into_mesh`], [`MeshReport::of`] and [`repair`] (default
//! options, `keep_largest_component`, and that with `weld_duplicate_vertices`), and their results are checked for consistency (a
//! validated mesh has in-range indices and finite coordinates, the report of a valid raw mesh
//! equals the report of the mesh, a repaired mesh has no degenerate or duplicate faces or
//! unreferenced vertices and index maps into the input, …). A failure is a panic (caught with
//! [`std::panic::catch_unwind`]), a broken check, an input running longer than `--timeout`
//! (a watchdog thread; the run stops, since a hung thread cannot be killed), or a peak
//! allocation above `--alloc-factor × input bytes + --alloc-slack` (measured by the counting
//! global allocator of [`crate::alloc`]). Failing inputs are written to `--out` and the task
//! exits 1.
//!
//! Deterministic: case `i` of a format is generated from `(--seed, format, i)` alone, so
//! `--replay i` reproduces one input and `--start` resumes a run.

use std::io::Write as _;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering::Relaxed};
use std::sync::{Mutex, mpsc};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use meshio::gt::{self, Base};
use meshio::{
    Format, MeshReport, PlyEncoding, RawMesh, RepairOptions, SurfacePoint, TriMesh, primitives,
    repair,
};

mod check;
mod mutate;
mod seeds;
use check::*;
use mutate::*;
use seeds::*;

/// Largest input generated, in bytes.
const MAX_INPUT: usize = 256 * 1024;

/// Inputs at least this large enter [`Stats::max_ratio`].
const RATIO_MIN_INPUT: usize = 16 * 1024;

/// What to fuzz.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Target {
    /// ASCII OFF.
    Off,
    /// PLY, ASCII and binary (both byte orders).
    Ply,
    /// Wavefront OBJ.
    Obj,
    /// Vertex lists (`.vts`, SHREC'19 maps, our `map.txt`).
    Vts,
    /// Barycentric maps (`map.bary`, SHREC'16 `baryc_gt`).
    Bary,
    /// Random bytes, given to every reader.
    Raw,
    /// All of the above, one after the other.
    All,
}

impl Target {
    const EACH: [Target; 6] = [
        Target::Off,
        Target::Ply,
        Target::Obj,
        Target::Vts,
        Target::Bary,
        Target::Raw,
    ];

    fn name(self) -> &'static str {
        match self {
            Target::Off => "off",
            Target::Ply => "ply",
            Target::Obj => "obj",
            Target::Vts => "vts",
            Target::Bary => "bary",
            Target::Raw => "raw",
            Target::All => "all",
        }
    }

    fn id(self) -> u64 {
        Target::EACH.iter().position(|&t| t == self).unwrap_or(7) as u64
    }
}

/// Arguments of `cargo xtask fuzz`.
#[derive(clap::Args)]
pub struct Args {
    /// Inputs per format.
    #[arg(long, default_value_t = 100_000)]
    cases: u64,
    /// Stop each format after this many seconds, even if fewer than --cases inputs ran.
    #[arg(long)]
    seconds: Option<f64>,
    /// Which format (all: each in turn).
    #[arg(long, value_enum, default_value_t = Target::All)]
    format: Target,
    /// Seed of the generator (case i of a format depends on this seed, the format and i only).
    #[arg(long, default_value_t = 0x5EED)]
    seed: u64,
    /// First case number (to resume a run or look at a range).
    #[arg(long, default_value_t = 0)]
    start: u64,
    /// Seconds one input may run before it counts as a hang.
    #[arg(long, default_value_t = 2.0)]
    timeout: f64,
    /// Allowed peak allocation per input byte ...
    #[arg(long, default_value_t = 128)]
    alloc_factor: usize,
    /// ... plus this many bytes.
    #[arg(long, default_value_t = 1 << 20)]
    alloc_slack: usize,
    /// Folder for failing inputs (default: results/fuzz in the workspace).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Write case N of --format (not all) to --out, run it alone and print the outcome.
    #[arg(long)]
    replay: Option<u64>,
    /// Also write the summary as JSON.
    #[arg(long)]
    json: Option<PathBuf>,
}

// ---------------------------------------------------------------------------------------------
// Deterministic randomness

/// The case being run, for messages from the allocator: `format << 56 | case`, or `u64::MAX`.
static CURRENT: AtomicU64 = AtomicU64::new(u64::MAX);
/// Nanoseconds since [`EPOCH`] when the current case started (`u64::MAX` when idle).
static STARTED: AtomicU64 = AtomicU64::new(u64::MAX);
static EPOCH: Mutex<Option<Instant>> = Mutex::new(None);
static PANIC_MESSAGE: Mutex<String> = Mutex::new(String::new());

fn now_ns() -> u64 {
    let mut e = EPOCH.lock().unwrap_or_else(|e| e.into_inner());
    e.get_or_insert_with(Instant::now).elapsed().as_nanos() as u64
}

/// "`format` case `n`" of the input being run (for the allocator's messages).
pub fn current_case() -> String {
    let c = CURRENT.load(Relaxed);
    if c == u64::MAX {
        return "none".into();
    }
    let t = Target::EACH
        .get((c >> 56) as usize)
        .map_or("?", |t| t.name());
    format!("{t} #{}", c & ((1 << 56) - 1))
}

/// Counts of one format's run.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct Stats {
    /// Format name.
    pub format: String,
    /// Inputs run.
    pub cases: u64,
    /// Inputs some reader accepted.
    pub accepted: u64,
    /// Inputs every reader refused with an error.
    pub refused: u64,
    /// Failing inputs (panics, broken checks, over-allocation), with their case numbers.
    pub failures: Vec<(u64, String)>,
    /// Seconds of the run.
    pub seconds: f64,
    /// Inputs per second.
    pub per_second: f64,
    /// Total input bytes.
    pub bytes: u64,
    /// Largest input, bytes.
    pub max_input: usize,
    /// Largest peak allocation of one input, bytes.
    pub max_peak: usize,
    /// Largest ratio peak allocation / input bytes (inputs of at least [`RATIO_MIN_INPUT`] bytes;
    /// below, fixed costs such as read buffers dominate).
    pub max_ratio: f64,
    /// The case of `max_ratio`.
    pub max_ratio_case: u64,
    /// Slowest input, seconds.
    pub max_seconds: f64,
}

struct Limits {
    cases: u64,
    start: u64,
    seconds: Option<f64>,
    alloc_factor: usize,
    alloc_slack: usize,
}

fn run_format(target: Target, seed: u64, lim: &Limits, seeds: &Seeds) -> Stats {
    let mut st = Stats {
        format: target.name().into(),
        ..Stats::default()
    };
    let t0 = Instant::now();
    let mut last_print = Instant::now();
    for case in lim.start..lim.start + lim.cases {
        if lim.seconds.is_some_and(|s| t0.elapsed().as_secs_f64() >= s) {
            break;
        }
        let input = generate(target, seed, case, seeds);
        CURRENT.store(target.id() << 56 | case, Relaxed);
        let base = crate::alloc::current();
        crate::alloc::reset_peak();
        let t = Instant::now();
        STARTED.store(now_ns(), Relaxed);
        let r = catch_unwind(AssertUnwindSafe(|| exercise(target, &input)));
        STARTED.store(u64::MAX, Relaxed);
        let secs = t.elapsed().as_secs_f64();
        let peak = crate::alloc::peak().saturating_sub(base);
        st.cases += 1;
        st.bytes += input.len() as u64;
        st.max_input = st.max_input.max(input.len());
        st.max_peak = st.max_peak.max(peak);
        st.max_seconds = st.max_seconds.max(secs);
        if input.len() >= RATIO_MIN_INPUT {
            let ratio = peak as f64 / input.len() as f64;
            if ratio > st.max_ratio {
                st.max_ratio = ratio;
                st.max_ratio_case = case;
            }
        }
        match r {
            Ok(Ok(true)) => st.accepted += 1,
            Ok(Ok(false)) => st.refused += 1,
            Ok(Err(msg)) => st.failures.push((case, msg)),
            Err(_) => {
                let msg =
                    std::mem::take(&mut *PANIC_MESSAGE.lock().unwrap_or_else(|e| e.into_inner()));
                st.failures.push((case, format!("panic: {msg}")));
            }
        }
        let allowed = lim.alloc_factor.saturating_mul(input.len()) + lim.alloc_slack;
        if peak > allowed {
            st.failures.push((
                case,
                format!("allocated {peak} bytes for a {}-byte input", input.len()),
            ));
        }
        if last_print.elapsed() > Duration::from_secs(30) {
            last_print = Instant::now();
            eprintln!(
                "  {}: {} cases, {:.0}/s, {} failing",
                target.name(),
                st.cases,
                st.cases as f64 / t0.elapsed().as_secs_f64(),
                st.failures.len()
            );
        }
    }
    CURRENT.store(u64::MAX, Relaxed);
    st.seconds = t0.elapsed().as_secs_f64();
    st.per_second = st.cases as f64 / st.seconds.max(1e-9);
    st
}

fn save(out: &Path, target: Target, case: u64, input: &[u8]) -> Result<PathBuf> {
    std::fs::create_dir_all(out).with_context(|| out.display().to_string())?;
    let p = out.join(format!("{}-{case}.bin", target.name()));
    std::fs::write(&p, input).with_context(|| p.display().to_string())?;
    Ok(p)
}

/// Runs `cargo xtask fuzz`.
///
/// # Errors
/// Failing inputs (after writing them to `--out`), I/O errors.
pub fn run(a: Args) -> Result<()> {
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../results/fuzz"));
    let seed_dir =
        std::env::temp_dir().join(format!("spatialmaps-fuzz-seeds-{}", std::process::id()));
    let seeds = Seeds::new(&seed_dir)?;
    let _ = std::fs::remove_dir_all(&seed_dir);
    std::panic::set_hook(Box::new(|info| {
        let msg = info
            .payload()
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| info.payload().downcast_ref::<String>().cloned())
            .unwrap_or_default();
        let at = info.location().map(|l| l.to_string()).unwrap_or_default();
        if STARTED.load(Relaxed) == u64::MAX {
            // not inside an input's run: a bug of the fuzzer itself
            eprintln!(
                "fuzz: panic outside an input ({}): {msg} at {at}\n{}",
                current_case(),
                std::backtrace::Backtrace::force_capture()
            );
        }
        *PANIC_MESSAGE.lock().unwrap_or_else(|e| e.into_inner()) = format!("{msg} at {at}");
    }));
    if let Some(case) = a.replay {
        if a.format == Target::All {
            bail!("--replay needs one --format");
        }
        let input = generate(a.format, a.seed, case, &seeds);
        let p = save(&out, a.format, case, &input)?;
        let r = catch_unwind(AssertUnwindSafe(|| exercise(a.format, &input)));
        let msg = PANIC_MESSAGE
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .clone();
        println!("{}: {} bytes: {r:?} {msg}", p.display(), input.len());
        return Ok(());
    }
    let targets: Vec<Target> = match a.format {
        Target::All => Target::EACH.to_vec(),
        t => vec![t],
    };
    let lim = Limits {
        cases: a.cases,
        start: a.start,
        seconds: a.seconds,
        alloc_factor: a.alloc_factor,
        alloc_slack: a.alloc_slack,
    };
    let timeout = Duration::from_secs_f64(a.timeout);
    let seed = a.seed;
    // The worker runs the inputs; this thread is the watchdog.
    let (tx, rx) = mpsc::channel::<Stats>();
    let worker_targets = targets.clone();
    std::thread::Builder::new()
        .name("fuzz-worker".into())
        .spawn(move || {
            for t in worker_targets {
                let st = run_format(t, seed, &lim, &seeds);
                if tx.send(st).is_err() {
                    return;
                }
            }
        })
        .context("starting the worker thread")?;
    let seeds_for_saving = Seeds::new(&seed_dir)?;
    let _ = std::fs::remove_dir_all(&seed_dir);
    let mut all = Vec::new();
    while all.len() < targets.len() {
        match rx.recv_timeout(Duration::from_millis(100)) {
            Ok(st) => {
                eprintln!(
                    "{}: {} inputs in {:.1} s ({:.0}/s), {} accepted, {} failing",
                    st.format,
                    st.cases,
                    st.seconds,
                    st.per_second,
                    st.accepted,
                    st.failures.len()
                );
                all.push(st);
            }
            Err(mpsc::RecvTimeoutError::Timeout) => {
                let s = STARTED.load(Relaxed);
                if s != u64::MAX && now_ns().saturating_sub(s) > timeout.as_nanos() as u64 {
                    let c = CURRENT.load(Relaxed);
                    let t = Target::EACH[(c >> 56) as usize];
                    let case = c & ((1 << 56) - 1);
                    let input = generate(t, seed, case, &seeds_for_saving);
                    let p = save(&out, t, case, &input)?;
                    eprintln!(
                        "fuzz: HANG: {} case {case} runs longer than {:.1} s; input in {}",
                        t.name(),
                        a.timeout,
                        p.display()
                    );
                    let _ = std::io::stderr().flush();
                    std::process::exit(1);
                }
            }
            Err(mpsc::RecvTimeoutError::Disconnected) => bail!("the fuzz worker stopped"),
        }
    }
    println!(
        "| format | inputs | accepted | refused | failing | seconds | inputs/s | \
         max alloc / input (inputs ≥ 16 KiB) | slowest input |"
    );
    println!("|---|---:|---:|---:|---:|---:|---:|---:|---:|");
    let mut failing = 0;
    for st in &all {
        println!(
            "| {} | {} | {} | {} | {} | {:.1} | {:.0} | {:.1} (#{}) | {:.2} ms |",
            st.format,
            st.cases,
            st.accepted,
            st.refused,
            st.failures.len(),
            st.seconds,
            st.per_second,
            st.max_ratio,
            st.max_ratio_case,
            1e3 * st.max_seconds
        );
        let t = Target::EACH
            .iter()
            .copied()
            .find(|t| t.name() == st.format)
            .unwrap_or(Target::Raw);
        for (case, msg) in st.failures.iter().take(20) {
            let input = generate(t, seed, *case, &seeds_for_saving);
            let p = save(&out, t, *case, &input)?;
            eprintln!("FAIL {} #{case}: {msg} ({})", st.format, p.display());
        }
        failing += st.failures.len();
    }
    if let Some(j) = &a.json {
        std::fs::write(j, serde_json::to_string_pretty(&all)? + "\n")
            .with_context(|| j.display().to_string())?;
    }
    if failing > 0 {
        bail!("{failing} failing inputs (written to {})", out.display());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn seeds() -> Seeds {
        let d = std::env::temp_dir().join(format!("xtask-fuzz-test-{}", std::process::id()));
        let s = Seeds::new(&d).unwrap();
        let _ = std::fs::remove_dir_all(&d);
        s
    }

    #[test]
    fn generation_is_deterministic_and_varied() {
        let s = seeds();
        for t in Target::EACH {
            let a: Vec<Vec<u8>> = (0..50).map(|c| generate(t, 1, c, &s)).collect();
            let b: Vec<Vec<u8>> = (0..50).map(|c| generate(t, 1, c, &s)).collect();
            assert_eq!(a, b, "{}", t.name());
            let mut d = a.clone();
            d.sort();
            d.dedup();
            assert!(
                d.len() > 25,
                "{}: only {} distinct inputs",
                t.name(),
                d.len()
            );
            assert!(a.iter().all(|x| x.len() <= MAX_INPUT));
        }
    }

    #[test]
    fn unmutated_seeds_are_accepted_and_mutants_both_ways() {
        let s = seeds();
        for b in &s.off {
            assert_eq!(exercise(Target::Off, b), Ok(true));
        }
        for b in &s.ply {
            assert_eq!(exercise(Target::Ply, b), Ok(true));
        }
        for b in &s.obj {
            assert_eq!(exercise(Target::Obj, b), Ok(true));
        }
        for b in &s.vts {
            assert_eq!(exercise(Target::Vts, b), Ok(true));
        }
        for b in &s.bary {
            assert_eq!(exercise(Target::Bary, b), Ok(true));
        }
        // the mutator reaches past the parsers and also produces refused inputs
        for t in [
            Target::Off,
            Target::Ply,
            Target::Obj,
            Target::Vts,
            Target::Bary,
        ] {
            let (mut yes, mut no) = (0, 0);
            for c in 0..300 {
                match exercise(t, &generate(t, 7, c, &s)) {
                    Ok(true) => yes += 1,
                    Ok(false) => no += 1,
                    Err(e) => panic!("{} #{c}: {e}", t.name()),
                }
            }
            assert!(
                yes > 30 && no > 30,
                "{}: {yes} accepted, {no} refused",
                t.name()
            );
        }
    }

    #[test]
    fn hand_encoders_round_trip_through_the_readers() {
        let m = primitives::icosphere(1);
        let p = Poly::of(&m);
        for c in 0..40 {
            let mut rng = Rng::new(3, Target::Ply, c);
            for (fmt, bytes) in [
                (Format::Off, encode_off(&p, &mut rng)),
                (Format::Obj, encode_obj(&p, &mut rng)),
                (Format::Ply, encode_ply(&p, &mut rng)),
            ] {
                let raw = meshio::read_raw_bytes(&bytes, fmt, Path::new("x"))
                    .unwrap_or_else(|e| panic!("{fmt:?} case {c}: {e}"));
                let got = raw.into_mesh().unwrap();
                assert_eq!(got.faces(), m.faces(), "{fmt:?} case {c}");
                for (a, b) in got.positions().iter().zip(m.positions()) {
                    for k in 0..3 {
                        assert!((a[k] - b[k]).abs() < 1e-3, "{fmt:?} case {c}");
                    }
                }
            }
        }
    }
}
