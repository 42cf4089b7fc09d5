"""Largest closed-loop real part of the nominal LQR / dlqr laws on the linearised mismatched
plants, over weights (README section 1)."""
import itertools

import numpy as np

from cosim.controllers.lqr import linearization, lqr, zoh_discretize
from cosim.models.pendulum import PendulumParams, reduced_model

nom = reduced_model()
A,B = linearization(nom, np.zeros(6), np.zeros(1))
plants = {"mj": reduced_model(PendulumParams(k1=0.5,k2=0.5,c1=0.02,c2=0.02,cart_friction=0.5)),
          "springs": reduced_model(PendulumParams(k1=0.5,k2=0.5)),
          "mass50": reduced_model(PendulumParams(m0=2.25,m1=0.75,m2=1.125))}
lin = {k: linearization(p, np.zeros(6), np.zeros(1)) for k,p in plants.items()}
def margin(q, r, dt):
    Q=np.diag(q); R=np.diag(r)
    if dt: K,_ = lqr(A,B,Q*dt,R*dt,dt=dt)
    else: K,_=lqr(A,B,Q,R)
    out={}
    for k,(Ap,Bp) in lin.items():
        if dt:
            Ad,Bd = zoh_discretize(Ap,Bp,0.02)  # applied every 0.02 s
            out[k]=np.log(np.abs(np.linalg.eigvals(Ad-Bd@K)).max())/0.02
        else: out[k]=np.linalg.eigvals(Ap-Bp@K).real.max()
    return out
for q in ([10,50,50,1,1,1],[10,50,50,10,10,10],[100,50,50,10,10,10],[10,100,100,10,10,10],[1,50,50,1,1,1],[10,50,50,1,10,10],[10,50,50,10,1,1]):
  for r in ([0.1],[0.01]):
    for dt in (None,0.05,0.02):
        mm=margin(q,r,dt); print(q,r,dt, {k: round(float(v), 3) for k, v in mm.items()})
