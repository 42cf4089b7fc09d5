"""Build (and cache) a Python FMI 2.0 Co-Simulation FMU from a pythonfmu slave script.

``build_fmu(script, packages=("cosim.models",))`` bundles the slave script, the named top-level project
packages (copied as pythonfmu project files, so the FMU's Python can ``import cosim.models.pendulum``)
and pythonfmu itself into an ``.fmu``.  The result is cached in ``$COSIM_FMU_CACHE`` (default
``~/.cache/cosim/fmus``) under a key hashing the script, every file of the packages (sources and
data, not ``__pycache__``), the build options and the pythonfmu version: a change of physics
rebuilds, an unchanged source tree reuses the file (the cache stays within its size budget,
least recently used FMUs evicted first: ``cosim.fmi.fmu_cache``).  Builds go to a private temporary directory
and are moved into place with an atomic rename, so concurrent builders never see a partial file.
"""
from __future__ import annotations

import hashlib
import importlib.util
import os
import shutil
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Mapping

# Imported at module load on purpose: pythonfmu's FMI loader puts each loaded FMU's resources
# folder first on sys.path, and a later first import of pythonfmu would then take the FMU's
# bundled copy, which has no binaries (FMUs built with it could not run).
import pythonfmu
from pythonfmu.builder import FmuBuilder
from pythonfmu.osutil import get_platform

from cosim.core.scratch import scratch_tree
from cosim.fmi import fmu_cache
from cosim.fmi.fmu_cache import cache_dir  # noqa: F401  (re-exported: the FMU cache directory)
from cosim.fmi.limits_xml import declare_limits
from cosim.fmi.loading import contained_imports
from cosim.fmi.model_structure import declare_initial_unknowns
from cosim.fmi.step_constraint import declare_step_constraint
from cosim.fmi.unit_xml import declare_units

#: FMI model options passed to pythonfmu (attributes of the <CoSimulation> element).
DEFAULT_OPTIONS = {
    "canHandleVariableCommunicationStepSize": True,
    "canGetAndSetFMUstate": True,
    "canSerializeFMUstate": True,
}

_IGNORED_DIRS = {"__pycache__", ".pytest_cache", ".mypy_cache"}
_IGNORED_SUFFIXES = {".pyc", ".pyo"}


#: ``__init__.py`` of each parent package staged above a bundled dotted package (``cosim`` above
#: ``cosim.models``): in a process where the real package is importable its modules are found too.
_STUB_PARENT = (
    '"""Parent of the packages bundled in this FMU (see cosim.fmi.builder)."""\n'
    "__path__ = __import__('pkgutil').extend_path(__path__, __name__)\n"
)


def package_dir(name: str) -> Path:
    """Directory of the importable package ``name`` (dotted names allowed; ValueError if not a
    package)."""
    try:
        # imported here on purpose: an FMU loaded later in this process then finds the project's
        # package in sys.modules instead of importing its bundled copy from a temporary folder
        module = importlib.import_module(name)
    except ImportError as exc:
        raise ValueError(f"'{name}' is not an importable package: {exc}") from exc
    locations = list(getattr(module, "__path__", []))
    if not locations:
        raise ValueError(f"'{name}' is a module, not a package")
    return Path(locations[0]).resolve()


def _package_files(root: Path) -> list[Path]:
    """Every file of a package tree that belongs in the FMU, sorted (deterministic hash)."""
    files = []
    for path in sorted(root.rglob("*")):
        rel = path.relative_to(root)
        if any(part in _IGNORED_DIRS for part in rel.parts):
            continue
        if path.is_file() and path.suffix not in _IGNORED_SUFFIXES:
            files.append(path)
    return files


#: what this builder does to pythonfmu's archive, in the cache key: 2 = InitialUnknowns declared
#: (``cosim.fmi.model_structure``; FMUs cached by older builds lack them)
POST_PROCESSING = 2


