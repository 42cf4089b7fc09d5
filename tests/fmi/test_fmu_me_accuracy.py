"""Model Exchange accuracy on the C FMUs against fmpy's own ME driver on the same FMU and an exact
solution: cosim's error is within 2x of ``fmpy.simulate_fmu``'s at the same tolerance (the
solver runs across communication points and restarts only where the right-hand side jumps)."""
from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from cosim.core.signals import Step
from cosim.core.system import Connection
from cosim.fmi import FMUComponent
from cosim.master.execution import Execution as Master
from cosim.master.observers import Recorder
from tests.helpers import c_fmus

RTOL = 1e-6


def vdp_exact(t, t_step, u_final):
    """x0 on the grid t of der(x0) = x1, der(x1) = (1 - x0^2) x1 - x0 + u, u = 1(t >= t_step)."""
    rhs = lambda u: (lambda _, x: [x[1], (1 - x[0] ** 2) * x[1] - x[0] + u])
    kw = dict(method="DOP853", rtol=1e-12, atol=1e-12, dense_output=True)
    first = solve_ivp(rhs(0.0), (0.0, t_step), [2.0, 0.0], **kw)
    second = solve_ivp(rhs(u_final), (t_step, t[-1]), first.y[:, -1], **kw)
    return np.where(t < t_step, first.sol(np.minimum(t, t_step))[0], second.sol(np.maximum(t, t_step))[0])


def cosim_me(path, var, stop, h, comps=(), conns=()):
    plant = FMUComponent("plant", path, interface="me", rtol=RTOL)
    rec = Recorder(None, [("plant", var)])
    s = Master({**dict(comps), "plant": plant}, list(conns), step=h, stop_time=stop,
               algorithm="gauss-seidel", observers=[rec]).run()
    assert s.error is None, s.error
    return rec.array()


def test_vanderpol_with_input_step_within_2x_of_fmpy(vanderpol_fmu):
    from fmpy import simulate_fmu

    stop, h, ts, U = 10.0, 0.05, 5.0, 1.0
    a = cosim_me(vanderpol_fmu, "x0", stop, h, {"u": Step("u", initial=0.0, final=U, time=ts)},
                 [Connection("u", "value", "plant", "u")])
    signal = np.array([(0.0, 0.0), (ts, 0.0), (ts, U), (stop, U)], dtype=[("time", float), ("u", float)])
    r = simulate_fmu(str(vanderpol_fmu), stop_time=stop, output_interval=h, relative_tolerance=RTOL,
                     input=signal, output=["x0"], record_events=False)
    err_cosim = np.abs(a[:, 1] - vdp_exact(a[:, 0], ts, U)).max()
    err_fmpy = np.abs(r["x0"] - vdp_exact(r["time"], ts, U)).max()
    assert err_cosim < 1e-3  # the input step is seen (without it the error would be ~0.5)
    assert err_cosim <= 2 * err_fmpy, (err_cosim, err_fmpy)


def test_bouncing_ball_within_2x_of_fmpy(bouncing_ball_fmu):
    from fmpy import simulate_fmu

    stop, h = 3.0, 0.01
    _, _, state = c_fmus.ball_reference(stop, 1.0, lambda _: 0.7)
    exact = lambda t: np.array([state(x)[0] for x in t])
    a = cosim_me(bouncing_ball_fmu, "h", stop, h)
    r = simulate_fmu(str(bouncing_ball_fmu), stop_time=stop, output_interval=h, relative_tolerance=RTOL,
                     output=["h"], record_events=False)
    err_cosim = np.abs(a[:, 1] - exact(a[:, 0])).max()
    err_fmpy = np.abs(r["h"] - exact(r["time"])).max()
    assert err_cosim <= 2 * err_fmpy, (err_cosim, err_fmpy)
