"""A configured cosim controller (or signal source) as a pythonfmu3 FMI 3.0 Co-Simulation slave.

The FMI 3.0 counterpart of ``cosim.export.controller_slave`` (``cosim export-fmu --fmi 3``, built by
``cosim.export.controller_fmu3``), with the same behaviour: the component is constructed at instantiation
from the settings baked into the generated script, every component input becomes a Float64
input and every output a Float64 output; entering initialisation mode sets the component up at
the start time ``fmi3EnterInitializationMode`` gives; outputs read in initialisation mode (and on
leaving it) are its first outputs from the inputs set so far (``init_outputs``); ``fmi3DoStep(t,
h)`` calls ``step(t, h)`` (inputs sampled at t, outputs held over [t, t + h)).  FMI 3.0 asks for
exactly one independent variable: ``time`` (s), the start of the last step taken, after it its
end.  An exception in the component makes ``fmi3DoStep`` log it and return fmi3Error.
"""
from __future__ import annotations

from pythonfmu3 import Float64, Fmi3Causality, Fmi3Slave, Fmi3Variability
from pythonfmu3.enums import Fmi3Status

from cosim.export.controller_slave import ComponentLifecycle


class ControllerSlave3(ComponentLifecycle, Fmi3Slave):
    """Base of the exported FMI 3.0 component FMUs; subclasses set the class attributes of
    ``ComponentLifecycle``."""

    ERROR = Fmi3Status.error

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.time = 0.0
        self.register_variable(Float64(
            "time", causality=Fmi3Causality.independent, variability=Fmi3Variability.continuous,
            description="simulation time, s", getter=lambda: self.time))
        self.make_component(Float64, Fmi3Causality, Fmi3Variability.continuous)

    def setup_experiment(self, start_time: float) -> None:
        self.bridge.t0 = self.time = float(start_time)
