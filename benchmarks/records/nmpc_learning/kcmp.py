"""NMPC first-control gain (finite differences of the converged NLP) against control.dlqr of
the ZOH model at the NLP grid step and the continuous LQR (README section 1)."""
import numpy as np

from cosim.controllers.lqr import linearization, lqr, lqr_design, zoh_discretize
from cosim.controllers.mpc.controller import NMPCController
from cosim.models.pendulum import reduced_model

m = reduced_model(); q=[10,50,50,1,1,1]; r=[0.1]
A,B = linearization(m, np.zeros(6), np.zeros(1)); Q=np.diag(q); R=np.diag(r)
K,S = lqr(A,B,Q,R)
print("K_lqr ", np.round(K.ravel(),2), "cl poles", np.round(np.sort(np.linalg.eigvals(A-B@K).real),1))
for dt in (0.05,0.02):
    Kd,_ = lqr(A,B,Q*dt,R*dt,dt=dt); print("dlqr",dt, np.round(Kd.ravel(),2))
def kmpc(gs, Tp, tw="lqr"):
    c = NMPCController("c", prediction_window=Tp, steering_window=gs, grid_step=gs, q=q, r=r,
                       terminal_weight=tw, solver="ipopt", fallback="lqr", solver_options={"ipopt":{"tol":1e-12}} )
    c.setup(0.0); eps=1e-3; Km=np.zeros(6)
    for j in range(6):
        x=np.zeros(6); x[j]=eps
        sp=c.problem.solve(x, np.zeros(0), np.zeros(6), np.zeros(1), np.zeros(1), None); x[j]=-eps
        sm=c.problem.solve(x, np.zeros(0), np.zeros(6), np.zeros(1), np.zeros(1), None)
        Km[j]=-(sp.u[0,0]-sm.u[0,0])/(2*eps)
    return Km
for gs,Tp in ((0.02,1.0),(0.02,3.0),(0.01,1.0)):
    print("mpc",gs,Tp, np.round(kmpc(gs,Tp),2))
