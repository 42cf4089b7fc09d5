"""One FMU instance per run, and pythonfmu instances reused across runs through ``fmi2Reset``.

Why reuse: pythonfmu 0.7's ``fmi2Instantiate`` (``findClass`` in its ``PySlaveInstance.cpp``,
the class search of NTNU-IHB/PythonFMU#217) imports the slave module, executes its source once
more into a new namespace and looks for the ``Fmi2Slave`` subclass there; the list it makes of
each class's ``__mro__`` is never released, so every instantiation leaves a slave class, its
functions and through them the slave module's namespace behind: 200 instantiations of a
two-variable slave keep 200 classes (7 KiB each); the bundled pendulum, whose module is imported
afresh per instance, kept about 50 KiB per run (``tests/run/test_leaks.py``).  ``fmi2Reset`` (FMI 2.0,
sec. 2.1.6: the FMU returns to the state right after ``fmi2Instantiate``) makes pythonfmu create a
new Python slave object from the class it already holds: nothing is imported or compiled again.

Promise:
- ``open_instance(path, md, interface, name, logger)`` returns an ``Instance`` (``fmu``, the fmpy
  object in the instantiated state, and ``unzipdir``); ``Instance.close()`` ends it.
- FMUs built with pythonfmu (FMI 2 Co-Simulation with ``resources/slavemodule.txt``) are pooled:
  ``close`` terminates and resets the instance and keeps it idle, keyed by the FMU file's content
  hash (SHA-256), the instance (component) name and the interface; the next ``open_instance`` with
  that key takes it.  A reset that fails frees the instance instead.  Every other FMU is freed and
  its library unloaded at ``close``, its folder removed.
- Pools are per thread (an instance never passes between threads) and per process (a forked
  child neither uses nor frees its parent's instances); at most one idle instance per key; a
  thread's idle instances are freed when the thread ends, the rest at interpreter exit, or at
  once by ``clear()``.
"""
from __future__ import annotations

import hashlib
import os
import threading
import weakref
import zipfile
from pathlib import Path

from cosim.fmi import loading

#: the marker pythonfmu puts in every FMU it builds (the slave module's file name)
PYTHONFMU_MARKER = "resources/slavemodule.txt"


class _LogRelay:
    """The FMU's logger callback, bound once at instantiation: forwards to the current user."""

    def __init__(self, target):
        self.target = target

    def __call__(self, *args):
        if self.target is not None:
            self.target(*args)


class Instance:
    """One instantiated FMU: ``fmu`` (fmpy object), ``unzipdir``; ``key`` is None if not pooled."""

    def __init__(self, fmu, unzipdir: str, relay: _LogRelay, key: tuple | None):
        self.fmu, self.unzipdir, self.relay, self.key = fmu, unzipdir, relay, key
        self.pid = os.getpid()
        self.reused = False  #: True when taken from the pool (reset, not instantiated)

    def close(self) -> None:
        """Terminate; then reset and park the instance in this thread's pool (pooled FMUs), or
        free it, unload its library and remove its folder.  Never raises."""
        self.relay.target = None
        try:
            self.fmu.terminate()
        except Exception:  # an FMU in the error state may refuse: fmi2Reset is still allowed
            pass
        if self.key is not None and os.getpid() == self.pid:
            try:
                self.fmu.reset()
            except Exception:
                pass
            else:
                if _pool().give(self):
                    return
        free(self)


def free(instance: Instance) -> None:
    """Free the instance (fmpy's freeInstance also unloads the library), remove its folder."""
    if os.getpid() != instance.pid:  # a forked child: the instance and folder are the parent's
        return
    try:
        instance.fmu.freeInstance()
    except Exception:
        pass
    loading.remove(instance.unzipdir)


class InstancePool:
    """Idle pooled instances of one thread: key -> Instance."""

    def __init__(self):
        self._idle: dict[tuple, Instance] = {}
        self._lock = threading.Lock()  # only clear() at exit may come from another thread
        weakref.finalize(self, _free_all, self._idle, self._lock)

    def take(self, key: tuple) -> Instance | None:
        with self._lock:
            instance = self._idle.pop(key, None)
        if instance is not None and instance.pid != os.getpid():
            return None
        return instance

    def give(self, instance: Instance) -> bool:
        """Park a reset instance; False when one with its key is already idle."""
        with self._lock:
            if instance.key in self._idle:
                return False
            self._idle[instance.key] = instance
            return True

    def instances(self) -> list[Instance]:
        with self._lock:
            return list(self._idle.values())

    def clear(self) -> None:
        _free_all(self._idle, self._lock)


def _free_all(idle: dict, lock: threading.Lock) -> None:
    with lock:
        instances = list(idle.values())
        idle.clear()
    for instance in instances:
        free(instance)


_local = threading.local()


def _pool() -> InstancePool:
    pool = getattr(_local, "pool", None)
    if pool is None:
        pool = _local.pool = InstancePool()
    return pool


def idle() -> list[Instance]:
    """The idle instances of this thread's pool."""
    return _pool().instances()


def clear() -> None:
    """Free this thread's idle instances now (the next run instantiates afresh)."""
    _pool().clear()


def pool_key(path: Path, interface: str, name: str) -> tuple | None:
    """(content hash, instance name, interface) of a pythonfmu FMU; None for every other FMU."""
    if interface != "cs":
        return None
    try:
        with zipfile.ZipFile(path) as z:
            if PYTHONFMU_MARKER not in z.namelist():
                return None
    except (OSError, zipfile.BadZipFile):
        return None
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest(), name, interface


def open_instance(path: Path, md, interface: str, name: str, logger) -> Instance:
    """An FMU instance in the instantiated state, logging to ``logger``: this thread's idle one
    for the key (reset at its last ``close``) or a new one unpacked into its own folder."""
    key = pool_key(Path(path), interface, name) if not md.fmiVersion.startswith("3") else None
    instance = _pool().take(key) if key is not None else None
    if instance is not None:
        instance.relay.target = logger
        instance.reused = True
        return instance
    relay = _LogRelay(logger)
    unzipdir = loading.unpack(Path(path), name)
    try:
        fmu = loading.instantiate(unzipdir, md, interface, relay)
    except BaseException:
        loading.remove(unzipdir)
        raise
    return Instance(fmu, unzipdir, relay, key)
