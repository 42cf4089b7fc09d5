"""Tracking of a planned CTO trajectory on the plant FMU by NMPC plus the planned controls as
feed-forward (Bottasso et al. 2006, Eqs. 1-2), and the training of the defect network on the
tracking data (Eqs. 3-6).

The NMPC is ``cosim.controllers.transcription.TranscriptionProblem`` on the planner's model (reduced
model + defect network): references over the window are the planned states, and the planned
controls are u_ref (the feed-forward; the NMPC cost penalises u - u_ref).  During the frozen
phase the plant holds its trim controls.  The plant FMU is stepped directly with fmpy
(``fmpy.fmi2.FMU2Slave``, driver "fmpy") or by the co-simulation master (``cosim.execution.Execution``,
gauss-seidel, the NMPC as a PythonComponent on rate ``control_every``, driver "master", the
default); ``track(plan, plant_fmu_path, settings, recorder)`` is the one entry point.

API
    settings = TrackingSettings(...)
    traj = track(plan, fmu_path, settings, recorder=None, model=..., net=..., p_m=...,
                 plant_parameters={...})                       # -> PlantTrajectory
    fit_defect(net, samples_list, ...) -> dict (loss before/after, iterations)
    measured_hover(fmu_path, plant_parameters) -> (x_hover (8,), u_hover (2,))
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field, fields

import numpy as np
from pathlib import Path

from cosim.models.rotorcraft.longitudinal import STATE_NAMES

PLANT_EXTRA_OUTPUTS = ("P_req", "T", "v_i", "a1", "lambda_i", "k_G", "P_1", "P_2")


@dataclass
class TrackingSettings:
    """comm_step: plant communication step (s); control_every: plant steps per NMPC solve (the
    steering window Ts = control_every * comm_step, also the NMPC grid step); horizon_steps: NMPC
    window in grid steps (Tp = horizon_steps * Ts); Q, R: NMPC weights (diagonals, SI units);
    terminal_weight: P = terminal_weight * Q; max_iter: IPOPT iterations per solve; driver:
    "master" (the co-simulation master, gauss-seidel, controller rate = control_every) or
    "fmpy" (the plant stepped directly by fmpy's FMU2Slave) -- the two give the same run."""

    comm_step: float = 0.05
    control_every: int = 2
    horizon_steps: int = 10
    Q: tuple = (1.0, 4.0, 2.0, 10.0, 50.0, 30.0, 20.0, 0.0)
    R: tuple = (300.0, 300.0)
    terminal_weight: float = 5.0
    max_iter: int = 60
    omega_range: tuple = (0.80, 1.10)
    driver: str = "master"      # "master": cosim.execution.Execution steps the plant; "fmpy": direct

    @classmethod
    def from_dict(cls, values: dict) -> "TrackingSettings":
        known = {f.name: f for f in fields(cls)}
        unknown = set(values) - set(known)
        if unknown:
            raise ValueError(f"unknown tracking setting(s): {', '.join(sorted(unknown))}; "
                             f"known: {', '.join(sorted(known))}")
        out = {}
        for k, v in values.items():
            d = getattr(cls, k)
            out[k] = tuple(float(a) for a in v) if isinstance(d, tuple) else type(d)(v)
        return cls(**out)


@dataclass
class PlantTrajectory:
    """Plant run: t (K,), X (K, 8) reduced states, Xdot (K, 8) their measured rates, U (K, 2) the
    controls applied on the step that ended at t (U[0]: the trim), extra: arrays of other outputs;
    nmpc_solve_times (s), nmpc_failures (count)."""

    t: np.ndarray
    X: np.ndarray
    Xdot: np.ndarray
    U: np.ndarray
    extra: dict = field(default_factory=dict)
    nmpc_solve_times: list = field(default_factory=list)
    nmpc_failures: int = 0
    wall_time_s: float = 0.0

    def position_error(self, plan) -> np.ndarray:
        """(K,) distance (m) between plant and planned positions (x, h) at the plant's times."""
        ref = plan.state_at(self.t)
        return np.hypot(self.X[:, 0] - ref[:, 0], self.X[:, 1] - ref[:, 1])

    def rms_position_error(self, plan) -> float:
        e = self.position_error(plan)
        return float(np.sqrt(np.mean(e ** 2)))


class _Plant:
    """Minimal fmpy driver of the helicopter FMU (instantiate, parameters, step, read)."""

    def __init__(self, fmu_path, parameters: dict | None = None):
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave

        md = read_model_description(str(fmu_path))
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        params = dict(parameters or {})
        unknown = [k for k in params if k not in self.vr]
        if unknown:
            raise ValueError(f"helicopter FMU has no parameter(s) {', '.join(unknown)}")
        self._dir = extract(str(fmu_path))
        self.fmu = None
        try:
            self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=self._dir,
                                 modelIdentifier=md.coSimulation.modelIdentifier,
                                 instanceName="helicopter")
            self.fmu.instantiate()
            self.fmu.setupExperiment(startTime=0.0)
            if params:
                self.fmu.setReal([self.vr[k] for k in params], [float(v) for v in params.values()])
            self.fmu.enterInitializationMode()
            self.fmu.exitInitializationMode()
        except BaseException:  # free the instance and the unzipped files on a failed start
            self.close()
            raise
        self._state_vr = [self.vr[s] for s in STATE_NAMES]
        self._der_vr = [self.vr[f"der_{s}"] for s in STATE_NAMES]
        self._extra_vr = [self.vr[s] for s in PLANT_EXTRA_OUTPUTS]
        self._u_vr = [self.vr["collective"], self.vr["cyclic"]]

    def read(self):
        x = np.array(self.fmu.getReal(self._state_vr))
        xd = np.array(self.fmu.getReal(self._der_vr))
        ex = np.array(self.fmu.getReal(self._extra_vr))
        return x, xd, ex

    def trim(self):
        return np.array(self.fmu.getReal([self.vr["trim_collective"], self.vr["trim_cyclic"]]))

    def step(self, t, h, u):
        self.fmu.setReal(self._u_vr, [float(u[0]), float(u[1])])
        self.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)

    def close(self):
        import shutil

        fmu, self.fmu = self.fmu, None
        try:
            if fmu is not None:
                try:
                    fmu.terminate()
                finally:
                    fmu.freeInstance()
        finally:
            shutil.rmtree(self._dir, ignore_errors=True)


