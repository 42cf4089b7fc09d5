"""The one place the NMPC's NLP solver is chosen: ``make_solver`` (an nlpsol-like callable from
an NLP and the scenario's solver name and options) and ``RescuedSolver``.

The problem description (``cosim.controllers.mpc.transcription.TranscriptionProblem`` and its
explicit-stage form ``cosim.controllers.mpc.stage_problem.StageProblem``) builds the NLP
``{"x", "p", "f", "g"}``; this module turns it into a solver, as CasADi's Opti and acados keep
the problem apart from the solver.  ``problem_class(solver)`` says which problem form a solver
needs (fatrop: the explicit-stage form).
"""
from __future__ import annotations

import casadi as ca

from cosim.controllers.mpc.jit import compiled_nlpsol
from cosim.controllers.mpc.rti import RTISolver
from cosim.controllers.mpc.solver_cache import cached_nlpsol

#: solver names of the ``solver`` setting
SOLVERS = ("sqp", "ipopt", "rti", "fatrop")


def make_solver(solver: str, nlp: dict, opts: dict, *, max_iter: int | None = None,
                time_budget_s: float | None = None, warm_start: str = "primal",
                jit: bool = False, condense_layout=None, fatrop_layout: dict | None = None,
                variables: dict | None = None):
    """The solver of ``nlp`` named ``solver`` (one of ``SOLVERS``) with the scenario's
    ``solver_options`` ``opts`` (consumed), called like an nlpsol.

    ipopt: IPOPT (``warm_start = "primal-dual"``: started from the given multipliers, rescued by a
    plain IPOPT when that fails); sqp: CasADi sqpmethod; rti: ``RTISolver`` rescued by IPOPT
    (its functions compiled only with ``rescue_jit = true`` besides ``jit``)
    (``condense_layout``: (state indices, dynamics rows) of the condensed QP; ``guard``: names
    of ``variables``, {name: indices in x}, whose active bounds hand a sample to the rescue,
    ``RTISolver``); fatrop: the
    explicit-stage NLP (``fatrop_layout``: N, nx, nu, ng, equality of
    ``cosim.controllers.mpc.stage_problem.StageProblem``).  jit: the NLP's functions compiled to C.
    ValueError for an unknown solver or bad rti options.
    """
    # option tables meant for another solver (rti uses ipopt's for its rescue solver)
    if solver not in ("ipopt", "rti"):
        opts.pop("ipopt", None)
    if solver != "rti":
        opts.pop("rti", None)
    if solver == "ipopt":
        return _ipopt_solver(nlp, opts, max_iter, time_budget_s, warm_start, jit)
    if solver == "sqp":
        return _nlpsol(jit, "sqpmethod", nlp, _sqp_options(opts, max_iter))
    if solver == "rti":
        return _rti_solver(nlp, opts, max_iter, time_budget_s, jit, condense_layout, variables)
    if solver == "fatrop":
        # fatrop's structure detection needs explicit stage dynamics x_{k+1} = F(x_k, u_k);
        # the implicit mid-point residual couples x_{k+1} non-linearly: stage form only.
        return fatrop_solver(nlp, opts, max_iter=max_iter, jit=jit, **(fatrop_layout or {}))
    raise ValueError(f"unknown solver '{solver}'; choose ipopt, sqp, rti or fatrop")


def _ipopt_solver(nlp: dict, opts: dict, max_iter, time_budget_s, warm_start: str, jit: bool):
    """IPOPT; with a "primal-dual" warm start also from the shifted multipliers (see shift),
    a failed warm solve re-solved plainly."""
    plain = _nlpsol(jit, "ipopt", nlp, _ipopt_options(
        {**opts, "ipopt": dict(opts.get("ipopt", {}))}, max_iter, time_budget_s))
    if warm_start == "primal":
        return plain
    warm = {**opts, "ipopt": {**WARM_IPOPT, **opts.get("ipopt", {})}}
    return RescuedSolver(_nlpsol(jit, "ipopt", nlp, _ipopt_options(
        warm, max_iter, time_budget_s)), plain)


