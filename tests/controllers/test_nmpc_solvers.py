"""The NMPC's fast solver paths (cosim.controllers.mpc.rti): real-time iterations and compiled
NLP functions, checked against the IPOPT path's optimum and against do-mpc on the same NLP."""
import importlib.util
import warnings
from pathlib import Path

import numpy as np
import pytest

from cosim.controllers.mpc.controller import NMPCController
from cosim.controllers.mpc.transcription import TranscriptionProblem
from cosim.models.pendulum import PendulumParams, reduced_model
from tests.controllers.test_nmpc import Q, closed_loop

ROOT = Path(__file__).resolve().parents[2]
X0 = np.array([0.0, 0.2, -0.1, 0.0, 0.0, 0.0])


def problem(solver, N=10, **kw):
    return TranscriptionProblem(reduced_model(force_limit=50.0), N, 0.05, None, np.diag(Q), [0.1],
                                np.diag(Q), solver=solver, **kw)


def solve(prob, x0=X0, warm=None, u_prev=0.0):
    return prob.solve(x0, None, np.zeros(6), np.zeros(1), [u_prev], None, warm=warm)


def test_rti_first_solve_is_the_ipopt_optimum_and_later_solves_are_one_qp():
    ref = solve(problem("ipopt"))
    prob = problem("rti")
    first = solve(prob)
    assert ref.success and first.success and first.status == "converged"
    assert np.abs(first.u - ref.u).max() < 1e-5 and np.abs(first.x - ref.x).max() < 1e-6
    assert first.cost == pytest.approx(ref.cost, rel=1e-8)
    # warm start: one Gauss-Newton QP step from the shifted solution
    x1 = ref.x[1]
    nxt = solve(prob, x1, first.shifted(1), first.u[0, 0])
    full = solve(problem("ipopt"), x1, None, first.u[0, 0])
    assert nxt.success and nxt.iterations == 1 and nxt.status == "real-time iteration"
    assert np.abs(nxt.u - full.u).max() < 1e-2 * np.abs(full.u).max()


def test_rti_rescue_by_ipopt_when_the_qp_fails():
    opts = {"rti": {"qpsol_options": {"max_iter": 1}}}     # qrqp stops after one iteration
    ref = solve(problem("ipopt"))
    prob = problem("rti", solver_options=opts)
    sol = solve(prob)
    assert sol.success and prob.rescues == 1 and "rescue" in sol.status
    assert np.abs(sol.u - ref.u).max() < 1e-6
    bare = problem("rti", solver_options={"rti": {**opts["rti"], "rescue": None}})
    sol = solve(bare)
    assert not sol.success and bare.rescues == 0 and sol.status.startswith("QP failed")


@pytest.mark.parametrize("qpsol", ["daqp", "qpoases"])
def test_condensed_rti_step_equals_the_sparse_qp_step(qpsol):
    """The condensed Gauss-Newton step (states eliminated through the dynamics, a dense QP in
    the controls) against the sparse QP in all variables solved by qrqp: the same converged
    first solve, the same real-time iteration and the same multipliers."""
    sparse = problem("rti")
    cond = problem("rti", solver_options={"rti": {"condense": True, "qpsol": qpsol}})
    a, b = solve(sparse), solve(cond)
    assert a.status == b.status == "converged" and a.iterations == b.iterations
    assert np.abs(a.u - b.u).max() < 1e-9
    x1, warm = a.x[1], a.shifted(1)
    a1, b1 = solve(sparse, x1, warm, a.u[0, 0]), solve(cond, x1, warm, a.u[0, 0])
    assert b1.status == "real-time iteration" and b1.iterations == 1
    assert np.abs(a1.u - b1.u).max() < 1e-9 and np.abs(a1.x - b1.x).max() < 1e-10
    scale = max(np.abs(a1.lam_g).max(), 1.0)
    assert np.abs(a1.lam_g - b1.lam_g).max() < 1e-8 * scale
    assert np.abs(a1.lam_x - b1.lam_x).max() < 1e-8 * scale
    assert b1.cost == pytest.approx(a1.cost, rel=1e-10)


