"""The Fig. 3 sweep's exact-state adaptive NMPC (information = "plant_states",
benchmarks/turbine_plant_states_entry.py: scenarios/wind_turbulence.toml's ``nmpc`` entry until
it moved to equal information) run alone at chosen mean
winds and seeds, with extra controller parameters -- e.g. the same runs with and without
``train_lowpass``, without running the whole 60-run sweep.

    python benchmarks/fig3_nmpc_entry.py [--speeds 13 18 22] [--seeds 1] [--ctrl JSON ...]

Each ``--ctrl`` (default one: ``{}``, the sweep's own entry) is a variant: its parameters are
added to the entry's ``components.ctrl.parameters``.  Per run one line (rotor_speed_std and
rotor_speed_overshoot from 30 s, the scenario's metrics; solver failures; process CPU s) and,
last, one JSON object with every run.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
from turbine_plant_states_entry import plant_states_set  # noqa: E402

SCENARIO = ROOT / "scenarios/wind_turbulence.toml"


def entry_set(speed: float, seed: int, ctrl: dict) -> dict:
    """The ``--set`` of the sweep's nmpc entry at ``speed`` (m/s) and ``seed``, with ``ctrl``
    added to the controller parameters."""
    s = plant_states_set()
    s["components.wind.parameters.mean_speed"] = float(speed)
    s["components.wind.parameters.seed"] = int(seed)
    s["components.ctrl.parameters"] = {**s["components.ctrl.parameters"], **ctrl}
    return s


def main(argv=None) -> int:
    import cosim

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--speeds", type=float, nargs="+", default=[13.0, 18.0, 22.0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[1])
    ap.add_argument("--ctrl", action="append", type=json.loads, metavar="JSON",
                    help="a variant's extra controller parameters (repeatable; default {})")
    a = ap.parse_args(argv)
    runs = []
    for ctrl in a.ctrl or [{}]:
        for v in a.speeds:
            for seed in a.seeds:
                c0 = time.process_time()
                m = cosim.run(str(SCENARIO), set=entry_set(v, seed, ctrl), plots=False, force=True).metrics
                r = {"ctrl": ctrl, "mean_speed": v, "seed": seed,
                     "rotor_speed_std": m["rotor_speed_std"],
                     "rotor_speed_overshoot": m["rotor_speed_overshoot"],
                     "solver_failures": m["ctrl"]["solver_failures"],
                     "cpu_s": time.process_time() - c0}
                print(f"{json.dumps(ctrl)} V {v:g} seed {seed}: std {r['rotor_speed_std']:.5f}, "
                      f"overshoot {r['rotor_speed_overshoot']:.4f}, failures "
                      f"{r['solver_failures']}, CPU {r['cpu_s']:.1f} s", flush=True)
                runs.append(r)
    print(json.dumps({"runs": runs}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
