"""The "Faulty" FMI 2.0 CS test FMU (``tests/helpers/fmu_sources/faulty.c``), compiled with gcc by
``c_fmus``' helpers: a first-order system that segfaults, hangs, exits or returns NaN from
``fault_time`` on (parameter ``fault`` = 1, 2, 3, 4), spins on the CPU (5; 6: with SIGXCPU
ignored), and discards steps longer than ``max_step``."""
from __future__ import annotations

from pathlib import Path
from string import Template

from tests.helpers.c_fmus import SOURCES, _guid, _pack

SEGFAULT, HANG, EXIT, NAN, SPIN, SPIN_IGNORING_SIGXCPU = 1, 2, 3, 4, 5, 6


def write_scenario(directory: Path, fmu: Path, fault: int, extra: str = "", component: str = "",
                   stop_time: float = 3.0) -> Path:
    """``directory/s.toml``: the FMU (copied beside it) as component ``plant``, stepped by 0.1 s,
    failing as ``fault`` says from t = 1 s; ``extra`` goes into [simulation], ``component`` into
    the plant's table."""
    import shutil

    shutil.copy(fmu, Path(directory) / "faulty.fmu")
    p = Path(directory) / "s.toml"
    p.write_text(f"[simulation]\nstop_time = {stop_time}\nstep = 0.1\n{extra}\n[components.plant]\n"
                 f'fmu = "faulty.fmu"\nparameters = {{ fault = {fault}, fault_time = 1.0 }}\n{component}\n')
    return p


def faulty(dest: Path, at_instantiate: int = 0) -> Path:
    """``dest/faulty.fmu``; ``at_instantiate`` = 1: fmi2Instantiate never returns, 2: it forks
    a process that sleeps for 10 minutes (``faulty.c``)."""
    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    guid, ident = _guid(), "faulty"
    xml = Template((SOURCES / "faulty.xml").read_text()).substitute(guid=guid, model_identifier=ident)
    defines = {"GUID": f'"{guid}"', **({"AT_INSTANTIATE": str(at_instantiate)} if at_instantiate else {})}
    return _pack(dest, ident, "linux64", "faulty.c", xml, defines)


def faulty_or_skip(tmp_path_factory, at_instantiate: int = 0) -> Path:
    """``faulty`` into a fresh temporary folder for a pytest fixture; skips without gcc."""
    import pytest

    from tests.helpers.c_fmus import GccMissing

    try:
        return faulty(tmp_path_factory.mktemp(f"faulty{at_instantiate}"), at_instantiate)
    except GccMissing as exc:
        pytest.skip(str(exc))
