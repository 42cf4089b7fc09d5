"""The fatrop route, measured: the pendulum NMPC NLP of benchmarks/nmpc_vs_dompc.py in
explicit-stage form (cosim.controllers.mpc.stage_problem.StageProblem, the NMPC's ``solver =
"fatrop"``), solved by CasADi's fatrop nlpsol, against our IPOPT path on the same problem in the
same run.

    python benchmarks/nmpc_fatrop_stage.py [--horizon 40] [--dt 0.025] [--repeat 20] [--jit]

Explicit-stage form of the implicit mid-point rule: stage k has the states (x_k, u_{k-1}) and the
"controls" (u_k, xm_k), the mid-point state a stage variable; path equality
xm_k - x_k - dt/2 f(xm_k, u_k) = 0 (stage 0 also x_0 = x0, u_{-1} = u_prev); explicit linear
dynamics x_{k+1} = 2 xm_k - x_k -- the gap-closing form x_{k+1} - F(x_k, u_k) fatrop's Riccati
recursion needs (structure given: N, nx, nu, ng).  Same objective dt (xm'Q xm + u'R u) +
x_N'P x_N, same scaling.  On the turbine: benchmarks/turbine_nmpc_rtf.py.
Timing: median of ``--repeat`` warm solves (primal guess: the optimum of x0) from 0.99 x0, both
solvers in the same run (``--jit``: both with compiled NLP functions).  Last line: one JSON object.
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
from nmpc_vs_dompc import U_MAX, X0, Q, R, our_problem, terminal_weight  # noqa: E402

from cosim.controllers.mpc.stage_problem import StageProblem  # noqa: E402
from cosim.models.pendulum import reduced_model  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--horizon", type=int, default=40)
    ap.add_argument("--dt", type=float, default=0.025)
    ap.add_argument("--repeat", type=int, default=20)
    ap.add_argument("--jit", action="store_true", help="compiled NLP functions for both")
    a = ap.parse_args(argv)
    N, dt = a.horizon, a.dt
    stage = StageProblem(reduced_model(force_limit=U_MAX), N, dt, None, Q, R, terminal_weight(),
                         solver="fatrop", jit=a.jit)
    prob = our_problem(N, dt, "ipopt", jit=a.jit)
    nlp = (np.zeros(6), np.zeros(1), np.zeros(1))
    sols = {"fatrop": (stage, stage.solve(X0, None, *nlp)),
            "ipopt": (prob, prob.solve(X0, None, *nlp))}
    times = {k: [] for k in sols}
    iters = {k: [] for k in sols}
    load = os.getloadavg()[0]
    for _ in range(a.repeat):
        for k, (p, s0) in sols.items():
            s = p.solve(0.99 * X0, None, *nlp, warm=s0)
            times[k].append(s.solve_time_s)
            iters[k].append(s.iterations)
    sf, si = sols["fatrop"][1], sols["ipopt"][1]
    out = {"N": N, "dt": dt, "jit": a.jit, "load_1min": load, "fatrop_success": sf.success,
           "cost_fatrop": sf.cost, "cost_ipopt": si.cost,
           "max_u_diff": float(np.abs(sf.u - si.u).max())}
    for k in times:
        out[f"{k}_warm_median_ms"] = 1e3 * float(np.median(times[k]))
        out[f"{k}_mean_iterations"] = float(np.mean(iters[k]))
    out["ratio"] = out["fatrop_warm_median_ms"] / out["ipopt_warm_median_ms"]
    print(f"explicit-stage form, N = {N}: cost fatrop {sf.cost:.10g}, ours IPOPT {si.cost:.10g}, "
          f"max |u_fatrop - u_ipopt| = {out['max_u_diff']:.2e}")
    print(f"warm solve median (load {load:.2f}): fatrop {out['fatrop_warm_median_ms']:.2f} ms "
          f"({out['fatrop_mean_iterations']:.1f} it), IPOPT {out['ipopt_warm_median_ms']:.2f} ms "
          f"({out['ipopt_mean_iterations']:.1f} it): ratio {out['ratio']:.3f}")
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
