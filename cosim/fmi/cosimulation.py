"""Co-Simulation driver: the FMU's own ``doStep`` from one communication point to the next.

A termination request (``cosim.fmi.termination``) raises ``TerminationRequested`` at the FMU's
last successful time; any other error status propagates as fmpy's exception (the component
turns it into a ``ComponentError`` with the FMU's last log message).
"""
from __future__ import annotations

from cosim.fmi.termination import TerminationRequested, fmi2_discard_is_termination

_FMI2_DISCARD = 2


class CoSimulationDriver:
    """Steps an initialised CS instance (fmpy FMU2Slave/FMU3Slave); fmi3: FMI 3."""

    def __init__(self, fmu, fmi3: bool):
        self.fmu, self.fmi3 = fmu, fmi3

    def step(self, t: float, h: float) -> None:
        """doStep from t over h; TerminationRequested when the FMU asks to end the run."""
        if self.fmi3:
            # (eventHandlingNeeded, terminateSimulation, earlyReturn, lastSuccessfulTime)
            _, terminate, _, last = self.fmu.doStep(currentCommunicationPoint=t,
                                                        communicationStepSize=h)
            if terminate:
                raise TerminationRequested(max(last, t), how="fmi3DoStep")
            return
        try:
            self.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        except Exception as exc:
            if getattr(exc, "status", None) == _FMI2_DISCARD:
                last = fmi2_discard_is_termination(self.fmu, t)
                if last is not None:
                    raise TerminationRequested(last, how="fmi2Discard, fmi2Terminated") from None
            raise
