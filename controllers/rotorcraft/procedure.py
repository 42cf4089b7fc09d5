"""The CTO experiment of the paper's Fig. 4: planning -> tracking/steering -> adaptation, iterated.

Each iteration i = 1, 2, ...:
  1. plan the continued take-off from the plant's measured trimmed hover with the planner's model
     (reduced model + defect network; at i = 1 the network's output is zero, i.e. the reference
     model) -- cosim.controllers.rotorcraft.planner;
  2. track the plan on the plant FMU with NMPC + planned feed-forward -- cosim.controllers.rotorcraft.tracking;
  3. train the defect network (Eq. 6): batch L-BFGS on the plant data of all tracking runs so far
     (``training = "lbfgs"``, default) or the paper's on-line steepest descent (Eqs. 7-8) along
     the latest run (``training = "steepest_descent"``);
until the procedure has converged, judged on the plan itself: the plan moved <= ``tolerance_m``
(max over the plan of the (x, h) distance to the previous plan), the plan meets its terminal
conditions, and the plant flying it meets every terminal condition and the clearance height
(``terminal_met``); or ``max_iterations``.  The tracking run of the converged iteration is "the
plant trajectory of the final tracking".

One answer whatever the thread count: every OpenBLAS in the process runs ``blas_threads``
threads (``cosim.core.blas_threads``: the summation order does not follow OMP_NUM_THREADS), IPOPT
solves the plan to 1e-9 and the NMPC to 1e-8, far below the convergence test, and the plan
change test (0.36 m on the bundled scenario) sits 18 % from the plan changes of the last two
iterations (0.44 and 0.31 m), so rounding cannot move the iteration count.  L-BFGS stops at
``train_iterations`` unless its tolerances (``train_gtol``, ``train_ftol``) stop it first; on
this loss it does not reach them (5000 iterations lower the first fit's loss by 0.45 % only).

Entry point (``cosim.procedures`` group, name ``cto``):
    run(scenario: dict, scenario_dir: Path, out_dir: Path, seed: int) -> metrics dict
Scenario tables used: ``[procedure.settings]`` (``ProcedureSettings``) with keys
    max_iterations, tolerance_m, defect_hidden, weight_decay, train_iterations, mass, hover_height,
    defect_bound, fmu, plant = {FMU parameters}, planner = {CTOSettings fields},
    tracking = {TrackingSettings fields}, model = {RotorcraftParams fields}
Files written in out_dir:
    results.csv   one file, column ``source`` = "plan" or "plant", ``iteration`` = 1..n (the plant
                  rows are the final tracking, iteration = n); time, the 8 states, controls
    cto_trajectory.png  altitude vs horizontal distance, one line per plan + the plant
    cto_airspeed.png    airspeed vs time, same lines
    cto_metrics.json    the returned metrics
"""
from __future__ import annotations

import csv
import json
import logging
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cosim.controllers.defect_network import DefectNetwork
from cosim.controllers.rotorcraft.planner import CTOPlanner, CTOSettings, check_terminal
from cosim.controllers.rotorcraft.tracking import (
    CTOTracker,
    TrackingSettings,
    adapt_defect_online,
    fit_defect,
    measured_hover,
    track,
)
from cosim.core.blas_threads import blas_threads, set_blas_threads
from cosim.core.errors import InputError, SimulationError
from cosim.core.settings import parse, setting
from cosim.fmus.helicopter import build as build_helicopter
from cosim.models.rotorcraft import longitudinal as rc
from cosim.models.rotorcraft.longitudinal import STATE_NAMES
from cosim.scenario.scenario_file import ScenarioError

DEFECT_STATES = ("vx", "vz", "q", "Omega", "P_e")
log = logging.getLogger(__name__)


