//! `spatialmaps`: the command line over the spatialmaps crates.
//!
//! Exit codes: 0 success, 1 bad input (a one-line message naming the file and the problem),
//! 2 usage. Library errors are never shown as panics.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod demo;
mod eigs;
mod eval_cmd;
mod geodesics_cmd;
mod info;
mod match_cmd;
mod partial_cmd;
mod resources;
mod view;

/// Dense correspondence between deformable 3-D shapes (spatial maps, functional maps).
#[derive(Parser)]
#[command(name = "spatialmaps", version, about, long_about = None)]
struct Cli {
    /// Print nothing but errors.
    #[arg(long, global = true)]
    quiet: bool,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run the whole pipeline on a built-in pair with known correspondence and print the errors.
    #[command(
        after_help = "Examples:\n  spatialmaps demo\n  spatialmaps demo --out /tmp/demo --subdivisions 3"
    )]
    Demo(demo::Args),
    /// Validate a mesh and print its report (counts of every problem, with examples).
    #[command(
        after_help = "Examples:\n  spatialmaps info shape.off\n  spatialmaps info scan.ply --json > report.json"
    )]
    Info(info::Args),
    /// The smallest eigenpairs of the Laplace–Beltrami operator (L φ = λ M φ).
    #[command(
        after_help = "Examples:\n  spatialmaps eigs shape.off --k 100 --json eigs.json\n  spatialmaps eigs noisy_scan.ply --k 50 --robust --json -"
    )]
    Eigs(eigs::Args),
    /// Geodesic distances from source vertices by fast marching.
    #[command(
        after_help = "Examples:\n  spatialmaps geodesics shape.off --source 0 --out d.txt\n  spatialmaps geodesics shape.off --source 0 --source 17 --radius 5.0 --out near.txt"
    )]
    Geodesics(geodesics_cmd::Args),
    /// Match two meshes: a correspondence from every source vertex to the target.
    #[command(
        after_help = "Examples:\n  spatialmaps match cat0.off cat2.off --out out/\n  spatialmaps match scan1.ply scan2.ply --method fm-icp --on-bad-mesh repair --export --out out/"
    )]
    Match(match_cmd::Args),
    /// Score a map against ground truth: normalized geodesic errors, curves, coverage.
    #[command(
        after_help = "Examples:\n  spatialmaps eval cat0.off cat2.off --map out/map.txt --gt-vts cat0.vts cat2.vts --sym cat2.sym.vts --json e.json --svg e.svg\n  spatialmaps eval a.off b.off --map theirs.txt --map-one-based --gt-identity --json -"
    )]
    Eval(eval_cmd::Args),
    /// Write a map as one self-contained HTML page: both meshes side by side, the colours carried
    /// through the map, rotate and zoom; with ground truth, the error as colours.
    #[command(
        after_help = "Examples:\n  spatialmaps view a.off b.off --map out/map.txt --out pair.html\n  spatialmaps view cat0.off cat2.off --map out/map.bary --gt-vts cat0.vts cat2.vts --up z --out cat.html"
    )]
    View(view::Args),
}

/// faer parallelism for a thread count (1 = sequential).
pub fn par(threads: usize) -> faer::Par {
    if threads <= 1 {
        faer::Par::Seq
    } else {
        faer::Par::rayon(threads)
    }
}

/// Writes pretty JSON to a file (atomically) or to standard output for `-`.
pub fn write_json(path: &std::path::Path, value: &serde_json::Value) -> anyhow::Result<()> {
    let text = serde_json::to_string_pretty(value)? + "\n";
    if path.as_os_str() == "-" {
        print!("{text}");
    } else {
        meshio::write_atomic(path, text.as_bytes())?;
    }
    Ok(())
}

fn main() -> ExitCode {
    std::panic::set_hook(Box::new(|info| {
        let msg = info
            .payload()
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| info.payload().downcast_ref::<String>().cloned())
            .unwrap_or_default();
        eprintln!("spatialmaps: internal error (please report): {msg}");
    }));
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let _ = e.print();
            return ExitCode::from(if e.use_stderr() { 2 } else { 0 });
        }
    };
    let result = match cli.command {
        Command::Info(a) => info::run(a, cli.quiet),
        Command::Demo(a) => demo::run(a, cli.quiet),
        Command::Eigs(a) => eigs::run(a, cli.quiet),
        Command::Geodesics(a) => geodesics_cmd::run(a, cli.quiet),
        Command::Eval(a) => eval_cmd::run(a, cli.quiet),
        Command::Match(a) => match_cmd::run(a, cli.quiet),
        Command::View(a) => view::run(a, cli.quiet),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // one line: the chain of causes, without repeating a cause its parent already shows
            let mut msg = String::new();
            for c in e.chain() {
                let s = c.to_string();
                if !msg.contains(&s) {
                    if !msg.is_empty() {
                        msg.push_str(": ");
                    }
                    msg.push_str(&s);
                }
            }
            eprintln!("spatialmaps: error: {msg}");
            ExitCode::from(1)
        }
    }
}
