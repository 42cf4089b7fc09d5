"""Wind-turbine physics: parameter sets (params), modal structure (structure), blade-element
momentum aerodynamics (bem), the comprehensive plant (plant), the reduced model (reduced) and steady
operating points (operating)."""

from .params import turbine_params  # noqa: E402
from .reduced import reduced_model  # noqa: E402

__all__ = ["turbine_params", "reduced_model"]
