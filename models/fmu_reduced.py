"""Reduced models from the plant FMU itself: ``model = "fmu"`` of the lqr, nmpc and neural
controllers (registered as ``fmu`` in ``cosim.reduced_models``).

``reduced_model(fmu, states, inputs, parameters={}, about={})`` returns the ``ReducedModel`` of
the FMU linearised about an operating point: xdot = f0 + A (x - x0) + B (u - u0)
(``cosim.models.linear_model``).  Its states are named as the listed ``states`` (FMU outputs
such as ``hinge.q``) and its controls as the listed ``inputs`` (FMU inputs), so a scenario
connects ``"plant.hinge.q -> ctrl.hinge.q"`` and ``"ctrl.slider -> plant.slider"``.
``parameters`` overrides FMU parameters for the model only (the nominal plant the controller
believes); ``about`` = {name: value} is the operating point of states and inputs (default: the
FMU's initial state with those parameters, inputs at their start values, else 0).  Inputs
the model does not list are held at their start values.  Control bounds: the inputs' declared
``min``/``max`` unless ``u_min``/``u_max`` are given; units: their declared units; scales:
``linear_model.default_scales`` unless ``x_scale``/``u_scale`` are given.

The derivation depends on the FMU (each module documents its method and accuracy):
- made by ``cosim wrap mujoco`` (``resources/mujoco_model/manifest.json``): MuJoCo's own forward
  dynamics differentiated in process (``cosim.models.mujoco_linearization``);
- Model Exchange (FMI 2.0 or 3.0): the FMU's derivatives, by directional derivatives where it
  provides them, else central differences on set states (``cosim.models.fmu_me_linearization``);
- other Co-Simulation FMUs (FMI 2.0): least-squares identification from excitation bursts
  started from a saved FMU state (``cosim.models.fmu_identification``).
``fmu`` may also name a MuJoCo model file (``.xml``): its FMU is made by ``cosim wrap mujoco``
(cached).  Every mistake (missing file, unknown state, input or parameter name) is an
InputError, one line.
"""
from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np

from cosim.core.errors import InputError
from cosim.fmus.mujoco_wrap import wrap_mujoco
from cosim.models.arrays import vector
from cosim.models.fmu_identification import identify
from cosim.models.fmu_me_linearization import linearize as me_linearize
from cosim.models.fmu_names import close_match as _close
from cosim.models.fmu_names import state_list_error  # noqa: F401  (re-exported)
from cosim.models.linear_model import LinearModel, linear_reduced_model
from cosim.models.mujoco_linearization import linearize as mujoco_linearize

#: keys of ``model_parameters`` for model = "fmu"
MODEL_KEYS = ("fmu", "states", "inputs", "parameters", "about", "u_min", "u_max", "x_scale",
              "u_scale", "identification")
#: keys of ``identification`` (``cosim.models.fmu_identification.identify``)
IDENTIFICATION_KEYS = {"step", "bursts", "burst_steps", "amplitude", "seed"}
#: the file ``cosim wrap mujoco`` writes into the FMU (``cosim.fmus.mujoco_slave``)
MUJOCO_MANIFEST = "resources/mujoco_model/manifest.json"


def reduced_model(fmu=None, states=None, inputs=None, parameters=None, about=None,
                  x_scale=None, u_scale=None, u_min=None, u_max=None, identification=None,
                  **unknown):
    """The plant's own FMU linearised about an operating point (keys fmu, states, inputs,
    parameters, about; see the module docstring).

    u_min / u_max: control bounds (nu values) instead of the inputs' declared min / max, for
    every controller on this model; identification: settings of the Co-Simulation
    identification (``fmu_identification.identify``: step, bursts, burst_steps, amplitude, seed).
    """
    if unknown:
        raise InputError(f"model_parameters: unknown key '{sorted(unknown)[0]}' of model 'fmu' "
                         f"(keys: {', '.join(MODEL_KEYS)})")
    path, md = _description(fmu)
    identification = dict(identification or {})
    bad = sorted(set(identification) - IDENTIFICATION_KEYS)
    if bad:
        raise InputError(f"model_parameters.identification: unknown key '{bad[0]}' (keys: "
                         f"{', '.join(sorted(IDENTIFICATION_KEYS))})")
    states, inputs = _names(states, "states"), _names(inputs, "inputs")
    parameters, about = dict(parameters or {}), dict(about or {})
    variables = {v.name: v for v in md.modelVariables}
    _check_inputs(inputs, variables)
    _check_parameters(parameters, variables)
    for k, v in about.items():
        if k not in states and k not in inputs:
            raise InputError(f"model_parameters.about: '{k}' is neither a listed state nor a "
                             f"listed input (states: {', '.join(states)}; inputs: "
                             f"{', '.join(inputs)})")
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise InputError(f"model_parameters.about.{k} must be a number, got {v!r}")
    starts = start_values(md, inputs)
    about = {**{u: starts.get(u, 0.0) for u in inputs}, **about}
    lin = linearize(path, md, states, inputs, parameters, about, identification)
    lb = _override(u_min, [_bound(variables[u].min, -np.inf) for u in inputs], "u_min")
    ub = _override(u_max, [_bound(variables[u].max, np.inf) for u in inputs], "u_max")
    if np.any(lb > ub):
        raise InputError("model_parameters: u_min > u_max")
    units = {n: variables[n].unit for n in (*states, *inputs) if n in variables}
    nominal = {n: _bound(variables[n].nominal, None) for n in (*states, *inputs) if n in variables}
    return linear_reduced_model(lin, f"fmu_{Path(path).stem}", units=units, u_lb=lb, u_ub=ub,
                                nominal=nominal, x_scale=x_scale, u_scale=u_scale)


