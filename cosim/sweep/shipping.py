"""Runs shipped to workers that share no disk with the client (``cosim sweep --scheduler``).

The client packs each run as a ``Job``: its resolved scenario dict, in which the value of every
path-typed key (``cosim.scenario.path_keys``: an FMU, a controller's library or table, a reduced model's
file) that names an existing file on the client is replaced by a content address
``cosim-file:<sha256>/<name>`` (a controller's ``model = "file.py:function"`` keeps its
``:function``; a relative path is placed beside the worker's scenario), and the bytes of those
files, once per digest.  A string under any other key is never read, whatever it names.  A worker writes
each file once into its content-addressed cache (``$COSIM_WORKER_CACHE``, default
``<tmp>/cosim-worker-cache/<sha256>/<name>``), builds bundled plants locally (``plant = "..."``:
the worker's own ``cosim`` install and FMU cache), runs the scenario in a private temporary
directory and returns every file of the run directory (results.csv, metrics.json, scenario.toml,
plots) as bytes; the client writes them into its run directory.  Nothing on the worker refers to
a client path and nothing the worker writes outlives the run except its file cache.

Each worker needs the same ``cosim-adaptive`` version as the client (and the packages of any
plugin the scenario names: its controllers, plants, procedures).
"""
from __future__ import annotations

import copy
import hashlib
import os
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

from cosim.core.cache_dirs import cache_dir
from cosim.core.errors import InputError
from cosim.core.scratch import scratch_dir
from cosim.models.user_model import is_file_model, split_file_model
from cosim.scenario.path_keys import path_slots

PREFIX = "cosim-file:"


@dataclass
class Job:
    """One run: the scenario with content addresses for its files, and the digest -> name table."""

    scenario: dict
    files: dict[str, str] = field(default_factory=dict)
    #: relative paths the scenario names beside its folder: relative path -> digest
    beside: dict[str, str] = field(default_factory=dict)


def digest(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def pack(scenario: dict, blobs: dict[str, bytes]) -> Job:
    """A ``Job`` for a resolved scenario; file contents are added to ``blobs`` (digest -> bytes,
    shared by every job of a sweep, so each file is read and sent once).  Only the values of
    path-typed keys (``cosim.scenario.path_keys.path_slots``) are shipped: a string under any other key
    stays text, whatever file it names."""
    base = Path(scenario.get("base_dir", "."))
    job = Job(copy.deepcopy({k: v for k, v in scenario.items() if k != "base_dir"}))
    known: dict[str, str] = {}  # client path -> digest, within this job

    def address(path: Path) -> str:
        key = str(path)
        if key not in known:
            data = path.read_bytes()
            d = digest(data)
            blobs.setdefault(d, data)
            known[key] = d
            job.files[d] = path.name
        return f"{PREFIX}{known[key]}/{path.name}"

    for table, key in path_slots(job.scenario):
        value, function = table[key], ""
        if key == "model" and is_file_model(value):   # model = "file.py:function"
            value, function = split_file_model(value)
            function = f":{function}"
        p = Path(value)
        if p.is_absolute() and p.is_file():
            table[key] = address(p) + function
        elif not p.is_absolute() and ".." not in p.parts and (base / p).is_file():
            address(base / p)
            job.beside[str(p)] = known[str(base / p)]
    return job


def cache_root() -> Path:
    """The worker's file cache: ``cosim.core.cache_dirs.cache_dir("worker")``."""
    return cache_dir("worker")


def materialise(d: str, name: str, data: bytes | None, root: Path) -> Path:
    """The worker-local path of a shipped file, written once (atomically) into the cache."""
    target = root / d / name
    if target.is_file():
        return target
    if data is None or digest(data) != d:
        raise ValueError(f"shipped file {name} does not match its digest {d[:12]}")
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=".part-")
    with os.fdopen(fd, "wb") as fh:
        fh.write(data)
    os.replace(tmp, target)
    return target


def unpack(job: Job, blobs: dict[str, bytes], base_dir: Path) -> dict:
    """The scenario with worker-local paths: content addresses -> cache paths; files the scenario
    names relative to its folder placed (linked) into ``base_dir``, which becomes its folder."""
    root = cache_root()
    local = {d: materialise(d, name, blobs.get(d), root) for d, name in job.files.items()}
    for rel, d in job.beside.items():
        dst = base_dir / rel
        dst.parent.mkdir(parents=True, exist_ok=True)
        if not dst.exists():
            shutil.copyfile(local[d], dst)

    sc = copy.deepcopy(job.scenario)
    for table, key in path_slots(sc):
        value = table[key]
        if value.startswith(PREFIX):
            d, name = value[len(PREFIX):].split("/", 1)
            table[key] = str(local[d]) + name[len(job.files[d]):]    # ":function" of a model file
    sc["base_dir"] = str(base_dir)
    return sc


def collect(run_dir: Path) -> dict[str, bytes]:
    """Every file of a run directory: relative path -> bytes."""
    return {str(p.relative_to(run_dir)): p.read_bytes() for p in sorted(run_dir.rglob("*")) if p.is_file()}


def write_back(files: dict[str, bytes], run_dir: Path) -> None:
    """The client side: a returned run directory written under ``run_dir``."""
    run_dir.mkdir(parents=True, exist_ok=True)
    for rel, data in files.items():
        target = (run_dir / rel).resolve()
        if run_dir.resolve() not in target.parents:
            raise ValueError(f"a worker returned a file outside its run directory: {rel}")
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_bytes(data)


def run_job(job: Job, *datas: bytes, digests: tuple[str, ...] = ()) -> dict:
    """Worker side: run one shipped job; never raises (errors become the row's error).  Returns
    ``{"metrics", "error", "files"}`` with the run directory's files as bytes."""
    import traceback

    # the FMU builder imports the installed pythonfmu before any shipped pythonfmu FMU can put its
    # bundled copy first on the path, so this worker can still build bundled plants afterwards
    import cosim.fmi.builder  # noqa: F401  # lazy: pulls pythonfmu, fmpy
    from cosim.run.scenario_runner import run_scenario  # lazy: pulls pyarrow, numpy

    blobs = dict(zip(digests, datas))
    work = Path(scratch_dir("run"))
    try:
        sc = unpack(job, blobs, work / "scenario")
        (work / "scenario").mkdir(exist_ok=True)
        try:
            res = run_scenario(sc, work / "out", quiet=True)
            out = {"metrics": res.metrics, "error": res.error}
        except InputError as exc:
            out = {"metrics": {}, "error": f"bad scenario: {exc}"}
        except Exception as exc:  # a bug in a component must not lose the sweep
            out = {"metrics": {}, "error": f"{type(exc).__name__}: {exc}", "traceback": traceback.format_exc()}
        out["files"] = collect(work / "out") if (work / "out").is_dir() else {}
        return out
    finally:
        shutil.rmtree(work, ignore_errors=True)