def _rti_solver(nlp: dict, opts: dict, max_iter, time_budget_s, jit: bool, condense_layout,
                variables: dict | None):
    """``RTISolver`` from the ``rti`` options table (and the top-level options), rescued by a
    plain IPOPT (``ipopt`` table) unless ``rescue = none``."""
    o = dict(opts.pop("rti", {}))
    ip = {"ipopt": opts.pop("ipopt", {})}
    o.update(opts)
    rescue, rescue_jit = o.pop("rescue", "ipopt"), bool(o.pop("rescue_jit", False))
    if rescue not in ("ipopt", None):
        raise ValueError(f"solver_options.rescue must be 'ipopt' or none, got {rescue!r}")
    rti = RTISolver(nlp, qpsol=o.pop("qpsol", "qrqp"),
                    qpsol_options=o.pop("qpsol_options", None),
                    max_iter=50 if max_iter is None else int(max_iter),
                    tol=float(o.pop("tol", 1e-9)), jit=jit,
                    steps=int(o.pop("steps", 1)),
                    accept=None if (a := o.pop("accept", RTI_ACCEPT)) in (None, False)
                    else float(a), accept_tol=float(o.pop("accept_tol", 1e-8)),
                    accept_steps=int(o.pop("accept_steps", 2)),
                    accept_kkt=None if (k := o.pop("accept_kkt", None)) in (None, False)
                    else float(k),
                    accept_hessian=str(o.pop("accept_hessian", "gauss-newton")),
                    accept_indefinite=str(o.pop("accept_indefinite", "gauss-newton")),
                    bound_push=o.pop("bound_push", None),
                    guard=guard_indices(o.pop("guard", None), variables or {}),
                    condense=condense_layout if o.pop("condense", False) else None)
    if rescue is None:
        return rti
    # the rescue solves few samples: compiling its NLP (minutes) pays only when asked
    return RescuedSolver(rti, _nlpsol(jit and rescue_jit, "ipopt", nlp, _ipopt_options(
        ip, max_iter, time_budget_s)))


def guard_indices(names, variables: dict):
    """Indices of the decision vector of the guarded variable ``names`` (a name or a list;
    None: no guard) in ``variables`` ({name: indices}); ValueError for an unknown name."""
    if names in (None, False, [], ()):
        return None
    names = [names] if isinstance(names, str) else list(names)
    unknown = [n for n in names if n not in variables]
    if unknown:
        raise ValueError(f"solver_options.rti.guard: unknown variable(s) {unknown}; choose "
                         f"from {sorted(variables)}")
    return sorted(int(i) for n in names for i in variables[n])


def _nlpsol(jit: bool, plugin: str, nlp: dict, opts: dict) -> ca.Function:
    if jit:
        return compiled_nlpsol("nmpc", plugin, nlp, opts)
    return cached_nlpsol("nmpc", plugin, nlp, opts)  # made once per problem in this process


#: fatrop's options of the stage form (tolerances as the IPOPT path's)
FATROP_DEFAULTS = {"print_level": 0, "tol": 1e-8}


def fatrop_solver(nlp: dict, opts: dict, *, max_iter: int | None, jit: bool, N: int | None = None,
                  nx: int | None = None, nu: int | None = None, ng=None, equality=None):
    """fatrop on the explicit-stage NLP; ``structure_detection = "manual"`` (default) gives it
    the stage layout (N stages of nx + nu states and nu + nx controls, ng constraints per stage)."""
    if N is None:
        raise ValueError("solver 'fatrop' does not accept the implicit mid-point "
                         "transcription (its structure detection needs explicit stage "
                         "dynamics); use cosim.controllers.mpc.stage_problem.StageProblem")
    o = dict(opts)                           # make_solver took the other solvers' tables out
    fo = {**FATROP_DEFAULTS, **o.pop("fatrop", {})}
    if max_iter is not None:
        fo["max_iter"] = int(max_iter)
    structure = o.pop("structure_detection", "manual")
    so = {"structure_detection": structure, "fatrop": fo, "print_time": False,
          "error_on_fail": False, "equality": equality}
    if structure == "manual":
        so.update(N=N, nx=[nx + nu] * (N + 1), nu=[nu + nx] * N + [0], ng=ng)
    so.update(o)
    return _nlpsol(jit, "fatrop", nlp, so)


