//! The planar geometry of the fast-marching updates: the local frame of a triangle, the
//! plane-wave solve of the first-order update, the causality cone, and the Kimmel–Sethian
//! unfolding of obtuse angles.

use std::f64::consts::PI;

use meshio::{TriMesh, vec3};

/// Angles whose sine is below this (relative) are treated as degenerate: only edge updates.
pub(super) const DEGENERATE_SINE: f64 = 1e-12;

#[inline]
pub(super) fn cross2(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}
#[inline]
pub(super) fn dot2(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}
#[inline]
pub(super) fn norm2(a: [f64; 2]) -> f64 {
    dot2(a, a).sqrt()
}

/// The point `r` with `|r − p| = dp` and `|r − q| = dq` on the side of the line `pq` opposite
/// to `away`. `None` when the circles do not meet (beyond a relative rounding slack) or `p = q`.
#[inline]
pub(crate) fn third_point(
    p: [f64; 2],
    q: [f64; 2],
    dp: f64,
    dq: f64,
    away: [f64; 2],
) -> Option<[f64; 2]> {
    let e = [q[0] - p[0], q[1] - p[1]];
    let d = norm2(e);
    if d.is_nan() || d <= 0.0 {
        return None;
    }
    let x = (dp * dp - dq * dq + d * d) / (2.0 * d);
    let mut y2 = dp * dp - x * x;
    if y2 < 0.0 {
        if y2 < -1e-12 * (dp * dp + d * d) {
            return None;
        }
        y2 = 0.0;
    }
    let y = y2.sqrt();
    let ex = [e[0] / d, e[1] / d];
    let mut n = [-ex[1], ex[0]];
    let to_away = [away[0] - p[0], away[1] - p[1]];
    if dot2(n, to_away) > 0.0 {
        n = [-n[0], -n[1]];
    }
    Some([p[0] + x * ex[0] + y * n[0], p[1] + x * ex[1] + y * n[1]])
}

/// Whether `s` lies in the closed angle spanned by `p` and `q` (seen from the origin), the
/// angle being less than π.
#[inline]
pub(super) fn in_cone(p: [f64; 2], q: [f64; 2], s: [f64; 2]) -> bool {
    let orient = cross2(p, q);
    if orient == 0.0 {
        return false;
    }
    cross2(p, s) * orient >= 0.0 && cross2(s, q) * orient >= 0.0
}

/// Point-source triangle update for the target at the origin; `None` when the characteristic
/// does not cross the segment `pq`.
#[inline]
pub(crate) fn solve_point_source(p: [f64; 2], q: [f64; 2], tp: f64, tq: f64) -> Option<f64> {
    let s = third_point(p, q, tp, tq, [0.0, 0.0])?;
    if !in_cone(p, q, s) {
        return None;
    }
    Some(norm2(s))
}

/// Plane-wave triangle update (Kimmel & Sethian 1998) for the target at the origin.
#[inline]
pub(super) fn solve_plane_wave(p: [f64; 2], q: [f64; 2], tp: f64, tq: f64) -> Option<f64> {
    let det = cross2(p, q);
    if det.abs() <= DEGENERATE_SINE * norm2(p) * norm2(q) {
        return None;
    }
    // rows of M are p and q; M⁻¹ = [[q.y, −p.y], [−q.x, p.x]] / det
    let inv = |r0: f64, r1: f64| {
        [
            (q[1] * r0 - p[1] * r1) / det,
            (-q[0] * r0 + p[0] * r1) / det,
        ]
    };
    let u = inv(tp, tq);
    let w = inv(1.0, 1.0);
    let a = dot2(w, w);
    let b = dot2(u, w);
    let c = dot2(u, u) - 1.0;
    let disc = b * b - a * c;
    if disc < 0.0 {
        return None;
    }
    let t = (b + disc.sqrt()) / a;
    if t < tp.max(tq) {
        return None;
    }
    // the characteristic arrives from −∇T, which must point into the angle at the target
    let back = [t * w[0] - u[0], t * w[1] - u[1]];
    if !in_cone(p, q, back) {
        return None;
    }
    Some(t)
}

/// Local 2D coordinates of the corners of a triangle with `c` at the origin and `a` on the +x
/// axis, `b` in the upper half plane. `None` when degenerate.
pub(super) fn local_frame(
    pc: [f64; 3],
    pa: [f64; 3],
    pb: [f64; 3],
) -> Option<([f64; 2], [f64; 2], f64)> {
    let ea = vec3::sub(pa, pc);
    let eb = vec3::sub(pb, pc);
    let la = vec3::norm(ea);
    let lb = vec3::norm(eb);
    if !(la > 0.0 && lb > 0.0) {
        return None;
    }
    let cos = vec3::dot(ea, eb) / (la * lb);
    let sin = vec3::norm(vec3::cross(ea, eb)) / (la * lb);
    if sin.is_nan() || sin <= DEGENERATE_SINE {
        return None;
    }
    let theta = sin.atan2(cos);
    Some(([la, 0.0], [lb * theta.cos(), lb * theta.sin()], theta))
}

/// Kimmel–Sethian unfolding of the obtuse angle at `c` in face `f0 = (c, a, b)`: unfolds the
/// triangles across `ab`, and onwards, into the plane of `f0` until a vertex `u` falls in the
/// sub-cone where both angles `∠(a, c, u)` and `∠(u, c, b)` are at most 90°. Returns `u` and its
/// unfolded position (local frame of `c`), or `None` when a boundary, non-manifold edge or
/// degenerate triangle is met or `max_steps` triangles do not suffice.
pub(super) fn unfold_obtuse(
    mesh: &TriMesh,
    f0: u32,
    c: u32,
    a: u32,
    b: u32,
    pa: [f64; 2],
    pb: [f64; 2],
    theta: f64,
    max_steps: usize,
) -> Option<(u32, [f64; 2])> {
    let topo = mesh.topology();
    let faces = mesh.faces();
    // unit bisector of the angle and half-width of the admissible sub-cone around it
    let ua = [pa[0] / norm2(pa), pa[1] / norm2(pa)];
    let ub = [pb[0] / norm2(pb), pb[1] / norm2(pb)];
    let m = [ua[0] + ub[0], ua[1] + ub[1]];
    let half = (PI - theta) / 2.0;
    let (mut p, mut q, mut pp, mut pq) = (a, b, pa, pb);
    let mut f = f0;
    let mut prev = [0.0, 0.0]; // third vertex of the current face, in the plane
    for _ in 0..max_steps {
        let e = topo.edge_index(p, q)?;
        let fs = topo.edge_faces(e);
        if fs.len() != 2 {
            return None;
        }
        let g = if fs[0] == f { fs[1] } else { fs[0] };
        let tg = faces[g as usize];
        let mut others = tg.iter().copied().filter(|&x| x != p && x != q);
        let r = others.next()?;
        if others.next().is_some() || r == c {
            return None;
        }
        let lp = mesh.edge_length(r, p);
        let lq = mesh.edge_length(r, q);
        let pr = third_point(pp, pq, lp, lq, prev)?;
        let psi = cross2(m, pr).atan2(dot2(m, pr));
        if psi.abs() <= half {
            return Some((r, pr));
        }
        if psi < 0.0 {
            // r is on a's side: the sub-cone leaves the triangle through (r, q)
            prev = pp;
            p = r;
            pp = pr;
        } else {
            prev = pq;
            q = r;
            pq = pr;
        }
        f = g;
    }
    None
}
