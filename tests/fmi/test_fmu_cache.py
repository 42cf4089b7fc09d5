"""The FMU cache within its budget (issue 28, part 3): ``COSIM_FMU_CACHE_MAX_BYTES`` is kept by
evicting the least recently used entries (built FMUs, unpacked SSPs), never one that a process
holds; partial entries, the generated scripts and the user's other files are not entries."""
from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from cosim.fmi import fmu_cache

ROOT = Path(__file__).resolve().parents[2]
HOLD = ("import sys; from cosim.fmi import fmu_cache\n"
        "assert all(fmu_cache.use(p) for p in sys.argv[1:])\n"
        "print('held', flush=True); sys.stdin.read()\n")


class Holder:
    """Another process that uses (holds) cache entries until it is closed."""

    def __init__(self, *paths: Path):
        self.proc = subprocess.Popen([sys.executable, "-c", HOLD, *map(str, paths)],
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
                                     env=dict(os.environ, PYTHONPATH=str(ROOT)))
        assert self.proc.stdout.readline().strip() == "held"

    def close(self) -> None:
        self.proc.communicate(timeout=60)
        assert self.proc.returncode == 0


def _entries(cache: Path) -> dict[str, Path]:
    """a.fmu .. e.fmu (1000 bytes each; c is an SSP folder of two 500-byte files), used in that
    order, plus what is no entry: a partial build, the scripts folder, a user's note."""
    made = {}
    for i, name in enumerate("abcde"):
        if name == "c":
            p = cache / "ssp" / "c-0123456789abcdef"
            p.mkdir(parents=True)
            (p / "SystemStructure.ssd").write_bytes(b"s" * 500)
            (p / "resources").mkdir()
            (p / "resources" / "m.fmu").write_bytes(b"m" * 500)
        else:
            p = cache / f"{name}.fmu"
            p.write_bytes(b"x" * 1000)
        os.utime(p, (1e9 + i, 1e9 + i))
        made[name] = p
    (cache / ".build-x").mkdir()
    (cache / ".build-x" / "big.fmu").write_bytes(b"p" * 10_000)
    (cache / "scripts").mkdir()
    (cache / "scripts" / "s.py").write_bytes(b"#" * 10_000)
    (cache / "notes.txt").write_bytes(b"n" * 10_000)
    return made


def _left(cache: Path) -> list[str]:
    return sorted(p.relative_to(cache).as_posix() for p in cache.rglob("*") if p.is_file())


NOT_ENTRIES = [".build-x/big.fmu", "notes.txt", "scripts/s.py"]


def test_eviction_is_least_recently_used_and_skips_entries_in_use(tmp_path, monkeypatch):
    cache = tmp_path / "cache"
    cache.mkdir()
    e = _entries(cache)
    monkeypatch.setenv("COSIM_FMU_CACHE_MAX_BYTES", "2500")
    holder = Holder(e["a"])       # the oldest entry, in use by another process
    try:
        assert fmu_cache.evict(cache) == [e["b"], e["c"], e["d"]]   # 5000 -> 2000 bytes
    finally:
        holder.close()
    assert _left(cache) == sorted(["a.fmu", "e.fmu", *NOT_ENTRIES])
    assert fmu_cache.evict(cache) == []             # 2000 <= 2500: nothing to do
    monkeypatch.setenv("COSIM_FMU_CACHE_MAX_BYTES", "1500")
    assert fmu_cache.evict(cache) == [e["e"]]       # a was used last (by the holder)
    assert _left(cache) == sorted(["a.fmu", *NOT_ENTRIES])


def test_a_use_makes_an_entry_the_most_recent(tmp_path, monkeypatch):
    cache = tmp_path / "cache"
    cache.mkdir()
    e = _entries(cache)
    Holder(e["a"], e["b"]).close()  # a and b used again (by a process that has ended)
    monkeypatch.setenv("COSIM_FMU_CACHE_MAX_BYTES", "2000")
    assert fmu_cache.evict(cache) == [e["c"], e["d"], e["e"]]
    assert _left(cache) == sorted(["a.fmu", "b.fmu", *NOT_ENTRIES])


def test_an_entry_evicted_meanwhile_is_not_used(tmp_path):
    p = tmp_path / "x.fmu"
    assert not fmu_cache.use(p)                     # never there
    p.write_bytes(b"x")
    assert fmu_cache.evict(tmp_path) == []          # within the default 2 GiB


@pytest.fixture(scope="module")
def two_ssps(tmp_path_factory):
    from tests.helpers.c_fmus import GccMissing
    from tests.helpers.ssp_systems import two_lag_ssp

    try:
        return [two_lag_ssp(tmp_path_factory.mktemp(f"ssp{i}"))[1] for i in range(2)]
    except GccMissing as exc:
        pytest.skip(str(exc))


def _read(ssp: Path, cache: Path, budget: int) -> None:
    """``read_ssp`` in a process of its own with the cache and budget given."""
    code = "import sys; from cosim.ssp.reader import read_ssp; read_ssp(sys.argv[1])"
    env = dict(os.environ, COSIM_FMU_CACHE=str(cache), COSIM_FMU_CACHE_MAX_BYTES=str(budget),
               PYTHONPATH=str(ROOT))
    subprocess.run([sys.executable, "-c", code, str(ssp)], check=True, env=env, timeout=120)


def test_unpacked_ssps_stay_within_the_budget(tmp_path, two_ssps):
    """The second SSP's unpacking evicts the first; while a process holds the second, the first
    is unpacked again and both stay (over budget rather than remove an entry in use)."""
    a, b = two_ssps
    cache = tmp_path / "cache"
    _read(a, cache, 1 << 30)
    [first] = fmu_cache.entries(cache)
    budget = fmu_cache.size(first) * 3 // 2   # room for one of them
    time.sleep(0.05)
    _read(b, cache, budget)
    [second] = fmu_cache.entries(cache)
    assert second != first and not first.exists()
    holder = Holder(second)
    try:
        _read(a, cache, budget)
    finally:
        holder.close()
    assert sorted(fmu_cache.entries(cache)) == sorted([first, second])


def test_partial_entries_of_killed_processes_are_swept(tmp_path):
    """An FMU build or SSP unpacking killed half-way leaves a hidden, owner-tagged folder; the
    next eviction removes it, not a live process's nor a hidden folder without a tag."""
    from cosim.core.scratch import start_time

    done = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True)
    dead, me = int(done.stdout), os.getpid()
    cache = tmp_path / "cache"
    (cache / "ssp").mkdir(parents=True)
    stale = [cache / f".build-plant-{dead}.1-abcd1234", cache / "ssp" / f".two-{dead}.1-x_y"]
    kept = [cache / f".build-plant-{me}.{start_time(me)}-live0001", cache / ".build-x"]
    for folder in stale + kept:
        folder.mkdir()
        (folder / "part.fmu").write_bytes(b"p")
    assert fmu_cache.evict(cache) == []          # no entry over budget ...
    assert [p.exists() for p in stale + kept] == [False, False, True, True]  # ... partials swept
