"""Real-time factor of the adaptive turbine NMPC: fast solver paths against a CONVERGED IPOPT
reference, all in the same run on the same machine.

    python benchmarks/turbine_nmpc_rtf.py [--stop 60] [--fast NAME=JSON ...] [--no-ecg]
                                          [--no-turbulence] [--no-spread]
    python benchmarks/turbine_nmpc_rtf.py --stop 300        # the full 300 s turbulent run
    python benchmarks/turbine_nmpc_rtf.py --ctrl '{"adaptive": false}'   # learning off
    python benchmarks/turbine_nmpc_rtf.py --stop 300 --no-ecg --no-spread --seeds 1 2 3 ...
    python benchmarks/turbine_nmpc_rtf.py --merge run1.json run2.json ...  # statistics only

Reference ``ipopt_converged``: IPOPT with tol 1e-10, no acceptable-point stop
(acceptable_iter = 0), max_iter 200 -- every sample's NLP solved to its optimum, so that the
closed loop depends on the NLP only, not on where a solver happens to stop.  Spread check
``ipopt_converged_1e-9`` (off with ``--no-spread``): the same at tol 1e-9 -- how far two
converged solutions of the same closed loop lie apart (the statistic's own reproducibility).

Paths (controller parameters added to the scenario's; default all of them):
- ``ipopt``: the controller's default IPOPT (tol 1e-6, acceptable_tol 1e-4 after 2 iterations,
  max_iter 30), the earlier reference;
- ``ipopt_jit_pd``: ``{"solver": "ipopt", "jit": true, "warm_start": "primal-dual"}`` -- the same
  NLP and solver options, its functions compiled (cosim.controllers.mpc.rti, cache warmed
  before the timed runs) and IPOPT warm-started from the shifted multipliers too;
- ``rti``: ``{"solver": "rti"}`` -- one Gauss-Newton QP step per sample (real-time iterations),
  accepted when it removes half of the shifted guess's constraint residual, else up to 2 further
  steps (``rti_rejected`` / ``rti_extra_iterations``), IPOPT rescue when the QP fails or the step
  is still not accepted (``solver_options.rti.accept = false``: no test);
- ``rti_jit``: the same, its linearisation compiled;
- ``rti_condensed``: the same step by condensing (the states eliminated through the dynamics
  rows, a dense 40-variable QP solved by daqp; cosim.controllers.mpc.rti);
- ``rti_kkt``: rti_condensed with the KKT acceptance test (``accept_kkt = 1e-6``: the scaled KKT
  residual of the NLP at the iterate, IPOPT's optimality error, at most the tolerance of the
  controller's default IPOPT and of ``fatrop_jit``) and up to 6 further Newton-SQP steps with
  the Lagrangian's exact Hessian (``accept_hessian = "exact"``), then the IPOPT rescue
  (``rti_kkt_median`` / ``rti_kkt_p95``: the residual after the first step; ``rti_indefinite``:
  further steps taken as Gauss-Newton steps because the reduced Hessian was indefinite);
- ``ipopt_converged_jit_pd``: the reference's IPOPT options with ``jit = true, warm_start =
  "primal-dual"`` -- the same converged solve, compiled functions and shifted multipliers;
- ``fatrop_converged`` / ``fatrop_converged_jit``: ``solver = "fatrop"`` (the same NLP in
  explicit-stage form, cosim.controllers.mpc.stage_problem) at the reference's tol 1e-10 and
  max_iter 200, without / with compiled functions; ``fatrop_jit``: the same at tol 1e-6.
(An exact-Hessian SQP iterated to convergence from the shifted solution, qrqp QPs, was measured
and dropped: from the shifted multipliers qrqp hit its 1000-iteration limit on most samples;
cold QPs with an l1-merit line search still handed 88 of 150 solves to the IPOPT rescue in the
first 30 s, median 686 ms at load 8.7, against the converged IPOPT's 189 ms at load 7.0 --
commit 69b11e6.)

Runs (controller ``nmpc_turbine``, ``adaptive = true``, information = "measured" through
``turbine_sensors``, as the regression case ``wind_turbulence_nmpc``):
- turbulence: scenarios/wind_turbulence.toml, 18 m/s category-A turbulence, seed 1, ``--stop`` s;
  rotor_speed_std / overshoot from 30 s (the scenario's metrics), and the same two over the
  first 60 s after the start-up (30-90 s: a shorter statistic);
- ECG: scenarios/wind_equal_information.toml (the paper's extreme coherent gust from 20 s, 60 s);
  rotor_speed_overshoot over the whole run.
Per run: wall and process CPU time of the run (s), the runner's real-time factor (wall time
including the controllers' set-up / simulated time), the loop-only factor (set-up excluded), the NMPC's median / p95 solve time, failed solves
(the window flown by the fallback), the solves handed to a rescue solver, and the largest
|rotor speed - reference run's| (rad/s) over the turbulent run.  The machine is shared: the
1-minute load average is printed before each run, and the ratios to the reference in the same
run are the figures to compare.  Last line: one JSON object.

Over turbulence seeds (``--seeds``; or ``--merge`` of the JSON lines of earlier runs, e.g. disjoint
seed sets run in two processes): per path and figure (std, overshoot) the per-seed % differences
d_i to the reference of the same seed, their mean, sample sd, standard error, 90 % CI and a paired
equivalence test (TOST, two one-sided t tests at alpha 0.05, margin ``--margin`` = +-2 %):
"equivalent" when the 90 % CI lies inside the margin, "different" when it lies wholly outside,
"inconclusive" otherwise; beside it the smallest margin the data support (max |CI end|) and the
two-sided t test of a zero mean (``paired_equivalence``; the criterion was declared before the
runs, README's Speed table says where).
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

import numpy as np
from scipy import stats

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
import cosim  # noqa: E402

#: IPOPT run to its optimum at every sample: tight tolerance, no acceptable-point stop
CONVERGED_IPOPT = {"tol": 1e-10, "acceptable_iter": 0, "mu_init": 1e-3}
REFERENCE = {"solver": "ipopt", "max_iter": 200,
             "solver_options": {"ipopt": CONVERGED_IPOPT}}
SPREAD = {"solver": "ipopt", "max_iter": 200,
          "solver_options": {"ipopt": {**CONVERGED_IPOPT, "tol": 1e-9}}}
FAST = {"ipopt": {"solver": "ipopt"},
        "ipopt_jit_pd": {"solver": "ipopt", "jit": True, "warm_start": "primal-dual"},
        "rti": {"solver": "rti"},
        "rti_jit": {"solver": "rti", "jit": True},
        "rti_condensed": {"solver": "rti", "jit": True,
                          "solver_options": {"rti": {"condense": True, "qpsol": "daqp"}}},
        "rti_kkt": {"solver": "rti", "jit": True,
                    "solver_options": {"rti": {"condense": True, "qpsol": "daqp",
                                               "accept_kkt": 1e-6, "accept_hessian": "exact",
                                               "accept_steps": 6}}},
        "ipopt_converged_jit_pd": {**REFERENCE, "jit": True, "warm_start": "primal-dual"}}
#: the explicit-stage form solved by fatrop to the reference's tolerance (cosim.controllers.mpc.stage_problem)
FATROP = {"solver": "fatrop", "max_iter": 200, "solver_options": {"fatrop": {"tol": 1e-10}}}
#: ... and at tol 1e-6 (no acceptable-point stop: fatrop reports that as a failure)
FAST.update(fatrop_converged=FATROP, fatrop_converged_jit={**FATROP, "jit": True},
            fatrop_jit={**FATROP, "jit": True, "solver_options": {"fatrop": {"tol": 1e-6}}})
#: |rotor speed difference| (rad/s) whose first crossing is reported as a divergence time
DIVERGENCE = (1e-6, 1e-3)
#: window of the shorter statistic (s): the first 60 s after the scenario's 30 s start
SHORT = (30.0, 90.0)


def warm_jit_cache(params: dict) -> None:
    """Build the controller once so that its compiled NLP is in the cache before timing."""
    if params.get("jit"):
        from cosim.controllers.turbine.nmpc import TurbineNMPC
        TurbineNMPC("ctrl", **{"adaptive": True, **params}).setup(0.0)


def turbulence_case(stop: float, seed: int | None = None) -> dict:
    """The ``--set`` of the regression case wind_turbulence_nmpc, run for ``stop`` s (with the
    turbulence seed ``seed``; None: the scenario's, 1)."""
    suite = tomllib.loads((ROOT / "scenarios/regression/suite.toml").read_text())
    case = next(c for c in suite["case"] if c["name"] == "wind_turbulence_nmpc")
    s = dict(case["set"])
    s["simulation.stop_time"] = float(stop)
    s["simulation.component_timing"] = True  # ctrl_wall_s
    s["components.wind.parameters.duration"] = float(stop)
    if seed is not None:
        s["components.wind.parameters.seed"] = int(seed)
    return s


#: Omega* = 12.1 rpm (Jonkman et al. 2009, table 1-1), the scenarios' metric reference
RATED_SPEED = 1.2671090


def run(scenario: str, base_set: dict, ctrl: dict) -> dict:
    """One run with the controller parameters ``ctrl`` added; its figures (and, under
    ``"_speed"``, its time and rotor-speed series, dropped from the JSON)."""
    s = dict(base_set)
    params = dict(s.get("components.ctrl.parameters", {"adaptive": True}))
    params.update(ctrl)
    s["components.ctrl.parameters"] = params
    load = os.getloadavg()[0]
    t0, c0 = time.perf_counter(), time.process_time()
    r = cosim.run(str(ROOT / scenario), set=s, plots=False, force=True)
    cpu = time.process_time() - c0
    m = r.metrics
    span = m["end_time"] - m["start_time"]
    c = m["ctrl"]
    t, w = np.asarray(r.series["time"]), np.asarray(r.series["plant.rotor_speed"])
    short = (t >= SHORT[0]) & (t <= SHORT[1])
    e = w[short] / RATED_SPEED - 1.0
    return {"load_1min": load, "wall_s": time.perf_counter() - t0,
            "rtf": m["real_time_factor"], "cpu_s": cpu,
            "rtf_cpu": cpu / span,     # process CPU time (all threads) / simulated time
            "rtf_loop": (m["wall_time_s"] - m["setup_time_s"]) / span,
            "ctrl_wall_s": m["component_wall_time_s"]["ctrl"],
            "solve_median_ms": c["solve_time_median_ms"], "solve_p95_ms": c["solve_time_p95_ms"],
            "n_solves": c["n_solves"], "failures": c["solver_failures"],
            "rescues": c.get("solver_rescues", 0), "mean_iterations": c["mean_iterations"],
            "rti_rejected": c.get("rti_rejected", 0),
            "rti_extra_iterations": c.get("rti_extra_iterations", 0),
            **({"rti_kkt_median": c["rti_kkt_median"], "rti_kkt_p95": c["rti_kkt_p95"]}
               if "rti_kkt_median" in c else {}),
            **({"rti_indefinite": c["rti_indefinite"]} if "rti_indefinite" in c else {}),
            "rotor_speed_std": m["rotor_speed_std"],
            "rotor_speed_overshoot": m["rotor_speed_overshoot"],
            **({"rotor_speed_std_30_90": float(np.std(e)),
                "rotor_speed_overshoot_30_90": float(np.max(e))} if t[-1] >= SHORT[1] else {}),
            "_speed": (t, w)}


def compare(res: dict, ref: str) -> None:
    """Add ``vs_<ref>`` (ratios, % differences, max |rotor speed difference|) to every path."""
    i = res[ref]
    keys = [k for k in ("rotor_speed_std", "rotor_speed_overshoot", "rotor_speed_std_30_90",
                        "rotor_speed_overshoot_30_90") if k in i]
    for name, f in res.items():
        if name == ref:
            continue
        c = {"rtf_ratio": f["rtf"] / i["rtf"], "rtf_loop_ratio": f["rtf_loop"] / i["rtf_loop"],
             "solve_median_ratio": f["solve_median_ms"] / i["solve_median_ms"]}
        for k in keys:
            c[f"{k}_diff_pct"] = 100 * (f[k] - i[k]) / i[k]
        (tf, wf), (ti, wi) = f["_speed"], i["_speed"]
        if len(tf) == len(ti) and np.allclose(tf, ti):
            d = np.abs(wf - wi)
            c["rotor_speed_max_abs_diff"] = float(np.max(d))
            for lim in DIVERGENCE:          # when the two closed loops part (None: never)
                k = np.flatnonzero(d > lim)
                c[f"diverge_{lim:g}_s"] = float(tf[k[0]]) if k.size else None
        f[f"vs_{ref}"] = c


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stop", type=float, default=60.0, help="turbulent run length (s)")
    ap.add_argument("--fast", action="append", metavar="NAME=JSON",
                    help="a fast path: its name and controller parameters (repeatable)")
    ap.add_argument("--no-ecg", action="store_true", help="skip the ECG runs")
    ap.add_argument("--no-turbulence", action="store_true",
                    help="skip the turbulent runs (the ECG only)")
    ap.add_argument("--no-spread", action="store_true",
                    help="skip the second converged reference (tol 1e-9)")
    ap.add_argument("--ctrl", metavar="JSON", type=json.loads, default={},
                    help="controller parameters for every path, the reference too "
                    "(e.g. '{\"adaptive\": false}': the same runs with learning off)")
    ap.add_argument("--seeds", type=int, nargs="+", metavar="SEED",
                    help="turbulence seeds: one turbulent run per seed and path, and per path "
                    "the mean and spread over the seeds of its std / overshoot difference to "
                    "the reference (default: the scenario's seed 1 only)")
    ap.add_argument("--margin", type=float, default=2.0,
                    help="equivalence margin of the over-seeds TOST (%% of the reference)")
    ap.add_argument("--merge", nargs="+", metavar="JSON_FILE",
                    help="no runs: read the last JSON line of each file (earlier --seeds runs "
                    "of this benchmark), merge their turbulence_seed<N> entries and print the "
                    "over-seeds statistics")
    ap.add_argument("--save-series", metavar="PREFIX",
                    help="write every run's rotor speed to PREFIX_<case>.npz")
    a = ap.parse_args(argv)
    if a.merge:
        return merge(a.merge, a.margin)
    fast = dict(FAST) if not a.fast else {
        f.split("=", 1)[0]: json.loads(f.split("=", 1)[1]) for f in a.fast}
    paths = {"ipopt_converged": REFERENCE, **({} if a.no_spread else
                                              {"ipopt_converged_1e-9": SPREAD}), **fast}
    paths = {n: {**a.ctrl, **p} for n, p in paths.items()}
    for params in paths.values():
        warm_jit_cache(params)
    seeds = [] if a.no_turbulence else (a.seeds or [None])
    cases = [("turbulence" if s is None else f"turbulence_seed{s}",
              "scenarios/wind_turbulence.toml", turbulence_case(a.stop, s)) for s in seeds]
    if not a.no_ecg:
        cases.append(("ecg", "scenarios/wind_equal_information.toml",
                      {"simulation.component_timing": True}))     # ctrl_wall_s
    out: dict = {"machine": f"{platform.processor() or platform.machine()}, "
                 f"{os.cpu_count()} cores", "python": platform.python_version(),
                 "stop_s": a.stop, "reference": REFERENCE, "paths": paths}
    for label, scen, base in cases:
        res = {name: run(scen, base, params) for name, params in paths.items()}
        compare(res, "ipopt_converged")
        print(f"{label} ({base.get('simulation.stop_time', 'scenario')} s):")
        print(f"  {'path':21s} {'load':>5s} {'RTF':>6s} {'RTF loop':>8s} {'median ms':>9s} "
              f"{'p95 ms':>7s} {'CPU s':>6s} {'fails':>5s} {'rescues':>7s} {'speed std':>10s} {'overshoot':>10s}")
        for name, r in res.items():
            print(f"  {name:21s} {r['load_1min']:5.2f} {r['rtf']:6.3f} {r['rtf_loop']:8.3f} "
                  f"{r['solve_median_ms']:9.2f} {r['solve_p95_ms']:7.2f} {r['cpu_s']:6.1f} "
                  f"{r['failures']:5d} "
                  f"{r['rescues']:7d} {r['rotor_speed_std']:10.5f} "
                  f"{r['rotor_speed_overshoot']:10.5f}"
                  + (f"  (rti: {r['rti_rejected']} steps rejected, "
                     f"{r['rti_extra_iterations']} extra Gauss-Newton steps"
                     + (f"; KKT residual after one step: median {r['rti_kkt_median']:.2g}, "
                        f"p95 {r['rti_kkt_p95']:.2g}" if "rti_kkt_median" in r else "")
                     + (f"; {r['rti_indefinite']} indefinite Hessians (Gauss-Newton steps)"
                        if "rti_indefinite" in r else "") + ")"
                     if r["rti_rejected"] or r["rti_extra_iterations"] else ""))
        for name, r in res.items():
            c = r.get("vs_ipopt_converged")
            if c is None:
                continue
            extra = "".join(f", {k[len('rotor_speed_'):-len('_diff_pct')]} {c[k]:+.2f} %"
                            for k in ("rotor_speed_std_30_90_diff_pct",
                                      "rotor_speed_overshoot_30_90_diff_pct") if k in c)
            print(f"  {name}/ipopt_converged: RTF {c['rtf_ratio']:.3f}, loop RTF "
                  f"{c['rtf_loop_ratio']:.3f}, median solve {c['solve_median_ratio']:.3f}; std "
                  f"{c['rotor_speed_std_diff_pct']:+.3f} %, overshoot "
                  f"{c['rotor_speed_overshoot_diff_pct']:+.3f} %{extra}; max |dOmega| "
                  f"{c.get('rotor_speed_max_abs_diff', float('nan')):.2e} rad/s, beyond "
                  + ", ".join(f"{lim:g} from {c.get(f'diverge_{lim:g}_s')} s"
                              for lim in DIVERGENCE))
        out[label] = {n: {k: v for k, v in r.items() if k != "_speed"} for n, r in res.items()}
        if a.save_series:
            np.savez(f"{a.save_series}_{label}.npz", time=res[next(iter(res))]["_speed"][0],
                     **{n: r["_speed"][1] for n, r in res.items()})
    if a.seeds and seeds:
        out["over_seeds"] = over_seeds(out, [f"turbulence_seed{s}" for s in seeds], a.margin)
        print_over_seeds(out["over_seeds"], seeds, a.margin)
    print(json.dumps(out))
    return 0


def merge(files: list[str], margin: float = 2.0) -> int:
    """The over-seeds statistics of the turbulent runs in the last JSON lines of ``files``
    (a seed found twice must carry the same figures; the first is kept).  Prints the table and
    one JSON object: the per-seed runs and ``over_seeds``."""
    out: dict = {"merged_from": [str(f) for f in files]}
    for f in files:
        o = json.loads(Path(f).read_text().strip().splitlines()[-1])
        for k in ("machine", "python", "stop_s", "reference", "paths"):
            out.setdefault(k, o.get(k))
        for k, v in o.items():
            if k.startswith("turbulence_seed"):
                out.setdefault(k, v)
    seeds = sorted(int(k[len("turbulence_seed"):]) for k in out if k.startswith("turbulence_seed"))
    out["over_seeds"] = over_seeds(out, [f"turbulence_seed{s}" for s in seeds], margin)
    print_over_seeds(out["over_seeds"], seeds, margin)
    print(json.dumps(out))
    return 0


def paired_equivalence(d, margin: float = 2.0, alpha: float = 0.05) -> dict:
    """Paired equivalence test of per-seed differences ``d`` (%, shape (N,)) against +-margin.

    mean, sample sd (ddof 1), standard error sd/sqrt(N), the (1 - 2 alpha) CI mean -+
    t_{1-alpha, N-1} se, the TOST p-value max(p_low, p_high) with p_low = P(T_{N-1} > (mean +
    margin)/se) (H0: mean <= -margin) and p_high = P(T_{N-1} < (mean - margin)/se) (H0: mean >=
    margin), the verdict ("equivalent": p_tost < alpha, i.e. the CI inside (-margin, margin);
    "different": the CI wholly outside; else "inconclusive"), the smallest symmetric margin the
    CI supports (max |CI end|), and the two-sided p of mean = 0."""
    d = np.asarray(d, dtype=float)
    n = d.size
    r = {"n": int(n), "margin_pct": margin, "alpha": alpha, "mean": float(np.mean(d))}
    if n < 2:
        return {**r, "verdict": "n < 2"}
    sd = float(np.std(d, ddof=1))
    se, df = sd / np.sqrt(n), n - 1
    q = float(stats.t.ppf(1.0 - alpha, df))
    lo, hi = r["mean"] - q * se, r["mean"] + q * se
    if se > 0:
        p_low = float(stats.t.sf((r["mean"] + margin) / se, df))
        p_high = float(stats.t.cdf((r["mean"] - margin) / se, df))
        p_zero = float(2.0 * stats.t.sf(abs(r["mean"]) / se, df))
    else:                                   # all differences equal
        p_low = float(r["mean"] <= -margin)
        p_high = float(r["mean"] >= margin)
        p_zero = float(r["mean"] == 0.0)
    p_tost = max(p_low, p_high)
    verdict = ("equivalent" if p_tost < alpha else
               "different" if lo >= margin or hi <= -margin else "inconclusive")
    return {**r, "sd": sd, "se": float(se), "t_quantile": q, "ci_low": float(lo),
            "ci_high": float(hi), "p_low": p_low, "p_high": p_high, "p_tost": p_tost,
            "verdict": verdict, "smallest_margin_supported": float(max(abs(lo), abs(hi))),
            "p_mean_zero": p_zero}


def print_over_seeds(res: dict, seeds: list, margin: float) -> None:
    """The per-seed table and the paired statistics of ``over_seeds``."""
    print(f"over seeds {seeds}: difference to ipopt_converged (%) per seed")
    for name, c in res.items():
        for k in ("rotor_speed_std", "rotor_speed_overshoot"):
            print(f"  {name:23s} {k[len('rotor_speed_'):]:9s} "
                  + " ".join(f"{x:+6.1f}" for x in c[f"{k}_diff_pct"]))
    print(f"paired statistics (TOST alpha 0.05, margin +-{margin:g} %): mean, sd, se, 90 % CI, "
          "p_TOST, verdict, smallest margin supported, p(mean = 0)")
    for name, c in res.items():
        for k in ("rotor_speed_std", "rotor_speed_overshoot"):
            e = c[f"{k}_equivalence"]
            if e["n"] < 2:
                continue
            print(f"  {name:23s} {k[len('rotor_speed_'):]:9s} {e['mean']:+6.2f} {e['sd']:6.2f} "
                  f"{e['se']:5.2f} [{e['ci_low']:+6.2f}, {e['ci_high']:+6.2f}] "
                  f"p {e['p_tost']:.3f} {e['verdict']:12s} {e['smallest_margin_supported']:5.2f} "
                  f"p0 {e['p_mean_zero']:.3f}")
        print(f"  {name:23s} RTF {c['rtf_mean']:.3f} (reference {c['reference_rtf_mean']:.3f}), "
              f"CPU RTF {c['rtf_cpu_mean']:.3f} (reference {c['reference_rtf_cpu_mean']:.3f}), "
              f"failures {c['failures']}, rescues {c['rescues']}")


def over_seeds(out: dict, labels: list[str], margin: float = 2.0) -> dict:
    """Per path: the per-seed figures of the path and of the reference, the per-seed %
    differences of std / overshoot to the reference, their mean and sample sd over the seeds, the
    paired equivalence test (``paired_equivalence``, margin %), the mean RTFs and the total
    failed / rescued solves."""
    res = {}
    ref = "ipopt_converged"
    for name in out[labels[0]]:
        if name == ref:
            continue
        c = {"seeds": labels, "failures": sum(out[l][name]["failures"] for l in labels),
             "rescues": sum(out[l][name].get("rescues", 0) for l in labels),
             "rtf_mean": float(np.mean([out[l][name]["rtf"] for l in labels])),
             "reference_rtf_mean": float(np.mean([out[l][ref]["rtf"] for l in labels])),
             "rtf_cpu_mean": float(np.mean([out[l][name]["rtf_cpu"] for l in labels])),
             "reference_rtf_cpu_mean": float(np.mean([out[l][ref]["rtf_cpu"] for l in labels]))}
        for k in ("rotor_speed_std", "rotor_speed_overshoot"):
            d = [out[l][name]["vs_ipopt_converged"][f"{k}_diff_pct"] for l in labels]
            c[k] = [out[l][name][k] for l in labels]
            c[f"reference_{k}"] = [out[l][ref][k] for l in labels]
            c[f"{k}_diff_pct"] = d
            c[f"{k}_diff_pct_mean"] = float(np.mean(d))
            c[f"{k}_diff_pct_sd"] = float(np.std(d, ddof=1)) if len(d) > 1 else 0.0
            c[f"{k}_equivalence"] = paired_equivalence(d, margin)
        res[name] = c
    return res


if __name__ == "__main__":
    raise SystemExit(main())
