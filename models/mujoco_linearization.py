"""Linear model of an FMU made by ``cosim wrap mujoco``, by MuJoCo itself, in process.

The MJCF model is loaded from the FMU's ``resources/mujoco_model/`` (its manifest names the file
and the joint-force inputs) with the ``mujoco`` package; ``parameters`` are applied with the very
setters the FMU's slave registers for its tunable parameters (``cosim.fmus.mujoco_slave.
tunable_parameters``: ``<body>.mass`` with its inertia, ``<joint>.stiffness/damping/armature/
frictionloss``, ``<actuator>.gear``); ``<joint>.q_0`` / ``<joint>.qd_0`` move the default
operating point; ``timestep``, ``integrator`` and ``substeps`` do not enter the continuous model.

Method: continuous Jacobians of  xdot = [qvel; qacc](qpos, qvel, ctrl, qfrc_applied)  by central
differences of MuJoCo's forward dynamics (``mj_forward``), one pair of evaluations per state and
input, step 1e-6 x max(1, |value|).  Central differences of ``mj_forward`` rather than
``mjd_transitionFD``: the latter differentiates one discrete step of the model's integrator,
whose conversion to continuous time (matrix logarithm) depends on the time step and, for the
implicit integrators, is not the continuous model; ``mj_forward`` is the continuous model the
integrators integrate.  Accuracy: truncation O(step^2) and rounding O(1e-16 / step), about 1e-9
relative for smooth dynamics; tests/models/test_fmu_reduced_model.py measures the cart-pole against the
textbook closed form (largest error 3e-13 of the largest entry) and the double pendulum off
upright against the analytic ``cosim.models.pendulum`` (A 1e-10, B 7e-10).

Sampled map (``LinearModel.sampled``, what the discrete LQR designs on): for a sample time dt
that is an integer multiple n of the physics step (``timestep`` and ``integrator`` of the model
file or of ``parameters``; ``substeps`` as the FMU reads it), the Jacobians of the FMU's own step
-- n ``mj_step`` with the inputs held -- by the same central differences.  This is the plant's
discrete map exactly as it runs (semi-implicit Euler at a coarse step included), where the
zero-order hold of the continuous model is only its limit for small steps; the gain then equals
a discrete LQR designed on MuJoCo's ``mjd_transitionFD`` (tests/controllers/
test_adaptation_unseen.py).  Other sample times: None (the ZOH of the continuous model).

States: every ``<joint>.q`` and ``<joint>.qd`` of the model's slide and hinge joints, each once,
in any order; inputs: actuators (``data.ctrl``) and joint-force inputs ``<joint>.qfrc``.
Models with ball or free joints or actuator activation states are not supported (InputError).
Contacts, joint limits and dry friction (``frictionloss``) make the dynamics non-smooth: the
differences then give the slope across the kink, so linearise away from them.
"""
from __future__ import annotations

import json
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cosim.core.errors import InputError
from cosim.core.scratch import scratch_tree
from cosim.models.fmu_names import state_list_error
from cosim.models.linear_model import LinearModel, central_differences

#: relative central-difference step
STEP = 1e-6


def load_wrapped(path: Path):
    """(MjModel, layout) of the MJCF model inside a wrapped FMU (``cosim.fmus.mujoco_slave``)."""
    import mujoco

    from cosim.fmus.mujoco_slave import MANIFEST, MODEL_FOLDER, layout  # lazy: pulls mujoco, pythonfmu

    prefix = f"resources/{MODEL_FOLDER}/"
    with scratch_tree("mjlin") as tmp, zipfile.ZipFile(path) as z:
        z.extractall(tmp, [n for n in z.namelist() if n.startswith(prefix)])
        folder = Path(tmp) / prefix
        manifest = json.loads((folder / MANIFEST).read_text())
        model = mujoco.MjModel.from_xml_path(str(folder / manifest["model"]))
    return model, layout(model, manifest.get("joint_forces", ()))


def _state_map(model, lay) -> dict[str, tuple[str, int]]:
    """state name -> ("q", qpos index) or ("qd", dof index) for slide and hinge joints."""
    import mujoco

    out = {}
    plain = (int(mujoco.mjtJoint.mjJNT_SLIDE), int(mujoco.mjtJoint.mjJNT_HINGE))
    for name, qs, ds, j in lay["joints"]:
        if int(model.jnt_type[j]) not in plain:
            raise InputError(f"model = 'fmu': joint '{name}' is a ball or free joint; reduced "
                             "models of wrapped MuJoCo FMUs support slide and hinge joints only")
        out[f"{name}.q"] = ("q", qs.start)
        out[f"{name}.qd"] = ("qd", ds.start)
    return out


def _input_map(lay) -> dict[str, tuple[str, int]]:
    """input name -> ("ctrl", actuator index) or ("qfrc", dof index)."""
    out = {a: ("ctrl", i) for i, a in enumerate(lay["actuators"])}
    for name, _, ds, _ in lay["joints"]:
        if name in lay["joint_forces"]:
            out[f"{name}.qfrc"] = ("qfrc", ds.start)
    return out


