//! Spectral point descriptors: the heat kernel signature (Sun, Ovsjanikov, Guibas 2009) and the
//! wave kernel signature (Aubry, Schlickewei, Cremers 2011), plain and landmark-conditioned.
//!
//! All descriptors are `Σ_i c_i(q) φ_i(x) ψ_i` over the non-zero eigenpairs of a [`Basis`]
//! (eigenvalues `λ_i > 1e-8·λ_max`; the constant modes carry no information), with
//! `ψ_i = φ_i(x)` for the plain version and `ψ_i = φ_i(l)` for a landmark `l` (the descriptor of
//! a delta at `l`, i.e. the heat / wave kernel `k_q(x, l)`). Output: `Mat<f64>` of n rows, one
//! column per (landmark ×) scale, each column optionally normalized to unit mass norm
//! `‖f‖_M = (Σ_x s_x f(x)²)^{1/2} = 1`.
//!
//! Defaults follow common practice (pyFM's `auto_WKS` / `auto_HKS`, used by the reference
//! pipeline): WKS with 100 log-energies, `σ = 7·(e_max − e_min)/n`, the range shrunk by 2σ at
//! both ends, each energy scaled by `1/Σ_i c_i`; HKS with 100 times log-spaced over
//! `[4 ln 10/λ_max, 4 ln 10/λ_1]`, scaled by `1/Σ_i exp(−tλ_i)`. The reference pipeline's
//! descriptors are [`WksOptions::reference_pipeline`] on a 128-pair basis.
//!
//! Scale: with automatic scales, the unnormalized scaled descriptors of a mesh scaled by `s` are
//! those of the original divided by `s²`, and the M-normalized ones are divided by `s`
//! (so `√area · D` is scale invariant).
//!
//! Cost: O(n·k·q) (one dense product), plus O(n·k·q) per landmark.

use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, Par};
use serde::{Deserialize, Serialize};

use crate::eigs::Basis;
use crate::error::{Result, SpectralError};

/// Relative threshold under which an eigenvalue is treated as zero (constant mode) and dropped.
pub const ZERO_EIGENVALUE_RATIO: f64 = 1e-8;

/// Options of the wave kernel signature.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WksOptions {
    /// Number of log-energies computed (default 100).
    pub n_energies: usize,
    /// σ = `variance · (e_max − e_min) / n_energies` (default 7, pyFM's choice).
    pub variance: f64,
    /// Keep every `stride`-th energy (default 1: all; the reference pipeline keeps every 2nd).
    pub stride: usize,
    /// Divide each energy's descriptor by `Σ_i c_i` (default true).
    pub scaled: bool,
    /// Normalize each column to unit mass norm (default true).
    pub normalize: bool,
    /// Use at most the first `max_pairs` eigenpairs of the basis (default `None`: all). With
    /// a cap, a basis computed larger for another purpose (a ZoomOut to a higher k) yields the
    /// same descriptors as a basis of `max_pairs` pairs.
    #[serde(default)]
    pub max_pairs: Option<usize>,
}

impl Default for WksOptions {
    fn default() -> Self {
        WksOptions {
            n_energies: 100,
            variance: 7.0,
            stride: 1,
            scaled: true,
            normalize: true,
            max_pairs: None,
        }
    }
}

impl WksOptions {
    /// The reference pipeline's WKS: 100 energies, every second kept (50 columns), scaled,
    /// mass-normalized, on the first 128 eigenpairs (its basis size) however many the basis has.
    pub fn reference_pipeline() -> Self {
        WksOptions {
            stride: 2,
            max_pairs: Some(128),
            ..Default::default()
        }
    }
}

/// Options of the heat kernel signature.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HksOptions {
    /// Number of log-spaced times (default 100).
    pub n_times: usize,
    /// Divide each time's descriptor by `Σ_i exp(−tλ_i)` (default true).
    pub scaled: bool,
    /// Normalize each column to unit mass norm (default true).
    pub normalize: bool,
}

impl Default for HksOptions {
    fn default() -> Self {
        HksOptions {
            n_times: 100,
            scaled: true,
            normalize: true,
        }
    }
}

