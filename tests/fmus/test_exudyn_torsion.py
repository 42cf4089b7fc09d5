"""Blade torsion in the exudyn NREL 5-MW (``FlexSettings.blade_torsion``): the torsion hinges
against independent references (the tip twist of a tip torque, int ds / GJ; the first torsion
frequency of a fine finite-element torsion model of the same deck data), Table 9-1 with torsion
on, the generalized joint forces against finite differences of the virtual work, the angle of
attack seeing the elastic twist, and the aerodynamic-centre data against the AeroDyn twist."""
import numpy as np
import pytest

exu = pytest.importorskip("exudyn")

from cosim.models.turbine.elastic_data import DATA_DIR, elastic_properties  # noqa: E402
from cosim.models.turbine.flexible_modes import (  # noqa: E402
    parked_frequencies,
    published_frequencies,
    torsion_cantilever_frequencies,
)
from cosim.models.turbine.flexible_tree import TreeSpec, add_beam, discretise  # noqa: E402

L_BLADE = 61.5   # m, tip radius 63 - hub radius 1.5 (Jonkman 2009 Table 1-1)


def test_tip_torque_twists_the_blade_by_the_integral_of_one_over_gj():
    """A 10 kN m tip torque on the 8-hinge blade (clamped, no gravity): the summed torsion-hinge
    angles equal T int_0^L ds / GJ(s) (trapezoid on 20001 points of the deck's GJ)."""
    from exudyn.itemInterface import NodeGenericODE2, ObjectKinematicTree

    ep = elastic_properties()
    d = discretise(L_BLADE, ep.blade_x, ep.blade_mass, ep.blade_ei_flap, ep.blade_ei_edge, 8,
                   twist=ep.blade_twist, polar=ep.blade_polar, gj=ep.blade_gj)
    spec = TreeSpec()
    links = add_beam(spec, -1, d, exu.JointType, (0.0,) * 3, (1.0,) * 3, ("f", "e", "t"))
    n = len(spec.types)
    torque = np.zeros((n, 3))
    torque[links[-1]] = [0.0, 0.0, -1e4]      # exudyn: a link torque t acts as -t
    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    node = mbs.AddNode(NodeGenericODE2(referenceCoordinates=[0.0] * n,
                                       initialCoordinates=[0.0] * n,
                                       initialCoordinates_t=[0.0] * n, numberOfODE2Coordinates=n))
    mbs.AddObject(ObjectKinematicTree(
        nodeNumber=node, jointTypes=spec.types, linkParents=spec.parents,
        jointTransformations=exu.Matrix3DList(spec.rot), jointOffsets=exu.Vector3DList(spec.offset),
        linkInertiasCOM=exu.Matrix3DList(spec.inertia), linkCOMs=exu.Vector3DList(spec.com),
        linkMasses=spec.mass, jointPControlVector=spec.kp, jointDControlVector=[0.0] * n,
        jointPositionOffsetVector=[0.0] * n, jointVelocityOffsetVector=[0.0] * n,
        gravity=[0.0, 0.0, 0.0], linkForces=exu.Vector3DList([[0.0] * 3] * n),
        linkTorques=exu.Vector3DList(torque.tolist())))
    mbs.Assemble()
    ss = exu.SimulationSettings()
    ss.staticSolver.verboseMode = 0
    ss.solution.file.write = False
    exu.SolveStatic(mbs, ss)
    q = np.array(mbs.systemData.GetODE2Coordinates())
    s = np.linspace(0.0, 1.0, 20001)
    compliance = np.trapezoid(1.0 / np.interp(s, ep.blade_x, ep.blade_gj), s * L_BLADE)
    assert q[spec.groups["t"]].sum() == pytest.approx(1e4 * compliance, rel=1e-3)
    assert np.max(np.abs(q[spec.groups["f"] + spec.groups["e"]])) < 1e-6   # no bending


def test_first_torsion_frequency_against_a_fine_torsion_model():
    """Full system, parked, generator and pitch locked: the lowest torsion-dominated mode against
    the clamped blade's first torsion frequency from 2000 linear elements (converged: 200
    elements agree within 0.1 %); no stored source gives a published value (README)."""
    ref = torsion_cantilever_frequencies(2000)
    assert torsion_cantilever_frequencies(200)[0] == pytest.approx(ref[0], rel=1e-3)
    f = parked_frequencies(torsion=True)
    assert f["torsion_1_share"] > 0.9
    assert f["torsion_1"] == pytest.approx(ref[0], rel=0.02)
    assert 5.0 < ref[0] < 6.2


def test_table_9_1_frequencies_within_5_percent_with_torsion():
    f = parked_frequencies(torsion=True)          # the plant's mesh
    for mode, ref in published_frequencies().items():
        assert f[mode] == pytest.approx(ref, rel=0.05), mode


