"""``python tests/helpers/exit_mix.py N FMU``: the Python LQR and the same LQR exported as an FMU
(``cosim export-fmu``), each run N times in turn through ``cosim.run`` in this one process (the
plant in process, the FMU controller in its child process as ``cosim run`` isolates an FMU
given by path), then a normal interpreter exit.  ``tests/run/test_exit_memory.py`` runs it under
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
                    comps["ctrl"] = {"fmu": fmu}
                res = cosim.run({**base, "components": comps}, Path(tmp) / f"{kind}{i}", plots=False)
                if res.error is not None:
                    raise SystemExit(f"run {i} ({kind}): {res.error}")
    print(f"ran {n} x 2")


if __name__ == "__main__":
    main(int(sys.argv[1]), sys.argv[2])
