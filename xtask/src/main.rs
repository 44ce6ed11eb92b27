//! `cargo xtask …`: dataset preparation and benchmarks for spatialmaps.
//!
//! Every task reads the benchmark data from `../shared/data` by default (override with `--data`)
//! and says what to download and where to put it when the folder is absent.

use std::path::{Path, PathBuf};

use anyhow::Result;
use clap::{Parser, Subcommand};

mod alloc;
mod bench;
mod bench_cli;
mod bench_cli_summary;
mod bench_eigs;
mod bench_partial;
mod bench_partial_start;
mod bench_scale;
mod fuzz;
mod methods;
mod partial;
mod render;
mod resample;
mod truth;

/// Every allocation of the xtask binary is counted (the fuzzer's allocation bound).
#[global_allocator]
static ALLOCATOR: alloc::Counting = alloc::Counting;

#[derive(Parser)]
#[command(name = "cargo xtask", about = "spatialmaps project tasks")]
struct Cli {
    #[command(subcommand)]
    task: Task,
}

#[derive(Subcommand)]
enum Task {
    /// Simplify every TOSCA and SCAPE mesh independently to ≈N vertices (the paper's non-coherent
    /// resampling, §5) and build sub-vertex ground truth through the full-resolution correspondence.
    Resample(resample::Args),
    /// Every method on TOSCA resampled to ≈3000 vertices (all ordered same-class pairs).
    BenchTosca(bench::Args),
    /// Every method on SCAPE resampled to ≈3000 vertices (all ordered pairs, or --pairs/--limit).
    BenchScape(bench::Args),
    /// Every method on the TOSCA_r test pairs (symmetric ground truth available).
    BenchToscaR(bench::Args),
    /// Every method on the FAUST_r test pairs (symmetric ground truth available).
    BenchFaustR(bench::Args),
    /// Time and peak memory of every stage of the default pipeline at 5k, 12k, 50k and 200k
    /// vertices (see xtask/src/bench_scale.rs).
    BenchScale(bench_scale::Args),
    /// `spatialmaps match` (zoomout, spatial) on the shared SHREC'19 pairs at full resolution,
    /// one process per run, `gt/i_j.txt` truth (see xtask/src/bench_cli.rs).
    BenchShrec19(bench_cli::Args),
    /// The default `spatialmaps match` on one pair per TOSCA full-resolution class (lowest
    /// pose → next pose, same-id truth), time and peak resident size (see xtask/src/bench_cli.rs).
    BenchToscaFull(bench_cli::Args),
    /// Time the eigensolver against scipy's eigsh on the same matrices (see xtask/src/bench_eigs.rs).
    BenchEigs {
        /// `--data DIR`, `--k K`, `--runs R`, `--python PY`, `--mesh REL_PATH` (repeatable), `--json OUT`.
        #[arg(trailing_var_arg = true, allow_hyphen_values = true)]
        args: Vec<String>,
    },
    /// Render coloured PLYs (e.g. from `spatialmaps match --export`) side by side into a PNG.
    Render(render::Args),
    /// Coverage of the TOSCA_r ground truth rounded to vertices (the best any vertex map can do
    /// while being exact), through the full-resolution TOSCA meshes.
    TruthCoverage(truth::Args),
    /// Fuzz every reader, MeshReport and repair with mutated OFF/PLY/OBJ/.vts/.bary files and
    /// random bytes: no panic, no hang, bounded allocation (see xtask/src/fuzz.rs).
    Fuzz(fuzz::Args),
    /// SHREC'16-style partial shapes (cuts, holes) from the full-resolution TOSCA classes, with
    /// sub-vertex ground truth and the true covered region (see xtask/src/partial.rs).
    MakePartial(partial::Args),
    /// PFM, partial ZoomOut and the partial spatial map on every cuts and holes part of a
    /// SHREC'16-layout folder (see xtask/src/bench_partial.rs).
    BenchPartial(bench_partial::Args),
    /// Merge the shards of a sharded benchmark run (`DIR/shard-*/pairs.json`).
    Merge {
        /// The benchmark's output folder.
        dir: PathBuf,
    },
}

/// The default data folder, `../shared/data` relative to the workspace root.
pub fn default_data() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/data")
}

/// Fails with a message saying what to download when `dir` is not a data folder.
pub fn require_data(dir: &Path, what: &str) -> Result<()> {
    if dir.join(what).exists() {
        return Ok(());
    }
    anyhow::bail!(
        "{} not found. This task needs the shape-matching benchmark data ({what}) in {}: \
         TOSCA high-resolution (tosca.cs.technion.ac.il), SCAPE (the BIM benchmark copy), and the \
         remeshed TOSCA_r / FAUST_r of Ren et al. 2018, laid out as described in \
         ../shared/data/README.md; or pass --data DIR.",
        dir.join(what).display(),
        dir.display()
    )
}

fn main() -> Result<()> {
    match Cli::parse().task {
        Task::Resample(a) => resample::run(a),
        Task::BenchTosca(a) => bench::run(bench::Bench::Tosca, a),
        Task::BenchScape(a) => bench::run(bench::Bench::Scape, a),
        Task::BenchToscaR(a) => bench::run(bench::Bench::ToscaR, a),
        Task::BenchFaustR(a) => bench::run(bench::Bench::FaustR, a),
        Task::BenchEigs { args } => bench_eigs::run(&args),
        Task::BenchScale(a) => bench_scale::run(a),
        Task::BenchShrec19(a) => bench_cli::run(bench_cli::Suite::Shrec19, a),
        Task::BenchToscaFull(a) => bench_cli::run(bench_cli::Suite::ToscaFull, a),
        Task::Render(a) => render::run(a),
        Task::TruthCoverage(a) => truth::run(a),
        Task::Fuzz(a) => fuzz::run(a),
        Task::MakePartial(a) => partial::run(a),
        Task::BenchPartial(a) => bench_partial::run(a),
        Task::Merge { dir } => bench::merge(&dir),
    }
}