@dataclass
class ProcedureSettings:
    """``[procedure.settings]`` of the CTO procedure (sub-tables checked by their own classes)."""

    max_iterations: int = setting(8, min=1, doc="iteration limit")
    tolerance_m: float = setting(0.5, unit="m", min=0.0,
                                 doc="converged when the plan moves <= this (max (x, h) distance)")
    defect_hidden: int = setting(12, min=1, renamed_from="hidden",
                                 doc="defect-network hidden neurons (Eq. 5)")
    weight_decay: float = setting(1e-4, min=0.0, doc="L2 weight of the defect training")
    train_iterations: int = setting(300, min=1, doc="L-BFGS iteration limit per training")
    train_gtol: float = setting(1e-5, min=0.0, doc="L-BFGS stops when the projected gradient's "
                                                  "largest component is below this")
    train_ftol: float = setting(2.2e-9, min=0.0, doc="L-BFGS stops when the relative loss "
                                                    "decrease is below this")
    blas_threads: int = setting(1, min=1, doc="threads of every OpenBLAS during the procedure "
                                              "(results independent of OMP_NUM_THREADS)")
    mass: float = setting(8800.0, unit="kg", min=0.0, doc="mass of the reduced model and the plant")
    hover_height: float = setting(15.0, unit="m", doc="c.g. above the take-off surface at the failure")
    plant: dict = setting({}, doc="helicopter FMU parameters")
    planner: dict = setting({}, doc="CTOSettings fields (cosim.controllers.rotorcraft.planner)")
    tracking: dict = setting({}, doc="TrackingSettings fields (cosim.controllers.rotorcraft.tracking)")
    model: dict = setting({}, doc="RotorcraftParams fields of the reduced model")
    defect_bound: list[float] = setting([3.0, 3.0, 0.5, 3.0, 5e5],
                                        doc="smooth bounds of the defect outputs (vx, vz, q, Omega, P_e rates)")
    fmu: str | None = setting(None, path=True, doc="plant FMU file (default: the bundled helicopter)")
    training: str = setting("lbfgs", choices=("lbfgs", "steepest_descent"),
                            doc="defect training: batch L-BFGS on all runs so far, or the paper's "
                                "on-line steepest descent (Eqs. 7-8) along the latest run")
    defect_learning_rate: float = setting(0.5, min=0.0, renamed_from="learning_rate",
                                          doc="eta_m of Eq. 8 (training = steepest_descent)")
    defect_window: int = setting(20, min=1, renamed_from="training_window",
                                 doc="samples per steepest-descent window")
    defect_iterations: int = setting(20, min=1, renamed_from="window_iterations",
                                     doc="steepest-descent steps per window")
    training_passes: int = setting(1, min=1, doc="passes over the training data per training (steepest_descent)")
    training_data: str = setting("latest", choices=("latest", "all"),
                                 doc="steepest_descent on the latest run only, or on all runs so far in flight order")
    training_step: str = setting("fixed", choices=("fixed", "armijo"),
                                 doc="steepest-descent step: fixed eta (clipped gradient) or Armijo backtracking from eta")


def make_network(model, hidden: int = 12, seed: int = 0, defect_bound=(3.0, 3.0, 0.5, 3.0, 5e5)):
    """Defect network on the rates of DEFECT_STATES; inputs (x, u) normalised about the hover
    (the horizontal position x gets a huge scale: it carries no physics)."""
    p = model.params
    offset = [0.0, 10.0, 10.0, 0.0, 0.0, 0.0, p.omega_nominal, p.oei_power, 0.18, 0.0]
    scale = [1e6, 5.0, 10.0, 2.0, 0.15, 0.1, 1.5, 2e5, 0.03, 0.05]
    net = DefectNetwork(len(scale), len(DEFECT_STATES), hidden=hidden, seed=seed,
                        input_scale=scale, input_offset=offset,
                        output_scale=[1.0, 1.0, 0.2, 1.0, 1e5], defect_bound=defect_bound)
    net.augment(model, DEFECT_STATES, xdot_inputs=())
    return net


def plan_change(a, b) -> float:
    """max over a's times of the (x, h) distance between plans a and b (m)."""
    rb = b.state_at(a.t)
    return float(np.max(np.hypot(a.X[:, 0] - rb[:, 0], a.X[:, 1] - rb[:, 1])))


