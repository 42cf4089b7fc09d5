"""Bladed-style DISCON controllers (e.g. NREL ROSCO) driven through the avrSWAP interface.

The library exports ``void DISCON(float *avrSWAP, int *aviFAIL, char *accINFILE,
char *avcOUTNAME, char *avcMSG)`` (Bladed user manual, appendix A; ROSCO ``DISCON.F90``).
Record numbers below are 1-based as in the documentation (ROSCO ``ReadSetParameters.f90``,
REFERENCES.md section 3): 1 iStatus (0 first call, 1 running, -1 last call), 2 time, 3 dt,
4/33/34 blade pitch, 10 pitch actuator type (0 = angle), 14 mechanical power, 15 electrical
power, 20 generator speed, 21 rotor speed, 23 measured generator torque, 27 hub wind speed,
28 pitch control (0 collective), 45 demanded collective pitch, 47 demanded generator torque,
49/50/51 lengths of the message / infile / outname strings, 53/54 tower-top fore-aft /
side-side acceleration, 60 azimuth, 61 number of blades.

Such libraries keep their state in static (SAVE) variables, so one loaded copy can serve one
controller per process (ROSCO refuses a second iStatus = 0: "This ROSCO dynamic library has
already been loaded").  ``DisconLibrary`` therefore loads a private copy of the shared object
for every instance (``copy_library = true``), after loading the original once so that the
copy's dependencies (ROSCO's bundled gfortran runtime, found through the original's
``$ORIGIN`` RPATH) resolve.  Files the controller writes (ROSCO: ``<outname>.RO.dbg``) go to
``output_dir`` (default: ``<run directory>/<name>_discon`` inside ``cosim run``, otherwise a
temporary directory removed at terminate).
"""
from __future__ import annotations

import ctypes
import importlib.metadata
import importlib.util
import math
import os
import shutil
import tempfile
import threading
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cosim.core.component import ComponentError, PythonComponent
from cosim.core.scratch import scratch_dir
from cosim.core.settings import setting

#: size of the swap array (ROSCO with Ext_Interface = 1 reads records up to 1018; structural
#: and cable control use records from 2601 / 2801)
AVR_SIZE = 3500
MSG_SIZE = 1024

# 1-based avrSWAP record numbers
REC = {"status": 1, "time": 2, "dt": 3, "pitch1": 4, "pitch_actuator": 10, "mech_power": 14,
       "elec_power": 15, "gen_speed": 20, "rotor_speed": 21, "gen_torque": 23, "wind_speed": 27,
       "pitch_mode": 28, "pitch2": 33, "pitch3": 34, "pitch_demand": 45, "torque_demand": 47,
       "msg_len": 49, "infile_len": 50, "outname_len": 51, "tower_fa_acc": 53,
       "tower_ss_acc": 54, "azimuth": 60, "num_blades": 61}

#: real path of a library used without a private copy -> the component that used it.  Its
#: static state is not fresh after that (ROSCO never resets it), so it is not handed out again.
_LOADED_WITHOUT_COPY: dict[str, str] = {}
#: file descriptor 1 is the process's: one captured call at a time (two threads redirecting at
#: once would restore each other's temporary file as stdout)
_STDOUT_REDIRECT = threading.Lock()


def rosco_paths() -> tuple[Path, Path]:
    """(libdiscon.so, NREL-5MW DISCON.IN) of the installed ``rosco`` wheel.

    FileNotFoundError with an install hint if rosco is not installed."""
    spec = importlib.util.find_spec("rosco")
    if spec is None or spec.origin is None:
        raise FileNotFoundError("ROSCO is not installed (pip install --no-deps rosco)")
    lib = Path(spec.origin).parent / "lib" / "libdiscon.so"
    try:
        infile = Path(importlib.metadata.distribution("rosco").locate_file(
            "Examples/Test_Cases/NREL-5MW/DISCON.IN"))
    except importlib.metadata.PackageNotFoundError:
        infile = Path()
    for p, what in ((lib, "libdiscon.so"), (infile, "Examples/Test_Cases/NREL-5MW/DISCON.IN")):
        if not p.is_file():
            raise FileNotFoundError(f"ROSCO is installed but its {what} is missing ({p})")
    return lib, infile


