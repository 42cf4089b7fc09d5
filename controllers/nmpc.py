"""NMPCController: receding-horizon NMPC by direct transcription with an optional on-line
adaptive defect network (Bottasso et al. 2006, Eqs. 1-8), as a co-simulation component.

Every steering window Ts the controller (1) takes the plant's measured response over the window
just ended (states, ``der_<state>`` rates, applied controls) and, when ``adaptive``, makes
``train_iterations`` steepest-descent steps (Eqs. 6-8) on the samples of the last
``training_windows`` windows (defaults 1 and 1: the paper's single step on the last window);
(2) records the one-window prediction error of the model used for that window; (3) re-solves
the NLP of ``cosim.controllers.transcription`` from the measured state, warm-started from the
previous solution shifted by Ts; (4) applies the computed piecewise-constant controls over the
next Ts.  If the solver fails or exceeds
``time_budget_s`` the window is flown by the fallback (``lqr``: u = u_ref - K (x - x_ref) with
K = control.lqr of the reference model linearised at (x_ref, u_ref, w_ref); ``hold``: the last
control), and ``solver_failures`` counts it.  Subclasses may override ``fallback_action``.

Time semantics (cosim.component): ``step(t, h)`` samples the plant at t and sets the command held
over [t, t + h); ``init_outputs(t0)`` makes the first solve from the state at t0 (a following
``step(t0, h)`` reuses it).  A sample (x(t), xdot(t), u) pairs the rates measured at t with the
command held over [t - h, t), which produced them.

Parameters (scenario keys)
    model ("pendulum"), model_parameters ({}: keyword arguments of cosim.models.reduced_model)
    prediction_window Tp (s), control_horizon Tc (s, default Tp), steering_window Ts (s, a
    multiple of the component step), grid_step dt (s, default Ts; Tp, Tc multiples of it)
    q, r (diagonals or matrices), x_ref (nx), u_ref (nu) (both may be changed by events),
    w_ref (nw, default 0: disturbance at which the LQR fallback / terminal weight is designed),
    terminal_weight (None, "lqr" = CARE solution, or diagonal/matrix)
    solver ("sqp" | "ipopt"), solver_options ({}), max_iter (None), time_budget_s (None)
    fallback ("lqr" | "hold")
    adaptive (False), hidden (Nh = 8), learning_rate (eta), defect_states (state names, default
    all), xdot_inputs (state names whose rates enter i; default: states not in defect_states),
    input_scale / output_scale (None = from the model's scales, see DefectNetwork.for_model),
    defect_bound (None), clip (10.0),
    train_iterations (1), training_windows (1: the paper's "last steering window"), seed (0)
Inputs: the model's state names, ``der_<state>`` (used when adaptive), disturbance names.
Outputs: the model's control names, ``solve_time_ms``, ``prediction_error`` (RMS of the last
window's scaled prediction error (x_pred - x_meas) / x_scale at the window's end).
metrics(): n_solves, solver_failures, solve_time_median_ms, solve_time_p95_ms,
prediction_error_first / _last (RMS over windows ending in the first / last fifth of the run),
training_loss_first / _last, mean_iterations.
"""
from __future__ import annotations

import math
from typing import Any

import casadi as ca
import numpy as np

from cosim.component import ComponentError, PythonComponent
from cosim.controllers.arrays import vector, weight_matrix
from cosim.controllers.defect_network import DefectNetwork
from cosim.controllers.transcription import TranscriptionProblem
from cosim.models.units import rates


