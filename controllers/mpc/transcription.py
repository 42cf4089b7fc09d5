"""Direct transcription of the NMPC problem (Bottasso et al. 2006, Eqs. 1-2) by the implicit
mid-point rule; the NLP is built once and re-solved with new parameters.

Problem over the prediction window [t, t + N dt] (Tp = N dt), grid x_0..x_N, u_0..u_{N-1}:

    min   sum_k dt [ (xm_k - xm*_k)' Q (xm_k - xm*_k) + (u_k - u*_k)' R (u_k - u*_k) ]
          + (x_N - x*_N)' P (x_N - x*_N)                       (Eq. 2, mid-point quadrature)
    s.t.  x_0 = measured state                                  xm_k = (x_k + x_{k+1}) / 2
          x_{k+1} - x_k = dt * [ f(xm_k, u_k, w) + d(xdot_k, xm_k, u_k; p_m) ]
                          with xdot_k = (x_{k+1} - x_k) / dt   (Eq. 1c, implicit mid-point)
          x_lb <= x_k <= x_ub (k = 1..N),  u_lb <= u_k <= u_ub  (Eq. 1d)
          du_lb <= (u_k - u_{k-1}) / dt <= du_ub, u_{-1} = u_prev   (control rates, Eq. 1d)
          u_k = u_{Nc-1} for k >= Nc  (du/dt = 0 on [t + Tc, t + Tp], Eq. 1e; Tc = Nc dt)

f is the ``ReducedModel``'s f(x, u, w) (w: measured disturbances, constant over the window);
d is an optional ``DefectNetwork`` bound to the model (its xdot inputs are the mid-point
difference, see cosim.controllers.defect_network).  Decision variables are scaled by the model's
x_scale / u_scale, dynamics residuals by x_scale.

Parameters of the NLP (set per solve, no rebuild): x0, w, x_ref, u_ref, u_prev, p_m, and with
``q_parameter = True`` also q, the diagonal of Q (nx,) (gain-scheduled weights: the stage cost
then reads dt [sum_i q_i (xm - xm*)_i^2 + (u - u*)' R (u - u*)]; Q given to the constructor must
be diagonal and is the default q of ``solve``).  Off (default): Q is a constant of the NLP and
the NLP is the one without the option, expression for expression.

API
    prob = TranscriptionProblem(model, horizon_steps N, dt, control_steps Nc=None, Q=None,
                                R=None, P=None, defect=None, solver="ipopt" | "sqp" | "rti",
                                solver_options=None, max_iter=None, time_budget_s=None,
                                jit=False, warm_start="primal" | "primal-dual",
                                q_parameter=False)
    (rti: real-time iterations, cosim.controllers.mpc.rti.RTISolver; jit: the NLP's
    functions compiled to C, cached by content, cosim.controllers.mpc.jit.compile_c)
    (Q, R, P: matrices or diagonals; None Q/R = identity, None P = no terminal cost.
    solver_options: "sqp": {"qpsol": "qrqp" | "osqp" | ..., "qpsol_options": {...}, any
    sqpmethod option}; "ipopt": {"ipopt": {...ipopt options}, any nlpsol option}; "rti":
    {"rti": {"qpsol", "qpsol_options", "steps", "tol", "rescue": "ipopt" | None, "condense":
    true | false (the states eliminated through the dynamics rows, a dense QP in the controls
    for e.g. qpsol "daqp" or "qpoases"), "accept": kappa (default 0.5, RTI_ACCEPT) | false (off),
    "accept_tol" (1e-8), "accept_steps" (2) (the acceptance test, RTISolver), "accept_kkt":
    TOL | none (default none: off; set, the scaled KKT residual of the NLP at the iterate must be
    <= TOL instead, RTISolver.kkt), "accept_hessian": "gauss-newton" (default) | "exact" (the
    further steps Newton-SQP with the Lagrangian's Hessian; with condense and accept_kkt),
    "accept_indefinite": "gauss-newton" (default) | "contraction" (where the reduced Hessian is
    indefinite: a Gauss-Newton step, or the contraction test instead of the KKT test),
    "bound_push": kappa | none (default none: off; the guess moved into the interior of its
    bounds by IPOPT's starting-point rule before the steps, cosim.controllers.mpc.rti.push_from_bounds)},
    "ipopt": {...
    the rescue solver's ipopt options}}.)
    sol = prob.solve(x0, w, x_ref, u_ref, u_prev, p_m, warm=None, q=None)   # -> Solution
    (q: the diagonal of Q, nx values, with q_parameter = True; None: the constructor's Q)
    sol.x (N+1, nx), sol.u (N, nu), sol.status, sol.success, sol.solve_time_s, sol.iterations,
    sol.cost;  sol.shifted(m) -> Solution moved m grid steps ahead (warm start)
    prob.shift(sol, m) -> the same, with warm_start = "primal-dual" also the multipliers
    (IPOPT then starts from them: warm_start_init_point, WARM_IPOPT)
    midpoint_defect(f, xk, xk1, uk, w, dt) -> x_{k+1} - x_k - dt f(xm, u_k, w)   (public helper)

x_ref may be (nx,) or a trajectory (N+1, nx); u_ref (nu,) or (N, nu).  Solver "sqp" is CasADi's
sqpmethod (qpsol from solver_options["qpsol"], default "qrqp", CasADi's sparse active-set QP
solver; "osqp" and "qpoases" also work but were 10-500x slower on the pendulum; "hpipm" and the
"fatrop" NLP solver need explicit stage dynamics x_{k+1} = F(x_k, u_k), which the implicit
mid-point residual is not: fatrop is rejected with a ValueError) with the exact Hessian (no
convexification).  Solver "rti": real-time iterations (Diehl et al. 2005): one Gauss-Newton QP
step from the warm start per solve (converged iterations without one), accepted when it removes
at least half of the guess's constraint residual (otherwise up to 2 further steps;
``prob.rti_counts``), IPOPT from the same guess when the QP fails or the step is still not
accepted (``prob.rescues`` counts those).  The fatrop route is the same NLP in
explicit-stage form (the mid-point state a stage variable, the previous control a state for the
rate bounds): ``cosim.controllers.mpc.stage_problem.StageProblem``, which ``nmpc_problem(...,
solver="fatrop")`` and the NMPC controllers build.  A solve that exceeds
``time_budget_s`` (wall time) is reported as failed.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from typing import Callable

import casadi as ca
import numpy as np

from cosim.controllers.mpc.solvers import make_solver
from cosim.models.arrays import trajectory, vector, weight_matrix


def midpoint_defect(f: Callable, xk, xk1, uk, w, dt: float):
    """Implicit mid-point residual  x_{k+1} - x_k - dt f((x_k + x_{k+1})/2, u_k, w)  (nx,)."""
    return xk1 - xk - dt * f(0.5 * (xk + xk1), uk, w)


@dataclass
class Solution:
    """One NLP solution: x (N+1, nx), u (N, nu); status text; success flag; wall time (s)."""

    x: np.ndarray
    u: np.ndarray
    status: str
    success: bool
    solve_time_s: float
    iterations: int
    cost: float = float("nan")
    lam_x: np.ndarray | None = field(default=None, repr=False)
    lam_g: np.ndarray | None = field(default=None, repr=False)

    def shifted(self, m: int) -> "Solution":
        """The trajectories moved m grid steps ahead, the tail repeated (warm start)."""
        m = int(max(m, 0))
        if m == 0:
            return self
        N = self.u.shape[0]
        m = min(m, N)
        x = np.vstack([self.x[m:], np.repeat(self.x[-1:], m, axis=0)])
        u = np.vstack([self.u[m:], np.repeat(self.u[-1:], m, axis=0)])
        return replace(self, x=x, u=u, lam_x=None, lam_g=None)


class TranscriptionProblem:
    """NMPC NLP built once for ``model`` (a cosim.models.reduced.ReducedModel); see module docstring.

    N: grid intervals over the prediction window; dt: grid step (s); Nc: free control intervals
    (control horizon Tc = Nc dt, default N); Q (nx, nx) / R (nu, nu): weights (vector = diagonal);
    P: terminal weight (nx, nx) or None; defect: DefectNetwork bound to the model, or None;
    q_parameter: the diagonal of Q an NLP parameter (``solve(..., q=)``), Q then diagonal.
    """

    def __init__(self, model, horizon_steps: int, dt: float, control_steps: int | None = None,
                 Q=None, R=None, P=None, defect=None, solver: str = "ipopt",
                 solver_options: dict | None = None, max_iter: int | None = None,
                 time_budget_s: float | None = None, jit: bool = False,
                 warm_start: str = "primal", q_parameter: bool = False):
        self.model = model
        N = self.N = int(horizon_steps)
        Nc = self.Nc = N if control_steps is None else int(control_steps)
        if N < 1 or not (1 <= Nc <= N):
            raise ValueError(f"need horizon_steps >= 1 and 1 <= control_steps <= horizon_steps, "
                             f"got N = {N}, Nc = {Nc}")
        self.dt = float(dt)
        if not self.dt > 0:
            raise ValueError(f"dt must be positive, got {dt}")
        nx, nu = self.nx, self.nu = model.nx, model.nu
        self.nw = model.nw
        self.Q = weight_matrix(Q, nx, "Q")
        self.R = weight_matrix(R, nu, "R")
        self.P = None if P is None else weight_matrix(P, nx, "P")
        self.q_parameter = bool(q_parameter)
        if self.q_parameter and np.count_nonzero(self.Q - np.diag(np.diag(self.Q))):
            raise ValueError("q_parameter = True schedules the diagonal of Q: Q must be diagonal")
        self._q_sym = ca.SX.sym("q", nx) if self.q_parameter else None
        self.defect = defect
        self.n_pm = 0 if defect is None else defect.n_params
        if defect is not None and defect.defect_idx is None:
            raise ValueError("defect network is not bound to the model: use "
                             "DefectNetwork.for_model(model, ...) or net.augment(model)")
        self.solver_name = solver
        self.time_budget_s = time_budget_s
        self.jit = bool(jit)
        if warm_start not in ("primal", "primal-dual"):
            raise ValueError(f"warm_start must be 'primal' or 'primal-dual', got {warm_start!r}")
        self.warm_start = warm_start
        self._build(solver, dict(solver_options or {}), max_iter)

    # --- construction -------------------------------------------------------------------------
    def _parameter_symbols(self):
        """Symbols x0, w, x_ref (nx, N+1), u_ref (nu, N), u_prev, p_m and their stack, the NLP
        parameter vector (the layout of ``parameters``; with ``q_parameter`` the diagonal of Q,
        ``self._q_sym``, last)."""
        N, nx, nu = self.N, self.nx, self.nu
        x0, w = ca.SX.sym("x0", nx), ca.SX.sym("w", self.nw)
        xr, ur = ca.SX.sym("x_ref", nx, N + 1), ca.SX.sym("u_ref", nu, N)
        up, pm = ca.SX.sym("u_prev", nu), ca.SX.sym("p_m", self.n_pm)
        q = [] if self._q_sym is None else [self._q_sym]
        return x0, w, xr, ur, up, pm, ca.vertcat(x0, w, ca.vec(xr), ca.vec(ur), up, pm, *q)

    def _stage_cost(self, xm, u, k, xr, ur):
        """dt [(xm - xm*_k)' Q (..) + (u - u*_k)' R (..)] of interval k, xm its mid-point state and
        xm*_k = (x*_k + x*_{k+1}) / 2 (the objective of every form of this NLP); Q is the
        parameter diag(q) with ``q_parameter``."""
        ex = xm - 0.5 * (xr[:, k] + xr[:, k + 1])
        eu = u - ur[:, k]
        qx = (ca.bilin(ca.DM(self.Q), ex, ex) if self._q_sym is None
              else ca.dot(self._q_sym, ex * ex))
        return self.dt * (qx + ca.bilin(ca.DM(self.R), eu, eu))

    def _terminal_cost(self, xN, xr):
        """(x_N - x*_N)' P (x_N - x*_N), 0 without P."""
        if self.P is None:
            return 0
        eN = xN - xr[:, self.N]
        return ca.bilin(ca.DM(self.P), eN, eN)

    def _build(self, solver, opts, max_iter):
        m, N, Nc, dt = self.model, self.N, self.Nc, self.dt
        nx, nu = self.nx, self.nu
        xs, us = ca.DM(m.x_scale), ca.DM(m.u_scale)
        x0, w, xr, ur, up, pm, params = self._parameter_symbols()

        f = m.f
        net = self.defect
        rate_bounded = bool(np.any(np.isfinite(m.du_lb)) or np.any(np.isfinite(m.du_ub)))

        z, z_lb, z_ub = [], [], []          # decision variables (scaled), stage-wise
        g, g_lb, g_ub = [], [], []
        self._u_pos, self._x_pos = [], []    # offsets of u_k (k < Nc) and x_{k+1} in z
        self._dyn_rows: list[int] = []       # rows of g holding the dynamics residuals
        X = [x0]
        U = []
        off = 0
        J = 0
        for k in range(N):
            if k < Nc:
                uk_s = ca.SX.sym(f"u{k}", nu)
                z.append(uk_s); z_lb.append(m.u_lb / m.u_scale); z_ub.append(m.u_ub / m.u_scale)
                self._u_pos.append(off); off += nu
                uk = uk_s * us
            else:
                uk = U[Nc - 1]
            U.append(uk)
            xk1_s = ca.SX.sym(f"x{k + 1}", nx)
            z.append(xk1_s); z_lb.append(m.x_lb / m.x_scale); z_ub.append(m.x_ub / m.x_scale)
            self._x_pos.append(off); off += nx
            xk, xk1 = X[k], xk1_s * xs
            X.append(xk1)
            if net is None:
                fk = f
            else:
                xdot_k = (xk1 - xk) / dt
                fk = (lambda xm, u_, w_, _xd=xdot_k:
                      f(xm, u_, w_) + net.defect_full(_xd, xm, u_, pm))
            ng = sum(len(b) for b in g_lb)
            self._dyn_rows.extend(range(ng, ng + nx))
            g.append(midpoint_defect(fk, xk, xk1, uk, w, dt) / xs)
            g_lb.append(np.zeros(nx)); g_ub.append(np.zeros(nx))
            if rate_bounded and k < Nc:
                u_before = up if k == 0 else U[k - 1]
                g.append((uk - u_before) / dt / us)
                g_lb.append(m.du_lb / m.u_scale); g_ub.append(m.du_ub / m.u_scale)
            J += self._stage_cost(0.5 * (xk + xk1), uk, k, xr, ur)
        J += self._terminal_cost(X[N], xr)

        Z = ca.vertcat(*z)
        G = ca.vertcat(*g)
        self._nz = Z.numel()
        self._lbz, self._ubz = np.concatenate(z_lb), np.concatenate(z_ub)
        self._lbg, self._ubg = np.concatenate(g_lb), np.concatenate(g_ub)
        # finite bounds only where given (solvers treat +-inf as free)
        self._traj = ca.Function("traj", [Z, params],
                                 [ca.horzcat(*X).T, ca.horzcat(*U).T, J])
        nlp = self.nlp = {"x": Z, "p": params, "f": J, "g": G}
        self._solver = self._make_solver(solver, nlp, opts, max_iter, N, nx, nu)

    def _make_solver(self, solver, nlp, opts, max_iter, N, nx, nu):
        condense = (np.concatenate([np.arange(k, k + nx) for k in self._x_pos]),
                    np.array(self._dyn_rows))
        return make_solver(solver, nlp, opts, max_iter=max_iter, time_budget_s=self.time_budget_s,
                           warm_start=self.warm_start, jit=self.jit, condense_layout=condense,
                           variables=self.variable_indices())

    def variable_indices(self) -> dict:
        """{state or control name: its indices in the decision vector} (every stage)."""
        m = self.model
        out = {n: [o + i for o in self._x_pos] for i, n in enumerate(m.state_names)}
        out.update({n: [o + i for o in self._u_pos] for i, n in enumerate(m.control_names)})
        return out

    def shift(self, sol: Solution, m: int) -> Solution:
        """``sol`` moved m grid steps ahead for a warm start: ``sol.shifted(m)``, and with
        ``warm_start = "primal-dual"`` (and control_steps = horizon_steps, so that every stage has
        the same variables and constraints) its multipliers moved by m stages, the last stage's
        repeated."""
        out = sol.shifted(m)
        if (self.warm_start != "primal-dual" or self.Nc != self.N or m <= 0
                or sol.lam_x is None or sol.lam_g is None):
            return out
        m = min(int(m), self.N)
        nzs, ngs = self._nz // self.N, self._lbg.size // self.N
        lx = np.concatenate([sol.lam_x[m * nzs:], np.tile(sol.lam_x[-nzs:], m)])
        lg = np.concatenate([sol.lam_g[m * ngs:], np.tile(sol.lam_g[-ngs:], m)])
        return replace(out, lam_x=lx, lam_g=lg)

    @property
    def rescues(self) -> int:
        """Solves handed to a rescue solver: real-time iterations whose QP failed, or
        primal-dual warm-started IPOPT solves that failed (0 for other solvers)."""
        return int(getattr(self._solver, "rescues", 0))

    @property
    def rti_counts(self) -> dict:
        """Real-time iterations that failed the acceptance test (``rejected``) and the further
        Gauss-Newton steps taken after them (``extra_iterations``); with the KKT test also the
        median / 95th percentile of the KKT residual after the first step (``kkt_median``,
        ``kkt_p95``); empty for other solvers."""
        if self.solver_name != "rti":
            return {}
        rti = getattr(self._solver, "main", self._solver)
        out = {"rejected": int(getattr(rti, "rejected", 0)),
               "extra_iterations": int(getattr(rti, "extra_iterations", 0)),
               "guarded": int(getattr(rti, "guarded", 0))}
        if getattr(rti, "exact", False):
            out["indefinite"] = int(rti.indefinite)
            out["contraction_accepted"] = int(rti.contraction_accepted)
        kkt = getattr(rti, "kkt_values", [])
        if kkt:                              # the KKT test's residual after one step
            out.update(kkt_median=float(np.median(kkt)),
                       kkt_p95=float(np.percentile(kkt, 95)))
        return out

    # --- solving ------------------------------------------------------------------------------
    def parameters(self, x0, w, x_ref, u_ref, u_prev, p_m, q=None) -> np.ndarray:
        """The NLP parameter vector for these values (shapes as in ``solve``)."""
        N, nx, nu, nw = self.N, self.nx, self.nu, self.nw
        x0 = vector(x0, nx, "x0")
        w = vector([] if w is None else w, nw, "w")
        xr = trajectory(x_ref, N + 1, nx, "x_ref")
        ur = trajectory(u_ref, N, nu, "u_ref")
        up = vector(u_prev, nu, "u_prev")
        pm = vector([] if p_m is None else p_m, self.n_pm, "p_m")
        if not self.q_parameter:
            if q is not None:
                raise ValueError("q (scheduled weights) given, but the NLP was built with "
                                 "constant weights (q_parameter = False)")
            return np.concatenate([x0, w, xr.ravel(), ur.ravel(), up, pm])
        qd = np.diag(self.Q) if q is None else vector(q, nx, "q")
        return np.concatenate([x0, w, xr.ravel(), ur.ravel(), up, pm, qd])

    def initial_guess(self, x0, u_prev, warm: Solution | None) -> np.ndarray:
        """Scaled decision vector from ``warm`` (its x[1:], u[:Nc]) or constant x0 / u_prev."""
        m = self.model
        z = np.empty(self._nz)
        if warm is None:
            xw = np.repeat(np.reshape(x0, (1, -1)), self.N + 1, axis=0)
            uw = np.repeat(np.reshape(u_prev, (1, -1)), self.N, axis=0)
        else:
            xw, uw = warm.x, warm.u
        for k, o in enumerate(self._u_pos):
            z[o:o + self.nu] = uw[k] / m.u_scale
        for k, o in enumerate(self._x_pos):
            z[o:o + self.nx] = xw[k + 1] / m.x_scale
        return np.clip(z, self._lbz, self._ubz)

    def solve(self, x0, w=None, x_ref=None, u_ref=None, u_prev=None, p_m=None,
              warm: Solution | None = None, q=None) -> Solution:
        """Solve for measured state x0 (nx,), disturbances w (nw,), references x_ref ((nx,) or
        (N+1, nx), default 0), u_ref ((nu,) or (N, nu), default 0), previous control u_prev
        (nu,) (default u_ref[0]) and network parameters p_m; warm: initial guess; q: the
        diagonal of Q (nx,), only with ``q_parameter`` (None: the constructor's)."""
        x_ref = np.zeros(self.nx) if x_ref is None else x_ref
        u_ref = np.zeros(self.nu) if u_ref is None else u_ref
        if u_prev is None:
            u_prev = trajectory(u_ref, self.N, self.nu, "u_ref")[0]
        p = self.parameters(x0, w, x_ref, u_ref, u_prev, p_m, q)
        z0 = self.initial_guess(np.asarray(x0, float), np.asarray(u_prev, float), warm)
        args = dict(x0=z0, p=p, lbx=self._lbz, ubx=self._ubz, lbg=self._lbg, ubg=self._ubg)
        if warm is not None and warm.lam_x is not None:
            args.update(lam_x0=warm.lam_x, lam_g0=warm.lam_g)
        if self.solver_name == "rti":      # one real-time iteration from a warm start
            args["single_step"] = warm is not None
        t0 = time.perf_counter()
        try:
            r = self._solver(**args)
            err = None
        except RuntimeError as e:       # solvers that still raise on failure
            r, err = None, str(e).splitlines()[-1] if str(e) else "solver error"
        elapsed = time.perf_counter() - t0
        stats = self._solver.stats()
        if r is None:
            nan_x = np.full((self.N + 1, self.nx), np.nan)
            return Solution(nan_x, np.full((self.N, self.nu), np.nan), err, False, elapsed,
                            int(stats.get("iter_count", 0)))
        zopt = np.array(r["x"]).reshape(-1)
        X, U, J = self._traj(zopt, p)
        X, U = np.array(X), np.array(U)
        success = bool(stats.get("success", False)) and bool(np.all(np.isfinite(zopt)))
        status = str(stats.get("return_status", "unknown"))
        if self.time_budget_s is not None and elapsed > self.time_budget_s:
            success = False
            status = f"time budget exceeded ({elapsed:.3g} s > {self.time_budget_s} s)"
        return Solution(X, U, status, success, elapsed, int(stats.get("iter_count", 0)), float(J),
                        np.array(r["lam_x"]).reshape(-1), np.array(r["lam_g"]).reshape(-1))


#: default contraction factor kappa of the real-time iteration's acceptance test