def linearize(path: Path, md, states, inputs, parameters, about,
              identification=None) -> LinearModel:
    """The ``LinearModel`` of the FMU by the method its kind calls for (module docstring)."""
    if is_mujoco_fmu(path):
        return mujoco_linearize(path, md, states, inputs, parameters, about)
    if md.modelExchange is not None:
        return me_linearize(path, md, states, inputs, parameters, about)

    return identify(path, md, states, inputs, parameters, about, **identification)


def is_mujoco_fmu(path: Path) -> bool:
    """Whether the FMU at ``path`` was made by ``cosim wrap mujoco``."""
    with zipfile.ZipFile(path) as z:
        return MUJOCO_MANIFEST in z.namelist()


def _description(fmu):
    """(path, fmpy model description) of the FMU; InputError for a missing or unreadable file."""
    from fmpy import read_model_description

    if not isinstance(fmu, (str, Path)) or not str(fmu):
        raise InputError("model = 'fmu' needs model_parameters.fmu, the path of the plant's FMU")
    path = Path(fmu)
    if not path.is_file():
        raise InputError(f"model_parameters.fmu: FMU file not found: {path}")
    if path.suffix.lower() == ".xml":           # a MuJoCo model: its (cached) wrapped FMU

        path = wrap_mujoco(path)
    try:
        md = read_model_description(str(path))
    except Exception as exc:  # fmpy raises many types for a bad archive or XML
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise InputError(f"model_parameters.fmu: {path.name} is not a readable FMU: {reason}") from None
    if md.fmiVersion not in ("2.0", "3.0"):
        raise InputError(f"model_parameters.fmu: {path.name} is an FMI {md.fmiVersion} FMU; "
                         "reduced models are derived from FMI 2.0 and 3.0 FMUs")
    if md.fmiVersion == "3.0" and md.modelExchange is None:
        raise InputError(f"model_parameters.fmu: {path.name} is an FMI 3.0 Co-Simulation FMU; "
                         "its model is identified only from FMI 2.0 Co-Simulation FMUs (FMI 3.0: "
                         "Model Exchange)")
    return path, md


def _names(value, key: str) -> tuple[str, ...]:
    if not isinstance(value, (list, tuple)) or not value or \
            not all(isinstance(v, str) for v in value):
        raise InputError(f"model_parameters.{key} must be a non-empty list of FMU variable names")
    if len(set(value)) != len(value):
        raise InputError(f"model_parameters.{key} lists a name twice: {', '.join(value)}")
    return tuple(value)


#: FMI 2 and FMI 3 floating-point types
REAL_TYPES = ("Real", "Float64", "Float32")


def _check_inputs(inputs, variables) -> None:
    valid = [n for n, v in variables.items() if v.causality == "input" and v.type in REAL_TYPES]
    for name in inputs:
        if name not in valid:
            raise InputError(f"model_parameters.inputs: '{name}' is not a Real input of the FMU"
                             f"{_close(name, valid)} (inputs: {', '.join(valid) or 'none'})")


def _check_parameters(parameters, variables) -> None:
    valid = [n for n, v in variables.items() if v.causality == "parameter"]
    for name, value in parameters.items():
        if name not in valid:
            raise InputError(f"model_parameters.parameters: '{name}' is not a parameter of the "
                             f"FMU{_close(name, valid)} (parameters: {', '.join(valid)})")
        if variables[name].type in REAL_TYPES and (isinstance(value, bool) or
                                               not isinstance(value, (int, float))):
            raise InputError(f"model_parameters.parameters.{name} must be a number, got {value!r}")


def _override(value, declared, key: str) -> np.ndarray:
    """``value`` (one number per input) where given, else the declared bounds."""
    try:
        return vector(value, len(declared), f"model_parameters.{key}", declared)
    except ValueError as exc:
        raise InputError(str(exc)) from None


def _bound(text, default):
    return default if text is None else float(text)


def start_values(md, names) -> dict[str, float]:
    """{name: float start} of the listed variables that declare a start value."""
    out = {}
    for v in md.modelVariables:
        if v.name in names and v.start is not None and v.type in REAL_TYPES:
            out[v.name] = float(v.start)
    return out
