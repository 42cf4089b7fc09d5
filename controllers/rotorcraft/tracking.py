"""Tracking of a planned CTO trajectory on the plant FMU by NMPC plus the planned controls as
feed-forward (Bottasso et al. 2006, Eqs. 1-2), and the training of the defect network on the
tracking data (Eqs. 3-6).

The NMPC is ``cosim.controllers.mpc.transcription.TranscriptionProblem`` on the planner's model (reduced
model + defect network): references over the window are the planned states, and the planned
controls are u_ref (the feed-forward; the NMPC cost penalises u - u_ref).  During the frozen
phase the plant holds its trim controls.  The plant FMU is stepped by the co-simulation master
(``cosim.fmi.FMUComponent`` + ``cosim.master.execution.Execution``, gauss-seidel, the NMPC as a
PythonComponent on rate ``control_every``), exactly as ``cosim run`` steps it;
``track(plan, plant_fmu_path, settings, recorder)`` is the one entry point.

API
    settings = TrackingSettings(...)
    traj = track(plan, fmu_path, settings, recorder=None, model=..., net=..., p_m=...,
                 plant_parameters={...})                       # -> PlantTrajectory
    fit_defect(net, samples_list, ...) -> dict (loss before/after, iterations)   batch L-BFGS
    adapt_defect_online(net, samples, ...) -> dict                              Eqs. 7-8 on-line
    measured_hover(fmu_path, plant_parameters) -> (x_hover (8,), u_hover (2,))
"""
from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cosim.controllers.mpc.transcription import TranscriptionProblem
from cosim.core.component import PythonComponent
from cosim.core.settings import parse, setting
from cosim.core.system import Connection
from cosim.models.rotorcraft.longitudinal import STATE_NAMES
from cosim.models.rotorcraft.longitudinal import UNITS as MODEL_UNITS

PLANT_EXTRA_OUTPUTS = ("P_req", "T", "v_i", "a1", "lambda_i", "k_G", "P_1", "P_2")


@dataclass
class TrackingSettings:
    """Settings of the CTO tracking (``procedure.settings.tracking``)."""

    comm_step: float = setting(0.05, unit="s", min=0.0, doc="plant communication step")
    control_every: int = setting(2, min=1, doc="plant steps per NMPC solve (the steering window "
                                               "Ts = control_every * comm_step, also the NMPC grid step)")
    horizon_steps: int = setting(10, min=1, doc="NMPC window in grid steps (Tp = horizon_steps * Ts)")
    q: tuple[float, ...] = setting((1.0, 4.0, 2.0, 10.0, 50.0, 30.0, 20.0, 0.0), renamed_from="Q",
                                   doc="NMPC state weights (diagonal, SI units), 8 values")
    r: tuple[float, ...] = setting((300.0, 300.0), renamed_from="R",
                                   doc="NMPC control weights (diagonal), 2 values")
    terminal_weight: float = setting(5.0, min=0.0, doc="terminal weight P = terminal_weight * Q")
    max_iter: int = setting(60, min=1, doc="IPOPT iterations per NMPC solve")
    tol: float = setting(1e-8, min=0.0, doc="IPOPT tolerance of the NMPC (was 1e-6)")
    omega_range: tuple[float, ...] = setting((0.80, 1.10), doc="rotor-speed bounds of the NMPC, "
                                                               "fractions of nominal")
    driver: str = setting("master", choices=("master",),
                          doc="the plant is stepped by cosim's master (the same FMU component "
                              "and master as cosim run; the former direct fmpy loop is gone)")

    @classmethod
    def from_dict(cls, values: dict, where: str = "procedure.settings.tracking") -> "TrackingSettings":
        """Checked settings (cosim.core.settings.parse: unknown keys rejected with a hint)."""
        return parse(cls, values, where)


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


