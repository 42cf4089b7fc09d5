"""Units of a wrapped MuJoCo model's FMU variables (``cosim.fmus.mujoco_slave`` names), from
the joint types (slide: m, N; hinge: rad, N.m), the actuators' transmission and the sensor types.

``variable_units(model, lay)`` returns ``(units, display_units)`` for ``cosim.fmi.builder``;
a variable whose unit the model does not fix (a free or ball joint's mixed fields, an actuator
that is not a plain motor, position or velocity servo on a joint, a sensor of an unlisted type)
gets none: connections to it are not unit-checked.
"""
from __future__ import annotations

import mujoco

from cosim.fmus.mujoco_slave import JOINT_FIELDS, columns

#: per joint kind: q, qd, qacc, generalised force, stiffness, damping, armature, frictionloss
_JOINT = {
    mujoco.mjtJoint.mjJNT_SLIDE: ("m", "m/s", "m/s2", "N", "N/m", "N.s/m", "kg", "N"),
    mujoco.mjtJoint.mjJNT_HINGE: ("rad", "rad/s", "rad/s2", "N.m", "N.m/rad", "N.m.s/rad",
                                  "kg.m2", "N.m"),
}
_S = mujoco.mjtSensor
#: sensor type -> unit (joint- and tendon-dependent types are resolved below)
_SENSORS = {
    _S.mjSENS_ACCELEROMETER: "m/s2", _S.mjSENS_VELOCIMETER: "m/s", _S.mjSENS_GYRO: "rad/s",
    _S.mjSENS_FORCE: "N", _S.mjSENS_TORQUE: "N.m", _S.mjSENS_TOUCH: "N",
    _S.mjSENS_FRAMEPOS: "m", _S.mjSENS_FRAMELINVEL: "m/s", _S.mjSENS_FRAMEANGVEL: "rad/s",
    _S.mjSENS_FRAMELINACC: "m/s2", _S.mjSENS_FRAMEANGACC: "rad/s2", _S.mjSENS_FRAMEQUAT: "1",
    _S.mjSENS_FRAMEXAXIS: "1", _S.mjSENS_FRAMEYAXIS: "1", _S.mjSENS_FRAMEZAXIS: "1",
    _S.mjSENS_SUBTREECOM: "m", _S.mjSENS_SUBTREELINVEL: "m/s", _S.mjSENS_CLOCK: "s",
}
#: index into a _JOINT row for the sensors that measure a joint or tendon
_ON_JOINT = {_S.mjSENS_JOINTPOS: 0, _S.mjSENS_JOINTVEL: 1, _S.mjSENS_JOINTACTFRC: 3,
             _S.mjSENS_TENDONPOS: 0, _S.mjSENS_TENDONVEL: 1}


def _joint_row(model, j: int):
    return _JOINT.get(mujoco.mjtJoint(model.jnt_type[j]))


def _tendon_row(model, t: int):
    """The joint row shared by every joint of a fixed tendon (None if mixed); a spatial tendon is
    a length (slide row)."""
    adr, num = int(model.tendon_adr[t]), int(model.tendon_num[t])
    kinds = set()
    for w in range(adr, adr + num):
        if model.wrap_type[w] != mujoco.mjtWrap.mjWRAP_JOINT:
            return _JOINT[mujoco.mjtJoint.mjJNT_SLIDE]
        kinds.add(mujoco.mjtJoint(model.jnt_type[model.wrap_objid[w]]))
    return _JOINT.get(kinds.pop()) if len(kinds) == 1 else None


def _sensor_unit(model, s: int) -> str:
    kind = mujoco.mjtSensor(model.sensor_type[s])
    if kind in _ON_JOINT:
        obj = int(model.sensor_objid[s])
        on_tendon = kind in (_S.mjSENS_TENDONPOS, _S.mjSENS_TENDONVEL)
        row = _tendon_row(model, obj) if on_tendon else _joint_row(model, obj)
        return row[_ON_JOINT[kind]] if row else ""
    return _SENSORS.get(kind, "")


def _actuator_unit(model, a: int) -> str:
    """A motor's control is the joint's force (gear taken as a ratio), a position or velocity
    servo's its target; '' for anything else."""
    if model.actuator_trntype[a] != mujoco.mjtTrn.mjTRN_JOINT or model.actuator_dyntype[a]:
        return ""
    row = _joint_row(model, int(model.actuator_trnid[a, 0]))
    if row is None:
        return ""
    bias = model.actuator_biasprm[a]
    if model.actuator_biastype[a] == mujoco.mjtBias.mjBIAS_NONE:
        return row[3]
    if bias[1] != 0 and bias[2] == 0:
        return row[0]
    if bias[2] != 0 and bias[1] == 0:
        return row[1]
    return ""


def variable_units(model, lay: dict) -> tuple[dict[str, str], dict[str, str]]:
    """``(variable -> unit, variable -> display unit)`` of the layout ``lay`` of ``model``
    (``cosim.fmus.mujoco_slave.layout``); hinge angles are displayed in deg."""
    units = {"time": "s", "timestep": "s"}
    display = {}
    for i, name in enumerate(lay["actuators"]):
        units[f"{name}.gear"] = "1"
        if _actuator_unit(model, i):
            units[name] = _actuator_unit(model, i)
    for name, qs, ds, j in lay["joints"]:
        row = _joint_row(model, j)
        if row is None:
            continue
        for var in (f"{name}.q", f"{name}.q_0"):
            units[var] = row[0]
            if row[0] == "rad":
                display[var] = "deg"
        units.update({f"{name}.qd": row[1], f"{name}.qd_0": row[1], f"der_{name}.qd": row[2]})
        if name in lay["joint_forces"]:
            units[f"{name}.qfrc"] = row[3]
        units.update({f"{name}.{field}": row[4 + k] for k, field in enumerate(JOINT_FIELDS)})
    for s, (name, sl) in enumerate(lay["sensors"]):
        unit = _sensor_unit(model, s)
        if unit:
            units.update({var: unit for var in columns(name, sl.stop - sl.start)})
    units.update({f"{b}.mass": "kg" for b in lay["bodies"]})
    return units, display