/// Indices of the non-constant eigenpairs.
fn nonzero_modes(basis: &Basis, max_pairs: Option<usize>) -> Result<Vec<usize>> {
    let k = max_pairs.map_or(basis.k(), |m| m.min(basis.k()));
    let lmax = basis.eigenvalues[..k]
        .iter()
        .copied()
        .fold(0.0f64, f64::max);
    let keep: Vec<usize> = (0..k)
        .filter(|&i| basis.eigenvalues[i] > ZERO_EIGENVALUE_RATIO * lmax)
        .collect();
    if keep.len() < 2 {
        return Err(SpectralError::Descriptor(format!(
            "need at least two non-zero eigenvalues, the basis has {} (of {})",
            keep.len(),
            basis.k()
        )));
    }
    Ok(keep)
}

fn linspace(a: f64, b: f64, n: usize) -> Vec<f64> {
    if n == 1 {
        return vec![0.5 * (a + b)];
    }
    (0..n)
        .map(|i| a + (b - a) * i as f64 / (n - 1) as f64)
        .collect()
}

/// WKS coefficients `c_i(e) = exp(−(e − log λ_i)²/(2σ²))` (k' × q) for the kept modes.
fn wks_coefficients(basis: &Basis, modes: &[usize], opts: &WksOptions) -> Result<Mat<f64>> {
    if opts.n_energies == 0 || opts.stride == 0 || opts.variance <= 0.0 || opts.variance.is_nan() {
        return Err(SpectralError::Descriptor(format!(
            "WKS needs n_energies ≥ 1, stride ≥ 1, variance > 0 (got {opts:?})"
        )));
    }
    let logs: Vec<f64> = modes.iter().map(|&i| basis.eigenvalues[i].ln()).collect();
    let (mut e_min, mut e_max) = (logs[0], *logs.last().expect("nonempty"));
    let sigma = opts.variance * (e_max - e_min) / opts.n_energies as f64;
    e_min += 2.0 * sigma;
    e_max -= 2.0 * sigma;
    let energies: Vec<f64> = linspace(e_min, e_max, opts.n_energies)
        .into_iter()
        .step_by(opts.stride)
        .collect();
    let mut c = Mat::<f64>::zeros(modes.len(), energies.len());
    for (q, &e) in energies.iter().enumerate() {
        for (r, &l) in logs.iter().enumerate() {
            c[(r, q)] = (-(e - l).powi(2) / (2.0 * sigma * sigma)).exp();
        }
    }
    if opts.scaled {
        scale_columns_by_sum(&mut c);
    }
    Ok(c)
}

/// HKS coefficients `exp(−t λ_i)` (k' × q).
fn hks_coefficients(basis: &Basis, modes: &[usize], opts: &HksOptions) -> Result<Mat<f64>> {
    if opts.n_times == 0 {
        return Err(SpectralError::Descriptor("HKS needs n_times ≥ 1".into()));
    }
    let lam: Vec<f64> = modes.iter().map(|&i| basis.eigenvalues[i]).collect();
    let ln10x4 = 4.0 * std::f64::consts::LN_10;
    let (t_min, t_max) = (ln10x4 / lam[lam.len() - 1], ln10x4 / lam[0]);
    let times: Vec<f64> = linspace(t_min.ln(), t_max.ln(), opts.n_times)
        .into_iter()
        .map(f64::exp)
        .collect();
    let mut c = Mat::<f64>::zeros(modes.len(), times.len());
    for (q, &t) in times.iter().enumerate() {
        for (r, &l) in lam.iter().enumerate() {
            c[(r, q)] = (-t * l).exp();
        }
    }
    if opts.scaled {
        scale_columns_by_sum(&mut c);
    }
    Ok(c)
}

fn scale_columns_by_sum(c: &mut Mat<f64>) {
    for q in 0..c.ncols() {
        let s: f64 = (0..c.nrows()).map(|r| c[(r, q)]).sum();
        if s > 0.0 {
            for r in 0..c.nrows() {
                c[(r, q)] /= s;
            }
        }
    }
}

/// `D = (Φ_kept ∘ Ψ) C` with `Ψ = Φ_kept` (plain) or `Ψ = φ(l)` broadcast (landmark `l`).
fn assemble(basis: &Basis, modes: &[usize], c: &Mat<f64>, landmark: Option<usize>) -> Mat<f64> {
    let n = basis.n();
    let mut p = Mat::<f64>::zeros(n, modes.len());
    for (r, &i) in modes.iter().enumerate() {
        let w = landmark.map(|l| basis.vectors[(l, i)]);
        for x in 0..n {
            let v = basis.vectors[(x, i)];
            p[(x, r)] = v * w.unwrap_or(v);
        }
    }
    let mut d = Mat::<f64>::zeros(n, c.ncols());
    matmul(
        d.as_mut(),
        Accum::Replace,
        p.as_ref(),
        c.as_ref(),
        1.0,
        Par::Seq,
    );
    d
}

