"""Inputs checked before they are read (issue 28, part 1): every case is one line and exit code
2, run in a child process under a memory limit (``hostile.cosim``), leaving the temporary folder
and the FMU cache empty and the user's files as they were."""
from __future__ import annotations

import os
import shutil
import struct
import zipfile
from pathlib import Path

import pytest

from tests.helpers.hostile import SINE, cosim, leftovers, one_line, private_env

RUN = '[simulation]\nstop_time = 0.1\nstep = 0.01\n'


def scenario(tmp: Path, body: str, sim: str = RUN) -> Path:
    path = tmp / "s.toml"
    path.write_text(sim + body)
    return path


def fmu_scenario(tmp: Path, fmu: str | Path) -> Path:
    return scenario(tmp, f'[components.p]\nfmu = "{fmu}"\n')


def bad_input(tmp: Path, sc: Path, *words: str, env: dict | None = None,
              setup: bool = False) -> str:
    """Run ``sc``; assert exit 2, one line with ``words``, nothing left behind, no results
    (``setup``: found while setting up, in a results folder that holds only the run's files)."""
    env = env or private_env(tmp)
    before = sorted(os.listdir(tmp))
    r = cosim(tmp, "run", str(sc), "--out", str(tmp / "out"), "--quiet", env=env)
    line = one_line(r, 2, *words)
    assert leftovers(tmp) == []
    if setup and (tmp / "out").exists():
        assert set(os.listdir(tmp / "out")) <= {"scenario.toml", "results.csv", "metrics.json",
                                                 ".cosim-manifest.json"}
        shutil.rmtree(tmp / "out")
    assert sorted(os.listdir(tmp)) == before  # no results folder for bad input
    return line


@pytest.mark.parametrize("kind", ["device", "fifo", "directory"])
def test_an_fmu_that_is_not_a_regular_file_is_refused_unread(tmp_path, kind):
    """/dev/zero once grew the process to 23.6 GB (zipfile.is_zipfile read it without end); a
    FIFO hung for ever."""
    target = {"device": Path("/dev/zero"), "fifo": tmp_path / "pipe.fmu",
              "directory": tmp_path / "dir.fmu"}[kind]
    if kind == "fifo":
        os.mkfifo(target)
    elif kind == "directory":
        target.mkdir()
    words = {"device": "is a device", "fifo": "is a FIFO", "directory": "is a directory"}[kind]
    bad_input(tmp_path, fmu_scenario(tmp_path, target), words, "not a regular file")


def test_a_scenario_that_is_a_device_or_too_large_is_refused(tmp_path):
    r = cosim(tmp_path, "run", "/dev/zero", "--quiet")
    one_line(r, 2, "is a device, not a regular file")
    big = scenario(tmp_path, "# " + "x" * 2000 + "\n" + SINE)
    env = private_env(tmp_path, COSIM_MAX_SCENARIO_BYTES="1k")
    bad_input(tmp_path, big, "more than the limit of 1 KiB", "COSIM_MAX_SCENARIO_BYTES", env=env)


def _with_member(src: Path, dest: Path, name: str, data: bytes) -> Path:
    """A copy of the FMU ``src`` with one more member."""
    shutil.copy(src, dest)
    with zipfile.ZipFile(dest, "a", zipfile.ZIP_DEFLATED) as z:
        z.writestr(name, data)
    return dest


def _unpacked(fmu: Path) -> int:
    with zipfile.ZipFile(fmu) as z:
        return sum(m.file_size for m in z.infolist())


def test_an_fmu_bomb_is_refused_from_its_central_directory(tmp_path, pendulum_fmu):
    """4 MB of zeros compress to 4 KB: refused from the declared sizes, nothing unpacked."""
    bomb = _with_member(pendulum_fmu, tmp_path / "bomb.fmu", "resources/zeros.bin", bytes(4 << 20))
    assert bomb.stat().st_size < pendulum_fmu.stat().st_size + 64 << 10
    limit = _unpacked(pendulum_fmu) + (1 << 20)
    env = private_env(tmp_path, COSIM_MAX_UNPACKED_BYTES=str(limit))
    bad_input(tmp_path, fmu_scenario(tmp_path, bomb), "unpacks to more than",
              "COSIM_MAX_UNPACKED_BYTES", env=env)
    env = private_env(tmp_path, COSIM_MAX_MEMBER_BYTES="1M")
    bad_input(tmp_path, fmu_scenario(tmp_path, bomb), "member 'resources/zeros.bin' unpacks to 4 MiB",
              "COSIM_MAX_MEMBER_BYTES", env=env)
    env = private_env(tmp_path, COSIM_MAX_MEMBERS="3")
    bad_input(tmp_path, fmu_scenario(tmp_path, bomb), "more than the limit of 3", "COSIM_MAX_MEMBERS",
              env=env)


