"""The exudyn NREL 5-MW structure (cosim.models.turbine.flexible_tree): exudyn's link-load
convention, the numpy/CasADi kinematics against exudyn's sensors, the RFEM blade against a fine
geometrically exact beam (exudyn ObjectBeamGeometricallyExact, 40 elements), and the full-system
frequencies against Jonkman et al. 2009 Table 9-1."""
import numpy as np
import pytest

exu = pytest.importorskip("exudyn")
from exudyn.itemInterface import (  # noqa: E402
    GenericJoint,
    LoadForceVector,
    MarkerBodyRigid,
    MarkerNodePosition,
    MarkerNodeRigid,
    NodeGenericODE2,
    NodeRigidBodyRotVecLG,
    ObjectBeamGeometricallyExact,
    ObjectGround,
    ObjectKinematicTree,
)

from cosim.models.turbine.elastic_data import elastic_properties  # noqa: E402
from cosim.models.turbine.flexible_modes import TABLE_SEGMENTS, parked_frequencies, published_frequencies  # noqa: E402
from cosim.models.turbine.flexible_tree import (  # noqa: E402
    Kinematics,
    TreeSpec,
    add_beam,
    discretise,
    point_kinematics_function,
)

L_BLADE = 61.5   # m, tip radius 63 - hub radius 1.5 (Jonkman 2009 Table 1-1)


def _static(mbs):
    ss = exu.SimulationSettings()
    ss.staticSolver.verboseMode = 0
    ss.solution.file.write = False       # exudyn writes solution/ into the working directory
    exu.SolveStatic(mbs, ss)
    return np.array(mbs.systemData.GetODE2Coordinates())


def _tree(mbs, spec, forces=None, torques=None):
    n = len(spec.types)
    node = mbs.AddNode(NodeGenericODE2(referenceCoordinates=[0.0] * n, initialCoordinates=[0.0] * n,
                                       initialCoordinates_t=[0.0] * n, numberOfODE2Coordinates=n))
    zeros = [[0.0, 0.0, 0.0]] * n
    return mbs.AddObject(ObjectKinematicTree(
        nodeNumber=node, jointTypes=spec.types, linkParents=spec.parents,
        jointTransformations=exu.Matrix3DList(spec.rot), jointOffsets=exu.Vector3DList(spec.offset),
        linkInertiasCOM=exu.Matrix3DList(spec.inertia), linkCOMs=exu.Vector3DList(spec.com),
        linkMasses=spec.mass, jointPControlVector=spec.kp, jointDControlVector=spec.kd,
        jointPositionOffsetVector=[0.0] * n, jointVelocityOffsetVector=[0.0] * n,
        linkForces=exu.Vector3DList(forces if forces is not None else zeros),
        linkTorques=exu.Vector3DList(torques if torques is not None else zeros)))


def test_link_loads_convention_of_exudyn_kinematic_tree():
    """Two rigid links (hinges about y at z = 0 and z = 1 m, springs 100 and 1000 N m/rad): a
    1 N force along +x at z = 1.5 m on link 2 must bend the hinges by 1.5/100 and 0.5/1000 rad.
    FlexibleTurbine passes such a force as linkForces = -F, linkTorques = -(p x F); if exudyn
    changes its convention this test fails."""
    jt = exu.JointType
    spec = TreeSpec()
    a = spec.add(jt.RevoluteY, -1, mass=1.0, com=(0, 0, 0.5), inertia=np.eye(3) * 1e-3, kp=100.0)
    spec.add(jt.RevoluteY, a, offset=(0, 0, 1), mass=1.0, com=(0, 0, 0.5),
             inertia=np.eye(3) * 1e-3, kp=1000.0)
    F, p = np.array([1.0, 0, 0]), np.array([0, 0, 1.5])
    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    _tree(mbs, spec, forces=[[0, 0, 0], list(-F)], torques=[[0, 0, 0], list(-np.cross(p, F))])
    mbs.Assemble()
    q = _static(mbs)
    assert q == pytest.approx([0.015, 0.0005], rel=1e-3)


def test_point_kinematics_match_exudyn_sensors():
    from exudyn.itemInterface import SensorKinematicTree

    from cosim.models.turbine.exudyn_nrel5mw import FlexibleTurbine

    ft = FlexibleTurbine()
    rng = np.random.default_rng(1)
    q, qd = rng.normal(0, 0.05, ft.tree.n), rng.normal(0, 0.3, ft.tree.n)
    link = ft.tree.blade_links[1][5]
    fn = point_kinematics_function(ft.tree.spec, [link], [1.3], ft.tree.rotor)
    s_p = ft.mbs.AddSensor(SensorKinematicTree(objectNumber=ft.tree.object, linkNumber=link,
                                               localPosition=[0, 0, 1.3], writeToFile=False,
                                               outputVariableType=exu.OutputVariableType.Position))
    s_v = ft.mbs.AddSensor(SensorKinematicTree(objectNumber=ft.tree.object, linkNumber=link,
                                               localPosition=[0, 0, 1.3], writeToFile=False,
                                               outputVariableType=exu.OutputVariableType.Velocity))
    ft.mbs.Assemble()
    ft.set_coordinates(q, qd)
    pos, vel, _ = fn(q, qd)
    assert np.array(pos).ravel() == pytest.approx(ft.mbs.GetSensorValues(s_p), abs=1e-9)
    assert np.array(vel).ravel() == pytest.approx(ft.mbs.GetSensorValues(s_v), abs=1e-9)
    A, o, _, _ = Kinematics(ft.tree.spec)(q, qd)
    assert o[link] + A[link][:, 2] * 1.3 == pytest.approx(np.array(pos).ravel(), abs=1e-9)


