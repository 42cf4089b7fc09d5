"""ReducedModel: what a model-based controller needs to know about a reduced model.

A reduced model is an explicit ODE  xdot = f(x, u, w)  with states x (nx), controls u (nu) and
measured disturbances w (nw, held constant over a prediction window, e.g. hub-height wind speed),
plus bounds and typical magnitudes for scaling.  Each physics module in ``models/`` offers a
``reduced_model(...) -> ReducedModel`` so that NMPC, the adaptive defect network and the neural
controller work on any of them unchanged.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from cosim.models.arrays import vector  # the one coercion helper (numpy only)


@dataclass
class ReducedModel:
    """Explicit ODE model for cosim.controllers.

    f: CasADi Function (x[nx], u[nu], w[nw]) -> xdot[nx] (w may have size 0).
    Bounds are numpy arrays (use +-inf where unbounded); du_* bound the control rates (units/s).
    x_scale / u_scale: typical magnitudes (positive) used to normalise network inputs and costs.
    """

    name: str
    state_names: tuple[str, ...]
    control_names: tuple[str, ...]
    f: ca.Function
    disturbance_names: tuple[str, ...] = ()
    x_lb: np.ndarray | None = None
    x_ub: np.ndarray | None = None
    u_lb: np.ndarray | None = None
    u_ub: np.ndarray | None = None
    du_lb: np.ndarray | None = None
    du_ub: np.ndarray | None = None
    x_scale: np.ndarray | None = None
    u_scale: np.ndarray | None = None
    #: the model's typed parameters (the dataclass of its physics module, e.g. PendulumParams)
    params: Any = None
    #: unit of each state, control and disturbance name (``cosim.core.units`` names; may be partial)
    units: dict = field(default_factory=dict)

    def __post_init__(self):
        nx, nu = self.nx, self.nu
        inf = np.inf
        for name, n, default in (("x_lb", nx, -inf), ("x_ub", nx, inf), ("u_lb", nu, -inf),
                                 ("u_ub", nu, inf), ("du_lb", nu, -inf), ("du_ub", nu, inf),
                                 ("x_scale", nx, 1.0), ("u_scale", nu, 1.0)):
            setattr(self, name, vector(getattr(self, name), n, f"{self.name}.{name}", default))

    @property
    def nx(self) -> int:
        return len(self.state_names)

    @property
    def nu(self) -> int:
        return len(self.control_names)

    @property
    def nw(self) -> int:
        return len(self.disturbance_names)

