//! `spatialmaps`: the command line over the spatialmaps crates.
//!
//! Exit codes: 0 success, 1 bad input (a one-line message naming the file and the problem),
//! 2 usage. Library errors are never shown as panics.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod info;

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
    /// Validate a mesh and print its report (counts of every problem, with examples).
    #[command(
        after_help = "Examples:\n  spatialmaps info shape.off\n  spatialmaps info scan.ply --json > report.json"
    )]
    Info(info::Args),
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