class NMPCController(PythonComponent):
    """Transcription NMPC with adaptive reduced model; see the module docstring."""

    #: values of the ``fallback`` parameter this class knows (subclasses add their own)
    FALLBACKS: tuple[str, ...] = ("lqr", "hold")

    PARAMETERS = {
        "model": "pendulum", "model_parameters": {},
        "prediction_window": 1.0, "control_horizon": None, "steering_window": 0.02,
        "grid_step": None,
        "q": None, "r": None, "x_ref": None, "u_ref": None, "w_ref": None,
        "terminal_weight": None,
        "solver": "sqp", "solver_options": {}, "max_iter": None, "time_budget_s": None,
        "fallback": "lqr",
        "adaptive": False, "hidden": 8, "learning_rate": 0.05, "defect_states": None,
        "xdot_inputs": None, "input_scale": None, "output_scale": None, "defect_bound": None,
        "clip": 10.0,
        "train_iterations": 1, "training_windows": 1, "seed": 0,
    }

    def __init__(self, name: str, **parameters: Any):
        super().__init__(name, **parameters)
        import cosim.models
        self.model = cosim.models.reduced_model(self.p("model"), **dict(self.p("model_parameters") or {}))
        m = self.model
        self.inputs = {s: 0.0 for s in m.state_names}
        self.inputs.update({f"der_{s}": 0.0 for s in m.state_names})
        self.inputs.update({s: 0.0 for s in m.disturbance_names})
        self.outputs = {c: 0.0 for c in m.control_names}
        self.outputs.update(solve_time_ms=0.0, prediction_error=0.0)
        self.units = {**m.units, **rates({s: m.units[s] for s in m.state_names if s in m.units}),
                      "solve_time_ms": "ms"}
        if self.p("fallback") not in self.FALLBACKS:
            raise ValueError(f"component '{name}': fallback must be one of "
                             f"{', '.join(self.FALLBACKS)}, got {self.p('fallback')!r}")
        if self.p("solver") not in ("sqp", "ipopt"):
            raise ValueError(f"component '{name}': solver must be 'sqp' or 'ipopt', "
                             f"got {self.p('solver')!r}")

    # --- set-up -----------------------------------------------------------------------------
    def setup(self, t0: float) -> None:
        m = self.model
        Tp = float(self.p("prediction_window"))
        Ts = float(self.p("steering_window"))
        Tc = Tp if self.p("control_horizon") is None else float(self.p("control_horizon"))
        dt = Ts if self.p("grid_step") is None else float(self.p("grid_step"))
        N, Nc = _multiple(Tp, dt, "prediction_window", "grid_step"), \
            _multiple(Tc, dt, "control_horizon", "grid_step")
        if Nc > N:
            raise ValueError(f"control_horizon ({Tc} s) exceeds prediction_window ({Tp} s)")
        self.Ts, self.dt, self.N, self.Nc = Ts, dt, N, Nc
        self.shift = max(int(round(Ts / dt)), 0)
        self.Q = weight_matrix(self.p("q"), m.nx, "q")
        self.R = weight_matrix(self.p("r"), m.nu, "r")
        self.x_ref_now()  # validates
        self.K, S = self._lqr()
        tw = self.p("terminal_weight")
        P = None if tw is None else (S if isinstance(tw, str) and tw == "lqr"
                                     else weight_matrix(tw, m.nx, "terminal_weight"))
        self.net = None
        if self.p("adaptive"):
            self.net = DefectNetwork.for_model(
                m, defect_states=self.p("defect_states"), xdot_inputs=self.p("xdot_inputs"),
                hidden=int(self.p("hidden")), seed=int(self.p("seed")),
                learning_rate=float(self.p("learning_rate")), clip=self.p("clip"),
                input_scale=self.p("input_scale"), output_scale=self.p("output_scale"),
                defect_bound=self.p("defect_bound"))
            self.p_m = self.net.params
        else:
            self.p_m = None
        self.problem = TranscriptionProblem(
            m, N, dt, Nc, self.Q, self.R, P, defect=self.net, solver=self.p("solver"),
            solver_options=dict(self.p("solver_options") or {}), max_iter=self.p("max_iter"),
            time_budget_s=self.p("time_budget_s"))
        self._predictors: dict[int, ca.Function] = {}
        # run state
        self.t0 = t0
        self.t_last = t0
        self.u_now = self.u_ref_now().copy()
        self.plan = None            # Solution being applied, or None (fallback window)
        self.warm = None            # last successful Solution (for warm start)
        self.t_plan = t0
        self.t_next = t0
        self.window: list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = []
        self.history: list[list] = []   # training buffers of past windows
        self.x_start = None
        self.u_applied: list[np.ndarray] = []   # commands held over the window's intervals
        self._t_out = None                       # time of the last command
        self._checked_step = False
        self.solve_times: list[float] = []
        self.iterations: list[int] = []
        self.failures = 0
        self.pred_errors: list[tuple[float, float]] = []
        self.losses: list[tuple[float, float]] = []

    def _lqr(self):
        """LQR gain and CARE solution of the reference model linearised at (x_ref, u_ref, w_ref)."""
        import control

        from cosim.controllers.lqr import linearization

        m = self.model
        w_ref = np.zeros(m.nw) if self.p("w_ref") is None else vector(self.p("w_ref"), m.nw, "w_ref")
        A, B = linearization(m, self.x_ref_now(), self.u_ref_now(), w_ref)
        try:
            K, S, _ = control.lqr(A, B, self.Q, self.R)
        except Exception as e:
            if self.p("fallback") == "lqr" or self.p("terminal_weight") == "lqr":
                raise ValueError(f"component '{self.name}': LQR of model '{m.name}' failed "
                                 f"({e}); use fallback = 'hold'") from None
            return None, None
        return np.asarray(K), np.asarray(S)

    # --- references, measurements -------------------------------------------------------------
    def x_ref_now(self) -> np.ndarray:
        v = self.p("x_ref")
        return np.zeros(self.model.nx) if v is None else vector(v, self.model.nx, "x_ref")

    def u_ref_now(self) -> np.ndarray:
        v = self.p("u_ref")
        return np.zeros(self.model.nu) if v is None else vector(v, self.model.nu, "u_ref")

    def _measure(self):
        m = self.model
        x = np.array([self.inputs[s] for s in m.state_names], float)
        xd = np.array([self.inputs[f"der_{s}"] for s in m.state_names], float)
        w = np.array([self.inputs[s] for s in m.disturbance_names], float)
        return x, xd, w

    # --- life cycle ---------------------------------------------------------------------------
    def init_outputs(self, t0: float) -> None:
        x, _, w = self._measure()
        self._new_window(t0, x, w)
        self._write_outputs(t0, x)

    def step(self, t: float, h: float) -> None:
        """Sample the plant at t, learn / re-solve when a steering window ends, and set the
        command held over [t, t + h)."""
        eps = 1e-9 * max(1.0, abs(t))
        if not self._checked_step:
            n = self.Ts / h
            if abs(n - round(n)) > 1e-6 * max(1.0, n) or round(n) < 1:
                raise ComponentError(f"steering_window ({self.Ts} s) must be a multiple of the "
                                     f"component step ({h} s)")
            self._checked_step = True
        x, xd, w = self._measure()
        if self._t_out is not None and t > self._t_out + eps:
            # the plant's rates at t were produced under the command held over [t - h, t)
            self.window.append((x, xd, self.u_now.copy(), w))
        self.t_last = t
        if t >= self.t_next - eps:
            self._end_window(t, x, w, h)
            self._new_window(t, x, w)
        self._write_outputs(t, x)

    # --- one steering window ------------------------------------------------------------------
    def _end_window(self, tm, x, w, h):
        # one-window prediction error of the model that was used over the window
        if self.x_start is not None and self.u_applied:
            xp = self._predict(self.x_start, np.array(self.u_applied), self.w_start, h)
            e = (xp - x) / self.model.x_scale
            if np.all(np.isfinite(e)):
                self.pred_errors.append((tm, float(np.sqrt(np.mean(e ** 2)))))
        # learning step on the window just ended (Eqs. 6-8)
        if self.net is not None and self.window:
            X, Xd, U, W = (np.array(c) for c in zip(*self.window))
            self.history.append(self.net.samples(X, Xd, U, W))
            self.history = self.history[-int(self.p("training_windows")):]
            I = np.vstack([s[0] for s in self.history])
            T = np.vstack([s[1] for s in self.history])
            loss = self.net.train_step((I, T), iterations=int(self.p("train_iterations")))
            if math.isfinite(loss):
                self.losses.append((tm, loss))
            self.p_m = self.net.params
        self.window = []

    def _new_window(self, tm, x, w):
        m = self.model
        xr, ur = self.x_ref_now(), self.u_ref_now()
        warm = None
        if self.warm is not None:
            steps = int(round((tm - self.t_warm) / self.dt))
            warm = self.warm.shifted(steps)
        sol = self.problem.solve(x, w, xr, ur, self.u_now, self.p_m, warm=warm)
        self.solve_times.append(sol.solve_time_s)
        self.iterations.append(sol.iterations)
        self.outputs["solve_time_ms"] = 1e3 * sol.solve_time_s
        if sol.success:
            self.plan, self.warm, self.t_warm = sol, sol, tm
        else:
            self.failures += 1
            self.plan = None
        self.t_plan = tm
        self.t_next = tm + self.Ts
        self.x_start, self.w_start = x.copy(), w.copy()
        self.u_applied = []

    def _write_outputs(self, tm, x):
        new_interval = self._t_out is None or tm > self._t_out + 1e-9 * max(1.0, abs(tm))
        if self.plan is not None:
            k = int(math.floor((tm - self.t_plan) / self.dt + 1e-9))
            u = self.plan.u[min(max(k, 0), self.N - 1)]
        else:
            u = self.fallback_action(x)
        u = np.clip(np.asarray(u, float), self.model.u_lb, self.model.u_ub)
        if not np.all(np.isfinite(u)):
            raise ComponentError(f"non-finite control {u} at t = {tm}")
        self.u_now = u
        if new_interval or not self.u_applied:  # (init_outputs may run twice at t0)
            self.u_applied.append(u.copy())
        else:
            self.u_applied[-1] = u.copy()
        self._t_out = tm
        for c, v in zip(self.model.control_names, u):
            self.outputs[c] = float(v)
        if self.pred_errors:
            self.outputs["prediction_error"] = self.pred_errors[-1][1]

    def fallback_action(self, x: np.ndarray) -> np.ndarray:
        """Reference controller's action for state x (nx,) when the NLP failed."""
        if self.p("fallback") == "lqr" and self.K is not None:
            return self.u_ref_now() - self.K @ (x - self.x_ref_now())
        return self.u_now

    def _predict(self, x0, U, w, h):
        """State after len(U) steps of h with the (augmented) model, RK4 with 4 sub-steps."""
        n = len(U)
        if n not in self._predictors:
            m = self.model
            xs = ca.SX.sym("x", m.nx); Us = ca.SX.sym("U", m.nu, n)
            ws = ca.SX.sym("w", m.nw)
            ps = ca.SX.sym("p", 0 if self.net is None else self.net.n_params)
            f = m.f if self.net is None else self.net.augment(m)
            rhs = (lambda x_, u_: f(x_, u_, ws)) if self.net is None else \
                (lambda x_, u_: f(x_, u_, ws, ps))
            xk, hs = xs, h / 4
            for j in range(n):
                for _ in range(4):
                    k1 = rhs(xk, Us[:, j]); k2 = rhs(xk + hs / 2 * k1, Us[:, j])
                    k3 = rhs(xk + hs / 2 * k2, Us[:, j]); k4 = rhs(xk + hs * k3, Us[:, j])
                    xk = xk + hs / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            self._predictors[n] = ca.Function("predict", [xs, Us, ws, ps], [xk])
        p = np.zeros(0) if self.p_m is None else self.p_m
        return np.array(self._predictors[n](x0, U.T, w, p)).reshape(-1)

    # --- metrics ------------------------------------------------------------------------------
    def metrics(self) -> dict[str, Any]:
        st = np.array(self.solve_times) * 1e3
        out: dict[str, Any] = {
            "n_solves": len(st),
            "solver_failures": int(self.failures),
            "solve_time_median_ms": float(np.median(st)) if st.size else float("nan"),
            "solve_time_p95_ms": float(np.percentile(st, 95)) if st.size else float("nan"),
            "mean_iterations": float(np.mean(self.iterations)) if self.iterations else float("nan"),
        }
        first, last = _fifths(self.pred_errors, self.t0, self.t_last)
        out["prediction_error_first"], out["prediction_error_last"] = first, last
        if self.losses:
            lf, ll = _fifths(self.losses, self.t0, self.t_last, rms=False)
            out["training_loss_first"], out["training_loss_last"] = lf, ll
        return out


def _fifths(series, t0, t1, rms=True):
    """RMS (or mean) of values whose time lies in the first / last fifth of [t0, t1]."""
    if not series:
        return float("nan"), float("nan")
    t = np.array([s[0] for s in series]); v = np.array([s[1] for s in series])
    span = max(t1 - t0, 1e-12)
    res = []
    for sel in (t <= t0 + span / 5 + 1e-12, t >= t1 - span / 5 - 1e-12):
        if not np.any(sel):
            res.append(float("nan"))
        else:
            res.append(float(np.sqrt(np.mean(v[sel] ** 2)) if rms else np.mean(v[sel])))
    return res[0], res[1]


def _multiple(T, dt, name, dt_name) -> int:
    n = T / dt
    if abs(n - round(n)) > 1e-6 * max(1.0, n) or round(n) < 1:
        raise ValueError(f"{name} ({T} s) must be a positive multiple of {dt_name} ({dt} s)")
    return int(round(n))



