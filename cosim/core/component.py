"""Component: anything the master steps.

Promise: a component has named real inputs, outputs and parameters; ``setup(t0)`` builds its
heavy objects and makes outputs valid at ``t0``; ``step(t, h)`` advances it from ``t`` to
``t + h`` using the inputs last set, after which its outputs are the values at ``t + h``;
``terminate()`` frees it (called on every path, also after errors).

Two kinds: FMUs (``cosim.fmi``) and Python components (this module's ``PythonComponent``:
controllers and signal sources).

The master's time semantics (see ``cosim.master.algorithms``): a component's outputs at a communication
point t are read before it steps; a Python controller's ``step(t, h)`` samples its inputs at t and
its outputs are the command held over [t, t + h) (zero-order hold).  With ``gauss-seidel`` a
controller is ordered before the plant it reads (the plant's outputs at t are its state, known
before it steps), so the plant steps with the command computed from its own outputs at t: zero-delay
sampled control.  With ``jacobi`` every component reads the outputs of the last communication point
before any of them steps, so a command reaches the plant one communication step later.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any, ClassVar

from cosim.core.errors import ComponentError  # noqa: F401  (re-exported: components raise it)
from cosim.core.settings import as_dict, parse, renamed_keys


class Component:
    """Base interface.  Subclasses fill ``inputs``/``outputs`` (name -> current float value)."""

    #: True when outputs at t depend on inputs at t (used by gauss-seidel ordering and the
    #: algebraic-loop check).  Python controllers: True.  Plant FMUs whose outputs are states:
    #: False.
    feedthrough: bool = True

    #: True when step(t, h) computes the outputs that belong to time t (a sampled controller or a
    #: source); False when outputs after step(t, h) belong to t + h (an FMU).  The recorder uses it.
    samples_at_step_start: bool = True

    #: names of the outputs whose values are always Python floats (never an int, a Boolean, a
    #: string or a numpy scalar): the recorder keeps them as float64 without looking at each
    #: value.  An FMU's Real/Float64 outputs; none for components that may publish anything.
    float_outputs: frozenset[str] = frozenset()

    def __init__(self, name: str):
        self.name = name
        self.inputs: dict[str, float] = {}
        self.outputs: dict[str, float] = {}
        self.parameters: dict[str, Any] = {}
        #: communication steps per component step (multi-rate); set by the scenario
        self.rate: int = 1
        #: seconds of wall time spent in this component (setup + steps), filled by the master
        self.wall_time: float = 0.0
        #: the run's results directory (set before setup by ``cosim run``; None outside a run),
        #: for components that write files of their own (e.g. a controller library's log files)
        self.run_dir: Path | None = None
        #: seconds of wall time one step may take (``step_timeout``); None: no limit
        self.step_timeout: float | None = None

    # --- life cycle -----------------------------------------------------------------------
    def setup(self, t0: float) -> None:
        """Build heavy objects, initialise; outputs valid at t0."""

    def init_outputs(self, t0: float) -> None:
        """Called after setup with the inputs routed at t0, again whenever they change while the
        initial values settle (``cosim.master.initialization``): feedthrough components compute their
        first outputs from them here (FMUs in initialization mode).  Default: nothing."""

    def end_initialization(self, t0: float) -> None:
        """Called once the initial values settled, before the first step (FMUs leave
        initialization mode).  Default: nothing."""

    def step(self, t: float, h: float) -> None:
        """Advance from t to t + h with the inputs last set."""
        raise NotImplementedError

    def terminate(self) -> None:
        """Free resources.  Must be safe to call twice and after a failed setup."""

    # --- values ---------------------------------------------------------------------------
    def set_inputs(self, values: dict[str, float]) -> None:
        self.inputs.update(values)

    def set_parameter(self, name: str, value: Any) -> None:
        """Change a parameter between steps (events).  Default: store it."""
        if name not in self.parameters:
            raise KeyError(name)
        self.parameters[name] = value

    def get_outputs(self) -> dict[str, float]:
        return self.outputs

    # --- optional state save/restore --------------------------------------------------------
    def get_state(self) -> Any:
        raise NotImplementedError(f"{type(self).__name__} cannot save its state")

    def set_state(self, state: Any) -> None:
        raise NotImplementedError(f"{type(self).__name__} cannot restore a state")

    def free_state(self, state: Any) -> None:
        """Release a state from ``get_state`` that is no longer needed.  Default: nothing."""

    # --- metrics -------------------------------------------------------------------------
    def metrics(self) -> dict[str, Any]:
        """Scalars (or short lists) this component adds to metrics.json under its name."""
        return {}


class PythonComponent(Component):
    """Base for controllers and signal sources written in Python.

    Subclasses declare ``INPUTS`` and ``OUTPUTS`` (name -> default value) and ``PARAMETERS``
    (name -> default value), then implement ``step``.  A generic component whose variables depend
    on its parameters (e.g. an NMPC whose inputs are its model's state names) may fill
    ``self.inputs`` / ``self.outputs`` in ``__init__`` after calling ``super().__init__``: the
    master only looks at the instance dictionaries, which must be complete after ``__init__``.  Unknown parameters are rejected with a
    ``ValueError`` naming them (the scenario loader turns that into exit code 2).
    """

    INPUTS: ClassVar[dict[str, float]] = {}
    OUTPUTS: ClassVar[dict[str, float]] = {}
    PARAMETERS: ClassVar[dict[str, Any]] = {}
    #: the typed settings (a dataclass built with ``cosim.core.settings.setting`` fields); when set,
    #: the parameters are parsed by ``cosim.core.settings.parse`` into ``self.settings`` (unknown keys,
    #: wrong types and values out of range are an InputError naming the key path)
    Settings: ClassVar[type | None] = None
    #: unit of each input and output (``cosim.core.units`` names, e.g. ``{"force": "N"}``), checked
    #: against the connected variables at build time; a component whose variables depend on its
    #: settings fills ``self.units`` in ``__init__`` instead.  Unlisted variables are unchecked.
    UNITS: ClassVar[dict[str, str]] = {}

    def __init__(self, name: str, **parameters: Any):
        super().__init__(name)
        self.inputs = dict(self.INPUTS)
        self.outputs = dict(self.OUTPUTS)
        if self.Settings is not None:
            self.settings = parse(self.Settings, parameters, where=f"components.{name}.parameters")
            self.parameters = as_dict(self.settings)
            return
        unknown = set(parameters) - set(self.PARAMETERS)
        if unknown:
            raise ValueError(
                f"component '{name}' ({type(self).__name__}): unknown parameter(s) "
                f"{', '.join(sorted(unknown))}; known: {', '.join(sorted(self.PARAMETERS)) or 'none'}"
            )
        self.parameters = {**self.PARAMETERS, **parameters}

    def p(self, name: str) -> Any:
        """The setting ``name`` (typed settings first, else the parameter dict)."""
        if self.Settings is not None:
            return getattr(self.settings, name)
        return self.parameters[name]

    def set_parameter(self, name: str, value: Any) -> None:
        """Change a setting between steps (events), checked like the scenario's value."""
        if self.Settings is None:
            return super().set_parameter(name, value)
        current = renamed_keys(self.Settings).get(name)   # an old name: parse renames it
        values = {**{k: v for k, v in self.parameters.items() if k != current}, name: value}
        self.settings = parse(self.Settings, values, where=f"components.{self.name}.parameters")
        self.parameters = as_dict(self.settings)


def check_finite(component: Component) -> None:
    """Raise ComponentError naming the first non-finite output."""
    for k, v in component.outputs.items():
        if isinstance(v, (str, bytes)):  # FMI String and Binary outputs
            continue
        if not math.isfinite(v):
            raise ComponentError(f"output '{k}' is {v}")
