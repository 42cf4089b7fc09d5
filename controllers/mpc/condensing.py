"""Condensing of the real-time iteration's Gauss-Newton QP (``cosim.controllers.mpc.rti``) and
the pieces of its scaled KKT residual.

``Condensing``: the states are eliminated through the linearised dynamics, leaving a dense QP in
the controls (Bock and Plitt 1984; Diehl, Bock and Schloeder 2005,
SIAM J. Control Optim. 43(5), sec. 4); ``wrong_sign`` and ``complementarity``: the multiplier sign and complementarity terms of
IPOPT's scaled optimality error (Waechter and Biegler 2006, Math. Program. 106:25-57, eq. 5).
"""
from __future__ import annotations

import casadi as ca
import numpy as np


def wrong_sign(lam, lb, ub) -> float:
    """Largest multiplier of the wrong sign for its bounds: lam > 0 with no upper bound,
    lam < 0 with no lower bound (CasADi's signs)."""
    up = np.where(np.isinf(ub), np.maximum(lam, 0.0), 0.0)
    lo = np.where(np.isinf(lb), np.maximum(-lam, 0.0), 0.0)
    return float(np.max(np.maximum(up, lo), initial=0.0))


def complementarity(lam, v, lb, ub):
    """|lam+ (ub - v)| + |lam- (v - lb)| per inequality row (lb < ub; infinite sides count 0),
    and the mask of those rows."""
    ineq = lb < ub
    dup = np.where(np.isfinite(ub), ub - v, 0.0)
    dlo = np.where(np.isfinite(lb), v - lb, 0.0)
    c = np.abs(np.maximum(lam, 0.0) * dup) + np.abs(np.maximum(-lam, 0.0) * dlo)
    return c[ineq], ineq


class Condensing:
    """Condensing of the Gauss-Newton QP (Bock and Plitt 1984; Diehl et al. 2005, sec. 4): the
    states ``ix`` of the decision vector are eliminated through the equality rows ``eq`` of the
    linearised constraints (the dynamics: A_eq,x dx + A_eq,u du = -g_eq, A_eq,x square and
    invertible), dx = M du + m, leaving a dense QP in the remaining variables ``iu`` whose
    general constraints are the other constraint rows and the finite bounds of the eliminated
    states.  ``expand`` maps its solution back: dz, the bound multipliers, and the equality
    rows' multipliers from the stationarity of the full QP in dx.  One CasADi MX function each
    (the sparse QR of A_eq,x in CasADi's linear solver, no Python loops over stages)."""

    def __init__(self, lin: ca.Function, nz: int, n_p: int, ng: int, ix, eq):
        self.lin, self.nz, self.n_p, self.ng = lin, nz, n_p, ng
        self.ix = np.asarray(ix, int)
        self.eq = np.asarray(eq, int)
        if self.ix.size != self.eq.size:
            raise ValueError("condensing needs as many equality rows as eliminated variables")
        self.iu = np.setdiff1d(np.arange(nz), self.ix)
        self.ineq = np.setdiff1d(np.arange(ng), self.eq)
        self.finite = None

    def build(self, finite: np.ndarray, reuse: bool = False) -> None:
        """The MX functions for the eliminated states whose bounds are finite (``finite``).
        reuse: ``condense`` also returns P, q and the linearisation (grad, A, H), which
        ``expand`` then takes instead of evaluating the linearisation again (for the costlier
        exact-Hessian linearisation)."""
        self.finite, self.reuse = finite.copy(), reuse
        ix, iu, eq, ineq = (list(map(int, v)) for v in (self.ix, self.iu, self.eq, self.ineq))
        fin = [ix[k] for k in np.flatnonzero(finite)]
        z, p = ca.MX.sym("z", self.nz), ca.MX.sym("p", self.n_p)
        lbx, ubx = ca.MX.sym("lbx", self.nz), ca.MX.sym("ubx", self.nz)
        lbg, ubg = ca.MX.sym("lbg", self.ng), ca.MX.sym("ubg", self.ng)
        grad, gv, A, H, J = self.lin(z, p)
        Ax, Au = A[eq, ix], A[eq, iu]
        M = -ca.solve(Ax, Au, "qr")                       # dx = M du + m
        m = ca.solve(Ax, lbg[eq] - gv[eq], "qr")          # equality rows: lbg = ubg
        P = ca.MX(self.nz, len(iu))
        P[iu, :] = ca.MX.eye(len(iu))
        P[ix, :] = M
        q = ca.MX(self.nz, 1)
        q[ix] = m
        Hc = ca.densify(ca.mtimes([P.T, H, P]))
        gc = ca.densify(ca.mtimes(P.T, ca.mtimes(H, q) + grad))
        rows = ca.densify(ca.vertcat(ca.mtimes(A[ineq, :], P), P[fin, :]))
        off = ca.vertcat(ca.mtimes(A[ineq, :], q), q[fin])

        def col(v, idx):                                  # v[idx], (0, 1) when idx is empty
            return v[idx] if idx else ca.MX(0, 1)
        lo = ca.vertcat(col(lbg, ineq) - col(gv, ineq), col(lbx, fin) - col(z, fin)) - off
        hi = ca.vertcat(col(ubg, ineq) - col(gv, ineq), col(ubx, fin) - col(z, fin)) - off
        self.condense = ca.Function("rti_condense", [z, p, lbx, ubx, lbg, ubg],
                                    [Hc, gc, rows, lo, hi, J] + ([P, q, grad, A, H] if reuse
                                                                 else []))
        self.hc_sparsity, self.rows_sparsity = Hc.sparsity(), rows.sparsity()
        du, lam_rows = ca.MX.sym("du", len(iu)), ca.MX.sym("lam_rows", rows.size1())
        lam_u = ca.MX.sym("lam_u", len(iu))
        if reuse:                  # the condensing's P, q and linearisation as inputs
            P, q = ca.MX.sym("P", P.sparsity()), ca.MX.sym("q", q.sparsity())
            grad, A, H = (ca.MX.sym(n, v.sparsity()) for n, v in (("grad", grad), ("A", A),
                                                                  ("H", H)))
            Ax = A[eq, ix]
        dz = ca.mtimes(P, du) + q
        lam_x = ca.MX(self.nz, 1)
        lam_x[iu] = lam_u
        if fin:
            lam_x[fin] = lam_rows[len(ineq):]
        lam_g = ca.MX(self.ng, 1)
        # stationarity in dx: H dz + grad + A' lam_g + lam_x = 0, solved for the equality rows
        if ineq:
            lam_g[ineq] = lam_rows[:len(ineq)]
            rest = ca.mtimes(H, dz) + grad + ca.mtimes(A[ineq, :].T, lam_rows[:len(ineq)]) + lam_x
        else:
            rest = ca.mtimes(H, dz) + grad + lam_x
        lam_g[eq] = -ca.solve(Ax.T, rest[ix], "qr")
        ins = [P, q, grad, A, H] if reuse else [z, p, lbg]
        self.expand = ca.Function("rti_expand", ins + [du, lam_rows, lam_u], [dz, lam_x, lam_g])
