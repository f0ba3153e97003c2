#!/usr/bin/env python3
"""The DARE case where dpend-control and SciPy differ by 2.9e-9 (crates/dpend-control/tests/lqr.rs):
both answers against the solution refined by Hewer iterations in 50-digit arithmetic (mpmath).
Run: python3 scripts/riccati-check.py (needs numpy and mpmath)."""
import numpy as np, mpmath as mp
mp.mp.dps=50
A=np.array([[1.000019620192474e0,-3.924115484578776e-5,2.0000130800769894e-3,-2.6160461936876487e-8],[-1.9620577422893878e-5,1.0001569642344341e0,-1.3080230968438242e-8,2.0001046416937684e-3],[1.9620384949686865e-2,-3.9242309704163335e-2,1.000019620192474e0,-3.924115484578776e-5],[-1.9621154852081664e-2,1.5696846891425856e-1,-1.9620577422893878e-5,1.0001569642344341e0]])
B=np.array([[-6.0001635017707545e-6],[2.200059514644144e-5],[-6.000327005312273e-3],[2.2001190299324357e-2]])
S=np.array([[8.53779415707125e7,2.2442298480400525e7,3.19750374612071e7,8.68973479234017e6],[2.2442298480400525e7,5.904041058108084e6,8.40516893732509e6,2.28460615022608e6],[3.19750374612071e7,8.40516893732509e6,1.1975255222859727e7,3.2544813718389086e6],[8.68973479234017e6,2.28460615022608e6,3.2544813718389086e6,8.845129609795819e5]])
Sp=np.array([[8.537794182178584e7,2.2442298546237208e7,3.197503755506741e7,8.68973481784936e6],[2.2442298546237208e7,5.904041075371291e6,8.405168961937632e6,2.284606156915211e6],[3.197503755506741e7,8.405168961937632e6,1.1975255257943192e7,3.254481381373764e6],[8.68973481784936e6,2.284606156915211e6,3.254481381373764e6,8.845129635709431e5]])
Q=np.diag([10.,10,1,1]); R=np.array([[0.5]])
def res(S):
    a=mp.matrix(A.tolist()); b=mp.matrix(B.tolist()); s=mp.matrix(S.tolist()); q=mp.matrix(Q.tolist()); r=mp.matrix(R.tolist())
    atsa=a.T*s*a; bts=b.T*s
    w=mp.inverse(r+bts*b)*(bts*a)
    corr=(bts*a).T*w
    rr=atsa-corr+q-s
    return mp.mnorm(rr,'f')/ (mp.mnorm(atsa,'f')+mp.mnorm(corr,'f')+mp.mnorm(q,'f')+mp.mnorm(s,'f')), mp.mnorm(rr,'f')
print('ours', res(S)); print('scipy', res(Sp))
# true solution by Newton in mp
s=mp.matrix(S.tolist()); a=mp.matrix(A.tolist()); b=mp.matrix(B.tolist()); q=mp.matrix(Q.tolist()); r=mp.matrix(R.tolist())
for it in range(6):
    k=mp.inverse(r+b.T*s*b)*(b.T*s*a); acl=a-b*k; c=q+k.T*r*k
    # solve X - acl^T X acl = c by iteration-free kron
    n=4; import itertools
    M=mp.eye(16)
    for i in range(4):
        for j in range(4):
            for kk in range(4):
                for l in range(4):
                    M[i*4+j, kk*4+l]-= acl[kk,i]*acl[l,j]
    v=mp.matrix([c[i,j] for i in range(4) for j in range(4)])
    x=mp.lu_solve(M,v)
    s=mp.matrix(4,4)
    for i in range(4):
        for j in range(4): s[i,j]=x[i*4+j]
St=np.array(s.tolist(),dtype=float)
print('ours vs true', np.linalg.norm(S-St)/np.linalg.norm(St), 'scipy vs true', np.linalg.norm(Sp-St)/np.linalg.norm(St))