def terminal_met(plan, run, s: CTOSettings, omega_nominal: float) -> dict[str, bool]:
    """Every terminal condition at the end of an iteration: the plan's own (its slacks zero),
    the plant's final state against each (``check_terminal``, tolerance 1e-3 in SI units) and
    the clearance height over the whole plant run."""
    met = {"plan": bool(plan.extra["terminal_feasible"])}
    met.update({k: bool(v) for k, v in check_terminal(run.X[-1], s, omega_nominal,
                                                       tol=1e-3).items()})
    met["clearance"] = bool(np.min(run.X[:, 1]) >= s.clearance_height - 1e-3)
    return met


def run_iterations(settings: dict, fmu_path, seed: int = 0) -> dict:
    """The whole procedure; returns dict with plans, final plant trajectory, metrics.
    settings: the ``[procedure.settings]`` table (``ProcedureSettings``; InputError when bad).
    Progress goes to this module's logger (INFO)."""
    st = parse(ProcedureSettings, settings, "procedure.settings")
    with blas_threads(st.blas_threads):
        return _iterate(st, fmu_path, seed)


def _iterate(st: ProcedureSettings, fmu_path, seed: int) -> dict:
    model = rc.reduced_model(**{"mass": float(st.mass), **st.model})
    planner_s = CTOSettings.from_dict({"hover_height": float(st.hover_height), **st.planner})
    track_s = TrackingSettings.from_dict(st.tracking)
    plant_pars = {"mass": float(st.mass), "hover_height": float(st.hover_height),
                  "oei_power": model.params.oei_power, **st.plant}
    wall0 = time.perf_counter()
    net = make_network(model, hidden=st.defect_hidden, seed=seed, defect_bound=tuple(st.defect_bound))
    planner = CTOPlanner(model, planner_s, net=net)
    tracker = CTOTracker(model, net, track_s)
    build_s = time.perf_counter() - wall0
    set_blas_threads(st.blas_threads)      # IPOPT's OpenBLAS loads with the solvers
    x_hover, u_hover = measured_hover(fmu_path, plant_pars)
    plans, runs, fits, samples, changes, met = [], [], [], [], [], []
    converged, prev, tol = False, None, float(st.tolerance_m)
    for it in range(1, st.max_iterations + 1):
        plan = planner.plan(x_hover, u_hover, p_m=net.params, warm=prev)
        plans.append(plan)
        changes.append(np.inf if prev is None else plan_change(plan, prev))
        log.info("iteration %d: plan %s, altitude loss %.3f m, solve %.2f s, change %.3f m, "
                 "terminal slack %s", it, plan.status, plan.altitude_loss, plan.solve_time_s,
                 changes[-1], np.round(plan.extra["terminal_slack"], 4).tolist())
        if not plan.success:
            log.warning("iteration %d: planning failed (%s); stopping", it, plan.status)
            break
        try:
            run = track(plan, fmu_path, track_s, model=model, net=net, p_m=net.params,
                        plant_parameters=plant_pars, tracker=tracker)
        except SimulationError as exc:  # failed or interrupted: the plans and rows so far stay
            partial = getattr(exc, "trajectory", None)
            exc.partial_result = {"plans": plans, "runs": runs + ([partial] if partial else [])}
            raise
        runs.append(run)
        met.append(terminal_met(plan, run, planner_s, model.params.omega_nominal))
        log.info("iteration %d: tracking rms %.3f m, NMPC failures %d, wall %.1f s, terminal "
                 "conditions met %s", it, run.rms_position_error(plan), run.nmpc_failures,
                 run.wall_time_s, met[-1])
        if changes[-1] <= tol and all(met[-1].values()):
            converged = True
            break
        samples.append(net.samples(run.X[1:], run.Xdot[1:], run.U[1:]))
        fits.append(_train(net, samples, st))
        log.info("iteration %d: defect fit loss %.4g -> %.4g (%d L-BFGS iterations)", it,
                 fits[-1]["loss_before"], fits[-1]["loss_after"], fits[-1]["iterations"])
        prev = plan
    final_run = runs[-1] if runs else None
    metrics = _metrics(plans, final_run, planner_s, model, converged, changes, tol)
    metrics.update({"fits": fits, "build_time_s": build_s, "terminal_met": met,
                    "procedure_wall_time_s": time.perf_counter() - wall0,
                    "nmpc_mean_solve_time_s": (float(np.mean(final_run.nmpc_solve_times))
                                               if final_run else None)})
    return {"plans": plans, "runs": runs, "metrics": metrics, "settings": planner_s,
            "model": model, "net": net}