/// Divides each column by its mass norm `(Σ_x s_x f(x)²)^{1/2}` (columns of zero norm are left).
pub fn normalize_columns(d: &mut Mat<f64>, mass: &[f64]) {
    for q in 0..d.ncols() {
        let nrm: f64 = (0..d.nrows())
            .map(|x| mass[x] * d[(x, q)] * d[(x, q)])
            .sum::<f64>()
            .sqrt();
        if nrm > 0.0 {
            for x in 0..d.nrows() {
                d[(x, q)] /= nrm;
            }
        }
    }
}

fn check_landmarks(basis: &Basis, landmarks: &[usize]) -> Result<()> {
    if let Some(&l) = landmarks.iter().find(|&&l| l >= basis.n()) {
        return Err(SpectralError::Descriptor(format!(
            "landmark {l} out of range for n = {}",
            basis.n()
        )));
    }
    Ok(())
}

fn with_landmarks(
    basis: &Basis,
    modes: &[usize],
    c: &Mat<f64>,
    landmarks: &[usize],
    normalize: bool,
) -> Mat<f64> {
    let q = c.ncols();
    let mut out = Mat::<f64>::zeros(basis.n(), q * landmarks.len());
    for (j, &l) in landmarks.iter().enumerate() {
        let d = assemble(basis, modes, c, Some(l));
        out.as_mut().subcols_mut(j * q, q).copy_from(d.as_ref());
    }
    if normalize {
        normalize_columns(&mut out, &basis.mass);
    }
    out
}

/// Wave kernel signature, n × ⌈n_energies / stride⌉.
///
/// # Errors
/// [`SpectralError::Descriptor`] for fewer than two non-zero eigenvalues or invalid options.
pub fn wks(basis: &Basis, opts: &WksOptions) -> Result<Mat<f64>> {
    let modes = nonzero_modes(basis, opts.max_pairs)?;
    let c = wks_coefficients(basis, &modes, opts)?;
    let mut d = assemble(basis, &modes, &c, None);
    if opts.normalize {
        normalize_columns(&mut d, &basis.mass);
    }
    Ok(d)
}

/// Landmark WKS: the wave kernel `Σ_i c_i(e) φ_i(x) φ_i(l)` for each landmark `l`, columns
/// ordered landmark-major (column `j·q + e` is landmark `j`, energy `e`), n × (p·q).
///
/// # Errors
/// As [`wks`], and for a landmark index ≥ n.
pub fn wks_landmarks(basis: &Basis, landmarks: &[usize], opts: &WksOptions) -> Result<Mat<f64>> {
    check_landmarks(basis, landmarks)?;
    let modes = nonzero_modes(basis, opts.max_pairs)?;
    let c = wks_coefficients(basis, &modes, opts)?;
    Ok(with_landmarks(basis, &modes, &c, landmarks, opts.normalize))
}

/// Heat kernel signature, n × n_times.
///
/// # Errors
/// [`SpectralError::Descriptor`] for fewer than two non-zero eigenvalues or `n_times = 0`.
pub fn hks(basis: &Basis, opts: &HksOptions) -> Result<Mat<f64>> {
    let modes = nonzero_modes(basis, None)?;
    let c = hks_coefficients(basis, &modes, opts)?;
    let mut d = assemble(basis, &modes, &c, None);
    if opts.normalize {
        normalize_columns(&mut d, &basis.mass);
    }
    Ok(d)
}

/// Landmark HKS: the heat kernel `Σ_i exp(−tλ_i) φ_i(x) φ_i(l)` per landmark and time, columns
/// landmark-major, n × (p·n_times).
///
/// # Errors
/// As [`hks`], and for a landmark index ≥ n.
pub fn hks_landmarks(basis: &Basis, landmarks: &[usize], opts: &HksOptions) -> Result<Mat<f64>> {
    check_landmarks(basis, landmarks)?;
    let modes = nonzero_modes(basis, None)?;
    let c = hks_coefficients(basis, &modes, opts)?;
    Ok(with_landmarks(basis, &modes, &c, landmarks, opts.normalize))
}