def test_jit_compiles_once_per_content_and_keeps_the_optimum(tmp_path, monkeypatch):
    monkeypatch.setenv("COSIM_JIT_CACHE", str(tmp_path))
    ref = solve(problem("ipopt", N=5))
    for solver in ("ipopt", "rti"):
        sol = solve(problem(solver, N=5, jit=True, solver_options={"rti": {"rescue": None}}))
        assert sol.success and np.abs(sol.u - ref.u).max() < 1e-5
    libs = sorted(tmp_path.glob("*.so"))
    # the IPOPT NLP, the RTI linearisation and the constraints of its acceptance test
    assert len(libs) == 3
    mtimes = [p.stat().st_mtime_ns for p in libs]
    solve(problem("rti", N=5, jit=True, solver_options={"rti": {"rescue": None}}))
    assert sorted(tmp_path.glob("*.so")) == libs and [p.stat().st_mtime_ns for p in libs] == mtimes


def test_rti_closed_loop_cost_within_one_percent_of_ipopt():
    cost = {}
    for solver in ("ipopt", "rti"):
        c = NMPCController("ctrl", prediction_window=1.0, steering_window=0.02, grid_step=0.05,
                           q=np.diag(Q).tolist(), r=[0.1], terminal_weight="lqr", solver=solver)
        cost[solver], X, _ = closed_loop(c, PendulumParams(), [0, 0.1, -0.05, 0, 0, 0], 2.0)
        m = c.metrics()
        assert m["solver_failures"] == 0 and np.abs(X[-1, 1:3]).max() < 0.02
    assert m["mean_iterations"] < 1.5 and m["solver_rescues"] == 0
    assert abs(cost["rti"] - cost["ipopt"]) < 0.01 * cost["ipopt"]


def test_dompc_builds_the_same_nlp_on_a_tiny_horizon():
    pytest.importorskip("do_mpc")
    spec = importlib.util.spec_from_file_location("dompc_bench",
                                                  ROOT / "benchmarks" / "nmpc_vs_dompc.py")
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        c = bench.nlp_check(4, 0.025, "rti")
    assert c["sizes_match"] and c["dompc_n_x"] == 94 and c["dompc_n_g"] == 78
    assert c["ipopt_u_diff"] < 1e-6 and c["ipopt_x_diff"] < 1e-7
    assert c["rti_u_diff"] < 1e-5
    assert c["ipopt_cost"] == pytest.approx(c["dompc_cost"], rel=1e-8)


def test_primal_dual_warm_start_moves_the_multipliers_and_keeps_the_optimum():
    prob = problem("ipopt", warm_start="primal-dual")
    first = solve(prob)
    w = prob.shift(first, 1)
    nzs, ngs = prob._nz // prob.N, prob._lbg.size // prob.N
    assert np.array_equal(w.lam_x[:-nzs], first.lam_x[nzs:])
    assert np.array_equal(w.lam_g[-ngs:], first.lam_g[-ngs:]) and w.lam_g.size == first.lam_g.size
    assert problem("ipopt").shift(first, 1).lam_x is None         # "primal": no multipliers
    x1 = first.x[1]
    nxt = solve(prob, x1, w, first.u[0, 0])
    cold = solve(problem("ipopt"), x1, None, first.u[0, 0])
    assert nxt.success and np.abs(nxt.u - cold.u).max() < 1e-5
    with pytest.raises(ValueError, match="warm_start"):
        problem("ipopt", warm_start="dual")


def _exp_nlp():
    """min (z2 - 1)^2 + 0.01 z1^2  s.t.  exp(z1) = p: z1 = ln p; Newton on the constraint from a
    guess far below ln p overshoots (exp is convex), from near it contracts quadratically."""
    import casadi as ca
    z, p = ca.SX.sym("z", 2), ca.SX.sym("p")
    return {"x": z, "p": p, "f": (z[1] - 1) ** 2 + 0.01 * z[0] ** 2, "g": ca.exp(z[0]) - p}