def patch_infile(infile: Path, dest: Path, logging_level: int) -> Path:
    """Copy a ROSCO DISCON.IN to ``dest`` with LoggingLevel set and the file names that ROSCO
    takes relative to the input file's folder (PerfFileName, OL_Filename) made absolute."""
    infile = Path(infile).resolve()
    if not infile.is_file():
        raise FileNotFoundError(f"DISCON input file '{infile}' not found")
    out, seen = [], False
    for line in infile.read_text().splitlines():
        value, sep, comment = line.partition("!")
        key = comment.split()[0] if comment.split() else ""
        if key == "LoggingLevel":
            line = f"{logging_level:<20d}{sep}{comment}"
            seen = True
        elif key in ("PerfFileName", "OL_Filename"):
            name = value.strip().strip('"')
            if name and name != "unused" and not Path(name).is_absolute():
                line = f'"{(infile.parent / name).resolve()}"    {sep}{comment}'
        out.append(line)
    if not seen:
        raise ValueError(f"{infile}: no LoggingLevel line (not a ROSCO DISCON.IN?); "
                         "use logging_level = -1 for other controllers")
    dest.write_text("\n".join(out) + "\n")
    return dest


class DisconLibrary:
    """One loaded DISCON library with its own swap array.

    library: path of the shared object; infile: controller input file passed as accINFILE;
    outname: path passed as avcOUTNAME (the controller derives its output file names from it);
    copy: load a private copy (independent static state).
    """

    def __init__(self, library: str | Path, infile: str | Path, outname: str | Path, *,
                 copy: bool = True, owner: str = "?"):
        self.library = Path(library).resolve()
        if not self.library.is_file():
            raise FileNotFoundError(f"DISCON library '{library}' not found")
        self.infile = Path(infile).resolve()
        if not self.infile.is_file():
            raise FileNotFoundError(f"DISCON input file '{infile}' not found")
        self._copy_dir: str | None = None
        if copy:
            # the original first: its RPATH finds the dependencies the copy then reuses
            self._original = ctypes.CDLL(str(self.library))
            self._copy_dir = scratch_dir("discon-lib")
            path = Path(self._copy_dir) / self.library.name
            shutil.copy2(self.library, path)
        else:
            key = str(self.library)
            if key in _LOADED_WITHOUT_COPY:
                raise ComponentError(
                    f"DISCON library '{key}' was already loaded without a copy in this process "
                    f"(by component '{_LOADED_WITHOUT_COPY[key]}'); such libraries keep static "
                    "state, so another instance needs its own copy (set copy_library = true)")
            _LOADED_WITHOUT_COPY[key] = owner
            path = self.library
        self._lib = ctypes.CDLL(str(path))
        try:  # gfortran runtime (found through the library's dependencies): flushes stdout
            self._flush = self._lib._gfortran_flush_i4
            self._flush.argtypes = [ctypes.c_void_p]
            self._flush.restype = None
        except AttributeError:
            self._flush = None
        try:
            self._fn = self._lib.DISCON
        except AttributeError:
            self.close()
            raise ComponentError(f"'{library}' exports no DISCON symbol") from None
        self._fn.argtypes = [ctypes.POINTER(ctypes.c_float), ctypes.POINTER(ctypes.c_int32),
                             ctypes.c_char_p, ctypes.c_char_p, ctypes.c_char_p]
        self._fn.restype = None
        self.swap = np.zeros(AVR_SIZE, dtype=np.float32)
        self._infile_b = str(self.infile).encode()
        self._outname_b = str(outname).encode()
        self._msg = ctypes.create_string_buffer(MSG_SIZE)
        self._fail = ctypes.c_int32(0)
        self.captured = ""

    def __setitem__(self, record: int, value: float) -> None:
        self.swap[record - 1] = value

    def __getitem__(self, record: int) -> float:
        return float(self.swap[record - 1])

    def call(self, capture: bool = False) -> tuple[int, str]:
        """Call DISCON once with the current swap array; returns (aviFAIL, message).

        capture: redirect the process's stdout (file descriptor 1) during the call and keep
        what the library printed in ``self.captured`` (ROSCO prints a banner and input-file
        warnings at the first call)."""
        self[REC["msg_len"]] = MSG_SIZE
        self[REC["infile_len"]] = len(self._infile_b)
        self[REC["outname_len"]] = len(self._outname_b)
        self._fail.value = 0
        self._msg.value = b""
        args = (self.swap.ctypes.data_as(ctypes.POINTER(ctypes.c_float)),
                ctypes.byref(self._fail), self._infile_b, self._outname_b, self._msg)
        if not capture:
            self._fn(*args)
        else:
            import sys
            with _STDOUT_REDIRECT, tempfile.TemporaryFile() as tmp:
                sys.stdout.flush()
                saved = os.dup(1)
                try:
                    os.dup2(tmp.fileno(), 1)
                    self._fn(*args)
                    self.flush()  # Fortran units and C stdio, while redirected
                finally:
                    os.dup2(saved, 1)
                    os.close(saved)
                tmp.seek(0)
                self.captured = tmp.read().decode(errors="replace")
        return int(self._fail.value), self._msg.value.decode(errors="replace").strip()

    def flush(self) -> None:
        """Write out what the library printed and still holds in its Fortran (or C stdio)
        buffers: otherwise it appears only when the process exits, after everything else."""
        if getattr(self, "_lib", None) is None:
            return
        if getattr(self, "_flush", None) is not None:
            self._flush(None)
        ctypes.CDLL(None).fflush(None)

    def close(self) -> None:
        """Unload the (copied) library and remove the copy; safe to call twice."""
        self.flush()
        lib = getattr(self, "_lib", None)
        if lib is not None and self._copy_dir is not None:
            try:
                ctypes.CDLL(None).dlclose(ctypes.c_void_p(lib._handle))
            except (OSError, AttributeError):
                pass
        self._lib = None
        if self._copy_dir is not None:
            shutil.rmtree(self._copy_dir, ignore_errors=True)
            self._copy_dir = None


