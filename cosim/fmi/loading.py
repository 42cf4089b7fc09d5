"""Unpacking and instantiating an FMU, and keeping Python-built FMUs from leaking into the process.

``contained_imports`` is the one place that guards ``sys.path`` and ``sys.modules`` around
pythonfmu: its builder and its FMI loader both put folders first on ``sys.path`` and leave the
slave module in ``sys.modules``.  ``instantiate`` unzips an FMU into a private temporary folder
and creates the fmpy instance there (this layer is the only place FMU instances are created).
"""
from __future__ import annotations

import shutil
import sys
from contextlib import contextmanager
from pathlib import Path

from cosim.core.errors import ComponentError
from cosim.core.limits import extract
from cosim.core.scratch import scratch_dir
from cosim.fmi.cosimulation import uses_event_mode


@contextmanager
def contained_imports(module: str | None = None, restore_module: bool = True):
    """Restore ``sys.path`` on exit; drop ``module`` from ``sys.modules`` on entry, so that an
    import by that name finds the caller's file and not one imported earlier.  With
    ``restore_module`` the module entry found on entry is put back on exit (or dropped again if
    there was none); without it the newly imported module stays (an instance still runs it)."""
    saved_path = list(sys.path)
    saved_module = sys.modules.pop(module, None) if module else None
    try:
        yield
    finally:
        sys.path[:] = saved_path
        if module and restore_module:
            if saved_module is None:
                sys.modules.pop(module, None)
            else:
                sys.modules[module] = saved_module


def python_slave_module(unzipdir: Path) -> str | None:
    """Name of the slave module a pythonfmu FMU imports (None for other FMUs)."""
    marker = Path(unzipdir) / "resources" / "slavemodule.txt"
    if not marker.is_file():
        return None
    return Path(marker.read_text().strip().splitlines()[0].strip()).stem


def unpack(path: Path, name: str) -> str:
    """Extract the FMU into a new temporary folder (removed by ``remove``); return the folder.

    The archive's limits and member names are checked first (``cosim.core.limits.extract``: an
    ``InputError``); on any failure the folder is removed again."""
    unzipdir = scratch_dir(name)
    try:
        extract(path, unzipdir, "FMU")
    except BaseException:
        remove(unzipdir)
        raise
    return unzipdir


def remove(unzipdir: str | None) -> None:
    """Delete an unpacked FMU's folder (nothing when None)."""
    if unzipdir:
        shutil.rmtree(unzipdir, ignore_errors=True)


def instantiate(unzipdir: str, md, interface: str, logger):
    """The fmpy instance of the unpacked FMU for 'cs' or 'me', with debug logging to ``logger``.

    A pythonfmu FMU imports its slave module by name: an earlier FMU's module of that name is
    dropped first, so a rebuilt FMU runs its own code; its resources folder, which pythonfmu puts
    first on ``sys.path`` and is deleted at terminate, is taken off again."""
    from fmpy.simulation import instantiate_fmu

    fmi_type = "CoSimulation" if interface == "cs" else "ModelExchange"
    with contained_imports(python_slave_module(Path(unzipdir)), restore_module=False):
        try:
            events = interface == "cs" and uses_event_mode(md)  # FMI 3 event mode, early return
            fmu = instantiate_fmu(unzipdir, md, fmi_type=fmi_type, logger=logger,
                                  debug_logging=True, event_mode_used=events,
                                  early_return_allowed=events)
        except Exception as exc:
            raise ComponentError(f"cannot instantiate: {exc}") from None
    if md.fmiVersion.startswith("2"):
        _point_proxy_at(logger)
    release_python_state(fmu)
    return fmu


#: fmpy's logger proxy (``fmpy.logging.addLoggerProxy``, which formats an FMU's variadic log
#: messages) calls one logger for the whole process: the one of the last callbacks it was given.
#: Those were fmpy's callbacks of the last instantiation, freed with their instance, and the
#: next FMU that logged (a compiled FMU run by fmpy directly after a cosim run, say) called freed
#: memory.  Here the proxy is pointed, after every FMI 2 instantiation, at one callback that lives
#: as long as the process (``_PROXY_LOGGER``) and forwards to that instantiation's logger, held
#: weakly (``_proxy_target``): the same messages, and none sent to freed memory.
_proxy_target = None
_PROXY_LOGGER = None


def _forward(*args) -> None:
    target = _proxy_target() if _proxy_target is not None else None
    if target is not None:
        target(*args)


def _point_proxy_at(logger) -> None:
    """Send fmpy's logger proxy to ``logger`` (weakly; see ``_PROXY_LOGGER``)."""
    import ctypes
    import weakref

    from fmpy.fmi2 import fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
    from fmpy.logging import addLoggerProxy

    global _proxy_target, _PROXY_LOGGER
    try:
        _proxy_target = weakref.ref(logger)
    except TypeError:           # a plain function: held as long as the next instantiation
        _proxy_target = (lambda f: (lambda: f))(logger)
    if _PROXY_LOGGER is None:
        _PROXY_LOGGER = fmi2CallbackLoggerTYPE(_forward)
        ctypes.pythonapi.Py_IncRef(ctypes.py_object(_PROXY_LOGGER))  # never freed, even at exit
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = _PROXY_LOGGER
    addLoggerProxy(ctypes.byref(callbacks))


def release_python_state(fmu) -> None:
    """Drop a pythonfmu library's global reference to its interpreter state (``pyState``).

    pythonfmu 0.7's export library holds the state in a static ``std::shared_ptr`` and also
    resets it in an ``__attribute__((destructor))`` function (``finalizePythonInterpreter``).
    When the library is unloaded -- at ``dlclose`` or at process exit -- the C++ static
    destructor releases the state first, then the destructor function releases it again through
    the dangling pointer: a double free, which glibc reports at exit as ``corrupted
    double-linked list`` (valgrind: "Invalid read ... in finalizePythonInterpreter, inside a
    block free'd by __run_exit_handlers").  Calling the exported ``finalizePythonInterpreter``
    right after instantiation empties the static pointer while it is valid; every instance
    holds its own reference, so the state lives on until the last instance is freed, and the
    two unload-time releases then find nothing to free.  Other FMUs lack the symbol: nothing."""
    library = getattr(fmu, "dll", None)
    release = getattr(library, "finalizePythonInterpreter", None) if library is not None else None
    if release is not None:
        release.restype, release.argtypes = None, []
        release()
