"""Speed of the wind-turbine experiments: real-time factor (wall time / simulated time) of a 300 s
category-A turbulent run on the NREL 5-MW plant FMU with the baseline PI and with the adaptive
NMPC (cosim.controllers.turbine.nmpc, same plant, same wind seed), the NMPC's solve time per step
(median, p95), and with ``--sweep`` the wall time of the full Fig. 3 sweep
(``cosim sweep scenarios/wind_turbulence.toml`` on the local Dask cluster; long).

    python benchmarks/wind_turbine_speed.py [--mean-speed 18] [--seed 1] [--stop 300]
                                            [--static] [--sweep] [--workers 2] [--out DIR]

``--static`` adds a run of the non-adaptive NMPC.
"""
from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "scenarios" / "wind_turbulence.toml"
STATES = ("rotor_speed", "tower_top_disp", "tower_top_vel", "pitch", "pitch_rate", "gen_torque")
NMPC_CONNECTIONS = [
    "wind.wind_speed -> plant.wind_speed", "wind.wind_speed -> ctrl.wind_speed",
    *[f"plant.{s} -> ctrl.{s}" for s in STATES],
    *[f"plant.der_{s} -> ctrl.der_{s}" for s in STATES],
    "ctrl.pitch_command -> plant.pitch_command",
    "ctrl.gen_torque_command -> plant.gen_torque_command",
]


def scenario(controller: str, mean_speed: float, seed: int, stop: float, params=None) -> dict:
    """The turbulence scenario (without its [sweep]) with ``controller`` and the given wind."""
    sc = tomllib.loads(SCENARIO.read_text())
    sc.pop("sweep", None)
    sc["simulation"]["stop_time"] = stop
    sc["components"]["wind"]["parameters"].update(mean_speed=mean_speed, seed=seed,
                                                 duration=max(stop, 300.0))
    sc["components"]["ctrl"] = {"controller": controller, "step": 0.05,
                                "parameters": dict(params or {})}
    if controller == "nmpc_turbine":
        sc["connections"] = list(NMPC_CONNECTIONS)
    sc.setdefault("output", {})["plots"] = False
    return sc


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mean-speed", type=float, default=18.0)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--stop", type=float, default=300.0)
    ap.add_argument("--static", action="store_true", help="also run the non-adaptive NMPC")
    ap.add_argument("--sweep", action="store_true", help="time the full Fig. 3 sweep (long)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", default=None, help="results directory (default: a temporary one)")
    args = ap.parse_args(argv)
    from cosim.run.scenario_runner import run_scenario

    out = Path(args.out or tempfile.mkdtemp(prefix="wind_speed_"))
    exact = {"information": "plant_states"}   # the NMPC on the plant's states (as README's table)
    runs = [("pi", "turbine_pi", {}),
            ("nmpc_adaptive", "nmpc_turbine", {"adaptive": True, **exact})]
    if args.static:
        runs.append(("nmpc", "nmpc_turbine", {"adaptive": False, **exact}))
    print(f"NREL 5-MW, {args.stop:g} s category-A turbulence at {args.mean_speed:g} m/s "
          f"(seed {args.seed}), communication step 0.05 s; results in {out}")
    print(f"{'controller':<15} {'RTF':>7} {'wall s':>8} {'std(W/W*-1)':>12} "
          f"{'solve med ms':>13} {'solve p95 ms':>13} {'failures':>9}")
    for label, ctrl, params in runs:
        sc = scenario(ctrl, args.mean_speed, args.seed, args.stop, params)
        res = run_scenario(sc, out / label, base_dir=SCENARIO.parent)
        if not res.ok:
            print(f"{label:<15} failed: {res.error}")
            continue
        m = res.metrics
        c = m.get("ctrl", {})
        med, p95 = c.get("solve_time_median_ms"), c.get("solve_time_p95_ms")
        fmt = (lambda v: f"{v:13.2f}" if isinstance(v, float) else f"{'-':>13}")
        print(f"{label:<15} {m['real_time_factor']:7.3f} {m['wall_time_s']:8.1f} "
              f"{m['rotor_speed_std']:12.4f} {fmt(med)} {fmt(p95)} "
              f"{c.get('solver_failures', '-'):>9}")
    if args.sweep:
        cmd = [sys.executable, "-m", "cosim.commands.cli", "sweep", str(SCENARIO), "--out",
               str(out / "sweep"), "--workers", str(args.workers)]
        t0 = time.perf_counter()
        rc = subprocess.call(cmd)
        print(f"Fig. 3 sweep ({SCENARIO.name}): exit {rc}, wall time "
              f"{time.perf_counter() - t0:.0f} s on {args.workers} workers; "
              f"table {out / 'sweep' / 'sweep.csv'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
