"""The DEFAULT adaptive turbine NMPC on exact states (``adaptive = true, information =
"plant_states"``, nothing else set: the ``nmpc`` entry of scenarios/wind_turbulence.toml and
wind_ecg.toml until they moved to equal information, now benchmarks/turbine_plant_states_entry.py;
the PI path is the scenario's own, since session 11 on turbine_sensors) against a CONVERGED IPOPT of the same NLP, in the same run.

    python benchmarks/turbine_default_seeds.py [--stop 300] [--speed 18] [--seeds 1 2 ...]
                                               [--paths default reference] [--ecg]
                                               [--ctrl NAME=JSON ...] [--out FILE.json]
    python benchmarks/turbine_default_seeds.py --merge a.json b.json ... [--margin 2]

Paths: ``default`` (the controller's own settings, {}), ``reference`` (IPOPT tol 1e-10, no
acceptable-point stop, max_iter 200: every sample solved to its optimum,
benchmarks/turbine_nmpc_rtf.py's ``REFERENCE``, compiled and warm-started from the shifted
multipliers; ``reference_plain``: the same without either), ``ipopt`` (the default before
session 10: the controller's IPOPT, tol 1e-6), ``pi`` (the scenario's baseline PI: the
real-time factor's floor, the plant and the master), and any ``--ctrl NAME=JSON`` (controller
parameters added to the entry's).  Per run: the real-time factor as metrics.json reports it
(stepping time / simulated time), the set-up time, solves / failures / rescues (rti: guarded
samples, rejected steps), and the closed-loop figures from 30 s: rotor_speed_std,
rotor_speed_overshoot, pitch activity ``pitch_rate_rms_deg_s`` (RMS of the plant's pitch rate,
deg/s), ``power_mean_w`` and ``power_std_w``.  ``--ecg``: the same paths on the ECG entry (80 s),
reported as a run-away check (the rotor speed's maximum).

Over seeds (``--merge`` of the JSON files of runs in separate processes): per path and figure
the per-seed % differences to the reference, and the paired equivalence test (TOST, alpha 0.05,
``--margin`` %) of turbine_nmpc_rtf.paired_equivalence.  Last line printed: one JSON object.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
from turbine_nmpc_rtf import REFERENCE, paired_equivalence  # noqa: E402
from turbine_plant_states_entry import plant_states_set  # noqa: E402

#: closed-loop figures compared with the reference (all from 30 s)
FIGURES = ("rotor_speed_std", "rotor_speed_overshoot", "pitch_rate_rms_deg_s", "power_mean_w",
           "power_std_w")
#: the pitch-activity metric added to the scenario's
PITCH_RMS = {"kind": "rms", "signal": "plant.pitch_rate", "scale": 57.29578, "start": 30.0}
#: the converged reference: IPOPT to tol 1e-10 at every sample, its functions compiled and
#: warm-started from the shifted multipliers (turbine_nmpc_rtf's ipopt_converged_jit_pd: within
#: 0.1 % (std) / 0.35 % (overshoot) of the plain converged IPOPT on 12 seeds,
#: benchmarks/records/turbine_nmpc_seeds_train_lowpass), 2.3 x faster than it
PATHS = {"default": {}, "reference": {**REFERENCE, "jit": True, "warm_start": "primal-dual"},
         "reference_plain": REFERENCE, "ipopt": {"solver": "ipopt"}, "pi": None}


def entry_set(scenario: str, ctrl: dict, **extra) -> dict:
    """The ``--set`` of ``scenario``'s ``nmpc`` sweep entry with ``ctrl`` added to the controller
    parameters and the ``extra`` keys (dots in the names written as ``__``)."""
    s = {"metrics.pitch_rate_rms_deg_s": PITCH_RMS}
    if ctrl is not None:                # None: the scenario's own controller, the baseline PI
        s.update(plant_states_set())    # the exact-state entry (the scenarios' until session 11)
        s["components.ctrl.parameters"] = {**s["components.ctrl.parameters"], **ctrl}
    s.update({k.replace("__", "."): v for k, v in extra.items()})
    return s


def run(scenario: str, s: dict) -> dict:
    """One run: its timing, solver counts (0 for the PI) and closed-loop figures."""
    import cosim

    load = os.getloadavg()[0]
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="turbine-default-") as out:   # one per process
        m = cosim.run(str(ROOT / "scenarios" / scenario), out, set=s, plots=False,
                      force=True).metrics
    if m.get("interrupted") or not m.get("completed", False):
        raise SystemExit(f"{scenario}: the run did not complete ({m.get('error')}); "
                         "nothing recorded for it")
    c = m.get("ctrl", {})
    out = {"load_1min": load, "wall_s": time.perf_counter() - t0,
           "rtf": m["real_time_factor"], "setup_s": m["setup_time_s"],
           "n_solves": c.get("n_solves", 0), "failures": c.get("solver_failures", 0),
           "rescues": c.get("solver_rescues", 0), "solve_median_ms": c.get("solve_time_median_ms"),
           **{k: c[k] for k in ("rti_guarded", "rti_rejected") if k in c}}
    out.update({k: m[k] for k in FIGURES if k in m})
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stop", type=float, default=300.0)
    ap.add_argument("--speed", type=float, default=18.0)
    ap.add_argument("--seeds", type=int, nargs="*", default=[1])
    ap.add_argument("--paths", nargs="+", default=["default", "reference"])
    ap.add_argument("--ctrl", action="append", default=[], metavar="NAME=JSON")
    ap.add_argument("--ecg", action="store_true", help="also the ECG entry (run-away check)")
    ap.add_argument("--out", help="write the JSON object here too")
    ap.add_argument("--merge", nargs="+", help="JSON files of earlier runs: statistics only")
    ap.add_argument("--margin", type=float, default=2.0)
    ap.add_argument("--repeat", type=int, default=1, help="run the paths of a seed this many "
                    "times, interleaved (timing; the last repetition's figures are kept)")
    a = ap.parse_args(argv)
    if a.merge:
        return merge(a.merge, a.margin)
    paths = {p: PATHS[p] for p in a.paths}
    paths.update({k: json.loads(v) for k, v in (c.split("=", 1) for c in a.ctrl)})
    out = {"machine": f"{platform.machine()}, {os.cpu_count()} cores", "date": time.strftime(
        "%Y-%m-%d %H:%M UTC", time.gmtime()), "stop_s": a.stop, "speed": a.speed,
        "paths": paths, "seeds": {}, "ecg": {}}
    out["rtf"] = {}
    for seed, name in ((sd, n) for sd in a.seeds for _ in range(a.repeat) for n in paths):
        ctrl = paths[name]
        s = entry_set("wind_turbulence.toml", ctrl, simulation__stop_time=a.stop,
                      **{"components.wind.parameters.mean_speed": a.speed,
                         "components.wind.parameters.seed": seed})
        r = out["seeds"].setdefault(str(seed), {})[name] = run("wind_turbulence.toml", s)
        out["rtf"].setdefault(name, []).append(r["rtf"])
        print(f"seed {seed} {name:12s} " + line(r), flush=True)
        if a.out:                  # after every run: a cut-off run keeps its seeds
            Path(a.out).write_text(json.dumps(out) + "\n")
    if a.ecg:
        for name, ctrl in paths.items():
            r = out["ecg"][name] = run("wind_ecg.toml", entry_set("wind_ecg.toml", ctrl))
            print(f"ecg {name:12s} " + line(r), flush=True)
    text = json.dumps(out)
    if a.out:
        Path(a.out).write_text(text + "\n")
    print(text)
    return 0


def line(r: dict) -> str:
    """One run's figures on one line."""
    return (f"RTF {r['rtf']:.4f} setup {r['setup_s']:.2f} s load {r['load_1min']:.1f} "
            f"fails {r['failures']} rescues {r['rescues']} guarded {r.get('rti_guarded', '-')} "
            + " ".join(f"{k} {r[k]:.6g}" for k in FIGURES if k in r))


