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

from cosim.fmi.termination import TerminationRequested, fmi2_discard_is_termination
from cosim.fmi.values import raw_function

_FMI2_DISCARD = 2
_WARNING = 1  # statuses above fmi2Warning / fmi3Warning are failures


class CoSimulationDriver:
    """Steps an initialised CS instance (fmpy FMU2Slave/FMU3Slave); fmi3: FMI 3."""

    def __init__(self, fmu, fmi3: bool):
        self.fmu, self.fmi3 = fmu, fmi3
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
            terminate, last = self._step_fmi3(t, h)
            if terminate:
                raise TerminationRequested(max(last, t), how="fmi3DoStep")
            return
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

    def _step_fmi3(self, t: float, h: float) -> tuple[bool, float]:
        """(terminateSimulation, lastSuccessfulTime) of one fmi3DoStep."""
        if self._do_step is None:
            _, terminate, _, last = self.fmu.doStep(currentCommunicationPoint=t,
                                                    communicationStepSize=h)
            return terminate, last
        status = self._do_step(self._handle, c_double(t), c_double(h), self._true, *self._out_ptrs)
        if status > _WARNING:
            raise FMICallException(function=self._name, status=status)
        return self._out[1].value, self._out[3].value


def fast_step(comp):
    """The whole communication step of an FMI 2 CS ``FMUComponent`` in one function
    ``(t, h)``: the changed float inputs written (``VariableIO.write_changed``), ``fmi2DoStep``,
    the float outputs read, with the FMU's own C functions and the ctypes arrays made once
    (``VariableIO.bind``), and the outputs put into ``comp.outputs``; what ``comp.step`` did
    through ``CoSimulationDriver.step`` and ``read_into``, without their calls.  None when that does not
    apply (FMI 3, Model Exchange, an FMI call logger, inputs or outputs of other types), and
    the component steps as before.  Failures raise what those raise: ``FMICallException``,
    ``TerminationRequested``; a failed read a ``ComponentError``."""
    from cosim.errors import ComponentError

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
