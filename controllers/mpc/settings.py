"""The NMPC's scenario keys (``NMPCSettings``: one dataclass field per key, with unit and doc;
the docs' settings tables are generated from it) and the helpers that read them.

``NMPCSettings`` = ``_NMPCCore`` (the NMPC's own keys, after the reduced-model keys of
``cosim.controllers.model_keys``) + the disturbance observer's (``cosim.controllers.
disturbance_observer.ObserverSettings``).  ``parse_settings(cls, name, parameters)`` checks a
component's parameters (InputError on bad input); ``multiple_of`` the window / grid ratios.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from cosim.controllers.disturbance_observer import ObserverSettings
from cosim.controllers.model_keys import ModelKeys
from cosim.core.settings import parse, setting

Vec = list[float] | None
Mat = list[float] | list[list[float]] | float | None


@dataclass
class _NMPCCore(ModelKeys):
    """The NMPC's own keys (``NMPCSettings`` adds the disturbance observer's after them)."""

    prediction_window: float = setting(1.0, unit="s", min=0.0, doc="prediction horizon Tp")
    control_horizon: float | None = setting(None, unit="s", doc="control horizon Tc (None: Tp)")
    steering_window: float = setting(0.02, unit="s", min=0.0,
                                     doc="re-solve period Ts, a multiple of the component step")
    grid_step: float | None = setting(None, unit="s", doc="NLP grid step dt (None: Ts)")
    q: Mat = setting(None, doc="state weight Q: diagonal (nx) or matrix (None: identity)")
    r: Mat = setting(None, doc="control weight R: diagonal (nu) or matrix (None: identity)")
    x_ref: Vec = setting(None, doc="state reference, nx values in model units (None: zeros)")
    u_ref: Vec = setting(None, doc="control reference, nu values (None: zeros)")
    w_ref: Vec = setting(None, doc="disturbance at which the LQR is designed (None: zeros)")
    terminal_weight: str | Mat = setting(None, doc="terminal weight P: 'lqr' (CARE solution), "
                                         "a diagonal or matrix (None: none)")
    solver: str = setting("sqp", choices=("sqp", "ipopt", "rti", "fatrop"),
                          doc="NLP solver: CasADi sqpmethod, IPOPT, real-time iterations "
                          "(one Gauss-Newton QP step per solve from the shifted solution, "
                          "cosim.controllers.mpc.rti), fatrop on the explicit-stage form "
                          "(cosim.controllers.mpc.stage_problem)")
    solver_options: dict = setting({}, doc="CasADi nlpsol / sqpmethod options; rti: a table "
                                   "rti (qpsol, qpsol_options, steps, tol, rescue, condense, "
                                   "accept, accept_tol, accept_steps, accept_kkt, accept_hessian, accept_indefinite, bound_push, "
                                   "guard, rescue_jit) and ipopt (its rescue solver's options)")
    jit: bool = setting(False, doc="compile the NLP functions to C (gcc, cached by content "
                        "in $COSIM_JIT_CACHE or ~/.cache/cosim/jit)")
    warm_start: str = setting("primal", choices=("primal", "primal-dual"),
                              doc="warm start from the shifted solution, or from it and its "
                              "shifted multipliers (IPOPT's warm_start_init_point)")
    max_iter: int | None = setting(None, min=1, doc="iteration limit per solve (None: solver's)")
    time_budget_s: float | None = setting(None, unit="s", doc="wall time after which a solve "
                                          "counts as failed (None: no limit)")
    fallback: str = setting("lqr", choices=("lqr", "hold"), doc="control after a failed solve")
    adaptive: bool = setting(False, doc="train the defect network on-line (Eqs. 6-8)")
    defect_hidden: int = setting(8, min=1, renamed_from="hidden",
                                 doc="hidden neurons Nh of the defect network")
    defect_linear: bool | None = setting(
        None, doc="a linear term L' i_n beside the network's hidden layer (functional link; "
        "cosim.controllers.defect_network); None: on unless defect_update = 'paper'")
    defect_anchored: bool | None = setting(
        None, doc="the network's defect is zero at the reference (x_ref, u_ref): no bias, a "
        "constant defect is left to the disturbance observer (cosim.controllers."
        "defect_network); None: on unless defect_update = 'paper'")
    defect_learning_rate: float = setting(0.05, min=0.0, renamed_from="learning_rate",
                                          doc="steepest-descent step eta_m of the defect network (Eq. 8)")
    defect_states: list[str] | None = setting(None, doc="states whose rates the network "
                                              "corrects (None: all)")
    xdot_inputs: list[str] | None = setting(None, doc="states whose rates enter the network "
                                            "(None: states not in defect_states)")
    defect_input_scale: Vec = setting(None, renamed_from="input_scale",
                                      doc="defect network input scales (None: the model's scales)")
    defect_output_scale: Vec = setting(None, renamed_from="output_scale",
                                       doc="defect network output scales (None: the model's scales)")
    defect_bound: Vec | float = setting(None, doc="smooth bound on |defect| (None: none)")
    clip: float | None = setting(10.0, doc="largest gradient norm of a training step")
    defect_update: str = setting("rls", choices=("paper", "rls", "nlms"),
                                 doc="how the network learns: the paper's steepest-descent "
                                 "steps (Eqs. 6-8: defect_learning_rate, clip, defect_iterations, "
                                 "training_windows), or recursive least squares / normalised "
                                 "LMS on its output layer, each sample once "
                                 "(cosim.controllers.defect_update)")
    defect_targets: str | None = setting(
        None, choices=("rates", "states"), doc="what the network learns from: the "
        "measured rates der_<state> (the paper's Eq. 6), or the measured states alone through "
        "the reference model's one-step prediction error (cosim.controllers.mpc."
        "state_targets; no der_<state> input needed); None: states unless defect_update = "
        "'paper'")
    rls_forgetting: float = setting(1.0, min=0.0, doc="rls: forgetting factor in (0, 1]")
    rls_p0: float = setting(3.0, min=0.0, doc="rls: initial covariance p0 (prior weight 1/p0; "
                            "benchmarks/records/adaptation: 1e4 loses a pendulum, 100 "
                            "over-fits the first samples)")
    nlms_step: float = setting(0.5, min=0.0, doc="nlms: normalised step in (0, 2)")
    defect_iterations: int = setting(1, min=1, renamed_from="train_iterations",
                                     doc="training steps of the defect network per steering window")
    training_windows: int = setting(1, min=1, doc="past windows in each training batch")
    seed: int = setting(0, doc="seed of the network's random input weights")
    train_lowpass: float = setting(0.0, unit="rad/s", min=0.0, doc="Butterworth low-pass "
                                   "corner on the training inputs and targets (0: off; "
                                   "no training before the filter has settled; "
                                   "cosim.controllers.mpc.sample_filter)")
    train_lowpass_order: int = setting(2, min=1, doc="order of the train_lowpass filter")
    gate_windows: int = setting(0, min=0, doc="validation gate on the network's correction: "
                                "the last N windows of its prequential one-window error against "
                                "the zero network's (0: off; cosim.controllers.mpc.network_gate)")
    gate_ratio: list[float] | float = setting(
        [0.7, 0.85], doc="gate: error ratio at or below which the correction is used in full "
        "and at or above which it is not (linear between); one number: a hard switch")
    gate_test: str = setting("prediction", choices=("prediction", "bias"), doc="gate: "
                             "'prediction' compares the network's one-window error with the "
                             "reference model's (gate_ratio); 'bias' opens for a systematic "
                             "reference-model error (t statistic of its mean, gate_bias_t)")
    gate_bias_t: list[float] = setting([4.0, 6.0], doc="gate_test = 'bias': t statistic at or "
                                       "below which the correction is off, at or above which "
                                       "it is used in full (linear between)")


@dataclass
class NMPCSettings(ObserverSettings, _NMPCCore):
    """Scenario keys of ``NMPCController`` (``components.<name>.parameters``); the observer's
    (``disturbance_observer`` ...): cosim.controllers.mpc.offset_free."""


def multiple_of(T, dt, name, dt_name) -> int:
    """T / dt as an integer; ValueError naming both settings when T is not a positive multiple."""
    n = T / dt
    if abs(n - round(n)) > 1e-6 * max(1.0, n) or round(n) < 1:
        raise ValueError(f"{name} ({T} s) must be a positive multiple of {dt_name} ({dt} s)")
    return int(round(n))


def parse_settings(cls: type, name: str, parameters: dict) -> Any:
    """The settings ``cls`` of component ``name`` from its parameters (InputError on bad input),
    for applications that need them before calling ``NMPCController.__init__``."""
    return parse(cls, parameters, where=f"components.{name}.parameters")
