"""Rotorcraft continued take-off application: the planning OCP (``planner``), tracking on the plant
FMU (``tracking``) and the plan/track/adapt procedure run by ``cosim run`` (``procedure``)."""
