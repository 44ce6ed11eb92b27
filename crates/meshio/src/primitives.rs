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
