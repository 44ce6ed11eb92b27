//! How well two shapes' descriptors agree under a point map: the measure that decides whether
//! the descriptors may guide a map's point-map searches ([`crate::DescriptorGuide`]).

use faer::MatRef;

use crate::{FmapError, Result};

/// The **descriptor disagreement** of the point map `map` (source vertex `i` → target vertex
/// `map[i]`): the mass-weighted mean squared distance between each source vertex's descriptor
/// row and that of its image,
///
/// `matched = Σᵢ mᵢ ‖d_s(i) − d_t(map[i])‖² / Σᵢ mᵢ`,
///
/// over the same mean for independent random vertices (source by `src_mass`, target by
/// `tgt_mass`), computed in closed form,
///
/// `random = E‖d_s‖² + E‖d_t‖² − 2 E[d_s]·E[d_t]`.
///
/// Dimensionless, ≥ 0: about 0 when the descriptors agree along the map (one body in two
/// poses, a right map), about 1 when the map tells nothing about them (a map no better than
/// chance, or descriptors of bodies that do not correspond). Measured (docs/RESULTS.md, "An
/// adaptive descriptor guide"): 0.02–0.06 on pairs of one body where the guide helps, 0.1 and
/// above on SHREC'19 pairs of different bodies where it hurts.
///
/// `src_desc` is n × q, `tgt_desc` m × q (rows are vertices), the masses the lumped vertex
/// areas (any positive weights). O((n + m) q).
///
/// # Errors
/// [`FmapError::InvalidArgument`] when the shapes' descriptor columns differ in number,
/// a mass vector or `map` does not match its shape, `map` names a target vertex out of range,
/// a mass is negative or non-finite or a shape's total mass is not positive, or the random
/// mean is not positive (every descriptor row the same on both shapes: agreement is then
/// undefined).
pub fn descriptor_disagreement(
    src_desc: MatRef<'_, f64>,
    src_mass: &[f64],
    tgt_desc: MatRef<'_, f64>,
    tgt_mass: &[f64],
    map: &[u32],
) -> Result<f64> {
    let (n, q) = (src_desc.nrows(), src_desc.ncols());
    let m = tgt_desc.nrows();
    let bad = |s: String| Err(FmapError::InvalidArgument(s));
    if tgt_desc.ncols() != q {
        return bad(format!(
            "descriptor agreement: {q} source descriptor columns against {} target ones",
            tgt_desc.ncols()
        ));
    }
    if src_mass.len() != n || tgt_mass.len() != m || map.len() != n {
        return bad(format!(
            "descriptor agreement: {n} source rows, {} source masses, {} map entries; {m} \
             target rows, {} target masses",
            src_mass.len(),
            map.len(),
            tgt_mass.len()
        ));
    }
    if let Some(i) = map.iter().position(|&j| j as usize >= m) {
        return bad(format!(
            "descriptor agreement: source vertex {i} maps to target vertex {}, of {m}",
            map[i]
        ));
    }
    let total = |w: &[f64], which: &str| -> Result<f64> {
        if let Some(i) = w.iter().position(|x| !x.is_finite() || *x < 0.0) {
            return bad(format!(
                "descriptor agreement: {which} vertex {i} has mass {}",
                w[i]
            ));
        }
        let s: f64 = w.iter().sum();
        if s > 0.0 {
            Ok(s)
        } else {
            bad(format!(
                "descriptor agreement: the {which} mass sums to {s}"
            ))
        }
    };
    let (ms, mt) = (total(src_mass, "source")?, total(tgt_mass, "target")?);
    // per shape: the mass-weighted mean row and mean squared row norm
    let moments = |d: MatRef<'_, f64>, w: &[f64], total: f64| {
        let mut mean = vec![0.0; q];
        let mut sq = 0.0;
        for (c, mc) in mean.iter_mut().enumerate() {
            let col = d.col(c);
            for (i, &wi) in w.iter().enumerate() {
                let x = col[i];
                *mc += wi * x;
                sq += wi * x * x;
            }
            *mc /= total;
        }
        (mean, sq / total)
    };
    let (mean_s, sq_s) = moments(src_desc, src_mass, ms);
    let (mean_t, sq_t) = moments(tgt_desc, tgt_mass, mt);
    let cross: f64 = mean_s.iter().zip(&mean_t).map(|(a, b)| a * b).sum();
    let random = sq_s + sq_t - 2.0 * cross;
    let mut matched = 0.0;
    for c in 0..q {
        let (cs, ct) = (src_desc.col(c), tgt_desc.col(c));
        for (i, (&wi, &j)) in src_mass.iter().zip(map).enumerate() {
            let d = cs[i] - ct[j as usize];
            matched += wi * d * d;
        }
    }
    matched /= ms;
    // the closed form can cancel to a tiny negative value for identical constant rows
    if random.is_nan() || random <= f64::EPSILON * (sq_s + sq_t) {
        return bad(format!(
            "descriptor agreement: the descriptors do not vary (random mean {random:e})"
        ));
    }
    Ok(matched / random)
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::Mat;

    fn desc(n: usize, q: usize, seed: u64) -> Mat<f64> {
        let mut s = seed;
        Mat::from_fn(n, q, |_, _| {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64
        })
    }

    #[test]
    fn identity_map_on_equal_descriptors_is_zero() {
        let d = desc(40, 5, 1);
        let w: Vec<f64> = (0..40).map(|i| 1.0 + (i % 3) as f64).collect();
        let map: Vec<u32> = (0..40).collect();
        let r = descriptor_disagreement(d.as_ref(), &w, d.as_ref(), &w, &map).unwrap();
        assert_eq!(r, 0.0);
    }

    #[test]
    fn random_mean_equals_the_mean_over_all_pairs() {
        // the average of the matched mean over every constant-free "map" that sends each
        // source vertex to each target vertex with the target's mass is the random mean:
        // check the closed form against the double sum
        let (n, m, q) = (13, 17, 4);
        let (ds, dt) = (desc(n, q, 2), desc(m, q, 3));
        let ws: Vec<f64> = (0..n).map(|i| 0.5 + i as f64).collect();
        let wt: Vec<f64> = (0..m).map(|j| 2.0 - j as f64 / m as f64).collect();
        let (ms, mt): (f64, f64) = (ws.iter().sum(), wt.iter().sum());
        let mut double = 0.0;
        for i in 0..n {
            for j in 0..m {
                let d2: f64 = (0..q).map(|c| (ds[(i, c)] - dt[(j, c)]).powi(2)).sum();
                double += ws[i] * wt[j] * d2;
            }
        }
        double /= ms * mt;
        // a map sending every source vertex to target j: its matched mean, averaged over j
        // with the target masses, is the double sum
        let mut avg = 0.0;
        for j in 0..m {
            let map = vec![j as u32; n];
            let r = descriptor_disagreement(ds.as_ref(), &ws, dt.as_ref(), &wt, &map).unwrap();
            avg += wt[j] / mt * r;
        }
        assert!((avg - 1.0).abs() < 1e-12, "{avg}");
        assert!(double > 0.0);
    }

    #[test]
    fn bad_inputs_are_typed_errors() {
        let d = desc(10, 3, 4);
        let w = vec![1.0; 10];
        let map: Vec<u32> = (0..10).collect();
        let other = desc(10, 2, 5);
        assert!(descriptor_disagreement(d.as_ref(), &w, other.as_ref(), &w, &map).is_err());
        assert!(descriptor_disagreement(d.as_ref(), &w[..9], d.as_ref(), &w, &map).is_err());
        let mut far = map.clone();
        far[3] = 10;
        assert!(descriptor_disagreement(d.as_ref(), &w, d.as_ref(), &w, &far).is_err());
        let mut neg = w.clone();
        neg[2] = -1.0;
        assert!(descriptor_disagreement(d.as_ref(), &neg, d.as_ref(), &w, &map).is_err());
        assert!(descriptor_disagreement(d.as_ref(), &[0.0; 10], d.as_ref(), &w, &map).is_err());
        let flat = Mat::from_fn(10, 3, |_, c| c as f64);
        assert!(descriptor_disagreement(flat.as_ref(), &w, flat.as_ref(), &w, &map).is_err());
    }
}