#: (RTISolver: the step must remove at least half of the shifted
#: guess's constraint residual; None: no test)
RTI_ACCEPT: float | None = 0.5

#: IPOPT options of ``warm_start = "primal-dual"``: start from the given multipliers and a small
#: barrier parameter, barely pushed off the bounds (the point is near the solution)
WARM_IPOPT = {"warm_start_init_point": "yes", "warm_start_bound_push": 1e-6,
              "warm_start_mult_bound_push": 1e-6, "mu_init": 1e-5}


def _ipopt_options(opts: dict, max_iter: int | None, budget: float | None) -> dict:
    """nlpsol options of the IPOPT path (tolerances, warm start, wall-time budget)."""
    ip = {"print_level": 0, "sb": "yes", "tol": 1e-8, "acceptable_tol": 1e-6,
          "mu_strategy": "adaptive"}
    if max_iter is not None:
        ip["max_iter"] = int(max_iter)
    if budget is not None:
        ip["max_wall_time"] = float(budget)
    ip.update(opts.pop("ipopt", {}))
    o = {"print_time": False, "ipopt": ip, "error_on_fail": False, "show_eval_warnings": False}
    o.update(opts)
    return o


def _sqp_options(opts: dict, max_iter: int | None) -> dict:
    """sqpmethod options (exact Hessian, no convexification; qpsol default qrqp)."""
    qpsol = opts.pop("qpsol", "qrqp")
    qp_opts = {"qrqp": {"print_iter": False, "print_header": False, "error_on_fail": False},
               "osqp": {"osqp": {"verbose": False, "eps_abs": 1e-7, "eps_rel": 1e-7,
                                 "max_iter": 20000, "polish": True},
                        "error_on_fail": False},
               "qpoases": {"printLevel": "none", "error_on_fail": False, "sparse": True},
               }.get(qpsol, {"error_on_fail": False})
    qp_opts.update(opts.pop("qpsol_options", {}))
    o = {"qpsol": qpsol, "qpsol_options": qp_opts, "print_header": False,
         "print_iteration": False, "print_time": False, "print_status": False,
         "error_on_fail": False, "tol_pr": 1e-7, "tol_du": 1e-7,
         "convexify_strategy": "none", "max_iter": 50, "show_eval_warnings": False}
    if max_iter is not None:
        o["max_iter"] = int(max_iter)
    o.update(opts)
    return o


class RescuedSolver:
    """A solver ``main`` (an nlpsol, e.g. IPOPT warm-started from multipliers, or an
    ``RTISolver``) with a ``rescue`` nlpsol of the same NLP called from the same primal guess
    (without the multipliers and ``main``'s own options) when ``main`` fails; called and queried
    like an nlpsol.  ``rescues`` counts the rescue calls; after one, ``stats()`` has the rescue's
    success, both iteration counts and ``"<main status>; rescue: <rescue status>"``."""

    #: call arguments only ``main`` takes
    MAIN_ONLY = ("lam_x0", "lam_g0", "single_step")

    def __init__(self, main, rescue: ca.Function):
        self.main, self.rescue, self.rescues = main, rescue, 0
        self._stats: dict = {}

    def stats(self) -> dict:
        return dict(self._stats)

    def __call__(self, **args) -> dict:
        r = self.main(**args)
        first = dict(self.main.stats())
        self._stats = first
        if first.get("success", False):
            return r
        self.rescues += 1
        r = self.rescue(**{k: v for k, v in args.items() if k not in self.MAIN_ONLY})
        st = self.rescue.stats()
        self._stats = {"success": bool(st.get("success", False)),
                       "iter_count": int(first.get("iter_count", 0)) + int(st.get("iter_count", 0)),
                       "return_status": f"{first.get('return_status', '?')}; rescue: "
                                        f"{st.get('return_status', '?')}"}
        return r
