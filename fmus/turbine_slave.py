"""Comprehensive wind-turbine plant as a pythonfmu FMI 2.0 Co-Simulation slave (one per turbine,
built by ``cosim.fmus.turbine``).

Variable names (stable; other modules connect to these):

Inputs (continuous, sampled at each doStep):
    wind_speed          m/s    hub-height free wind speed
    pitch_command       rad    collective blade-pitch command
    gen_torque_command  N m    generator torque command (high-speed shaft)

Tunable parameters (may be changed between steps, e.g. by a scenario event):
    ice                 -      icing level in [0, 1]: Cl x (1 - 0.3 ice), Cd x (1 + 2 ice)
    hold_rotor_speed    -      1: rotor speed held at rotor_speed_0 (aero-table generation), 0: free
    rotor_speed_0       rad/s  initial rotor speed (and the held value when hold_rotor_speed = 1)
    shear_exp           -      power-law shear exponent (default 0.2)
    tower_shadow        -      1: potential-flow tower shadow on (default), 0: off
    air_density         kg/m^3 default 1.225
Fixed parameters (start values, used at initialisation):
    pitch_0 (rad), gen_torque_0 (N m, HSS), azimuth_0 (rad),
    init_steady (1: inductions, tower and blade deflections start at quasi-static equilibrium),
    internal_step (s)
    wind_field_file (String, "" = none): a full-field wind file (``.npz``,
        ``cosim.models.turbine.turbulence_field``).  Given, every blade element sees the field
        sampled at its rotating position (``cosim.models.turbine.rotor_sampling``: bilinear in
        y-z, linear in time, field time = simulation time; the element positions and the time at
        the middle of each communication step, held over it); the input wind_speed and shear_exp
        are then not used (the field holds its own shear), and the Øye time constants, the
        tip-speed ratio and wind_speed_out use the field's hub-point value.
Calculated parameters (start values in the model description): rotor_radius (m), gear_ratio (-)
Consistent initial conditions for a wind speed: ``cosim.models.turbine.operating.operating_point(turbine,
wind_speed)`` -> rotor_speed, pitch, gen_torque (use as rotor_speed_0, pitch_0, gen_torque_0).

Outputs:
    rotor_speed (rad/s), gen_speed (rad/s, HSS), azimuth (rad, blade 1, 0 = up), pitch (rad),
    pitch_rate (rad/s), gen_torque (N m, HSS), elec_power (W), aero_torque (N m, LSS),
    aero_power (W), thrust (N), tower_top_disp (m), tower_top_vel (m/s), tower_top_acc (m/s^2),
    root_flap_moment_1/2/3 (N m), tip_flap_disp_1/2/3 (m), shaft_twist (rad),
    tip_speed_ratio (-), rotor_speed_rate (rad/s^2), wind_speed_out (m/s, echo of the input),
    der_rotor_speed, der_tower_top_disp, der_tower_top_vel, der_pitch, der_pitch_rate,
    der_gen_torque  (time derivatives of the reduced-model states, same order as
    cosim.models.turbine.reduced: rotor_speed, tower_top_disp, tower_top_vel, pitch, pitch_rate,
    gen_torque)

The module constant ``TURBINE`` names the parameter set (``cosim.models.turbine.params``);
``cosim.fmus.turbine`` writes one copy of this script per turbine with that line changed.  Further
fixed parameter: ``internal_step`` (s, largest RK4 sub-step, default 0.025; RK4 is stable up to
about 0.055 s, limited by the 50 rad/s generator-torque lag).  Physics: ``cosim.models.turbine.plant``.

Integration: classical RK4 (``cosim.models.integrators.rk4_function``) with
n = ceil(h / internal_step) sub-steps per communication step h, all folded into one CasADi call;
outputs are evaluated at t + h with the inputs held.
With ``init_steady`` the initial state is computed from the start values and inputs set so
far when outputs are read in initialisation mode (``cosim.fmus.runtime.StartOutputs``: libcosim
reads them there), again when leaving it, and at the first doStep if the inputs changed before
it.  Units: ``UNITS`` (declared in the model description; rpm, deg, kW, kN display units).
FMU state get/set includes the full internal state vector.
"""
from __future__ import annotations

import math

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real, String
from pythonfmu.enums import Fmi2Initial, Fmi2Status

from cosim.fmus.runtime import StartOutputs
from cosim.models.turbine.params import turbine_params
from cosim.models.turbine.plant import INPUT_NAMES, OUTPUT_NAMES, PlantModel
from cosim.models.turbine.reduced import STATE_NAMES as REDUCED_STATE_NAMES
from cosim.models.turbine.reduced import UNITS as REDUCED_UNITS
from cosim.models.turbine.rotor_sampling import RotorWind
from cosim.models.units import rates

TURBINE = "nrel5mw"

