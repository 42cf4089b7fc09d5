"""Unit names of the models' variables (FMI/Modelica spelling: ``N.m``, ``m/s2``; ``1`` for a
dimensionless quantity), shared by the plant FMUs (``cosim.fmus``) and the model-based
controllers.  The unit arithmetic, the unit of a time derivative (``rate``) included, lives in
``cosim.core.units`` (where the FMI layer takes it from too); ``rate`` and ``rates`` are
re-exported here, so that a model declares the units of its states once."""
from __future__ import annotations

from cosim.core.units import rate, rates

__all__ = ["rate", "rates"]