def source_hash(script: Path, packages: Iterable[str], options: dict | None = None,
                resources: Mapping[str, Path] | None = None) -> str:
    """Hex digest of everything the FMU is built from (script, package files, options, extra
    resource folders, pythonfmu version)."""
    h = hashlib.sha256()
    h.update(f"pythonfmu {pythonfmu.__version__}\0".encode())
    h.update(f"post-processing {POST_PROCESSING}\0".encode())
    h.update(f"options {sorted((options or {}).items())}\0".encode())
    h.update(_STUB_PARENT.encode() + b"\0")
    h.update(b"script\0" + Path(script).read_bytes() + b"\0")
    for name in packages:
        root = package_dir(name)
        h.update(f"package {name}\0".encode())
        for f in _package_files(root):
            h.update(str(f.relative_to(root).as_posix()).encode() + b"\0")
            h.update(f.read_bytes() + b"\0")
    for name, folder in sorted((resources or {}).items()):
        h.update(f"resources {name}\0".encode())
        for f in _package_files(Path(folder)):
            h.update(str(f.relative_to(folder).as_posix()).encode() + b"\0" + f.read_bytes() + b"\0")
    return h.hexdigest()


def _ignored(folder: str, names: list[str]) -> set[str]:
    """What a staged package leaves out: caches, compiled files and symlinked folders (a
    checkout's ``cosim/models -> ../models``: a package of its own, staged and hashed under its
    own name; ``_package_files`` does not follow the link either)."""
    skip = shutil.ignore_patterns(*_IGNORED_DIRS, *(f"*{s}" for s in _IGNORED_SUFFIXES))
    return set(skip(folder, names)) | {n for n in names if os.path.islink(os.path.join(folder, n))}


def _stage_packages(packages: Iterable[str], dest: Path) -> list[Path]:
    """Copy the packages (without caches) into ``dest``; return the copied package dirs."""
    staged = []
    for name in packages:
        parts = name.split(".")
        for i in range(1, len(parts)):
            parent = dest.joinpath(*parts[:i])
            parent.mkdir(parents=True, exist_ok=True)
            (parent / "__init__.py").write_text(_STUB_PARENT)
        target = dest.joinpath(*parts)
        shutil.copytree(package_dir(name), target, ignore=_ignored)
        staged.append(target)
    return staged


@dataclass(frozen=True)
class _ModelDescriptionExtras:
    """What ``build_fmu`` writes into the model description after pythonfmu (which cannot)."""

    units: dict[str, str]
    display_units: dict[str, str]
    step_constraint: tuple[str, str | None] | None
    limits: dict[str, tuple[float, float]]

    def __bool__(self) -> bool:
        """Whether there is anything to declare (an FMU without extras hashes its options only)."""
        return bool(self.units or self.display_units or self.step_constraint or self.limits)

    def declared(self) -> dict:
        """The hashed form (sorted lists), so that the cache key follows every declaration."""
        declared: dict = {"units": sorted(self.units.items()),
                          "display_units": sorted(self.display_units.items())}
        if self.step_constraint:
            declared["step_constraint"] = list(self.step_constraint)
        if self.limits:
            declared["limits"] = sorted((k, list(v)) for k, v in self.limits.items())
        return declared

    def write(self, fmu: Path) -> None:
        """Declare the initial unknowns (pythonfmu 0.7 leaves them out), units, step constraint
        and limits in ``fmu`` in place."""
        declare_initial_unknowns(fmu)
        if self.units or self.display_units:
            declare_units(fmu, self.units, self.display_units)
        if self.step_constraint:
            declare_step_constraint(fmu, *self.step_constraint)
        if self.limits:
            declare_limits(fmu, self.limits)


def _require_pythonfmu_binary(script: Path) -> None:
    """RuntimeError unless the imported pythonfmu has its binaries (only a build needs them)."""
    if not FmuBuilder.has_binary():
        raise RuntimeError(
            f"cannot build the FMU of {script.name}: pythonfmu imported from "
            f"{Path(pythonfmu.__file__).parent} has no {get_platform()} binary (a copy bundled "
            "in an FMU?); import cosim.fmi.builder before loading pythonfmu FMUs"
        )


