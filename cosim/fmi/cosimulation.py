"""Co-Simulation driver: the FMU's own ``doStep`` from one communication point to the next."""
from __future__ import annotations

from cosim.errors import ComponentError


class CoSimulationDriver:
    """Steps an initialised CS instance (fmpy FMU2Slave/FMU3Slave); fmi3: FMI 3."""

    def __init__(self, fmu, fmi3: bool):
        self.fmu, self.fmi3 = fmu, fmi3

    def step(self, t: float, h: float) -> None:
        result = self.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        # FMI 3: (eventHandlingNeeded, terminateSimulation, earlyReturn, lastSuccessfulTime)
        if self.fmi3 and result[1]:
            raise ComponentError(f"the FMU requested termination at t = {result[3]:g} s")
