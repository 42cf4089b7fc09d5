"""A model laid out as the public MJCF suites lay theirs out (dm_control's ``suite/*.xml``): the
model includes ``./common/*.xml`` files, one of which includes a file next to it (MuJoCo finds a
nested include relative to the including file when it is not in the model's folder), a texture
read from a PNG file, ``<default>`` classes with ``childclass``, a ``ctrllimited`` motor and
hinges without a range.  ``cosim wrap mujoco`` bundles every file, and the FMU steps as MuJoCo
steps the original file."""
from __future__ import annotations

import struct
import zlib

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from fmpy import read_model_description, simulate_fmu  # noqa: E402

from cosim.fmus.mujoco_wrap import wrap_mujoco  # noqa: E402

MODEL = """<mujoco model="cart-pole">
  <include file="./common/materials.xml"/>
  <include file="./common/visual.xml"/>
  <option timestep="0.01" integrator="RK4"><flag contact="disable" energy="enable"/></option>
  <default>
    <default class="pole">
      <joint type="hinge" axis="0 1 0" damping="0.003"/>
      <geom type="capsule" fromto="0 0 0 0 0 1" size="0.045" material="self" mass=".1"/>
    </default>
  </default>
  <worldbody>
    <geom name="floor" pos="0 0 -.05" size="4 4 .2" type="plane" material="grid"/>
    <body name="cart" pos="0 0 1">
      <joint name="slider" type="slide" axis="1 0 0" damping="5e-4"/>
      <geom name="cart" type="box" size="0.2 0.15 0.1" material="self" mass="1"/>
      <body name="pole_1" childclass="pole">
        <joint name="hinge_1"/>
        <geom name="pole_1"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="slide" joint="slider" gear="10" ctrllimited="true" ctrlrange="-1 1"/>
  </actuator>
</mujoco>
"""
MATERIALS = """<mujoco>
  <include file="skybox.xml"/>
  <asset>
    <texture name="grid" type="2d" file="common/grid.png"/>
    <material name="grid" texture="grid" texrepeat="1 1"/>
    <material name="self" rgba=".7 .5 .3 1"/>
  </asset>
</mujoco>
"""
SKYBOX = """<mujoco><asset>
  <texture name="skybox" type="skybox" builtin="gradient" rgb1=".4 .6 .8" rgb2="0 0 0"
           width="8" height="8"/>
</asset></mujoco>
"""
VISUAL = '<mujoco><visual><map znear=".01"/></visual></mujoco>\n'


def png(width: int = 2, height: int = 2) -> bytes:
    """A small RGB PNG image."""
    def chunk(kind: bytes, data: bytes) -> bytes:
        return (struct.pack(">I", len(data)) + kind + data
                + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF))
    rows = b"".join(b"\x00" + b"\x80\x40\x20" * width for _ in range(height))
    header = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", zlib.compress(rows))
            + chunk(b"IEND", b""))


@pytest.fixture(scope="module")
def suite(tmp_path_factory):
    root = tmp_path_factory.mktemp("suite")
    (root / "common").mkdir()
    (root / "common" / "materials.xml").write_text(MATERIALS)
    (root / "common" / "skybox.xml").write_text(SKYBOX)     # included by materials.xml
    (root / "common" / "visual.xml").write_text(VISUAL)
    (root / "common" / "grid.png").write_bytes(png())
    (root / "cartpole.xml").write_text(MODEL)
    return root


def test_nested_include_next_to_its_includer_is_bundled(suite, tmp_path):
    """The FMU carries every file at its relative path, the nested include included, and runs
    as MuJoCo runs the original: same states after 1 s with the control beyond its range
    (clamped by MuJoCo to the ctrlrange the input declares as min/max)."""
    import zipfile

    fmu = wrap_mujoco(suite / "cartpole.xml", tmp_path / "CartPole.fmu")
    with zipfile.ZipFile(fmu) as z:
        names = set(z.namelist())
    for f in ("cartpole.xml", "common/materials.xml", "common/skybox.xml", "common/visual.xml",
              "common/grid.png"):
        assert f"resources/mujoco_model/{f}" in names, f
    md = {v.name: v for v in read_model_description(str(fmu)).modelVariables}
    assert (float(md["slide"].min), float(md["slide"].max)) == (-1.0, 1.0)
    assert float(md["hinge_1.damping"].start) == 0.003              # from the <default> class
    states = ["slider.q", "hinge_1.q", "slider.qd", "hinge_1.qd"]
    u, t_end = 1.5, 1.0
    res = simulate_fmu(str(fmu), stop_time=t_end, step_size=0.02, output_interval=0.02,
                       start_values={"hinge_1.q_0": 0.1}, output=states,
                       input=np.array([(0.0, u), (t_end, u)],
                                      dtype=[("time", float), ("slide", float)]))
    m = mujoco.MjModel.from_xml_path(str(suite / "cartpole.xml"))
    d = mujoco.MjData(m)
    d.qpos[1], d.ctrl[0] = 0.1, u
    for _ in range(round(t_end / m.opt.timestep)):
        mujoco.mj_step(m, d)
    expected = np.concatenate([d.qpos, d.qvel])
    assert np.max(np.abs(expected)) > 0.1                           # it moved
    np.testing.assert_allclose([res[s][-1] for s in states], expected, rtol=1e-12, atol=1e-12)



def test_a_sensor_named_as_an_actuator_gets_its_own_variable(suite, tmp_path):
    """MuJoCo names actuators and sensors apart (dm_control's finger has an actuator and a
    sensor 'proximal'): the sensor's output is ``<name>.sensor``, and it reads the sensor (here
    the slider's position), while ``<name>`` stays the actuator's input."""
    model = suite / "cartpole_sensor.xml"
    model.write_text(MODEL.replace("</actuator>", "</actuator>\n  <sensor><jointpos "
                                   'name="slide" joint="slider"/></sensor>'))
    fmu = wrap_mujoco(model, tmp_path / "CartPoleSensor.fmu")
    md = {v.name: v.causality for v in read_model_description(str(fmu)).modelVariables}
    assert md["slide"] == "input" and md["slide.sensor"] == "output"
    res = simulate_fmu(str(fmu), stop_time=0.5, step_size=0.02, output_interval=0.02,
                       output=["slide.sensor", "slider.q"],
                       input=np.array([(0.0, 0.5), (0.5, 0.5)],
                                      dtype=[("time", float), ("slide", float)]))
    assert abs(res["slider.q"][-1]) > 0.01                          # it moved
    np.testing.assert_array_equal(res["slide.sensor"], res["slider.q"])
