"""Geodesic distortion of vertex maps between two meshes (a diagnostic: is the ground truth the
most distance-preserving map?).

Usage (the peer venv of ../shared/peer/setup.sh, which has numpy, scipy and potpourri3d):
    PY scripts/map_distortion.py SRC.off TGT.off MAP[,MAP...] [N]

Each MAP is a 0-based vertex list (line i = target vertex of source vertex i, as `match` writes
map.txt) or `vts:A.vts:B.vts` (1-based ground-truth templates; each source vertex takes the
truth of its nearest template vertex). Both meshes are scaled to unit area; N (default 150)
farthest points of the source; heat-method geodesics (potpourri3d). Prints per map the mean,
median and 90th percentile of |d_src(i, j) - d_tgt(T i, T j)| over the sample pairs, divided by
the mean source distance.
"""
import sys, numpy as np, potpourri3d as pp3d
def off(p):
    L=open(p).read().split(); nv,nf=int(L[1]),int(L[2])
    v=np.array(L[4:4+3*nv],float).reshape(nv,3); f=np.array(L[4+3*nv:4+3*nv+4*nf],int).reshape(nf,4)[:,1:]
    return v,f
def area(v,f): return 0.5*np.linalg.norm(np.cross(v[f[:,1]]-v[f[:,0]],v[f[:,2]]-v[f[:,0]]),axis=1).sum()
vs,fs=off(sys.argv[1]); vt,ft=off(sys.argv[2])
vs/=np.sqrt(area(vs,fs)); vt/=np.sqrt(area(vt,ft))
def fps(v,n,seed=0):
    idx=[seed]; d=np.linalg.norm(v-v[seed],axis=1)
    for _ in range(n-1):
        i=int(d.argmax()); idx.append(i); d=np.minimum(d,np.linalg.norm(v-v[i],axis=1))
    return np.array(idx)
n=int(sys.argv[4]) if len(sys.argv)>4 else 150
S=fps(vs,n); solver_s=pp3d.MeshHeatMethodDistanceSolver(vs,fs); solver_t=pp3d.MeshHeatMethodDistanceSolver(vt,ft)
Ds=np.array([solver_s.compute_distance(i)[S] for i in S])
cache={}
def dt_rows(idx):
    out=[]
    for i in idx:
        if i not in cache: cache[i]=solver_t.compute_distance(int(i))
        out.append(cache[i])
    return np.array(out)
for m in sys.argv[3].split(','):
    if m.startswith('vts:'):
        _,a,b=m.split(':'); A=np.loadtxt(a,int)-1; B=np.loadtxt(b,int)-1
        T=np.zeros(len(vs),int)
        # nearest gt sample per source vertex
        from scipy.spatial import cKDTree
        k=cKDTree(vs[A]).query(vs)[1]; T=B[k]
    else:
        T=np.loadtxt(m,int)
    TS=T[S]; Dt=dt_rows(TS)[:,TS]
    iu=np.triu_indices(n,1)
    e=np.abs(Ds-Dt)[iu]
    print('%-40s distortion %.4f  median %.4f  p90 %.4f'%(m[-40:], e.mean()/Ds[iu].mean(), np.median(e)/Ds[iu].mean(), np.percentile(e,90)/Ds[iu].mean()))
