"""The run metrics of an ``NMPCController`` (``metrics()``): solver figures, the prediction errors
of the first and last fifth of the run, the gate's gains and the training losses.

Keys: n_solves, solver_failures, solver_rescues (rti also rti_rejected, rti_extra_iterations; with
accept_kkt rti_kkt_median / rti_kkt_p95, the KKT residual after the first step, and with
accept_hessian = "exact" rti_indefinite, rti_contraction_accepted), solve_time_median_ms,
solve_time_p95_ms, mean_iterations, prediction_error_first / _last (RMS over windows ending in the
first / last fifth of the run), prediction_error_untrained_last (same windows, reference model
alone), with a gate prediction_error_network_last (same windows, the network's own prediction,
used or not), gate_gain_mean / gate_gain_mean_last (the gain the windows were flown with: whole
run / last fifth) and gate_open_fraction (windows with g > 0), q_scaled_mean_<state> (with
scheduled weights: the mean over the solves of each weight times x_scale^2), their ratios to the
error a defect of the measured size makes over one window (``*_rel``, see ``metrics``),
training_loss_first / _last.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np


def nmpc_metrics(c) -> dict[str, Any]:
    """Metrics of an ``NMPCController`` ``c`` after its run: solver figures and the prediction
    errors of the first / last fifth of the run.

    ``prediction_error_untrained_last``: the same last-fifth windows predicted by the
    reference model alone (the zero network), so that ``prediction_error_last`` /
    ``prediction_error_untrained_last`` measures what the network learned on the same data.
    ``*_rel``: each divided by Ts x RMS of the scaled true defect (xdot_meas - f(x, u, w)) /
    x_scale over those windows' samples (the end-of-window error the unmodelled rates
    would make, to first order); adaptive runs only.
    """
    st = np.array(c.solve_times) * 1e3
    out: dict[str, Any] = {
        "n_solves": len(st),
        "solver_failures": int(c.failures),
        "solver_rescues": c.problem.rescues,
        **{f"rti_{k}": v for k, v in getattr(c.problem, "rti_counts", {}).items()},
        "solve_time_median_ms": float(np.median(st)) if st.size else float("nan"),
        "solve_time_p95_ms": float(np.percentile(st, 95)) if st.size else float("nan"),
        "mean_iterations": float(np.mean(c.iterations)) if c.iterations else float("nan"),
    }
    if c.q_used:     # mean scheduled weights, on x / x_scale (as q_scaled)
        qm = np.mean(c.q_used, axis=0) * np.asarray(c.model.x_scale, float) ** 2
        out.update({f"q_scaled_mean_{s}": float(v)
                    for s, v in zip(c.model.state_names, qm)})
    log = np.array(c.windows_log, float).reshape(-1, 4)
    first, last = _fifths(log[:, 0], c.t0, c.t_last)
    out["prediction_error_first"] = _rms(log[first, 1])
    out["prediction_error_last"] = _rms(log[last, 1])
    if c.net is not None:
        out["prediction_error_untrained_last"] = _rms(log[last, 2])
        size = _rms(log[last, 3])
        ok = math.isfinite(size) and size > 0
        out["prediction_error_last_rel"] = out["prediction_error_last"] / size if ok else math.nan
        out["prediction_error_untrained_last_rel"] = \
            out["prediction_error_untrained_last"] / size if ok else math.nan
    if c.gate_log:
        gl = np.array(c.gate_log, float)
        _, glast = _fifths(gl[:, 0], c.t0, c.t_last)
        out["prediction_error_network_last"] = _rms(gl[glast, 1])
        out["gate_gain_mean"] = float(np.mean(gl[:, 3]))
        out["gate_gain_mean_last"] = float(np.mean(gl[glast, 3])) if glast.any() else math.nan
        out["gate_open_fraction"] = float(np.mean(gl[:, 3] > 0))
    if c.losses:
        loss = np.array(c.losses)
        lf, ll = _fifths(loss[:, 0], c.t0, c.t_last)
        mean = lambda v: float(np.mean(v)) if v.size else float("nan")  # noqa: E731
        out["training_loss_first"], out["training_loss_last"] = mean(loss[lf, 1]), mean(loss[ll, 1])
    return out


def _rms(v: np.ndarray) -> float:
    """Root mean square of v (nan when v is empty)."""
    v = np.asarray(v, float)
    return float(np.sqrt(np.mean(v ** 2))) if v.size else float("nan")


def _fifths(t: np.ndarray, t0: float, t1: float) -> tuple[np.ndarray, np.ndarray]:
    """Boolean masks of the times t in the first / last fifth of [t0, t1]."""
    span = max(t1 - t0, 1e-12)
    return t <= t0 + span / 5 + 1e-12, t >= t1 - span / 5 - 1e-12
