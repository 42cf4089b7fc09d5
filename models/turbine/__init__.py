"""Wind-turbine physics: parameter sets (params), modal structure (structure), blade-element
momentum aerodynamics (bem), the comprehensive plant (plant) and the reduced model (reduced)."""
