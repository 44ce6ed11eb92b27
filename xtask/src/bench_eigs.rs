//! `cargo xtask bench-eigs`: times the `spectral` shift-invert block Lanczos against
//! `scipy.sparse.linalg.eigsh(L, k, M=M, sigma=-0.01)` on the same matrices.
//!
//! For each mesh (default: TOSCA_r `cat0` ≈ 5k vertices and TOSCA `david0`, 52,565 vertices),
//! the mesh is scaled to unit area (as the reference pipeline does), the cotangent Laplacian and
//! lumped mass are built once, and both solvers are run `--runs` times single-threaded
//! (`Par::Seq`; `OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1` for Python). Reported: medians, the
//! ratio, the largest eigenvalue difference relative to `max(|λ|, |σ|)`, our largest backward
//! error and M-orthonormality loss. L and M are handed to Python in a small binary triplet file.
//!
//! Options: `--data DIR` (default `../shared/data`), `--k N` (100), `--runs N` (3),
//! `--python PATH` (default `$PY`, else the peer venv from `../shared/peer/setup.sh`),
//! `--mesh PATH` (repeatable, relative to the data folder; replaces the defaults),
//! `--json FILE` (write the results). Skips with a message when data or Python is missing.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use spectral::{EigMethod, EigOptions, Laplacian, LaplacianKind, eigs};

