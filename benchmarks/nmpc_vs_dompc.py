"""NMPC solve time per control step: cosim.controllers.transcription against do-mpc 5.1.2 on the same
problem (double inverted pendulum, same model, horizon, weights, bounds), plus the two closed-loop
costs, both loops simulated the same way (CasADi cvodes integrator on the pendulum model).

    python benchmarks/nmpc_vs_dompc.py [--steps 120] [--horizon 40] [--dt 0.025]

Problem: x0 = (0, 0.2, -0.1, 0, 0, 0), Q = diag(10, 50, 50, 1, 1, 1), R = 0.1, |force| <= 50 N,
terminal weight x'Px with P the CARE solution (control.lqr on the upright linearisation),
N = 40 intervals of dt = 0.025 s (Tp = 1 s), control horizon = prediction horizon (do-mpc has no
separate control horizon), re-solve every dt.  Ours: implicit mid-point transcription, warm start
from the shifted previous solution.  do-mpc: its default orthogonal collocation (Radau, degree 2,
one element per interval) with IPOPT, its own warm start (previous solution); stage cost
dt * (x'Qx + u'Ru) at the interval start (do-mpc sums lterm without dt).
Timing: wall time of one ``TranscriptionProblem.solve`` call (parameters, guess, solver, unpack)
against one ``mpc.make_step`` call; both measured in the same run on the same machine.  Also
printed: the solver call alone (our nlpsol call; do-mpc's nlpsol call, timed by a wrapper).
"""
from __future__ import annotations

import argparse
import sys
import time
import warnings
from pathlib import Path

import casadi as ca
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from cosim.controllers.transcription import TranscriptionProblem  # noqa: E402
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


def ours(N: int, dt: float, solver: str):
    prob = TranscriptionProblem(reduced_model(force_limit=U_MAX), N, dt, None, Q, R, terminal_weight(),
                                solver=solver)
    state = {"warm": None, "u": np.zeros(1), "fail": 0, "solver_s": []}

    def ctrl(x):
        t0 = time.perf_counter()
        sol = prob.solve(x, None, np.zeros(6), np.zeros(1), state["u"], None,
                         warm=None if state["warm"] is None else state["warm"].shifted(1))
        sec = time.perf_counter() - t0
        state["solver_s"].append(sol.solve_time_s)
        if sol.success:
            state["warm"] = sol
        else:
            state["fail"] += 1
        state["u"] = sol.u[0]
        return sol.u[0], sec
    return ctrl, state


def dompc(N: int, dt: float):
    import do_mpc
    model = do_mpc.model.Model("continuous", "SX")
    x = model.set_variable("_x", "x", shape=(6, 1))
    u = model.set_variable("_u", "force", shape=(1, 1))
    model.set_rhs("x", dynamics(x, u, PendulumParams()))
    model.setup()
    mpc = do_mpc.controller.MPC(model)
    mpc.settings.n_horizon = N
    mpc.settings.t_step = dt
    mpc.settings.store_full_solution = False
    mpc.settings.nlpsol_opts = {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": 0}
    mpc.set_objective(mterm=ca.bilin(ca.DM(terminal_weight()), x, x),
                      lterm=dt * (ca.bilin(ca.DM(Q), x, x) + ca.bilin(ca.DM(R), u, u)))
    mpc.set_rterm(force=0.0)
    mpc.bounds["lower", "_u", "force"] = -U_MAX
    mpc.bounds["upper", "_u", "force"] = U_MAX
    mpc.setup()
    mpc.x0 = X0.reshape(-1, 1)
    mpc.set_initial_guess()

    state = {"fail": 0, "solver_s": []}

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
        u = mpc.make_step(xm.reshape(-1, 1))
        sec = time.perf_counter() - t0
        state["fail"] += 0 if mpc.solver_stats["success"] else 1
        return np.array(u).reshape(-1), sec
    return ctrl, state


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--horizon", type=int, default=40)
    ap.add_argument("--dt", type=float, default=0.025)
    a = ap.parse_args(argv)
    warnings.filterwarnings("ignore")
    res = {}
    for name, make in (("do-mpc", lambda: dompc(a.horizon, a.dt)),
                       ("ours-sqp", lambda: ours(a.horizon, a.dt, "sqp")),
                       ("ours-ipopt", lambda: ours(a.horizon, a.dt, "ipopt"))):
        ctrl, st = make()
        J, ms, xf = closed_loop(ctrl, a.steps, a.dt)
        res[name] = (J, np.median(ms), np.percentile(ms, 95), st["fail"], np.abs(xf).max(),
                     1e3 * np.median(st["solver_s"]))
    print(f"pendulum NMPC, N = {a.horizon}, dt = {a.dt} s, {a.steps} closed-loop steps, "
          f"x0 = {X0.tolist()}")
    print(f"{'controller':12s} {'cost':>10s} {'median ms':>10s} {'p95 ms':>8s} "
          f"{'solver-only median ms':>22s} {'fails':>6s} {'|x_end|':>8s}")
    for name, (J, med, p95, f, xe, so) in res.items():
        print(f"{name:12s} {J:10.4f} {med:10.2f} {p95:8.2f} {so:22.2f} {f:6d} {xe:8.1e}")
    Jd, md, sd = res["do-mpc"][0], res["do-mpc"][1], res["do-mpc"][5]
    for name in ("ours-sqp", "ours-ipopt"):
        J, m, so = res[name][0], res[name][1], res[name][5]
        print(f"{name}: median time per control step ours/do-mpc = {m / md:.3f} "
              f"(solver calls only: {so / sd:.3f}), closed-loop cost difference = "
              f"{100 * (J - Jd) / Jd:+.2f} %")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