def _rti_call(solver, z0, p):
    return solver(x0=z0, p=p, lbx=-np.inf * np.ones(2), ubx=np.inf * np.ones(2), lbg=[0.0],
                  ubg=[0.0], single_step=True)


@pytest.mark.parametrize("accept_steps", [2, 3])
def test_rti_acceptance_test_iterates_or_rescues_a_poor_step(accept_steps):
    """From a poor guess (z1 = 1.5, ln p = 3) one Gauss-Newton step lands at z1 = 4.98 with a
    constraint residual 8x the guess's: the test rejects it; 2 further steps still leave the
    residual above half the guess's (IPOPT's rescue returns the optimum), 3 meet it.  The
    reference is IPOPT converged on the same NLP."""
    import casadi as ca

    from cosim.controllers.mpc.solvers import RescuedSolver, RTISolver
    nlp, p = _exp_nlp(), float(np.exp(3.0))
    ipopt = ca.nlpsol("ref", "ipopt", nlp, {"print_time": False,
                                            "ipopt": {"print_level": 0, "sb": "yes", "tol": 1e-12}})
    ref = np.array(ipopt(x0=[1.5, 0.0], p=p, lbg=0, ubg=0)["x"]).ravel()
    assert ipopt.stats()["success"] and ref[0] == pytest.approx(3.0, abs=1e-9)
    z0 = np.array([1.5, 0.0])
    r0 = abs(np.exp(z0[0]) - p)
    plain = RTISolver(nlp, qpsol="qrqp")                      # no test: the step is applied
    one = np.array(_rti_call(plain, z0, p)["x"]).ravel()
    assert plain.stats()["success"] and abs(np.exp(one[0]) - p) > 5 * r0
    rti = RTISolver(nlp, qpsol="qrqp", accept=0.5, accept_steps=accept_steps)
    solver = RescuedSolver(rti, ipopt)
    z = np.array(_rti_call(solver, z0, p)["x"]).ravel()
    assert solver.stats()["success"] and rti.rejected == 1
    assert rti.extra_iterations == accept_steps
    if accept_steps == 2:
        assert solver.rescues == 1 and "not accepted" in solver.stats()["return_status"]
        assert np.abs(z - ref).max() < 1e-6
    else:
        assert solver.rescues == 0 and solver.stats()["iter_count"] == 4
        assert abs(np.exp(z[0]) - p) <= 0.5 * r0
        assert abs(z[0] - ref[0]) < 0.1 < abs(one[0] - ref[0])


def test_rti_acceptance_test_takes_one_step_from_a_good_guess():
    """From z1 = 2.9 (ln p = 3) one Gauss-Newton step cuts the residual about 18-fold: accepted,
    exactly one step, within 6e-3 of IPOPT's optimum (Newton's quadratic contraction)."""
    from cosim.controllers.mpc.rti import RTISolver
    nlp, p = _exp_nlp(), float(np.exp(3.0))
    rti = RTISolver(nlp, qpsol="qrqp", accept=0.5)
    z = np.array(_rti_call(rti, np.array([2.9, 0.0]), p)["x"]).ravel()
    st = rti.stats()
    assert st["success"] and st["iter_count"] == 1 and st["return_status"] == "real-time iteration"
    assert rti.rejected == 0 and rti.extra_iterations == 0
    assert abs(np.exp(z[0]) - p) < abs(np.exp(2.9) - p) / 10 and abs(z[0] - 3.0) < 6e-3


# --- the KKT residual of the real-time iteration's acceptance test (RTISolver.kkt) -------------

