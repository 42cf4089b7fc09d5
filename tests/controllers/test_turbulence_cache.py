"""The turbulence a sweep's runs share (``controllers.turbine.turbulence_cache``): from memory, from
the cache folder in a fresh process, or generated, it is the field pyconturb generates for the
same arguments, bit for bit; other arguments give another field."""
from __future__ import annotations

import os
import subprocess
import sys

import numpy as np

from cosim.controllers.turbine import turbulence_cache as tc
from cosim.models.turbine import wind

ARGS = dict(mean_speed=16.0, turbulence_class="A", seed=3, duration=60.0, dt=0.1, hub_height=90.0,
            grid=3, rotor_diameter=126.0, alpha=0.2)


def same(a, b) -> None:
    for k in ("t", "u", "y", "z"):
        np.testing.assert_array_equal(getattr(a, k), getattr(b, k))
    assert (a.hub_index, a.periodic) == (b.hub_index, b.periodic)


def test_cached_turbulence_is_the_generated_field_from_memory_disk_and_a_fresh_process(
        tmp_path, monkeypatch):
    monkeypatch.setenv("COSIM_WORKER_CACHE", str(tmp_path))
    monkeypatch.setattr(tc, "_memory", type(tc._memory)())
    ref = wind.generate_turbulence(**ARGS)
    first = tc.cached_turbulence(**ARGS)              # generated, stored
    files = list((tmp_path / "turbulence").glob("*.npz"))
    assert len(files) == 1
    same(first, ref)
    first.u[:] = 0.0                                  # a caller's copy: the cache keeps its own
    same(tc.cached_turbulence(**ARGS), ref)           # from memory
    tc._memory.clear()
    same(tc.cached_turbulence(**ARGS), ref)           # from the file
    code = ("import sys, numpy as np; from cosim.controllers.turbine import turbulence_cache as tc;"
            f"f = tc.cached_turbulence(**{ARGS!r}); sys.stdout.buffer.write(f.u.tobytes())")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, check=True,
                         env={**os.environ, "COSIM_WORKER_CACHE": str(tmp_path)}).stdout
    np.testing.assert_array_equal(np.frombuffer(out).reshape(ref.u.shape), ref.u)
    other = tc.cached_turbulence(**{**ARGS, "seed": 4})
    assert not np.array_equal(other.u, ref.u)
    assert len(list((tmp_path / "turbulence").glob("*.npz"))) == 2


def test_a_damaged_cache_file_is_generated_again(tmp_path, monkeypatch):
    monkeypatch.setenv("COSIM_WORKER_CACHE", str(tmp_path))
    monkeypatch.setattr(tc, "_memory", type(tc._memory)())
    small = {**ARGS, "grid": 1, "duration": 20.0}
    tc.cached_turbulence(**small)
    (path,) = (tmp_path / "turbulence").glob("*.npz")
    path.write_bytes(b"not a zip file")
    tc._memory.clear()
    same(tc.cached_turbulence(**small), wind.generate_turbulence(**small))