def _train(net, samples, st: ProcedureSettings) -> dict:
    """One training of the defect network on the tracking data so far (``st.training``)."""
    if st.training == "lbfgs":
        return fit_defect(net, samples, weight_decay=float(st.weight_decay),
                          max_iter=st.train_iterations, gtol=float(st.train_gtol),
                          ftol=float(st.train_ftol))
    return adapt_defect_online(net, samples[-1] if st.training_data == "latest" else samples,
                               st.defect_window, st.defect_iterations, st.defect_learning_rate,
                               passes=st.training_passes, step_rule=st.training_step)


def _metrics(plans, run, s: CTOSettings, model, converged, changes, tol) -> dict:
    on = model.params.omega_nominal
    m = {"iterations": len(plans), "converged": bool(converged), "tolerance_m": tol,
         "plan_change_m": [None if not np.isfinite(c) else float(c) for c in changes],
         "altitude_loss_m": [p.altitude_loss for p in plans],
         "planning_solve_time_s": [p.solve_time_s for p in plans],
         "planning_ipopt_iterations": [p.iterations for p in plans],
         "planning_status": [p.status for p in plans],
         "plan_terminal_feasible": [bool(p.extra["terminal_feasible"]) for p in plans]}
    if run is not None:
        xe = run.X[-1]
        m.update({
            "tracking_rms_error_m": run.rms_position_error(plans[-1]),
            "tracking_max_error_m": float(np.max(run.position_error(plans[-1]))),
            "min_height_m": float(np.min(run.X[:, 1])),
            "plant_altitude_loss_m": float(run.X[0, 1] - np.min(run.X[:, 1])),
            "final_speed_m_s": float(xe[2]),
            "final_climb_rate_m_s": float(xe[3]),
            "final_height_m": float(xe[1]),
            "final_pitch_rate_rad_s": float(xe[5]),
            "final_rotor_speed_ratio": float(xe[6] / on),
            "min_rotor_speed_ratio": float(np.min(run.X[:, 6]) / on),
            "plant_terminal_conditions": {k: bool(v) for k, v in
                                          check_terminal(xe, s, on, tol=1e-3).items()},
            "plant_clearance_met": bool(np.min(run.X[:, 1]) >= s.clearance_height - 1e-3),
            "nmpc_failures": int(run.nmpc_failures)})
    return m


def write_results(out_dir: Path, result: dict) -> list[Path]:
    """results.csv and the two Fig. 4 plots; returns the written paths."""
    path = write_rows(out_dir, result)
    plans, runs = result["plans"], result["runs"]
    return [path, *_plots(Path(out_dir), plans, runs[-1] if runs else None)]