def _kkt_case():
    """The pendulum NLP (N = 10, the force bound active), IPOPT converged to 1e-12 without bound
    relaxation, and the rti solver of the same NLP with the KKT test: the IPOPT problem, the
    RTISolver, the NLP parameters, the optimum and its multipliers."""
    ipopt = problem("ipopt", solver_options={"ipopt": {"tol": 1e-12, "bound_relax_factor": 0.0}})
    rp = problem("rti", solver_options={"rti": {"accept_kkt": 1e-6}})
    x0 = np.array([0.0, 0.3, -0.15, 0.0, 0.0, 0.0])           # pushes the force to its bound
    p = ipopt.parameters(x0, None, np.zeros(6), np.zeros(1), [0.0], None)
    r = ipopt._solver(x0=ipopt.initial_guess(x0, np.zeros(1), None), p=p, lbx=ipopt._lbz,
                      ubx=ipopt._ubz, lbg=ipopt._lbg, ubg=ipopt._ubg)
    assert ipopt._solver.stats()["success"]
    z, lx, lg = (np.array(r[k]).ravel() for k in ("x", "lam_x", "lam_g"))
    return ipopt, rp._solver.main, p, z, lx, lg


def test_kkt_residual_vanishes_at_the_ipopt_optimum_and_grows_linearly_off_it():
    """At IPOPT's optimum (tol 1e-12) with IPOPT's multipliers the scaled KKT residual is at
    round-off; moving z by eps (random direction) makes it grow in proportion to eps; moving an
    active bound's variable off its bound by d with the multiplier kept gives complementarity
    |lam| d exactly."""
    ipopt, rti, p, z, lx, lg = _kkt_case()
    b = (ipopt._lbz, ipopt._ubz, ipopt._lbg, ipopt._ubg)
    active = np.flatnonzero(np.abs(lx) > 1e-6)
    assert active.size >= 1                                      # a bound is active
    e0, (dual, primal, compl, s_d, s_c) = rti.kkt(z, p, *b, lx, lg, parts=True)
    assert e0 < 1e-9 and dual < 1e-9 and primal < 1e-9 and compl < 1e-9
    rng = np.random.default_rng(0)
    d = rng.standard_normal(z.size)
    e = [rti.kkt(z + eps * d, p, *b, lx, lg) for eps in (1e-6, 1e-4, 1e-2)]
    assert 1e-7 < e[0] < e[1] < e[2]
    assert 50 < e[1] / e[0] < 200 and 50 < e[2] / e[1] < 200    # first order in eps
    i = active[0]
    zi = z.copy()
    zi[i] += -0.1 if lx[i] > 0 else 0.1                          # inside the bounds
    _, (_, primal_i, compl_i, _, s_c) = rti.kkt(zi, p, *b, lx, lg, parts=True)
    assert compl_i == pytest.approx(abs(lx[i]) * 0.1, rel=1e-9)
    # the primal part is the constraint residual of the contraction test
    assert primal_i == pytest.approx(rti.residual(zi, p, b[2], b[3]), rel=1e-12, abs=1e-15)


def test_kkt_stationarity_equals_a_finite_difference_gradient_of_the_lagrangian():
    """The stationarity part (grad f + dg/dz' lam_g + lam_x) at a point off the optimum against
    central differences of L(z) = f(z) + lam_g' g(z) + lam_x' z evaluated from the linearisation
    function's f and g values only (no derivative of CasADi's)."""
    ipopt, rti, p, z, lx, lg = _kkt_case()
    rng = np.random.default_rng(1)
    zp = z + 0.05 * rng.standard_normal(z.size)
    lgp = lg + rng.standard_normal(lg.size)

    def lagrangian(v):
        _, gv, _, _, J = rti.lin(v, p)
        return float(J) + float(np.dot(lgp, np.array(gv).ravel())) + float(np.dot(lx, v))

    h = 1e-6
    fd = np.array([(lagrangian(zp + h * e) - lagrangian(zp - h * e)) / (2 * h)
                   for e in np.eye(z.size)])
    stat = np.array(rti._kkt(zp, p, lgp)[0]).ravel() + lx
    assert np.abs(stat - fd).max() < 1e-6 * max(1.0, np.abs(fd).max())
    _, (dual, *_) = rti.kkt(zp, p, ipopt._lbz, ipopt._ubz, ipopt._lbg, ipopt._ubg, lx, lgp,
                            parts=True)
    assert dual == pytest.approx(np.abs(fd).max(), rel=1e-6)


