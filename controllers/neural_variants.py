"""Named forms of the real-time neural control algorithm (``NeuralSettings.variant``).

``variant = "paper"``: Bottasso et al. 2006, Eqs. 9-16 as printed -- the window cost of Eq. 2
without a terminal cost (co-states from lambda(t + Tp) = 0, Eq. 13b), ONE steepest-descent step
p_c <- p_c - eta J_pc per control step with a fixed eta (Eq. 14), no trust region, no bound on
the control defect, no gate, the network trained on the current state only, and the defect
network trained by the paper's steepest descent (Eqs. 6-8, ``defect_update = "paper"``).
``PAPER_FORM`` lists the settings this fixes; giving one of them a different value beside ``variant = "paper"`` is an
error rather than silently overridden.

``variant = "default"``: the settings' own defaults (see ``NeuralSettings``): eta = 0.05 in
normalised steps inside the trust region max_step = 0.5, the control defect bounded to 0.3
u_scale around the reference LQR, the gate on the correction, the defect network's RLS update.
Chosen by measurement on gymnasium's MuJoCo models (benchmarks/records/adaptation/README.md,
session 11: at or below the learning-off twin and the LQR in 20 of 22 cases) and six pendulum
cases (benchmarks/records/neural/README.md).
"""
from __future__ import annotations

from typing import Any

#: the settings ``variant = "paper"`` fixes, and their values (Eqs. 9-16 as printed)
PAPER_FORM: dict[str, Any] = {
    "terminal_weight": "none", "step_rule": "fixed", "iterations_per_step": 1,
    "replay_states": 0, "max_step": None, "normalized_step": False, "v_max_scale": 0.0,
    "gate": False, "defect_update": "paper", "on_divergence": "error",
}


def resolve_variant(parameters: dict[str, Any]) -> dict[str, Any]:
    """``parameters`` with the keys of ``PAPER_FORM`` set when ``variant == "paper"``.

    ValueError when one of them (or ``v_max``) is also given with another value."""
    if parameters.get("variant", "default") != "paper":
        return parameters
    clash = [k for k, v in parameters.items() if k in PAPER_FORM and v != PAPER_FORM[k]
             and not (k == "terminal_weight" and v is None)]
    if parameters.get("v_max") is not None:
        clash.append("v_max")
    if clash:
        raise ValueError(f"variant = \"paper\" (Eqs. 9-16 as printed) fixes {', '.join(sorted(clash))}: "
                         "remove them or use variant = \"default\"")
    return {**parameters, **PAPER_FORM}
