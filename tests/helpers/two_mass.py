"""The stiff coupled case of the step-size control tests and benchmark: two free masses joined by
a stiff spring-damper, split across two C FMUs (``fmu_sources/coupled_mass.c``, displacement
coupling: each FMU holds its mass and the coupling spring, and reads the other's position and
velocity), and the monolithic reference (scipy ``solve_ivp``, Radau, rtol 1e-12).

m1 x1'' = k (x2 - x1) + d (v2 - v1),  m2 x2'' = -k (x2 - x1) - d (v2 - v1);
m1 = m2 = 1 kg, k = 1e4 N/m, d = 20 N s/m (the internal mode: 141 rad/s, decaying at 20 1/s),
x(0) = (0, 0.05) m (the spring stretched 5 cm), v(0) = (1, 1) m/s (the pair translating).  The
vibration dies out within about 0.5 s; the translation goes on, so an error of momentum made in
the transient shows as a drift of position that grows to the stop time.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tests.helpers import c_fmus

#: masses (kg), coupling stiffness (N/m) and damping (N s/m), initial positions (m), velocity (m/s)
M1, M2, K, D, X1, X2, V0 = 1.0, 1.0, 1e4, 20.0, 0.0, 0.05, 1.0
CONNECTIONS = (("a", "x", "b", "x_in"), ("a", "v", "b", "v_in"),
               ("b", "x", "a", "x_in"), ("b", "v", "a", "v_in"))


def build_fmu(dest: Path) -> Path:
    """The coupled-mass FMU (FMI 2.0 CS, canGetAndSetFMUstate, canInterpolateInputs)."""
    return c_fmus.build(Path(dest), "coupled_mass", fmi3=False)


def reference(stop_time: float):
    """Dense monolithic solution: a function t -> array (4, n) of x1, v1, x2, v2."""
    from scipy.integrate import solve_ivp

    def rhs(t, s):
        x1, v1, x2, v2 = s
        f = K * (x2 - x1) + D * (v2 - v1)
        return [v1, f / M1, v2, -f / M2]

    sol = solve_ivp(rhs, (0.0, stop_time), [X1, V0, X2, V0], method="Radau", rtol=1e-12,
                    atol=1e-13, dense_output=True)
    return sol.sol


@dataclass
class Outcome:
    """One run: its max position error over the rows (m), component steps, rejected steps,
    rows and stepping wall time (s)."""

    error: float
    component_steps: int
    rejected: int
    rows: int
    wall_s: float


def run(fmu: Path, step: float, stop_time: float, ref, step_control=None, extrapolation: int = 0,
        algorithm: str = "jacobi", isolated: bool = False) -> Outcome:
    """The split system through ``cosim.master.execution.Execution``; errors against ``ref``;
    ``isolated``: each FMU in its own process (``cosim.master.isolation.ProcessComponent``)."""
    from cosim.core.system import Connection
    from cosim.fmi import FMUComponent
    from cosim.master.execution import Execution
    from cosim.master.observers import Recorder

    a = FMUComponent("a", fmu, parameters=dict(m=M1, k_c=K, d_c=D, x0=X1, v0=V0))
    b = FMUComponent("b", fmu, parameters=dict(m=M2, k_c=K, d_c=D, x0=X2, v0=V0))
    if isolated:
        from cosim.master.isolation import ProcessComponent

        a, b = ProcessComponent(a), ProcessComponent(b)
    rec = Recorder(None, [("a", "x"), ("b", "x")])
    ex = Execution({"a": a, "b": b}, [Connection(*c) for c in CONNECTIONS], step=step,
                   stop_time=stop_time, observers=[rec], step_control=step_control,
                   extrapolation=extrapolation, algorithm=algorithm)
    w0 = time.perf_counter()
    summary = ex.run()
    wall = time.perf_counter() - w0
    if summary.error is not None:
        raise summary.error
    rows = rec.array()
    error = float(np.max(np.abs(rows[:, 1:] - ref(rows[:, 0])[[0, 2]].T)))
    ctl = ex.step_controller
    return Outcome(error, ctl.component_steps if ctl else 2 * summary.steps,
                   ctl.rejected if ctl else 0, len(rows), wall)
