"""Flexible multibody NREL 5-MW (exudyn) as a pythonfmu FMI 2.0 Co-Simulation slave
(``nrel5mw_exudyn`` in ``cosim.plants``, built by ``cosim.fmus.exudyn_turbine``).

Same variables as the ``nrel5mw`` plant (``fmus/turbine_slave.py``): inputs wind_speed (m/s),
pitch_command (rad), gen_torque_command (N m, HSS); tunable parameters ice, hold_rotor_speed,
rotor_speed_0, shear_exp, tower_shadow, air_density; fixed parameters pitch_0, gen_torque_0,
azimuth_0, init_steady, internal_step (s, exudyn's generalized-alpha step; the aerodynamic loads
are updated before every one of these steps); outputs ``cosim.models.turbine.plant.OUTPUT_NAMES``
plus tip_edge_disp_1/2/3 (m, in-plane tip deflection, positive in the direction of rotation) and
root_edge_moment_1/2/3 (N m, in-plane moment at the innermost blade hinge).  Further fixed
parameter settle_time (s): with init_steady the structure settles for this long under gravity,
centrifugal and aerodynamic loads with the rotor held (see ``cosim.models.turbine.exudyn_nrel5mw``).

Model: ``cosim.models.turbine.exudyn_nrel5mw.FlexibleTurbine`` (exudyn kinematic tree + BEM).
FMU state get/set: exudyn's coordinates and velocities plus the inflow and actuator states.
"""
from __future__ import annotations

import math

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.enums import Fmi2Initial, Fmi2Status


