"""Compatibility names: the master is now split into ``cosim.system`` (Connection, Event,
SystemStructure), ``cosim.algorithms`` (Jacobi, GaussSeidel), ``cosim.manipulators`` (events),
``cosim.observers`` and ``cosim.execution`` (the loop; ``Master`` is ``Execution``)."""
from cosim.errors import AlgebraicLoopError, SimulationError  # noqa: F401
from cosim.execution import Execution as Master, RunSummary  # noqa: F401
from cosim.system import Connection, Event  # noqa: F401
