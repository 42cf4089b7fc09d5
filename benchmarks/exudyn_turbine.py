"""Benchmark of the exudyn NREL 5-MW plant (nrel5mw_exudyn) against the nrel5mw plant FMU.

1. Steady operation at 8, 11.4, 15 and 20 m/s: both FMUs with the same fixed inputs (the nrel5mw
   operating point, ``cosim.models.turbine.operating``), means over the last 4 s of 10 s.
2. Real-time factor (wall / simulated time) of both FMUs in the same process, 0.05 s steps.
3. Natural frequencies of the parked, generator-locked turbine against Jonkman et al. 2009
   Table 9-1: exudyn's eigen-analysis (``cosim.models.turbine.flexible_modes``) and the
   time-domain pluck test (``cosim.models.turbine.flexible_pluck``, 40 s per pluck).
Run: ``python benchmarks/exudyn_turbine.py [--no-pluck]``; the last line is one JSON object.
"""
from __future__ import annotations

import json
import sys
import time

from cosim.fmus.exudyn_turbine import build, steady_run
from cosim.fmus.turbine import build_nrel5mw
from cosim.models.turbine.flexible_modes import parked_frequencies, published_frequencies
from cosim.models.turbine.flexible_pluck import pluck_frequencies

WINDS = (8.0, 11.4, 15.0, 20.0)
T_END = 10.0


def main(pluck: bool = True) -> dict:
    out = {"steady": {}, "rtf": {}, "frequencies_hz": {}, "pluck_hz": {}}
    wall = {"nrel5mw": 0.0, "nrel5mw_exudyn": 0.0}
    for wind in WINDS:
        row = {}
        for name, fn in (("nrel5mw", build_nrel5mw), ("nrel5mw_exudyn", build)):
            fn()                                      # build outside the timing
            t0 = time.perf_counter()
            mean, _ = steady_run(fn, wind, t_end=T_END)
            wall[name] += time.perf_counter() - t0
            row[name] = {k: round(v, 4) for k, v in mean.items()}
        flex, rigid = row["nrel5mw_exudyn"], row["nrel5mw"]
        row["rel_diff"] = {k: round(flex[k] / rigid[k] - 1, 4)
                           for k in ("rotor_speed", "aero_power", "thrust")}
        out["steady"][str(wind)] = row
        print(f"{wind:5.1f} m/s  rel. diff exudyn vs nrel5mw: {row['rel_diff']}")
    sim = T_END * len(WINDS)
    out["rtf"] = {k: round(v / sim, 3) for k, v in wall.items()}
    print(f"real-time factor (wall/simulated, incl. initialisation): {out['rtf']}")
    f = parked_frequencies()
    for mode, ref in published_frequencies().items():
        out["frequencies_hz"][mode] = {"exudyn": round(float(f[mode]), 4), "table_9_1": ref,
                                      "rel_diff": round(float(f[mode]) / ref - 1, 4)}
        print(f"{mode:18s} {f[mode]:.4f} Hz  Table 9-1 {ref:.4f} Hz")
    if pluck:
        for name, r in pluck_frequencies(duration=40.0).items():
            out["pluck_hz"][name] = {k: (round(v, 4) if isinstance(v, float) else v)
                                     for k, v in r.items()}
            print(f"pluck {name:11s} {r['hz']:.4f} Hz  Table 9-1 {r['mode']} {r['table_9_1']:.4f}"
                  f" Hz ({r['rel_diff']:+.1%})")
    return out


if __name__ == "__main__":
    print(json.dumps(main(pluck="--no-pluck" not in sys.argv[1:])))
