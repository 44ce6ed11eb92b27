"""How well two shapes' WKS descriptors agree under a pair's ZoomOut map, for a few pairs.

For each pair: both meshes scaled to unit area, `spatialmaps.match(method="zoomout")` (the
default search and ZoomOut), the WKS of the pipeline (`stride=2`: 50 columns, unit mass
norm), and the ratio of the mean squared descriptor distance between each source vertex and
its image to that between each source vertex and a random target vertex (seed 0). Small:
the descriptors agree along the map (one body in two poses); large: they do not (different
bodies). Measured for docs/RESULTS.md, "The descriptor guide on SHREC'19".

Usage (from the repository root, ../shared beside it, the Python package installed):
    python scripts/descriptor_agreement.py
"""
import numpy as np
import spatialmaps as sm

D = "../shared/data"
PAIRS = [("SHREC19", "19", "44"), ("SHREC19", "44", "4"), ("SHREC19", "44", "2"),
         ("SHREC19", "19", "4"), ("SHREC19", "14", "2"),
         ("TOSCA_r", "cat0", "cat2"), ("TOSCA_r", "dog0", "dog2"),
         ("TOSCA_r", "michael3", "michael9"),
         ("FAUST_r", "tr_reg_001", "tr_reg_021"), ("FAUST_r", "tr_reg_009", "tr_reg_039")]


def area(v, f):
    a = v[f[:, 1]] - v[f[:, 0]]
    b = v[f[:, 2]] - v[f[:, 0]]
    return 0.5 * np.linalg.norm(np.cross(a, b), axis=1).sum()


def main():
    rng = np.random.default_rng(0)
    for ds, a, b in PAIRS:
        va, fa = sm.read_mesh(f"{D}/{ds}/off/{a}.off")
        vb, fb = sm.read_mesh(f"{D}/{ds}/off/{b}.off")
        va = va / np.sqrt(area(va, fa))
        vb = vb / np.sqrt(area(vb, fb))
        t = np.asarray(sm.match(va, fa, vb, fb, method="zoomout", threads=2).vertex_map)
        da = sm.wks(va, fa, stride=2, threads=2)
        db = sm.wks(vb, fb, stride=2, threads=2)
        matched = ((da - db[t]) ** 2).sum(1).mean()
        random = ((da - db[rng.integers(0, len(vb), len(va))]) ** 2).sum(1).mean()
        print(f"{ds} {a} {b} {len(va)} {len(vb)} matched/random {matched / random:.3f}",
              flush=True)


if __name__ == "__main__":
    main()
