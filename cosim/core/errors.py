"""The toolchain's errors: one base, two kinds a user sees, each with its exit code.

- ``InputError`` (exit 2): bad input caught before or while a run is set up -- a scenario or suite
  file, an FMU path, a variable name, a value, a controller setting.  One line, no traceback.
- ``SimulationError`` (exit 1): a run that failed -- names the component, the simulated time and
  the reason; every result row up to that time is on disk.
- ``DiskFull`` (a ``SimulationError``): a results file could not be written (no space left).
- ``ScenarioError`` (an ``InputError``): a scenario file's mistake; ``UnitError`` and ``SSPError``
  its kinds (incompatible units, a malformed SSP).
- ``AlgebraicLoopError`` (an ``InputError``): connections gauss-seidel cannot order.
- ``ComponentError``: raised inside a component (an FMU status, a non-finite output, a failed
  solve); the master wraps it in a ``SimulationError`` with the component's name and the time.

The CLI maps the type to the exit code (``exit_code``) and nothing else.
"""
from __future__ import annotations

import difflib
from typing import Iterable


class CosimError(Exception):
    """Base of every error the toolchain raises on purpose."""

    #: process exit code of the ``cosim`` command for this error
    exit_code: int = 1


class InputError(CosimError, ValueError):
    """Bad input: one clear line, exit code 2."""

    exit_code = 2


class ComponentError(CosimError, RuntimeError):
    """A component failed during a run; the master adds the component name and the time."""


class StepDiscarded(ComponentError):
    """A component refused a step (FMI status Discard): it may succeed from a saved state with
    smaller steps (``[simulation] rollback``)."""


class SimulationError(CosimError, RuntimeError):
    """A run failed: which component, at what time (s), why; exit code 1."""

    exit_code = 1

    def __init__(self, component: str, time: float, reason: str, phase: str = "step"):
        self.component, self.time, self.reason = component, float(time), reason
        #: "setup" (building and initialising) or "step"
        self.phase = phase
        super().__init__(f"component '{component}' failed at t = {time:.6g} s: {reason}")


class Interrupted(SimulationError):
    """A run ended early by SIGINT (exit code 130) or SIGTERM (143) at a step boundary."""

    def __init__(self, signum: int, time: float):
        import signal

        self.signum = int(signum)
        self.exit_code = 128 + self.signum
        super().__init__("master", time, f"interrupted by {signal.Signals(signum).name}")

    def __str__(self) -> str:
        return f"interrupted at t = {self.time:.6g} s"


class DiskFull(SimulationError):
    """Writing a results file failed (a full disk, a file-size or disk quota; exit code 1): the
    file and the reason; the rows written before are kept, whole."""

    #: errno values that mean "no room" rather than a bad path
    ERRNOS = frozenset({28, 27, 122})  # ENOSPC, EFBIG, EDQUOT

    def __init__(self, path, time: float, exc: OSError):
        self.path, self.strerror = str(path), exc.strerror or str(exc)
        super().__init__("results", time, f"cannot write {path}: {self.strerror}")

    def __str__(self) -> str:
        return f"cannot write {self.path} at t = {self.time:.6g} s: {self.strerror}"

    @classmethod
    def is_full(cls, exc: BaseException) -> bool:
        return isinstance(exc, OSError) and exc.errno in cls.ERRNOS


class ScenarioError(InputError):
    """A mistake in a scenario file (exit code 2)."""


class UnitError(ScenarioError):
    """Two connected units are incompatible, or a unit is used without a definition (exit 2)."""


class SSPError(ScenarioError):
    """A malformed or unsupported SSP file (a scenario mistake: exit code 2)."""


class AlgebraicLoopError(InputError):
    """Gauss-Seidel cannot order a loop of direct-feedthrough components (exit code 2)."""


def did_you_mean(key: str, known: Iterable[str], what: str = "allowed") -> str:
    """A hint for an unknown ``key``: " (did you mean 'x'?)" or "; allowed: a, b, c"."""
    known = sorted(known)
    close = difflib.get_close_matches(key, known, n=1)
    if close:
        return f" (did you mean '{close[0]}'?)"
    return f"; {what}: {', '.join(known)}" if known else f"; {what}: none"
