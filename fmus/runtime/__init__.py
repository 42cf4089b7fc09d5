"""Run-time helpers bundled into the plant FMUs (pythonfmu slaves), next to their physics.

``StartOutputs`` makes a slave's outputs in initialisation mode those of its start values:
libcosim (and other masters) read outputs between ``enterInitializationMode`` and
``exitInitializationMode`` to initialise connected inputs, so a plant started off rest must
show its real initial state there, not the defaults its outputs were created with.
"""
from __future__ import annotations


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
        write = name if callable(name) else (lambda value: setattr(self, name, value))

        def put(value):
            write(value)
            if self._initialising:
                self._stale = True
        return put

    def start_getter(self, name):
        read = name if callable(name) else (lambda: getattr(self, name))

        def get():
            if self._stale:
                self._stale = False
                self.start_outputs()
            return read()
        return get

    def enter_initialization_mode(self):
        self._initialising = True
        self._stale = True

    def leave_initialisation(self) -> None:
        """Call first in ``exit_initialization_mode``: the outputs of the final start values."""
        self._initialising = False
        self._stale = False
        self.start_outputs()
