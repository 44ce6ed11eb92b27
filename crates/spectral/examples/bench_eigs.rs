//! The eigensolver benchmark against scipy, runnable without xtask wiring:
//! `cargo run --release -p spatialmaps-spectral --example bench_eigs -- [--k 100] [--runs 3] ...`
//! (the same code as `cargo xtask bench-eigs`; see `xtask/src/bench_eigs.rs` for the options).

#[path = "../../../xtask/src/bench_eigs.rs"]
mod bench_eigs;

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    bench_eigs::run(&args)
}