@pytest.mark.parametrize("condense", [False, True])
def test_rti_multipliers_satisfy_kkt_at_its_converged_solve(condense):
    """The first (converged) rti solve, sparse or condensed: its multipliers -- for the
    condensed step recovered by the expansion -- make the KKT residual vanish, as IPOPT's do."""
    opts = {"rti": {"accept_kkt": 1e-6, **({"condense": True, "qpsol": "daqp"} if condense
                                            else {})}}
    prob = problem("rti", solver_options=opts)
    x0 = np.array([0.0, 0.3, -0.15, 0.0, 0.0, 0.0])
    sol = solve(prob, x0)
    assert sol.status == "converged"
    rti = prob._solver.main
    p = prob.parameters(x0, None, np.zeros(6), np.zeros(1), [0.0], None)
    z = prob.initial_guess(x0, np.zeros(1), sol)
    e = rti.kkt(z, p, prob._lbz, prob._ubz, prob._lbg, prob._ubg, sol.lam_x, sol.lam_g)
    assert e < 1e-8


def test_kkt_test_iterates_to_the_optimum_where_the_contraction_test_stops_early():
    """exp NLP from z1 = 2.9 (ln p = 3): the contraction test accepts one step (5e-3 from the
    optimum); the KKT test at 1e-6 rejects it and takes 2 further steps, ending within 1e-9 of
    IPOPT's optimum (Newton's quadratic convergence on the constraint); from z1 = 2.5 two further
    steps leave the residual at 1e-3: not accepted, the rescue's turn."""
    from cosim.controllers.mpc.rti import RTISolver
    nlp, p = _exp_nlp(), float(np.exp(3.0))
    kappa = RTISolver(nlp, qpsol="qrqp", accept=0.5)
    kkt = RTISolver(nlp, qpsol="qrqp", accept_kkt=1e-6)
    a = np.array(_rti_call(kappa, np.array([2.9, 0.0]), p)["x"]).ravel()
    b = np.array(_rti_call(kkt, np.array([2.9, 0.0]), p)["x"]).ravel()
    assert kappa.stats()["iter_count"] == 1 and abs(a[0] - 3.0) > 1e-3
    assert kkt.stats()["success"] and kkt.stats()["iter_count"] == 3
    assert kkt.rejected == 1 and kkt.extra_iterations == 2 and abs(b[0] - 3.0) < 1e-9
    _rti_call(kkt, np.array([2.5, 0.0]), p)
    st = kkt.stats()
    assert not st["success"] and st["return_status"].startswith("not accepted: KKT residual")


def test_kkt_test_off_is_todays_rti_to_the_digit():
    """accept_kkt none (explicitly) and absent give the same iterates, bit for bit, over a
    closed-loop sequence of warm-started real-time iterations (condensed path), and build no
    compiled KKT function."""
    sols = []
    for extra in ({}, {"accept_kkt": None}):
        prob = problem("rti", solver_options={"rti": {"condense": True, "qpsol": "daqp",
                                                      **extra}})
        x, warm, u_prev, out = np.array([0.0, 0.3, -0.15, 0.0, 0.0, 0.0]), None, 0.0, []
        for _ in range(8):
            s = solve(prob, x, warm, u_prev)
            out.append((s.u.copy(), s.x.copy(), s.status))
            x, warm, u_prev = s.x[1], s.shifted(1), s.u[0, 0]
        sols.append(out)
        assert prob._solver.main.kkt_values == []
    for (ua, xa, sa), (ub, xb, sb) in zip(*sols):
        assert sa == sb and np.array_equal(ua, ub) and np.array_equal(xa, xb)


