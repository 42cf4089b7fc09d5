"""NMPC solve time per control step, cosim.controllers.mpc.transcription against do-mpc 5.1.2 on the
same NLP solved by the same solver, and our fastest path (real-time iterations) beside them.

    python benchmarks/nmpc_vs_dompc.py [--steps 200] [--horizon 40] [--dt 0.025]

Problem (double inverted pendulum, cosim.models.pendulum): x0 = (0, 0.2, -0.1, 0, 0, 0),
Q = diag(10, 50, 50, 1, 1, 1), R = 0.1, |force| <= 50 N, terminal weight x'Px with P the CARE
solution of the upright linearisation (control.lqr), N = 40 intervals of dt = 0.025 s (Tp = 1 s),
control horizon = prediction horizon, re-solve every dt from the measured state.

The same NLP.  Ours: implicit mid-point rule, x_{k+1} - x_k = dt f((x_k + x_{k+1})/2, u_k), stage
cost dt (xm_k'Q xm_k + u_k'R u_k) at the mid-point xm_k.  do-mpc: orthogonal collocation with
collocation_type "legendre", collocation_deg 1, collocation_ni 1: one collocation point at
tau = 1/2 with dt f(x_c) = 2 (x_c - x_k) and end point 2 x_c - x_k -- the implicit mid-point rule
with x_c = xm_k.  do-mpc keeps x_0, x_c and the end point of every interval as variables (plus
two unused blocks at k = N) and evaluates its Lagrange term at the interval's first node, so its
NLP is built by do-mpc (variables, constraints, bounds, make_step) and its objective is then
replaced by ours written on its mid-point variables (``mpc.S`` rebuilt).  ``nlp_check`` prints
the variable / constraint accounting (do-mpc = ours + the linear eliminations above) and the
optimum of one cold solve of both (and of our fast path) to tolerance.

The same solver: IPOPT through CasADi with the same options (tol 1e-8, acceptable_tol 1e-6,
mu_strategy adaptive, MUMPS, print_level 0) and the same warm start (the previous solution
shifted one interval, tail repeated; do-mpc's ``opt_x_num`` is shifted before ``make_step``).
Ours scales the variables by the model's x_scale / u_scale, do-mpc's are unscaled.

Ours also with ``jit = True, warm_start = "primal-dual"`` (the same NLP and IPOPT, its functions
compiled, cosim.controllers.mpc.rti, and the shifted multipliers given to IPOPT) and with
real-time iterations (``--fast``, default rti: one Gauss-Newton QP step per sample).

Timing: wall time of one controller call (guess, solver, unpack) and of the nlpsol call alone,
in the same run on the same machine; closed loop simulated the same way (CasADi cvodes on the
pendulum model), cost = int x'Qx + u'Ru dt (trapezoid in x).  Last line: one JSON object.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
import warnings
from pathlib import Path

import casadi as ca
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from cosim.controllers.mpc.solvers import _ipopt_options  # noqa: E402
from cosim.controllers.mpc.transcription import TranscriptionProblem  # noqa: E402
from cosim.models.pendulum import PendulumParams, dynamics, reduced_model  # noqa: E402

Q = np.diag([10.0, 50.0, 50.0, 1.0, 1.0, 1.0])
R = np.diag([0.1])
X0 = np.array([0.0, 0.2, -0.1, 0.0, 0.0, 0.0])
U_MAX = 50.0


def terminal_weight() -> np.ndarray:
    """CARE solution of the pendulum linearised upright (control.lqr), the terminal weight."""
    import control

    from cosim.models.pendulum import linearize
    A, B = linearize()
    return np.asarray(control.lqr(A, B, Q, R)[1])


def ipopt_options() -> dict:
    """The nlpsol options of our IPOPT path (cosim.controllers.mpc.transcription), for both."""
    return _ipopt_options({}, None, None)


def plant_integrator(dt: float) -> ca.Function:
    x, u = ca.SX.sym("x", 6), ca.SX.sym("u", 1)
    return ca.integrator("plant", "cvodes", {"x": x, "p": u, "ode": dynamics(x, u, PendulumParams())},
                         0.0, dt, {"abstol": 1e-10, "reltol": 1e-10})


def closed_loop(controller, steps: int, dt: float):
    """Run ``controller(x) -> (u, seconds)`` against the plant; cost = int x'Qx + u'Ru dt."""
    F = plant_integrator(dt)
    x, J, times = X0.copy(), 0.0, []
    for _ in range(steps):
        u, sec = controller(x)
        times.append(sec)
        xn = np.array(F(x0=x, p=u)["xf"]).ravel()
        J += dt * (0.5 * (x @ Q @ x + xn @ Q @ xn) + u @ R @ u)
        x = xn
    return J, np.array(times) * 1e3, x


def our_problem(N: int, dt: float, solver: str, **kw) -> TranscriptionProblem:
    return TranscriptionProblem(reduced_model(force_limit=U_MAX), N, dt, None, Q, R,
                                terminal_weight(), solver=solver, **kw)


def ours(N: int, dt: float, solver: str, **kw):
    prob = our_problem(N, dt, solver, **kw)
    state = {"warm": None, "u": np.zeros(1), "fail": 0, "solver_s": [], "problem": prob}

    def ctrl(x):
        t0 = time.perf_counter()
        sol = prob.solve(x, None, np.zeros(6), np.zeros(1), state["u"], None,
                         warm=None if state["warm"] is None else prob.shift(state["warm"], 1))
        sec = time.perf_counter() - t0
        state["solver_s"].append(sol.solve_time_s)
        if sol.success:
            state["warm"] = sol
        else:
            state["fail"] += 1
        state["u"] = sol.u[0]
        return sol.u[0], sec
    return ctrl, state


def dompc_controller(N: int, dt: float):
    """do-mpc MPC on the Legendre degree-1 collocation, objective replaced by ours (see the
    module docstring); (mpc, midpoint(k) -> SX, node(k) -> SX)."""
    import do_mpc
    model = do_mpc.model.Model("continuous", "SX")
    x = model.set_variable("_x", "x", shape=(6, 1))
    u = model.set_variable("_u", "force", shape=(1, 1))
    model.set_rhs("x", dynamics(x, u, PendulumParams()))
    model.setup()
    mpc = do_mpc.controller.MPC(model)
    s = mpc.settings
    s.n_horizon, s.t_step, s.store_full_solution = N, dt, False
    s.state_discretization, s.collocation_type = "collocation", "legendre"
    s.collocation_deg, s.collocation_ni = 1, 1
    s.nlpsol_opts = ipopt_options()
    mpc.set_objective(mterm=ca.DM(0.0), lterm=ca.DM(0.0))
    mpc.set_rterm(force=0.0)
    mpc.bounds["lower", "_u", "force"] = -U_MAX
    mpc.bounds["upper", "_u", "force"] = U_MAX
    mpc.setup()
    X = mpc.opt_x
    # block k >= 1 of '_x' holds (mid-point of interval k-1, its end point, node x_k)
    mid = [X["_x", k + 1, 0, 0] for k in range(N)]
    P = ca.DM(terminal_weight())
    J = ca.bilin(P, X["_x", N, 0, -1], X["_x", N, 0, -1])
    for k in range(N):
        J += dt * (ca.bilin(ca.DM(Q), mid[k], mid[k]) + ca.bilin(ca.DM(R), X["_u", k, 0], X["_u", k, 0]))
    mpc.nlp["f"] = J
    mpc.S = ca.nlpsol("S", "ipopt", mpc.nlp, s.nlpsol_opts)
    mpc.cosim_objective = ca.Function("J", [X], [J])
    return mpc


def shift_dompc_guess(mpc, N: int) -> None:
    """do-mpc's initial guess (its last solution) moved one interval ahead, tail repeated."""
    X = mpc.opt_x_num
    for k in range(N):
        for i in range(3):
            X["_x", k, 0, i] = X["_x", k + 1, 0, i]
        X["_u", k, 0] = X["_u", min(k + 1, N - 1), 0]


