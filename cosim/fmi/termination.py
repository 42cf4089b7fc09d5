"""An FMU that asks to end the simulation: a normal end of the run, not a failure.

FMI 2 Co-Simulation: ``fmi2DoStep`` returns ``fmi2Discard`` and ``fmi2GetBooleanStatus
(fmi2Terminated)`` is true (``fmi2GetRealStatus(fmi2LastSuccessfulTime)`` says up to when).
FMI 3 Co-Simulation: ``fmi3DoStep`` sets ``terminateSimulation`` (with ``lastSuccessfulTime``).
Model Exchange (both): ``terminateSimulation`` from the event update or from
``completedIntegratorStep``.  The driver raises ``TerminationRequested``; the master ends the run
there, keeps every row up to and including ``time`` and reports ``str(exc)`` as one line.
"""
from __future__ import annotations

from cosim.core.errors import ComponentError

#: fmi2StatusKind values (FMI 2.0 standard, section 4.2.3)
FMI2_LAST_SUCCESSFUL_TIME = 2
FMI2_TERMINATED = 3


class TerminationRequested(ComponentError):
    """The FMU asked to end the simulation at ``time`` (s): the run ends normally there.

    The master recognises it by ``ends_run`` (any component may raise it); ``component`` is
    filled in by the component that raises it."""

    ends_run = True

    def __init__(self, time: float, component: str = "", how: str = "terminateSimulation"):
        self.time, self.component, self.how = float(time), component, how
        who = f"FMU '{component}'" if component else "the FMU"
        super().__init__(f"{who} requested the end of the simulation at t = {self.time:.6g} s ({how})")


def fmi2_discard_is_termination(fmu, t_default: float) -> float | None:
    """After ``fmi2Discard`` from doStep: the last successful time if the slave says it has
    terminated (``fmi2Terminated``), else None (a discarded step is then an error)."""
    try:
        if not fmu.getBooleanStatus(FMI2_TERMINATED):
            return None
    except Exception:  # the status query is optional in FMI 2: no answer, no termination
        return None
    try:
        return float(fmu.getRealStatus(FMI2_LAST_SUCCESSFUL_TIME))
    except Exception:
        return t_default
