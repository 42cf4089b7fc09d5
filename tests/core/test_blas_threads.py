"""cosim.core.blas_threads: the thread count of every loaded OpenBLAS set at run time."""
import sys

import numpy as np
import pytest
import scipy.linalg  # noqa: F401  (loads scipy's own OpenBLAS)

from cosim.core.blas_threads import blas_threads, set_blas_threads

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")


def test_every_loaded_openblas_takes_the_count_and_gets_it_back():
    start = set_blas_threads(3)
    assert any("openblas" in name for name in start), start     # numpy's at least
    with blas_threads(1) as before:
        assert {n for n, _ in before.values()} == {3}
        assert {n for n, _ in set_blas_threads(1).values()} == {1}
    assert {n for n, _ in set_blas_threads(3).values()} == {3}    # restored on exit
    set_blas_threads(max(n for n, _ in start.values()))


def test_one_thread_gives_the_same_bits_every_time():
    rng = np.random.default_rng(0)
    a, b = rng.normal(size=(300, 300)), rng.normal(size=(300, 300))
    with blas_threads(1):
        first = a @ b
        assert np.array_equal(first, a @ b)
