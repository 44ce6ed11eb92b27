import numpy as np, scipy.sparse as sp, scipy.sparse.linalg as sla, sys
import robust_laplacian
import sys,numpy as np
def readoff(p):
    L=open(p).read().split(); i=1 if L[0]=='OFF' else 0
    nv,nf=int(L[i]),int(L[i+1]); i+=3
    V=np.array(L[i:i+3*nv],float).reshape(-1,3); i+=3*nv
    F=np.array(L[i:i+4*nf],int).reshape(-1,4)[:,1:]
    return V,F
def vnormals(V,F):
    n=np.cross(V[F[:,1]]-V[F[:,0]],V[F[:,2]]-V[F[:,0]])
    N=np.zeros_like(V)
    for k in range(3): np.add.at(N,F[:,k],n)
    return N/np.linalg.norm(N,axis=1,keepdims=True)
def basis(V,F,k):
    L,M=robust_laplacian.mesh_laplacian(V,F)
    w,Phi=sla.eigsh(L,k,M,sigma=-0.01)
    return w,Phi,M.diagonal()
def norm_mesh(V,F):
    a=0.5*np.linalg.norm(np.cross(V[F[:,1]]-V[F[:,0]],V[F[:,2]]-V[F[:,0]]),axis=1).sum()
    return (V-V.mean(0))/np.sqrt(a)
def closest_on_tri(y,a,b,c):
    # Ericson, any dimension; rows are independent problems; returns barycentric (u,v,w)
    ab=b-a; ac=c-a; ap=y-a
    dot=lambda x,z:(x*z).sum(1)
    d1=dot(ab,ap); d2=dot(ac,ap)
    bp=y-b; d3=dot(ab,bp); d4=dot(ac,bp)
    cp=y-c; d5=dot(ab,cp); d6=dot(ac,cp)
    n=len(y); W=np.zeros((n,3)); done=np.zeros(n,bool)
    def put(mask,w):
        nonlocal done
        m=mask&~done; W[m]=w[m] if w.ndim==2 else w; done|=m
    one=np.ones(n)
    put((d1<=0)&(d2<=0), np.array([1,0,0.]))
    put((d3>=0)&(d4<=d3), np.array([0,1,0.]))
    vc=d1*d4-d3*d2
    with np.errstate(divide='ignore',invalid='ignore'):
        v=d1/(d1-d3); put((vc<=0)&(d1>=0)&(d3<=0), np.c_[1-v,v,0*v])
        put((d6>=0)&(d5<=d6), np.array([0,0,1.]))
        vb=d5*d2-d1*d6
        w=d2/(d2-d6); put((vb<=0)&(d2>=0)&(d6<=0), np.c_[1-w,0*w,w])
        va=d3*d6-d5*d4
        w=(d4-d3)/((d4-d3)+(d5-d6)); put((va<=0)&((d4-d3)>=0)&((d5-d6)>=0), np.c_[0*w,1-w,w])
        den=1/(va+vb+vc); v=vb*den; w=vc*den
        put(np.ones(n,bool), np.c_[1-v-w,v,w])
    return W
def project(Y_emb, T_emb, F, vf_faces, m):
    # for each source i, candidate faces around m[i]; choose closest point
    n=len(Y_emb); best=np.full(n,np.inf); bf=np.zeros(n,int); bw=np.zeros((n,3))
    maxdeg=max(len(x) for x in vf_faces)
    for s in range(maxdeg):
        idx=np.array([i for i in range(n) if len(vf_faces[m[i]])>s])
        f=np.array([vf_faces[m[i]][s] for i in idx])
        a,b,c=T_emb[F[f,0]],T_emb[F[f,1]],T_emb[F[f,2]]
        W=closest_on_tri(Y_emb[idx],a,b,c)
        p=W[:,0:1]*a+W[:,1:2]*b+W[:,2:3]*c
        d=((p-Y_emb[idx])**2).sum(1)
        upd=d<best[idx]; ii=idx[upd]
        best[ii]=d[upd]; bf[ii]=f[upd]; bw[ii]=W[upd]
    return bf,bw

# ---- analysis of ZoomOut's error on a pair (RESULTS.md, "Where ZoomOut's error is") ----
# usage (peer environment of ../shared/peer/setup.sh, from the repository root):
#   python scripts/zoomout_error_analysis.py DATASET SRC TGT MAP.txt
# MAP.txt: our map (e.g. `spatialmaps match ... --method zoomout`'s map.txt). Euclidean error
# on the unit-area target, as a proxy of the geodesic one.
from scipy.spatial import cKDTree
D,a,b,mapfile=sys.argv[1:5]
DD='../shared/data/'+D
VA,FA=readoff(f'{DD}/off/{a}.off'); VB,FB=readoff(f'{DD}/off/{b}.off')
X=norm_mesh(VA,FA); Y=norm_mesh(VB,FB)
A=np.loadtxt(f'{DD}/corres/{a}.vts',int)-1; B=np.loadtxt(f'{DD}/corres/{b}.vts',int)-1
m=np.loadtxt(mapfile,int)
k=100
_,Ps,Ms=basis(X,FA,k); _,Pt,Mt=basis(Y,FB,k)
err=lambda P: np.linalg.norm(P[A]-Y[B],axis=1).mean()
e=np.linalg.norm(Y[m[A]]-Y[B],axis=1)
el=np.linalg.norm(Y[FB[:,0]]-Y[FB[:,1]],axis=1).mean()
s=np.sort(e)[::-1]
print('map error',round(err(Y[m]),4),'median',round(np.median(e),4),'mean edge',round(el,4),'share of the worst 10 %',round(s[:len(s)//10].sum()/s.sum(),3))
C=np.linalg.lstsq(Ps[A],Pt[B],rcond=None)[0]
_,mm=cKDTree(Pt).query(Ps@C)
print('nearest neighbours from the functional map fitted to the truth, k=100:',round(err(Y[mm]),4))
vf=[[] for _ in range(len(Y))]
for f,(i,j,l) in enumerate(FB): vf[i].append(f); vf[j].append(f); vf[l].append(f)
C=Ps.T@(Ms[:,None]*Pt[m]); E=Ps@C
_,mm=cKDTree(Pt).query(E)
f,w=project(E,Pt,FB,vf,mm)
P=(w[:,:,None]*Y[FB[f]]).sum(1)
print('one ZoomOut step at k=100: vertex',round(err(Y[mm]),4),'projected onto the triangles in the embedding',round(err(P),4))
C12=Ps.T@(Ms[:,None]*Pt[m]); _,m21=cKDTree(Ps).query(Pt@C12.T); mb=m
for it in range(9):
    C21=Pt.T@(Mt[:,None]*Ps[m21])
    _,mb=cKDTree(np.c_[Pt,Pt@C21]).query(np.c_[Ps@C12,Ps])
    _,m21=cKDTree(np.c_[Ps,Ps@C12]).query(np.c_[Pt@C21,Pt])
    C12=Ps.T@(Ms[:,None]*Pt[mb])
print('bijective ZoomOut, 9 iterations at k=100:',round(err(Y[mb]),4))