def _build_in(tmp: Path, script: Path, packages: tuple[str, ...], resources: dict[str, Path],
              opts: dict) -> Path:
    """Stage the packages and resources under ``tmp/src``, run pythonfmu; the built FMU's path
    (RuntimeError naming the script if the build fails or has no binary for this platform)."""
    src = tmp / "src"
    src.mkdir()
    _stage_packages(packages, src)
    for name, folder in resources.items():
        shutil.copytree(folder, src / name)
    staged = sorted(src.iterdir())  # top-level folders: 'cosim' for 'cosim.models'
    out = tmp / f"{script.stem}.fmu"
    try:
        FmuBuilder.build_FMU(script, dest=out, project_files=staged, **opts)
    except Exception as exc:  # pythonfmu raises many types; report the script
        raise RuntimeError(f"building the FMU of {script.name} failed: {exc}") from exc
    if not out.is_file():
        raise RuntimeError(f"building the FMU of {script.name} produced no file")
    with zipfile.ZipFile(out) as z:
        if not any(n.startswith(f"binaries/{get_platform()}/") for n in z.namelist()):
            raise RuntimeError(f"building the FMU of {script.name} produced no {get_platform()} binary")
    return out


def build_fmu(
    script: Path,
    *,
    packages: Iterable[str] = ("cosim.models",),
    options: dict | None = None,
    resources: Mapping[str, Path] | None = None,
    units: Mapping[str, str] | None = None,
    display_units: Mapping[str, str] | None = None,
    step_constraint: tuple[str, str | None] | None = None,
    limits: Mapping[str, tuple[float, float]] | None = None,
    force: bool = False,
) -> Path:
    """Build (or reuse from the cache) the FMU of a pythonfmu slave script; return its path.

    script: a Python file defining exactly one concrete ``pythonfmu.Fmi2Slave`` subclass.
    packages: project packages (dotted names) bundled as project files (importable in the FMU).
    options: FMI CoSimulation flags overriding ``DEFAULT_OPTIONS``.
    resources: extra folders copied into the FMU's ``resources/<name>`` (data files the slave
        reads from ``self.resources``), hashed like the packages.
    units: variable -> unit name (``cosim.core.units.CATALOGUE``), written with the unit definitions
        into the model description (``cosim.fmi.unit_xml``; pythonfmu cannot declare units);
        display_units: variable -> default display unit (``deg``, ``rpm``).
    step_constraint: (internal-step parameter, sub-steps parameter or None) of a slave with a
        fixed internal step, declared as a vendor annotation (``cosim.fmi.step_constraint``).
    limits: variable -> (min, max) declared on Real variables (``cosim.fmi.limits_xml``).
    force: rebuild even if a cached FMU exists.
    Raises ValueError (missing script) or RuntimeError naming the script if pythonfmu fails.
    """
    script = Path(script).resolve()
    if not script.is_file():
        raise ValueError(f"FMU slave script not found: {script}")
    packages = tuple(packages)
    opts = {**DEFAULT_OPTIONS, **(options or {})}
    resources = {name: Path(folder) for name, folder in (resources or {}).items()}
    extra = _ModelDescriptionExtras(dict(units or {}), dict(display_units or {}), step_constraint,
                                    {k: (float(lo), float(hi)) for k, (lo, hi) in (limits or {}).items()})
    digest = source_hash(script, packages, {**opts, **extra.declared()} if extra else opts, resources)
    target = cache_dir() / f"{script.stem}-{digest[:20]}.fmu"
    if target.is_file() and not force and fmu_cache.use(target):
        return target
    _require_pythonfmu_binary(script)
    # pythonfmu imports the script by its stem (it must find this file, not a module of that name
    # already imported, e.g. by an FMU of an older build loaded in this process) and leaves the
    # script folder on sys.path and the script in sys.modules
    with contained_imports(script.stem):
        with scratch_tree(f"build-{script.stem}", cache_dir()) as tmp:
            out = _build_in(tmp, script, packages, resources, opts)
            extra.write(out)
            os.replace(out, target)  # atomic on one file system
    fmu_cache.use(target)
    fmu_cache.evict()  # within COSIM_FMU_CACHE_MAX_BYTES, least recently used first
    return target