def merge(files: list[str], margin: float) -> int:
    """Per-seed differences to the reference and the paired equivalence test, per path."""
    seeds: dict = {}
    for f in files:
        for k, paths in json.loads(Path(f).read_text().strip().splitlines()[-1])["seeds"].items():
            seeds.setdefault(k, {}).update(paths)   # paths of one seed run in several files
    names = sorted({p for s in seeds.values() for p in s} - {"reference"})
    keys = sorted((k for k in seeds if "reference" in seeds[k] and len(seeds[k]) > 1), key=int)
    result: dict = {"seeds": [int(k) for k in keys], "paths": {}}
    print(f"over seeds {result['seeds']}: % difference to the converged reference")
    for p in names:
        have = [k for k in keys if p in seeds[k] and "reference" in seeds[k]]
        res = result["paths"][p] = {"rtf_mean": float(np.mean([seeds[k][p]["rtf"] for k in have])),
                                    "rtf_reference_mean": float(np.mean(
                                        [seeds[k]["reference"]["rtf"] for k in have])),
                                    "failures": int(sum(seeds[k][p]["failures"] for k in have))}
        for fig in FIGURES:
            d = [100.0 * (seeds[k][p][fig] - seeds[k]["reference"][fig])
                 / seeds[k]["reference"][fig] for k in have]
            t = res[fig] = {"d_pct": d, **paired_equivalence(d, margin)}
            print(f"  {p:12s} {fig:22s} " + " ".join(f"{x:+5.2f}" for x in d)
                  + f" | mean {t['mean']:+.2f} CI [{t.get('ci_low', np.nan):+.2f}, "
                  f"{t.get('ci_high', np.nan):+.2f}] {t['verdict']}")
        print(f"  {p:12s} RTF {res['rtf_mean']:.4f} (reference {res['rtf_reference_mean']:.4f}), "
              f"failures {res['failures']}")
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
