"""The user's files are sacred (issue 28, part 2): a results directory holds a manifest of what
its run wrote; ``--force`` deletes exactly those files and refuses, deleting nothing, when
anything else is there; ``cosim.run`` refuses an earlier run unless ``force=True``, in Python's
words; no lock file is left behind."""
from __future__ import annotations

import json
import os

import pytest

import cosim
from cosim.core.errors import InputError
from cosim.run.outdir import MANIFEST
from tests.helpers.hostile import SINE, leftovers, one_line
from tests.helpers.hostile import cosim as cosim_cli

RUN = '[simulation]\nstop_time = 0.05\nstep = 0.01\n'


def scenario(tmp):
    path = tmp / "s.toml"
    path.write_text(RUN + SINE + '[output]\nvariables = ["src.value"]\n')
    return path


def first_run(tmp, plots=True):
    out = tmp / "out"
    args = ["run", str(scenario(tmp)), "--out", str(out), "--quiet"] + ([] if plots else ["--no-plots"])
    r = cosim_cli(tmp, *args)
    assert r.returncode == 0, r.stderr
    return out, args


def tree(path):
    return sorted(str(p.relative_to(path)) for p in path.rglob("*"))


def test_a_run_lists_what_it_wrote_and_leaves_no_lock(tmp_path):
    out, _ = first_run(tmp_path)
    manifest = json.loads((out / MANIFEST).read_text())
    assert manifest["complete"] is True
    on_disk = {str(p.relative_to(out)) + ("/" if p.is_dir() else "") for p in out.rglob("*")}
    assert set(manifest["files"]) == on_disk - {MANIFEST}
    assert {"results.csv", "metrics.json", "scenario.toml", "plots/", "plots/src.png"} \
        <= set(manifest["files"])  # the sine's plot
    assert not (out / ".cosim.lock").exists()
    assert leftovers(tmp_path) == []


@pytest.mark.parametrize("extra", ["thesis.txt", "chapters/", "plots/mine.png"])
def test_force_refuses_a_run_directory_that_holds_the_users_files(tmp_path, extra):
    """Once, ``--force`` deleted a user's thesis.txt and chapters/ with exit 0."""
    out, args = first_run(tmp_path)
    target = out / extra.rstrip("/")
    if extra.endswith("/"):
        target.mkdir()
        (target / "one.tex").write_text("my chapter")
    else:
        target.write_text("my own words")
    before = tree(out)
    r = cosim_cli(tmp_path, *args, "--force")
    one_line(r, 2, "holds files the earlier run did not write", extra.rstrip("/"))
    assert tree(out) == before  # nothing deleted, not even the run's own files
    assert not (out / ".cosim.lock").exists()


def test_force_replaces_exactly_the_listed_files(tmp_path):
    out, args = first_run(tmp_path)
    old = (out / "results.csv").read_text()
    r = cosim_cli(tmp_path, *args[:-1], "--no-plots", "--quiet", "--force")  # no plots this time
    assert r.returncode == 0, r.stderr
    assert not (out / "plots").exists()  # the earlier run's plots went with it
    assert (out / "results.csv").read_text() == old  # same scenario, same rows
    assert "plots/" not in json.loads((out / MANIFEST).read_text())["files"]


def test_without_force_an_earlier_run_is_refused(tmp_path):
    out, args = first_run(tmp_path, plots=False)
    before = {p: p.read_bytes() for p in out.rglob("*") if p.is_file()}
    one_line(cosim_cli(tmp_path, *args), 2, "holds an earlier run; use --force")
    assert {p: p.read_bytes() for p in out.rglob("*") if p.is_file()} == before


def test_the_python_api_refuses_an_earlier_run_unless_force_is_true(tmp_path):
    out, _ = first_run(tmp_path, plots=False)
    rows = (out / "results.csv").read_text()
    with pytest.raises(InputError, match=r"pass force=True to replace it") as info:
        cosim.run(str(scenario(tmp_path)), out=out, set={"simulation.stop_time": 0.02})
    assert isinstance(info.value, ValueError) and "--force" not in str(info.value)
    assert (out / "results.csv").read_text() == rows
    r = cosim.run(str(scenario(tmp_path)), out=out, set={"simulation.stop_time": 0.02},
                  force=True, plots=False)
    assert r.ok and len(r.series["time"]) == 3
    assert not (out / ".cosim.lock").exists()


def test_the_python_api_never_writes_over_a_users_file(tmp_path):
    """Once ``cosim.run(out=DIR)`` overwrote a user's results.csv."""
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "results.csv").write_text("my data\n")
    for force in (False, True):
        with pytest.raises(InputError, match=r"holds other files \(results.csv\)"):
            cosim.run(str(scenario(tmp_path)), out=mine, force=force)
    assert (mine / "results.csv").read_text() == "my data\n"
    assert os.listdir(mine) == ["results.csv"]
