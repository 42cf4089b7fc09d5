"""Any MJCF model wrapped by ``cosim.fmus.mujoco_wrap`` runs in fmpy, in OSP libcosim and in
``cosim run``, and its trajectory equals a direct ``mujoco.mj_step`` loop with the same inputs.

The model here is not the bundled pendulum: a two-link arm (hinges with springs and dampers, a
motor with gear 2, a position servo), a ball-jointed wrist (4 quaternion / 3 rate columns), a
slider on a rail, a mesh geometry from an OBJ asset in a ``meshdir`` and sensors (one of them
3-element) from an ``<include>``d file -- so the staging of includes and assets is exercised too.
"""
from __future__ import annotations

import csv
import math

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from fmpy import read_model_description  # noqa: E402
from fmpy.fmi2 import FMU2Slave  # noqa: E402

from cosim.core.errors import InputError  # noqa: E402
from tests.helpers.libcosim_driver import one_fmu_rows  # noqa: E402
from tests.helpers.unzipped import unzipped  # noqa: E402

ARM = """<mujoco model="arm">
  <compiler meshdir="meshes"/>
  <option timestep="0.002"><flag contact="disable"/></option>
  <asset><mesh name="tet" file="tet.obj"/></asset>
  <worldbody>
    <body name="upper">
      <joint name="shoulder" type="hinge" axis="0 1 0" damping="0.1" stiffness="0.5"/>
      <geom type="capsule" fromto="0 0 0 0.4 0 0" size="0.03"/>
      <body name="forearm" pos="0.4 0 0">
        <joint name="elbow" type="hinge" axis="0 1 0" damping="0.05"/>
        <geom type="mesh" mesh="tet" density="500"/>
        <site name="tip" pos="0.3 0 0"/>
        <body name="hand" pos="0.3 0 0">
          <joint name="wrist" type="ball" damping="0.01"/>
          <geom type="box" size="0.05 0.02 0.02"/>
        </body>
      </body>
    </body>
    <body name="slider" pos="0 1 0">
      <joint name="rail" type="slide" axis="1 0 0" damping="0.2"/>
      <geom type="box" size="0.1 0.1 0.1" mass="2"/>
    </body>
  </worldbody>
  <actuator>
    <motor name="tau_shoulder" joint="shoulder" gear="2"/>
    <position name="elbow_servo" joint="elbow" kp="5"/>
    <motor name="push" joint="rail"/>
  </actuator>
  <include file="parts/sensors.xml"/>
</mujoco>
"""
SENSORS = """<mujoco><sensor>
  <jointpos name="elbow_angle" joint="elbow"/>
  <framepos name="tip_pos" objtype="site" objname="tip"/>
</sensor></mujoco>
"""
# a tetrahedron, faces outward
TET = "v 0 0 0\nv 0.3 0 0\nv 0 0.1 0\nv 0 0 0.1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n"

H = 0.01  # s, communication step (5 physics steps of 2 ms)
N = 60
CONTROLS = {"tau_shoulder": [math.sin(3.0 * k * H) for k in range(N)],
            "elbow_servo": [0.3] * N,
            "push": [math.cos(2.0 * k * H) for k in range(N)]}
OUTPUTS = (["shoulder.q", "elbow.q", "rail.q", "shoulder.qd", "rail.qd", "der_shoulder.qd",
            "der_rail.qd", "elbow_angle", "time"]
           + [f"wrist.q[{k}]" for k in range(4)] + [f"wrist.qd[{k}]" for k in range(3)]
           + [f"der_wrist.qd[{k}]" for k in range(3)] + [f"tip_pos[{k}]" for k in range(3)])
START = {"shoulder.q_0": 0.2, "rail.qd_0": 0.5}


@pytest.fixture(scope="module")
def arm_xml(tmp_path_factory):
    root = tmp_path_factory.mktemp("arm")
    (root / "meshes").mkdir()
    (root / "parts").mkdir()
    (root / "meshes" / "tet.obj").write_text(TET)
    (root / "parts" / "sensors.xml").write_text(SENSORS)
    (root / "arm.xml").write_text(ARM)
    return root / "arm.xml"


