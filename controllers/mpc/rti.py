"""Real-time iterations of the transcription NMPC (``cosim.controllers.mpc.transcription``).

``RTISolver``  real-time iterations (Diehl, Bock, Schloeder, Findeisen, Nagy, Allgoewer 2002,
               J. Process Control 12:577-585; Diehl, Bock, Schloeder 2005, SIAM J. Control
               Optim. 43(5):1714-1736): at every sample ONE Gauss-Newton SQP step from the shifted
               previous solution, the new measured state entering through the NLP parameters
               (initial-value embedding); the QP is solved by a CasADi ``conic`` plugin
               (``qrqp`` by default).  Without a warm start (first sample, after a failure) the
               same Gauss-Newton SQP is iterated to convergence, so that the first solve is the
               NLP's optimum.  Gauss-Newton: the QP Hessian is the cost's Hessian (the cost is a
               sum of squares of linear maps of the scaled variables, so it is exact for the
               cost and ignores the constraints' curvature); no multipliers are needed.
               Acceptance tests of a step: Bock's contraction of the constraint residual
               (``accept``) or the NLP's scaled KKT residual (``accept_kkt``, ``kkt``), with
               Gauss-Newton or exact-Hessian (Newton-SQP) further steps.
The compiled functions come from ``cosim.controllers.mpc.jit``; the choice of solver from
``cosim.controllers.mpc.solvers``.
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from cosim.controllers.mpc.condensing import Condensing, complementarity, wrong_sign
from cosim.controllers.mpc.jit import compiled_function


@dataclass
class _Iterate:
    """One call's iteration: the iterate z and multipliers, the step count ``it``, the cost J,
    the outcome (status, ok, qp_ok), the acceptance test (kkt, test, bound, accepted, r_last:
    the last tested residual, indefinite: ended by an indefinite exact Hessian)."""

    z: np.ndarray
    lam_x: np.ndarray
    lam_g: np.ndarray
    kkt: bool
    test: bool
    bound: float | None
    it: int = 0
    J: float = np.nan
    status: str = "max_iter"
    ok: bool = False
    qp_ok: bool = True
    accepted: bool = False
    r_last: float = np.nan
    indefinite: bool = False


class RTISolver:
    """Gauss-Newton SQP on the NLP ``{"x": z, "p": p, "f": J, "g": g}`` (CasADi SX), called like a
    CasADi nlpsol: ``solver(x0=, p=, lbx=, ubx=, lbg=, ubg=, single_step=)`` -> dict x, f,
    lam_x, lam_g; ``stats()`` -> success, iter_count, return_status.

    single_step True: at most ``steps`` QP steps from x0, fewer when converged (1: a real-time
    iteration; success = the QPs solved and the steps are finite).  False: steps until max |dz| <= tol (success) or max_iter steps.
    qpsol: a CasADi conic plugin ("qrqp", "osqp", "daqp", "qpoases", ...); jit: compile the
    linearisation function (``compiled_function``).  condense: None (the sparse QP in all
    variables) or (ix, eq): eliminate the variables ``ix`` through the equality rows ``eq``
    (``Condensing``) and solve the dense QP in the others -- the same step.  A failed Gauss-Newton step (an infeasible
    linearisation, typically a state bound the measured state makes unreachable to first
    order) is reported as such; ``RescuedSolver`` adds a rescue solver.

    Acceptance test of a real-time iteration (``accept`` = kappa, None: off): the step is a good
    approximation of the NLP's solution only inside the region where the Gauss-Newton iteration
    contracts (the local contraction condition of Newton-type methods, Bock's kappa condition;
    Diehl, Bock and Schloeder 2005).  The cheap
    check is the nonlinear constraint residual r(z) = max bound violation of g(z) (the scaled
    dynamics / mid-point equalities): the iterate after the step is accepted when
    r(z_k) <= max(kappa r(z_0), accept_tol), z_0 the shifted guess -- the step removed at least
    the fraction 1 - kappa of the guess's infeasibility (scale-free), or the residual is below
    the absolute tolerance ``accept_tol`` of the scaled NLP (the rescue IPOPT's tol).  Otherwise
    up to ``accept_steps`` further Gauss-Newton steps are taken from it, each tested the same
    way; still not accepted: the solve fails ("not accepted"), so that ``RescuedSolver`` hands it
    to the rescue.  ``rejected`` counts the steps that failed the test, ``extra_iterations`` the
    further steps taken.

    KKT acceptance (``accept_kkt`` = TOL, None: off; replaces the constraint-residual test when
    set): the iterate after a step is accepted when the scaled KKT residual of the NLP at it
    (``kkt``: stationarity of the Lagrangian with the QP's multipliers, primal infeasibility of
    g and of the bounds, complementarity; IPOPT's scaled optimality error E_0) is <= TOL --
    the step is then a solution of the NLP to TOL, not only a contraction of the constraint
    residual.  Otherwise further steps and the rescue as above.  ``kkt_values`` holds the
    residual after the first tested step of every call (the accuracy of one real-time
    iteration, for the statistics).  ``accept_hessian``: the further steps are Gauss-Newton
    steps ("gauss-newton", default) or Newton-SQP steps with the Lagrangian's exact Hessian and
    the previous step's multipliers ("exact", condensed path only: ``_exact_step``) -- the
    Gauss-Newton iteration contracts only linearly (by about 0.3 per step on the turbine's
    NLPs, its multipliers reaching 1e2-1e3), so that it rarely reaches a KKT tolerance in a few
    steps; Newton's does quadratically.  ``accept_indefinite``: where the reduced exact Hessian
    is not positive definite (Newton's local convergence needs it), a Gauss-Newton step
    ("gauss-newton", default) or no further step and Bock's contraction test on the iterate
    instead of the KKT test ("contraction"; ``contraction_accepted`` counts the iterates it
    accepted).

    Bound guard (``guard``: indices of z, None: off): when a guarded variable of the
    accepted iterate lies on one of its finite bounds (within ``guard_tol``, scaled), the solve
    is reported failed ("guarded bound active"), so that ``RescuedSolver`` re-solves that
    sample with its converged interior-point rescue from the same guess (``guarded`` counts
    them).  A Gauss-Newton (or Newton) step cannot leave a KKT point that has the bound active
    with a positive multiplier, even where the NLP's optimum lies off the bound (the turbine's
    pitch at 0 rad below the Cp maximum, ``bound_push`` below); an interior point started
    pushed off the bounds can.  The guard costs one rescue per sample on the bound and nothing
    elsewhere; the next sample's real-time iteration starts from the rescue's solution.

    ``bound_push`` (kappa, None: off): before the steps the guess is moved into the interior of
    its bounds by IPOPT's starting-point rule (``push_from_bounds``; IPOPT's default 0.01 in
    the scaled variables).  A guess ON a bound whose linearisation points the wrong way is a
    Gauss-Newton fixed point and, if the bound's multiplier is positive, a KKT point the steps
    never leave: on the turbine the pitch at its 0 rad bound, where the reduced model's rotor
    acceleration rises with pitch (it falls beyond about 0.009 rad), so the iteration keeps
    "do not pitch" through a gust (README, Speed: "the real-time iteration trapped at the pitch bound"); IPOPT, pushed off the bound, finds
    the pitching optimum from the same guess.
    """

    def __init__(self, nlp: dict, qpsol: str = "qrqp", qpsol_options: dict | None = None,
                 max_iter: int = 50, tol: float = 1e-9, jit: bool = False, steps: int = 1,
                 condense: tuple | None = None, accept: float | None = None,
                 accept_tol: float = 1e-8, accept_steps: int = 2,
                 accept_kkt: float | None = None, accept_hessian: str = "gauss-newton",
                 accept_indefinite: str = "gauss-newton", bound_push: float | None = None,
                 guard=None, guard_tol: float = 1e-7):
        z, p, J, g = nlp["x"], nlp["p"], nlp["f"], nlp["g"]
        _check_options(bound_push, accept_hessian, accept_indefinite, condense, accept_kkt)
        self.guard = None if guard is None else np.asarray(guard, int).reshape(-1)
        self.guard_tol, self.guarded = float(guard_tol), 0
        self.bound_push = None if bound_push in (None, False) else float(bound_push)
        H = ca.hessian(J, z)[0]
        A = ca.jacobian(g, z)
        lin = ca.Function("rti_lin", [z, p], [ca.gradient(J, z), g, A, H, J])
        self.lin = compiled_function(lin) if jit else lin
        self.accept = None if accept is None else float(accept)
        gf = ca.Function("rti_g", [z, p], [g])           # the acceptance test's residual
        self.g = compiled_function(gf) if jit and self.accept is not None else gf
        self.accept_tol, self.accept_steps = float(accept_tol), max(int(accept_steps), 0)
        self.accept_kkt = None if accept_kkt is None else float(accept_kkt)
        self.rejected = self.extra_iterations = 0
        self.kkt_values: list[float] = []
        lam = ca.SX.sym("lam_g", g.numel())   # the gradient of the Lagrangian and g at (z, p)
        self._kkt = ca.Function("rti_kkt", [z, p, lam], [ca.gradient(J + ca.dot(lam, g), z), g])
        if jit and self.accept_kkt is not None:
            self._kkt = compiled_function(self._kkt)
        self.exact = accept_hessian == "exact"
        self.indefinite = self.contraction_accepted = 0
        self.accept_indefinite = accept_indefinite
        opts = _qp_options(qpsol, qpsol_options, sparse=condense is None)
        self.max_iter, self.tol, self.steps = int(max_iter), float(tol), max(int(steps), 1)
        self._stats = {"success": False, "iter_count": 0, "return_status": "not solved"}
        self._cond = None
        if condense is None:
            self.qp = ca.conic("rti_qp", qpsol, {"h": H.sparsity(), "a": A.sparsity()}, opts)
        else:
            self._cond = Condensing(self.lin, z.numel(), p.numel(), g.numel(), *condense)
            self._qpsol, self._qp_opts, self.qp = qpsol, opts, None
        self._last_qp = self.qp
        if self.exact:   # the same linearisation with the Lagrangian's Hessian, p_ext = (p, lam_g)
            HL = ca.hessian(J + ca.dot(lam, g), z)[0]
            linx = ca.Function("rti_lin_exact", [z, ca.vertcat(p, lam)],
                               [ca.gradient(J, z), g, A, HL, J])
            linx = compiled_function(linx) if jit else linx
            self._condx = Condensing(linx, z.numel(), p.numel() + g.numel(), g.numel(),
                                     *condense)
            self._qpx = None

    def stats(self) -> dict:
        return dict(self._stats)

    def __call__(self, x0, p, lbx, ubx, lbg, ubg, lam_x0=None, lam_g0=None,
                 single_step: bool = False) -> dict:
        z = np.array(x0, float).reshape(-1)
        lbx, ubx = np.asarray(lbx, float), np.asarray(ubx, float)
        if self.bound_push is not None:
            z = push_from_bounds(z, lbx, ubx, self.bound_push)
        lbg, ubg = np.asarray(lbg, float), np.asarray(ubg, float)
        lam_x = np.zeros(z.size) if lam_x0 is None else np.asarray(lam_x0, float)
        lam_g = np.zeros(lbg.size) if lam_g0 is None else np.asarray(lam_g0, float)
        n = self.steps if single_step else self.max_iter
        kkt = single_step and self.accept_kkt is not None
        test = kkt or (single_step and self.accept is not None)
        bounds = self._acceptance_bounds(kkt, test, z, p, lbg, ubg)
        if test:
            n += self.accept_steps
        run = _Iterate(z=z, lam_x=lam_x, lam_g=lam_g, kkt=kkt, test=test, bound=bounds[0])
        self._iterate(run, n, p, lbx, ubx, lbg, ubg, bounds[1])
        it, ok, status = run.it, run.ok, run.status
        if test and it > self.steps:
            self.extra_iterations += it - self.steps
        if test and run.qp_ok and not ok and not run.accepted:
            status = (f"not accepted: {'KKT' if kkt and not run.indefinite else 'constraint'} "
                      f"residual {run.r_last:.3g} > {run.bound:.3g} after {it} Gauss-Newton steps"
                      + (" (reduced Hessian indefinite)" if run.indefinite else ""))
        elif single_step and run.qp_ok and not ok:
            status, ok = "real-time iteration", True
        if ok and self.guard is not None and self._on_guarded_bound(run.z, lbx, ubx):
            self.guarded += 1
            status, ok = "guarded bound active", False
        self._stats = {"success": ok, "iter_count": it, "return_status": status}
        return {"x": run.z, "f": float(run.J), "lam_x": run.lam_x, "lam_g": run.lam_g}

    def _acceptance_bounds(self, kkt: bool, test: bool, z, p, lbg, ubg):
        """(bound of the acceptance test, bound of the contraction fallback of an indefinite
        exact Hessian); None where unused."""
        bound = bound0 = None
        if kkt:
            bound = self.accept_kkt
            if self.exact and self.accept_indefinite == "contraction":   # the fallback's bound
                bound0 = max((0.5 if self.accept is None else self.accept)
                             * self.residual(z, p, lbg, ubg), self.accept_tol)
        elif test:
            bound = max(self.accept * self.residual(z, p, lbg, ubg), self.accept_tol)
        return bound, bound0

    def _iterate(self, run: "_Iterate", n: int, p, lbx, ubx, lbg, ubg, bound0) -> None:
        """Up to n QP steps from ``run.z``, updating ``run``: stopped by a failed QP, a step
        below ``tol`` (converged) or an accepted iterate (the acceptance test after step
        ``steps`` and every further one)."""
        step = self._sparse_step if self._cond is None else self._condensed_step
        for it in range(1, n + 1):
            run.it = it
            if run.test and self.exact and it > self.steps:   # Newton-SQP steps after a rejection
                r, run.J = self._exact_step(run.z, p, lbx, ubx, lbg, ubg, run.lam_g)
                if r is None:     # indefinite, "contraction": the iterate judged by Bock's test
                    run.it, run.indefinite = it - 1, True
                    run.r_last = self.residual(run.z, p, lbg, ubg)
                    run.accepted = run.r_last <= bound0
                    self.contraction_accepted += int(run.accepted)
                    run.bound = bound0
                    return
            else:
                r, run.J = step(run.z, p, lbx, ubx, lbg, ubg, run.lam_x, run.lam_g)
            dz = r["x"]
            qs = self._last_qp.stats()
            if not (qs.get("success", False) and np.all(np.isfinite(dz))):
                run.status, run.qp_ok = f"QP failed: {qs.get('return_status', '?')}", False
                return
            run.z = run.z + dz
            run.lam_x, run.lam_g = r["lam_x"], r["lam_a"]
            if np.max(np.abs(dz), initial=0.0) <= self.tol:
                run.status, run.ok = "converged", True
                return
            if run.test and it >= self.steps:   # the acceptance test at the iterate after step it
                if run.kkt:
                    run.r_last = self.kkt(run.z, p, lbx, ubx, lbg, ubg, run.lam_x, run.lam_g)
                    if it == self.steps:
                        self.kkt_values.append(run.r_last)
                else:
                    run.r_last = self.residual(run.z, p, lbg, ubg)
                run.accepted = run.r_last <= run.bound
                if run.accepted:
                    return
                if it == self.steps:
                    self.rejected += 1

    def _on_guarded_bound(self, z, lbx, ubx) -> bool:
        """True when a guarded variable (``guard``) of the iterate z lies within ``guard_tol``
        (scaled) of one of its finite bounds."""
        i = self.guard
        return bool(np.any((z[i] - lbx[i] <= self.guard_tol) | (ubx[i] - z[i] <= self.guard_tol)))

    def residual(self, z, p, lbg, ubg) -> float:
        """Nonlinear constraint residual at z: the largest bound violation of g(z, p) (scaled)."""
        gv = np.array(self.g(z, p)).reshape(-1)
        return float(np.max(np.maximum(lbg - gv, gv - ubg), initial=0.0))

    def kkt(self, z, p, lbx, ubx, lbg, ubg, lam_x, lam_g, parts: bool = False):
        """Scaled KKT residual of the NLP  min f(z, p)  s.t.  lbg <= g(z, p) <= ubg,
        lbx <= z <= ubx  at the iterate z (nz,) with the multipliers lam_x (nz,), lam_g (ng,)
        (CasADi's signs: L = f + lam_g' g + lam_x' z, lam > 0 pushing on an upper bound):

            E = max( dual / s_d, primal, compl / s_c )

        dual   = max |grad f + dg/dz' lam_g + lam_x| and the multipliers of the wrong sign for
                 their bounds (lam > 0 at an infinite upper bound, lam < 0 at an infinite lower);
        primal = the largest violation of g's bounds and of z's bounds;
        compl  = max over the inequality rows and the bounds of |lam+ (ub - v)| + |lam- (v - lb)|
                 (lam+ = max(lam, 0), lam- = max(-lam, 0); equality rows have none);
        s_d = max(100, (|lam_g|_1 + |lam_x|_1) / (ng + nz)) / 100 and s_c the same over the
        bound and inequality multipliers: IPOPT's scaled optimality error E_0 with
        s_max = 100 (Waechter and Biegler 2006, Math. Program. 106:25-57, eq. 5), the quantity
        IPOPT compares with its ``tol``.  parts: also return (dual, primal, compl, s_d, s_c)."""
        gl, gv = self._kkt(z, p, lam_g)
        gl, gv = np.array(gl).reshape(-1), np.array(gv).reshape(-1)
        z, lam_x, lam_g = (np.asarray(v, float).reshape(-1) for v in (z, lam_x, lam_g))
        lbx, ubx, lbg, ubg = (np.asarray(v, float).reshape(-1) for v in (lbx, ubx, lbg, ubg))
        stat = gl + lam_x
        sign = max(wrong_sign(lam_x, lbx, ubx), wrong_sign(lam_g, lbg, ubg))
        dual = max(float(np.max(np.abs(stat), initial=0.0)), sign)
        primal = max(float(np.max(np.maximum(lbg - gv, gv - ubg), initial=0.0)),
                     float(np.max(np.maximum(lbx - z, z - ubx), initial=0.0)), 0.0)
        cg, ineq = complementarity(lam_g, gv, lbg, ubg)
        cx, _ = complementarity(lam_x, z, lbx, ubx)
        compl = float(np.max(np.concatenate([cg, cx]), initial=0.0))
        s_max = 100.0
        s_d = max(s_max, (np.abs(lam_g).sum() + np.abs(lam_x).sum())
                  / max(lam_g.size + lam_x.size, 1)) / s_max
        s_c = max(s_max, (np.abs(lam_x).sum() + np.abs(lam_g[ineq]).sum())
                  / max(lam_x.size + int(ineq.sum()), 1)) / s_max
        e = max(dual / s_d, primal, compl / s_c)
        return (e, (dual, primal, compl, s_d, s_c)) if parts else e

    def _sparse_step(self, z, p, lbx, ubx, lbg, ubg, lam_x, lam_g):
        """One Gauss-Newton QP step in all variables, warm-started from the multipliers: the
        step dz, its multipliers and the cost."""
        grad, gv, A, H, J = self.lin(z, p)
        gv = np.array(gv).reshape(-1)
        r = self.qp(h=H, g=grad, a=A, lba=lbg - gv, uba=ubg - gv, lbx=lbx - z, ubx=ubx - z,
                    lam_x0=lam_x, lam_a0=lam_g)
        self._last_qp = self.qp
        return ({k: np.array(r[k]).reshape(-1) for k in ("x", "lam_x", "lam_a")}, J)

    def _condensed_step(self, z, p, lbx, ubx, lbg, ubg, lam_x=None, lam_g=None):
        """One Gauss-Newton QP step by condensing: the step dz, its multipliers and the cost
        (the dense QP starts cold: the multipliers are not used)."""
        c = self._cond
        finite = np.isfinite(lbx[c.ix]) | np.isfinite(ubx[c.ix])
        if self.qp is None or not np.array_equal(finite, c.finite):
            c.build(finite)
            self.qp = ca.conic("rti_qp", self._qpsol, {"h": c.hc_sparsity, "a": c.rows_sparsity},
                               self._qp_opts)
        Hc, gc, rows, lo, hi, J = c.condense(z, p, lbx, ubx, lbg, ubg)
        r = self.qp(h=Hc, g=gc, a=rows, lba=lo, uba=hi, lbx=lbx[c.iu] - z[c.iu],
                    ubx=ubx[c.iu] - z[c.iu])
        self._last_qp = self.qp
        dz, lam_x, lam_g = c.expand(z, p, lbg, r["x"], r["lam_a"], r["lam_x"])
        return ({"x": np.array(dz).reshape(-1), "lam_x": np.array(lam_x).reshape(-1),
                 "lam_a": np.array(lam_g).reshape(-1)}, float(J))

    def _exact_step(self, z, p, lbx, ubx, lbg, ubg, lam_g):
        """One Newton-SQP step by condensing: the QP's Hessian is the Lagrangian's,
        grad^2 (f + lam_g' g) at z with the multipliers lam_g of the previous step (the
        constraints' curvature the Gauss-Newton step leaves out: its iteration contracts only
        linearly, this one quadratically near a solution with a positive definite reduced
        Hessian).  When the condensed (reduced) Hessian is not positive definite (no Cholesky
        factor of Hc - 1e-8 max|diag Hc| I), the Gauss-Newton step is taken instead (its Hessian
        is the cost's, positive definite; ``indefinite`` counts those), or with
        ``accept_indefinite = "contraction"`` no step: (None, J) -- the caller then judges the
        iterate by the contraction test (``accept``'s kappa, 0.5 when off) instead of the KKT
        test.  Raising the eigenvalues to a floor instead gave steps of the size of 1 / floor
        far from the solution; mirroring them (|eigenvalues|) rescued 207 of 299 turbulent
        samples against 262 with Gauss-Newton steps.
        The step dz, its multipliers (the expansion's stationarity with the same Hessian) and
        the cost."""
        c = self._condx
        finite = np.isfinite(lbx[c.ix]) | np.isfinite(ubx[c.ix])
        if self._qpx is None or not np.array_equal(finite, c.finite):
            c.build(finite, reuse=True)
            self._qpx = ca.conic("rti_qp_exact", self._qpsol,
                                 {"h": c.hc_sparsity, "a": c.rows_sparsity}, self._qp_opts)
        pe = np.concatenate([np.asarray(p, float).reshape(-1), np.asarray(lam_g, float)])
        Hc, gc, rows, lo, hi, J, *lin = c.condense(z, pe, lbx, ubx, lbg, ubg)
        Hc = np.array(Hc)
        floor = 1e-8 * max(float(np.max(np.abs(np.diag(Hc)), initial=0.0)), 1.0)
        try:                # positive definite (beyond the floor): Cholesky of Hc - floor I
            np.linalg.cholesky(Hc - floor * np.eye(Hc.shape[0]))
        except np.linalg.LinAlgError:
            self.indefinite += 1
            if self.accept_indefinite == "contraction":
                return None, float(J)
            return self._condensed_step(z, p, lbx, ubx, lbg, ubg)
        r = self._qpx(h=Hc, g=gc, a=rows, lba=lo, uba=hi, lbx=lbx[c.iu] - z[c.iu],
                      ubx=ubx[c.iu] - z[c.iu])
        self._last_qp = self._qpx
        dz, lam_x, lam_g = c.expand(*lin, r["x"], r["lam_a"], r["lam_x"])
        return ({"x": np.array(dz).reshape(-1), "lam_x": np.array(lam_x).reshape(-1),
                 "lam_a": np.array(lam_g).reshape(-1)}, float(J))


def _check_options(bound_push, accept_hessian: str, accept_indefinite: str, condense,
                   accept_kkt) -> None:
    """ValueError for an RTISolver option out of its range or a combination it cannot run."""
    if bound_push not in (None, False) and not 0.0 < float(bound_push) <= 0.5:
        raise ValueError(f"rti bound_push must be in (0, 0.5] (IPOPT's bound_frac range), "
                         f"got {bound_push!r}")
    if accept_hessian not in ("gauss-newton", "exact"):
        raise ValueError(f"accept_hessian must be 'gauss-newton' or 'exact', "
                         f"got {accept_hessian!r}")
    if accept_indefinite not in ("gauss-newton", "contraction"):
        raise ValueError(f"accept_indefinite must be 'gauss-newton' or 'contraction', "
                         f"got {accept_indefinite!r}")
    if accept_hessian == "exact" and (condense is None or accept_kkt is None):
        raise ValueError("accept_hessian = 'exact' needs condense and accept_kkt")


def _qp_options(qpsol: str, qpsol_options: dict | None, sparse: bool) -> dict:
    """The conic options: quiet defaults of the known plugins, then the scenario's own."""
    opts = {"error_on_fail": False}
    opts.update({"qrqp": {"print_iter": False, "print_header": False, "print_info": False},
                 "osqp": {"osqp": {"verbose": False, "eps_abs": 1e-9, "eps_rel": 1e-9,
                                   "max_iter": 20000, "polish": True}},
                 "qpoases": {"printLevel": "none", "sparse": sparse}}.get(qpsol, {}))
    opts.update(qpsol_options or {})
    return opts


def push_from_bounds(z, lb, ub, kappa: float) -> np.ndarray:
    """z (n,) moved into the interior of [lb, ub] as IPOPT moves its starting point
    (Waechter and Biegler 2006, Math. Program. 106:25-57, sec. 3.6; options bound_push =
    bound_frac = kappa): at least p = min(kappa max(1, |b|), kappa (ub - lb)) from each finite
    bound b; fixed variables (lb = ub) and free sides untouched."""
    z = np.array(z, float).reshape(-1)
    lb, ub = np.asarray(lb, float).reshape(-1), np.asarray(ub, float).reshape(-1)
    width = np.where(np.isfinite(lb) & np.isfinite(ub), ub - lb, np.inf)
    with np.errstate(invalid="ignore"):
        pl = np.minimum(kappa * np.maximum(1.0, np.abs(lb)), kappa * width)
        pu = np.minimum(kappa * np.maximum(1.0, np.abs(ub)), kappa * width)
    box = width > 0
    fl, fu = np.isfinite(lb) & box, np.isfinite(ub) & box
    lo, hi = np.full(z.shape, -np.inf), np.full(z.shape, np.inf)
    lo[fl] = lb[fl] + pl[fl]             # only finite sides: no inf - inf
    hi[fu] = ub[fu] - pu[fu]
    return np.clip(z, lo, hi)
