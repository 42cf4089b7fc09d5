"""The FMI layer: the one place FMU instances are created.

- ``description``: reading a model description, the interface, declared feedthrough, variables;
- ``values``: variable types, checks and the grouped fmpy get/set calls;
- ``loading``: unpacking, instantiating, and containing pythonfmu's ``sys.path`` changes;
- ``pool``: one instance per run; pythonfmu instances reset (``fmi2Reset``) and reused per thread;
- ``component``: ``FMUComponent``, an FMU as a master component;
- ``cosimulation`` / ``model_exchange``: the CS and ME drivers;
- ``builder``: pythonfmu FMUs built (and cached) from slave scripts;
- ``inspect``: the ``cosim inspect`` command.
"""
from cosim.fmi.description import FMUInputError, describe_variables, read_description
from cosim.fmi.fmu_component import FMUComponent

__all__ = ["FMUComponent", "FMUInputError", "describe_variables", "read_description"]
