"""Many short runs in one process leave resident memory and open file descriptors flat after a
warm-up, and no child process behind (psutil).  The plant is the hand-written C FMU, in process
and in a child process; the bundled pythonfmu plants are left out on purpose: pythonfmu's own
wrapper keeps about 45 KiB per instantiation (NTNU-IHB/PythonFMU#229), which an isolated plant
(``isolation = "process"``) returns to the system when its process ends."""
from __future__ import annotations

import gc
import shutil

import pytest

import cosim
from faulty_fmus import faulty

psutil = pytest.importorskip("psutil")

MIB = 2 ** 20


def scenario(fmu, isolation):
    return {
        "connections": ["src.value -> pid.measurement", "pid.command -> plant.u"],
        "simulation": {"stop_time": 0.5, "step": 0.01, "algorithm": "gauss-seidel"},
        "components": {
            "src": {"source": "sine"},
            "pid": {"controller": "pid", "parameters": {"kp": 1.0, "ki": 0.5}},
            "plant": {"fmu": str(fmu), "isolation": isolation},
        },
        "metrics": {"peak": {"kind": "max_abs", "signal": "plant.x"}},
    }


def measure(sc, runs, out, warm_up):
    proc = psutil.Process()
    marks = {}
    for i in range(runs):
        r = cosim.run(sc, out=out / str(i % 3), plots=False)
        assert r.ok, r.error
        if i + 1 in (warm_up, runs):
            gc.collect()
            marks[i + 1] = (proc.memory_info().rss, proc.num_fds(), len(proc.children()))
    return marks[warm_up], marks[runs]


@pytest.mark.slow
@pytest.mark.parametrize("isolation, runs", [("none", 1000), ("process", 150)])
def test_many_runs_keep_memory_and_descriptors_flat(tmp_path, isolation, runs):
    fmu = faulty(tmp_path / "fmu")
    shutil.rmtree(tmp_path / "fmu" / "faulty")
    (rss0, fds0, kids0), (rss1, fds1, kids1) = measure(scenario(fmu, isolation), runs, tmp_path,
                                                       warm_up=50)
    print(f"\n{isolation}: {runs} runs, resident set {rss0 / MIB:.1f} -> {rss1 / MIB:.1f} MiB after "
          f"run 50 -> {runs}, open fds {fds0} -> {fds1}")
    assert fds1 == fds0 and kids1 == kids0 == 0
    assert rss1 - rss0 < 5 * MIB, f"resident set grew by {(rss1 - rss0) / MIB:.2f} MiB"
