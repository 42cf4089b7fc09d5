"""Model Exchange accuracy and speed: cosim's ME driver against ``fmpy.simulate_fmu`` on the same
C FMUs (tests/helpers/fmu_sources, compiled with gcc), at the same relative tolerance and output grid.

    python benchmarks/me_accuracy.py [--rtol 1e-6] [--repeat 5]

Cases (errors against exact solutions, never against either importer's output):
- Van der Pol (FMI 3.0 ME), mu = 1, x(0) = (2, 0), 20 s on a 0.05 s grid; reference: scipy's
  DOP853 at rtol = atol = 1e-12;
- bouncing ball (FMI 2.0 ME, state events), h0 = 1 m, e = 0.7, 3 s on a 0.01 s grid; reference:
  the analytic solution (tests/helpers/c_fmus.py ``ball_reference``).
For each: the largest absolute error over the grid of each importer, the error ratio
cosim / fmpy (target <= 2) and the CPU-time ratio cosim / fmpy (best of ``--repeat`` alternating
runs, unpacking and instantiation included in both; target <= 1.5).  Last line: one JSON object.
"""
from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from tests.helpers import c_fmus  # noqa: E402  (the C test FMUs and their analytic references)


def vdp_reference(t: np.ndarray) -> np.ndarray:
    """x0(t) of the Van der Pol oscillator (mu = 1, x(0) = (2, 0)) on the grid t."""
    from scipy.integrate import solve_ivp

    sol = solve_ivp(lambda _, s: [s[1], (1 - s[0] ** 2) * s[1] - s[0]], (t[0], t[-1]), [2.0, 0.0],
                    method="DOP853", t_eval=t, rtol=1e-12, atol=1e-12)
    return sol.y[0]


def ball_exact(t: np.ndarray) -> np.ndarray:
    """h(t) of the bouncing ball (h0 = 1 m, e = 0.7, v_min = 0.1 m/s) on the grid t."""
    _, _, state = c_fmus.ball_reference(float(t[-1]), 1.0, lambda _: 0.7)
    return np.array([state(x)[0] for x in t])


def run_fmpy(path: Path, var: str, stop: float, h: float, rtol: float):
    from fmpy import simulate_fmu

    r = simulate_fmu(str(path), stop_time=stop, output_interval=h, relative_tolerance=rtol,
                     output=[var], record_events=False, fmi_type="ModelExchange")
    return r["time"], r[var]


def run_cosim(path: Path, var: str, stop: float, h: float, rtol: float):
    from cosim.fmi import FMUComponent
    from cosim.master.execution import Execution as Master
    from cosim.master.observers import Recorder

    plant = FMUComponent("plant", path, interface="me", rtol=rtol)
    rec = Recorder(None, [("plant", var)])
    s = Master({"plant": plant}, [], step=h, stop_time=stop, observers=[rec]).run()
    if s.error is not None:
        raise RuntimeError(str(s.error))
    a = rec.array()
    return a[:, 0], a[:, 1]


def measure(path, var, stop, h, rtol, exact, repeat):
    """{importer: (max |error| over the grid, best CPU time in s, best wall time in s)}.

    fmpy and cosim run alternately, ``repeat`` times each; the best of each counts (CPU time of
    this process is the ratio's measure: other processes on a shared machine do not enter it)."""
    best = {name: [float("inf"), float("inf"), float("inf")] for name in ("fmpy", "cosim")}
    for _ in range(repeat):
        for name, run in (("fmpy", run_fmpy), ("cosim", run_cosim)):
            c0, w0 = time.process_time(), time.perf_counter()
            t, y = run(path, var, stop, h, rtol)
            cpu, wall = time.process_time() - c0, time.perf_counter() - w0
            err = float(np.max(np.abs(y - exact(np.asarray(t)))))
            b = best[name]
            b[:] = [err, min(b[1], cpu), min(b[2], wall)]
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rtol", type=float, default=1e-6)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        cases = {
            "vanderpol": (c_fmus.vanderpol(Path(tmp)), "x0", 20.0, 0.05, vdp_reference),
            "bouncing_ball": (c_fmus.bouncing_ball(Path(tmp)), "h", 3.0, 0.01, ball_exact),
        }
        result = {"rtol": args.rtol}
        print(f"ME accuracy and speed vs fmpy.simulate_fmu, rtol = {args.rtol:g}, "
              f"best of {args.repeat} alternating runs each")
        for name, (path, var, stop, h, exact) in cases.items():
            m = measure(path, var, stop, h, args.rtol, exact, args.repeat)
            (e_f, c_f, w_f), (e_c, c_c, w_c) = m["fmpy"], m["cosim"]
            result[name] = dict(error_cosim=e_c, error_fmpy=e_f, error_ratio=e_c / e_f,
                                cpu_cosim_s=c_c, cpu_fmpy_s=c_f, speed_ratio=c_c / c_f,
                                wall_cosim_s=w_c, wall_fmpy_s=w_f)
            print(f"  {name:<14} max|error| cosim {e_c:.3g}  fmpy {e_f:.3g}  ratio {e_c / e_f:.2f};"
                  f"  CPU cosim {c_c * 1e3:.1f} ms  fmpy {c_f * 1e3:.1f} ms  ratio {c_c / c_f:.2f}"
                  f"  (wall {w_c * 1e3:.0f} / {w_f * 1e3:.0f} ms)")
    result["worst_error_ratio"] = max(result[n]["error_ratio"] for n in cases)
    result["worst_speed_ratio"] = max(result[n]["speed_ratio"] for n in cases)
    print(json.dumps(result))


if __name__ == "__main__":
    main()