_STATES = {s: REDUCED_UNITS[s] for s in REDUCED_STATE_NAMES}
#: unit of every variable (written into the model description by ``cosim.fmi.builder``)
UNITS = {"wind_speed": "m/s", "pitch_command": "rad", "gen_torque_command": "N.m",
         "ice": "1", "hold_rotor_speed": "1", "rotor_speed_0": "rad/s", "shear_exp": "1",
         "tower_shadow": "1", "air_density": "kg/m3", "pitch_0": "rad", "gen_torque_0": "N.m",
         "azimuth_0": "rad", "init_steady": "1", "internal_step": "s", "rotor_radius": "m",
         "gear_ratio": "1", **_STATES, "gen_speed": "rad/s", "azimuth": "rad",
         "elec_power": "W", "aero_torque": "N.m", "aero_power": "W", "thrust": "N",
         "tower_top_acc": "m/s2", **{f"root_flap_moment_{k}": "N.m" for k in (1, 2, 3)},
         **{f"tip_flap_disp_{k}": "m" for k in (1, 2, 3)}, "shaft_twist": "rad",
         "tip_speed_ratio": "1", "rotor_speed_rate": "rad/s2", "wind_speed_out": "m/s",
         **rates(_STATES)}
#: display units users read: speeds in rpm, angles in deg, powers in kW, loads in kN (m)
DISPLAY_UNITS = {**{n: "rpm" for n in ("rotor_speed", "gen_speed", "rotor_speed_0")},
                 **{n: "deg" for n in ("pitch", "pitch_command", "pitch_0", "azimuth", "azimuth_0")},
                 "pitch_rate": "deg/s", "elec_power": "kW", "aero_power": "kW", "thrust": "kN",
                 **{f"root_flap_moment_{k}": "kN.m" for k in (1, 2, 3)}, "aero_torque": "kN.m"}


def _model(name):
    """The plant's equations of turbine ``name`` (cosim.models.turbine.plant), rhs expanded to
    SX; its RK4 steppers come from cosim.models.integrators."""
    m = PlantModel(turbine_params(name))
    m.rhs = m.rhs.expand()
    fns = m.field_functions()
    fns["rhs"] = fns["rhs"].expand()
    return m


