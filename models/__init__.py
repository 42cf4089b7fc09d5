"""Physics of the bundled systems, written once (CasADi expressions) and shared by plants and
cosim.controllers.  ``reduced_model(name, **params)`` finds a system's ``ReducedModel`` by name."""
from __future__ import annotations

import importlib

#: model name -> "module:function" returning a cosim.models.reduced.ReducedModel
REDUCED_MODELS: dict[str, str] = {
    "pendulum": "cosim.models.pendulum:reduced_model",
    "nrel5mw": "cosim.models.turbine.reduced:reduced_model_nrel5mw",
    "windpact15": "cosim.models.turbine.reduced:reduced_model_windpact15",
    "rotorcraft": "cosim.models.rotorcraft.longitudinal:reduced_model",
}


def reduced_model(name: str, **params):
    """The named reduced model; ``params`` go to its factory.  ValueError for an unknown name."""
    try:
        target = REDUCED_MODELS[name]
    except KeyError:
        raise ValueError(
            f"unknown model '{name}'; known: {', '.join(sorted(REDUCED_MODELS))}"
        ) from None
    module, func = target.split(":")
    return getattr(importlib.import_module(module), func)(**params)
