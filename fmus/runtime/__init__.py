"""Run-time helpers bundled into the plant FMUs (pythonfmu slaves), next to their physics.

``StartOutputs`` makes a slave's outputs in initialisation mode those of its start values:
libcosim (and other masters) read outputs between ``enterInitializationMode`` and
``exitInitializationMode`` to initialise connected inputs, so a plant started off rest must
show its real initial state there, not the defaults its outputs were created with.

The mixin also keeps a slave free of reference cycles: pythonfmu's default getters and setters
(and closures over ``self``) make every slave a cycle, freed only by Python's cyclic garbage
collector; an instance reset between runs (``cosim.fmi.pool``) then left its old slave, with its
compiled CasADi functions, waiting for a full collection (about 25 KiB of resident memory per run
for the pendulum until one came).  Here they hold the slave by a weak reference, so the old slave
is freed when pythonfmu drops it at ``fmi2Reset`` / ``fmi2FreeInstance``.
"""
from __future__ import annotations

import weakref

from pythonfmu import Fmi2Variability


class StartOutputs:
    """Mixin for a ``pythonfmu.Fmi2Slave``: outputs in initialisation mode follow the start
    values.

    The slave registers its inputs and parameters with ``setter=self.start_setter(name)`` and its
    outputs with ``getter=self.start_getter(name)`` (an attribute name, or a function that puts or
    gets the value), and implements ``start_outputs()`` (compute
    the initial state and outputs from the current attribute values).  A value set during
    initialisation mode marks the outputs stale; the next output read recomputes them (once for
    many sets, as libcosim sets each start value by its own call); leaving initialisation mode
    computes them from the final values.  Outside initialisation mode the getters and setters
    only read and write the attributes."""

    _initialising = False
    _stale = False

    def start_outputs(self) -> None:
        raise NotImplementedError

    def start_setter(self, name):
        me = weakref.ref(self)
        write = name if callable(name) else (lambda value: setattr(me(), name, value))

        def put(value):
            write(value)
            slave = me()
            if slave._initialising:
                slave._stale = True
        return put

    def start_getter(self, name):
        me = weakref.ref(self)
        read = name if callable(name) else (lambda: getattr(me(), name))

        def get():
            slave = me()
            if slave._stale:
                slave._stale = False
                slave.start_outputs()
            return read()
        return get

    def register_variable(self, var, nested: bool = True):
        """pythonfmu's ``register_variable``; a variable without a getter (setter) gets one that
        holds the slave weakly (pythonfmu's own would close over it)."""
        if not (nested and "." in var.name):
            me, name = weakref.ref(self), var.local_name
            if var.getter is None:
                var.getter = lambda: getattr(me(), name)
            if (var.setter is None and hasattr(self, name)
                    and var.variability != Fmi2Variability.constant):
                var.setter = lambda value: setattr(me(), name, value)
        super().register_variable(var, nested)

    def enter_initialization_mode(self):
        self._initialising = True
        self._stale = True

    def leave_initialisation(self) -> None:
        """Call first in ``exit_initialization_mode``: the outputs of the final start values."""
        self._initialising = False
        self._stale = False
        self.start_outputs()