def measured_hover(fmu_path, plant_parameters: dict | None = None):
    """The plant's trimmed hover before the failure: reduced state (8,) and controls (2,)."""
    plant = _Plant(fmu_path, plant_parameters)
    try:
        x, _, _ = plant.read()
        return x, plant.trim()
    finally:
        plant.close()


class CTOTracker:
    """NMPC tracking controller (built once): ``control(t, x, u_prev, plan, p_m)`` -> u (2,)."""

    def __init__(self, model, net, settings: TrackingSettings):
        from cosim.controllers.transcription import TranscriptionProblem
        from cosim.models.reduced import ReducedModel

        s = self.s = settings
        on = model.meta["params"]["omega_nominal"]
        x_lb = np.array(model.x_lb, float); x_ub = np.array(model.x_ub, float)
        x_lb[6], x_ub[6] = s.omega_range[0] * on, s.omega_range[1] * on
        tm = ReducedModel(name=model.name, state_names=model.state_names,
                          control_names=model.control_names, f=model.f, x_lb=x_lb, x_ub=x_ub,
                          u_lb=model.u_lb, u_ub=model.u_ub, du_lb=model.du_lb, du_ub=model.du_ub,
                          x_scale=model.x_scale, u_scale=model.u_scale, meta=model.meta)
        self.dt = s.comm_step * s.control_every
        Q = np.asarray(s.Q, float)
        self.problem = TranscriptionProblem(
            tm, s.horizon_steps, self.dt, Q=Q, R=np.asarray(s.R, float),
            P=s.terminal_weight * np.diag(Q), defect=net, solver="ipopt",
            max_iter=s.max_iter, solver_options={"ipopt": {"tol": 1e-6}})
        self._warm = None
        self.solve_times: list[float] = []
        self.failures = 0

    def reset(self):
        self._warm = None

    def control(self, t, x, u_prev, plan, p_m):
        N, dt = self.s.horizon_steps, self.dt
        tk = t + dt * np.arange(N + 1)
        x_ref = plan.state_at(tk)
        u_ref = plan.control_at(tk[:-1] + 0.5 * dt)
        sol = self.problem.solve(x, None, x_ref, u_ref, u_prev, p_m, warm=self._warm)
        self.solve_times.append(sol.solve_time_s)
        if sol.success and np.all(np.isfinite(sol.u)):
            self._warm = sol.shifted(1)
            return sol.u[0]
        self.failures += 1
        self._warm = None
        u = sol.u[0] if np.all(np.isfinite(sol.u[0])) else u_ref[0]
        return np.clip(u, self.problem.model.u_lb, self.problem.model.u_ub)


