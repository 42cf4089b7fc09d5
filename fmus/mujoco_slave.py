"""pythonfmu slave: any MuJoCo (MJCF) model as an FMI 2.0 Co-Simulation FMU.

The FMU built by ``cosim.fmus.mujoco_wrap.wrap_mujoco`` stores the model file and its assets in
``resources/mujoco_model/`` with a ``manifest.json`` (``{"model": "<file>.xml", "joint_forces":
[joint names]}``); this slave loads them with the ``mujoco`` wheel of the running Python.  The
module needs only numpy, mujoco, pythonfmu and ``cosim.fmus.runtime`` (bundled with it); the wrapper
imports :func:`layout` from it so that names are checked once, the same way, at wrap time.

Variables (named after the model's own names; unnamed elements get ``joint3``, ``actuator0``,
``sensor2``; a multi-element quantity gets one variable per element, ``name[k]``, k from 0):
- inputs: ``<actuator>`` (``data.ctrl``, the actuator's control in its own units, held over the
  step) and, for the joints listed at wrap time, ``<joint>.qfrc`` (generalised force on the
  joint's degrees of freedom, N or N m, ``data.qfrc_applied``);
- outputs (all evaluated at the communication point by ``mj_forward``): ``<joint>.q`` (m or rad;
  quaternion elements for ball/free joints), ``<joint>.qd`` (m/s or rad/s),
  ``der_<joint>.qd`` (``data.qacc``, m/s^2 or rad/s^2, with the inputs of the step just taken),
  ``<sensor>`` (``data.sensordata``; ``<sensor>.sensor`` where another element's variable has
  the sensor's name, e.g. an actuator of the same name), ``time`` (s, MuJoCo's clock);
- fixed parameters: ``timestep`` (physics step, s; default the model's), ``integrator``
  (``Euler``, ``RK4``, ``implicit``, ``implicitfast``; default the model's), ``substeps``
  (physics steps per communication step, 0 = h / timestep; either way h must be an integer
  multiple of ``timestep``), ``<joint>.q_0`` / ``<joint>.qd_0`` (initial position, default the
  model's ``qpos0``, and velocity, default 0; in initialisation mode the outputs follow them,
  ``cosim.fmus.runtime.StartOutputs``);
- tunable parameters, written into the ``MjModel`` when set: ``<body>.mass`` (kg; the body's
  inertia is scaled with it), ``<joint>.stiffness`` (N/m or N m/rad), ``<joint>.damping`` (N s/m
  or N m s/rad), ``<joint>.armature`` (kg or kg m^2), ``<joint>.frictionloss`` (N or N m) --
  per-dof fields apply to every dof of the joint; mass and armature also refresh ``dof_M0``, the
  mass matrix MuJoCo precomputes for a body with slide joints only and no children -- and
  ``<actuator>.gear`` (first gear element);
  their setters are module functions (``tunable_parameters``), which
  ``cosim.models.mujoco_linearization`` also applies to the MjModel of a reduced model.

State: ``getFMUstate``/``setFMUstate`` save and restore MuJoCo's full integration state
(``mj_getState`` / ``mj_setState`` with ``mjSTATE_INTEGRATION``) with the parameter values.
A communication step that is not an integer multiple of ``timestep``, an unknown integrator or
a diverging simulation (MuJoCo's bad-acceleration warning) makes ``do_step`` log the reason and
return fmi2Error.
"""
from __future__ import annotations

import copy
import json
from pathlib import Path

import mujoco
import numpy as np
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String
from pythonfmu.enums import Fmi2Initial, Fmi2Status

from cosim.fmus.runtime import StartOutputs

