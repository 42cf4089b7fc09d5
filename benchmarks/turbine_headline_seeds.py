"""The headline turbine scenarios under equal information, per seed: the baseline PI, ROSCO, the
NMPC with learning off and the NMPC with learning on, each exactly as the scenario's sweep entry
(scenarios/wind_turbulence.toml, labels pi / rosco / nmpc; ``nmpc_off`` is the nmpc entry with
``adaptive = false``), on seeds and speeds outside the regression suite (issue 24, item 6).

    python benchmarks/turbine_headline_seeds.py --speed 18 --seeds 101 102 ... [--stop 300]
        [--kinds pi rosco nmpc_off nmpc] [--ecg] [--nmpc-set KEY=VALUE ...] --out FILE.jsonl
    python benchmarks/turbine_headline_seeds.py --table FILE.jsonl ...

Every run: the scenario with ``simulation.stop_time`` and the wind's ``duration`` = --stop, the
wind's ``mean_speed`` and ``seed`` and the sensors' ``seed`` = the seed (each seed its own
turbulence and its own sensor noise, the same for the four controllers).  Figures after 30 s
(the scenario's metrics): rotor_speed_std = std(Omega/Omega* - 1), rotor_speed_overshoot, and the
NMPC's solver failures and gate gain.  ``--ecg``: scenarios/wind_ecg.toml instead (80 s unless
--stop; the gust's seed is the sensors' only).  ``--nmpc-set`` adds NMPC parameters (TOML values)
to both NMPC kinds (exploration; the claim is the scenario's own entry).  One JSON line per run
is appended to --out as soon as it ends (a cut-off campaign keeps its runs).

``--table`` (``--figure rotor_speed_overshoot`` for the ECG): per (case, seed) the four figures and the ratios NMPC / PI, NMPC / ROSCO and
learning on / off, the worst of each, and whether the issue's criteria hold (<= 0.6 x PI,
<= 0.9 x ROSCO, on / off <= 1.0 on every seed).
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
KINDS = ("pi", "rosco", "nmpc_off", "nmpc")
#: the issue's criteria: NMPC / PI, NMPC / ROSCO, learning on / off (all at most)
CRITERIA = {"nmpc/pi": 0.6, "nmpc/rosco": 0.9, "on/off": 1.0}
#: a ratio within this of its bound counts as at the bound (on == off to rounding: a shut gate
#: scales the network's output layer by 0 and the two loops part by ~1e-11 relative)
ROUNDING = 1e-9


def entry_set(scenario: str, kind: str, nmpc_set: dict) -> dict:
    """The ``--set`` of ``scenario``'s sweep entry for ``kind`` (nmpc_off: nmpc, adaptive off)."""
    sc = tomllib.loads((ROOT / "scenarios" / scenario).read_text())
    label = "nmpc" if kind.startswith("nmpc") else kind
    entry = next(c for c in sc["sweep"]["controller"] if c["label"] == label)
    s = dict(entry["set"])
    if kind.startswith("nmpc"):
        params = {**s["components.ctrl.parameters"], **nmpc_set}
        s["components.ctrl.parameters"] = {**params, "adaptive": kind == "nmpc"}
    return s


def case_set(ecg: bool, speed: float, seed: int, stop: float) -> dict:
    """Length, speed and seeds of one case."""
    s = {"simulation.stop_time": stop, "components.sens.parameters.seed": seed}
    if not ecg:
        s.update({"components.wind.parameters.duration": stop,
                  "components.wind.parameters.mean_speed": speed,
                  "components.wind.parameters.seed": seed})
    return s


def run_one(scenario: str, s: dict) -> dict:
    """One run's figures (SystemExit when it did not complete)."""
    import cosim

    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="turbine-headline-") as out:
        m = cosim.run(str(ROOT / "scenarios" / scenario), out, set=s, plots=False,
                      force=True).metrics
    if m.get("interrupted") or not m.get("completed", False):
        raise SystemExit(f"{scenario}: the run did not complete ({m.get('error')})")
    c = m.get("ctrl", {})
    r = {k: m[k] for k in ("rotor_speed_std", "rotor_speed_overshoot") if k in m}
    r.update({k: c[k] for k in ("solver_failures", "gate_gain_mean", "gate_open_fraction",
                                "prediction_error_last", "prediction_error_untrained_last")
              if k in c})
    r.update(wall_s=round(time.perf_counter() - t0, 1), rtf=m.get("real_time_factor"))
    return r


def toml_keys(items: list[str]) -> dict:
    """['key=value', ...] with TOML values -> dict (SystemExit on a pair without '=')."""
    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep:
            raise SystemExit(f"error: --nmpc-set expects KEY=VALUE, got '{item}'")
        out[key.strip()] = tomllib.loads(f"v = {value}")["v"]
    return out