def _apply(model, lay, parameters: dict) -> dict[str, float]:
    """Write the tunable parameters into ``model``; return the start-value overrides
    (``<joint>.q_0``, ``.qd_0``) among the others."""
    from cosim.fmus.mujoco_slave import tunable_parameters  # lazy: pulls mujoco, pythonfmu

    setters = tunable_parameters(model, lay)
    starts = {}
    for name, value in parameters.items():
        if name in setters:
            setters[name][1](float(value))
        elif name.endswith(("_0",)):
            starts[name[:-2]] = float(value)
    return starts


def _place(data, qi, umap, inputs, x, u) -> None:
    """Write the state x (``qi``: (index in x, ("q", qpos index) or ("qd", dof index))) and the
    inputs u (named ``inputs``, ``umap``: name -> ("ctrl", actuator) or ("qfrc", dof)) into
    ``data``."""
    for k, (kind, i) in qi:
        (data.qpos if kind == "q" else data.qvel)[i] = x[k]
    for k, name in enumerate(inputs):
        kind, i = umap[name]
        (data.ctrl if kind == "ctrl" else data.qfrc_applied)[i] = u[k]


def linearize(path: Path, md, states, inputs, parameters: dict, about: dict) -> LinearModel:
    """A, B, f0 of the wrapped MuJoCo model at the operating point (module docstring)."""
    import mujoco

    model, lay = load_wrapped(path)
    if model.na:
        raise InputError("model = 'fmu': the MuJoCo model has actuator activation states "
                         "(dyntype), which reduced models of wrapped FMUs do not support")
    smap, umap = _state_map(model, lay), _input_map(lay)
    if sorted(states) != sorted(smap):
        raise state_list_error(states, list(smap), "joint positions and velocities")
    starts = _apply(model, lay, parameters)
    x0 = np.array([about.get(s, starts.get(s, model.qpos0[smap[s][1]] if smap[s][0] == "q" else 0.0))
                   for s in states], float)
    u0 = np.array([about[u] for u in inputs], float)
    data = mujoco.MjData(model)
    qi = [(k, smap[s]) for k, s in enumerate(states)]

    def rates(x, u):
        _place(data, qi, umap, inputs, x, u)
        mujoco.mj_forward(model, data)
        return np.array([data.qvel[i] if kind == "q" else data.qacc[i] for _, (kind, i) in qi])

    A, B = central_differences(rates, x0, u0, STEP)
    return LinearModel(states, inputs, A, B, rates(x0, u0), x0, u0,
                       "MuJoCo mj_forward, central differences", {"step": STEP},
                       sampled=SampledMap(str(path), tuple(states), tuple(inputs),
                                          tuple(parameters.items()), tuple(x0), tuple(u0)))


def _options(model, parameters: dict) -> tuple[float, int]:
    """(physics step in s, substeps: 0 = dt / step) of the FMU as ``parameters`` set them; the
    model's ``opt.timestep`` and ``opt.integrator`` are set from them here."""
    from cosim.fmus.mujoco_slave import INTEGRATORS  # lazy: pulls mujoco, pythonfmu

    if "integrator" in parameters:
        name = str(parameters["integrator"])
        if name not in INTEGRATORS:
            raise InputError(f"model = 'fmu': integrator must be one of {', '.join(INTEGRATORS)}, "
                             f"got '{name}'")
        model.opt.integrator = INTEGRATORS[name]
    step = float(parameters.get("timestep", model.opt.timestep))
    if not step > 0:
        raise InputError(f"model = 'fmu': timestep must be > 0, got {step}")
    model.opt.timestep = step
    return step, int(parameters.get("substeps", 0))


@dataclass(frozen=True)
class SampledMap:
    """dt (s) -> (Ad, Bd), the Jacobians of the wrapped FMU's own step over dt -- n ``mj_step``
    from (x0, u0) with the inputs held -- or None when dt is not n physics steps (module
    docstring).  Holds the FMU's path and the model's settings, not MuJoCo objects, so a
    controller that carries it pickles (the isolation child, a sweep's worker)."""

    path: str
    states: tuple[str, ...]
    inputs: tuple[str, ...]
    parameters: tuple[tuple[str, Any], ...]
    x0: tuple[float, ...]
    u0: tuple[float, ...]

    def __call__(self, dt: float) -> tuple[np.ndarray, np.ndarray] | None:
        import mujoco

        model, lay = load_wrapped(Path(self.path))
        parameters = dict(self.parameters)
        _apply(model, lay, parameters)
        step, substeps = _options(model, parameters)
        n = substeps if substeps > 0 else round(dt / step)
        if n < 1 or abs(n * step - dt) > 1e-9 * dt:
            return None
        smap, umap = _state_map(model, lay), _input_map(lay)
        qi = [(k, smap[s]) for k, s in enumerate(self.states)]
        data = mujoco.MjData(model)

        def after(x, u):
            mujoco.mj_resetData(model, data)
            _place(data, qi, umap, self.inputs, x, u)
            for _ in range(n):
                mujoco.mj_step(model, data)
            return np.array([data.qpos[i] if kind == "q" else data.qvel[i] for _, (kind, i) in qi])

        return central_differences(after, np.array(self.x0), np.array(self.u0), STEP)
