"""Which optimum does each NMPC solver path pick? Per-sample audit of the adaptive turbine NMPC
on the turbulent run, against converged IPOPT solves of the SAME NLP.

    python benchmarks/turbine_nmpc_optima.py [--stop 90] [--path NAME=JSON ...] [--learning-off]

For every path (controller parameters added to those of benchmarks/turbine_nmpc_rtf.py's
turbulent case; default: the converged reference, the converged jit + primal-dual path and rti)
the closed loop runs as in turbine_nmpc_rtf.py.  At every sample its NLP (the same parameters:
measured state, wind, references, u_prev, network parameters) is also solved by the converged
IPOPT of the reference (tol 1e-10, no acceptable stop, max_iter 200)
- ``same``: from the SAME initial guess the path used (the shifted previous solution, primal
  only: what the reference path itself does at every sample),
- ``cold``: from the constant guess (x0, u_prev) of a first solve.
Per path: on how many samples the path's plan (u scaled by u_scale) differs from ``same`` and
from ``cold`` by more than 1e-4, the largest / 95th percentile difference of the applied first
control, and on the differing samples which of the two costs is lower.  Paths are then compared
with the first path (the reference): the first sample where their applied controls part
(> 1e-6 scaled) and the three costs there (the path's, the reference's, ``same``'s).
(A real-time iteration's plan is one QP step, not an optimum: its cost is that of a point
that does not yet satisfy the dynamics, so "lower cost" there says nothing about optimality;
its counts measure how far one step lands from the optimum.)
``--learning-off``: the same with adaptive = false (no network in the NLP).  The shadow solves
make these runs slower than the closed loops alone; timings are not figures here.
Last line: one JSON object.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import turbine_nmpc_rtf as rtf  # noqa: E402

from cosim.controllers import nmpc as nmpc_module  # noqa: E402
from cosim.controllers.mpc.transcription import TranscriptionProblem  # noqa: E402

PATHS = {"ipopt_converged": rtf.REFERENCE,
         "ipopt_converged_jit_pd": rtf.FAST["ipopt_converged_jit_pd"],
         "rti_jit": {"solver": "rti", "jit": True}}
#: scaled difference of two plans above which they are different optima
DIFFERENT = 1e-4


def audited_run(params: dict, stop: float) -> tuple[dict, dict]:
    """The closed loop of ``params`` with every NLP also solved by the converged IPOPT from the
    same guess and cold; (run figures, per-sample arrays)."""
    log: list[dict] = []
    setup = nmpc_module.NMPCController.setup

    def audited_setup(ctrl, t0):
        setup(ctrl, t0)
        prob = ctrl.problem
        ref = TranscriptionProblem(ctrl.model, ctrl.N, ctrl.dt, ctrl.Nc, ctrl.Q, ctrl.R, prob.P,
                                   defect=ctrl.net, solver="ipopt", max_iter=200,
                                   solver_options={"ipopt": dict(rtf.CONVERGED_IPOPT)})
        solve = prob.solve
        scale = ctrl.model.u_scale

        def logged(x0, w=None, x_ref=None, u_ref=None, u_prev=None, p_m=None, warm=None):
            sol = solve(x0, w, x_ref, u_ref, u_prev, p_m, warm=warm)
            guess = None if warm is None else replace(warm, lam_x=None, lam_g=None)
            same = ref.solve(x0, w, x_ref, u_ref, u_prev, p_m, warm=guess)
            cold = ref.solve(x0, w, x_ref, u_ref, u_prev, p_m, warm=None)
            log.append({"u": sol.u / scale, "J": sol.cost, "ok": sol.success,
                        "u_same": same.u / scale, "J_same": same.cost, "ok_same": same.success,
                        "u_cold": cold.u / scale, "J_cold": cold.cost, "ok_cold": cold.success})
            return sol

        prob.solve = logged

    nmpc_module.NMPCController.setup = audited_setup
    try:
        rtf.warm_jit_cache(params)
        res = rtf.run("scenarios/wind_turbulence.toml", rtf.turbulence_case(stop), params)
    finally:
        nmpc_module.NMPCController.setup = setup
    res.pop("_speed")
    return res, {k: np.array([r[k] for r in log]) for k in log[0]}


def per_sample(a: dict) -> dict:
    """Counts of differing plans against ``same`` / ``cold`` and which cost is lower there."""
    out = {"n_samples": int(len(a["J"])),
           "shadow_failures": int(np.sum(~a["ok_same"]) + np.sum(~a["ok_cold"]))}
    for other in ("same", "cold"):
        diff = np.abs(a["u"] - a[f"u_{other}"]).max(axis=(1, 2))
        du0 = np.abs(a["u"][:, 0] - a[f"u_{other}"][:, 0]).max(axis=1)
        rel = (a["J"] - a[f"J_{other}"]) / a[f"J_{other}"]
        k = diff > DIFFERENT
        out[f"vs_{other}"] = {
            "samples_different_plan": int(k.sum()),
            "samples_different_u0": int((du0 > DIFFERENT).sum()),
            "u0_max_diff": float(du0.max()), "u0_p95_diff": float(np.percentile(du0, 95)),
            "path_cost_lower": int(np.sum(k & (rel < -1e-9))),
            "other_cost_lower": int(np.sum(k & (rel > 1e-9))),
            "mean_rel_cost_diff_pct": float(100 * rel[k].mean()) if k.any() else 0.0}
    return out


def first_divergence(ref: dict, a: dict) -> dict | None:
    """First sample where the applied controls of the two closed loops part, and the costs."""
    n = min(len(ref["J"]), len(a["J"]))
    d = np.abs(ref["u"][:n, 0] - a["u"][:n, 0]).max(axis=1)
    k = np.flatnonzero(d > 1e-6)
    if not k.size:
        return None
    k = int(k[0])
    return {"sample": k, "u0_diff": float(d[k]), "J_path": float(a["J"][k]),
            "J_reference": float(ref["J"][k]), "J_same_guess": float(a["J_same"][k]),
            "J_cold": float(a["J_cold"][k])}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stop", type=float, default=90.0, help="turbulent run length (s)")
    ap.add_argument("--path", action="append", metavar="NAME=JSON",
                    help="a path and its controller parameters (repeatable; the first one is "
                    "the reference of the divergence figures)")
    ap.add_argument("--learning-off", action="store_true", help="adaptive = false")
    a = ap.parse_args(argv)
    paths = dict(PATHS) if not a.path else {
        p.split("=", 1)[0]: json.loads(p.split("=", 1)[1]) for p in a.path}
    if a.learning_off:
        paths = {k: {**v, "adaptive": False} for k, v in paths.items()}
    out: dict = {"stop_s": a.stop, "learning_off": a.learning_off, "paths": paths}
    arrays = {}
    for name, params in paths.items():
        load = os.getloadavg()[0]
        res, arr = audited_run(params, a.stop)
        arrays[name] = arr
        out[name] = {"load_1min": load, "failures": res["failures"],
                     "rotor_speed_std": res["rotor_speed_std"],
                     "rotor_speed_overshoot": res["rotor_speed_overshoot"], **per_sample(arr)}
        s, c = out[name]["vs_same"], out[name]["vs_cold"]
        print(f"{name}: {s['samples_different_plan']} of {out[name]['n_samples']} plans differ "
              f"from the converged optimum from the same guess (path lower cost on "
              f"{s['path_cost_lower']}, converged on {s['other_cost_lower']}; u0 max "
              f"{s['u0_max_diff']:.2e}), {c['samples_different_plan']} from the cold one (path "
              f"lower on {c['path_cost_lower']}, cold on {c['other_cost_lower']}); std "
              f"{res['rotor_speed_std']:.5f}, overshoot {res['rotor_speed_overshoot']:.5f}")
    first = next(iter(paths))
    for name in list(paths)[1:]:
        out[name]["first_divergence"] = fd = first_divergence(arrays[first], arrays[name])
        print(f"{name} against {first}: first divergent sample "
              + ("none" if fd is None else
                 f"{fd['sample']} (u0 diff {fd['u0_diff']:.2e}): cost {fd['J_path']:.6f}, "
                 f"reference {fd['J_reference']:.6f}, same guess {fd['J_same_guess']:.6f}, "
                 f"cold {fd['J_cold']:.6f}"))
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
