"""Real-time neural control (Bottasso et al. 2006, Sec. "Solution of Model Predictive Control
Problem", Eqs. 9-16), generic over any ``cosim.models.reduced.ReducedModel``.

Control law on the prediction window tau in [0, Tp] (Eqs. 9, 10, 16):

    u(tau) = u_ref(tau) + sum_k phi_k(tau) u_NN_k(x0, p_c)

- u_ref(tau) = u* - K (x(tau) - x*): the LQR of the reduced model linearised at (x*, u*),
  applied along the predicted trajectory (the reference controller of the paper);
- phi_k: linear hat functions on ``n_nodes`` equally spaced nodes over [0, Tp] (default;
  ``shape = "constant"`` gives piecewise-constant ones), see ``cosim.controllers.shape_functions``;
- u_NN(x0, p_c): one-hidden-layer tanh network of the normalised measured state
  (x0 - x*)/x_scale (and the disturbances w) giving the n_nodes nodal values per control,
  scaled by u_scale.  Its output weights start at zero, so before any learning u = u_ref exactly
  (no pre-training).  Without biases (default) u_NN(x*) = 0: the reference equilibrium is kept.

Discretisation: the window is a fixed grid of N = round(Tp / grid_step) steps of h; on step k the
control is held at u_k = u_ref(x_k) + U_NN Phi[k], the state is advanced by one classical RK4
step of the (adaptive) reduced model x_{k+1} = Psi(x_k, u_k), and the window cost is
J = sum_k h [(x_k - x*)' Q (x_k - x*) + (u_k - u*)' R (u_k - u*)]  (Eq. 2).

One update (per control step, ``iterations_per_step`` times) is ONE compiled CasADi Function
call that does the three steps of the paper:
  1. forward sweep, Eq. 12: x_{k+1} = Psi(x_k, u_k), x_0 = measured state (mapaccum);
  2. backward co-state sweep, Eq. 13: lambda_N = 0 (Eq. 13b),
     lambda_k = dL_k/dx_k + (dPsi/dx_k)' lambda_{k+1}  (the discrete adjoint of the RK4 grid;
     dPsi/dx includes the closed-loop -K of u_ref; lambda_k -> lambda(t_k) of Eq. 13a as h -> 0);
  3. transversality violation, Eq. 15: J_pc = sum_k (dv_k/dp_c)' (dL_k/du_k + (dPsi/du_k)'
     lambda_{k+1}) (exact gradient of the discrete window cost), and the steepest-descent step
     of Eq. 14, p_c <- p_c - eta J_pc, its length capped at ``max_step`` (a trust region that
     keeps a large eta from diverging on the first, largest gradients).
||J_pc|| at the p_c the update starts from (the network as it arrives at a new state) is the
output ``transversality_norm``; at the p_c after the update (the violation left in the control
actually sent) ``transversality_norm_applied``.  ``step_rule = "cauchy"`` replaces the fixed eta
by eta g'g / g'Hg (g = J_pc, Hg by forward-mode AD through the sweeps): the exact minimiser of
the window cost's quadratic model along the steepest-descent line, so that a few iterations per
sample converge whatever the state's size (it costs about three sweeps per iteration).
Two options beyond the paper: ``normalized_step`` divides eta by (1e-4 + |i|^2), i the
normalised network input (the NLMS rule of adaptive filtering: the gradient and the curvature of
the window cost both scale with |x|^2, so a fixed eta stops learning as the state decays);
``terminal_weight = "lqr"`` adds (x_N - x*)' S (x_N - x*) to J, S the reference LQR's CARE
solution, and starts the co-state sweep from lambda_N = 2 S (x_N - x*) instead of 0 (Eq. 13b).
``v_max`` optionally bounds the control defect smoothly (|v| < v_max): with short windows the
finite-horizon optimum without terminal cost undoes the LQR and can destabilise the loop; the
bound keeps the reference LQR in charge of large deviations.  ``jit`` compiles the update
Function with the C compiler (about 3 s at setup; 5-10x faster steps).
A third: ``replay_states`` R > 0 trains the network after each update on the current and the
last R new states too, by an affine-projection step (``_project``): the per-sample update fits
the current state only and leaves the network's slope between states untrained, so on arrival
at the next state its output is no better than the zero network's; the projection fits the
recent states at once, so the network carries what it learnt one state (and ~0.1 s) ahead.

Defaults: one normalised step eta / (1e-4 + |i|^2), eta = 0.05, per sample (Eq. 14 with the NLMS
rule) inside the trust region max_step = 0.5, the control defect bounded to |v| < 0.3 u_scale
(``v_max_scale``), and a gate (``gate``): the correction is sent only where the window cost
predicted with it is below the reference LQR's alone by more than ``gate_margin`` (0.1 %) of it,
else u = u_ref (the network keeps learning).  The network's authority is a bounded, checked
perturbation of the stabilising reference LQR, so a wrong network (a model still learning, a
plant nobody tuned for) cannot take the loop far from the LQR's
(benchmarks/records/adaptation/README.md, session 11).  A non-finite update keeps the network
and sends u_ref (``on_divergence = "lqr"``).  ``variant = "paper"`` gives Eqs. 6-16 as printed
(``cosim.controllers.neural_variants``); the Fig. 6 scenario sets the faster Cauchy steps,
terminal cost and replay explicitly.

Adaptive reduced model (``adaptive = true``): the reference model is augmented by
``cosim.controllers.defect_network.DefectNetwork`` on the rates of ``defect_states`` (Eqs. 3-5),
trained every control step on the newest plant sample (x, der_x, u) by recursive least squares
on its output layer, with a linear term and anchored at the reference (``defect_update =
"rls"``, the default; ``cosim.controllers.defect_update``), or (``"paper"``) by steepest descent
on the defect error of the last ``defect_window`` samples (Eqs. 6-8) inside the same compiled
call as the control update; the prediction then uses the new p_m.  The inputs ``der_<state>``
(measured state rates) are then required.

The command sent to the plant is u(0) after the update, clipped to [u_min, u_max] (the window
problem itself is unconstrained, as in the paper).
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from cosim.controllers.defect_network import DefectNetwork, _indices
from cosim.controllers.defect_update import output_layer_update
from cosim.controllers.lqr import load_model
from cosim.controllers.model_keys import ModelKeys
from cosim.controllers.neural_defect import defect_trainer  # noqa: F401 (re-exported)
from cosim.controllers.neural_replay import ReplayTraining
from cosim.controllers.neural_variants import resolve_variant
from cosim.controllers.neural_window import NLMS_EPS, NeuralWindow, NodalNetwork  # noqa: F401 (re-exported)
from cosim.controllers.window_reference import reference_lqr
from cosim.core.component import ComponentError, PythonComponent
from cosim.core.settings import setting
from cosim.models.arrays import vector, weight_matrix
from cosim.models.reduced import ReducedModel
from cosim.models.units import rates


# --------------------------------------------------------------------------------------------
# the co-simulation component
# --------------------------------------------------------------------------------------------
def settle_time(times, values, fraction: float = 0.05):
    """First time after which ``values`` stays below ``fraction`` x its peak (None if the last
    value is still above; nan for an empty or all-zero record).  times, values: 1-D arrays."""
    t = np.asarray(times, float)
    y = np.abs(np.asarray(values, float))
    if y.size == 0 or not np.any(y > 0):
        return float("nan")
    above = np.nonzero(y >= fraction * np.max(y))[0]
    last = above[-1]
    if last == y.size - 1:
        return None
    return float(t[last + 1])


@dataclass
class NeuralSettings(ModelKeys):
    """Settings of ``NeuralController`` (the scenario's ``components.<name>.parameters``)."""

    q: list | None = setting(None, doc="diagonal (nx values) or full matrix of Q (default ones)")
    r: list | None = setting(None, doc="diagonal (nu values) or full matrix of R (default ones)")
    x_ref: list[float] | None = setting(None, doc="state set point, nx values (default zeros)")
    u_ref: list[float] | None = setting(None, doc="control at the set point (default zeros)")
    w_ref: list[float] | None = setting(None, doc="disturbances at the LQR linearisation point (default zeros)")
    prediction_window: float = setting(1.0, unit="s", doc="prediction window Tp")
    variant: str = setting("default", choices=("default", "paper"),
                           doc="'paper': Eqs. 9-16 as printed (fixes the keys of neural_variants.PAPER_FORM: no terminal cost, one fixed-eta step, no trust region, bound or replay); 'default': these settings' defaults")
    terminal_weight: str | None = setting("none", choices=("lqr", "none"),
                                          doc="'lqr': add x_N' S x_N, S the reference LQR's Riccati matrix; 'none': Eq. 2 as printed")
    grid_step: float = setting(0.02, unit="s", doc="RK4 grid step h of the window")
    reference_design: str = setting("auto", choices=("auto", "continuous", "discrete"),
                                    doc="reference LQR: 'continuous' (CARE, the paper), 'discrete' (ZOH at grid_step), 'auto' (continuous unless its sampled loop at grid_step is unstable; cosim.controllers.window_reference)")
    n_nodes: int = setting(6, min=1, doc="shape-function nodes per control")
    shape: str = setting("hat", doc="shape functions: 'hat' (linear) or 'constant'")
    hidden: int = setting(8, min=1, doc="hidden tanh neurons of the control network")
    network_bias: bool = setting(False, doc="biases in the control network")
    v_max: list[float] | None = setting(None, doc="smooth bound on the control defect |v| (units of u; none: v_max_scale x the model's u_scale)")
    v_max_scale: float = setting(0.3, min=0.0, doc="bound on |v| in units of the model's u_scale when v_max is not given (0: no bound)")
    learning_rate: float = setting(0.05, min=0.0, doc="eta of Eq. 14 (0: learning off)")
    normalized_step: bool = setting(True, doc="divide eta by (1e-4 + |i|^2), i the normalised network input (NLMS)")
    normalized_eps: float = setting(NLMS_EPS, min=0.0, doc="normalized_step: eps of eta / (eps + |i|^2) (|i|^2 below which the step stops growing; 1e-4: a state 1 % of x_scale)")
    iterations_per_step: int = setting(1, min=1, doc="steepest-descent steps per control step")
    step_rule: str = setting("fixed", choices=("fixed", "cauchy"),
                             doc="steepest-descent step length: 'fixed' (eta, or eta / |i|^2 with normalized_step) or 'cauchy' (eta x the exact minimiser along -J_pc of the window cost's quadratic model, g'g / g'Hg)")
    gate: bool = setting(True, doc="apply the network's correction only where the window cost predicted with it (on the adaptive model) is below the reference LQR's alone; else send the LQR's command")
    gate_margin: float = setting(0.001, min=0.0, doc="gate: the correction must lower the predicted window cost by more than this fraction of the LQR's")
    gate_cost: str = setting("window", choices=("window", "lqr_tail"), doc="the gate's cost: 'window' (the window cost J) or 'lqr_tail' (J plus the reference LQR's cost-to-go (x_N - x*)' S (x_N - x*) at the window's end)")
    max_step: float | None = setting(0.5, doc="bound on ||delta p_c|| per steepest-descent step (none: off)")
    replay_states: int = setting(0, min=0, doc="earlier measured states the network is also trained on after each update, by an affine-projection step on their transversality violations (0: off, the current state only, as the paper)")
    replay_stride: int = setting(1, min=1, doc="control steps between the states kept for the replay")
    replay_iterations: int = setting(1, min=1, doc="affine-projection steps per control step")
    replay_regularization: float = setting(1e-6, min=0.0, doc="delta of the affine projection, relative to the mean diagonal of G G' (damps the replay's weakest directions)")
    u_min: list[float] | None = setting(None, doc="command lower bounds (default the model's u_lb)")
    u_max: list[float] | None = setting(None, doc="command upper bounds (default the model's u_ub)")
    adaptive: bool = setting(False, doc="model-level defect network on (Eqs. 3-8)")
    defect_states: list[str] | None = setting(None, doc="states whose rates the defect corrects (default the last nx/2)")
    defect_hidden: int = setting(8, min=1, doc="hidden neurons of the defect network")
    defect_learning_rate: float = setting(0.3, min=0.0, doc="eta_m of the defect training (Eq. 8)")
    defect_update: str = setting("rls", choices=("paper", "rls", "nlms"),
                                 doc="how the defect network learns: 'paper' (Eqs. 6-8: steepest descent on the last defect_window samples, compiled into the update), 'rls' / 'nlms' (recursive least squares / normalised LMS on its output layer, each new sample once; cosim.controllers.defect_update); defect_learning_rate = 0 switches every form off")
    defect_linear: bool | None = setting(None, doc="a linear term beside the defect network's hidden layer (cosim.controllers.defect_network); None: on unless defect_update = 'paper'")
    defect_anchored: bool | None = setting(None, doc="the defect is zero at the reference (x_ref, u_ref): no bias (cosim.controllers.defect_network); None: on unless defect_update = 'paper'")
    rls_p0: float = setting(3.0, min=0.0, doc="rls: initial covariance p0 (prior weight 1/p0), as the NMPC's")
    rls_forgetting: float = setting(1.0, min=0.0, doc="rls: forgetting factor in (0, 1]")
    nlms_step: float = setting(0.5, min=0.0, doc="nlms: normalised step in (0, 2)")
    defect_window: int = setting(50, min=1, doc="plant samples (control steps) per training step (Eq. 6)")
    defect_iterations: int = setting(5, min=1, doc="training steps per control step")
    defect_input_scale: list[float] | None = setting(None, doc="defect input scales (default from x/u_scale)")
    defect_output_scale: list[float] | None = setting(None, doc="defect output scales (default DefectNetwork.for_model's)")
    on_divergence: str = setting("lqr", choices=("lqr", "error"), doc="a non-finite update (window cost or weights): 'lqr' keeps the network and sends the reference LQR's command (counted in the metric update_divergences); 'error' stops the run")
    seed: int = setting(0, doc="seed of the networks' random initial input weights")
    jit: bool | str = setting("auto", doc="compile the update with a C compiler: true, false or 'auto' (when gcc/cc is on PATH)")


class NeuralController(ReplayTraining, PythonComponent):
    """Neural model-predictive control (Eqs. 9-16) on a ``cosim.models.reduced`` model.

    Inputs: the model's state names (+ ``der_<state>`` when adaptive) and disturbance names.
    Outputs: the model's control names, ``transversality_norm`` (||J_pc||, Eq. 15, before the
    step), ``transversality_norm_applied`` (after it, the control sent),
    ``window_cost`` (J on the window before the update), ``update_time_ms`` (wall time of the
    step's work: defect training + the compiled update) and, when adaptive, ``defect_loss``
    (E of Eq. 6 on the sample buffer before the training step).

    Settings: ``NeuralSettings``; ``model`` is a name of the ``cosim.reduced_models`` group (built
    with ``model_parameters``) or, from Python, a ReducedModel instance; q, r are the diagonals (or
    full matrices) of the LQR and window cost weights; x_ref/u_ref/w_ref the regulation set
    point (default zeros); u_min/u_max the command bounds (default: the model's u_lb/u_ub).
    ``defect_states`` defaults to the last nx/2 states (the velocity rows of a mechanical model
    written as (q, qdot)); give it explicitly for other state orderings.
    """

    Settings = NeuralSettings

    def __init__(self, name: str, **parameters: Any):
        model = parameters.get("model")
        if isinstance(model, ReducedModel):  # from Python: the model object itself
            parameters = {**parameters, "model": model.name}
        super().__init__(name, **resolve_variant(parameters))
        self.model = load_model(model if isinstance(model, ReducedModel) else self.p("model"),
                                self.p("model_parameters"), f"component '{name}' (NeuralController)")
        m = self.model
        self.inputs = {s: 0.0 for s in m.state_names}
        self.inputs.update({d: 0.0 for d in m.disturbance_names})
        if self.p("adaptive"):
            self.inputs.update({f"der_{s}": 0.0 for s in m.state_names})
        self.outputs = {c: 0.0 for c in m.control_names}
        self.outputs.update(transversality_norm=0.0, transversality_norm_applied=0.0,
                            nodal_gradient_norm=0.0, nodal_gradient_norm_applied=0.0,
                            window_cost=0.0, update_time_ms=0.0)
        if self.p("adaptive"):
            self.outputs["defect_loss"] = 0.0
        # states and rates in, controls out: the model's units (diagnostics are unchecked)
        self.units = {**m.units, **rates({s: m.units[s] for s in m.state_names if s in m.units}),
                      "update_time_ms": "ms"}

    # --- life cycle ----------------------------------------------------------------------
    def setup(self, t0: float) -> None:
        m = self.model
        p = self.p
        self.x_ref = vector(p("x_ref"), m.nx, "x_ref", 0.0)
        self.u_ref = vector(p("u_ref"), m.nu, "u_ref", 0.0)
        self.w_ref = vector(p("w_ref"), m.nw, "w_ref", 0.0)
        self.Q = weight_matrix(np.ones(m.nx) if p("q") is None else p("q"), m.nx, "q")
        self.R = weight_matrix(np.ones(m.nu) if p("r") is None else p("r"), m.nu, "r")
        self.K, S, self.reference = reference_lqr(m, self.Q, self.R, self.x_ref, self.u_ref,
                                                  self.w_ref, float(p("grid_step")),
                                                  str(p("reference_design")))
        self.u_min = m.u_lb if p("u_min") is None else vector(p("u_min"), m.nu, "u_min", -np.inf)
        self.u_max = m.u_ub if p("u_max") is None else vector(p("u_max"), m.nu, "u_max", np.inf)
        if p("prediction_window") <= 0 or p("grid_step") <= 0:
            raise ValueError("prediction_window and grid_step must be positive")
        f, trainer = self._setup_defect()
        self._setup_window(f, trainer, S)
        R = int(p("replay_states"))
        # ring buffer of earlier measured states (x, w) for the replay; mask marks filled slots
        self._replay = ([np.zeros((m.nx, R)), np.zeros((m.nw, R)), np.zeros(R, bool)]
                        if R else [])
        self._replay_next, self._replay_count = 0, 0
        self.p_c = self.net.initial_params.copy()
        if R:  # the window cost's Hessian in the nodal values of the problem at rest (x*, u*);
            # pseudo-inverse: with fewer grid steps than nodes some nodal values do not act
            self._H_inv = np.linalg.pinv(np.array(self.window.nodal_hessian(
                self.x_ref, self.w_ref, self.p_c, self.p_m)))
        self.u_prev = self.u_ref.copy()
        self._x_last = None
        self._t_start = t0
        self._times: list[float] = []
        self._norms: list[float] = []
        self._update_ms: list[float] = []
        self._gate_log: list[float] = []    # 1 where the correction was applied
        self._divergences = 0               # non-finite updates answered by the LQR

    def _structure(self, key: str) -> bool:
        """defect_linear / defect_anchored: the setting, or (None) on unless the paper's update."""
        value = self.p(key)
        return self.p("defect_update") != "paper" if value is None else bool(value)

    def _setup_defect(self) -> tuple[ca.Function, ca.Function | None]:
        """The window's model f(x, u, w, p_m) and the compiled trainer of the paper's defect
        update (None without one); sets defect, p_m, the output-layer updater and the buffer."""
        m, p = self.model, self.p
        self.defect, self.defect_updater = None, None
        if not p("adaptive"):
            x, u, w = ca.SX.sym("x", m.nx), ca.SX.sym("u", m.nu), ca.SX.sym("w", m.nw)
            self.p_m = np.zeros(0)
            return ca.Function("f", [x, u, w, ca.SX.sym("p_m", 0)], [m.f(x, u, w)]), None

        states = p("defect_states")
        if states is None:
            states = m.state_names[m.nx // 2:]
        anchored, offset = self._structure("defect_anchored"), None
        if anchored:   # i = (xdot[X], x, u) at the reference: rates 0, x_ref, u_ref
            _, x_idx = _indices(m, states, None)
            offset = np.concatenate([np.zeros(len(x_idx)), self.x_ref, self.u_ref])
        self.defect = DefectNetwork.for_model(
            m, defect_states=states, hidden=int(p("defect_hidden")), seed=int(p("seed")) + 1,
            learning_rate=float(p("defect_learning_rate")),
            input_scale=p("defect_input_scale"), output_scale=p("defect_output_scale"),
            linear=self._structure("defect_linear"), anchored=anchored, input_offset=offset)
        f = self.defect.augment(m)
        self.p_m = self.defect.params.copy()
        self.defect_updater = output_layer_update(
            self.defect, str(p("defect_update")), forgetting=float(p("rls_forgetting")),
            p0=float(p("rls_p0")), eta=float(p("nlms_step")), where=f"component '{self.name}'")
        if self.defect_updater is not None:
            return f, None
        n = int(p("defect_window"))
        trainer = defect_trainer(self.defect, m, n, int(p("defect_iterations")), self.defect.clip)
        # ring buffer of the last n plant samples (x, der_x, u, w); mask marks filled slots
        self._buf = [np.zeros((m.nx, n)), np.zeros((m.nx, n)), np.zeros((m.nu, n)),
                     np.zeros((m.nw, n)), np.zeros((1, n))]
        self._buf_next = 0
        return f, trainer

    def _setup_window(self, f: ca.Function, trainer: ca.Function | None, S) -> None:
        """The control network ``net`` and the compiled window problem ``window``."""
        m, p = self.model, self.p
        bound = (vector(p("v_max"), m.nu, "v_max", 0) if p("v_max") is not None
                 else float(p("v_max_scale")) * np.asarray(m.u_scale, float)
                 if p("v_max_scale") > 0 else None)
        self.net = NodalNetwork(m.nx + m.nw, m.nu, int(p("n_nodes")), int(p("hidden")),
                                m.u_scale, bool(p("network_bias")), int(p("seed")), bound=bound)
        self.window = NeuralWindow(
            f, self.K, self.Q, self.R, self.x_ref, self.u_ref, m.x_scale,
            float(p("prediction_window")), float(p("grid_step")), str(p("shape")),
            int(p("n_nodes")), self.net, iterations=int(p("iterations_per_step")),
            max_step=None if p("max_step") is None else float(p("max_step")),
            jit=_use_jit(p("jit")),
            trainer=trainer, terminal_weight=S if p("terminal_weight") == "lqr" else None,
            normalized=bool(p("normalized_step")), step_rule=str(p("step_rule")),
            replay=int(p("replay_states")) + 1 if int(p("replay_states")) else 0,
            gate=bool(p("gate")), gate_margin=float(p("gate_margin")),
            nlms_eps=float(p("normalized_eps")),
            gate_terminal=S if p("gate_cost") == "lqr_tail" else None)

    def init_outputs(self, t0: float) -> None:
        self._control(t0, train=False)

    def step(self, t: float, h: float) -> None:
        # cosim's master steps a controller before the plant it reads (inputs at t, command
        # held over [t, t + h), recorded in the row of t): the update is stamped t
        self._control(t, train=True)

    # --- one control update --------------------------------------------------------------
    def _control(self, t: float, train: bool) -> None:
        m = self.model
        tic = time.perf_counter()
        x0 = np.array([self.inputs[s] for s in m.state_names], dtype=float)
        w = np.array([self.inputs[d] for d in m.disturbance_names], dtype=float)
        if not np.all(np.isfinite(x0)):
            raise ComponentError(f"non-finite state input at t = {t:g} s: {x0}")
        eta = float(self.p("learning_rate"))
        out = self._window_update(x0, w, eta, train)
        u0, p_c, norm, J, norm1, nodal, nodal1, on = out
        p_c = np.array(p_c).reshape(-1)
        u = np.clip(np.array(u0).reshape(-1), self.u_min, self.u_max)
        if not (np.all(np.isfinite(p_c)) and np.all(np.isfinite(u))):
            p_c, u, on = self._diverged(t, float(J), x0)
        self._gate_log.append(float(on))
        self.u_prev = u
        if train and self._replay and eta != 0.0:
            p_c = self._project(x0, w, p_c, eta)
            if not np.all(np.isfinite(p_c)):
                raise ComponentError(f"neural control: the replay's affine projection gave "
                                     f"non-finite weights at t = {t:g} s")
        self.p_c = p_c
        if train and self._replay and not np.array_equal(x0, self._x_last):
            self._remember(x0, w)
        self._x_last = x0
        ms = (time.perf_counter() - tic) * 1e3
        for name, val in zip(m.control_names, u):
            self.outputs[name] = float(val)
        diag = {"transversality_norm": norm, "transversality_norm_applied": norm1,
                "nodal_gradient_norm": nodal, "nodal_gradient_norm_applied": nodal1,
                "window_cost": J}
        for key, val in diag.items():   # a divergent update's keep their last finite values
            if np.isfinite(float(val)):
                self.outputs[key] = float(val)
        self.outputs["update_time_ms"] = ms
        self._times.append(t)
        self._norms.append(self.outputs["transversality_norm"])
        self._update_ms.append(ms)

    def _diverged(self, t: float, J: float, x0: np.ndarray):
        """A non-finite update: ComponentError (``on_divergence = "error"``) or the network kept
        as it was and the reference LQR's command sent, (p_c, u, 0)."""
        if self.p("on_divergence") == "error":
            raise ComponentError(
                f"neural control update diverged at t = {t:g} s (window cost {J:g}; "
                f"learning_rate {self.p('learning_rate')} or the defect network's too large?)")
        self._divergences += 1
        u = self.u_ref - np.asarray(self.K, float) @ (x0 - self.x_ref)
        return self.p_c, np.clip(u, self.u_min, self.u_max), 0.0

    def _window_update(self, x0: np.ndarray, w: np.ndarray, eta: float, train: bool):
        """The defect network's training on the newest plant sample (adaptive), then the
        compiled control update with the new p_m; ``NeuralWindow.update``'s outputs."""
        m = self.model
        if self.defect is None:
            return self.window.update(x0, w, self.p_c, self.p_m, eta)
        eta_m = float(self.p("defect_learning_rate"))
        # newest plant sample: state, measured rates, and the command held over the step
        # that produced them.  A state equal to the last one seen is not a new sample (a
        # master that steps the controller before the plant shows it the initial state
        # twice, the second time with rates computed before any command was applied).
        new = train and not np.array_equal(x0, self._x_last)
        xdot = (np.array([self.inputs[f"der_{s}"] for s in m.state_names], dtype=float)
                if new else None)
        if self.defect_updater is not None:   # rls / nlms on the output layer, sample once
            if new and eta_m != 0.0:
                E = self.defect_updater.step(self.defect.samples(x0, xdot, self.u_prev, w))
                self.p_m = self.defect.params.copy()
                if np.isfinite(E):   # nan: a non-finite sample, nothing learnt
                    self.outputs["defect_loss"] = float(E)
            return self.window.update(x0, w, self.p_c, self.p_m, eta)
        if new:
            j = self._buf_next
            for buf, val in zip(self._buf, (x0, xdot, self.u_prev, w, 1.0)):
                buf[:, j] = val
            self._buf_next = (j + 1) % self._buf[0].shape[1]
        *out, p_m, E = self.window.adaptive_update(x0, w, self.p_c, self.p_m, eta, *self._buf,
                                                   eta_m)
        self.p_m = np.array(p_m).reshape(-1)
        self.defect.params = self.p_m  # keep the DefectNetwork object current (predict())
        self.outputs["defect_loss"] = float(E)
        return out

    # --- metrics -------------------------------------------------------------------------
    def metrics(self) -> dict[str, Any]:
        if not self._times:
            return {}
        ms = np.array(self._update_ms[1:] or self._update_ms)  # first call may warm caches
        settle = settle_time(np.array(self._times) - self._t_start, self._norms)
        return {
            "update_time_median_ms": float(np.median(ms)),
            "update_time_p95_ms": float(np.percentile(ms, 95)),
            "transversality_settle_time": settle,
            "transversality_peak": float(np.max(self._norms)),
            "transversality_final": float(self._norms[-1]),
            "window_steps": self.window.N,
            "reference_design": self.reference,
            "correction_on_fraction": float(np.mean(self._gate_log)),
            "update_divergences": self._divergences,
        }




def _use_jit(value) -> bool:
    if isinstance(value, str):
        if value != "auto":
            raise ValueError(f"jit must be true, false or \"auto\", got '{value}'")
        import shutil

        return shutil.which("gcc") is not None or shutil.which("cc") is not None
    return bool(value)