def markdown(runs: dict, gate: dict) -> None:
    """The per-seed rows as a Markdown table (docs/results/turbine-headline.md)."""
    print("| case | seed | PI | ROSCO | NMPC learning off | NMPC learning on | NMPC / PI | "
          "NMPC / ROSCO | on / off | gate open |\n|---|---|---|---|---|---|---|---|---|---|")
    for (case, seed), v in sorted(runs.items()):
        if all(k in v for k in KINDS):
            print(f"| {case} | {seed} | " + " | ".join(f"{v[k]:.5f}" for k in KINDS)
                  + f" | {v['nmpc'] / v['pi']:.3f} | {v['nmpc'] / v['rosco']:.3f} | "
                  f"{v['nmpc'] / v['nmpc_off']:.4f} | {gate[(case, seed)][0]:.2f} |")


def table(files: list[str], figure: str = "rotor_speed_std", md: bool = False) -> int:
    """Per case and seed: ``figure``, its ratios, the worst ratios and the criteria; one JSON
    line last."""
    runs: dict = {}
    gate: dict = {}
    for f in files:
        for line in Path(f).read_text().splitlines():
            r = json.loads(line)
            if "nmpc_set" in r and r["nmpc_set"]:
                continue                       # exploration runs: not the scenario's entry
            runs.setdefault((r["case"], r["seed"]), {})[r["kind"]] = r[figure]
            if r["kind"] == "nmpc":
                gate[(r["case"], r["seed"])] = (r.get("gate_open_fraction", float("nan")),
                                                r.get("solver_failures", 0))
    if md:
        markdown(runs, gate)
        return 0
    print(f"{'case':8s} {'seed':>4s} " + " ".join(f"{k:>9s}" for k in KINDS)
          + " " + " ".join(f"{k:>10s}" for k in CRITERIA) + "  gate_open fails")
    worst: dict = {}
    for (case, seed), v in sorted(runs.items()):
        if not all(k in v for k in KINDS):
            continue
        ratios = {"nmpc/pi": v["nmpc"] / v["pi"], "nmpc/rosco": v["nmpc"] / v["rosco"],
                  "on/off": v["nmpc"] / v["nmpc_off"]}
        for k, x in ratios.items():
            worst.setdefault(case, {}).setdefault(k, []).append(x)
        g, fails = gate[(case, seed)]
        print(f"{case:8s} {seed:4d} " + " ".join(f"{v[k]:9.5f}" for k in KINDS) + " "
              + " ".join(f"{x:10.4f}" for x in ratios.values()) + f"  {g:9.3f} {fails:5d}")
    result = {}
    for case, w in worst.items():
        result[case] = {k: {"max": max(x), "n": len(x), "holds": max(x) <= CRITERIA[k] + ROUNDING}
                        for k, x in w.items()}
        print(f"{case}: worst " + ", ".join(
            f"{k} {r['max']:.4f} ({'holds' if r['holds'] else 'FAILS'}, {r['n']} seeds)"
            for k, r in result[case].items()))
    print(json.dumps(result))
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--speed", type=float, default=18.0)
    ap.add_argument("--seeds", type=int, nargs="*", default=[101])
    ap.add_argument("--stop", type=float, default=None, help="s (default 300; ECG 80)")
    ap.add_argument("--kinds", nargs="+", default=list(KINDS), choices=KINDS)
    ap.add_argument("--ecg", action="store_true", help="scenarios/wind_ecg.toml")
    ap.add_argument("--nmpc-set", nargs="*", default=[], metavar="KEY=VALUE")
    ap.add_argument("--out", help="JSON lines appended here")
    ap.add_argument("--table", nargs="+", metavar="FILE", help="tabulate earlier runs")
    ap.add_argument("--figure", default="rotor_speed_std", help="--table: the figure compared "
                    "(rotor_speed_std or rotor_speed_overshoot)")
    ap.add_argument("--markdown", action="store_true", help="--table: the rows as Markdown")
    a = ap.parse_args(argv)
    if a.table:
        return table(a.table, a.figure, a.markdown)
    scenario = "wind_ecg.toml" if a.ecg else "wind_turbulence.toml"
    stop = a.stop or (80.0 if a.ecg else 300.0)
    case = "ecg" if a.ecg else f"{a.speed:g}ms"
    extra = toml_keys(a.nmpc_set)
    for seed in a.seeds:
        for kind in a.kinds:
            s = {**entry_set(scenario, kind, extra), **case_set(a.ecg, a.speed, seed, stop)}
            r = {"case": case, "seed": seed, "kind": kind, "stop_s": stop, "nmpc_set": extra,
                 "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
                 "load_1min": os.getloadavg()[0], **run_one(scenario, s)}
            print(json.dumps(r), flush=True)
            if a.out:
                with open(a.out, "a") as fh:
                    fh.write(json.dumps(r) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
