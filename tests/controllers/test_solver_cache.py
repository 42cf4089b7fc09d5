"""NLP solvers kept across runs (``controllers.mpc.solver_cache``): the same problem gives the
same solver object, whose solutions are those of a fresh ``ca.nlpsol`` (a Rosenbrock NLP with a
constraint, solved from several starts in turn); another problem or other options give another
solver."""
from __future__ import annotations

import casadi as ca
import numpy as np

from cosim.controllers.mpc import solver_cache

OPTS = {"print_time": False, "ipopt": {"print_level": 0, "sb": "yes", "tol": 1e-10}}


def rosenbrock(a: float = 1.0) -> dict:
    x, p = ca.SX.sym("x", 2), ca.SX.sym("p")
    return {"x": x, "p": p, "f": (a - x[0]) ** 2 + 100 * (x[1] - x[0] ** 2) ** 2,
            "g": x[0] + x[1] - p}


def test_a_cached_solver_is_reused_and_solves_as_a_fresh_one(monkeypatch):
    monkeypatch.setattr(solver_cache, "_solvers", type(solver_cache._solvers)())
    s1 = solver_cache.cached_nlpsol("nmpc", "ipopt", rosenbrock(), dict(OPTS))
    s2 = solver_cache.cached_nlpsol("nmpc", "ipopt", rosenbrock(), dict(OPTS))  # rebuilt NLP
    assert s1 is s2
    fresh = ca.nlpsol("nmpc", "ipopt", rosenbrock(), dict(OPTS))
    for x0, p in (([-1.2, 1.0], 1.5), ([2.0, -1.0], 0.5), ([-1.2, 1.0], 1.5)):
        r, ref = s1(x0=x0, p=p, lbg=0, ubg=0), fresh(x0=x0, p=p, lbg=0, ubg=0)
        np.testing.assert_array_equal(np.array(r["x"]), np.array(ref["x"]))
        assert s1.stats()["iter_count"] == fresh.stats()["iter_count"]
    x = np.array(s1(x0=[0.8, 1.2], p=2.0, lbg=0, ubg=0)["x"]).ravel()
    np.testing.assert_allclose(x, [1.0, 1.0], atol=1e-7)  # the unconstrained minimum, feasible


def test_another_problem_or_other_options_get_another_solver(monkeypatch):
    monkeypatch.setattr(solver_cache, "_solvers", type(solver_cache._solvers)())
    base = solver_cache.cached_nlpsol("nmpc", "ipopt", rosenbrock(), dict(OPTS))
    other_nlp = solver_cache.cached_nlpsol("nmpc", "ipopt", rosenbrock(2.0), dict(OPTS))
    other_opts = solver_cache.cached_nlpsol(
        "nmpc", "ipopt", rosenbrock(), {**OPTS, "ipopt": {**OPTS["ipopt"], "tol": 1e-6}})
    assert other_nlp is not base and other_opts is not base and other_nlp is not other_opts
    x = np.array(other_nlp(x0=[0.0, 0.0], p=6.0, lbg=0, ubg=0)["x"]).ravel()
    np.testing.assert_allclose(x, [2.0, 4.0], atol=1e-7)