def measured_hover(fmu_path, plant_parameters: dict | None = None):
    """The plant's trimmed hover before the failure: reduced state (8,) and controls (2,),
    read from the FMU component after its initialisation (``cosim.fmi.FMUComponent``)."""
    from cosim.fmi import FMUComponent  # lazy: pulls fmpy

    plant = FMUComponent("plant", Path(fmu_path), parameters=dict(plant_parameters or {}),
                         feedthrough=False)
    try:
        plant.setup(0.0)
        out = plant.get_outputs()
        return (np.array([out[n] for n in STATE_NAMES]),
                np.array([out["trim_collective"], out["trim_cyclic"]]))
    finally:
        plant.terminate()


class CTOTracker:
    """NMPC tracking controller (built once): ``control(t, x, u_prev, plan, p_m)`` -> u (2,)."""

    def __init__(self, model, net, settings: TrackingSettings):
        s = self.s = settings
        on = model.params.omega_nominal
        x_lb = np.array(model.x_lb, float); x_ub = np.array(model.x_ub, float)
        x_lb[6], x_ub[6] = s.omega_range[0] * on, s.omega_range[1] * on
        tm = dataclasses.replace(model, x_lb=x_lb, x_ub=x_ub)
        self.dt = s.comm_step * s.control_every
        Q = np.asarray(s.q, float)
        self.problem = TranscriptionProblem(
            tm, s.horizon_steps, self.dt, Q=Q, R=np.asarray(s.r, float),
            P=s.terminal_weight * np.diag(Q), defect=net, solver="ipopt",
            max_iter=s.max_iter, solver_options={"ipopt": {"tol": float(s.tol)}})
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
    (or ``end_time``).  recorder: an extra cosim observer (start / record / finish)."""
    s = settings
    tracker = tracker or CTOTracker(model, net, s)
    tracker.reset()
    n_solves0, fail0 = len(tracker.solve_times), tracker.failures
    wall0 = time.perf_counter()
    t_end = plan.t[-1] if end_time is None else float(end_time)
    (T, X, XD, U, EX), error = _track_master(plan, plant_fmu_path, s, recorder, tracker, p_m,
                                             plant_parameters, t_end)
    EX = np.array(EX).reshape(len(T), len(PLANT_EXTRA_OUTPUTS))
    run = PlantTrajectory(
        t=np.array(T), X=np.array(X), Xdot=np.array(XD), U=np.array(U),
        extra={n: EX[:, j] for j, n in enumerate(PLANT_EXTRA_OUTPUTS)},
        nmpc_solve_times=tracker.solve_times[n_solves0:],
        nmpc_failures=tracker.failures - fail0, wall_time_s=time.perf_counter() - wall0)
    if error is not None:  # an interrupt stays an interrupt (exit 130/143); the rows up to it
        error.trajectory = run  # go with it (the CTO procedure keeps them in results.csv)
        raise error
    return run


class CTOTrackingComponent:
    """Factory of the co-simulation component wrapping a CTOTracker (see ``make``)."""

    @staticmethod
    def make(name, tracker, plan, p_m, freeze_end):
        """A cosim PythonComponent: inputs the plant's reduced states and trim outputs, outputs
        ``collective``, ``cyclic`` (rad); trim during the freeze, NMPC after."""
        class _Tracking(PythonComponent):
            INPUTS = {**{n: 0.0 for n in STATE_NAMES}, "trim_collective": 0.0,
                      "trim_cyclic": 0.0}
            OUTPUTS = {"collective": 0.0, "cyclic": 0.0}
            UNITS = {**MODEL_UNITS, "trim_collective": "rad", "trim_cyclic": "rad"}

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
    from cosim.fmi import FMUComponent  # lazy: pulls fmpy
    from cosim.master.execution import Execution  # lazy: pulls pyarrow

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
    return (T, X, XD, U, EX), summary.error


def fit_defect(net, samples: list, weight_decay: float = 1e-4, max_iter: int = 300,
               gtol: float = 1e-5, ftol: float = 2.2e-9) -> dict:
    """Train the defect network on plant data (Eq. 6 error), batch over all ``samples``
    ((I, T) pairs from ``net.samples``), by L-BFGS on E + weight_decay |p|^2 (instead of the
    paper's on-line steepest descent, Eq. 8), until the projected gradient is below ``gtol`` or
    the relative decrease below ``ftol`` (scipy's L-BFGS-B tests) or ``max_iter``.  Updates
    net.params; returns loss figures and whether it converged (not stopped by max_iter)."""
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
                 options={"maxiter": int(max_iter), "gtol": float(gtol), "ftol": float(ftol)})
    net.params = np.asarray(r.x, float)
    return {"loss_before": float(e0), "loss_after": float(net.loss(data)),
            "iterations": int(r.nit), "samples": int(ok.sum()), "converged": bool(r.nit <
                                                                               int(max_iter))}


def adapt_defect_online(net, samples, window: int = 20, iterations: int = 1,
                        learning_rate: float = 0.05, passes: int = 1,
                        step_rule: str = "fixed") -> dict:
    """The paper's on-line adaptation (Eqs. 7-8) along tracking runs: ``samples`` is one run's
    (I, T) from ``net.samples`` or a list of them (in flight order, oldest first); each run is
    cut into consecutive windows of ``window`` samples, each trained by ``iterations``
    steepest-descent steps p_m <- p_m - eta dE/dp_m on its own error E (Eq. 6); the whole
    sequence is flown ``passes`` times.  ``step_rule``: "fixed" (eta = ``learning_rate``, the
    gradient clipped to ``net.clip``: ``DefectNetwork.train_step``) or "armijo" (from eta =
    ``learning_rate`` / sqrt(1 + j) on pass j (a decreasing ceiling, as stochastic
    approximation needs to settle rather than wander with the last windows), halved until E
    falls by at least 1e-4 eta |g|^2, at most 30 halvings; the window's steps stop if none
    does).  Updates net.params; returns loss figures on all the data
    (before / after) and the number of steps."""
    runs = [samples] if isinstance(samples, tuple) else list(samples)
    data = []
    for I, T in runs:
        ok = np.all(np.isfinite(I), axis=1) & np.all(np.isfinite(T), axis=1)
        data.append((I[ok], T[ok]))
    everything = (np.vstack([d[0] for d in data]), np.vstack([d[1] for d in data]))
    e0 = net.loss(everything)
    net.learning_rate = float(learning_rate)
    steps = 0
    for j in range(int(passes)):
        eta_j = float(learning_rate) / np.sqrt(1.0 + j)  # the Armijo trial step of pass j
        for I, T in data:
            for k in range(0, I.shape[0], int(window)):
                win = (I[k:k + window], T[k:k + window])
                if step_rule == "armijo":
                    steps += _armijo_steps(net, win, int(iterations), eta_j)
                else:
                    net.train_step(win, int(iterations))
                    steps += int(iterations)
    return {"loss_before": float(e0), "loss_after": float(net.loss(everything)),
            "iterations": steps, "samples": int(everything[0].shape[0])}


def _armijo_steps(net, win, iterations: int, eta0: float) -> int:
    """``iterations`` steepest-descent steps on one window with Armijo backtracking; returns
    the number of steps taken."""
    taken = 0
    for _ in range(iterations):
        e, g = net.loss(win), net.gradient(win)
        gg = float(g @ g)
        if not (np.isfinite(e) and np.isfinite(gg)) or gg == 0.0:
            break
        eta = eta0
        for _ in range(30):
            p_new = net.params - eta * g
            e_new = net.loss(win, p_new)
            if np.isfinite(e_new) and e_new <= e - 1e-4 * eta * gg:
                net.params = p_new
                taken += 1
                break
            eta *= 0.5
        else:
            break
    return taken