class TurbineExudyn(Fmi2Slave):
    """NREL 5-MW: flexible tower and blades (exudyn), drive train, pitch actuator, BEM."""

    author = "cosim-adaptive"
    description = ("NREL 5-MW flexible multibody plant (exudyn): inputs wind_speed, pitch_command, "
                   "gen_torque_command")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        from cosim.models.turbine.exudyn_nrel5mw import EXTRA_OUTPUTS
        from cosim.models.turbine.params import nrel5mw
        from cosim.models.turbine.plant import INPUT_NAMES, OUTPUT_NAMES

        p = self._p = nrel5mw()
        self.wind_speed = p.rated_wind_speed
        self.pitch_command = 0.0
        self.gen_torque_command = p.rated_gen_torque
        units = {"wind_speed": "m/s", "pitch_command": "rad", "gen_torque_command": "N m (HSS)"}
        for name in INPUT_NAMES:
            self.register_variable(Real(name, causality=Fmi2Causality.input,
                                        variability=Fmi2Variability.continuous,
                                        description=units[name]))
        tunable = {"ice": (0.0, "icing level 0..1: Cl x (1 - 0.3 ice), Cd x (1 + 2 ice)"),
                   "hold_rotor_speed": (0.0, "1: rotor speed held at rotor_speed_0"),
                   "rotor_speed_0": (p.rated_rotor_speed, "initial (or held) rotor speed, rad/s"),
                   "shear_exp": (0.2, "power-law wind shear exponent"),
                   "tower_shadow": (1.0, "1: potential-flow tower shadow on, 0: off"),
                   "air_density": (p.air_density, "kg/m^3")}
        fixed = {"pitch_0": (0.0, "initial pitch, rad"),
                 "gen_torque_0": (p.rated_gen_torque, "initial generator torque, N m (HSS)"),
                 "azimuth_0": (0.0, "initial azimuth of blade 1, rad (0 = up)"),
                 "init_steady": (1.0, "1: start with inflow and deflections settled"),
                 "internal_step": (0.025, "exudyn generalized-alpha step, s"),
                 "settle_time": (8.0, "settling time of the initial deflections, s")}
        for table, var in ((tunable, Fmi2Variability.tunable), (fixed, Fmi2Variability.fixed)):
            for name, (value, desc) in table.items():
                setattr(self, name, float(value))
                self.register_variable(Real(name, causality=Fmi2Causality.parameter,
                                            variability=var, initial=Fmi2Initial.exact,
                                            description=desc))
        for name, value, desc in (("rotor_radius", p.tip_radius, "tip radius, m"),
                                  ("gear_ratio", p.gear_ratio, "gearbox ratio")):
            setattr(self, name, float(value))
            self.register_variable(Real(name, causality=Fmi2Causality.calculatedParameter,
                                        variability=Fmi2Variability.fixed,
                                        initial=Fmi2Initial.calculated, description=desc))
        self._outputs = tuple(OUTPUT_NAMES) + tuple(EXTRA_OUTPUTS)
        for name in self._outputs:
            setattr(self, name, 0.0)
            self.register_variable(Real(name, causality=Fmi2Causality.output,
                                        variability=Fmi2Variability.continuous))
        self._model = None
        self._init_inputs = None
        self._stepped = False
        self._held = None

    # --- helpers ------------------------------------------------------------------------
    def _inputs(self):
        return [float(self.wind_speed), float(self.pitch_command), float(self.gen_torque_command)]

    def _params(self):
        return {"ice": float(self.ice), "shear_exp": float(self.shear_exp),
                "tower_shadow": float(self.tower_shadow), "air_density": float(self.air_density)}

    def _initialise(self):
        from cosim.models.turbine.exudyn_nrel5mw import FlexibleTurbine, FlexSettings

        if self._model is None:
            self._model = FlexibleTurbine(self._p, FlexSettings(solver_step=float(self.internal_step)))
        u = self._inputs()
        self._model.initialise(u[0], float(self.rotor_speed_0), float(self.pitch_0),
                               float(self.gen_torque_0), float(self.azimuth_0),
                               steady=bool(self.init_steady), q=self._params(),
                               settle_time=float(self.settle_time))
        self._init_inputs = u
        self._held = None
        self._store(self._model.outputs(u[0]))

    def _store(self, y):
        for name in self._outputs:
            setattr(self, name, float(y[name]))

    # --- FMI ----------------------------------------------------------------------------
    def exit_initialization_mode(self):
        if not self.internal_step > 0:
            raise ValueError(f"internal_step must be > 0, got {self.internal_step}")
        self._initialise()

    def do_step(self, current_time: float, step_size: float) -> bool:
        if self._model is None or (not self._stepped and self._inputs() != self._init_inputs):
            self._initialise()
        if step_size <= 0.0:
            return step_size == 0.0
        m = self._model
        m.q = self._params()
        held = float(self.rotor_speed_0) if self.hold_rotor_speed else None
        if held != self._held:
            m.hold_rotor(held)
            self._held = held
        u = self._inputs()
        try:
            m.advance(step_size, *u)
            y = m.outputs(u[0])
        except RuntimeError as err:
            self.log(f"exudyn turbine failed at t = {current_time:.6g} s: {err}",
                     status=Fmi2Status.error)
            return False
        if not all(map(math.isfinite, y.values())):
            self.log(f"non-finite turbine state at t = {current_time + step_size:.6g} s "
                     f"(inputs {u})", status=Fmi2Status.error)
            return False
        self._stepped = True
        self._store(y)
        return True

    # --- FMU state: registered variables plus the model's state ---------------------------
    def _get_fmu_state(self):
        state = super()._get_fmu_state()
        state["__model"] = None if self._model is None else self._model.get_state()
        state["__stepped"] = self._stepped
        state["__init_inputs"] = self._init_inputs
        state["__held"] = self._held
        return state

    def _set_fmu_state(self, state):
        state = dict(state)
        model = state.pop("__model", None)
        self._stepped = bool(state.pop("__stepped", False))
        self._init_inputs = state.pop("__init_inputs", None)
        self._held = state.pop("__held", None)
        super()._set_fmu_state(state)
        if model is not None:
            if self._model is None:
                from cosim.models.turbine.exudyn_nrel5mw import FlexibleTurbine, FlexSettings
                self._model = FlexibleTurbine(self._p,
                                              FlexSettings(solver_step=float(self.internal_step)))
            self._model.set_state(model)
