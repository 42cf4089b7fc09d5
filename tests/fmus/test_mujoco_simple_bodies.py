"""Mass and armature of a 'simple' MuJoCo body -- slide joints only and no child bodies (a point
mass, dm_control's point_mass.xml; a block on a rail) -- set as FMU parameters: MuJoCo takes
such a body's mass matrix from constants it computes when it compiles the model (``dof_M0``),
so the slave and the reduced model recompute them (``mj_setConst``) after each change.
References: MuJoCo's compiler on the file with the new values written into the XML, and the
closed form of a block on a rail (acceleration = gear u / (m + armature))."""
from __future__ import annotations

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from fmpy import simulate_fmu  # noqa: E402

from cosim.fmus.mujoco_wrap import wrap_mujoco  # noqa: E402
from cosim.models.fmu_reduced import reduced_model  # noqa: E402

BLOCK = """<mujoco model="block">
  <option timestep="0.01"><flag contact="disable" gravity="disable"/></option>
  <worldbody>
    <body name="block">
      <joint name="x" type="slide" axis="1 0 0" damping="0.2" armature="{armature}"/>
      <joint name="y" type="slide" axis="0 1 0"/>
      <geom type="sphere" size="0.05" mass="{mass}"/>
    </body>
  </worldbody>
  <actuator><motor name="push" joint="x" gear="3"/></actuator>
</mujoco>
"""
NEW = {"block.mass": 2.0, "x.armature": 0.1}


@pytest.fixture(scope="module")
def block(tmp_path_factory):
    root = tmp_path_factory.mktemp("block")
    (root / "block.xml").write_text(BLOCK.format(mass=0.5, armature=0.0))
    (root / "block_new.xml").write_text(BLOCK.format(mass=NEW["block.mass"],
                                                     armature=NEW["x.armature"]))
    return root


def test_fmu_with_new_mass_and_armature_steps_as_the_recompiled_file(block, tmp_path):
    """1 s under a constant push: the FMU with block.mass and x.armature set equals mj_step on
    the file compiled with those values (and differs from the file's own values)."""
    fmu = wrap_mujoco(block / "block.xml", tmp_path / "Block.fmu")
    m = mujoco.MjModel.from_xml_path(str(block / "block_new.xml"))
    assert m.body_simple[1] == 2                                    # MuJoCo: a simple body
    d = mujoco.MjData(m)
    d.ctrl[0] = 0.4
    for _ in range(100):
        mujoco.mj_step(m, d)
    res = {}
    for key, params in (("new", NEW), ("file", {})):
        res[key] = simulate_fmu(str(fmu), stop_time=1.0, step_size=0.02, output_interval=0.02,
                                start_values=params, output=["x.q", "x.qd"],
                                input=np.array([(0.0, 0.4), (1.0, 0.4)],
                                               dtype=[("time", float), ("push", float)]))
    got = [res["new"]["x.q"][-1], res["new"]["x.qd"][-1]]
    np.testing.assert_allclose(got, [d.qpos[0], d.qvel[0]], rtol=1e-12)
    assert res["file"]["x.qd"][-1] > 2 * got[1]                     # the lighter block is faster


def test_reduced_model_believes_the_new_mass(block):
    """model = 'fmu' with parameters {block.mass, x.armature}: B of the rate is
    gear / (m + armature) = 3 / 2.1, damping -0.2 / 2.1 (the file's values: 3 / 0.5)."""
    fmu = wrap_mujoco(block / "block.xml")
    states = ["x.q", "y.q", "x.qd", "y.qd"]
    lin = reduced_model(fmu, states, ["push"], parameters=NEW).params
    assert lin.B[2, 0] == pytest.approx(3.0 / 2.1, rel=1e-8)
    assert lin.A[2, 2] == pytest.approx(-0.2 / 2.1, rel=1e-6)
    assert reduced_model(fmu, states, ["push"]).params.B[2, 0] == pytest.approx(6.0, rel=1e-8)
