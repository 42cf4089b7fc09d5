"""Co-Simulation driver: the FMU's own ``doStep`` from one communication point to the next.

The FMU's ``fmi2DoStep``/``fmi3DoStep`` is called directly (``cosim.fmi.values.raw_function``,
with the FMI 3 out-arguments made once), its status checked as fmpy checks it; an fmpy instance
with an FMI call logger goes through fmpy's ``doStep``.  A termination request
(``cosim.fmi.termination``) raises ``TerminationRequested`` at the FMU's last successful time; any
other error status raises fmpy's ``FMICallException`` (the component turns it into a
``ComponentError`` with the FMU's last log message).
"""
from __future__ import annotations

from ctypes import c_bool, c_double, c_void_p, pointer

from fmpy.fmi1 import FMICallException

from cosim.core.errors import ComponentError
from cosim.fmi.termination import TerminationRequested, fmi2_discard_is_termination
from cosim.fmi.values import raw_function

_FMI2_DISCARD = 2
_WARNING = 1  # statuses above fmi2Warning / fmi3Warning are failures


def uses_event_mode(md) -> bool:
    """An FMI 3 Co-Simulation FMU that declares ``hasEventMode``: instantiated with
    ``eventModeUsed`` and ``earlyReturnAllowed``, its events handled by the driver."""
    cs = md.coSimulation
    return md.fmiVersion.startswith("3") and cs is not None and bool(getattr(cs, "hasEventMode", False))


#: event iterations (updateDiscreteStates) at one instant before the step fails
MAX_EVENT_ITERATIONS = 100


class CoSimulationDriver:
    """Steps an initialised CS instance (fmpy FMU2Slave/FMU3Slave); fmi3: FMI 3; event_mode:
    the instance uses FMI 3 event mode with early return (``uses_event_mode``): a doStep that
    returns early is continued to the communication point after the event is handled in event
    mode (``enterEventMode``, ``updateDiscreteStates`` until no more are needed,
    ``enterStepMode``); ``events`` counts those instants."""

    def __init__(self, fmu, fmi3: bool, event_mode: bool = False):
        self.fmu, self.fmi3, self.event_mode = fmu, fmi3, event_mode
        self.events = 0
        self._name = "fmi3DoStep" if fmi3 else "fmi2DoStep"
        self._do_step, self._handle = raw_function(fmu, self._name), c_void_p(fmu.component)
        #: the step size as a ctypes double (made again only when it changes)
        self._h, self._c_h = None, c_double()
        #: FMI 3 out-arguments: eventHandlingNeeded, terminateSimulation, earlyReturn,
        #: lastSuccessfulTime
        self._out = (c_bool(), c_bool(), c_bool(), c_double())
        self._out_ptrs = tuple(pointer(x) for x in self._out)
        self._true = c_bool(True)

    def step(self, t: float, h: float) -> None:
        """doStep from t over h; TerminationRequested when the FMU asks to end the run."""
        if self.fmi3:
            now, end = t, t + h
            while True:
                # h itself first: (t + h) - t can differ from h in the last bit
                terminate, last, event, early = self._step_fmi3(now, h if now == t else end - now)
                if terminate:
                    raise TerminationRequested(max(last, t), how="fmi3DoStep")
                if event and self.event_mode:
                    self._handle_event(last)
                if not (early and self.event_mode and t <= last < end - 1e-12 * max(1.0, abs(end))):
                    return
                now = last
        try:
            if self._do_step is None:
                self.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
                return
            if h != self._h:
                self._h, self._c_h = h, c_double(h)
            status = self._do_step(self._handle, c_double(t), self._c_h, 1)
            if status > _WARNING:
                raise FMICallException(function=self._name, status=status)
        except Exception as exc:
            self.failed(exc, t)
            raise

    def failed(self, exc: Exception, t: float) -> None:
        """``fmi2DoStep`` from t failed with ``exc``: TerminationRequested when the FMU said
        discard because it terminated (``cosim.fmi.termination``); else nothing (re-raise)."""
        if getattr(exc, "status", None) == _FMI2_DISCARD:
            last = fmi2_discard_is_termination(self.fmu, t)
            if last is not None:
                raise TerminationRequested(last, how="fmi2Discard, fmi2Terminated") from None

    def _step_fmi3(self, t: float, h: float) -> tuple[bool, float, bool, bool]:
        """(terminateSimulation, lastSuccessfulTime, eventHandlingNeeded, earlyReturn) of one
        fmi3DoStep."""
        if self._do_step is None:
            event, terminate, early, last = self.fmu.doStep(currentCommunicationPoint=t,
                                                            communicationStepSize=h)
            return terminate, last, event, early
        status = self._do_step(self._handle, c_double(t), c_double(h), self._true, *self._out_ptrs)
        if status > _WARNING:
            raise FMICallException(function=self._name, status=status)
        return self._out[1].value, self._out[3].value, self._out[0].value, self._out[2].value

    def _handle_event(self, t: float) -> None:
        """The FMU's event at t (s), in event mode; TerminationRequested if it asks to end."""
        self.fmu.enterEventMode()
        self.leave_event_mode(t)
        self.events += 1

    def leave_event_mode(self, t: float) -> None:
        """In event mode at t (s): ``update_discrete_states``, then ``enterStepMode``."""
        self.update_discrete_states(t)
        self.fmu.enterStepMode()

    def update_discrete_states(self, t: float) -> None:
        """``updateDiscreteStates`` until no more are needed (at most ``MAX_EVENT_ITERATIONS``);
        TerminationRequested if the FMU asks to end the run."""
        for _ in range(MAX_EVENT_ITERATIONS):
            needed, terminate, *_ = self.fmu.updateDiscreteStates()
            if terminate:
                raise TerminationRequested(t, how="fmi3UpdateDiscreteStates")
            if not needed:
                break
        else:
            raise RuntimeError(f"event iteration at t = {t:g} s did not settle in "
                               f"{MAX_EVENT_ITERATIONS} updateDiscreteStates calls")


