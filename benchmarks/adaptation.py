"""Adaptive control on plants nobody here tuned (issue 24, item 4): gymnasium's MuJoCo models
wrapped by ``cosim wrap mujoco``, with mismatches set on the plant FMU, regulated by every
controller from the same start and seed with the same measurements.

    python benchmarks/adaptation.py [--quick] [--plants KEY ...] [--controllers NAME ...]
        [--jobs 2] [--stop S] [--record DIR] [--update] [--out DIR] [--set KEY=VALUE ...]
        [--family gymnasium|dm_control] [--dm-control DIR]

Cases, weights and mismatches: ``adaptation_cases`` (its docstring says which gymnasium models
fit a regulation task and why the others do not).  Every controller's reduced model comes from
the plant FMU itself (``model = "fmu"``: MuJoCo's linearisation of the file's nominal model,
no mismatch) with the model's ctrlrange as input bounds; the learning settings are the
project's defaults, the same on every plant (never tuned per case).  Controllers:
- ``lqr``: discrete LQR of the nominal model at the control step;
- ``lqr_do``: the same with ``disturbance_observer = true``;
- ``nmpc``: NMPC, learning off (prediction window 1 s, grid 0.02 s = the control step, LQR
  terminal weight, sqpmethod with at most 15 iterations, LQR fallback);
- ``nmpc_do``: the same with ``disturbance_observer = true``;
- ``lqr_do_input``, ``nmpc_do_input``: the same two with the observer's other classic
  disturbance model, one input disturbance per actuator (``disturbance_states`` = the
  actuators: matched, nd = nu) instead of the default constant on each joint rate; more robust
  on under-actuated chains and with friction, sometimes worse (springs);
- ``nmpc_adaptive``: the same NMPC with the defect network on (``adaptive = true``,
  ``defect_states`` the joint-rate states, other learning settings default);
- ``neural``: neural control with its defaults and the defect network on (``adaptive = true``);
- ``neural_off``: the same with both learning rates 0 (its learning-off twin);
- ``lqr_true``: not a contender but a yardstick: the discrete LQR designed on the linearisation
  of the TRUE plant (the case's mismatch given to the model as ``model_parameters.parameters``),
  the cost a perfectly learnt linear model would reach.  Where it is close to ``lqr``, no
  learning can gain much; with Coulomb friction (MuJoCo's ``frictionloss``) the linearisation
  is not meaningful and the column is worse than ``lqr``;
- ``nmpc_true``: the same yardstick for the NMPC: ``nmpc`` (learning off) on the TRUE plant's
  linearisation, what the adaptive NMPC would reach with a perfectly learnt model.  The
  better of ``lqr_true`` and ``nmpc_true`` over the best non-learning controller bounds what
  learning can gain in a case: where it is above 0.8, no learnt model reaches 0.8 x best.
Measurements: every controller reads the full state (``<joint>.q``, ``<joint>.qd``) and
nothing else, the adaptive NMPC included (its defect network learns from the states' one-step
prediction errors, ``defect_targets = "states"``, its default); neural control (``neural``,
``neural_off``) also reads the state rates (``<joint>.qd`` and MuJoCo's ``der_<joint>.qd``),
which its training needs.
Per case the regulation cost (``[metrics] regulation_cost``, the integral of x'Qx + u'Ru over
the run, weights in ``adaptation_cases``), failures (``lost``: a pendulum angle beyond the
case's bound; ``error``: the simulation stopped; ``solver_failures`` of the NMPC) and the ratio
``nmpc_adaptive`` / best non-learning (best of lqr, lqr_do, nmpc, nmpc_do, lqr_do_input,
nmpc_do_input that did not fail).
A controller whose settings do not exist in this checkout (e.g. ``disturbance_observer``
before it is merged) is reported ``unavailable``.  Prints one line per run, a table per case,
and, last, one JSON object (machine, cases, runs); ``--record DIR`` writes ``table.md`` and
``runs.json`` there (default benchmarks/records/adaptation/; ``--quick`` records nothing unless
given).
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import adaptation_cases as ac  # noqa: E402

CONTROLLERS = ("lqr", "lqr_do", "nmpc", "nmpc_do", "lqr_do_input", "nmpc_do_input",
               "nmpc_adaptive", "neural", "neural_off", "lqr_true", "nmpc_true")
NON_LEARNING = ("lqr", "lqr_do", "nmpc", "nmpc_do", "lqr_do_input", "nmpc_do_input")
READS_RATES = ("neural", "neural_off")
NMPC_BASE = {"prediction_window": 1.0, "terminal_weight": "lqr",
             "solver": "sqp", "max_iter": 15, "fallback": "lqr"}
RECORD = Path(__file__).resolve().parent / "records" / "adaptation"
#: the default record of each family of models (``adaptation_cases.FAMILIES``)
RECORDS = {"gymnasium": RECORD, "dm_control": RECORD.with_name("adaptation_unseen")}


def ctrl_range(key: str) -> tuple[list[float], list[float]]:
    """Lower and upper control bounds of model ``key`` (its actuators' ctrlrange)."""
    import mujoco

    m = mujoco.MjModel.from_xml_path(str(ac.asset(key)))
    return m.actuator_ctrlrange[:, 0].tolist(), m.actuator_ctrlrange[:, 1].tolist()


def actuators(key: str) -> list[str]:
    """The plant FMU's input names of model ``key`` (``cosim wrap mujoco`` names)."""
    import mujoco

    from cosim.fmus.mujoco_slave import layout

    return layout(mujoco.MjModel.from_xml_path(str(ac.asset(key))))["actuators"]


def controller(kind: str, plant: ac.Plant, fmu: Path, truth: dict | None = None,
               neural_set: dict | None = None) -> dict:
    """The ``[components.ctrl]`` table of controller ``kind`` on ``plant`` (reduced model from
    the FMU at its file's nominal values; ``lqr_true``: at ``truth``, the plant's parameters;
    ``neural_set``: settings of the neural columns, the twin's learning rates kept at 0)."""
    lo, hi = ctrl_range(plant.key)
    believed = dict(truth or {}) if kind.endswith("_true") else {}
    model = {"model": "fmu", "model_parameters": {
        "fmu": str(fmu), "states": plant.states, "inputs": actuators(plant.key),
        "parameters": believed}}
    common = {**model, "q": list(plant.q), "r": list(plant.r), "u_min": lo, "u_max": hi}
    rate_states = [f"{j}.qd" for j in plant.joints]
    table = {
        "lqr": ("lqr", {"discrete": True}),
        "lqr_do": ("lqr", {"discrete": True, "disturbance_observer": True}),
        "nmpc": ("nmpc", dict(NMPC_BASE)),
        "nmpc_do": ("nmpc", {**NMPC_BASE, "disturbance_observer": True}),
        "lqr_do_input": ("lqr", {"discrete": True, "disturbance_observer": True,
                                 "disturbance_states": actuators(plant.key)}),
        "nmpc_do_input": ("nmpc", {**NMPC_BASE, "disturbance_observer": True,
                                   "disturbance_states": actuators(plant.key)}),
        "nmpc_adaptive": ("nmpc", {**NMPC_BASE, "adaptive": True, "defect_states": rate_states}),
        "neural": ("neural", {"adaptive": True}),
        "neural_off": ("neural", {"adaptive": True, "learning_rate": 0.0,
                                  "defect_learning_rate": 0.0}),
        "lqr_true": ("lqr", {"discrete": True}),
        "nmpc_true": ("nmpc", dict(NMPC_BASE)),
    }
    name, extra = table[kind]
    params = {**common, **((neural_set or {}) if name == "neural" else {}), **extra}
    if not {"u_min", "u_max"} <= settings_of(name):   # then the model's bounds (the ctrlrange)
        params = {k: v for k, v in params.items() if k not in ("u_min", "u_max")}
    return {"controller": name, "step": plant.step, "parameters": params}


def settings_of(controller_name: str) -> set[str]:
    """The scenario keys a registered controller accepts (its Settings dataclass fields)."""
    from dataclasses import fields

    from cosim.core.registry import lookup

    return {f.name for f in fields(lookup("controller", controller_name).Settings)}


def scenario(case: ac.Case, kind: str, fmu: Path, stop: float | None = None,
             neural_set: dict | None = None) -> dict:
    """The scenario dict of one run: plant FMU with the case's mismatch and start, controller
    ``kind`` reading the states (and the rates, for the adaptive ones)."""
    p = case.plant
    inputs = actuators(p.key)
    links = [f"plant.{s} -> ctrl.{s}" for s in p.states]
    if kind in READS_RATES:
        links += [f"plant.{r} -> ctrl.der_{s}" for s, r in p.rates().items()]
    links += [f"ctrl.{u} -> plant.{u}" for u in inputs]
    states = [f"plant.{s}" for s in p.states]
    controls = [f"ctrl.{u}" for u in inputs]
    params = {**ac.mismatch(p.key, case.mismatch), **p.starts[case.start]}
    return {
        "name": f"adaptation_{p.key}_{case.mismatch}_{case.start}_{kind}", "seed": 0,
        "connections": links,
        "simulation": {"stop_time": stop or p.stop, "step": p.step, "algorithm": "gauss-seidel"},
        "components": {"plant": {"fmu": str(fmu), "parameters": params},
                       "ctrl": controller(kind, p, fmu, ac.mismatch(p.key, case.mismatch),
                                          neural_set)},
        "output": {"variables": states + controls},
        "metrics": {"regulation_cost": {"states": states, "controls": controls,
                                        "q": list(p.q), "r": list(p.r)},
                    "final_state_norm": {"states": states}},
    }


def lost(plant: ac.Plant, series: dict) -> str | None:
    """Why the run lost the pendulum ('hinge beyond 1.3 rad', ...), or None."""
    for j in plant.lost_angles:
        q = series.get(f"plant.{j}.q")
        if q is None or len(q) == 0:
            continue
        peak = float(max(abs(v) for v in q))
        if not math.isfinite(peak) or peak > plant.lost_at:
            return f"{j} beyond {plant.lost_at:g} rad"
        if abs(float(q[-1])) > plant.lost_final:
            return f"{j} at {float(q[-1]):.2f} rad at the end"
    return None


def run_one(job: tuple) -> dict:
    """Run one (case, controller) and summarise it: cost, failure, solver failures."""
    import cosim
    from cosim.core.errors import InputError

    case, kind, fmu, stop, out, *neural_set = job
    sc = scenario(case, kind, Path(fmu), stop, *neural_set)
    row = {"case": case.name, "controller": kind}
    try:
        r = cosim.run(sc, out=out, plots=False, force=True)
    except InputError as exc:
        row.update(status="unavailable", reason=str(exc).splitlines()[0][:200])
        return row
    m = r.metrics or {}
    ctrl = m.get("ctrl", {}) if isinstance(m.get("ctrl"), dict) else {}
    series = r.series or {}
    row.update(cost=m.get("regulation_cost"), final_state_norm=m.get("final_state_norm"),
               final={s: float(series[f"plant.{s}"][-1]) for s in case.plant.states
                      if len(series.get(f"plant.{s}", ())) > 0},
               solver_failures=ctrl.get("solver_failures"), wall_time_s=m.get("wall_time_s"))
    if "K" in ctrl:
        row["K"] = ctrl["K"]
    why = lost(case.plant, series)
    if r.error:
        row.update(status="error", reason=r.error[:200])
    elif why:
        row.update(status="lost", reason=why)
    else:
        row["status"] = "ok"
    return row


def wrap_all(keys, out: Path) -> dict[str, Path]:
    """Wrap each model with ``cosim wrap mujoco`` (cached FMU builds); key -> FMU path."""
    from cosim.fmus.mujoco_wrap import wrap_mujoco

    return {k: wrap_mujoco(ac.asset(k), out / f"{k}.fmu") for k in keys}


def ratios(rows: list[dict]) -> dict:
    """Per case: best non-learning controller and cost, and the learning ratios."""
    by_case: dict[str, dict] = {}
    for r in rows:
        by_case.setdefault(r["case"], {})[r["controller"]] = r
    out = {}
    for case, runs in by_case.items():
        def cost(k):
            r = runs.get(k)
            return r["cost"] if r and r.get("status") == "ok" else None
        base = {k: cost(k) for k in NON_LEARNING if cost(k) is not None}
        best = min(base, key=base.get) if base else None
        entry = {"best_non_learning": best, "best_cost": base.get(best),
                 "held": sorted(k for k in runs if cost(k) is not None)}
        for label, a, b in (("nmpc_adaptive/best", "nmpc_adaptive", None),
                            ("lqr_true/best", "lqr_true", None),
                            ("nmpc_true/best", "nmpc_true", None),
                            ("nmpc_adaptive/nmpc", "nmpc_adaptive", "nmpc"),
                            ("neural/neural_off", "neural", "neural_off"),
                            ("neural/lqr", "neural", "lqr")):
            num, den = cost(a), base.get(best) if b is None else cost(b)
            entry[label] = round(num / den, 4) if num is not None and den else None
        out[case] = entry
    return out


def summary(quotient: dict) -> dict:
    """Issue 24's Done-when counts over the cases: nmpc_adaptive <= 0.8 x best non-learning,
    <= 1.02 x nmpc (learning off), neural <= neural_off and <= lqr, and the line for a model
    nobody showed (the dm_control family): nmpc_adaptive <= 0.95 x best, neural <= 0.95 x
    neural_off; a failed run meets nothing, and one that holds where the other failed meets
    it.  ``perfect_model_le_<b>_best``: the cases where a perfectly learnt linear model
    (lqr_true or nmpc_true) reaches b x best, the most that the count at b can be (when those
    yardsticks were run)."""
    def count(label, bound):
        num, den = label.split("/")
        return sum(1 for q in quotient.values()
                   if (q.get(label) is not None and q[label] <= bound)
                   or (num in q["held"] and (q["best_non_learning"] if den == "best" else den)
                       not in q["held"]))      # held where the other lost or failed

    def perfect(bound):
        return sum(1 for q in quotient.values()
                   if min((v for v in (q.get("lqr_true/best"), q.get("nmpc_true/best"))
                           if v is not None), default=9.0) <= bound
                   or (q["best_non_learning"] is None
                       and {"lqr_true", "nmpc_true"} & set(q["held"])))
    return {"cases": len(quotient),
            "adaptive_le_0.8_best": count("nmpc_adaptive/best", 0.8),
            "adaptive_le_1.02_off": count("nmpc_adaptive/nmpc", 1.02),
            "neural_le_off": count("neural/neural_off", 1.0),
            "neural_le_lqr": count("neural/lqr", 1.0),
            "perfect_model_le_0.8_best": perfect(0.8),
            "adaptive_le_0.95_best": count("nmpc_adaptive/best", 0.95),
            "neural_le_0.95_off": count("neural/neural_off", 0.95),
            "perfect_model_le_0.95_best": perfect(0.95)}


def cell(r: dict | None) -> str:
    """Table cell of one run: the cost, or the failure with the cost in brackets."""
    if r is None:
        return "-"
    if r["status"] == "unavailable":
        return "n/a"
    c = r.get("cost")
    text = f"{c:.4g}" if isinstance(c, (int, float)) and math.isfinite(c) else "nan"
    sf = r.get("solver_failures")
    if sf:
        text += f" ({sf} failed solves)"
    return text if r["status"] == "ok" else f"{r['status'].upper()} [{text}]"


def table(rows: list[dict], kinds, quotient: dict) -> str:
    """Markdown table: one row per case, one column per controller, then the ratios."""
    head = ["case", *kinds, "best non-learning", "adaptive/best", "adaptive/nmpc", "neural/off",
            "lqr_true/best", "nmpc_true/best"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    by = {(r["case"], r["controller"]): r for r in rows}
    for case in dict.fromkeys(r["case"] for r in rows):
        q = quotient[case]
        fmt = (lambda v: "-" if v is None else f"{v:.3f}")
        lines.append("| " + " | ".join([case, *(cell(by.get((case, k))) for k in kinds),
                                        q["best_non_learning"] or "none",
                                        fmt(q.get("nmpc_adaptive/best")),
                                        fmt(q.get("nmpc_adaptive/nmpc")),
                                        fmt(q.get("neural/neural_off")),
                                        fmt(q.get("lqr_true/best")),
                                        fmt(q.get("nmpc_true/best"))]) + " |")
    return "\n".join(lines)


def parse(argv=None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="CI size: inverted_pendulum, nominal "
                    "and all mismatches, 1.5 s")
    ap.add_argument("--plants", nargs="+", choices=sorted(ac.ALL_PLANTS), default=None)
    ap.add_argument("--family", choices=sorted(ac.FAMILIES), default="gymnasium",
                    help="the models: gymnasium's (default) or the dm_control suite's "
                    f"(unseen; their folder in ${ac.DM_CONTROL_ENV} or --dm-control)")
    ap.add_argument("--dm-control", default=None, metavar="DIR", help="folder of the dm_control "
                    "suite's MJCF files (dm_control/suite of an unzipped dm-control wheel)")
    ap.add_argument("--controllers", nargs="+", choices=CONTROLLERS, default=list(CONTROLLERS))
    ap.add_argument("--jobs", type=int, default=2, help="runs in parallel (processes)")
    ap.add_argument("--stop", type=float, default=None, help="simulated time, s (default per model)")
    ap.add_argument("--record", default=None, help=f"folder for table.md and runs.json "
                    f"(default {RECORD.relative_to(RECORD.parents[2])}, dm_control: "
                    "adaptation_unseen; with --quick: none)")
    ap.add_argument("--out", default=None, help="folder for the runs' results (default: temporary)")
    ap.add_argument("--update", action="store_true", help="keep the record's runs of the "
                    "(case, controller) pairs not run now (e.g. --controllers nmpc_do --update)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="a neural control setting for the neural and neural_off columns (VALUE "
                    "as JSON, else a string; repeatable), e.g. --set gate=false")
    return ap.parse_args(argv)


def settings_given(pairs) -> dict:
    """{key: value} of ``--set KEY=VALUE`` arguments (VALUE parsed as JSON, else a string)."""
    out = {}
    for pair in pairs:
        key, sep, text = pair.partition("=")
        if not sep or not key:
            raise SystemExit(f"--set expects KEY=VALUE, got {pair!r}")
        try:
            out[key] = json.loads(text)
        except json.JSONDecodeError:
            out[key] = text
    return out


def run_all(cases, controllers, stop, jobs: int, out_dir, neural_set=None) -> list[dict]:
    """Every (case, controller) run, ``jobs`` at a time; prints one line per run."""
    with tempfile.TemporaryDirectory(prefix="adaptation-") as tmp:
        out = Path(out_dir or tmp)
        fmus = wrap_all(dict.fromkeys(c.plant.key for c in cases), out / "fmus")
        work = [(c, k, str(fmus[c.plant.key]), stop, str(out / "runs" / c.name.replace("/", "_") / k),
                 neural_set) for c in cases for k in controllers]
        rows = []
        with ProcessPoolExecutor(max_workers=max(1, jobs)) as pool:
            for row in pool.map(run_one, work):
                rows.append(row)
                print(f"{row['case']:<42} {row['controller']:<14} {cell(row)}"
                      + (f"  ({row['reason']})" if row.get("reason") else ""), flush=True)
    return rows


def merged(rows: list[dict], record: Path) -> list[dict]:
    """``rows`` with the record's runs of the other (case, controller) pairs kept, in
    case order then CONTROLLERS order (``--update``)."""
    path = record / "runs.json"
    old = json.loads(path.read_text())["runs"] if path.is_file() else []
    new = {(r["case"], r["controller"]) for r in rows}
    every = [r for r in old if (r["case"], r["controller"]) not in new] + rows
    order = {c: i for i, c in enumerate(dict.fromkeys(r["case"] for r in old + rows))}
    return sorted(every, key=lambda r: (order[r["case"]], CONTROLLERS.index(r["controller"])))


def main(argv=None) -> dict:
    from cosim.run.scenario_runner import machine_description

    args = parse(argv)
    stop = args.stop or (1.5 if args.quick else None)
    neural_set = settings_given(args.set)
    if args.dm_control:
        os.environ[ac.DM_CONTROL_ENV] = str(Path(args.dm_control).resolve())
    cases = ac.cases(args.quick, args.plants, args.family)
    try:
        for key in dict.fromkeys(c.plant.key for c in cases):
            ac.asset(key)
    except FileNotFoundError as exc:
        print(f"adaptation: skipped: {exc}")
        return {"skipped": str(exc)}
    rows = run_all(cases, args.controllers, stop, args.jobs, args.out, neural_set)
    family = cases[0].plant.family if cases else args.family
    record = args.record or (None if args.quick else str(RECORDS[family]))
    if record and args.update:
        rows = merged(rows, Path(record))
    kinds = [k for k in CONTROLLERS if any(r["controller"] == k for r in rows)]
    quotient = ratios(rows)
    done = summary(quotient)
    md = table(rows, kinds, quotient) + "\n\nDone-when counts (of " + str(done["cases"]) + \
        " cases): " + ", ".join(f"{k} {v}" for k, v in done.items() if k != "cases")
    print(md)
    result = {"machine": machine_description(), "quick": args.quick, "stop": stop,
              "controllers": kinds, "neural_set": neural_set, "summary": done, "cases": quotient, "runs": rows}
    if record:
        Path(record).mkdir(parents=True, exist_ok=True)
        (Path(record) / "table.md").write_text(md + "\n")
        (Path(record) / "runs.json").write_text(json.dumps(result, indent=1) + "\n")
    print(json.dumps(result))
    return result


if __name__ == "__main__":
    main()
