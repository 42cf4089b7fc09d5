"""pythonfmu slave: the "multibody" fallback rotorcraft (``cosim.models.rotorcraft.plant``) as an FMI 2.0
Co-Simulation FMU, starting in trimmed hover; engine 1 fails at ``failure_time``.

Variables (SI):
- inputs ``collective``, ``cyclic`` (rad), held over each communication step; leaving
  initialisation mode resets them to the hover trim (a master that sets nothing keeps the trim
  controls; values set before then are overwritten);
- outputs: every plant state (``x, h, vx, vz, theta, q, Omega, a1, lambda_i, P_1, P_2, I_gov``),
  ``P_e`` (engine power, W), ``P_req`` (power required incl. losses, W), ``T`` (thrust, N),
  ``v_i`` (induced velocity at the disc, m/s), ``k_G`` (ground-effect factor), ``engine_failed``,
  ``der_<s>`` for each reduced-model state s (x, h, vx, vz, theta, q, Omega, P_e), and the hover
  trim ``trim_collective``, ``trim_cyclic`` (rad);
- fixed parameters (in initialisation mode the outputs follow them, ``StartOutputs``; final
  when leaving it): ``hover_height`` (m, c.g. above the
  surface), ``failure_time`` (s), ``internal_step`` (s, largest RK4 sub-step), ``mass`` (kg),
  ``oei_power`` (W), ``drag_area`` (m^2), ``download_fraction``, ``ground_effect`` (1/0).

Integration: classical RK4, n = ceil(h / internal_step) sub-steps per communication step, all
folded into one CasADi Function call (mapaccum); the failure flag is evaluated at the start of each
step (t >= failure_time).  A non-finite state makes do_step log an error and return False.
"""
from __future__ import annotations

import math

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.enums import Fmi2Initial, Fmi2Status

from cosim.fmus.runtime import StartOutputs
from cosim.models.integrators import rk4_function
from cosim.models.rotorcraft import plant as rp
from cosim.models.rotorcraft.longitudinal import STATE_NAMES as REDUCED_NAMES
from cosim.models.rotorcraft.longitudinal import UNITS as MODEL_UNITS
from cosim.models.rotorcraft.longitudinal import RotorcraftParams
from cosim.models.rotorcraft.plant import PLANT_STATE_NAMES, PlantParams, hover_trim
from cosim.models.units import rates

OUTPUT_NAMES = ("P_e", "P_req", "T", "v_i", "k_G")
DERIVATIVE_NAMES = tuple(f"der_{s}" for s in REDUCED_NAMES)
FIXED = {"hover_height": (15.0, "hover height of the c.g. above the take-off surface, m"),
         "failure_time": (0.0, "time of the engine-1 failure, s"),
         "internal_step": (0.01, "largest RK4 sub-step, s"),
         "mass": (9979.0, "gross mass, kg"),
         "oei_power": (1.40e6, "one-engine-inoperative power of the live engine, W"),
         "drag_area": (1.5, "fuselage drag area CDS, m^2"),
         "download_fraction": (0.04, "fuselage download / thrust in hover"),
         "ground_effect": (1.0, "1: Cheeseman-Bennett ground effect on, 0: off")}
#: unit of every variable (written into the model description by ``cosim.fmi.builder``)
UNITS = {**MODEL_UNITS, "trim_collective": "rad", "trim_cyclic": "rad", "a1": "rad", "lambda_i": "1", "P_1": "W", "P_2": "W", "I_gov": "W",
         "P_req": "W", "T": "N", "v_i": "m/s", "k_G": "1", "engine_failed": "1",
         **rates({s: MODEL_UNITS[s] for s in REDUCED_NAMES}),
         "hover_height": "m", "failure_time": "s", "internal_step": "s", "mass": "kg",
         "oei_power": "W", "drag_area": "m2", "download_fraction": "1", "ground_effect": "1"}
#: display units users read: pitch angles in deg, rotor speed in rpm, powers in kW
DISPLAY_UNITS = {**{n: "deg" for n in ("collective", "cyclic", "trim_collective", "trim_cyclic",
                                       "theta", "a1")},
                 "Omega": "rpm", **{n: "kW" for n in ("P_e", "P_req", "P_1", "P_2", "oei_power")}}


def plant_params(values: dict):
    """PlantParams from the FMU's fixed parameters."""
    base = RotorcraftParams(mass=values["mass"], oei_power=values["oei_power"])
    return PlantParams(base=base, drag_area=values["drag_area"],
                       download_fraction=values["download_fraction"],
                       ground_effect=values["ground_effect"])


