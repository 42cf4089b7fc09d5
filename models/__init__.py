"""Physics of the bundled systems, written once (CasADi expressions) and shared by plants and
controllers.  ``reduced_model(name, **params)`` finds a system's ``ReducedModel`` by name."""
from __future__ import annotations

import importlib

#: model name -> "module:function" returning a models.reduced.ReducedModel
REDUCED_MODELS: dict[str, str] = {
    "pendulum": "models.pendulum:reduced_model",
    "nrel5mw": "models.turbine.reduced:reduced_model_nrel5mw",
    "windpact15": "models.turbine.reduced:reduced_model_windpact15",
    "rotorcraft": "models.rotorcraft:reduced_model",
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
