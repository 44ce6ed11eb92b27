//! Synthetic meshes with known geometry, for tests, fixtures and demos (no downloaded data needed).

use std::collections::HashMap;

use crate::mesh::{TriMesh, vec3};

/// Unit sphere by `subdivisions` rounds of 4-to-1 subdivision of an icosahedron, vertices
/// projected to the sphere. `10·4^s + 2` vertices, `20·4^s` faces, outward orientation.
pub fn icosphere(subdivisions: u32) -> TriMesh {
    let t = (1.0 + 5f64.sqrt()) / 2.0;
    let mut pos: Vec<[f64; 3]> = [
        [-1.0, t, 0.0],
        [1.0, t, 0.0],
        [-1.0, -t, 0.0],
        [1.0, -t, 0.0],
        [0.0, -1.0, t],
        [0.0, 1.0, t],
        [0.0, -1.0, -t],
        [0.0, 1.0, -t],
        [t, 0.0, -1.0],
        [t, 0.0, 1.0],
        [-t, 0.0, -1.0],
        [-t, 0.0, 1.0],
    ]
    .iter()
    .map(|&p| vec3::scale(p, 1.0 / vec3::norm(p)))
    .collect();
    let mut faces: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..subdivisions {
        let mut mid: HashMap<(u32, u32), u32> = HashMap::new();
        let mut midpoint = |a: u32, b: u32, pos: &mut Vec<[f64; 3]>| -> u32 {
            let key = (a.min(b), a.max(b));
            *mid.entry(key).or_insert_with(|| {
                let m = vec3::add(pos[a as usize], pos[b as usize]);
                pos.push(vec3::scale(m, 1.0 / vec3::norm(m)));
                (pos.len() - 1) as u32
            })
        };
        let mut next = Vec::with_capacity(faces.len() * 4);
        for &[a, b, c] in &faces {
            let ab = midpoint(a, b, &mut pos);
            let bc = midpoint(b, c, &mut pos);
            let ca = midpoint(c, a, &mut pos);
            next.extend_from_slice(&[[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        faces = next;
    }
    TriMesh::new(pos, faces).expect("icosphere is valid by construction")
}

/// Torus with major radius `major`, minor radius `minor`, `nu` samples around the axis and `nv`
/// around the tube (`nu·nv` vertices, `2·nu·nv` faces, closed, outward orientation).
/// Requires `nu, nv ≥ 3` and `0 < minor < major` (programmer error otherwise: panics).
pub fn torus(major: f64, minor: f64, nu: usize, nv: usize) -> TriMesh {
    assert!(nu >= 3 && nv >= 3 && minor > 0.0 && minor < major);
    let mut pos = Vec::with_capacity(nu * nv);
    for i in 0..nu {
        let u = std::f64::consts::TAU * i as f64 / nu as f64;
        for j in 0..nv {
            let v = std::f64::consts::TAU * j as f64 / nv as f64;
            let r = major + minor * v.cos();
            pos.push([r * u.cos(), r * u.sin(), minor * v.sin()]);
        }
    }
    let id = |i: usize, j: usize| ((i % nu) * nv + (j % nv)) as u32;
    let mut faces = Vec::with_capacity(2 * nu * nv);
    for i in 0..nu {
        for j in 0..nv {
            faces.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            faces.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    TriMesh::new(pos, faces).expect("torus is valid by construction")
}

/// Flat square `[0, size]²` in the plane z = 0, split into `nx × ny` cells of two triangles
/// (`(nx+1)(ny+1)` vertices), normals along +z. Requires `nx, ny ≥ 1`.
pub fn grid(nx: usize, ny: usize, size: f64) -> TriMesh {
    assert!(nx >= 1 && ny >= 1);
    let mut pos = Vec::with_capacity((nx + 1) * (ny + 1));
    for j in 0..=ny {
        for i in 0..=nx {
            pos.push([
                size * i as f64 / nx as f64,
                size * j as f64 / ny as f64,
                0.0,
            ]);
        }
    }
    let id = |i: usize, j: usize| (j * (nx + 1) + i) as u32;
    let mut faces = Vec::with_capacity(2 * nx * ny);
    for j in 0..ny {
        for i in 0..nx {
            // alternate the diagonal so the patch has no preferred direction
            if (i + j) % 2 == 0 {
                faces.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
                faces.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
            } else {
                faces.push([id(i, j), id(i + 1, j), id(i, j + 1)]);
                faces.push([id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)]);
            }
        }
    }
    TriMesh::new(pos, faces).expect("grid is valid by construction")
}

/// The disjoint union of several meshes (vertex and face indices of later meshes shifted).
pub fn disjoint_union(meshes: &[&TriMesh]) -> TriMesh {
    let mut pos = Vec::new();
    let mut faces = Vec::new();
    for m in meshes {
        let off = pos.len() as u32;
        pos.extend_from_slice(m.positions());
        faces.extend(
            m.faces()
                .iter()
                .map(|t| [t[0] + off, t[1] + off, t[2] + off]),
        );
    }
    TriMesh::new(pos, faces).expect("union of valid meshes is valid")
}

/// A rotation matrix from a seed (deterministic, uniform enough for resampling purposes).
fn seeded_rotation(seed: u64) -> [[f64; 3]; 3] {
    // splitmix64 → three angles
    let mut s = seed.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut next = || {
        s = s.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = s;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    };
    let (a, b, c) = (
        std::f64::consts::TAU * next(),
        std::f64::consts::TAU * next(),
        std::f64::consts::TAU * next(),
    );
    let rz = |t: f64| {
        [
            [t.cos(), -t.sin(), 0.0],
            [t.sin(), t.cos(), 0.0],
            [0.0, 0.0, 1.0],
        ]
    };
    let rx = |t: f64| {
        [
            [1.0, 0.0, 0.0],
            [0.0, t.cos(), -t.sin()],
            [0.0, t.sin(), t.cos()],
        ]
    };
    let mul = |p: [[f64; 3]; 3], q: [[f64; 3]; 3]| {
        let mut r = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                r[i][j] = (0..3).map(|k| p[i][k] * q[k][j]).sum();
            }
        }
        r
    };
    mul(rz(a), mul(rx(b), rz(c)))
}

fn rotate(m: &[[f64; 3]; 3], p: [f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|i| m[i][0] * p[0] + m[i][1] * p[1] + m[i][2] * p[2])
}

/// Rotation of `p` about the unit `axis` through the origin by `angle` (Rodrigues).
fn rotate_about(p: [f64; 3], axis: [f64; 3], angle: f64) -> [f64; 3] {
    let (s, c) = angle.sin_cos();
    let k = axis;
    let kxp = vec3::cross(k, p);
    let kdp = vec3::dot(k, p);
    [0, 1, 2].map(|i| p[i] * c + kxp[i] * s + k[i] * kdp * (1.0 - c))
}

/// A synthetic "creature": a sphere with six limbs (two arms, two legs, a head, a nose), given as a
/// map from the unit sphere, so that two poses of it are in **exact** correspondence through
/// the sphere parameter.
#[derive(Clone, Debug)]
pub struct Creature {
    /// Bend angle of each limb (radians) about its joint; 0 = rest pose. Limbs: right arm,
    /// left arm, right leg, left leg, head, nose (all of different lengths, so the shape has no
    /// intrinsic symmetry).
    pub bend: [f64; 6],
}

const LIMBS: [[f64; 3]; 6] = [
    [1.0, 0.0, 0.25],   // right arm
    [-1.0, 0.1, 0.3],   // left arm (shorter, see LIMB_LENGTH: no mirror symmetry)
    [0.35, 0.0, -1.0],  // right leg
    [-0.35, 0.1, -1.0], // left leg
    [0.0, 0.0, 1.0],    // head
    [0.0, 1.0, 0.6],    // a "nose" in front: no front-back symmetry either
];
const LIMB_LENGTH: [f64; 6] = [1.3, 0.95, 1.5, 1.2, 0.5, 0.35];
const LIMB_WIDTH: f64 = 0.55; // angular half-width of a limb at its base, radians

impl Creature {
    /// The surface point of parameter `u` (a unit vector).
    pub fn point(&self, u: [f64; 3]) -> [f64; 3] {
        let mut p = u;
        for k in 0..LIMBS.len() {
            let d = vec3::scale(LIMBS[k], 1.0 / vec3::norm(LIMBS[k]));
            let ang = vec3::dot(u, d).clamp(-1.0, 1.0).acos();
            if ang >= LIMB_WIDTH {
                continue;
            }
            // a rounded limb: radial extension with a smooth (C¹) profile
            let t = 1.0 - ang / LIMB_WIDTH;
            let h = LIMB_LENGTH[k] * t * t * (3.0 - 2.0 * t);
            p = vec3::add(p, vec3::scale(u, h));
            // bend the part beyond the joint (at radius 1.15) about an axis ⟂ to the limb
            if self.bend[k] != 0.0 {
                let r = vec3::dot(p, d);
                let w = ((r - 1.15) / (LIMB_LENGTH[k] + 0.2)).clamp(0.0, 1.0);
                if w > 0.0 {
                    let axis = vec3::cross(d, [0.0, 1.0, 0.0]);
                    let axis = if vec3::norm(axis) < 1e-9 {
                        [1.0, 0.0, 0.0]
                    } else {
                        axis
                    };
                    let axis = vec3::scale(axis, 1.0 / vec3::norm(axis));
                    let joint = vec3::scale(d, 1.15);
                    let q = rotate_about(vec3::sub(p, joint), axis, self.bend[k] * w);
                    p = vec3::add(joint, q);
                }
            }
        }
        p
    }

    /// A mesh of the creature sampled by an icosphere with `subdivisions` rounds, rotated by a
    /// seeded rotation (different seeds give independent samplings of the same surface), and
    /// the sphere parameters of its vertices.
    pub fn mesh(&self, subdivisions: u32, seed: u64) -> (TriMesh, TriMesh) {
        let rot = seeded_rotation(seed);
        let s = icosphere(subdivisions);
        let params = s
            .map_positions(|p| rotate(&rot, p))
            .expect("rotation keeps coordinates finite");
        let shape = params
            .map_positions(|u| self.point(u))
            .expect("the creature map is finite");
        (shape, params)
    }
}

/// The demo pair: the creature in a rest pose and in a bent pose, sampled independently
/// (different rotations of the sampling sphere), with the exact correspondence: for each source
/// vertex, the target surface point with the same sphere parameter (found on the target's
/// parameter mesh, the chart being exact up to the piecewise-linear interpolation of a face).
pub fn demo_pair(subdivisions: u32) -> (TriMesh, TriMesh, crate::Correspondence) {
    let rest = Creature { bend: [0.0; 6] };
    let posed = Creature {
        bend: [1.2, -1.0, 0.8, -0.7, 0.5, 0.0],
    };
    let (src, src_params) = rest.mesh(subdivisions, 1);
    let (tgt, tgt_params) = posed.mesh(subdivisions, 2);
    let loc = crate::SurfaceLocator::new(&tgt_params);
    let target = src_params
        .positions()
        .iter()
        .map(|&u| loc.closest(u).expect("the sphere has faces").0)
        .collect();
    let corr = crate::Correspondence {
        source: (0..src.n_vertices() as u32)
            .map(crate::SurfacePoint::Vertex)
            .collect(),
        target,
    };
    (src, tgt, corr)
}
