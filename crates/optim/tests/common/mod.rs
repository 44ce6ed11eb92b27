//! Shared test helpers: deterministic random problems on random patterns.
#![allow(dead_code)]

use optim::SparsePattern;

/// splitmix64: deterministic uniform numbers in [0, 1).
pub struct Rng(pub u64);
impl Rng {
    pub fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
    pub fn below(&mut self, n: usize) -> usize {
        ((self.next() * n as f64) as usize).min(n - 1)
    }
}

/// A random m × n pattern with every row and column non-empty, density about `density`.
pub fn random_pattern(rng: &mut Rng, m: usize, n: usize, density: f64) -> SparsePattern {
    let mut e = Vec::new();
    for j in 0..n {
        for i in 0..m {
            if rng.next() < density {
                e.push((i, j));
            }
        }
        e.push((rng.below(m), j));
    }
    for i in 0..m {
        e.push((i, rng.below(n)));
    }
    SparsePattern::from_entries(m, n, &e).unwrap()
}

/// A feasible transport problem on `p`: a random positive flow F on the pattern, total 1, with
/// `s_m` = its row sums and `s_n` its column sums; `U_ij = F_ij / (s_m[i] s_n[j])` is then a
/// strictly positive feasible coupling (returned as the fourth value).
pub fn feasible_areas(rng: &mut Rng, p: &SparsePattern) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let f: Vec<f64> = (0..p.nnz()).map(|_| rng.range(0.2, 1.0)).collect();
    let tot: f64 = f.iter().sum();
    let f: Vec<f64> = f.iter().map(|x| x / tot).collect();
    let mut s_m = vec![0.0; p.nrows()];
    let mut s_n = vec![0.0; p.ncols()];
    for j in 0..p.ncols() {
        for q in p.col_range(j) {
            s_m[p.row_idx()[q] as usize] += f[q];
            s_n[j] += f[q];
        }
    }
    let mut u = vec![0.0; p.nnz()];
    for j in 0..p.ncols() {
        for q in p.col_range(j) {
            u[q] = f[q] / (s_m[p.row_idx()[q] as usize] * s_n[j]);
        }
    }
    (s_n, s_m, u)
}

/// Random values of magnitude `scale`, about a third of them negative.
pub fn random_values(rng: &mut Rng, nnz: usize, scale: f64) -> Vec<f64> {
    (0..nnz).map(|_| scale * rng.range(-0.5, 1.0)).collect()
}

pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

pub fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).fold(0.0, |m, (x, y)| m.max((x - y).abs()))
}

pub fn max_abs(a: &[f64]) -> f64 {
    a.iter().fold(0.0, |m, x| m.max(x.abs()))
}