#: folder of the model inside the FMU's resources, and the wrap options file in it
MODEL_FOLDER = "mujoco_model"
MANIFEST = "manifest.json"
INTEGRATORS = {"Euler": mujoco.mjtIntegrator.mjINT_EULER, "RK4": mujoco.mjtIntegrator.mjINT_RK4,
               "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
               "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST}
#: joint fields addressable by name: field -> (MjModel array, indexed per 'dof' or per 'jnt')
JOINT_FIELDS = {"stiffness": ("jnt_stiffness", "jnt"), "damping": ("dof_damping", "dof"),
                "armature": ("dof_armature", "dof"), "frictionloss": ("dof_frictionloss", "dof")}
_STATE_SPEC = mujoco.mjtState.mjSTATE_INTEGRATION
_NQ = {mujoco.mjtJoint.mjJNT_FREE: (7, 6), mujoco.mjtJoint.mjJNT_BALL: (4, 3),
       mujoco.mjtJoint.mjJNT_SLIDE: (1, 1), mujoco.mjtJoint.mjJNT_HINGE: (1, 1)}


def element_names(model, obj, count: int, prefix: str) -> list[str]:
    """Names of ``count`` model elements of type ``obj`` (``prefix<i>`` for unnamed ones)."""
    return [mujoco.mj_id2name(model, obj, i) or f"{prefix}{i}" for i in range(count)]


def columns(name: str, n: int) -> list[str]:
    """One variable name per element: ``name`` if n == 1, else ``name[0] .. name[n-1]``."""
    return [name] if n == 1 else [f"{name}[{k}]" for k in range(n)]


def layout(model, joint_forces=()) -> dict:
    """Variable layout of ``model``: {"joints": [(name, qpos slice, dof slice, jnt id)],
    "actuators": [names], "sensors": [(name, slice)], "bodies": [names], "joint_forces": [names]}.

    Raises ValueError naming the first unknown joint in ``joint_forces`` or a variable name that
    two elements would share.
    """
    joints = []
    for j, name in enumerate(element_names(model, mujoco.mjtObj.mjOBJ_JOINT, model.njnt, "joint")):
        nq, nv = _NQ[mujoco.mjtJoint(model.jnt_type[j])]
        qa, da = int(model.jnt_qposadr[j]), int(model.jnt_dofadr[j])
        joints.append((name, slice(qa, qa + nq), slice(da, da + nv), j))
    sensors = []
    for s, name in enumerate(element_names(model, mujoco.mjtObj.mjOBJ_SENSOR, model.nsensor, "sensor")):
        adr = int(model.sensor_adr[s])
        sensors.append((name, slice(adr, adr + int(model.sensor_dim[s]))))
    joint_names = [j[0] for j in joints]
    for name in joint_forces:
        if name not in joint_names:
            raise ValueError(f"joint_forces: the model has no joint '{name}' "
                             f"(joints: {', '.join(joint_names) or 'none'})")
    out = {"joints": joints, "sensors": sensors, "joint_forces": list(joint_forces),
           "actuators": element_names(model, mujoco.mjtObj.mjOBJ_ACTUATOR, model.nu, "actuator"),
           # body 0 is the world: it has no mass to set
           "bodies": element_names(model, mujoco.mjtObj.mjOBJ_BODY, model.nbody, "body")[1:]}
    out["sensors"] = _sensors_apart(out)
    seen: dict[str, str] = {}
    for var, what in variable_names(out):
        if var in seen:
            raise ValueError(f"two model elements give the variable name '{var}' ({seen[var]} and "
                             f"{what}): rename one in the MJCF")
        seen[var] = what
    return out


def _sensors_apart(lay: dict) -> list[tuple[str, slice]]:
    """The layout's sensors, a sensor whose variable would be another element's (MuJoCo names
    each kind of element apart: dm_control's finger has an actuator and a sensor 'proximal')
    renamed ``<sensor>.sensor``."""
    taken = {var for var, _ in variable_names({**lay, "sensors": []})}
    return [(f"{name}.sensor" if taken.intersection(columns(name, sl.stop - sl.start)) else name, sl)
            for name, sl in lay["sensors"]]


def variable_names(lay: dict) -> list[tuple[str, str]]:
    """Every FMU variable name of a layout with the element it comes from."""
    names = [("time", "the clock"), ("timestep", "option"), ("integrator", "option"),
             ("substeps", "option")]
    for a in lay["actuators"]:
        names += [(a, f"actuator '{a}'"), (f"{a}.gear", f"actuator '{a}'")]
    for jname, qs, ds, _ in lay["joints"]:
        what = f"joint '{jname}'"
        for base, n in (("q", qs.stop - qs.start), ("qd", ds.stop - ds.start)):
            names += [(v, what) for v in columns(f"{jname}.{base}", n)]
            names += [(v, what) for v in columns(f"{jname}.{base}_0", n)]
        names += [(v, what) for v in columns(f"der_{jname}.qd", ds.stop - ds.start)]
        names += [(f"{jname}.{f}", what) for f in JOINT_FIELDS]
        if jname in lay["joint_forces"]:
            names += [(v, what) for v in columns(f"{jname}.qfrc", ds.stop - ds.start)]
    for sname, sl in lay["sensors"]:
        names += [(v, f"sensor '{sname}'") for v in columns(sname, sl.stop - sl.start)]
    names += [(f"{b}.mass", f"body '{b}'") for b in lay["bodies"]]
    return names


def _item(array, index):
    """Getter/setter pair for ``array[index]`` as a Python float."""
    def get():
        return float(array[index])

    def put(value):
        array[index] = value
    return get, put


class MujocoPlant(StartOutputs, Fmi2Slave):
    """A MuJoCo model stepped with ``mj_step``; variables as in the module docstring."""

    author = "cosim-adaptive"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        folder = Path(self.resources) / MODEL_FOLDER
        manifest = json.loads((folder / MANIFEST).read_text())
        self._model = mujoco.MjModel.from_xml_path(str(folder / manifest["model"]))
        self._data = mujoco.MjData(self._model)
        self.description = f"MuJoCo model {manifest['model']} (mujoco {mujoco.__version__})"
        self._layout = layout(self._model, manifest.get("joint_forces", ()))
        m = self._model
        self._qpos0 = np.array(m.qpos0, dtype=float)
        self._qvel0 = np.zeros(m.nv)
        self.timestep = float(m.opt.timestep)
        names = {v: k for k, v in INTEGRATORS.items()}
        self.integrator = names.get(int(m.opt.integrator), "Euler")
        self.substeps = 0
        self._register_options()
        self._register_inputs()
        self._register_joints()
        self._register_sensors()
        self._register_bodies()

    # --- variables ------------------------------------------------------------------------
    def _add(self, name, getter, setter=None, causality=Fmi2Causality.output,
             variability=Fmi2Variability.continuous, description=None, kind=Real):
        initial = Fmi2Initial.exact if causality == Fmi2Causality.parameter else None
        if causality == Fmi2Causality.output:
            getter = self.start_getter(getter)
        elif setter is not None:
            setter = self.start_setter(setter)
        self.register_variable(kind(name, causality=causality, variability=variability,
                                    initial=initial, description=description,
                                    getter=getter, setter=setter), nested=False)

    def _register_options(self):
        fixed = dict(causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed)
        self._add("time", lambda: float(self._data.time), description="MuJoCo time, s")
        self._add("timestep", lambda: self.timestep, lambda v: setattr(self, "timestep", v),
                  description="physics step, s", **fixed)
        self._add("integrator", lambda: self.integrator,
                  lambda v: setattr(self, "integrator", v), kind=String,
                  description="MuJoCo integrator: " + ", ".join(INTEGRATORS), **fixed)
        self._add("substeps", lambda: self.substeps, lambda v: setattr(self, "substeps", v),
                  kind=Integer, description="physics steps per communication step (0: h/timestep)",
                  **fixed)

    def _add_tunable(self, params: dict) -> None:
        """Register tunable parameters {name: (getter, setter, description)}."""
        for pname, (get, put, doc) in params.items():
            self._add(pname, get, put, causality=Fmi2Causality.parameter,
                      variability=Fmi2Variability.tunable, description=doc)

    def _register_inputs(self):
        m, d = self._model, self._data
        for i, name in enumerate(self._layout["actuators"]):
            self._add(name, *_item(d.ctrl, i), causality=Fmi2Causality.input,
                      description="actuator control")
            self._add_tunable(gear_parameter(m, name, i))

    def _register_joints(self):
        m, d = self._model, self._data
        fixed = dict(causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed)
        for name, qs, ds, j in self._layout["joints"]:
            for var, k in zip(columns(f"{name}.q", qs.stop - qs.start), range(qs.start, qs.stop)):
                self._add(var, *_item(d.qpos, k)[:1])
                self._add(var + "_0", *_item(self._qpos0, k), description="initial position",
                          **fixed)
            dofs = range(ds.start, ds.stop)
            for var, k in zip(columns(f"{name}.qd", len(dofs)), dofs):
                self._add(var, *_item(d.qvel, k)[:1])
                self._add(var + "_0", *_item(self._qvel0, k), description="initial velocity",
                          **fixed)
            for var, k in zip(columns(f"der_{name}.qd", len(dofs)), dofs):
                self._add(var, *_item(d.qacc, k)[:1], description="acceleration")
            if name in self._layout["joint_forces"]:
                for var, k in zip(columns(f"{name}.qfrc", len(dofs)), dofs):
                    self._add(var, *_item(d.qfrc_applied, k), causality=Fmi2Causality.input,
                              description="generalised force")
            self._add_tunable(joint_parameters(m, name, ds, j))

    def _register_sensors(self):
        d = self._data
        for name, sl in self._layout["sensors"]:
            for var, k in zip(columns(name, sl.stop - sl.start), range(sl.start, sl.stop)):
                self._add(var, *_item(d.sensordata, k)[:1], description="sensor")

    def _register_bodies(self):
        self._add_tunable(mass_parameters(self._model, self._layout["bodies"]))

    # --- FMI ------------------------------------------------------------------------------
    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self._data.time = start_time

    def exit_initialization_mode(self):
        m = self._model
        if self.integrator not in INTEGRATORS:
            raise ValueError(f"integrator must be one of {', '.join(INTEGRATORS)}, "
                             f"got '{self.integrator}'")
        if not self.timestep > 0:
            raise ValueError(f"timestep must be > 0, got {self.timestep}")
        m.opt.timestep = self.timestep
        m.opt.integrator = INTEGRATORS[self.integrator]
        self.leave_initialisation()

    def start_outputs(self):
        """The initial positions and velocities and what MuJoCo derives from them."""
        self._data.qpos[:] = self._qpos0
        self._data.qvel[:] = self._qvel0
        mujoco.mj_forward(self._model, self._data)

    def _substeps(self, step_size: float) -> int | None:
        n = self.substeps if self.substeps > 0 else round(step_size / self.timestep)
        if n < 1 or abs(n * self.timestep - step_size) > 1e-9 * step_size:
            return None
        return n

    def do_step(self, current_time: float, step_size: float) -> bool:
        if step_size <= 0.0:
            return step_size == 0.0
        n = self._substeps(step_size)
        if n is None:
            extra = f" x {self.substeps} substeps" if self.substeps > 0 else ""
            self.log(f"communication step {step_size:g} s is not an integer multiple of the "
                     f"physics step timestep = {self.timestep:g} s{extra}", status=Fmi2Status.error)
            return False
        m, d = self._model, self._data
        bad = mujoco.mjtWarning.mjWARN_BADQACC
        warnings = int(d.warning[bad].number)
        for _ in range(n):
            mujoco.mj_step(m, d)
        mujoco.mj_forward(m, d)
        if int(d.warning[bad].number) > warnings or not np.isfinite(d.qacc).all():
            self.log(f"MuJoCo diverged (bad acceleration) between t = {current_time:g} s and "
                     f"{current_time + step_size:g} s", status=Fmi2Status.error)
            return False
        return True

    def _get_fmu_state(self):
        state = super()._get_fmu_state()
        buf = np.empty(mujoco.mj_stateSize(self._model, _STATE_SPEC))
        mujoco.mj_getState(self._model, self._data, buf, _STATE_SPEC)
        state["__mujoco_state__"] = buf.tolist()
        return state

    def _set_fmu_state(self, state):
        state = dict(state)
        buf = np.asarray(state.pop("__mujoco_state__"), dtype=float)
        super()._set_fmu_state(state)
        mujoco.mj_setState(self._model, self._data, buf, _STATE_SPEC)
        mujoco.mj_forward(self._model, self._data)  # derived outputs (qacc, sensors)
        mujoco.mj_setState(self._model, self._data, buf, _STATE_SPEC)  # warm start as saved


# ------------------------------------------------------- tunable parameters (shared code)
def gear_parameter(model, name: str, i: int) -> dict:
    """``{"<actuator>.gear": (getter, setter, description)}`` of actuator i (first gear element)."""
    return {f"{name}.gear": (*_item(model.actuator_gear, (i, 0)), "actuator gear (first element)")}


def joint_parameters(model, name: str, ds: slice, j: int) -> dict:
    """``{"<joint>.<field>": (getter, setter, description)}`` for the ``JOINT_FIELDS`` of joint j
    (dof slice ``ds``); a per-dof field is read from the first dof and set on all."""
    out = {}
    for field, (array, per) in JOINT_FIELDS.items():
        index = slice(ds.start, ds.stop) if per == "dof" else j
        get, put = _joint_field(getattr(model, array), index)
        out[f"{name}.{field}"] = (get, _refreshing(model, put) if field == "armature" else put,
                                  None)
    return out


def _refreshing(model, put):
    """``put`` followed by a refresh of ``dof_M0``: MuJoCo computes it from the masses and the
    armature when it compiles a model, and for the dofs of a 'simple' body (slide joints only,
    no child bodies: a point mass, a block on a rail) ``mj_step`` takes the mass matrix from it,
    not from ``body_mass``.  Only that field is recomputed (``mj_setConst`` on a copy), so every
    other field stays as set, as for any other body."""
    def put_and_refresh(value):
        put(value)
        if np.any(model.dof_simplenum):
            scratch = copy.deepcopy(model)
            mujoco.mj_setConst(scratch, mujoco.MjData(scratch))
            model.dof_M0[:] = scratch.dof_M0
    return put_and_refresh


def mass_parameters(model, bodies) -> dict:
    """``{"<body>.mass": (getter, setter, description)}`` of bodies 1.. (the body's inertia is
    scaled with its mass from the values the model has now)."""
    mass0 = np.array(model.body_mass, dtype=float)
    inertia0 = np.array(model.body_inertia, dtype=float)
    out = {}
    for b, name in enumerate(bodies, start=1):
        def set_mass(value, b=b):
            model.body_mass[b] = value
            scale = value / mass0[b] if mass0[b] > 0 else 1.0
            model.body_inertia[b] = inertia0[b] * scale

        out[f"{name}.mass"] = (lambda b=b: float(model.body_mass[b]),
                               _refreshing(model, set_mass),
                               "body mass, kg (inertia scaled with it)")
    return out


def tunable_parameters(model, lay: dict) -> dict:
    """Every tunable parameter of the FMU of ``model`` (layout ``lay``): name -> (getter,
    setter, description), the same setters the slave registers (``cosim.models.
    mujoco_linearization`` applies a reduced model's parameters with them)."""
    out = {}
    for i, name in enumerate(lay["actuators"]):
        out.update(gear_parameter(model, name, i))
    for name, _, ds, j in lay["joints"]:
        out.update(joint_parameters(model, name, ds, j))
    out.update(mass_parameters(model, lay["bodies"]))
    return out


def _joint_field(array, index):
    """Getter/setter of a joint field; a dof slice reads its first dof and sets all."""
    def get():
        return float(np.ravel(array[index])[0])

    def put(value):
        array[index] = value
    return get, put
