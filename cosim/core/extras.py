"""The optional engines and the extra that installs each: a missing one is one line.

The core (``pip install .``) runs FMUs, the bundled pendulum and every controller; the engines
come with extras: ``[mujoco]`` (MuJoCo plants, ``cosim wrap mujoco``), ``[exudyn]`` (the flexible
NREL 5-MW), ``[cluster]`` (sweeps on dask.distributed, with the dashboard), ``[turbulence]``
(pyconturb wind fields), ``[fmi3]`` (pythonfmu3: FMI 3.0 controller exports), ``[all]`` the
engines.  ``missing_extra(exc)`` turns the
``ModuleNotFoundError`` of a missing engine into that line (None for any other module).
"""
from __future__ import annotations

#: top-level module -> the extra that installs it
EXTRAS = {"mujoco": "mujoco", "exudyn": "exudyn", "dask": "cluster", "distributed": "cluster",
          "bokeh": "cluster", "pyconturb": "turbulence", "pythonfmu3": "fmi3"}


def missing_extra(exc: BaseException) -> str | None:
    """One line naming the extra to install when ``exc`` is the import of a missing engine."""
    if not isinstance(exc, ModuleNotFoundError) or not exc.name:
        return None
    top = exc.name.split(".")[0]
    extra = EXTRAS.get(top)
    if extra is None:
        return None
    return (f"this needs '{top}', which comes with the [{extra}] extra: "
            f"pip install \"cosim-adaptive[{extra}]\" (in a checkout: pip install \".[{extra}]\")")