def write_rows(out_dir: Path, result: dict) -> Path:
    """results.csv: every plan's nodes, then the last plant run's rows; returns its path."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    plans, runs = result["plans"], result["runs"]
    path = out_dir / "results.csv"
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["source", "iteration", "time", *STATE_NAMES, "collective", "cyclic"])
        for i, p in enumerate(plans, 1):
            for t, x, u in zip(p.t, p.X, p.U):
                w.writerow(["plan", i, f"{t:.6g}", *[f"{v:.8g}" for v in x],
                            *[f"{v:.8g}" for v in u]])
        if runs:
            r = runs[-1]
            for t, x, u in zip(r.t, r.X, r.U):
                w.writerow(["plant", len(plans), f"{t:.6g}", *[f"{v:.8g}" for v in x],
                            *[f"{v:.8g}" for v in u]])
    return path


def _plots(out_dir: Path, plans, run) -> list[Path]:
    from matplotlib.figure import Figure  # no pyplot: no backend chosen, no global state

    markers = ["o", "v", ">", "<", "^", "s", "D", "p"]
    paths = []
    for name, xlabel, ylabel, xy in (
            ("cto_trajectory.png", "horizontal distance (m)", "height (m)",
             lambda t, X: (X[:, 0], X[:, 1])),
            ("cto_airspeed.png", "time (s)", "airspeed (m/s)",
             lambda t, X: (t, np.hypot(X[:, 2], X[:, 3])))):
        fig = Figure(figsize=(6.4, 4.2))
        ax = fig.subplots()
        for i, p in enumerate(plans):
            a, b = xy(p.t, p.X)
            ax.plot(a, b, linestyle="none", marker=markers[i % len(markers)], markersize=4,
                    markerfacecolor="none", label=f"plan, iteration {i + 1}")
        if run is not None:
            a, b = xy(run.t, run.X)
            ax.plot(a, b, "k-", lw=1.5, label="plant, final tracking")
        ax.set_xlabel(xlabel); ax.set_ylabel(ylabel); ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
        fig.tight_layout()
        p = out_dir / name
        fig.savefig(p, dpi=120)
        paths.append(p)
    return paths


def run(scenario: dict, scenario_dir: Path, out_dir: Path, seed: int) -> dict:
    """``cosim.procedures`` entry point: the whole iteration, files in out_dir, metrics back.

    ``[simulation] step`` is the plant communication step unless ``tracking.comm_step`` is
    given; ``[simulation] stop_time`` must equal planner freeze_time + horizon.  A bad setting
    raises cosim.scenario.scenario_file.ScenarioError; a plant failure cosim.core.errors.SimulationError."""
    proc = scenario.get("procedure", {})
    settings = {k: (dict(v) if isinstance(v, dict) else v)
                for k, v in proc.get("settings", {}).items()}
    sim = scenario.get("simulation", {})
    if "step" in sim:
        settings.setdefault("tracking", {}).setdefault("comm_step", float(sim["step"]))
    ps = CTOSettings.from_dict({"hover_height": settings.get("hover_height", 15.0),
                                **settings.get("planner", {})})
    if "stop_time" in sim and abs(float(sim["stop_time"]) - sim.get("start_time", 0.0)
                                  - (ps.freeze_time + ps.horizon)) > 1e-9:
        raise ScenarioError(f"simulation.stop_time = {sim['stop_time']} must equal "
                            f"procedure.settings.planner freeze_time + horizon = "
                            f"{ps.freeze_time + ps.horizon}")
    fmu = settings.pop("fmu", None)
    if fmu:
        fmu_path = Path(fmu) if Path(fmu).is_absolute() else (Path(scenario_dir) / fmu).resolve()
        if not fmu_path.is_file():
            raise ScenarioError(f"procedure.settings.fmu: no such file {fmu_path}")
    else:
        fmu_path = build_helicopter()
    try:
        result = run_iterations(settings, fmu_path, seed=seed)
    except (InputError, SimulationError) as exc:  # SimulationError: a failed or interrupted
        if getattr(exc, "partial_result", None):  # plant run; its rows so far are kept
            write_rows(Path(out_dir), exc.partial_result)
        raise
    except ValueError as exc:
        raise ScenarioError(f"procedure.settings: {exc}") from None
    except RuntimeError as exc:
        raise SimulationError("plant (cto tracking)", float("nan"), str(exc)) from exc
    write_results(Path(out_dir), result)
    metrics = result["metrics"]
    (Path(out_dir) / "cto_metrics.json").write_text(json.dumps(metrics, indent=2, default=float))
    return metrics


#: its settings table: ``cosim.scenario.path_keys`` reads the path-typed keys (``fmu``) from it
run.Settings = ProcedureSettings  # type: ignore[attr-defined]
