"""NMPCController: receding-horizon NMPC by direct transcription with an optional on-line
adaptive defect network (Bottasso et al. 2006, Eqs. 1-8), as a co-simulation component.

Every steering window Ts the controller (1) takes the plant's measured response over the window
just ended (states, applied controls; with ``defect_targets = "rates"`` also the ``der_<state>``
rates) and, when ``adaptive``, trains the defect network on it: by default
(``defect_update = "rls"``) recursive least squares on its output layer, each new sample once
(cosim.controllers.defect_update), on targets made from the states alone (the reference model's
one-step prediction error, ``defect_targets = "states"``, cosim.controllers.mpc.state_targets);
``defect_update = "paper"``: ``defect_iterations`` steepest-descent steps (Eqs. 6-8) on the
samples of the last ``training_windows`` windows, on the measured rates;
``"nlms"``: normalised LMS on the output layer;
``train_lowpass`` > 0: inputs and targets low-passed first, cosim.controllers.mpc.sample_filter,
and no training until the filter's start-up has decayed, ``SampleLowpass.settle_samples``);
(2) records the one-window prediction error of the model used for that window and, on the same
window, of the reference model alone (the untrained network); (3) re-solves the NLP of
``cosim.controllers.mpc.transcription`` from the measured state, warm-started from the previous
solution shifted by Ts; (4) applies the computed piecewise-constant controls over the next Ts.
With ``gate_windows`` > 0 (default 0: off; cosim.controllers.mpc.network_gate) the network's
correction enters the NLP scaled by a gain g in [0, 1] that is 1 only while the network's own
one-window error (step 2, computed every window, before it trains on that window) is clearly
below the zero network's over the last ``gate_windows`` windows (``gate_ratio``); the network
keeps training whatever g is, and "the model used" in (2) is the gated one.
If the solver fails or exceeds ``time_budget_s`` the window is flown by the fallback
(``lqr``: u = u_ref - K (x - x_ref) with K the LQR gain of the reference model linearised at
(x_ref, u_ref, w_ref), ``cosim.controllers.lqr``; ``hold``: the last control), and
``solver_failures`` counts it.

Solver paths (``solver``, ``jit``, ``warm_start``; cosim.controllers.mpc.transcription and
cosim.controllers.mpc.rti): CasADi sqpmethod, IPOPT, or real-time iterations (one
Gauss-Newton QP step per solve from the shifted solution, accepted when it halves the
guess's constraint residual, else up to 2 further steps; an IPOPT rescue when the QP fails or
the step is still not accepted, ``solver_rescues`` counts them, ``rti_rejected`` /
``rti_extra_iterations`` the rejected steps and the further steps); ``jit`` compiles the NLP's functions to C (cached by content);
``warm_start = "primal-dual"`` also hands IPOPT the shifted multipliers; ``solver = "fatrop"``
solves the same NLP in explicit-stage form (the mid-point state a stage variable,
cosim.controllers.mpc.stage_problem) by the structure-exploiting fatrop.

Composition: an application passes its own pieces to the constructor (``reduced_model``,
``schedule``, ``measurement``, ``fallback_policy``, ``actuation``; protocols and defaults in
``cosim.controllers.mpc.parts``) instead of overriding methods; see
``cosim.controllers.turbine.nmpc`` for a complete example.

Time semantics (cosim.core.component): ``step(t, h)`` samples the plant at t and sets the command held
over [t, t + h); ``init_outputs(t0)`` makes the first solve from the state at t0 (a following
``step(t0, h)`` reuses it).  A sample (x(t), xdot(t), u) pairs the rates measured at t with the
command held over [t - h, t), which produced them.

Settings: ``NMPCSettings`` (one field per scenario key, with units and a one-line doc).
Inputs: the measurement filter's ``input_names``; by default the model's state names,
``der_<state>`` (read only when adaptive with ``defect_targets = "rates"``; leave them
unconnected otherwise) and disturbance names.
Outputs: the model's control names, ``solve_time_ms``, ``prediction_error`` (RMS of the last
window's scaled prediction error (x_pred - x_meas) / x_scale at the window's end), and the
actuation's extra outputs.
metrics(): the solver figures, prediction errors, gate gains and training losses listed in
``cosim.controllers.mpc.run_metrics``.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from cosim.controllers.defect_network import DefectNetwork, _indices
from cosim.controllers.defect_update import output_layer_update
from cosim.controllers.lqr import load_model, lqr_design
from cosim.controllers.mpc.network_gate import NetworkGate, gated_params
from cosim.controllers.mpc.offset_free import OffsetFree, OffsetFreeMeasurement, OffsetFreeReference
from cosim.controllers.mpc.parts import (
    DirectActuation,
    FallbackContext,
    HoldFallback,
    LQRFallback,
    SettingsReference,
    StateMeasurement,
)
from cosim.controllers.mpc.run_metrics import _rms, nmpc_metrics
from cosim.controllers.mpc.sample_filter import SampleLowpass
from cosim.controllers.mpc.settings import NMPCSettings, multiple_of, parse_settings  # noqa: F401
from cosim.controllers.mpc.stage_problem import nmpc_problem
from cosim.controllers.mpc.state_targets import StateDifferenceSamples
from cosim.controllers.mpc.window_prediction import WindowPredictor
from cosim.core.component import ComponentError, PythonComponent
from cosim.core.progress import phase
from cosim.models.arrays import vector, weight_matrix
from cosim.models.reduced import ReducedModel
from cosim.models.units import rates


class NMPCController(PythonComponent):
    """Transcription NMPC with adaptive reduced model; see the module docstring.

    reduced_model: the ReducedModel to control (None: ``settings.model`` from the registry).
    schedule, measurement, fallback_policy, actuation: the injected pieces (protocols in
    ``cosim.controllers.mpc.parts``; None: the defaults built from the settings).
    weights: None (constant Q) or a callable (t, x) -> the diagonal of Q (nx,) at each solve
    (``cosim.controllers.mpc.weight_schedule.WeightSchedule``); Q then enters the NLP as a
    parameter (``q_parameter``), the NLP is still built once.
    """

    Settings = NMPCSettings

    def __init__(self, name: str, *, reduced_model: ReducedModel | None = None, schedule=None,
                 measurement=None, fallback_policy=None, actuation=None, weights=None,
                 **parameters: Any):
        super().__init__(name, **parameters)
        self.weights = weights      # WeightSchedule or None (constant Q)
        model = reduced_model
        if model is None:       # a registered name, "fmu" or "file.py:function"
            model = load_model(self.p("model"), self.p("model_parameters"),
                               f"component '{name}' (NMPCController)")
        self.model = m = model
        self.schedule = schedule or SettingsReference(lambda: self.settings, m.nx, m.nu)
        self.measurement = measurement or StateMeasurement(m.state_names, m.disturbance_names)
        self.offset_free = None     # disturbance observer (cosim.controllers.mpc.offset_free)
        if self.p("disturbance_observer"):
            if schedule is not None or measurement is not None:
                raise ValueError(f"component '{name}': disturbance_observer needs the default "
                                 "reference and measurement (it is not supported by "
                                 f"{type(self).__name__}'s injected ones)")
            self.offset_free = OffsetFree(m, self.p, f"component '{name}'")
            self.schedule = OffsetFreeReference(self.schedule, self.offset_free)
            self.measurement = OffsetFreeMeasurement(self.measurement, self.offset_free)
            self.model = self.offset_free.model_d    # w carries d_hat from here on
        self.actuation = actuation or DirectActuation(self.schedule)
        self._fallback = fallback_policy
        self.inputs = {s: 0.0 for s in self.measurement.input_names}
        self.outputs = {c: 0.0 for c in m.control_names}
        self.outputs.update(solve_time_ms=0.0, prediction_error=0.0)
        self.outputs.update({k: 0.0 for k in self.actuation.output_names})
        if self.offset_free is not None:
            self.outputs.update(self.offset_free.outputs())
        self.units = {**m.units, **rates({s: m.units[s] for s in m.state_names if s in m.units}),
                      "solve_time_ms": "ms", "prediction_error": "1",
                      **getattr(self.actuation, "units", {})}
        if self.offset_free is not None:
            self.units.update(self.offset_free.output_units())
        self._make_gate()       # a bad gate setting fails here, adaptive or not

    def _make_gate(self) -> NetworkGate | None:
        """The ``NetworkGate`` of gate_windows / gate_ratio (None when gate_windows = 0)."""
        n = int(self.p("gate_windows"))
        if n == 0:
            return None
        try:
            rows = None if getattr(self, "net", None) is None else self.net.defect_idx
            return NetworkGate(n, self.p("gate_ratio"), self.p("gate_test"), self.p("gate_bias_t"),
                               rows)
        except ValueError as exc:
            raise ValueError(f"component '{self.name}': {exc}") from None

    # --- set-up -----------------------------------------------------------------------------
    def setup(self, t0: float) -> None:
        m = self.model
        Tp = float(self.p("prediction_window"))
        Ts = float(self.p("steering_window"))
        Tc = Tp if self.p("control_horizon") is None else float(self.p("control_horizon"))
        dt = Ts if self.p("grid_step") is None else float(self.p("grid_step"))
        N, Nc = multiple_of(Tp, dt, "prediction_window", "grid_step"), \
            multiple_of(Tc, dt, "control_horizon", "grid_step")
        if Nc > N:
            raise ValueError(f"control_horizon ({Tc} s) exceeds prediction_window ({Tp} s)")
        self.Ts, self.dt, self.N, self.Nc = Ts, dt, N, Nc
        self.Q = weight_matrix(self.p("q"), m.nx, "q")
        self.R = weight_matrix(self.p("r"), m.nu, "r")
        self.schedule.reset(t0)
        self.measurement.reset(t0)
        K, S = self._lqr(t0)
        tw = self.p("terminal_weight")
        P = None if tw is None else (S if isinstance(tw, str) and tw == "lqr"
                                     else weight_matrix(tw, m.nx, "terminal_weight"))
        self.fallback = self._fallback or (LQRFallback(K) if self.p("fallback") == "lqr"
                                           else HoldFallback())
        self.fallback.reset(t0)
        self.net = self._network()
        self.updater = None if self.net is None else output_layer_update(
            self.net, self.p("defect_update"), forgetting=self.p("rls_forgetting"),
            p0=self.p("rls_p0"), eta=self.p("nlms_step"), where=f"component '{self.name}'")
        self.gate = None if self.net is None else self._make_gate()
        self.state_samples = None if self.net is None or self._targets() != "states" \
            else StateDifferenceSamples(self._one_step, lambda x, u, w: self.model.f(x, u, w))
        self.p_m = None if self.net is None else self._used_params()
        corner = float(self.p("train_lowpass"))
        self.train_filter = (SampleLowpass(corner, int(self.p("train_lowpass_order")))
                             if self.net is not None and corner > 0 else None)
        with phase(f"building the NLP of component '{self.name}' ({N} intervals, "
                   f"solver {self.p('solver')})"):
            self.problem = nmpc_problem(
                m, N, dt, Nc, self.Q, self.R, P, defect=self.net, solver=self.p("solver"),
                solver_options=dict(self.p("solver_options") or {}), max_iter=self.p("max_iter"),
                time_budget_s=self.p("time_budget_s"), jit=self.p("jit"),
                warm_start=self.p("warm_start"), q_parameter=self.weights is not None)
        self.predictor = WindowPredictor(m, self.net)
        if self.offset_free is not None:
            self._hook_observer()
        self._reset_run(t0)

    def _hook_observer(self) -> None:
        """The observer predicts with the NLP's model (network included) over each step."""
        of = self.offset_free
        of.predict = lambda x0, u, w, h: self.predictor.predict(x0, np.atleast_2d(u), w, h,
                                                                self.p_m)
        if self.net is not None:
            f_aug, f = self.net.augment(self.model), self.model.f
            of.rate_correction = lambda x, u, w: (np.array(f_aug(x, u, w, self.p_m))
                                                  - np.array(f(x, u, w))).reshape(-1)

    def _reset_run(self, t0: float) -> None:
        self.t0 = self.t_last = self.t_plan = self.t_next = t0
        self.u_now = self.schedule.reference(t0)[1].copy()
        self.plan = None            # Solution being applied, or None (fallback window)
        self.warm = None            # last successful Solution (for warm start)
        self.window: list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = []
        self.history: list[tuple[np.ndarray, np.ndarray]] = []   # training batches of past windows
        self.x_start = None
        self.u_applied: list[np.ndarray] = []   # commands held over the window's intervals
        self._t_out = None                       # time of the last command
        self._checked_step = False
        self.solve_times: list[float] = []
        self.q_used: list[np.ndarray] = []       # scheduled diagonals of Q, per solve
        self.iterations: list[int] = []
        self.failures = 0
        # per ended window: (t, error of the model used, error of the reference model alone,
        # Ts x RMS of the scaled true defect over the window's samples)
        self.windows_log: list[tuple[float, float, float, float]] = []
        # with a gate, per ended window: (t, the network's own error, the zero network's error,
        # the gain the window was flown with)
        self.gate_log: list[tuple[float, float, float, float]] = []
        self.losses: list[tuple[float, float]] = []

    def _structure(self, key: str) -> bool:
        """defect_linear / defect_anchored: the setting, or (None) on unless the paper's update."""
        value = self.p(key)
        return self.p("defect_update") != "paper" if value is None else bool(value)

    def _targets(self) -> str:
        """defect_targets: the setting, or (None) "states" unless the paper's update."""
        value = self.p("defect_targets")
        if value is None:
            return "rates" if self.p("defect_update") == "paper" else "states"
        return str(value)

    def _network(self) -> DefectNetwork | None:
        if not self.p("adaptive"):
            return None
        anchored, offset = self._structure("defect_anchored"), None
        if anchored:   # i = (xdot[X], x, u) at the reference: rates 0, x_ref, u_ref
            _, x_idx = _indices(self.model, self.p("defect_states"), self.p("xdot_inputs"))
            offset = np.concatenate([np.zeros(len(x_idx)),
                                     vector(self.p("x_ref"), self.model.nx, "x_ref", 0.0),
                                     vector(self.p("u_ref"), self.model.nu, "u_ref", 0.0)])
        return DefectNetwork.for_model(
            self.model, defect_states=self.p("defect_states"), xdot_inputs=self.p("xdot_inputs"),
            hidden=int(self.p("defect_hidden")), seed=int(self.p("seed")),
            learning_rate=float(self.p("defect_learning_rate")), clip=self.p("clip"),
            input_scale=self.p("defect_input_scale"), output_scale=self.p("defect_output_scale"),
            defect_bound=self.p("defect_bound"), linear=self._structure("defect_linear"),
            anchored=anchored, input_offset=offset)

    def _lqr(self, t0: float):
        """LQR gain K (nu, nx) and CARE solution S (nx, nx) of the reference model linearised at
        the reference at t0 and w_ref; (None, None) when neither fallback nor terminal weight
        needs them."""
        needed = (self._fallback is None and self.p("fallback") == "lqr") \
            or self.p("terminal_weight") == "lqr"
        if not needed:
            return None, None
        m = self.model
        w_ref = vector(self.p("w_ref"), m.nw - self._nd, "w_ref", default=0.0)
        w_ref = np.concatenate([w_ref, np.zeros(self._nd)])     # d_hat = 0 at t0
        x_ref, u_ref = self.schedule.reference(t0)
        try:
            return lqr_design(m, self.Q, self.R, x_ref, u_ref, w_ref)
        except ValueError as e:
            raise ValueError(f"component '{self.name}': {e}; use fallback = 'hold'") from None

    @property
    def _nd(self) -> int:
        """Number of observer disturbances appended to w (0 without the observer)."""
        return 0 if self.offset_free is None else self.offset_free.Bd.shape[1]

    # --- measurements -------------------------------------------------------------------------
    def _measure(self, t: float):
        return self.measurement.measure(t, self.inputs, self.u_now)

    # --- life cycle ---------------------------------------------------------------------------
    def init_outputs(self, t0: float) -> None:
        self.fallback.observe(t0, None, self.inputs)
        x, _, w = self._measure(t0)
        if self.state_samples is not None:
            self.state_samples.observe(x)
        self.u_now = np.asarray(self.actuation.reset(t0, x), float).copy()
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
        self.fallback.observe(t, h, self.inputs)
        x, xd, w = self._measure(t)
        if self._t_out is not None and t > self._t_out + eps:
            # the plant's rates at t were produced under the command held over [t - h, t)
            self._add_sample(x, xd, w, h)
        self.t_last = t
        if t >= self.t_next - eps:
            self._end_window(t, x, h)
            self._new_window(t, x, w)
        self._write_outputs(t, x)

    def _add_sample(self, x, xd, w, h):
        """One training sample (x, xdot, u held over [t - h, t), w) into the window; with
        defect_targets = "states" the rates come from the states (controllers/mpc/state_targets)."""
        u = self.u_now.copy()
        if self.state_samples is not None:
            pair = self.state_samples.sample(x, u, w, h)
            if pair is None:
                return
            x, xd = pair
        self.window.append((x, xd, u, w))

    def _one_step(self, x0, u, w, h):
        """The reference model's state after one step of h (s) from x0 under u (network off)."""
        zero = None if self.net is None else np.zeros(self.net.n_params)
        return self.predictor.predict(x0, np.atleast_2d(u), w, h, zero)

    # --- one steering window ------------------------------------------------------------------
    def _end_window(self, tm, x, h):
        if self.x_start is not None and self.u_applied:
            self._log_prediction(tm, x, h)
        if self.net is not None and self.window:   # learning step on the window (Eqs. 6-8)
            X, Xd, U, W = (np.array(c) for c in zip(*self.window))
            samples = self.net.samples(X, Xd, U, W)
            if self.train_filter is not None:   # only rows after the filter's start-up
                samples = self.train_filter(*samples, h=h)
                samples = tuple(s[self.train_filter.settled] for s in samples)
            if len(samples[0]) and self.updater is not None:   # recursive: newest samples
                loss = self.updater.step(samples)
                if math.isfinite(loss):
                    self.losses.append((tm, loss))
            elif len(samples[0]):
                self.history.append(samples)
                self.history = self.history[-int(self.p("training_windows")):]
                I = np.vstack([s[0] for s in self.history])
                T = np.vstack([s[1] for s in self.history])
                loss = self.net.train_step((I, T), iterations=int(self.p("defect_iterations")))
                if math.isfinite(loss):
                    self.losses.append((tm, loss))
            self.p_m = self._used_params()   # trained or not, the gate's gain may have changed
        self.window = []

    def _used_params(self) -> np.ndarray:
        """The network parameters the NLP and the predictions use: the network's own, or with a
        gate its output layer times the gate's gain."""
        if self.gate is None:
            return self.net.params
        return gated_params(self.net, self.net.params, self.gate.gain)

    def _log_prediction(self, tm, x, h):
        """One-window prediction errors of the model used and of the reference model alone;
        with a gate also the network's own (its parameters from before it trains on this window:
        prequential), which updates the gate."""
        m, predict = self.model, self.predictor.predict
        U = np.array(self.u_applied)
        e = (predict(self.x_start, U, self.w_start, h, self.p_m) - x) / m.x_scale
        if self.net is None:
            e0, size = e, float("nan")
        else:
            zero = np.zeros(self.net.n_params)
            e0 = (predict(self.x_start, U, self.w_start, h, zero) - x) / m.x_scale
            if self.gate is not None:
                g = self.gate.gain
                e_net = e if g == 1.0 else \
                    (predict(self.x_start, U, self.w_start, h, self.net.params) - x) / m.x_scale
                r_net, r0 = _rms(e_net), _rms(e0)
                if math.isfinite(r_net) and math.isfinite(r0):
                    self.gate_log.append((tm, r_net, r0, g))
                    self.gate.update(r_net, r0, e0)
            size = self.predictor.defect_size(self.window, self.Ts)
        if np.all(np.isfinite(e)) and np.all(np.isfinite(e0)):
            self.windows_log.append((tm, _rms(e), _rms(e0), size))

    def _new_window(self, tm, x, w):
        xr, ur = self.schedule.reference(tm)
        warm = None
        if self.warm is not None:
            warm = self.problem.shift(self.warm, int(round((tm - self.t_warm) / self.dt)))
        q = None
        if self.weights is not None:
            q = np.asarray(self.weights(tm, x), float)
            self.q_used.append(q)
        sol = self.problem.solve(x, w, xr, ur, self.u_now, self.p_m, warm=warm, q=q)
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

    def _plan_u(self, plan, t0, tm):
        k = int(math.floor((tm - t0) / self.dt + 1e-9))
        return plan.u[k] if 0 <= k < self.N else None

    def _write_outputs(self, tm, x):
        new_interval = self._t_out is None or tm > self._t_out + 1e-9 * max(1.0, abs(tm))
        if self.plan is not None:
            k = int(math.floor((tm - self.t_plan) / self.dt + 1e-9))
            u = self.plan.u[min(max(k, 0), self.N - 1)]
        else:
            xr, ur = self.schedule.reference(tm)
            plan_u = None if self.warm is None else self._plan_u(self.warm, self.t_warm, tm)
            u = self.fallback.action(FallbackContext(tm, x, self.u_now, plan_u, xr, ur))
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
        self.outputs.update(self.actuation.outputs(tm, x, u))
        if self.offset_free is not None:
            self.outputs.update(self.offset_free.outputs())
        if self.windows_log:
            self.outputs["prediction_error"] = self.windows_log[-1][1]

    # --- metrics ------------------------------------------------------------------------------
    def metrics(self) -> dict[str, Any]:
        """Solver figures and prediction errors (``cosim.controllers.mpc.run_metrics``)."""
        return nmpc_metrics(self)
