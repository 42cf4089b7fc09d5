"""Flexible multibody NREL 5-MW (exudyn) as a pythonfmu FMI 2.0 Co-Simulation slave
(``nrel5mw_exudyn`` in ``cosim.plants``, built by ``cosim.fmus.exudyn_turbine``).

Same variables as the ``nrel5mw`` plant (``fmus/turbine_slave.py``): inputs wind_speed (m/s),
pitch_command (rad), gen_torque_command (N m, HSS); tunable parameters ice, hold_rotor_speed,
rotor_speed_0, shear_exp, tower_shadow, air_density; fixed parameters pitch_0, gen_torque_0,
azimuth_0, init_steady, internal_step (s; here exudyn's generalized-alpha step, the aerodynamic
loads being updated before every one of these steps; its description is inherited from the
nrel5mw slave); outputs ``cosim.models.turbine.plant.OUTPUT_NAMES``
plus tip_edge_disp_1/2/3 (m, in-plane tip deflection, positive in the direction of rotation) and
root_edge_moment_1/2/3 (N m, in-plane moment at the innermost blade hinge).  Further fixed
parameter settle_time (s): with init_steady the structure settles for this long under gravity,
centrifugal and aerodynamic loads with the rotor held (see ``cosim.models.turbine.exudyn_nrel5mw``).
Fixed parameter blade_torsion (default 0): 1 adds the blade torsion hinges, with the elastic twist
seen by the aerodynamics (``FlexSettings.blade_torsion``).

Model: ``cosim.models.turbine.exudyn_nrel5mw.FlexibleTurbine`` (exudyn kinematic tree + BEM).
FMU state get/set: exudyn's coordinates and velocities plus the inflow and actuator states.
"""
from __future__ import annotations

import math

from pythonfmu import Fmi2Causality, Fmi2Variability, Real
from pythonfmu.enums import Fmi2Initial, Fmi2Status

import cosim.fmus.turbine_slave as rigid
from cosim.models.turbine.exudyn_nrel5mw import EXTRA_OUTPUTS, FlexibleTurbine, FlexSettings


class TurbineExudyn(rigid.Turbine):
    """NREL 5-MW: flexible tower and blades (exudyn), drive train, pitch actuator, BEM.  The
    variables are the ``nrel5mw`` plant's (inherited declarations) plus the extra outputs."""

    author = "cosim-adaptive"
    description = ("NREL 5-MW flexible multibody plant (exudyn): inputs wind_speed, pitch_command, "
                   "gen_torque_command")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)

        self.settle_time = 8.0
        self.register_variable(Real("settle_time", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.fixed, initial=Fmi2Initial.exact,
                                    description="settling time of the initial deflections, s"))
        self.blade_torsion = 0.0
        self.register_variable(Real("blade_torsion", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.fixed, initial=Fmi2Initial.exact,
                                    description="1: blade torsion hinges, twist seen by the BEM"))
        for name in EXTRA_OUTPUTS:
            setattr(self, name, 0.0)
            self.register_variable(Real(name, causality=Fmi2Causality.output,
                                        variability=Fmi2Variability.continuous))
        self._outputs = tuple(self._outputs) + tuple(EXTRA_OUTPUTS)
        self._model = None
        self._held = None

    # --- helpers (inputs as in the nrel5mw slave) --------------------------------------------
    def _params(self):
        return {"ice": float(self.ice), "shear_exp": float(self.shear_exp),
                "tower_shadow": float(self.tower_shadow), "air_density": float(self.air_density)}

    def _settings(self):
        return FlexSettings(solver_step=float(self.internal_step),
                            blade_torsion=bool(float(self.blade_torsion)))

    def _initialise(self):
        if self._model is None:
            self._model = FlexibleTurbine(self._p, self._settings())
        self._model.wind_field = self._rotor_wind()   # full field (wind_field_file) or None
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

    # --- FMI (exit_initialization_mode inherited) --------------------------------------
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

    # --- FMU state: the nrel5mw slave's plus the exudyn model's ---------------------------
    def _get_fmu_state(self):
        state = super()._get_fmu_state()
        state["__model"] = None if self._model is None else self._model.get_state()
        state["__held"] = self._held
        return state

    def _set_fmu_state(self, state):
        state = dict(state)
        model = state.pop("__model", None)
        held = state.pop("__held", None)
        super()._set_fmu_state(state)
        self._held = held
        if model is not None:
            if self._model is None:
                self._model = FlexibleTurbine(self._p,
                                              self._settings())
            self._model.set_state(model)
