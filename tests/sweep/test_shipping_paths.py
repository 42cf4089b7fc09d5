"""Sweeps ship only the files that path-typed keys name (issue 28, part 6): an FMU under ``fmu``,
a table under the ``table`` source's ``file``, a reduced model's ``file.py:function``, a
procedure's ``fmu`` setting -- never a file that a description or any other text names."""
from __future__ import annotations

import csv
import hashlib
import math
import shutil
from pathlib import Path

import pytest

from cosim.sweep.parameter_sweep import plan_sweep
from cosim.sweep.shipping import PREFIX, pack, run_job
from tests.helpers.c_fmus import built, dahlquist


@pytest.fixture(scope="module")
def dahlquist_fmu(tmp_path_factory):
    return built(tmp_path_factory, dahlquist)


def _sweep(tmp_path, fmu):
    """A client folder: the FMU (absolute path), a table beside the scenario (relative path)
    and a secret that only the description names."""
    client = tmp_path / "client"
    client.mkdir()
    shutil.copy(fmu, client / "plant.fmu")
    (client / "input.csv").write_text("time,u\n0,0.5\n10,0.5\n")
    secret = tmp_path / "secret.txt"
    secret.write_text("the user's secret\n")
    (client / "s.toml").write_text(f"""name = "ship"
description = "{secret}"
[simulation]
stop_time = 0.5
step = 0.1
[components.plant]
fmu = "{client / 'plant.fmu'}"
[components.src]
source = "table"
parameters = {{ file = "input.csv" }}
[[connections]]
from = "src.u"
to = "plant.u"
[sweep]
"components.plant.parameters.k" = [1.0, 2.0]
""")
    return client / "s.toml", secret


def test_a_file_named_by_a_description_is_not_shipped(tmp_path, dahlquist_fmu, monkeypatch):
    """The FMU and the table travel (by content); the secret's bytes are in no blob and its
    path stays text; the worker's run matches x(t) = u/k + (x0 - u/k) exp(-k t)."""
    path, secret = _sweep(tmp_path, dahlquist_fmu)
    plan = plan_sweep(path)
    fmu_digest = hashlib.sha256(dahlquist_fmu.read_bytes()).hexdigest()
    csv_digest = hashlib.sha256((path.parent / "input.csv").read_bytes()).hexdigest()
    assert set(plan.blobs) == {fmu_digest, csv_digest}
    assert all(b"secret" not in data for data in plan.blobs.values())
    job = plan.jobs[1]
    assert job.scenario["description"] == str(secret)
    assert job.scenario["components"]["plant"]["fmu"] == f"{PREFIX}{fmu_digest}/plant.fmu"
    assert job.beside == {} and job.files == {fmu_digest: "plant.fmu", csv_digest: "input.csv"}

    worker_cache = tmp_path / "worker-cache"
    monkeypatch.setenv("COSIM_WORKER_CACHE", str(worker_cache))
    digests = tuple(job.files)
    out = run_job(job, *[plan.blobs[d] for d in digests], digests=digests)
    assert out["error"] is None
    cached = sorted(p.relative_to(worker_cache).as_posix() for p in worker_cache.rglob("*")
                    if p.is_file())
    assert cached == sorted([f"{fmu_digest}/plant.fmu", f"{csv_digest}/input.csv"])
    rows = list(csv.DictReader(out["files"]["results.csv"].decode().splitlines()))
    k, u, t = 2.0, 0.5, float(rows[-1]["time"])
    assert t == pytest.approx(0.5)
    assert float(rows[-1]["plant.x"]) == pytest.approx(u / k + (1 - u / k) * math.exp(-k * t),
                                                       rel=1e-9)


def test_path_keys_of_models_and_procedures_are_shipped_and_other_strings_are_not(tmp_path):
    """A reduced model's ``file.py:function`` keeps its function; a procedure's declared path
    setting (cto's ``fmu``, relative) is placed beside the scenario; a controller parameter
    that is not declared a path (pid's none) and a procedure setting that is not (twin's
    ``label``) stay text although they name files."""
    (tmp_path / "model.py").write_text("def f():\n    pass\n")
    (tmp_path / "heli.fmu").write_bytes(b"PK-not-really")
    (tmp_path / "secret.txt").write_text("secret")
    sc = {"base_dir": str(tmp_path), "name": "x", "components": {
        "ctrl": {"controller": "lqr", "parameters": {"model": f"{tmp_path / 'model.py'}:f"}},
        "plant": {"plant": "pendulum", "parameters": {"note": str(tmp_path / "secret.txt")}}},
        "procedure": {"name": "cto", "settings": {"fmu": "heli.fmu", "defect_hidden": 3}}}
    blobs: dict[str, bytes] = {}
    job = pack(sc, blobs)
    model = job.scenario["components"]["ctrl"]["parameters"]["model"]
    assert model.startswith(PREFIX) and model.endswith("/model.py:f")
    assert sorted(blobs.values()) == [b"PK-not-really", b"def f():\n    pass\n"]
    assert job.beside == {"heli.fmu": hashlib.sha256(b"PK-not-really").hexdigest()}
    assert job.scenario["components"]["plant"]["parameters"]["note"] == str(tmp_path / "secret.txt")
    twin = pack({"base_dir": str(tmp_path), "procedure": {"name": "twin", "settings": {
        "label": "secret.txt", "set": {"description": "secret.txt"}}}}, blobs)
    assert twin.files == {} and twin.beside == {}


def test_the_paths_a_twin_sets_are_shipped(tmp_path, monkeypatch):
    """The ``twin`` procedure's ``set`` overrides keys of the scenario: a value that lands on a
    path-typed key (an FMU, a table source's file inside a component table it adds) travels,
    one that lands on the description does not; the worker sees its own paths."""
    from cosim.sweep.shipping import unpack

    for name, data in (("other.fmu", b"PK-other"), ("t.csv", b"time,y\n0,1\n"),
                       ("secret.txt", b"secret")):
        (tmp_path / name).write_bytes(data)
    twin_set = {"components.plant.fmu": str(tmp_path / "other.fmu"), "description": "secret.txt",
                "components.extra": {"source": "table", "parameters": {"file": "t.csv"}}}
    sc = {"base_dir": str(tmp_path), "name": "x",
          "components": {"plant": {"fmu": str(tmp_path / "other.fmu")}},
          "procedure": {"name": "twin", "settings": {"set": twin_set}}}
    blobs: dict[str, bytes] = {}
    job = pack(sc, blobs)
    assert sorted(blobs.values()) == [b"PK-other", b"time,y\n0,1\n"]
    shipped = job.scenario["procedure"]["settings"]["set"]
    assert shipped["components.plant.fmu"].startswith(PREFIX) and shipped["description"] == "secret.txt"
    assert job.beside == {"t.csv": hashlib.sha256(b"time,y\n0,1\n").hexdigest()}
    monkeypatch.setenv("COSIM_WORKER_CACHE", str(tmp_path / "worker-cache"))
    local = unpack(job, blobs, tmp_path / "worker")
    fmu = Path(local["procedure"]["settings"]["set"]["components.plant.fmu"])
    assert fmu.read_bytes() == b"PK-other" and (tmp_path / "worker-cache") in fmu.parents
    assert (tmp_path / "worker" / "t.csv").read_bytes() == b"time,y\n0,1\n"