@dataclass
class DisconSettings:
    """Scenario keys of ``DisconController`` / ``RoscoController``."""

    library: str = setting("", path=True, doc="DISCON shared library ('': the installed "
                           "ROSCO's libdiscon.so)")
    infile: str = setting("", path=True, doc="controller input file ('': ROSCO's NREL-5MW "
                          "DISCON.IN)")
    output_dir: str = setting("", doc="folder for the controller's files ('': the "
                              "run directory, else a temporary one)")
    outname: str = setting("discon", doc="root name of the controller's files")
    num_blades: int = setting(3, min=1, doc="number of blades (record 61)")
    copy_library: bool = setting(True, doc="load a private copy (several instances per process)")
    gen_efficiency: float = setting(0.944, min=0.0, max=1.0, doc="electrical / mechanical power "
                                    "(record 14 when gen_torque is not connected)")
    logging_level: int = setting(0, min=-1, doc="ROSCO LoggingLevel (0: no files, 1-3: debug "
                                 "files, -1: the infile's)")
    quiet_init: bool = setting(True, doc="keep the library's first-call output off the terminal")


class DisconController(PythonComponent):
    """A Bladed-style DISCON controller (default: the installed ROSCO with its NREL 5-MW
    DISCON.IN) as a Python component.

    Inputs: gen_speed [rad/s HSS], rotor_speed [rad/s], pitch [rad], gen_torque [N m HSS],
    elec_power [W], wind_speed [m/s, hub], tower_top_acc [m/s^2, fore-aft], azimuth [rad].
    Outputs: pitch_command [rad] (record 45), gen_torque_command [N m] (record 47).
    Parameters: library ("" = installed ROSCO libdiscon.so), infile ("" = ROSCO's NREL-5MW
    DISCON.IN; relative paths inside it are relative to its folder), output_dir ("" =
    temporary directory removed at the end; else the controller's files are written and kept
    there), outname (root name of those files), num_blades, copy_library (load a private copy:
    several instances per process), gen_efficiency (mechanical power record 14 =
    electrical / efficiency when gen_torque is not connected; else torque x speed),
    logging_level (ROSCO's LoggingLevel: 0 (default) = no .dbg files and no status lines on
    stdout, 1-3 = ROSCO's debug files in output_dir; -1 = keep the infile's value).  A
    logging_level >= 0 writes a patched copy of the infile into the work directory with the
    relative file names inside it (PerfFileName, OL_Filename) made absolute.  quiet_init:
    keep what the library prints at its first call (ROSCO's banner and input-file warnings)
    off the terminal, in ``init_output`` and ``<output_dir>/<outname>.init.log``.

    Call sequence: the first ``step`` calls DISCON with iStatus = 0 (initialisation, dt = the
    component step), later steps with iStatus = 1, ``terminate`` with iStatus = -1.  aviFAIL < 0
    raises ComponentError with the controller's message; aviFAIL > 0 issues a warning.
    """

    INPUTS = {"gen_speed": 0.0, "rotor_speed": 0.0, "pitch": 0.0, "gen_torque": 0.0,
              "elec_power": 0.0, "wind_speed": 0.0, "tower_top_acc": 0.0, "azimuth": 0.0}
    OUTPUTS = {"pitch_command": 0.0, "gen_torque_command": 0.0}
    Settings = DisconSettings
    #: SI, as the Bladed DISCON interface's swap array carries them (ROSCO's docs, avrSWAP)
    UNITS = {"gen_speed": "rad/s", "rotor_speed": "rad/s", "pitch": "rad", "gen_torque": "N.m",
             "elec_power": "W", "wind_speed": "m/s", "tower_top_acc": "m/s2", "azimuth": "rad",
             "pitch_command": "rad", "gen_torque_command": "N.m"}

    def __init__(self, name: str, **parameters):
        super().__init__(name, **parameters)
        self.lib: DisconLibrary | None = None
        self._workdir: str | None = None
        self._own_workdir = False
        self._status = 0
        self._calls = 0
        self.messages: list[str] = []
        self.init_output = ""

    def _resolve(self) -> tuple[Path, Path]:
        library, infile = str(self.p("library")), str(self.p("infile"))
        if not library or not infile:
            rl, ri = rosco_paths()
            library = library or str(rl)
            infile = infile or str(ri)
        return Path(library), Path(infile)

    def setup(self, t0: float) -> None:
        self.terminate()
        library, infile = self._resolve()
        out_dir = self.p("output_dir") or (
            str(Path(self.run_dir) / f"{self.name}_discon") if self.run_dir is not None else "")
        if out_dir:
            self._workdir = str(Path(out_dir).resolve())
            os.makedirs(self._workdir, exist_ok=True)
            self._own_workdir = False
        else:
            self._workdir = scratch_dir(f"discon-{self.name}")
            self._own_workdir = True
        # an extension on the outname: DISCON codes strip one to get the root name
        outname = Path(self._workdir) / f"{self.p('outname')}.SvD"
        level = int(self.p("logging_level"))
        if level >= 0:
            infile = patch_infile(infile, Path(self._workdir) / f"{self.p('outname')}.IN",
                                  level)
        self.lib = DisconLibrary(library, infile, outname, copy=bool(self.p("copy_library")),
                                 owner=self.name)
        self._status = 0
        self._calls = 0
        self.messages = []

    def init_outputs(self, t0: float) -> None:
        # before the first DISCON call: hold the measured pitch and torque
        self.outputs["pitch_command"] = float(self.inputs["pitch"])
        self.outputs["gen_torque_command"] = float(self.inputs["gen_torque"])

    def _fill(self, t: float, h: float) -> None:
        lib, u = self.lib, self.inputs
        lib[REC["status"]] = self._status
        lib[REC["time"]] = t
        lib[REC["dt"]] = h
        for r in ("pitch1", "pitch2", "pitch3"):
            lib[REC[r]] = u["pitch"]
        lib[REC["pitch_actuator"]] = 0  # pitch angle demanded (not rate)
        lib[REC["pitch_mode"]] = 0      # collective
        mech = u["gen_torque"] * u["gen_speed"]
        if mech == 0.0 and u["elec_power"]:
            mech = u["elec_power"] / float(self.p("gen_efficiency"))
        lib[REC["mech_power"]] = mech
        lib[REC["elec_power"]] = u["elec_power"]
        lib[REC["gen_speed"]] = u["gen_speed"]
        lib[REC["rotor_speed"]] = u["rotor_speed"]
        lib[REC["gen_torque"]] = u["gen_torque"]
        lib[REC["wind_speed"]] = u["wind_speed"]
        lib[REC["tower_fa_acc"]] = u["tower_top_acc"]
        lib[REC["tower_ss_acc"]] = 0.0
        lib[REC["azimuth"]] = u["azimuth"] % (2.0 * math.pi)
        lib[REC["num_blades"]] = int(self.p("num_blades"))

    def _call(self, t: float) -> None:
        first = self._status == 0
        fail, msg = self.lib.call(capture=first and bool(self.p("quiet_init")))
        if first and self.lib.captured:
            self.init_output = self.lib.captured
            if self._workdir:
                (Path(self._workdir) / f"{self.p('outname')}.init.log").write_text(self.init_output)
        self._calls += 1
        if fail < 0:
            raise ComponentError(f"DISCON '{self.lib.library.name}' failed at t = {t:g} s "
                                 f"(iStatus {self._status}): {msg or 'no message'}")
        if fail > 0 and msg:
            self.messages.append(msg)
            warnings.warn(f"DISCON '{self.lib.library.name}' at t = {t:g} s: {msg}")

    def step(self, t: float, h: float) -> None:
        if self.lib is None:
            raise ComponentError("step called before setup")
        self._fill(t, h)
        self._call(t)
        self._status = 1
        self.outputs["pitch_command"] = self.lib[REC["pitch_demand"]]
        self.outputs["gen_torque_command"] = self.lib[REC["torque_demand"]]

    def terminate(self) -> None:
        lib = getattr(self, "lib", None)
        if lib is not None:
            try:
                if self._calls > 0:  # last call (controller closes its files)
                    lib[REC["status"]] = -1
                    lib.call()
            finally:
                lib.close()
                self.lib = None
        if getattr(self, "_own_workdir", False) and self._workdir:
            shutil.rmtree(self._workdir, ignore_errors=True)
            self._workdir = None
            self._own_workdir = False

    @property
    def workdir(self) -> str | None:
        """Directory the controller writes its files to (None after terminate when it was a
        temporary one)."""
        return self._workdir

    def metrics(self) -> dict:
        return {"discon_calls": self._calls, "discon_warnings": len(self.messages)}


class RoscoController(DisconController):
    """``DisconController`` with the installed ROSCO (libdiscon.so + NREL-5MW DISCON.IN)."""