@pytest.fixture(scope="module")
def arm_fmu(arm_xml, tmp_path_factory):
    from cosim.fmus.mujoco_wrap import wrap_mujoco

    return wrap_mujoco(arm_xml, tmp_path_factory.mktemp("out") / "Arm.fmu")


def reference(xml, edit=None):
    """Direct MuJoCo loop: controls held over 5 mj_step calls; outputs after mj_forward.
    ``edit(model)`` changes model fields first."""
    m = mujoco.MjModel.from_xml_path(str(xml))
    if edit is not None:
        edit(m)
    d = mujoco.MjData(m)
    d.qpos[m.jnt_qposadr[0]] = START["shoulder.q_0"]
    d.qvel[m.jnt_dofadr[3]] = START["rail.qd_0"]
    rows = []
    for k in range(N):
        d.ctrl[:] = [CONTROLS[a][k] for a in ("tau_shoulder", "elbow_servo", "push")]
        for _ in range(5):
            mujoco.mj_step(m, d)
        mujoco.mj_forward(m, d)
        rows.append(_pick(m, d))
    return np.array(rows)


def _pick(m, d):
    """The values of OUTPUTS from MuJoCo's arrays (joint order: shoulder, elbow, wrist, rail)."""
    q, v, a, s = d.qpos, d.qvel, d.qacc, d.sensordata
    return ([q[0], q[1], q[6], v[0], v[5], a[0], a[5], s[0], d.time]
            + list(q[2:6]) + list(v[2:5]) + list(a[2:5]) + list(s[1:4]))


class Slave:
    """Minimal fmpy driver of a wrapped FMU."""

    def __init__(self, path, params):
        md = read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.s = FMU2Slave(guid=md.guid, unzipDirectory=unzipped(path),
                           modelIdentifier=md.coSimulation.modelIdentifier, instanceName="arm")
        self.s.instantiate()
        self.s.setupExperiment(startTime=0.0)
        self.s.enterInitializationMode()
        self.s.setReal([self.vr[k] for k in params], list(params.values()))
        self.s.exitInitializationMode()
        self.t = 0.0

    def step(self, k):
        self.s.setReal([self.vr[a] for a in CONTROLS], [CONTROLS[a][k] for a in CONTROLS])
        self.s.doStep(currentCommunicationPoint=self.t, communicationStepSize=H)
        self.t += H
        return self.s.getReal([self.vr[n] for n in OUTPUTS])


def test_fmpy_equals_direct_mj_step(arm_xml, arm_fmu):
    s = Slave(arm_fmu, START)
    rows = np.array([s.step(k) for k in range(N)])
    s.s.terminate()
    ref = reference(arm_xml)
    assert np.ptp(ref[:, 0]) > 0.1 and np.ptp(ref[:, 2]) > 0.01  # the arm and the slider move
    np.testing.assert_allclose(rows, ref, rtol=1e-13, atol=1e-13)


def test_parameters_by_name_change_the_model(arm_xml, arm_fmu):
    """Mass, damping, stiffness, armature and gear set through the FMU = the same fields set in
    MuJoCo directly (mass scales the inertia), MuJoCo's constants then recomputed: the slider
    is a 'simple' body, whose mass matrix mj_step takes from ``dof_M0`` (without mj_setConst
    the rail's armature would not act; the FMU refreshes that field only, the other constants
    mj_setConst recomputes move the trajectory by < 5e-12)."""
    def edit(m):
        m.body_mass[2] *= 1.5
        m.body_inertia[2] *= 1.5
        m.dof_damping[1] = 0.3
        m.jnt_stiffness[1] = 2.0
        m.dof_armature[5] = 0.1
        m.actuator_gear[0, 0] = 3.0
        mujoco.mj_setConst(m, mujoco.MjData(m))
    params = {**START, "forearm.mass": None, "elbow.damping": 0.3, "elbow.stiffness": 2.0,
              "rail.armature": 0.1, "tau_shoulder.gear": 3.0}
    m = mujoco.MjModel.from_xml_path(str(arm_xml))
    params["forearm.mass"] = 1.5 * float(m.body_mass[2])
    s = Slave(arm_fmu, params)
    rows = np.array([s.step(k) for k in range(N)])
    s.s.terminate()
    ref = reference(arm_xml, edit)
    assert np.max(np.abs(ref - reference(arm_xml))) > 1e-3  # the edit matters
    np.testing.assert_allclose(rows, ref, rtol=1e-11, atol=1e-11)


