"""A configured cosim controller (or signal source) as a pythonfmu FMI 2.0 Co-Simulation slave.

``cosim export-fmu`` (``cosim.export.controller_fmu``) writes a small script that subclasses
``ControllerSlave`` with the component's class (``module:Class``), name and parameters baked in
as class attributes, and builds it with pythonfmu.  The FMU then behaves as the component does
inside ``cosim run``:

- at instantiation the component is constructed from the baked-in settings (its variables become
  the FMU's: every component input an FMI input, every output an FMI output);
- on entering initialisation mode it is set up (heavy objects: NLPs, compiled CasADi functions);
  its outputs read in initialisation mode (and on leaving it) are its first outputs computed from
  the inputs set so far (``init_outputs``), as FMI asks of calculated outputs -- libcosim reads
  them in its initialisation iterations;
- ``doStep(t, h)`` calls ``step(t, h)``: the inputs set before the call are sampled at t and the
  outputs, read after it, are the command held over [t, t + h).  Under a Jacobi master (libcosim,
  fmpy's loops) that is the timing of a Python controller in ``cosim run`` with
  ``algorithm = "jacobi"``.

An exception in the component makes ``doStep`` log it and return fmi2Error.
"""
from __future__ import annotations

import importlib
import traceback
from typing import Any, ClassVar

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.enums import Fmi2Status


def load_class(path: str):
    """``"package.module:Class"`` -> the class."""
    module, _, name = path.partition(":")
    return getattr(importlib.import_module(module), name)


class _Bridge:
    """The component and its initialisation state, shared by the FMI variable accessors (which
    close over this object, not over the slave)."""

    def __init__(self, component):
        self.component = component
        self.t0 = 0.0
        self.initializing = False
        #: inputs changed since the outputs were last computed (``init_outputs`` of a stateful
        #: controller, e.g. one that learns, is called again only when they did)
        self.stale = True

    def set_input(self, name: str, value: float) -> None:
        value = float(value)
        if value != self.component.inputs.get(name):  # a master may set the same values again
            self.component.set_inputs({name: value})
            self.stale = True

    def output(self, name: str) -> float:
        if self.initializing and self.stale:  # FMI: outputs in initialisation mode follow inputs
            self.component.init_outputs(self.t0)
            self.stale = False
        return float(self.component.outputs[name])


class ComponentLifecycle:
    """The FMI calls of an exported component after instantiation, shared by the FMI 2.0 slave
    (below) and the FMI 3.0 one (``cosim.export.controller_slave3``); ``ERROR`` is the library's error
    status, ``time`` the end of the last step taken."""

    ERROR: ClassVar[Any] = Fmi2Status.error
    #: ``module:Class`` of the component (a ``cosim.core.component.PythonComponent``)
    COMPONENT_CLASS: ClassVar[str] = ""
    #: instance name the component was given in its scenario
    COMPONENT_NAME: ClassVar[str] = "ctrl"
    #: its parameters, as the scenario gave them (JSON types)
    PARAMETERS: ClassVar[dict[str, Any]] = {}
    component: Any
    bridge: _Bridge
    time: float = 0.0

    def make_component(self, variable, causality, continuous) -> None:
        """Construct the component from the class attributes and register its inputs and
        outputs as FMI variables: ``variable`` is the library's float variable class,
        ``causality`` its causality enum, ``continuous`` its continuous variability."""
        cls = load_class(self.COMPONENT_CLASS)
        self.component = comp = cls(self.COMPONENT_NAME, **self.PARAMETERS)
        self.bridge = bridge = _Bridge(comp)
        register = self.register_variable  # type: ignore[attr-defined]
        for name in list(comp.inputs):
            register(variable(name, causality=causality.input, variability=continuous,
                              getter=(lambda n=name: float(comp.inputs[n])),
                              setter=(lambda v, n=name: bridge.set_input(n, v))))
        for name in list(comp.outputs):
            register(variable(name, causality=causality.output, variability=continuous,
                              getter=(lambda n=name: bridge.output(n))))

    def enter_initialization_mode(self) -> None:
        self.component.setup(self.bridge.t0)
        self.bridge.initializing = True
        self.bridge.stale = True

    def exit_initialization_mode(self) -> None:
        if self.bridge.stale:
            self.component.init_outputs(self.bridge.t0)
        self.bridge.initializing = False

    def do_step(self, current_time: float, step_size: float) -> bool:
        try:
            self.component.step(current_time, step_size)
        except Exception:  # reported through the FMI logger, the step fails with an error status
            self.log(f"{self.COMPONENT_NAME} failed at t = {current_time:g} s:\n"
                     f"{traceback.format_exc()}", status=self.ERROR)
            return False
        self.time = current_time + step_size
        return True

    def terminate(self) -> None:
        self.component.terminate()


class ControllerSlave(ComponentLifecycle, Fmi2Slave):
    """Base of the exported component FMUs; subclasses set the class attributes of
    ``ComponentLifecycle``."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.make_component(Real, Fmi2Causality, Fmi2Variability.continuous)

    def setup_experiment(self, start_time: float, stop_time, tolerance) -> None:
        self.bridge.t0 = float(start_time)