def test_joint_forces_are_the_virtual_work_of_point_forces():
    from cosim.models.turbine.exudyn_nrel5mw import FlexibleTurbine, FlexSettings
    from cosim.models.turbine.flexible_tree import point_force_function, point_kinematics_function

    t = FlexibleTurbine(settings=FlexSettings(blade_torsion=True)).tree
    links, local = [int(t.blade_links[1][5]), int(t.blade_links[2][8])], [1.3, 0.4]
    rng = np.random.default_rng(0)
    q, F = rng.normal(0, 0.05, t.n), rng.normal(0, 1.0, (2, 3))
    Q = np.array(point_force_function(t.spec, links, local)(q, F)).ravel()
    kin = point_kinematics_function(t.spec, links, local, t.rotor)
    h, fd = 1e-6, np.zeros(t.n)
    for i in range(t.n):
        dq = np.zeros(t.n)
        dq[i] = h
        fd[i] = np.sum((np.array(kin(q + dq, q * 0)[0]) - np.array(kin(q - dq, q * 0)[0]))
                       / (2 * h) * F)
    assert Q == pytest.approx(fd, abs=1e-6 * np.max(np.abs(fd)))


def test_angle_of_attack_sees_the_elastic_twist():
    """A nose-up twist of 0.02 rad per torsion hinge raises each element's angle of attack by
    the sum of the hinge angles inboard of it (the tree's own kinematics unchanged otherwise)."""
    from cosim.models.turbine.exudyn_nrel5mw import FlexibleTurbine, FlexSettings, default_params

    ft = FlexibleTurbine(settings=FlexSettings(blade_torsion=True))
    ft.q = default_params(ft.p)
    ft.pitch_state = np.array([0.05, 0.0])
    N = ft.geo.r.size
    ft.u_n, ft.u_t = 2.0 * np.ones(N), np.zeros(N)
    qq = np.zeros(ft.tree.n)
    qq[ft.i_gen] = 0.3
    ft.set_coordinates(qq, np.where(np.arange(ft.tree.n) == ft.i_gen, 1.2, 0.0))
    a0 = ft.aero_loads(11.0, ft.q)["alpha"]
    tors = sum((ft.tree.groups[f"blade{b}_3"] for b in (1, 2, 3)), [])
    qq[tors] = 0.02
    ft.set_coordinates(qq, np.where(np.arange(ft.tree.n) == ft.i_gen, 1.2, 0.0))
    a1 = ft.aero_loads(11.0, ft.q)["alpha"]
    hinges_in = np.searchsorted(ft.tree.blade_disc.hinge_s, ft.p.blade.r - ft.p.hub_radius)
    expected = 0.02 * np.tile(hinges_in, 3)
    # the twisted hinges also turn the element velocities a little: 2e-3 rad
    assert a1 - a0 == pytest.approx(expected, abs=2e-3)
    assert np.all(ft.elastic_twist() == pytest.approx(expected, abs=1e-12))


def test_aerodynamic_centre_offsets_follow_the_aerodynamic_twist():
    """AeroDyn's BlCrvAC/BlSwpAC are one chordwise offset turned by the twist: their ratio is
    tan(twist) at every element, and outboard the offset is 1/8 chord (quarter chord ahead of
    a pitch axis at 37.5 % chord)."""
    ac = np.loadtxt(DATA_DIR / "nrel5mw_blade_torsion_aero.txt", comments="#", ndmin=2)
    el = np.loadtxt(DATA_DIR / "nrel5mw_blade.txt", comments="#", ndmin=2)
    big = np.abs(ac[:, 4]) > 0.05
    assert ac[big, 3] / ac[big, 4] == pytest.approx(np.tan(np.radians(el[big, 3])), abs=2e-3)
    assert ac[4:, 1] / ac[4:, 2] == pytest.approx(0.125, abs=2e-3)


@pytest.mark.slow
def test_torsion_pluck_against_the_eigen_analysis_and_the_fine_model():
    """Time domain (blade 1 twisted and released, gravity on, 6 s at 2 ms) against the
    eigen-analysis (1 %) and the 2000-element clamped-blade torsion model (2 %)."""
    from cosim.models.turbine.flexible_pluck import torsion_pluck_frequency

    hz = torsion_pluck_frequency()
    assert hz == pytest.approx(parked_frequencies(torsion=True)["torsion_1"], rel=0.01)
    assert hz == pytest.approx(torsion_cantilever_frequencies()[0], rel=0.02)


@pytest.mark.slow
def test_steady_8_ms_with_torsion_against_the_published_peak_cp():
    """Below rated the elastic twist is small: the torsion plant FMU at the nrel5mw operating
    point of 8 m/s gives the aerodynamic power of Cp = 0.482 (Jonkman et al. 2009, Table 7-2)
    within 3 % and the TSR-7.55 rotor speed within 2 %."""
    from cosim.fmus.exudyn_turbine import build, steady_run
    from cosim.models.turbine.params import nrel5mw

    p = nrel5mw()
    mean, _ = steady_run(build, 8.0, start={"blade_torsion": 1})
    area = np.pi * (p.tip_radius * np.cos(p.precone)) ** 2       # 12 445 m^2 (report p. 3)
    assert mean["aero_power"] == pytest.approx(0.5 * 1.225 * area * 8.0 ** 3 * 0.482, rel=0.03)
    assert mean["rotor_speed"] == pytest.approx(7.55 * 8.0 / p.tip_radius, rel=0.02)
