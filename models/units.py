"""Unit names of the models' variables (FMI/Modelica spelling: ``N.m``, ``m/s2``; ``1`` for a
dimensionless quantity), shared by the plant FMUs (``cosim.fmus``) and the model-based
controllers.  The unit arithmetic itself lives in ``cosim.core.units``; this module only names the
unit of a time derivative, so that a model declares the units of its states once."""
from __future__ import annotations

#: unit -> unit of its time derivative
_RATES = {"m": "m/s", "m/s": "m/s2", "rad": "rad/s", "rad/s": "rad/s2", "W": "W/s",
          "N.m": "N.m/s", "N": "N/s", "1": "1/s"}


def rate(unit: str) -> str:
    """The unit of the time derivative of a quantity in ``unit`` ('' if not listed)."""
    return _RATES.get(unit, "")


def rates(units: dict[str, str], prefix: str = "der_") -> dict[str, str]:
    """``{prefix + name: rate(unit)}`` for every listed variable with a known rate."""
    return {prefix + name: rate(u) for name, u in units.items() if rate(u)}
