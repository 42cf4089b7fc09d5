"""Scaling of the Fig. 3 sweep (scenarios/wind_turbulence.toml's [sweep]: 10 mean speeds x 2 seeds
x 3 controllers = 60 runs) through ``cosim sweep`` on the local Dask cluster with 1 and 2 workers:
wall time, runs per hour, the measured speed-up, and the speed-up expected on N machines from the
measured per-run costs.

    python benchmarks/sweep_scaling.py [--stop 30] [--workers 1 2] [--out DIR]

``--stop`` shortens every run (``simulation.stop_time``); the paper's runs are 300 s.

Expected speed-up on N single-core machines, two models from the measured costs:
- ``ideal``: each run costs its own ``wall_time_s`` (metrics.json: setup and stepping) plus an
  equal share of the rest of the 1-worker wall time (loading, building, plots, shipping: work
  done per run on the worker); the runs are scheduled longest first (LPT, what Dask approaches
  by handing a free worker the next job).  Speed-up ``sum / makespan``; it saturates at
  ``sum / longest run`` once every worker has one run;
- ``amdahl``: a serial part S >= 0 and a parallel part P fitted to the 1- and 2-worker wall
  times (``T(N) = S + P / N``; a measured speed-up above 2 gives S = 0).  On a machine shared with other processes the 2-worker run does not get
  two free cores, so this is the pessimistic bound.
The last line printed is one JSON object.
"""
from __future__ import annotations

import argparse
import heapq
import json
import os
import platform
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "scenarios" / "wind_turbulence.toml"


def lpt_makespan(costs: list[float], n: int) -> float:
    """Wall time of ``costs`` (s) on ``n`` workers, longest job first to the first free worker."""
    loads = [0.0] * n
    for c in sorted(costs, reverse=True):
        heapq.heappush(loads, heapq.heappop(loads) + c)
    return max(loads)


def run(workers: int, stop: float, out: Path) -> dict:
    from cosim.sweep.parameter_sweep import run_sweep

    load0 = os.getloadavg()[0]
    t0 = time.perf_counter()
    summary = run_sweep(SCENARIO, out / f"workers_{workers}", [f"simulation.stop_time={stop}"],
                        workers=workers)
    wall = time.perf_counter() - t0
    costs = {r["controller"]: [] for r in summary.rows}
    for r in summary.rows:
        costs[r["controller"]].append(float(r.get("wall_time_s", 0.0)))
    return {"workers": workers, "wall_s": round(wall, 1), "runs": len(summary.rows),
            "failed": summary.n_failed, "runs_per_hour": round(3600 * len(summary.rows) / wall, 1),
            "run_cost_s": {k: round(sum(v) / len(v), 2) for k, v in costs.items()},
            "all_costs": [c for v in costs.values() for c in v],
            "load_average": [round(load0, 1), round(os.getloadavg()[0], 1)]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stop", type=float, default=30.0, help="simulation.stop_time of every run, s")
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args()
    from cosim.run.scenario_runner import machine_description

    with tempfile.TemporaryDirectory() as tmp:
        out = args.out or Path(tmp)
        results = [run(w, args.stop, out) for w in args.workers]
    base = results[0]
    costs = base.pop("all_costs")
    for r in results[1:]:
        r.pop("all_costs")
        r["speedup"] = round(base["wall_s"] / r["wall_s"], 2)
    share = max(0.0, base["wall_s"] - sum(costs)) / len(costs) if base["workers"] == 1 else 0.0
    per_run = [c + share for c in costs]
    amdahl = None
    two = next((r for r in results if r["workers"] == 2), None)
    if base["workers"] == 1 and two is not None:
        # a speed-up above 2 (the 1-worker run warmed caches the 2-worker run then found, or
        # load noise) fits S < 0: no serial part, so S = 0 and P = T(1)
        p = min(base["wall_s"], 2 * (base["wall_s"] - two["wall_s"]))
        amdahl = (round(base["wall_s"] - p, 2), round(p, 2))
    expected = {}
    for n in (1, 2, 4, 8, 16, 32, 60):
        t = lpt_makespan(per_run, n)
        e = {"ideal_wall_s": round(t, 1), "ideal_speedup": round(sum(per_run) / t, 2)}
        if amdahl:
            e["amdahl_speedup"] = round(base["wall_s"] / (amdahl[0] + amdahl[1] / n), 2)
        expected[n] = e
    print(f"machine: {machine_description()}, Python {platform.python_version()}")
    print(f"Fig. 3 sweep, {base['runs']} runs of {args.stop:g} s")
    for r in results:
        print(f"  {r['workers']} worker(s): {r['wall_s']} s wall, {r['runs_per_hour']} runs/h, "
              f"{r['failed']} failed, load {r['load_average']}" +
              (f", speed-up {r['speedup']}" if "speedup" in r else ""))
    print(f"  mean run wall_time_s by controller (s): {base['run_cost_s']}; sum {sum(costs):.1f} s, "
          f"longest {max(costs):.1f} s; the rest per run {share:.2f} s")
    for n, e in expected.items():
        print(f"  expected on {n:>2} machines: {e}")
    print(json.dumps({"machine": machine_description(), "python": platform.python_version(),
                      "stop_time_s": args.stop, "measured": results,
                      "sum_run_cost_s": round(sum(costs), 1), "longest_run_s": round(max(costs), 1),
                      "other_cost_per_run_s": round(share, 2),
                      "amdahl_serial_parallel_s": amdahl, "expected": expected}))


if __name__ == "__main__":
    main()