def fast_step(comp):
    """The whole communication step of an FMI 2 CS ``FMUComponent`` in one function
    ``(t, h)``: the changed float inputs written (``VariableIO.write_changed``), ``fmi2DoStep``,
    the float outputs read, with the FMU's own C functions and the ctypes arrays made once
    (``VariableIO.bind``), and the outputs put into ``comp.outputs``; what ``comp.step`` did
    through ``CoSimulationDriver.step`` and ``read_into``, without their calls.  None when that does not
    apply (FMI 3, Model Exchange, an FMI call logger, inputs or outputs of other types), and
    the component steps as before.  Failures raise what those raise: ``FMICallException``,
    ``TerminationRequested``; a failed read a ``ComponentError``."""
    drv, ins, outs = comp._driver, comp._in_io, comp._out_io
    if comp.interface != "cs" or comp.fmi3 or drv is None or drv._do_step is None:
        return None
    if outs._direct is None or len(outs.groups) != 1:
        return None
    if ins.groups and (ins._direct is None or len(ins.groups) != 1):
        return None
    do_step, handle = drv._do_step, drv._handle
    onames, _, oget, ohandle, ovrs, on, obuf, oname = outs._direct
    write_changed = ins.write_changed if ins.groups else None

    def step(t: float, h: float) -> None:
        if write_changed is not None:
            write_changed(comp._fmu, comp.inputs)
        if h != drv._h:
            drv._h, drv._c_h = h, c_double(h)
        status = do_step(handle, c_double(t), drv._c_h, 1)
        if status > _WARNING:
            exc = FMICallException(function="fmi2DoStep", status=status)
            drv.failed(exc, t)
            raise exc
        comp._time = t + h
        status = oget(ohandle, ovrs, on, obuf)
        if status > _WARNING:
            raise ComponentError(f"step at t = {t:g} s: {FMICallException(function=oname, status=status)}"
                                 f"{comp._last_log()}")
        comp.outputs.update(zip(onames, obuf))

    return step
