"""Model Exchange driver: integrates an FMU between communication points with fmpy's CVODE.

Time events (``nextEventTime``), state events (event indicators) and step events
(``completedIntegratorStep``) stop the integration and put the FMU through event mode with
event iteration, as the standard requires.
"""
from __future__ import annotations

import numpy as np

from cosim.errors import ComponentError


class _HeldInputs:
    """Inputs are held constant between communication points (zero-order hold), set by the
    master before each step, so the solver's input hook has nothing to do."""

    def apply(self, *args, **kwargs) -> None:
        return None

    def nextEvent(self, time: float) -> float:
        return float("inf")


def _close(a: float, b: float) -> bool:
    return bool(np.isclose(a, b, rtol=0, atol=1e-12 * max(1.0, abs(b))))


class ModelExchangeDriver:
    """Steps an initialised ME instance (``fmu``, fmpy FMU2Model/FMU3Model) through time.

    md: its model description; fmi3: FMI 3; rtol: CVODE's relative tolerance."""

    def __init__(self, fmu, md, fmi3: bool, rtol: float):
        self.fmu, self.md, self.fmi3, self.rtol = fmu, md, fmi3, rtol
        self.solver = None
        self.next_event_time: float | None = None

    def start(self, t0: float) -> None:
        """After exitInitializationMode: initial event iteration, continuous-time mode, solver."""
        self.event_iteration()
        self.fmu.enterContinuousTimeMode()
        self.solver = self._make_solver(t0)

    def event_iteration(self) -> None:
        """Update discrete states until no further event is needed; note the next time event."""
        fmu = self.fmu
        update = fmu.updateDiscreteStates if self.fmi3 else fmu.newDiscreteStates
        needed, terminate = True, False
        while needed and not terminate:
            needed, terminate, _, _, defined, t_next = update()
        if terminate:
            raise ComponentError("the FMU requested termination")
        self.next_event_time = t_next if defined else None

    def in_event_mode(self, t: float, action) -> None:
        """Enter event mode at ``t``, run ``action()`` (e.g. set a parameter), iterate, return to
        continuous-time mode and restart the solver (the right-hand side may have jumped)."""
        self.fmu.enterEventMode()
        action()
        self.event_iteration()
        self.fmu.enterContinuousTimeMode()
        self.solver.reset(t)

    def _make_solver(self, t0: float):
        from fmpy.sundials import CVodeSolver

        fmu = self.fmu
        return CVodeSolver(
            nx=self.md.numberOfContinuousStates,
            nz=self.md.numberOfEventIndicators,
            get_x=fmu.getContinuousStates,
            set_x=fmu.setContinuousStates,
            get_dx=fmu.getContinuousStateDerivatives if self.fmi3 else fmu.getDerivatives,
            get_z=fmu.getEventIndicators,
            get_nominals=fmu.getNominalsOfContinuousStates,
            set_time=fmu.setTime,
            input=_HeldInputs(),
            startTime=t0,
            relativeTolerance=self.rtol,
            maxNumSteps=100000,
        )

    def integrate(self, t: float, t_end: float) -> None:
        """Integrate from t to t_end, stopping at time and state events on the way."""
        fmu = self.fmu
        # inputs changed at the communication point: continuous inputs need no event, but the
        # solver must restart from the (possibly discontinuous) right-hand side
        self.solver.reset(t)
        time = t
        while time < t_end and not _close(time, t_end):
            target = t_end
            te = self.next_event_time
            if te is not None and time < te < target:
                target = te
            state_event, _, time = self.solver.step(time, target)
            fmu.setTime(time)
            time_event = te is not None and _close(time, te)
            step_event = False
            if self.md.modelExchange.needsCompletedIntegratorStep:
                step_event, terminate = fmu.completedIntegratorStep()
                if terminate:
                    raise ComponentError(f"the FMU requested termination at t = {time:g} s")
            if state_event or time_event or step_event:
                self.in_event_mode(time, lambda: None)