def test_the_default_limits_refuse_a_member_declared_larger_than_1_gib(tmp_path, pendulum_fmu):
    """A central directory that declares 3 GiB for a member is refused before anything is read."""
    fmu = _with_member(pendulum_fmu, tmp_path / "big.fmu", "resources/big.bin", b"x" * 100)
    data = bytearray(fmu.read_bytes())
    entry = data.rindex(b"PK\x01\x02")  # the last central-directory entry: resources/big.bin
    struct.pack_into("<I", data, entry + 24, 3 << 30)  # its uncompressed size
    fmu.write_bytes(bytes(data))
    bad_input(tmp_path, fmu_scenario(tmp_path, fmu), "member 'resources/big.bin' unpacks to 3 GiB")


def test_a_member_larger_than_its_header_stops_the_unpacking(tmp_path, pendulum_fmu):
    """Headers that declare 100 bytes for 1 MiB: zipfile stops at the declared size and the
    checksum fails; the run is refused as a corrupt FMU and its unpack folder removed."""
    fmu = _with_member(pendulum_fmu, tmp_path / "liar.fmu", "resources/liar.bin", bytes(1 << 20))
    data = bytearray(fmu.read_bytes())
    local, entry = data.rindex(b"PK\x03\x04"), data.rindex(b"PK\x01\x02")
    struct.pack_into("<I", data, local + 22, 100)
    struct.pack_into("<I", data, entry + 24, 100)
    fmu.write_bytes(bytes(data))
    bad_input(tmp_path, fmu_scenario(tmp_path, fmu), "corrupt FMU", "liar.bin", setup=True)


@pytest.mark.parametrize("name", ["../evil.txt", "/abs.txt", "resources\\win.txt"])
def test_an_illegal_member_path_is_bad_input(tmp_path, pendulum_fmu, name):
    fmu = _with_member(pendulum_fmu, tmp_path / "slip.fmu", name, b"owned")
    bad_input(tmp_path, fmu_scenario(tmp_path, fmu), "illegal member path")
    assert not (tmp_path.parent / "evil.txt").exists()


def test_duplicate_output_variables_are_refused(tmp_path):
    out = '[output]\nvariables = ["src.value", "src.value"]\n'
    bad_input(tmp_path, scenario(tmp_path, SINE + out), "output.variables[1]", "listed twice")


@pytest.mark.parametrize("sim, words", [
    ("stop_time = 1e300\nstep = 1e-300\n", "COSIM_MAX_STEPS"),
    ("stop_time = 1e6\nstep = 1e-6\n", "more than 1e+09 steps"),
    ("start_time = -1.7e308\nstop_time = 1.7e308\nstep = 1.0\n", "COSIM_MAX_STEPS"),
    ("stop_time = inf\nstep = 0.1\n", "must be finite"),
    ("stop_time = nan\nstep = 0.1\n", "must be finite"),
])
def test_numbers_a_run_cannot_represent_are_bad_input(tmp_path, sim, words):
    bad_input(tmp_path, scenario(tmp_path, SINE, "[simulation]\n" + sim), words)


def test_a_component_step_that_overflows_is_bad_input(tmp_path):
    body = SINE.replace('source = "sine"', 'source = "sine"\nstep = 1e300')
    bad_input(tmp_path, scenario(tmp_path, body, "[simulation]\nstop_time = 1.0\nstep = 1e-300\n"),
              "COSIM_MAX_STEPS")


def test_a_step_timeout_no_wait_can_hold_is_bad_input(tmp_path):
    sim = RUN + "step_timeout = 1e20\n"
    bad_input(tmp_path, scenario(tmp_path, SINE, sim), "simulation.step_timeout", "up to 1e+06")


@pytest.mark.parametrize("name", ["/abs/path", "../../x", "a/b", "..", ""])
def test_a_scenario_name_must_be_a_plain_name(tmp_path, name):
    """Without --out the name is the results folder: no path may leave ``results/``."""
    sc = scenario(tmp_path, SINE, f'name = "{name}"\n' + RUN)
    r = cosim(tmp_path, "run", str(sc), "--quiet", cwd=tmp_path)
    one_line(r, 2, "must be a plain name")
    assert sorted(os.listdir(tmp_path)) == ["cache", "s.toml", "tmp"]
    assert leftovers(tmp_path) == []


def test_an_ssp_bomb_is_refused_and_not_cached(tmp_path):
    ssp = tmp_path / "bomb.ssp"
    with zipfile.ZipFile(ssp, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("SystemStructure.ssd", "<x/>")
        z.writestr("resources/zeros.bin", bytes(4 << 20))
    env = private_env(tmp_path, COSIM_MAX_UNPACKED_BYTES="1M")
    bad_input(tmp_path, ssp, "SSP", "COSIM_MAX_UNPACKED_BYTES", env=env)


def test_a_failed_ssp_is_not_kept_in_the_cache(tmp_path):
    """An archive that unpacks but does not validate leaves nothing in the FMU cache."""
    ssp = tmp_path / "broken.ssp"
    with zipfile.ZipFile(ssp, "w") as z:
        z.writestr("SystemStructure.ssd", "<not-an-ssd/>")
    bad_input(tmp_path, ssp, "does not conform to the SSP 1.0 schema")
