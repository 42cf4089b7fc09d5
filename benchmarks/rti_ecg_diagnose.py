"""Diagnose the real-time iteration on the ECG: at every NMPC sample in a time window, the RTI's
applied iterate against a converged IPOPT solve (tol 1e-10) of the SAME NLP (same parameters:
state, wind, references, the network weights of that instant) from the SAME guess.

    python benchmarks/rti_ecg_diagnose.py [--ctrl JSON] [--t0 19] [--t1 32] [--out FILE.npz]

Per sample: t, RTI status, cost J of the applied iterate and of IPOPT's optimum, first control
(pitch, torque, physical units) of both, constraint residual and scaled KKT residual
(RTISolver.kkt) of the RTI iterate, the network's defect at stage 0 of each plan, the rotor
acceleration's sensitivity to the pitch state at x0 (pitch 0 and 0.03 rad; model f and f + network),
and the same Gauss-Newton iteration run to convergence from the same guess (its first control, cost).  Prints one line per sample and writes the arrays to --out.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import casadi as ca
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from turbine_nmpc_rtf import ROOT  # noqa: E402

import cosim  # noqa: E402
from cosim.controllers.mpc.controller import NMPCController as NMPC  # noqa: E402
from cosim.controllers.mpc.transcription import TranscriptionProblem  # noqa: E402

RTI = {"solver": "rti", "jit": True,
       "solver_options": {"rti": {"condense": True, "qpsol": "daqp"}}}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ctrl", type=json.loads, default={"train_lowpass": 0.5})
    ap.add_argument("--path", type=json.loads, default=RTI)
    ap.add_argument("--t0", type=float, default=19.0)
    ap.add_argument("--t1", type=float, default=32.0)
    ap.add_argument("--stop", type=float, default=35.0)
    ap.add_argument("--out", default="/tmp/rti_ecg_diag.npz")
    a = ap.parse_args(argv)
    solve = TranscriptionProblem.solve
    rows: list[dict] = []
    cnt = [0]
    ip = {}

    def diag(self, x0, w=None, x_ref=None, u_ref=None, u_prev=None, p_m=None, warm=None, q=None):
        cnt[0] += 1
        t = tnow[0]
        sol = solve(self, x0, w, x_ref, u_ref, u_prev, p_m, warm, q)
        try:
            _diag(self, sol, x0, w, x_ref, u_ref, u_prev, p_m, warm, q)
        except Exception:
            import traceback
            traceback.print_exc()
            raise
        return sol

    def _diag(self, sol, x0, w, x_ref, u_ref, u_prev, p_m, warm, q):
        t = tnow[0]
        if not (a.t0 <= t <= a.t1) or self.solver_name != "rti":
            return
        xr = np.zeros(self.nx) if x_ref is None else x_ref
        ur = np.zeros(self.nu) if u_ref is None else u_ref
        up = u_prev
        p = self.parameters(x0, w, xr, ur, up, p_m, q)
        z0 = self.initial_guess(np.asarray(x0, float), np.asarray(up, float), warm)
        if "s" not in ip:
            ip["s"] = ca.nlpsol("diag", "ipopt", self.nlp, {
                "print_time": False, "ipopt": {"print_level": 0, "tol": 1e-10,
                                               "acceptable_iter": 0, "max_iter": 500}})
        r = ip["s"](x0=z0, p=p, lbx=self._lbz, ubx=self._ubz, lbg=self._lbg, ubg=self._ubg)
        zi = np.array(r["x"]).ravel()
        Xi, Ui, Ji = (np.array(v) for v in self._traj(zi, p))
        Xr, Ur = sol.x, sol.u
        zr = np.empty(self._nz)                         # the applied plan, scaled
        m = self.model
        for j, o in enumerate(self._u_pos):
            zr[o:o + self.nu] = Ur[j] / m.u_scale
        for j, o in enumerate(self._x_pos):
            zr[o:o + self.nx] = Xr[j + 1] / m.x_scale
        rti = getattr(self._solver, "main", self._solver)
        res = rti.residual(zr, p, self._lbg, self._ubg)
        res0 = rti.residual(z0, p, self._lbg, self._ubg)
        kkt = (rti.kkt(zr, p, self._lbz, self._ubz, self._lbg, self._ubg, sol.lam_x, sol.lam_g)
               if sol.lam_x is not None else np.nan)
        net = self.defect
        dfr = dfi = np.nan
        if net is not None:
            def d0(X, U):
                xm = 0.5 * (X[0] + X[1])
                xd = (X[1] - X[0]) / self.dt
                return np.array(ca.evalf(net.defect_full(ca.DM(xd), ca.DM(xm), ca.DM(U[0]), ca.DM(p_m)))).ravel()
            dfr, dfi = d0(Xr, Ur), d0(Xi, Ui)
        def rot(th, with_net):
            # rotor row of f (+ the network's defect, zero state rate) at x0 with the pitch
            # state th and the RTI's first control (rad/s^2)
            x = np.asarray(x0, float).copy()
            x[3] = th
            v = np.array(ca.evalf(self.model.f(ca.DM(x), ca.DM(Ur[0]), ca.DM(w)))).ravel()
            if with_net and net is not None:
                v = v + np.array(ca.evalf(net.defect_full(ca.DM(np.zeros_like(x)), ca.DM(x),
                                                          ca.DM(Ur[0]), ca.DM(p_m)))).ravel()
            return v[0]
        hh = 1e-4
        sens = [(rot(th + hh, n_) - rot(th, n_)) / hh for th in (0.0, 0.03) for n_ in (0, 1)]
        # the same Gauss-Newton iteration run to convergence from the same guess (no rescue)
        g = rti(x0=z0, p=p, lbx=self._lbz, ubx=self._ubz, lbg=self._lbg, ubg=self._ubg,
                single_step=False)
        gst = rti.stats()
        Xg, Ug, Jg = (np.array(v) for v in self._traj(np.asarray(g["x"]).ravel(), p))
        row = dict(sens=np.array(sens), u_gn=Ug[0].copy(), J_gn=float(np.ravel(Jg)[0]),
                   gn_status=gst["return_status"], t=t, status=sol.status, J_rti=float(sol.cost), J_ipopt=float(np.ravel(Ji)[0]),
                   ipopt_ok=bool(ip["s"].stats()["success"]), u_rti=Ur[0].copy(),
                   u_ipopt=Ui[0].copy(), u_guess=(warm.u[0] if warm is not None else up),
                   res0=res0, res=res, kkt=kkt, defect_rti=dfr, defect_ipopt=dfi,
                   x0=np.asarray(x0, float).copy(), w=np.asarray(w, float).copy(),
                   dz=float(np.max(np.abs(zr - zi))), pnorm=float(np.max(np.abs(p_m)))
                   if p_m is not None and np.size(p_m) else 0.0)
        rows.append(row)
        print(f"t={t:5.1f} J rti {row['J_rti']:10.4g} ipopt {row['J_ipopt']:10.4g} "
              f"u rti {np.round(Ur[0], 4)} ipopt {np.round(Ui[0], 4)} res0 {res0:.2g} "
              f"res {res:.2g} kkt {kkt:.2g} |dz| {row['dz']:.3g} x0 {np.round(row['x0'], 3)} "
              f"defect rti {np.round(dfr, 3)} ipopt {np.round(dfi, 3)} |p_m| {row['pnorm']:.3g}"
              f" [{sol.status[:40]}] dOmdot/dpitch at 0 (f, f+net), at 0.03: "
              f"{np.round(sens, 3)} | GN to convergence: u {np.round(Ug[0], 4)} "
              f"J {row['J_gn']:.4g} [{gst['return_status'][:30]}, {gst['iter_count']} it]",
              flush=True)

    tnow = [0.0]
    nw = NMPC._new_window

    def new_window(self, tm, x, w):
        tnow[0] = float(tm)
        return nw(self, tm, x, w)

    NMPC._new_window = new_window
    TranscriptionProblem.solve = diag
    try:
        s = {"simulation.stop_time": a.stop}
        base = {"adaptive": True}
        s["components.ctrl.parameters"] = {**base, **a.ctrl, **a.path}
        cosim.run(str(ROOT / "scenarios/wind_equal_information.toml"), set=s, plots=False, force=True)
    finally:
        TranscriptionProblem.solve = solve
    print("solves", cnt[0], len(rows))
    np.savez(a.out, **{k: np.array([r[k] for r in rows]) for k in rows[0]})
    return 0


if __name__ == "__main__":
    sys.exit(main())
