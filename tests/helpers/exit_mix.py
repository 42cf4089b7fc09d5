"""``python tests/helpers/exit_mix.py N FMU``: the Python LQR and the same LQR exported as an FMU
(``cosim export-fmu``), each run N times in turn through ``cosim.run`` in this one process, then
a normal interpreter exit.  Everything is in process: the Python LQR runs on the compiled plant
FMU; the FMU controller (``isolation = "none"``) on the pythonfmu plant FMU (``fmu_kind =
"python"``), so pythonfmu's export library is loaded and unloaded in this process every run --
the mix whose exit corrupted the heap before its fix (``cosim.fmi.loading.release_python_state``).  ``tests/run/test_exit_memory.py`` runs it under
glibc's heap checks and reads the exit code and stderr."""
from __future__ import annotations

import sys
import tempfile
import tomllib
from pathlib import Path

import cosim

ROOT = Path(__file__).resolve().parents[2]


def main(n: int, fmu: str) -> None:
    base = tomllib.loads((ROOT / "scenarios" / "pendulum_lqr.toml").read_text())
    base["simulation"]["stop_time"] = 0.05
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(n):
            for kind in ("python", "fmu"):
                comps = dict(base["components"])
                if kind == "fmu":
                    comps["ctrl"] = {"fmu": fmu, "isolation": "none"}
                    comps["plant"] = {**comps["plant"], "fmu_kind": "python"}
                res = cosim.run({**base, "components": comps}, Path(tmp) / f"{kind}{i}", plots=False)
                if res.error is not None:
                    raise SystemExit(f"run {i} ({kind}): {res.error}")
    print(f"ran {n} x 2")


if __name__ == "__main__":
    main(int(sys.argv[1]), sys.argv[2])