def _curved_nlp():
    """min (z1 - p)^2 + z2^2  s.t.  z2 = z1^2: reduced, min (z1 - p)^2 + z1^4, optimum the real
    root of 2 z1^3 + z1 - p = 0.  The constraint's curvature (multiplier -2 z2 times 2) is what
    the Gauss-Newton Hessian leaves out: its iteration contracts linearly, by about 0.37."""
    import casadi as ca
    z, p = ca.SX.sym("z", 2), ca.SX.sym("p")
    return {"x": z, "p": p, "f": (z[0] - p) ** 2 + z[1] ** 2, "g": z[1] - z[0] ** 2}


@pytest.mark.parametrize("hessian", ["gauss-newton", "exact"])
def test_exact_hessian_further_steps_reach_the_kkt_tolerance(hessian):
    """Condensed (z2 eliminated through the constraint, daqp), KKT test at 1e-6 from z = (1, 1),
    p = 2: 4 further Gauss-Newton steps leave the KKT residual at 7e-3 (not accepted, the
    rescue's turn); Newton-SQP steps with the Lagrangian's Hessian reach it in 3 (quadratic
    convergence), within 1e-10 of the analytic optimum (numpy's root of the cubic)."""
    from cosim.controllers.mpc.rti import RTISolver
    root = [r.real for r in np.roots([2.0, 0.0, 1.0, -2.0]) if abs(r.imag) < 1e-12][0]
    rti = RTISolver(_curved_nlp(), qpsol="daqp", condense=([1], [0]), accept_kkt=1e-6,
                    accept_hessian=hessian, accept_steps=4)
    out = rti(x0=[1.0, 1.0], p=2.0, lbx=[-np.inf, -np.inf], ubx=[np.inf, 10.0], lbg=[0.0],
              ubg=[0.0], single_step=True)
    z, st = np.array(out["x"]).ravel(), rti.stats()
    assert rti.rejected == 1 and rti.kkt_values == [pytest.approx(0.48, rel=1e-9)]
    if hessian == "exact":
        assert st["success"] and st["iter_count"] == 4 and rti.indefinite == 0
        assert abs(z[0] - root) < 1e-10 and abs(z[1] - root ** 2) < 1e-10
    else:
        assert not st["success"] and st["iter_count"] == 5
        assert "KKT residual" in st["return_status"] and 1e-4 < abs(z[0] - root) < 1e-2
    with pytest.raises(ValueError, match="condense and accept_kkt"):
        RTISolver(_curved_nlp(), accept_kkt=1e-6, accept_hessian="exact")


def test_exact_hessian_steps_fall_back_to_gauss_newton_where_indefinite():
    """min (z1 - pi)^2 - 3 z2  s.t.  z2 = cos z1: the reduced Hessian 2 + 3 cos z1 is negative
    near pi.  From z1 = 3.6 the first further step meets it (one Gauss-Newton step instead),
    then Newton's converge to the minimiser scipy's minimize_scalar finds (4.6374); 6 further
    Gauss-Newton steps do not reach the KKT tolerance."""
    import casadi as ca
    from scipy.optimize import minimize_scalar

    from cosim.controllers.mpc.rti import RTISolver
    z, p = ca.SX.sym("z", 2), ca.SX.sym("p")
    nlp = {"x": z, "p": p, "f": (z[0] - p) ** 2 - 3 * z[1], "g": z[1] - ca.cos(z[0])}
    ref = minimize_scalar(lambda a: (a - np.pi) ** 2 - 3 * np.cos(a), bracket=(3.5, 4.5),
                          tol=1e-12).x
    out = {}
    for hessian in ("gauss-newton", "exact"):
        rti = RTISolver(nlp, qpsol="daqp", condense=([1], [0]), accept_kkt=1e-6,
                        accept_hessian=hessian, accept_steps=6)
        r = rti(x0=[3.6, np.cos(3.6)], p=np.pi, lbx=[-np.inf, -np.inf], ubx=[np.inf, 10.0],
                lbg=[0.0], ubg=[0.0], single_step=True)
        out[hessian] = (np.array(r["x"]).ravel(), rti.stats(), rti.indefinite)
    (zg, sg, ig), (ze, se, ie) = out["gauss-newton"], out["exact"]
    assert not sg["success"] and ig == 0
    assert se["success"] and ie == 1 and abs(ze[0] - ref) < 1e-6


