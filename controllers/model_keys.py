"""The two keys every model-based controller (lqr, nmpc, neural) takes first: which reduced model,
and the keyword parameters of its factory.  One dataclass, so the names and docs are the same in
every settings table."""
from __future__ import annotations

from dataclasses import dataclass

from cosim.core.settings import setting


@dataclass
class ModelKeys:
    """``model`` and ``model_parameters`` (see ``cosim.models.reduced_model``)."""

    model: str = setting("pendulum", doc="reduced model: a name of the entry-point group "
                         "cosim.reduced_models ('fmu': linearised from the plant FMU, "
                         "cosim.models.fmu_reduced) or 'path/to/file.py:function'")
    model_parameters: dict = setting({}, doc="keyword parameters of the reduced model's factory "
                                     "(model 'fmu': fmu, states, inputs, parameters, about)")