def track(plan, plant_fmu_path, settings: TrackingSettings, recorder=None, *, model, net=None,
          p_m=None, plant_parameters: dict | None = None, tracker: CTOTracker | None = None,
          end_time: float | None = None) -> PlantTrajectory:
    """Fly the plant FMU along ``plan``: trim controls during the freeze, then NMPC (+ planned
    controls as feed-forward) every ``control_every`` communication steps until the plan ends
    (or ``end_time``).  recorder: with driver "master" an extra cosim observer (start / record /
    finish); with driver "fmpy" a callable(row: dict) called after every step."""
    s = settings
    tracker = tracker or CTOTracker(model, net, s)
    tracker.reset()
    n_solves0, fail0 = len(tracker.solve_times), tracker.failures
    wall0 = time.perf_counter()
    t_end = plan.t[-1] if end_time is None else float(end_time)
    if s.driver == "master":
        T, X, XD, U, EX = _track_master(plan, plant_fmu_path, s, recorder, tracker, p_m,
                                        plant_parameters, t_end)
    elif s.driver == "fmpy":
        T, X, XD, U, EX = _track_fmpy(plan, plant_fmu_path, s, recorder, tracker, p_m,
                                      plant_parameters, t_end)
    else:
        raise ValueError(f"tracking driver must be 'master' or 'fmpy', got '{s.driver}'")
    EX = np.array(EX)
    return PlantTrajectory(
        t=np.array(T), X=np.array(X), Xdot=np.array(XD), U=np.array(U),
        extra={n: EX[:, j] for j, n in enumerate(PLANT_EXTRA_OUTPUTS)},
        nmpc_solve_times=tracker.solve_times[n_solves0:],
        nmpc_failures=tracker.failures - fail0, wall_time_s=time.perf_counter() - wall0)


def _track_fmpy(plan, fmu_path, s, recorder, tracker, p_m, plant_parameters, t_end):
    plant = _Plant(fmu_path, plant_parameters)
    try:
        freeze_end = plan.t[plan.ocp_start]
        h = s.comm_step
        K = int(round(t_end / h))
        x, xd, ex = plant.read()
        u = plant.trim()
        T, X, XD, U, EX = [0.0], [x], [xd], [u.copy()], [ex]
        for k in range(K):
            t = k * h
            if t >= freeze_end - 1e-9 and (k - int(round(freeze_end / h))) % s.control_every == 0:
                u = np.asarray(tracker.control(t, x, u, plan, p_m), float)
            try:
                plant.step(t, h, u)
            except Exception as exc:   # fmpy raises FMICallException on fmi2Error
                raise RuntimeError(f"helicopter FMU doStep failed at t = {t:.3f} s: {exc}") \
                    from exc
            x, xd, ex = plant.read()
            T.append(t + h); X.append(x); XD.append(xd); U.append(u.copy()); EX.append(ex)
            if recorder is not None:
                recorder({"time": t + h, **dict(zip(STATE_NAMES, x)),
                          "collective": u[0], "cyclic": u[1],
                          **dict(zip(PLANT_EXTRA_OUTPUTS, ex))})
    finally:
        plant.close()
    return T, X, XD, U, EX


