"""Explicit-stage form of the mid-point transcription, for structure-exploiting NLP solvers
(fatrop, Vanroye et al. 2023, "FATROP: A Fast Constrained Optimal Control Problem Solver for
Robot Trajectory Optimization and Control", IROS; through CasADi's ``fatrop`` nlpsol).

The NLP of ``cosim.controllers.mpc.transcription`` (same objective, bounds, parameters and scaling),
written so that every stage couples only to the next one through explicit linear dynamics:

    stage k = 0..N-1   states  s_k = (x_k, v_k)          (v_k: the previous control u_{k-1})
                       controls c_k = (u_k, xm_k)          (xm_k: the mid-point state)
    dynamics           x_{k+1} = 2 xm_k - x_k,  v_{k+1} = u_k
    path equalities    xm_k - x_k - dt/2 [f(xm_k, u_k, w) + d(xdot_k, xm_k, u_k; p_m)] = 0,
                       xdot_k = 2 (xm_k - x_k) / dt;   stage 0 also x_0 = x0, v_0 = u_prev
    path inequalities  du_lb <= (u_k - v_k) / dt <= du_ub  (k < Nc; u_k = v_k for k >= Nc)
    bounds             x_lb <= x_k <= x_ub (k >= 1), u_lb <= u_k <= u_ub
    objective          sum_k dt [(xm_k - xm*_k)' Q (..) + (u_k - u*_k)' R (..)]
                       + (x_N - x*_N)' P (x_N - x*_N),   xm*_k = (x*_k + x*_{k+1}) / 2

Eliminating xm_k = (x_k + x_{k+1}) / 2 gives back the implicit mid-point residual (halved) and
the rate constraint on u_k - u_{k-1}, so the optimum is the transcription's optimum (the
multipliers of the mid-point rows are twice the transcription's).  Variables are scaled by
x_scale / u_scale, the mid-point rows by x_scale, the rate rows by u_scale, as there.

API
    prob = StageProblem(model, N, dt, Nc=None, Q, R, P, defect=None, solver="fatrop",
                        solver_options=None, max_iter=None, time_budget_s=None, jit=False,
                        warm_start="primal", q_parameter=False)
    the same interface as ``TranscriptionProblem`` (solve, shift, parameters, rescues);
    ``prob.stage_residual(sol, x0, w, x_ref, u_ref, u_prev, p_m)``: the stage form's constraint
    violations at the trajectories of a solution of either form (zero on its feasible set).
solver_options: {"fatrop": {...fatrop's own options (tol, max_iter, mu_init, bound_push...;
libfatrop 1.1.8 has no multiplier warm start, so warm_start must be "primal")},
"structure_detection": "manual" (default: N, nx, nu, ng given) | "auto", any nlpsol option}.
jit: the NLP's functions compiled to C (``compiled_nlpsol``, cached by content).
"""
from __future__ import annotations

from dataclasses import replace

import casadi as ca
import numpy as np

from cosim.controllers.mpc.solvers import make_solver
from cosim.controllers.mpc.transcription import Solution, TranscriptionProblem


def nmpc_problem(model, horizon_steps, dt, control_steps=None, Q=None, R=None, P=None,
                 solver="ipopt", **kw) -> TranscriptionProblem:
    """The NMPC's NLP for ``solver``: a ``StageProblem`` for "fatrop", otherwise the
    ``TranscriptionProblem`` (arguments as ``TranscriptionProblem``'s)."""
    cls = StageProblem if solver == "fatrop" else TranscriptionProblem
    return cls(model, horizon_steps, dt, control_steps, Q, R, P, solver=solver, **kw)


class _StageRows:
    """The stage NLP as it grows: decision variables ``z`` with bounds, constraint rows ``g``
    with bounds and equality flags ``eq``, path rows per stage ``ng``, the unscaled trajectories
    ``X``, ``U`` and the objective ``J``."""

    def __init__(self):
        self.z, self.lbz, self.ubz = [], [], []
        self.g, self.lbg, self.ubg, self.eq = [], [], [], []
        self.ng: list[int] = []
        self.X, self.U = [], []
        self.J = 0

    def variables(self, symbols, lower, upper) -> None:
        self.z += symbols
        self.lbz += lower
        self.ubz += upper

    def add(self, expr, lo, hi, equality: bool) -> None:
        self.g.append(expr)
        self.lbg.append(lo)
        self.ubg.append(hi)
        self.eq.extend([equality] * expr.numel())