def dompc(N: int, dt: float):
    mpc = dompc_controller(N, dt)
    mpc.x0 = X0.reshape(-1, 1)
    mpc.set_initial_guess()
    state = {"fail": 0, "solver_s": [], "first": True}

    class TimedSolver:
        """do-mpc's nlpsol, with the wall time of each call recorded."""

        def __init__(self, S):
            self.S = S

        def __call__(self, *args, **kw):
            t0 = time.perf_counter()
            r = self.S(*args, **kw)
            state["solver_s"].append(time.perf_counter() - t0)
            return r

        def __getattr__(self, name):
            return getattr(self.S, name)

    mpc.S = TimedSolver(mpc.S)

    def ctrl(xm):
        t0 = time.perf_counter()
        if not state["first"]:
            shift_dompc_guess(mpc, N)
        state["first"] = False
        u = mpc.make_step(xm.reshape(-1, 1))
        sec = time.perf_counter() - t0
        state["fail"] += 0 if mpc.solver_stats["success"] else 1
        return np.array(u).reshape(-1), sec
    return ctrl, state


def nlp_check(N: int, dt: float, fast: str = "rti") -> dict:
    """Sizes of both NLPs and one cold solve from X0 by ours (IPOPT and ``fast``) and do-mpc."""
    mpc = dompc_controller(N, dt)
    mpc.x0 = X0.reshape(-1, 1)
    mpc.set_initial_guess()
    u_d = np.array(mpc.make_step(X0.reshape(-1, 1))).ravel()
    Xn = mpc.opt_x_num
    U_d = np.array([np.array(Xn["_u", k, 0]).ravel() for k in range(N)])
    X_d = np.array([np.array(Xn["_x", k, 0, -1]).ravel() for k in range(N + 1)])
    f_d = float(mpc.cosim_objective(Xn.cat))
    nx, nu = 6, 1
    out = {"N": N, "dompc_n_x": int(mpc.opt_x.shape[0]), "dompc_n_g": int(mpc.nlp_cons.shape[0])}
    for name in ("ipopt", fast):
        prob = our_problem(N, dt, name)
        sol = prob.solve(X0, None, np.zeros(6), np.zeros(1), np.zeros(1))
        out[f"{name}_n_x"], out[f"{name}_n_g"] = int(prob._nz), int(prob._lbg.size)
        out[f"{name}_cost"] = sol.cost
        out[f"{name}_u_diff"] = float(np.max(np.abs(sol.u - U_d)))
        out[f"{name}_x_diff"] = float(np.max(np.abs(sol.x - X_d)))
        out[f"{name}_u0_diff"] = float(np.max(np.abs(sol.u[0] - u_d)))
    out["dompc_cost"] = f_d
    # do-mpc = ours + x_0, the mid-point and end point of each interval, 2 unused blocks at k = 0
    out["expected_dompc_n_x"] = out["ipopt_n_x"] + nx + 2 * N * nx + 2 * nx
    # do-mpc = ours + x_0 = x0, the end-point equation and continuity of each interval
    out["expected_dompc_n_g"] = out["ipopt_n_g"] + nx + 2 * N * nx
    out["sizes_match"] = (out["expected_dompc_n_x"] == out["dompc_n_x"]
                          and out["expected_dompc_n_g"] == out["dompc_n_g"])
    return out