class CTOTrackingComponent:
    """Factory of the co-simulation component wrapping a CTOTracker (see ``make``)."""

    @staticmethod
    def make(name, tracker, plan, p_m, freeze_end):
        """A cosim PythonComponent: inputs the plant's reduced states and trim outputs, outputs
        ``collective``, ``cyclic`` (rad); trim during the freeze, NMPC after."""
        from cosim.component import PythonComponent

        class _Tracking(PythonComponent):
            INPUTS = {**{n: 0.0 for n in STATE_NAMES}, "trim_collective": 0.0,
                      "trim_cyclic": 0.0}
            OUTPUTS = {"collective": 0.0, "cyclic": 0.0}

            def init_outputs(self, t0):
                self.outputs.update(collective=self.inputs["trim_collective"],
                                    cyclic=self.inputs["trim_cyclic"])

            def step(self, t, h):
                u_prev = np.array([self.outputs["collective"], self.outputs["cyclic"]])
                if t >= freeze_end - 1e-9:
                    x = np.array([self.inputs[n] for n in STATE_NAMES])
                    u = tracker.control(t, x, u_prev, plan, p_m)
                else:
                    u = (self.inputs["trim_collective"], self.inputs["trim_cyclic"])
                self.outputs.update(collective=float(u[0]), cyclic=float(u[1]))

        return _Tracking(name)


class _Collector:
    """cosim observer keeping the plant outputs and the commands of every communication point."""

    def __init__(self):
        self.rows = []

    def start(self, master):
        pass

    def record(self, t, row):
        self.rows.append((t, row))

    def finish(self, master, summary):
        self.summary = summary


def _track_master(plan, fmu_path, s, recorder, tracker, p_m, plant_parameters, t_end):
    from cosim.fmi import FMUComponent
    from cosim.execution import Execution
    from cosim.system import Connection

    freeze_end = float(plan.t[plan.ocp_start])
    if abs(freeze_end / (s.comm_step * s.control_every)
           - round(freeze_end / (s.comm_step * s.control_every))) > 1e-9:
        raise ValueError("freeze_time must be a multiple of comm_step * control_every")
    plant = FMUComponent("plant", Path(fmu_path), parameters=dict(plant_parameters or {}),
                         feedthrough=False)
    ctrl = CTOTrackingComponent.make("ctrl", tracker, plan, p_m, freeze_end)
    ctrl.rate = int(s.control_every)
    conns = [Connection("plant", n, "ctrl", n) for n in (*STATE_NAMES, "trim_collective",
                                                           "trim_cyclic")]
    conns += [Connection("ctrl", n, "plant", n) for n in ("collective", "cyclic")]
    col = _Collector()
    obs = [col] + ([recorder] if recorder is not None else [])
    m = Execution({"plant": plant, "ctrl": ctrl}, conns, step=s.comm_step, stop_time=t_end,
                  algorithm="gauss-seidel", observers=obs)
    summary = m.run()
    if summary.error is not None:
        raise RuntimeError(str(summary.error))
    T, X, XD, U, EX = [], [], [], [], []
    held = None
    for t, row in col.rows:
        p = row["plant"]
        T.append(t)
        X.append([p[n] for n in STATE_NAMES])
        XD.append([p[f"der_{n}"] for n in STATE_NAMES])
        EX.append([p[n] for n in PLANT_EXTRA_OUTPUTS])
        # U[k]: the command held over the step that ended at t_k (U[0]: the trim)
        U.append([p["trim_collective"], p["trim_cyclic"]] if held is None else held)
        held = [row["ctrl"]["collective"], row["ctrl"]["cyclic"]]
    return T, X, XD, U, EX


def fit_defect(net, samples: list, weight_decay: float = 1e-4, max_iter: int = 300) -> dict:
    """Train the defect network on plant data (Eq. 6 error), batch over all ``samples``
    ((I, T) pairs from ``net.samples``), by L-BFGS on E + weight_decay |p|^2 (instead of the
    paper's on-line steepest descent, Eq. 8).  Updates net.params; returns loss figures."""
    from scipy.optimize import minimize

    I = np.vstack([s[0] for s in samples])
    T = np.vstack([s[1] for s in samples])
    ok = np.all(np.isfinite(I), axis=1) & np.all(np.isfinite(T), axis=1)
    data = (I[ok], T[ok])

    def fun(p):
        return (net.loss(data, p) + weight_decay * float(p @ p),
                net.gradient(data, p) + 2 * weight_decay * p)

    e0 = net.loss(data)
    r = minimize(fun, net.params.copy(), jac=True, method="L-BFGS-B",
                 options={"maxiter": int(max_iter)})
    net.params = np.asarray(r.x, float)
    return {"loss_before": float(e0), "loss_after": float(net.loss(data)),
            "iterations": int(r.nit), "samples": int(ok.sum())}