/// The workspace root: the first ancestor of this crate's manifest folder holding `Cargo.lock`.
fn workspace_root() -> PathBuf {
    let mut dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    loop {
        if dir.join("Cargo.lock").exists() {
            return dir;
        }
        if !dir.pop() {
            return PathBuf::from(".");
        }
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

const SCIPY_SCRIPT: &str = r#"
import sys, time, json
import numpy as np
import scipy, scipy.sparse as sp
from scipy.sparse.linalg import eigsh
path, k, runs, out = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
with open(path, "rb") as f:
    n, nnz = np.frombuffer(f.read(16), dtype="<u8")
    n, nnz = int(n), int(nnz)
    rows = np.frombuffer(f.read(8 * nnz), dtype="<u8").astype(np.int64)
    cols = np.frombuffer(f.read(8 * nnz), dtype="<u8").astype(np.int64)
    vals = np.frombuffer(f.read(8 * nnz), dtype="<f8")
    mass = np.frombuffer(f.read(8 * n), dtype="<f8")
L = sp.csc_matrix((vals, (rows, cols)), shape=(n, n))
M = sp.diags(mass).tocsc()
times = []
for _ in range(runs):
    t = time.perf_counter()
    w, v = eigsh(L, k=k, M=M, sigma=-0.01)
    times.append(time.perf_counter() - t)
w = np.sort(w)
w.astype("<f8").tofile(out)
try:
    from threadpoolctl import threadpool_info
    blas = [(d.get("internal_api"), d.get("num_threads"), d.get("architecture")) for d in threadpool_info()]
except Exception:
    blas = []
print(json.dumps({"times": times, "scipy": scipy.__version__, "numpy": np.__version__, "blas": blas}))
"#;

fn find_python(explicit: Option<String>) -> Option<String> {
    if let Some(p) = explicit {
        return Some(p);
    }
    if let Ok(p) = std::env::var("PY")
        && !p.is_empty()
    {
        return Some(p);
    }
    let setup = workspace_root().join("../shared/peer/setup.sh");
    if !setup.exists() {
        return None;
    }
    let out = Command::new("bash").arg(&setup).output().ok()?;
    if !out.status.success() {
        return None;
    }
    let text = String::from_utf8_lossy(&out.stdout);
    text.lines()
        .last()
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
}

fn write_matrices(path: &Path, lap: &Laplacian) -> Result<()> {
    let l = lap.stiffness.as_ref();
    let n = l.nrows();
    let mut rows = Vec::new();
    let mut cols = Vec::new();
    let mut vals = Vec::new();
    for j in 0..n {
        for (&i, &v) in l.row_idx_of_col_raw(j).iter().zip(l.val_of_col(j)) {
            rows.push(i as u64);
            cols.push(j as u64);
            vals.push(v);
        }
    }
    let mut buf = Vec::with_capacity(16 + 24 * vals.len() + 8 * n);
    buf.extend_from_slice(&(n as u64).to_le_bytes());
    buf.extend_from_slice(&(vals.len() as u64).to_le_bytes());
    rows.iter()
        .for_each(|x| buf.extend_from_slice(&x.to_le_bytes()));
    cols.iter()
        .for_each(|x| buf.extend_from_slice(&x.to_le_bytes()));
    vals.iter()
        .for_each(|x| buf.extend_from_slice(&x.to_le_bytes()));
    lap.mass
        .iter()
        .for_each(|x| buf.extend_from_slice(&x.to_le_bytes()));
    std::fs::File::create(path)
        .and_then(|mut f| f.write_all(&buf))
        .with_context(|| format!("writing {}", path.display()))
}

/// Runs the benchmark (see the module documentation); `args` are the arguments after the
/// subcommand name.
pub fn run(args: &[String]) -> Result<()> {
    let mut data = workspace_root().join("../shared/data");
    let mut k = 100usize;
    let mut runs = 3usize;
    let mut python = None;
    let mut meshes: Vec<String> = Vec::new();
    let mut json_out: Option<PathBuf> = None;
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let mut val = || {
            it.next()
                .cloned()
                .with_context(|| format!("{a} needs a value"))
        };
        match a.as_str() {
            "--data" => data = PathBuf::from(val()?),
            "--k" => k = val()?.parse()?,
            "--runs" => runs = val()?.parse()?,
            "--python" => python = Some(val()?),
            "--mesh" => meshes.push(val()?),
            "--json" => json_out = Some(PathBuf::from(val()?)),
            other => bail!("unknown argument {other} (see the bench_eigs module docs)"),
        }
    }
    if meshes.is_empty() {
        meshes = vec![
            "TOSCA_r/off/cat0.off".into(),
            "TOSCA/david/david0.off".into(),
        ];
    }
    if !data.exists() {
        println!(
            "bench-eigs: SKIPPED, data folder {} not found (put the shared benchmark data there or pass --data)",
            data.display()
        );
        return Ok(());
    }
    let python = find_python(python);
    if python.is_none() {
        println!(
            "bench-eigs: python with scipy not found (set PY or provide ../shared/peer/setup.sh); timing spectral only"
        );
    }
    let tmp = std::env::temp_dir().join(format!("bench_eigs_{}", std::process::id()));
    std::fs::create_dir_all(&tmp)?;
    let script = tmp.join("scipy_eigsh.py");
    std::fs::write(&script, SCIPY_SCRIPT)?;
    // Default parallelism is Par::Seq (single thread).
    let opts = EigOptions {
        method: EigMethod::Lanczos,
        ..Default::default()
    };
    let mut results = Vec::new();
    for rel in &meshes {
        let path = data.join(rel);
        if !path.exists() {
            println!("bench-eigs: SKIPPED {rel}: {} not found", path.display());
            continue;
        }
        let mesh =
            meshio::read_mesh(&path).with_context(|| format!("reading {}", path.display()))?;
        let (unit, _) = mesh.normalized()?;
        let t = Instant::now();
        let lap = Laplacian::new(&unit, LaplacianKind::Cotangent)?;
        let t_lap = t.elapsed().as_secs_f64();
        let mut times = Vec::new();
        let mut basis = None;
        for _ in 0..runs.max(1) {
            let t = Instant::now();
            let b = eigs(&lap, k, &opts)?;
            times.push(t.elapsed().as_secs_f64());
            basis = Some(b);
        }
        let basis = basis.expect("at least one run");
        let ours = median(times.clone());
        let max_res = basis.residuals.iter().copied().fold(0.0, f64::max);
        let ortho = basis.orthonormality_error();
        println!(
            "{rel}: n = {}, k = {k}: spectral {:.3} s (median of {}: {:?}), laplacian {:.3} s, max backward error {:.2e}, ‖ΦᵀMΦ−I‖ {:.2e}",
            unit.n_vertices(),
            ours,
            times.len(),
            times.iter().map(|t| format!("{t:.3}")).collect::<Vec<_>>(),
            t_lap,
            max_res,
            ortho
        );
        let mut entry = serde_json::json!({
            "mesh": rel, "n": unit.n_vertices(), "k": k, "runs": times.len(),
            "spectral_s": times, "spectral_median_s": ours, "laplacian_s": t_lap,
            "max_backward_error": max_res, "orthonormality_error": ortho,
            "lambda_k": basis.eigenvalues[k - 1],
        });
        if let Some(py) = &python {
            let mat = tmp.join("lm.bin");
            let evals = tmp.join("evals.bin");
            write_matrices(&mat, &lap)?;
            let out = Command::new(py)
                .arg(&script)
                .arg(&mat)
                .arg(k.to_string())
                .arg(runs.max(1).to_string())
                .arg(&evals)
                .env("OMP_NUM_THREADS", "1")
                .env("OPENBLAS_NUM_THREADS", "1")
                .env("MKL_NUM_THREADS", "1")
                .env_remove("OPENBLAS_CORETYPE")
                .env_remove("OPENBLAS_L2_SIZE")
                .output()
                .with_context(|| format!("running {py}"))?;
            if !out.status.success() {
                println!(
                    "bench-eigs: scipy run failed for {rel}: {}",
                    String::from_utf8_lossy(&out.stderr)
                );
            } else {
                let info: serde_json::Value = serde_json::from_slice(
                    out.stdout
                        .rsplit(|&c| c == b'\n')
                        .find(|l| !l.is_empty())
                        .unwrap_or(b"{}"),
                )?;
                let st: Vec<f64> = info["times"]
                    .as_array()
                    .map(|a| a.iter().filter_map(|x| x.as_f64()).collect())
                    .unwrap_or_default();
                let theirs = median(st.clone());
                let bytes = std::fs::read(&evals)?;
                let mu: Vec<f64> = bytes
                    .chunks_exact(8)
                    .map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")))
                    .collect();
                let sigma = opts.sigma.abs();
                let mut max_rel = 0.0f64;
                let mut max_rel_nonzero = 0.0f64;
                for (i, (a, b)) in basis.eigenvalues.iter().zip(&mu).enumerate() {
                    max_rel = max_rel.max((a - b).abs() / b.abs().max(sigma));
                    if i > 0 {
                        max_rel_nonzero = max_rel_nonzero.max((a - b).abs() / b.abs());
                    }
                }
                println!(
                    "{rel}: scipy eigsh {:.3} s (median of {}: {:?}) -> spectral is {:.2}× faster; max |Δλ|/max(|λ|,|σ|) = {:.2e}, max relative Δλ over λ_2..λ_k = {:.2e} (scipy {}, numpy {}, BLAS {})",
                    theirs,
                    st.len(),
                    st.iter().map(|t| format!("{t:.3}")).collect::<Vec<_>>(),
                    theirs / ours,
                    max_rel,
                    max_rel_nonzero,
                    info["scipy"],
                    info["numpy"],
                    info["blas"]
                );
                entry["scipy_s"] = serde_json::json!(st);
                entry["scipy_median_s"] = serde_json::json!(theirs);
                entry["speedup"] = serde_json::json!(theirs / ours);
                entry["max_rel_eig_diff"] = serde_json::json!(max_rel);
                entry["max_rel_eig_diff_nonzero"] = serde_json::json!(max_rel_nonzero);
                entry["scipy_version"] = info["scipy"].clone();
            }
        }
        results.push(entry);
    }
    let _ = std::fs::remove_dir_all(&tmp);
    if let Some(p) = json_out {
        std::fs::write(&p, serde_json::to_string_pretty(&results)?)?;
        println!("bench-eigs: wrote {}", p.display());
    }
    Ok(())
}