def test_state_rollback(arm_fmu):
    """getFMUstate / setFMUstate (mj_getState / mj_setState) replay a stretch exactly."""
    s = Slave(arm_fmu, START)
    for k in range(20):
        s.step(k)
    saved, t = s.s.getFMUstate(), s.t
    first = [s.step(k) for k in range(20, 40)]
    s.s.setFMUstate(saved)
    s.t = t
    assert s.s.getReal([s.vr["time"]])[0] == pytest.approx(20 * H, abs=1e-12)
    again = [s.step(k) for k in range(20, 40)]
    s.s.freeFMUstate(saved)
    s.s.terminate()
    np.testing.assert_array_equal(np.array(again), np.array(first))


def test_integrator_and_step_parameters(arm_xml, arm_fmu):
    """integrator = RK4 and timestep = 1 ms in the FMU = the same options in MuJoCo; a
    communication step that is not a multiple of the physics step is refused."""
    md = read_model_description(str(arm_fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    s = FMU2Slave(guid=md.guid, unzipDirectory=unzipped(arm_fmu),
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="rk4")
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.setString([vr["integrator"]], ["RK4"])
    s.setReal([vr["timestep"]], [0.001])
    s.exitInitializationMode()
    s.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.01)
    q = s.getReal([vr["shoulder.q"], vr["wrist.qd[1]"]])
    with pytest.raises(Exception, match="fmi2DoStep"):
        s.doStep(currentCommunicationPoint=0.01, communicationStepSize=0.0125)
    m = mujoco.MjModel.from_xml_path(str(arm_xml))
    m.opt.integrator, m.opt.timestep = mujoco.mjtIntegrator.mjINT_RK4, 0.001
    d = mujoco.MjData(m)
    for _ in range(10):
        mujoco.mj_step(m, d)
    assert q == [pytest.approx(d.qpos[0], abs=1e-14), pytest.approx(d.qvel[3], abs=1e-14)]


def test_libcosim_equals_direct_mj_step(arm_xml, arm_fmu):
    pytest.importorskip("libcosimpy.CosimExecution")
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level

    log_output_level(CosimLogLevel.WARNING)
    _, rows = one_fmu_rows(arm_fmu, START, lambda k: {a: CONTROLS[a][k] for a in CONTROLS},
                           N, H, outputs=OUTPUTS)
    np.testing.assert_allclose(rows, reference(arm_xml), rtol=1e-13, atol=1e-13)


def test_cosim_run_equals_direct_mj_step(arm_xml, arm_fmu, tmp_path):
    """A scenario drives the FMU from a table; dotted and indexed names (``arm.wrist.q[0]``:
    component ``arm``, variable ``wrist.q[0]``) work in connections, parameters and outputs."""
    from cosim.commands.cli import main

    table = tmp_path / "controls.csv"
    table.write_text("time," + ",".join(CONTROLS) + "\n" + "".join(
        f"{k * H!r}," + ",".join(repr(CONTROLS[a][k]) for a in CONTROLS) + "\n" for k in range(N)))
    params = ", ".join(f'"{k}" = {v}' for k, v in START.items())
    recorded = ", ".join(f'"arm.{n}"' for n in OUTPUTS)
    scenario = tmp_path / "arm.toml"
    scenario.write_text(f"""name = "arm"
connections = [{", ".join(f'"src.{a} -> arm.{a}"' for a in CONTROLS)}]
[simulation]
stop_time = {N * H!r}
step = {H!r}
algorithm = "gauss-seidel"
[components.src]
source = "table"
parameters = {{ file = "controls.csv" }}
[components.arm]
fmu = "{arm_fmu}"
parameters = {{ {params} }}
[output]
variables = [{recorded}]
[metrics]
shoulder_peak = {{ kind = "max_abs", signal = "arm.shoulder.q" }}
""")
    out = tmp_path / "run"
    assert main(["run", str(scenario), "--out", str(out), "--quiet", "--no-plots"]) == 0
    with open(out / "results.csv", newline="") as fh:
        reader = csv.DictReader(fh)
        rows = [[float(r[f"arm.{n}"]) for n in OUTPUTS] for r in reader][1:]  # t = H, 2H, ...
    ref = reference(arm_xml)
    np.testing.assert_allclose(np.array(rows), ref, rtol=1e-13, atol=1e-13)
    import json

    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["shoulder_peak"] == pytest.approx(np.max(np.abs(ref[:, 0])), rel=1e-12)


# ------------------------------------------------------------------------------ bad input
def test_bad_models_are_one_line_input_errors(tmp_path, arm_xml):
    from cosim.fmus.mujoco_wrap import wrap_mujoco

    bad = tmp_path / "bad.xml"
    bad.write_text("<mujoco><worldbody><body><joint type='hinge'/></worldbody></mujoco>")
    with pytest.raises(InputError, match="bad.xml: not a valid MuJoCo model"):
        wrap_mujoco(bad)
    with pytest.raises(InputError, match="not found"):
        wrap_mujoco(tmp_path / "missing.xml")
    passive = tmp_path / "passive.xml"
    passive.write_text("<mujoco><worldbody><body><joint name='j' type='hinge'/>"
                       "<geom size='0.1'/></body></worldbody></mujoco>")
    with pytest.raises(InputError, match="no actuators"):
        wrap_mujoco(passive)
    with pytest.raises(InputError, match="no joint 'knee'.*joints: shoulder, elbow, wrist, rail"):
        wrap_mujoco(arm_xml, joint_forces=["knee"])
    outside = tmp_path / "sub" / "m.xml"
    outside.parent.mkdir()
    (tmp_path / "meshes").mkdir(exist_ok=True)
    (tmp_path / "meshes" / "tet.obj").write_text(TET)
    outside.write_text(ARM.replace('meshdir="meshes"', 'meshdir="../meshes"')
                       .replace('<include file="parts/sensors.xml"/>', ""))
    with pytest.raises(InputError, match="outside the model's folder"):
        wrap_mujoco(outside)


def test_cli_wrap_and_exit_codes(tmp_path, arm_xml, capsys):
    """``cosim wrap mujoco``: the FMU with joint-force inputs; bad input exits 2 with one line."""
    from cosim.commands.cli import main

    out = tmp_path / "ArmForces.fmu"
    assert main(["wrap", "mujoco", str(arm_xml), "--out", str(out),
                 "--joint-forces", "rail", "wrist"]) == 0
    names = {v.name: v.causality for v in read_model_description(str(out)).modelVariables}
    assert names["rail.qfrc"] == "input" and names["wrist.qfrc[2]"] == "input"
    assert "shoulder.qfrc" not in names
    capsys.readouterr()
    bad = tmp_path / "bad.xml"
    bad.write_text("<mujoco><worldbody>")
    assert main(["wrap", "mujoco", str(bad), "--out", str(tmp_path / "x.fmu")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "bad.xml" in err
    assert main(["wrap", "mujoco", str(arm_xml), "--out", str(tmp_path / "y.fmu"),
                 "--joint-forces", "knee"]) == 2
    assert not (tmp_path / "x.fmu").exists() and not (tmp_path / "y.fmu").exists()


def test_joint_forces_act_as_generalised_forces(arm_xml, tmp_path):
    """A ``<joint>.qfrc`` input is MuJoCo's qfrc_applied on that joint's dofs."""
    from cosim.fmus.mujoco_wrap import wrap_mujoco

    path = wrap_mujoco(arm_xml, joint_forces=["rail"])
    s = Slave(path, START)
    s.s.setReal([s.vr["rail.qfrc"]], [4.0])
    rows = np.array([s.step(k) for k in range(10)])
    s.s.terminate()
    m = mujoco.MjModel.from_xml_path(str(arm_xml))
    d = mujoco.MjData(m)
    d.qpos[0], d.qvel[5], d.qfrc_applied[5] = START["shoulder.q_0"], START["rail.qd_0"], 4.0
    for k in range(10):
        d.ctrl[:] = [CONTROLS[a][k] for a in CONTROLS]
        for _ in range(5):
            mujoco.mj_step(m, d)
    assert rows[-1][OUTPUTS.index("rail.qd")] == pytest.approx(d.qvel[5], abs=1e-13)


def _step_scenario(tmp_path, arm_fmu, step, params=""):
    scenario = tmp_path / "bad_step.toml"
    scenario.write_text(f"""name = "bad_step"
connections = []
[simulation]
stop_time = 0.03
step = {step!r}
[components.arm]
fmu = "{arm_fmu}"
parameters = {{ {params} }}
[output]
variables = ["arm.shoulder.q"]
""")
    return scenario


@pytest.mark.parametrize("step, params, reason", [
    (0.003, "", "the step 0.003 s is not an integer multiple of timestep = 0.002 s"),
    (0.01, "timestep = 0.004", "the step 0.01 s is not an integer multiple of timestep = 0.004 s"),
    (0.01, "substeps = 3", "the step 0.01 s must equal substeps x timestep = 3 x 0.002 s = 0.006 s"),
])
def test_step_not_a_multiple_of_the_physics_step_is_bad_input(arm_fmu, tmp_path, capsys,
                                                             step, params, reason):
    """A communication step the FMU's physics step cannot make (with the scenario's own
    timestep/substeps) is refused before the run starts: one line, exit 2, no results."""
    from cosim.commands.cli import main

    scenario = _step_scenario(tmp_path, arm_fmu, step, params)
    code = main(["run", str(scenario), "--out", str(tmp_path / "run"), "--quiet", "--no-plots"])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert len(err.splitlines()) == 1 and reason in err and "components.arm.step" in err
    assert not (tmp_path / "run" / "results.csv").exists()


def test_step_constraint_is_declared_in_a_valid_model_description(arm_fmu, tmp_path, capsys):
    """The vendor annotation passes fmpy's schema validation, and steps that fit run."""
    from cosim.commands.cli import main
    from cosim.fmi.step_constraint import StepConstraint, read_step_constraint

    md = read_model_description(str(arm_fmu), validate=True)
    assert read_step_constraint(arm_fmu, md) == StepConstraint("timestep", "substeps")
    ok = _step_scenario(tmp_path, arm_fmu, 0.006, "substeps = 3")
    assert main(["run", str(ok), "--out", str(tmp_path / "ok"), "--quiet", "--no-plots"]) == 0


def test_set_reaches_a_parameter_whose_name_has_a_dot(arm_fmu, tmp_path):
    """``--set 'components.arm.parameters."shoulder.q_0"=0.4'``: the quoted part keeps its dot
    (a TOML dotted key), so the FMU starts the shoulder at 0.4 rad."""
    from cosim.commands.cli import main

    scenario = _step_scenario(tmp_path, arm_fmu, 0.01)
    out = tmp_path / "run"
    assert main(["run", str(scenario), "--out", str(out), "--quiet", "--no-plots",
                 "--set", 'components.arm.parameters."shoulder.q_0"=0.4']) == 0
    with open(out / "results.csv", newline="") as fh:
        first = next(csv.DictReader(fh))
    assert float(first["arm.shoulder.q"]) == pytest.approx(0.4, abs=1e-15)
