"""Real-time factor of the adaptive turbine NMPC: the IPOPT reference path against fast solver
paths, all in the same run on the same machine.

    python benchmarks/turbine_nmpc_rtf.py [--stop 60] [--fast NAME=JSON ...] [--no-ecg]
    python benchmarks/turbine_nmpc_rtf.py --stop 300        # the full 300 s turbulent run

Fast paths (default both; controller parameters added to the reference's):
- ``ipopt_jit_pd``: ``{"solver": "ipopt", "jit": true, "warm_start": "primal-dual"}`` -- the same
  NLP and solver, its functions compiled (cosim.controllers.nmpc_solvers, cache warmed before the
  timed runs) and IPOPT warm-started from the shifted multipliers too;
- ``rti``: ``{"solver": "rti"}`` -- one Gauss-Newton QP step per sample (real-time iterations),
  IPOPT rescue when the QP fails.

Runs (controller ``nmpc_turbine``, ``adaptive = true``, information = "measured" through
``turbine_sensors``, as the regression case ``wind_turbulence_nmpc``):
- turbulence: scenarios/wind_turbulence.toml, 18 m/s category-A turbulence, seed 1, ``--stop`` s;
  rotor_speed_std / overshoot from 30 s (the scenario's metrics);
- ECG: scenarios/wind_equal_information.toml (the paper's extreme coherent gust from 20 s, 60 s);
  rotor_speed_overshoot over the whole run.
Per run: the runner's real-time factor (wall time including the controllers' set-up / simulated
time), the loop-only factor (set-up excluded), the NMPC's median / p95 solve time, failed solves
(the window flown by the fallback) and, for rti, the solves handed to its IPOPT rescue.  The
machine is shared: the 1-minute load average is printed before each run, and the fast/IPOPT
ratios are the figures to compare.  Last line: one JSON object.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
import cosim  # noqa: E402


FAST = {"ipopt_jit_pd": {"solver": "ipopt", "jit": True, "warm_start": "primal-dual"},
        "rti": {"solver": "rti"}}


def warm_jit_cache(params: dict) -> None:
    """Build the controller once so that its compiled NLP is in the cache before timing."""
    if params.get("jit"):
        from cosim.controllers.turbine.nmpc import TurbineNMPC
        TurbineNMPC("ctrl", adaptive=True, **params).setup(0.0)


def turbulence_case(stop: float) -> dict:
    """The ``--set`` of the regression case wind_turbulence_nmpc, run for ``stop`` s."""
    suite = tomllib.loads((ROOT / "scenarios/regression/suite.toml").read_text())
    case = next(c for c in suite["case"] if c["name"] == "wind_turbulence_nmpc")
    s = dict(case["set"])
    s["simulation.stop_time"] = float(stop)
    s["simulation.component_timing"] = True  # ctrl_wall_s
    s["components.wind.parameters.duration"] = float(stop)
    return s


def run(scenario: str, base_set: dict, ctrl: dict) -> dict:
    """One run with the controller parameters ``ctrl`` added; its figures."""
    s = dict(base_set)
    params = dict(s.get("components.ctrl.parameters", {"adaptive": True}))
    params.update(ctrl)
    s["components.ctrl.parameters"] = params
    load = os.getloadavg()[0]
    t0 = time.perf_counter()
    r = cosim.run(str(ROOT / scenario), set=s)
    m = r.metrics
    span = m["end_time"] - m["start_time"]
    c = m["ctrl"]
    return {"load_1min": load, "wall_s": time.perf_counter() - t0,
            "rtf": m["real_time_factor"],
            "rtf_loop": (m["wall_time_s"] - m["setup_time_s"]) / span,
            "ctrl_wall_s": m["component_wall_time_s"]["ctrl"],
            "solve_median_ms": c["solve_time_median_ms"], "solve_p95_ms": c["solve_time_p95_ms"],
            "n_solves": c["n_solves"], "failures": c["solver_failures"],
            "rescues": c.get("solver_rescues", 0), "mean_iterations": c["mean_iterations"],
            "rotor_speed_std": m["rotor_speed_std"],
            "rotor_speed_overshoot": m["rotor_speed_overshoot"]}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stop", type=float, default=60.0, help="turbulent run length (s)")
    ap.add_argument("--fast", action="append", metavar="NAME=JSON",
                    help="a fast path: its name and controller parameters (repeatable)")
    ap.add_argument("--no-ecg", action="store_true", help="skip the ECG runs")
    a = ap.parse_args(argv)
    fast = dict(FAST) if not a.fast else {
        f.split("=", 1)[0]: json.loads(f.split("=", 1)[1]) for f in a.fast}
    for params in fast.values():
        warm_jit_cache(params)
    cases = [("turbulence", "scenarios/wind_turbulence.toml", turbulence_case(a.stop))]
    if not a.no_ecg:
        cases.append(("ecg", "scenarios/wind_equal_information.toml", {}))
    out: dict = {"machine": f"{platform.processor() or platform.machine()}, "
                 f"{os.cpu_count()} cores", "stop_s": a.stop, "fast": fast}
    for label, scen, base in cases:
        res = {"ipopt": run(scen, base, {"solver": "ipopt"})}
        res.update({name: run(scen, base, params) for name, params in fast.items()})
        out[label] = res
        print(f"{label} ({base.get('simulation.stop_time', 'scenario')} s):")
        print(f"  {'path':13s} {'load':>5s} {'RTF':>6s} {'RTF loop':>8s} {'median ms':>9s} "
              f"{'p95 ms':>7s} {'fails':>5s} {'rescues':>7s} {'speed std':>10s} {'overshoot':>10s}")
        for name, r in res.items():
            print(f"  {name:13s} {r['load_1min']:5.2f} {r['rtf']:6.3f} {r['rtf_loop']:8.3f} "
                  f"{r['solve_median_ms']:9.2f} {r['solve_p95_ms']:7.2f} {r['failures']:5d} "
                  f"{r['rescues']:7d} {r['rotor_speed_std']:10.5f} "
                  f"{r['rotor_speed_overshoot']:10.5f}")
        i = res["ipopt"]
        for name in fast:
            f = res[name]
            f["vs_ipopt"] = c = {"rtf_ratio": f["rtf"] / i["rtf"],
                                 "rtf_loop_ratio": f["rtf_loop"] / i["rtf_loop"],
                                 "solve_median_ratio": f["solve_median_ms"] / i["solve_median_ms"]}
            for k in ("rotor_speed_std", "rotor_speed_overshoot"):
                c[f"{k}_diff_pct"] = 100 * (f[k] - i[k]) / i[k]
            print(f"  {name}/ipopt: RTF {c['rtf_ratio']:.3f}, loop RTF {c['rtf_loop_ratio']:.3f}, "
                  f"median solve {c['solve_median_ratio']:.3f}; std "
                  f"{c['rotor_speed_std_diff_pct']:+.2f} %, overshoot "
                  f"{c['rotor_speed_overshoot_diff_pct']:+.2f} %")
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