class StageProblem(TranscriptionProblem):
    """The transcription NLP in explicit-stage form, solved by fatrop; see the module docstring."""

    def _build(self, solver, opts, max_iter):
        if solver != "fatrop":
            raise ValueError(f"StageProblem solves with 'fatrop', got solver '{solver}'")
        if self.warm_start != "primal":
            # libfatrop 1.1.8 (CasADi 3.8) has no warm_start_init_point: a primal guess only
            raise ValueError("solver 'fatrop' takes a primal warm start only: use "
                             "warm_start = 'primal'")
        m, N, nx, nu = self.model, self.N, self.nx, self.nu
        symbols = self._parameter_symbols()
        xr, params = symbols[2], symbols[6]
        rows = _StageRows()
        Xs = ca.SX.sym("x_0", nx)
        Vs = ca.SX.sym("v_0", nu)
        self._stage = 2 * (nx + nu)          # variables of stages 0..N-1 (x, v, u, xm)
        for k in range(N):
            Xs, Vs = self._add_stage(rows, k, Xs, Vs, symbols)
        rows.variables([Xs, Vs], [m.x_lb / m.x_scale, -np.full(nu, np.inf)],
                       [m.x_ub / m.x_scale, np.full(nu, np.inf)])
        rows.X.append(Xs * ca.DM(m.x_scale))
        rows.ng.append(0)
        rows.J += self._terminal_cost(rows.X[N], xr)

        Z, G = ca.vertcat(*rows.z), ca.vertcat(*rows.g)
        self._nz = Z.numel()
        self._lbz, self._ubz = np.concatenate(rows.lbz), np.concatenate(rows.ubz)
        self._lbg, self._ubg = np.concatenate(rows.lbg), np.concatenate(rows.ubg)
        self._traj = ca.Function("traj", [Z, params],
                                 [ca.horzcat(*rows.X).T, ca.horzcat(*rows.U).T, rows.J])
        self._g = ca.Function("stage_g", [Z, params], [G])
        nlp = self.nlp = {"x": Z, "p": params, "f": rows.J, "g": G}
        self._solver = make_solver(solver, nlp, dict(opts), max_iter=max_iter, jit=self.jit,
                                   fatrop_layout={"N": N, "nx": nx, "nu": nu, "ng": rows.ng,
                                                  "equality": rows.eq})

    def _add_stage(self, rows: "_StageRows", k: int, Xs, Vs, symbols):
        """Stage k's variables (x_k, v_k, u_k, xm_k), its dynamics to the next stage, its path
        constraints and its cost into ``rows``; the next stage's state symbols (x_{k+1}, v_{k+1})."""
        m, nx, nu, dt = self.model, self.nx, self.nu, self.dt
        x0, w, xr, ur, up, pm, _ = symbols
        xs, us = ca.DM(m.x_scale), ca.DM(m.u_scale)
        inf_x, inf_u = np.full(nx, np.inf), np.full(nu, np.inf)
        Us, Ms = ca.SX.sym(f"u_{k}", nu), ca.SX.sym(f"xm_{k}", nx)
        xb = (-inf_x, inf_x) if k == 0 else (m.x_lb / m.x_scale, m.x_ub / m.x_scale)
        rows.variables([Xs, Vs, Us, Ms], [xb[0], -inf_u, m.u_lb / m.u_scale, -inf_x],
                       [xb[1], inf_u, m.u_ub / m.u_scale, inf_x])
        xk, vk, uk, xm = Xs * xs, Vs * us, Us * us, Ms * xs
        rows.X.append(xk)
        rows.U.append(uk)
        Xn, Vn = ca.SX.sym(f"x_{k + 1}", nx), ca.SX.sym(f"v_{k + 1}", nu)
        # dynamics x_{k+1} - F(s_k, c_k) (scaled), then the stage's path constraints
        rows.add(ca.vertcat(Xn - (2 * Ms - Xs), Vn - Us), np.zeros(nx + nu), np.zeros(nx + nu), True)
        n0 = len(rows.eq)
        if k == 0:
            rows.add(ca.vertcat((xk - x0) / xs, (vk - up) / us), np.zeros(nx + nu),
                     np.zeros(nx + nu), True)
        xdot = 2 * (xm - xk) / dt
        fk = m.f(xm, uk, w)
        if self.defect is not None:
            fk = fk + self.defect.defect_full(xdot, xm, uk, pm)
        rows.add((xm - xk - dt / 2 * fk) / xs, np.zeros(nx), np.zeros(nx), True)
        if k >= self.Nc:
            rows.add((uk - vk) / us, np.zeros(nu), np.zeros(nu), True)
        elif bool(np.any(np.isfinite(m.du_lb)) or np.any(np.isfinite(m.du_ub))):  # rate bounded
            rows.add((uk - vk) / dt / us, m.du_lb / m.u_scale, m.du_ub / m.u_scale, False)
        rows.ng.append(len(rows.eq) - n0)
        rows.J += self._stage_cost(xm, uk, k, xr, ur)
        return Xn, Vn

    # --- guesses and checks -------------------------------------------------------------------
    def stage_vector(self, x, u, u_prev) -> np.ndarray:
        """Scaled decision vector of trajectories x (N+1, nx), u (N, nu) and u_{-1} = u_prev."""
        m, N, nx, nu = self.model, self.N, self.nx, self.nu
        x, u = np.asarray(x, float), np.asarray(u, float)
        v = np.vstack([np.reshape(u_prev, (1, nu)), u])
        z = np.empty(self._nz)
        for k in range(N + 1):
            o = k * self._stage
            z[o:o + nx] = x[k] / m.x_scale
            z[o + nx:o + nx + nu] = v[k] / m.u_scale
            if k < N:
                z[o + nx + nu:o + nx + 2 * nu] = u[k] / m.u_scale
                z[o + nx + 2 * nu:o + self._stage] = 0.5 * (x[k] + x[k + 1]) / m.x_scale
        return z

    def initial_guess(self, x0, u_prev, warm: Solution | None) -> np.ndarray:
        """Scaled stage vector from ``warm`` (x_0 replaced by the measured x0) or constant x0 /
        u_prev."""
        if warm is None:
            xw = np.repeat(np.reshape(x0, (1, -1)), self.N + 1, axis=0)
            uw = np.repeat(np.reshape(u_prev, (1, -1)), self.N, axis=0)
        else:
            xw, uw = np.array(warm.x, float), np.array(warm.u, float)
            xw[0] = x0
        uw = uw.copy()
        uw[self.Nc:] = uw[self.Nc - 1]
        return np.clip(self.stage_vector(xw, uw, u_prev), self._lbz, self._ubz)

    def stage_residual(self, sol: Solution, x0, w=None, x_ref=None, u_ref=None, u_prev=None,
                       p_m=None, q=None) -> np.ndarray:
        """Violation of the stage form's constraints (scaled; bounds of inequality rows: 0 when
        inside) at the trajectories of ``sol`` (a solution of either form)."""
        x_ref = np.zeros(self.nx) if x_ref is None else x_ref
        u_ref = np.zeros(self.nu) if u_ref is None else u_ref
        p = self.parameters(x0, w, x_ref, u_ref, u_prev, p_m, q)
        gv = np.array(self._g(self.stage_vector(sol.x, sol.u, u_prev), p)).ravel()
        return np.maximum(gv - self._ubg, 0.0) + np.minimum(gv - self._lbg, 0.0)

    def solve(self, x0, w=None, x_ref=None, u_ref=None, u_prev=None, p_m=None,
              warm: Solution | None = None, q=None) -> Solution:
        """As ``TranscriptionProblem.solve``; warm: trajectories only (its multipliers, of
        either form, are not used)."""
        if warm is not None and warm.lam_x is not None:
            warm = replace(warm, lam_x=None, lam_g=None)
        sol = super().solve(x0, w, x_ref, u_ref, u_prev, p_m, warm, q)
        if sol.status == "0":       # fatrop's return flag (CasADi stats "return_status")
            return replace(sol, status="Solve_Succeeded")
        if sol.status.isdigit():
            return replace(sol, status=f"fatrop return flag {sol.status}")
        return sol

    def shift(self, sol: Solution, m: int) -> Solution:
        """``sol`` moved m grid steps ahead (primal; fatrop's multipliers are not reused)."""
        return replace(sol.shifted(m), lam_x=None, lam_g=None)
