"""Resource limits of an isolated child: ``memory_limit_mib`` and ``cpu_limit_s``.

The master checks the scenario's keys (``scenario_limits``), hands them to the child in its
environment (``limits_env``), and the child applies them to itself first thing
(``apply_limits``) as ``setrlimit`` limits, which need no privileges:

- ``memory_limit_mib``: ``RLIMIT_AS``, the child's address space (an allocation past it fails);
- ``cpu_limit_s``: ``RLIMIT_CPU``, the CPU seconds the child may use in all (its start-up
  included, about a second): past it the kernel sends SIGXCPU, which ends the child, and two
  seconds later SIGKILL, for an FMU that catches SIGXCPU.

An FMU that dies of a limit is named with it (``limit_note``): ``(cpu_limit_s = 2 reached)``.
cgroups are not used: the limits hold per child process, not for what it forks (those are
killed with its process group at the end of the run).
"""
from __future__ import annotations

import math
import os
import resource
import signal

from cosim.core.errors import InputError

#: the environment variables that hand the limits to the child (bytes, seconds)
MEMORY_ENV = "COSIM_CHILD_MEMORY_LIMIT"
CPU_ENV = "COSIM_CHILD_CPU_LIMIT"
#: seconds between SIGXCPU (the soft limit) and SIGKILL (the hard one)
CPU_GRACE_S = 2
#: the largest cpu_limit_s, s (as the largest time-out)
MAX_CPU_S = 1e6


def _memory(value, where: str) -> float | None:
    """A memory limit in MiB, 64 to 2**40 (None when not given)."""
    if value is None:
        return None
    if not (isinstance(value, (int, float)) and not isinstance(value, bool)
            and math.isfinite(value) and 64 <= value <= 2**40):
        raise InputError(f"{where} must be a number of MiB from 64 to 2**40, got {value!r}")
    return float(value)


def _cpu(value, where: str) -> float | None:
    """A CPU-time limit in s, 1 to 1e6 (None when not given)."""
    if value is None:
        return None
    if not (isinstance(value, (int, float)) and not isinstance(value, bool)
            and math.isfinite(value) and 1 <= value <= MAX_CPU_S):
        raise InputError(f"{where} must be a number of CPU seconds from 1 to {MAX_CPU_S:g}, "
                         f"got {value!r}")
    return float(value)


def scenario_limits(spec: dict, sim: dict, name: str, isolated: bool) -> tuple[float | None, float | None]:
    """``(memory_limit_mib, cpu_limit_s)`` of component ``name``: its own keys, else the
    ``[simulation]`` defaults; InputError on a bad value or on a key of its own without process
    isolation."""
    own = {"memory_limit_mib": _memory, "cpu_limit_s": _cpu}
    values = []
    for key, check in own.items():
        value = check(spec.get(key), f"components.{name}.{key}")
        if value is not None and not isolated:
            raise InputError(f"components.{name}.{key} needs isolation = \"process\"")
        values.append(value if value is not None else check(sim.get(key), f"simulation.{key}"))
    return values[0], values[1]


def limits_env(memory_limit_mib: float | None, cpu_limit_s: float | None) -> dict[str, str]:
    """The child's environment entries for its limits."""
    env = {}
    if memory_limit_mib is not None:
        env[MEMORY_ENV] = str(int(memory_limit_mib * 2**20))
    if cpu_limit_s is not None:
        env[CPU_ENV] = str(math.ceil(cpu_limit_s))
    return env


def apply_limits() -> None:
    """In the child: the limits its environment names, as rlimits (the variables removed)."""
    if os.environ.get(MEMORY_ENV):
        limit = int(os.environ.pop(MEMORY_ENV))
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    if os.environ.get(CPU_ENV):
        soft = int(os.environ.pop(CPU_ENV))
        resource.setrlimit(resource.RLIMIT_CPU, (soft, soft + CPU_GRACE_S))


def _children_cpu_s() -> float:
    """CPU seconds of every child this process has reaped: at least the dead child's own (a
    SIGKILL below the limit was not the CPU limit's)."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def limit_note(pid: int, returncode: int | None, memory_limit_mib: float | None,
               cpu_limit_s: float | None) -> str:
    """' (cpu_limit_s = N reached)' for a child ended by SIGXCPU (or by SIGKILL, under a CPU
    limit, once the reaped children used that much CPU), ' (memory_limit_mib = N reached)' when its address space came within 25 % of its
    limit (read from /proc while it lives, else assumed for a death by a signal), else ''."""
    if cpu_limit_s is not None and (returncode == -signal.SIGXCPU or (
            returncode == -signal.SIGKILL and _children_cpu_s() >= cpu_limit_s)):
        return f" (cpu_limit_s = {cpu_limit_s:g} reached)"
    if memory_limit_mib is None:
        return ""
    limit = memory_limit_mib * 2**20
    try:
        with open(f"/proc/{pid}/status") as fh:
            peak = next((int(ln.split()[1]) * 1024 for ln in fh if ln.startswith("VmPeak:")), 0)
    except (OSError, ValueError):
        peak = limit if (returncode or 0) < 0 else 0
    return f" (memory_limit_mib = {memory_limit_mib:g} reached)" if peak >= 0.75 * limit else ""
