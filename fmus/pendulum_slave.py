"""pythonfmu slave: the double inverted pendulum on a cart (``cosim.models.pendulum``) as an FMI 2.0
Co-Simulation FMU.

Variables (SI):
- input ``force`` (N), held constant over each communication step;
- outputs ``x, theta1, theta2, v, omega1, omega2`` (the model's STATE_NAMES) at the end of the
  step and their time derivatives ``der_<state>`` evaluated there with the force held over the
  step (so ``der_omega1`` is the angular acceleration the plant had at t+h with that force);
- tunable parameters: every ``PendulumParams`` field (``m0, m1, m2, L1, L2, g, k1, k2, c1, c2,
  cart_friction``) -- the joint springs/dampers and cart friction are the plant/model mismatch;
- fixed parameters: initial state ``x_0, theta1_0, theta2_0, v_0, omega1_0, omega2_0`` and
  ``internal_step`` (s, largest RK4 sub-step).  In initialisation mode the outputs are those of
  the start values set so far (``cosim.fmus.runtime.StartOutputs``: libcosim reads them there);
  leaving it fixes them.  Units: ``UNITS`` (declared in the model description, angles displayed
  in deg).

Integration: classical RK4 with n = ceil(h / internal_step) equal sub-steps per communication
step h (variable h supported), all sub-steps folded into one CasADi Function call (mapaccum);
one compiled Function per distinct n is kept.  A non-finite state makes ``do_step`` log an error
and return False (fmi2Error) without changing the outputs.
"""
from __future__ import annotations

import math
from dataclasses import fields

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.enums import Fmi2Initial, Fmi2Status

from cosim.fmus.runtime import StartOutputs
from cosim.models.integrators import rk4_function
from cosim.models.pendulum import STATE_NAMES, PendulumParams, dynamics
from cosim.models.pendulum import UNITS as MODEL_UNITS
from cosim.models.units import rates

PARAM_NAMES = tuple(f.name for f in fields(PendulumParams))
INITIAL_NAMES = tuple(f"{s}_0" for s in STATE_NAMES)
DERIVATIVE_NAMES = tuple(f"der_{s}" for s in STATE_NAMES)
_STATE_UNITS = {s: MODEL_UNITS[s] for s in STATE_NAMES}
#: unit of every variable (written into the model description by ``cosim.fmi.builder``)
UNITS = {"force": MODEL_UNITS["force"], "internal_step": "s",
         "m0": "kg", "m1": "kg", "m2": "kg", "L1": "m", "L2": "m", "g": "m/s2",
         "k1": "N.m/rad", "k2": "N.m/rad", "c1": "N.m.s/rad", "c2": "N.m.s/rad",
         "cart_friction": "N.s/m",
         **_STATE_UNITS, **{f"{s}_0": u for s, u in _STATE_UNITS.items()},
         **rates(_STATE_UNITS)}
#: display units users read the angles in
DISPLAY_UNITS = {n: "deg" for n in ("theta1", "theta2", "theta1_0", "theta2_0")}


def make_stepper(n: int):
    """CasADi Function (x[6], u[1], p[n_par], h) -> [x_end; xdot_end] (12): n RK4 sub-steps of
    h / n with u held (``cosim.models.integrators.rk4_function``), then f(x_end, u)."""
    import casadi as ca

    x = ca.SX.sym("x", len(STATE_NAMES))
    u = ca.SX.sym("u", 1)
    p = ca.SX.sym("p", len(PARAM_NAMES))
    params = PendulumParams(**{name: p[i] for i, name in enumerate(PARAM_NAMES)})
    f = ca.Function("f", [x, u, p], [dynamics(x, u, params)])
    step = rk4_function(f, n, f"pendulum_rk4_{n}")
    X = ca.MX.sym("x", len(STATE_NAMES))
    U = ca.MX.sym("u", 1)
    P = ca.MX.sym("p", len(PARAM_NAMES))
    H = ca.MX.sym("h")
    x_end = step(X, U, P, H)
    return ca.Function(f"pendulum_step_{n}", [X, U, P, H], [ca.vertcat(x_end, f(x_end, U, P))])


class Pendulum(StartOutputs, Fmi2Slave):
    """Double inverted pendulum on a cart (Bogdanov 2004), RK4 inside doStep."""

    author = "cosim-adaptive"
    description = "Double inverted pendulum on a cart; input force (N), outputs states and rates"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.force = 0.0
        self.register_variable(Real("force", causality=Fmi2Causality.input,
                                    variability=Fmi2Variability.continuous,
                                    description="horizontal force on the cart, N",
                                    setter=self.start_setter("force")))
        defaults = PendulumParams()
        for name in PARAM_NAMES:
            setattr(self, name, float(getattr(defaults, name)))
            self.register_variable(Real(name, causality=Fmi2Causality.parameter,
                                        variability=Fmi2Variability.tunable,
                                        initial=Fmi2Initial.exact,
                                        setter=self.start_setter(name)))
        for name in INITIAL_NAMES:
            setattr(self, name, 0.0)
            self.register_variable(Real(name, causality=Fmi2Causality.parameter,
                                        variability=Fmi2Variability.fixed,
                                        initial=Fmi2Initial.exact,
                                        description="initial value of " + name[:-2],
                                        setter=self.start_setter(name)))
        self.internal_step = 1e-3
        self.register_variable(Real("internal_step", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.fixed,
                                    initial=Fmi2Initial.exact,
                                    description="largest RK4 sub-step, s"))
        for name in STATE_NAMES + DERIVATIVE_NAMES:
            setattr(self, name, 0.0)
            self.register_variable(Real(name, causality=Fmi2Causality.output,
                                        variability=Fmi2Variability.continuous,
                                        getter=self.start_getter(name)))
        self._steppers = {}

    # --- helpers ------------------------------------------------------------------------
    def _stepper(self, n: int):
        fn = self._steppers.get(n)
        if fn is None:
            fn = self._steppers[n] = make_stepper(n)
        return fn

    def _params(self):
        return [float(getattr(self, name)) for name in PARAM_NAMES]

    def _state(self):
        return [float(getattr(self, name)) for name in STATE_NAMES]

    def _store(self, x_end, xdot_end) -> None:
        for name, value in zip(STATE_NAMES, x_end):
            setattr(self, name, value)
        for name, value in zip(DERIVATIVE_NAMES, xdot_end):
            setattr(self, name, value)

    # --- FMI ----------------------------------------------------------------------------
    def start_outputs(self):
        """States from the start values, derivatives at t0 (zero sub-steps; this also compiles
        the n = 1 stepper)."""
        for name, init in zip(STATE_NAMES, INITIAL_NAMES):
            setattr(self, name, float(getattr(self, init)))
        out = self._stepper(1)(self._state(), float(self.force), self._params(), 0.0).nonzeros()
        self._store(self._state(), out[6:])

    def exit_initialization_mode(self):
        if not self.internal_step > 0:
            raise ValueError(f"internal_step must be > 0, got {self.internal_step}")
        self.leave_initialisation()

    def do_step(self, current_time: float, step_size: float) -> bool:
        if step_size <= 0.0:
            return step_size == 0.0
        n = max(1, math.ceil(step_size / self.internal_step - 1e-9))
        out = self._stepper(n)(self._state(), float(self.force), self._params(),
                               step_size).nonzeros()
        x_end, xdot = out[:6], out[6:]
        if not all(map(math.isfinite, out)):
            self.log(f"non-finite pendulum state at t = {current_time + step_size:.6g} s "
                     f"(force = {self.force!r} N): {x_end}", status=Fmi2Status.error)
            return False
        self._store(x_end, xdot)
        return True
