"""cosim.core.cache_dirs: one helper for the FMU, JIT and worker caches and their environment variables."""
from pathlib import Path

import pytest

from cosim.core.cache_dirs import cache_dir


def test_each_kind_follows_its_own_variable_then_the_common_root(monkeypatch, tmp_path):
    for var in ("COSIM_FMU_CACHE", "COSIM_JIT_CACHE", "COSIM_WORKER_CACHE", "COSIM_CACHE"):
        monkeypatch.delenv(var, raising=False)
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert cache_dir("fmus") == tmp_path / "home" / ".cache" / "cosim" / "fmus"
    assert cache_dir("jit") == tmp_path / "home" / ".cache" / "cosim" / "jit"
    assert cache_dir("worker").name == "cosim-worker-cache"      # in the temp dir: no home needed
    monkeypatch.setenv("COSIM_CACHE", str(tmp_path / "root"))
    assert cache_dir("jit") == tmp_path / "root" / "jit"
    assert cache_dir("worker") == tmp_path / "root" / "worker"
    monkeypatch.setenv("COSIM_JIT_CACHE", str(tmp_path / "j"))
    assert cache_dir("jit") == tmp_path / "j"
    assert not Path(tmp_path / "j").exists()                     # not created by asking


def test_the_fmu_builder_and_the_nmpc_jit_use_the_same_helper(monkeypatch, tmp_path):
    from cosim.controllers.mpc.jit import jit_cache_dir
    from cosim.fmi.fmu_cache import cache_dir as fmu_cache_dir

    monkeypatch.delenv("COSIM_FMU_CACHE", raising=False)
    monkeypatch.delenv("COSIM_JIT_CACHE", raising=False)
    monkeypatch.setenv("COSIM_CACHE", str(tmp_path))
    assert fmu_cache_dir() == tmp_path / "fmus"
    assert jit_cache_dir() == tmp_path / "jit"


def test_an_unknown_kind_is_refused():
    with pytest.raises(ValueError, match="unknown cache kind 'x'"):
        cache_dir("x")


def test_a_test_session_keeps_its_caches_out_of_the_users_home():
    """conftest's session fixture: the suite's FMUs and JIT libraries never land in ~/.cache."""
    home_cache = Path.home() / ".cache" / "cosim"
    for kind in ("fmus", "jit"):
        assert home_cache not in cache_dir(kind).resolve().parents, kind
