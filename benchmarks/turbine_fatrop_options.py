"""fatrop's own options on real adaptive turbine NLPs: structure detection given (N, nx, nu, ng)
or "auto", compiled functions (jit), and the warm start (fatrop takes a primal guess only; its
barrier start ``mu_init`` and ``bound_push`` decide how warm it is), against converged IPOPT on
the same NLPs, interleaved sample by sample in one process (the machine is shared).

    python benchmarks/turbine_fatrop_options.py [--stop 60] [--every 10]

NLPs: the samples of the converged-IPOPT closed loop of benchmarks/turbine_nmpc_rtf.py (adaptive,
measured signals, 18 m/s turbulence, seed 1), recorded over ``--stop`` s; every solver starts from
the shifted previous solution the controller used.  Per variant: median / p95 wall and process
CPU time per solve, mean iterations, failures, the largest scaled |u - u_ipopt| and how many
samples differ by more than 1e-5 (another local optimum) and how many of those have a lower
cost than IPOPT's.  Last line: one JSON object.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from record_turbine_nlp import record  # noqa: E402

from cosim.controllers.mpc.stage_problem import StageProblem  # noqa: E402
from cosim.controllers.mpc.transcription import Solution, TranscriptionProblem  # noqa: E402

IPOPT = {"ipopt": {"tol": 1e-10, "acceptable_iter": 0, "mu_init": 1e-3}}
VARIANTS = {
    "fatrop": ({}, False),
    "fatrop_auto": ({"structure_detection": "auto"}, False),
    "fatrop_jit": ({}, True),
    "fatrop_jit_mu1e-3": ({"fatrop": {"mu_init": 1e-3}}, True),
    "fatrop_jit_mu1e-5_push1e-6": ({"fatrop": {"mu_init": 1e-5, "bound_push": 1e-6,
                                               "bound_frac": 1e-6}}, True),
}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stop", type=float, default=60.0)
    ap.add_argument("--every", type=int, default=10)
    a = ap.parse_args(argv)
    from cosim.controllers.turbine.nmpc import TurbineNMPC
    c = TurbineNMPC("ctrl", adaptive=True)
    c.setup(0.0)
    p = c.problem
    args = (p.model, p.N, p.dt, p.Nc, p.Q, p.R, p.P)
    solvers = {"ipopt": TranscriptionProblem(*args, defect=c.net, solver="ipopt", max_iter=200,
                                             solver_options=IPOPT),
               "ipopt_jit": TranscriptionProblem(*args, defect=c.net, solver="ipopt",
                                                 max_iter=200, solver_options=IPOPT, jit=True)}
    for name, (o, jit) in VARIANTS.items():
        opts = {**o, "fatrop": {"tol": 1e-10, **o.get("fatrop", {})}}
        solvers[name] = StageProblem(*args, defect=c.net, solver="fatrop", max_iter=200,
                                     solver_options=opts, jit=jit)
    rec = record(a.stop)[::a.every]
    load = [os.getloadavg()[0]]
    res = {n: {"wall": [], "cpu": [], "it": [], "fail": 0, "du": [], "dJ": []}
           for n in solvers}
    us = p.model.u_scale
    for r in rec:
        warm = Solution(r["warm_x"], r["warm_u"], "", True, 0, 0) if "warm_x" in r else None
        nlp = tuple(r[k] for k in ("x0", "w", "x_ref", "u_ref", "u_prev", "p_m"))
        u_ref = J_ref = None
        for name, prob in solvers.items():
            t, cp = time.perf_counter(), time.process_time()
            s = prob.solve(*nlp, warm=warm)
            q = res[name]
            q["wall"].append(time.perf_counter() - t); q["cpu"].append(time.process_time() - cp)
            q["it"].append(s.iterations); q["fail"] += not s.success
            u_ref, J_ref = (s.u, s.cost) if u_ref is None else (u_ref, J_ref)
            q["du"].append(float(np.abs((s.u - u_ref) / us).max()))
            q["dJ"].append((s.cost - J_ref) / abs(J_ref))
    load.append(os.getloadavg()[0])
    out = {"samples": len(rec), "load_1min": load}
    print(f"{len(rec)} NLPs, load {load[0]:.2f} -> {load[1]:.2f}")
    for name, q in res.items():
        du = np.array(q["du"])
        o = out[name] = {"wall_median_ms": 1e3 * float(np.median(q["wall"])),
                         "wall_p95_ms": 1e3 * float(np.percentile(q["wall"], 95)),
                         "cpu_median_ms": 1e3 * float(np.median(q["cpu"])),
                         "mean_iterations": float(np.mean(q["it"])), "failures": q["fail"],
                         "max_du_vs_ipopt": float(du.max()),
                         "other_optimum": int(np.sum(du > 1e-5)),
                         "other_optimum_lower_cost": int(np.sum((du > 1e-5)
                                                                & (np.array(q["dJ"]) < 0)))}
        print(line(name, o))
    print(json.dumps(out))
    return 0


def line(name: str, o: dict) -> str:
    """One variant's figures as a table line."""
    return (f"  {name:28s} wall median {o['wall_median_ms']:7.1f} ms p95 {o['wall_p95_ms']:7.1f}"
            f", CPU median {o['cpu_median_ms']:7.1f} ms, {o['mean_iterations']:5.1f} it, "
            f"{o['failures']} failed, max du {o['max_du_vs_ipopt']:.1e} "
            f"({o['other_optimum']} beyond 1e-5, {o['other_optimum_lower_cost']} of them at a "
            f"lower cost)")


if __name__ == "__main__":
    raise SystemExit(main())