def _ge_blade(n_el, tip_force=None):
    """Reference: clamped NREL 5-MW blade (untwisted, along x) of geometrically exact beams."""
    ep = elastic_properties()
    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    xs = np.linspace(0, L_BLADE, n_el + 1)
    nodes = [mbs.AddNode(NodeRigidBodyRotVecLG(referenceCoordinates=[x, 0, 0, 0, 0, 0])) for x in xs]
    for i in range(n_el):
        xm = 0.5 * (xs[i] + xs[i + 1]) / L_BLADE
        prop = {k: np.interp(xm, ep.blade_x, getattr(ep, k))
                for k in ("blade_mass", "blade_ei_flap", "blade_ei_edge", "blade_gj", "blade_polar")}
        sec = exu.BeamSection()
        sec.massPerLength = prop["blade_mass"]
        # axial and shear stiffness large (Euler-Bernoulli limit), flap about y, edge about z
        sec.stiffnessMatrix = np.diag([1e11, 1e10, 1e10, prop["blade_gj"], prop["blade_ei_flap"],
                                       prop["blade_ei_edge"]])
        ip = prop["blade_polar"]
        sec.inertia = np.diag([ip, 1e-3 * ip + 1, 1e-3 * ip + 1])
        mbs.AddObject(ObjectBeamGeometricallyExact(nodeNumbers=[nodes[i], nodes[i + 1]],
                                                   length=xs[i + 1] - xs[i], sectionData=sec))
    ground = mbs.AddObject(ObjectGround())
    mbs.AddObject(GenericJoint(markerNumbers=[
        mbs.AddMarker(MarkerBodyRigid(bodyNumber=ground, localPosition=[0, 0, 0])),
        mbs.AddMarker(MarkerNodeRigid(nodeNumber=nodes[0]))], constrainedAxes=[1] * 6))
    if tip_force is not None:
        mbs.AddLoad(LoadForceVector(markerNumber=mbs.AddMarker(MarkerNodePosition(
            nodeNumber=nodes[-1])), loadVector=tip_force))
    mbs.Assemble()
    return mbs, nodes


def _rfem_blade(n_seg, tip_force=0.0):
    """The plant's RFEM blade, clamped, untwisted, along z; tip force along +x (flap)."""
    ep = elastic_properties()
    d = discretise(L_BLADE, ep.blade_x, ep.blade_mass, ep.blade_ei_flap, ep.blade_ei_edge, n_seg,
                   polar=ep.blade_polar)
    spec = TreeSpec()
    pieces = add_beam(spec, -1, d, exu.JointType, (0.0, 0.0), (1.0, 1.0), ("flap", "edge"))
    n = len(spec.types)
    F = np.array([tip_force, 0, 0])
    f, t = np.zeros((n, 3)), np.zeros((n, 3))
    f[pieces[-1]] = -F                                        # convention: see test above
    t[pieces[-1]] = -np.cross([0, 0, L_BLADE], F)
    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    _tree(mbs, spec, forces=f.tolist(), torques=t.tolist())
    mbs.Assemble()
    return mbs, spec, d


def test_rfem_blade_matches_geometrically_exact_reference():
    """8 rigid segments (the plant's choice) against 40 geometrically exact elements: tip flap
    deflection under a 10 kN tip load and the first flap and edge frequencies within 3 %."""
    import exudyn.solver as es

    mbs, nodes = _ge_blade(40, tip_force=[0, 0, 1e4])
    _static(mbs)
    tip_ref = mbs.GetNodeOutput(nodes[-1], exu.OutputVariableType.Displacement)[2]
    mbs, _ = _ge_blade(40)
    ss = exu.SimulationSettings()
    ss.solution.file.write = False
    f_ref, _ = es.ComputeODE2Eigenvalues(mbs, ss, convert2Frequencies=True, numberOfEigenvalues=4)
    flap_ref, edge_ref = f_ref[0], f_ref[1]          # 0.67 / 1.08 Hz (flap softer than edge)

    mbs, spec, d = _rfem_blade(8, tip_force=1e4)
    q = _static(mbs)
    A, o, _, _ = Kinematics(spec)(q, np.zeros_like(q))
    tip = o[-1] + A[-1][:, 2] * (L_BLADE - d.hinge_s[-1])
    assert tip[0] == pytest.approx(tip_ref, rel=0.03)
    mbs, _, _ = _rfem_blade(8)
    M, K, _ = es.ComputeLinearizedSystem(mbs, ss)
    import scipy.linalg as sl
    f = np.sqrt(sl.eigh(K, M, eigvals_only=True)[:2]) / (2 * np.pi)
    assert f[0] == pytest.approx(flap_ref, rel=0.03)
    assert f[1] == pytest.approx(edge_ref, rel=0.03)
    assert 0.6 < flap_ref < 0.75 and 1.0 < edge_ref < 1.15     # isolated-blade range (BModes)


def test_full_system_frequencies_within_5_percent_of_table_9_1():
    """All 13 rows at the plant's own discretisation (``TABLE_SEGMENTS``, ``FlexSettings``'
    default; against a finer one in tests/models/test_exudyn_table9_1.py)."""
    f = parked_frequencies(n_blade=TABLE_SEGMENTS[0], n_tower=TABLE_SEGMENTS[1])
    pub = published_frequencies()
    assert len(pub) == 13
    for mode, ref in pub.items():
        assert f[mode] == pytest.approx(ref, rel=0.05), mode
