"""Model Exchange driver: integrates an FMU between communication points with fmpy's CVODE.

As ``fmpy.simulate_fmu`` does, one CVODE integration runs across communication points and is
restarted (``reset``) only where the right-hand side jumps: after an event (time events from
``nextEventTime``, state events from the event indicators, step events from
``completedIntegratorStep``), after a parameter change, and after an input that changed at a
communication point.  Discrete inputs and parameters are set in event mode followed by event
iteration; continuous inputs in continuous-time mode.  ``terminateSimulation`` from the event
update or from ``completedIntegratorStep`` raises ``TerminationRequested``.
"""
from __future__ import annotations

import math

from cosim.fmi.termination import TerminationRequested


class _HeldInputs:
    """Inputs are held constant between communication points (zero-order hold), set by the
    master before each step, so the solver's input hook has nothing to do."""

    def apply(self, *args, **kwargs) -> None:
        return None

    def nextEvent(self, time: float) -> float:
        return float("inf")


def _close(a: float, b: float) -> bool:
    """fmpy's closeness of two times (its ``isclose``: relative 1e-9, absolute 1e-12)."""
    return math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-12)


class ModelExchangeDriver:
    """Steps an initialised ME instance (``fmu``, fmpy FMU2Model/FMU3Model) through time.

    md: its model description; fmi3: FMI 3; rtol: CVODE's relative tolerance;
    max_step: CVODE's largest internal step, s (inf: none)."""

    def __init__(self, fmu, md, fmi3: bool, rtol: float, max_step: float = math.inf):
        self.fmu, self.md, self.fmi3, self.rtol, self.max_step = fmu, md, fmi3, rtol, max_step
        self.solver = None
        self.next_event_time: float | None = None
        self.time = 0.0
        self._step_events = bool(md.modelExchange.needsCompletedIntegratorStep)

    def start(self, t0: float) -> None:
        """After exitInitializationMode: initial event iteration, continuous-time mode, solver."""
        self.time = t0
        self.event_iteration()
        self.fmu.enterContinuousTimeMode()
        self.solver = self._make_solver(t0)

    def event_iteration(self) -> None:
        """Update discrete states until no further event is needed; note the next time event."""
        update = self.fmu.updateDiscreteStates if self.fmi3 else self.fmu.newDiscreteStates
        needed, terminate = True, False
        while needed and not terminate:
            needed, terminate, _, _, defined, t_next = update()
        if terminate:
            raise TerminationRequested(self.time, how="event update")
        self.next_event_time = t_next if defined else None

    def in_event_mode(self, action) -> None:
        """Enter event mode at the current time, run ``action()`` (set discrete inputs or
        parameters), iterate, return to continuous-time mode and restart the solver."""
        self.fmu.enterEventMode()
        action()
        self.event_iteration()
        self.fmu.enterContinuousTimeMode()
        self.solver.reset(self.time)

    def continuous_input_changed(self) -> None:
        """A continuous input jumped at the current time: restart the solver from there."""
        self.solver.reset(self.time)

    def _make_solver(self, t0: float):
        from fmpy.sundials import CVodeSolver

        fmu = self.fmu
        nx, nz = self.md.numberOfContinuousStates, self.md.numberOfEventIndicators
        if self.fmi3:  # array states, sized by structural parameters: ask the instance
            nx, nz = fmu.getNumberOfContinuousStates(), fmu.getNumberOfEventIndicators()
        return CVodeSolver(
            nx=nx,
            nz=nz,
            get_x=fmu.getContinuousStates,
            set_x=fmu.setContinuousStates,
            get_dx=fmu.getContinuousStateDerivatives if self.fmi3 else fmu.getDerivatives,
            get_z=fmu.getEventIndicators,
            get_nominals=fmu.getNominalsOfContinuousStates,
            set_time=fmu.setTime,
            input=_HeldInputs(),
            startTime=t0,
            maxStep=self.max_step,
            relativeTolerance=self.rtol,
            maxNumSteps=100000,
        )

    def integrate(self, t_end: float) -> None:
        """Integrate from the current time to ``t_end``, handling the events on the way."""
        fmu = self.fmu
        while self.time < t_end and not _close(self.time, t_end):
            target, te = t_end, self.next_event_time
            if te is not None and te < target and not _close(te, target):
                target = te
            time_event = te is not None and _close(target, te)
            state_event, _, time = self.solver.step(self.time, target)
            self.time = time
            fmu.setTime(time)
            step_event = False
            if self._step_events:
                step_event, terminate = fmu.completedIntegratorStep()
                if terminate:
                    raise TerminationRequested(time, how="completedIntegratorStep")
            if state_event or (time_event and _close(time, te)) or step_event:
                self.in_event_mode(lambda: None)
        if _close(self.time, t_end):
            self.time = t_end