def make_stepper(n: int, pp):
    """CasADi Function (xp[12], u[2], failed, p_ff, h) -> (xp_end[12], outputs[5],
    der_reduced[8]): n RK4 sub-steps of h / n with u and failed held
    (``cosim.models.integrators.rk4_function``)."""
    import casadi as ca

    nx = len(PLANT_STATE_NAMES)
    x = ca.SX.sym("x", nx)
    u = ca.SX.sym("u", 2)
    fl = ca.SX.sym("failed")
    pff = ca.SX.sym("p_ff")
    xd, outs = rp.dynamics(x, u, fl, pff, pp)
    f = ca.Function("f", [x, u, fl, pff], [xd])
    out = ca.Function("out", [x, u, fl, pff],
                      [ca.vertcat(*[outs[k] for k in OUTPUT_NAMES]),
                       ca.vertcat(xd[0:7], outs["der_P_e"])])
    step = rk4_function(f, n, f"helicopter_rk4_{n}")
    X = ca.MX.sym("x", nx)
    U = ca.MX.sym("u", 2)
    FL = ca.MX.sym("failed")
    PFF = ca.MX.sym("p_ff")
    H = ca.MX.sym("h")
    x_end = step(X, U, FL, PFF, H)
    o, d = out(x_end, U, FL, PFF)
    return ca.Function(f"helicopter_step_{n}", [X, U, FL, PFF, H], [x_end, o, d])


class Helicopter(StartOutputs, Fmi2Slave):
    """Longitudinal 9 t-class helicopter with flapping, dynamic inflow, ground effect, engines
    and governor, fuselage aerodynamics; RK4 inside doStep."""

    author = "cosim-adaptive"
    description = ("Rotorcraft continued take-off plant: inputs collective, cyclic (rad); "
                   "engine 1 fails at failure_time")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for name in ("collective", "cyclic"):
            setattr(self, name, 0.0)
            self.register_variable(Real(name, causality=Fmi2Causality.input,
                                        variability=Fmi2Variability.continuous,
                                        description=f"{name} pitch, rad"))
        for name, (value, desc) in FIXED.items():
            setattr(self, name, value)
            self.register_variable(Real(name, causality=Fmi2Causality.parameter,
                                        variability=Fmi2Variability.fixed,
                                        initial=Fmi2Initial.exact, description=desc,
                                        setter=self.start_setter(name)))
        self._outs = (PLANT_STATE_NAMES + OUTPUT_NAMES + DERIVATIVE_NAMES
                      + ("engine_failed", "trim_collective", "trim_cyclic"))
        for name in self._outs:
            setattr(self, name, 0.0)
            self.register_variable(Real(name, causality=Fmi2Causality.output,
                                        variability=Fmi2Variability.continuous,
                                        getter=self.start_getter(name)))
        self._steppers = {}
        self._pp = None
        self._p_ff = 0.0
        self._trim()

    def _trim(self):
        """Hover trim for the current parameters: states, controls and outputs."""
        self._pp = plant_params({k: float(getattr(self, k)) for k in FIXED})
        xp, u, info = hover_trim(float(self.hover_height), self._pp)
        for name, value in zip(PLANT_STATE_NAMES, xp):
            setattr(self, name, float(value))
        self.trim_collective, self.trim_cyclic = float(u[0]), float(u[1])
        self.collective, self.cyclic = float(u[0]), float(u[1])
        self._p_ff = float(info["P_governor_ff"])
        self._steppers = {}

    def _stepper(self, n: int):
        fn = self._steppers.get(n)
        if fn is None:
            fn = self._steppers[n] = make_stepper(n, self._pp)
        return fn

    def _state(self):
        return [float(getattr(self, name)) for name in PLANT_STATE_NAMES]

    def _evaluate(self, x_end, outs, ders, failed):
        for name, value in zip(PLANT_STATE_NAMES, x_end):
            setattr(self, name, value)
        for name, value in zip(OUTPUT_NAMES, outs):
            setattr(self, name, value)
        for name, value in zip(DERIVATIVE_NAMES, ders):
            setattr(self, name, value)
        self.engine_failed = float(failed)

    def start_outputs(self):
        """Hover trim of the current parameters (inputs reset to it) and its outputs."""
        self._trim()
        x, o, d = self._stepper(1)(self._state(), [self.collective, self.cyclic], 0.0,
                                   self._p_ff, 0.0)
        self._evaluate(self._state(), o.full().ravel().tolist(), d.full().ravel().tolist(), 0.0)

    def exit_initialization_mode(self):
        if not self.internal_step > 0:
            raise ValueError(f"internal_step must be > 0, got {self.internal_step}")
        self.leave_initialisation()   # parameters are final now

    def do_step(self, current_time: float, step_size: float) -> bool:
        if step_size <= 0.0:
            return step_size == 0.0
        failed = 1.0 if current_time >= self.failure_time - 1e-12 else 0.0
        n = max(1, math.ceil(step_size / self.internal_step - 1e-9))
        x_end, o, d = self._stepper(n)(self._state(), [float(self.collective), float(self.cyclic)],
                                       failed, self._p_ff, step_size)
        x_end = x_end.full().ravel().tolist()
        o = o.full().ravel().tolist()
        d = d.full().ravel().tolist()
        if not all(math.isfinite(v) for v in x_end + o + d):
            self.log(f"non-finite helicopter state at t = {current_time + step_size:.6g} s "
                     f"(collective = {self.collective!r}, cyclic = {self.cyclic!r}): {x_end}",
                     status=Fmi2Status.error)
            return False
        self._evaluate(x_end, o, d, failed)
        return True