def test_indefinite_contraction_fallback_is_the_contraction_tested_step():
    """accept_indefinite = "contraction": from z1 = 3.6 (z2 off the constraint by 0.05) the
    one Gauss-Newton step fails the KKT test, the reduced exact Hessian there is indefinite, so
    the iterate is judged by the contraction test instead -- accepted, and the same iterate, bit
    for bit, as the solver with the contraction test alone (kappa 0.5)."""
    import casadi as ca

    from cosim.controllers.mpc.rti import RTISolver
    z, p = ca.SX.sym("z", 2), ca.SX.sym("p")
    nlp = {"x": z, "p": p, "f": (z[0] - p) ** 2 - 3 * z[1], "g": z[1] - ca.cos(z[0])}
    args = dict(x0=[3.6, np.cos(3.6) + 0.05], p=np.pi, lbx=[-np.inf, -np.inf],
                ubx=[np.inf, 10.0], lbg=[0.0], ubg=[0.0], single_step=True)
    kappa = RTISolver(nlp, qpsol="daqp", condense=([1], [0]), accept=0.5)
    a = np.array(kappa(**args)["x"]).ravel()
    fb = RTISolver(nlp, qpsol="daqp", condense=([1], [0]), accept_kkt=1e-6,
                   accept_hessian="exact", accept_indefinite="contraction")
    b = np.array(fb(**args)["x"]).ravel()
    assert kappa.stats()["success"] and fb.stats()["success"]
    assert fb.rejected == 1 and fb.indefinite == 1 and fb.contraction_accepted == 1
    assert fb.stats()["iter_count"] == 1 and fb.extra_iterations == 0
    assert np.array_equal(a, b)


# --- bound_push: the guess moved off its bounds before the Gauss-Newton steps ----------------
def _bound_trap_nlp():
    """min (y - 1)^2 + 1e-3 u^2  s.t.  y = u^2 - 0.005 u,  0 <= u <= 2: at u = 0 (the lower
    bound) the linearised y falls with u (dy/du = -0.005), so u = 0 is a KKT point (the
    bound's multiplier positive) and a Gauss-Newton fixed point; the optimum is near u = 1
    (the sign of dy/du changes at u = 0.0025, inside IPOPT's push 0.01 of the bound)."""
    import casadi as ca
    z, p = ca.SX.sym("z", 2), ca.SX.sym("p", 1)
    u, y = z[0], z[1]
    return {"x": z, "p": p, "f": (y - 1) ** 2 + 1e-3 * u ** 2 + 0 * p, "g": y - u ** 2 + 0.005 * u}


def test_rti_bound_push_leaves_the_bound_kkt_point_that_plain_gauss_newton_keeps():
    from scipy.optimize import minimize_scalar

    from cosim.controllers.mpc.rti import RTISolver
    nlp = _bound_trap_nlp()
    args = dict(x0=[0.0, 0.0], p=[0.0], lbx=[0.0, -np.inf], ubx=[2.0, np.inf], lbg=[0.0],
                ubg=[0.0])
    ref = minimize_scalar(lambda u: (u * u - 0.005 * u - 1) ** 2 + 1e-3 * u * u,
                          bounds=(0.0, 2.0), method="bounded", options={"xatol": 1e-12})
    plain = RTISolver(nlp, qpsol="qrqp")
    r = plain(**args)
    assert plain.stats()["success"] and abs(r["x"][0]) < 1e-12      # stuck on the bound
    pushed = RTISolver(nlp, qpsol="qrqp", bound_push=0.01)
    r = pushed(**args)
    assert pushed.stats()["success"]
    assert r["x"][0] == pytest.approx(ref.x, abs=1e-6) and r["f"] == pytest.approx(ref.fun, rel=1e-6)