class Turbine(StartOutputs, Fmi2Slave):
    """Comprehensive wind-turbine plant (BEM + drive train + tower + blade flap), RK4 in doStep."""

    author = "cosim-adaptive"
    description = "Wind turbine plant " + TURBINE + ": inputs wind_speed, pitch_command, gen_torque_command"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)

        p = turbine_params(TURBINE)
        self._p = p
        self.wind_speed = p.rated_wind_speed
        self.pitch_command = 0.0
        self.gen_torque_command = p.rated_gen_torque
        units = {"wind_speed": "m/s", "pitch_command": "rad", "gen_torque_command": "N m (HSS)"}
        for name in INPUT_NAMES:
            self.register_variable(Real(name, causality=Fmi2Causality.input,
                                        variability=Fmi2Variability.continuous,
                                        description=units[name], setter=self.start_setter(name)))
        tunable = {"ice": (0.0, "icing level 0..1: Cl x (1 - 0.3 ice), Cd x (1 + 2 ice)"),
                   "hold_rotor_speed": (0.0, "1: rotor speed held at rotor_speed_0"),
                   "rotor_speed_0": (p.rated_rotor_speed, "initial (or held) rotor speed, rad/s"),
                   "shear_exp": (0.2, "power-law wind shear exponent"),
                   "tower_shadow": (1.0, "1: potential-flow tower shadow on, 0: off"),
                   "air_density": (p.air_density, "kg/m^3")}
        fixed = {"pitch_0": (0.0, "initial pitch, rad"),
                 "gen_torque_0": (p.rated_gen_torque, "initial generator torque, N m (HSS)"),
                 "azimuth_0": (0.0, "initial azimuth of blade 1, rad (0 = up)"),
                 "init_steady": (1.0, "1: start with inflow, tower, flap and twist at equilibrium"),
                 "internal_step": (0.025, "largest RK4 sub-step, s")}
        for table, var in ((tunable, Fmi2Variability.tunable), (fixed, Fmi2Variability.fixed)):
            for name, (value, desc) in table.items():
                setattr(self, name, float(value))
                self.register_variable(Real(name, causality=Fmi2Causality.parameter,
                                            variability=var, initial=Fmi2Initial.exact,
                                            description=desc, setter=self.start_setter(name)))
        for name, value, desc in (("rotor_radius", p.tip_radius, "tip radius, m"),
                                  ("gear_ratio", p.gear_ratio, "gearbox ratio")):
            setattr(self, name, float(value))
            # initial "approx": the value is in the model description (start), so tools read
            # it without instantiating (cosim.controllers.turbine.aero_tables does)
            self.register_variable(Real(name, causality=Fmi2Causality.calculatedParameter,
                                        variability=Fmi2Variability.fixed,
                                        initial=Fmi2Initial.approx, description=desc))
        self.wind_field_file = ""
        self.register_variable(String("wind_field_file", causality=Fmi2Causality.parameter,
                                      variability=Fmi2Variability.fixed, initial=Fmi2Initial.exact,
                                      description="full-field wind file (.npz); '' = hub-point "
                                                  "wind_speed input", setter=self.start_setter(
                                                      "wind_field_file")))
        self._field = None          # (path, RotorWind) of the loaded field file
        self._outputs = OUTPUT_NAMES
        for name in OUTPUT_NAMES:
            setattr(self, name, 0.0)
            self.register_variable(Real(name, causality=Fmi2Causality.output,
                                        variability=Fmi2Variability.continuous,
                                        getter=self.start_getter(name)))
        self._x = None
        self._init_inputs = None
        self._stepped = False
        self._model = None          # the plant's equations, built at the first use

    # --- helpers ------------------------------------------------------------------------
    def _inputs(self):
        return [float(self.wind_speed), float(self.pitch_command), float(self.gen_torque_command)]

    def _params(self):
        return [float(self.ice), float(self.hold_rotor_speed), float(self.shear_exp),
                float(self.tower_shadow), float(self.air_density)]

    def _plant(self):
        if self._model is None:
            self._model = _model(TURBINE)
        return self._model

    def _rotor_wind(self):
        """The loaded field's sampler (``RotorWind``), None without a field file."""
        path = str(self.wind_field_file or "")
        if not path:
            return None
        if self._field is None or self._field[0] != path:
            self._field = (path, RotorWind.from_file(path, self._p))
        return self._field[1]

    def _field_inputs(self, t, azimuth):
        """(u with the field's hub wind, element winds w) at time t [s] and blade-1 azimuth."""
        rw = self._rotor_wind()
        u = self._inputs()
        u[0] = rw.hub(t)
        return u, rw.elements(t, azimuth)

    def _initialise(self):
        m = self._plant()
        u, w = self._inputs(), None
        if self._rotor_wind() is not None:
            u, w = self._field_inputs(0.0, float(self.azimuth_0))
        self._x = m.initial_state(u, self._params(), float(self.rotor_speed_0),
                                  float(self.pitch_0), float(self.gen_torque_0),
                                  float(self.azimuth_0), steady=bool(self.init_steady), w=w)
        self._init_inputs = self._inputs()
        y = m.outputs(self._x, u, self._params()) if w is None else \
            m.field_functions()["outputs"](self._x, u, self._params(), w)
        self._store(y.nonzeros())

    def _store(self, y):
        for name, value in zip(self._outputs, y):
            setattr(self, name, value)

    # --- FMI ----------------------------------------------------------------------------
    def start_outputs(self):
        self._initialise()

    def exit_initialization_mode(self):
        if not self.internal_step > 0:
            raise ValueError(f"internal_step must be > 0, got {self.internal_step}")
        self.leave_initialisation()

    def do_step(self, current_time: float, step_size: float) -> bool:
        if self._x is None or (not self._stepped and self._inputs() != self._init_inputs):
            self._initialise()
        if step_size <= 0.0:
            return step_size == 0.0
        m = self._plant()
        if self.hold_rotor_speed:
            self._x[1] = float(self.rotor_speed_0)
            self._x[2] = self._x[1] * self._p.gear_ratio
        n = max(1, math.ceil(step_size / self.internal_step - 1e-9))
        if self._rotor_wind() is None:
            x_next, y = m.stepper(n)(self._x, self._inputs(), self._params(), step_size)
        else:   # rotational sampling at the middle of the step
            half = 0.5 * step_size
            u, w = self._field_inputs(current_time + half, self._x[0] + half * self._x[1])
            x_next, y = m.stepper(n, field=True)(self._x, u, self._params(), w, step_size)
        x_next = x_next.full().ravel()
        y = y.nonzeros()
        if not all(map(math.isfinite, y)):
            self.log(f"non-finite turbine state at t = {current_time + step_size:.6g} s "
                     f"(inputs {self._inputs()})", status=Fmi2Status.error)
            return False
        x_next[0] = math.fmod(x_next[0], 2 * math.pi)
        self._x = x_next
        self._stepped = True
        self._store(y)
        return True

    # --- FMU state: registered variables plus the internal state vector ------------------
    def _get_fmu_state(self):
        state = super()._get_fmu_state()
        state["__x"] = None if self._x is None else [float(v) for v in self._x]
        state["__stepped"] = self._stepped
        state["__init_inputs"] = self._init_inputs
        return state

    def _set_fmu_state(self, state):
        import numpy as np

        state = dict(state)
        x = state.pop("__x", None)
        self._stepped = bool(state.pop("__stepped", False))
        self._init_inputs = state.pop("__init_inputs", None)
        super()._set_fmu_state(state)
        self._x = None if x is None else np.array(x, dtype=float)