def print_check(c: dict, fast: str) -> None:
    print(f"NLP check (N = {c['N']}, one cold solve from x0):")
    print(f"  variables: do-mpc {c['dompc_n_x']}, ours {c['ipopt_n_x']} (+ x_0, mid-points, end "
          f"points, 2 unused blocks = {c['expected_dompc_n_x']}); constraints: do-mpc "
          f"{c['dompc_n_g']}, ours {c['ipopt_n_g']} (+ x_0 = x0, end points, continuity = "
          f"{c['expected_dompc_n_g']}); match: {c['sizes_match']}")
    for name in ("ipopt", fast):
        print(f"  ours-{name}: cost {c[f'{name}_cost']:.10g} (do-mpc {c['dompc_cost']:.10g}), "
              f"max |u - u_dompc| = {c[f'{name}_u_diff']:.2e}, max |x - x_dompc| = "
              f"{c[f'{name}_x_diff']:.2e}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--horizon", type=int, default=40)
    ap.add_argument("--dt", type=float, default=0.025)
    ap.add_argument("--fast", default="rti", help="our fast solver path (default rti)")
    a = ap.parse_args(argv)
    warnings.filterwarnings("ignore")
    check = nlp_check(a.horizon, a.dt, a.fast)
    print_check(check, a.fast)
    res = {}
    paths = {"do-mpc-ipopt": lambda: dompc(a.horizon, a.dt),
             "ours-ipopt": lambda: ours(a.horizon, a.dt, "ipopt"),
             "ours-ipopt-jit-pd": lambda: ours(a.horizon, a.dt, "ipopt", jit=True,
                                               warm_start="primal-dual"),
             f"ours-{a.fast}": lambda: ours(a.horizon, a.dt, a.fast)}
    for name, make in paths.items():
        ctrl, st = make()
        load = os.getloadavg()[0]
        J, ms, xf = closed_loop(ctrl, a.steps, a.dt)
        res[name] = {"cost": J, "median_ms": float(np.median(ms)),
                     "p95_ms": float(np.percentile(ms, 95)),
                     "solver_median_ms": 1e3 * float(np.median(st["solver_s"])),
                     "solver_p95_ms": 1e3 * float(np.percentile(st["solver_s"], 95)),
                     "failures": st["fail"], "x_end": float(np.abs(xf).max()), "load_1min": load}
    print(f"pendulum NMPC, N = {a.horizon}, dt = {a.dt} s, {a.steps} closed-loop steps, "
          f"x0 = {X0.tolist()}")
    print(f"{'controller':17s} {'cost':>10s} {'median ms':>10s} {'p95 ms':>8s} "
          f"{'solver median/p95 ms':>21s} {'fails':>6s} {'|x_end|':>8s} {'load':>5s}")
    for name, r in res.items():
        print(f"{name:17s} {r['cost']:10.5f} {r['median_ms']:10.2f} {r['p95_ms']:8.2f} "
              f"{r['solver_median_ms']:10.2f}/{r['solver_p95_ms']:<10.2f} {r['failures']:6d} "
              f"{r['x_end']:8.1e} {r['load_1min']:5.2f}")
    d = res["do-mpc-ipopt"]
    pairs = {}
    for name in list(paths)[1:]:
        r = res[name]
        pairs[name] = {"median_ratio": r["median_ms"] / d["median_ms"],
                       "p95_ratio": r["p95_ms"] / d["p95_ms"],
                       "solver_median_ratio": r["solver_median_ms"] / d["solver_median_ms"],
                       "cost_diff_pct": 100 * (r["cost"] - d["cost"]) / d["cost"]}
        p = pairs[name]
        print(f"{name} / do-mpc-ipopt: median {p['median_ratio']:.3f}, p95 {p['p95_ratio']:.3f} "
              f"(solver calls only: {p['solver_median_ratio']:.3f}), closed-loop cost "
              f"{p['cost_diff_pct']:+.3f} %")
    print(json.dumps({"nlp_check": check, "runs": res, "ratios": pairs,
                      "steps": a.steps, "horizon": a.horizon, "dt": a.dt}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