def test_rti_bound_guard_hands_the_bound_kkt_point_to_the_converged_rescue():
    """The guard (solver_options.rti.guard): a real-time iteration whose iterate has a guarded
    variable on a bound is re-solved by the IPOPT rescue, which leaves the Gauss-Newton fixed
    point on the bound for scipy's bounded optimum; unguarded, the same step keeps the bound."""
    from scipy.optimize import minimize_scalar

    from cosim.controllers.mpc.solvers import make_solver
    nlp = _bound_trap_nlp()
    args = dict(x0=[0.0, 0.0], p=[0.0], lbx=[0.0, -np.inf], ubx=[2.0, np.inf], lbg=[0.0],
                ubg=[0.0], single_step=True)
    ref = minimize_scalar(lambda u: (u * u - 0.005 * u - 1) ** 2 + 1e-3 * u * u,
                          bounds=(0.0, 2.0), method="bounded", options={"xatol": 1e-12})
    variables = {"u": [0], "y": [1]}
    plain = make_solver("rti", nlp, {"rti": {"qpsol": "qrqp"}}, variables=variables)
    r = plain(**args)
    assert abs(r["x"][0]) < 1e-12 and plain.rescues == 0           # stuck on the bound
    guarded = make_solver("rti", nlp, {"rti": {"qpsol": "qrqp", "guard": ["u"]}},
                          variables=variables)
    r = guarded(**args)
    assert guarded.main.guarded == 1 and guarded.rescues == 1
    assert guarded.stats()["success"] and "guarded bound active" in guarded.stats()["return_status"]
    assert float(r["x"][0]) == pytest.approx(ref.x, abs=1e-6)
    assert float(r["f"]) == pytest.approx(ref.fun, rel=1e-6)
    # off the bound the guard does nothing: the real-time iteration's own step is kept
    r = guarded(**{**args, "x0": [1.0, 1.0]})
    assert guarded.rescues == 1 and guarded.stats()["return_status"] == "real-time iteration"
    with pytest.raises(ValueError, match="unknown variable"):
        make_solver("rti", nlp, {"rti": {"guard": ["pitch"]}}, variables=variables)


def test_transcription_variable_indices_name_every_state_and_control():
    prob = TranscriptionProblem(reduced_model(PendulumParams()), horizon_steps=4, dt=0.05,
                                Q=Q, R=[0.1], solver="rti")
    idx = prob.variable_indices()
    m = prob.model
    assert sorted(idx) == sorted(m.state_names + m.control_names)
    every = sorted(i for v in idx.values() for i in v)
    assert every == list(range(prob.nlp["x"].numel()))               # each variable once
    z = np.arange(prob.nlp["x"].numel(), dtype=float)
    X, U, _ = prob._traj(z, np.zeros(prob.nlp["p"].numel()))
    for k, name in enumerate(m.control_names):                       # u_k of every stage
        assert np.allclose(np.asarray(U)[:, k] / m.u_scale[k], z[idx[name]])
    for k, name in enumerate(m.state_names):                         # x_1 .. x_N
        assert np.allclose(np.asarray(X)[1:, k] / m.x_scale[k], z[idx[name]])


def test_push_from_bounds_is_ipopts_starting_point_rule():
    from cosim.controllers.mpc.rti import push_from_bounds
    lb = np.array([0.0, -5.0, 1.0, -np.inf, 0.0, 2.0])
    ub = np.array([2.0, 5.0, 1.001, np.inf, np.inf, 2.0])
    z = np.array([0.0, 5.0, 1.0, 3.0, -1.0, 2.0])
    # p = min(0.01 max(1, |b|), 0.01 (ub - lb)); free and fixed variables untouched
    want = [0.01, 5.0 - 0.05, 1.0 + 1e-5, 3.0, 0.01, 2.0]
    assert np.allclose(push_from_bounds(z, lb, ub, 0.01), want, rtol=0, atol=1e-15)
