"""NREL 5-MW as a flexible multibody kinematic tree in exudyn (minimal coordinates).

Formulation (chosen for speed, see README "exudyn plants"): the tower and each blade are rigid
finite elements (RFEM, Wittbrodt et al., "Rigid Finite Element Method in Analysis of Dynamics of
Offshore Structures", Springer 2013, ch. 2): a beam of length L cut into n segments of length
l = L/n gets a spring-hinge at the middle of each segment, s_i = (i + 1/2) l, with the stiffness of
that segment concentrated in it, k_i = 1 / int_{i l}^{(i+1) l} ds / EI(s), placed where it gives a tip
load's deflection exactly (see ``discretise``; not the segment middle, because the NREL blade's EI
falls by 1e5 from root to tip); the rigid pieces between
hinges carry the distributed mass (exact mass, first and second moments).  Every hinge has two
revolute joints (flap and edge for a blade, about the principal axes turned by the local structural
twist and the pitch; fore-aft and side-side for the tower).  Blade torsion (``torsion=True``): a
third revolute joint per blade hinge, about the blade axis, with the segment's torsional stiffness
k_t,i = 1 / int ds / GJ(s) (exact tip twist under a tip torque), the pieces' polar mass
inertia int i_p(s) ds and their section inertias about the bending axes (BeamDyn K66, M66, M44,
M55, ``elastic_data``: the chordwise mass spread gives the centrifugal twisting moment); without
it torsion is rigid and the pieces are rods.  Geometric (centrifugal
and gravitational) stiffening comes from the multibody kinematics itself.  exudyn's
``ObjectKinematicTree`` assembles and integrates these equations in C++ (O(n) recursive dynamics).

Global frame: x downwind (along the wind), z up, y = z x x; tower base at the origin.  Tree:
tower hinges -> tower top (+ nacelle) -> generator (revolute about the tilted shaft; inertia
N^2 J_g, i.e. the HSS generator seen on the LSS) -> rotor (revolute relative to the generator:
shaft torsion spring/damper) with the hub -> per blade a pitch joint (revolute about the blade
axis, coordinate = -pitch) -> blade hinges.  Stiffness-proportional structural damping per hinge,
c_i = 2 zeta k_i / omega_1 (omega_1: first free-vibration frequency of that direction).

``build_tree(mbs, ...) -> TreeModel`` adds the node, the tree and sensors to an exudyn MainSystem.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .elastic_data import ElasticProps, elastic_properties
from .params import TurbineParams

#: first-mode frequencies (Hz) used only to set stiffness-proportional damping (Jonkman 2009 Table 9-1)
DAMPING_FREQ = {"flap": 0.68, "edge": 1.08, "tower": 0.32,
                # first blade torsion, Hz, rounded: this model's eigen-analysis gives 5.58 Hz
                # with 8 hinges (no published value is stored here; see flexible_modes)
                "torsion": 5.7}

#: the plant's RFEM mesh: segments per blade, segments of the tower (``FlexSettings``' default and
#: the mesh at which ``flexible_modes.table_9_1`` is checked against Jonkman et al. 2009,
#: NREL/TP-500-38060, Table 9-1).  With 10 tower segments the worst row, the 2nd tower
#: side-to-side mode, is +4.94 % (blade torsion off) / +4.87 % (on) from the report's 2.9361 Hz
#: (FAST column); 4 segments gave +5.75 / +5.69 %, 8 gave +5.02 / +4.96 %.  The margin is thin
#: at any mesh: finer blade meshes settle near +4.7 to +4.8 % (docs/howto/exudyn.md,
#: "Validation"; benchmarks/records/exudyn_table9_1)
PLANT_SEGMENTS = (8, 10)


@dataclass(frozen=True)
class Discretisation:
    """RFEM cut of one beam: hinge positions (n,), flap/FA and edge/SS hinge stiffness (n,),
    rigid pieces (n + 1: root piece to tip piece) mass, COM, inertia perpendicular to the axis
    and polar inertia, the structural twist at the hinges (rad) and the torsional hinge
    stiffness (n,), N m/rad (zeros without GJ)."""

    hinge_s: np.ndarray
    k1: np.ndarray
    k2: np.ndarray
    piece_mass: np.ndarray
    piece_com: np.ndarray       # absolute position along the beam, m
    piece_iperp: np.ndarray     # kg m^2 about the piece COM
    piece_ipolar: np.ndarray    # kg m^2 about the beam axis
    twist: np.ndarray
    kt: np.ndarray = None
    piece_iedge: np.ndarray = None   # kg m^2, section inertia about the edge-bending axis (M44)
    piece_iflap: np.ndarray = None   # kg m^2, about the flap-bending axis (M55)


def discretise(length, x, mass, ei1, ei2, n, twist=None, polar=None, gj=None, i_edge=None,
               i_flap=None, fine=4001) -> Discretisation:
    """RFEM cut of a beam with properties tabulated at span fractions ``x`` into ``n`` segments."""
    s = np.linspace(0.0, length, fine)
    m = np.interp(s / length, x, mass)
    f1 = 1.0 / np.interp(s / length, x, ei1)
    f2 = 1.0 / np.interp(s / length, x, ei2)
    pol = np.zeros_like(s) if polar is None else np.interp(s / length, x, polar)
    ie = np.zeros_like(s) if i_edge is None else np.interp(s / length, x, i_edge)
    if_ = np.zeros_like(s) if i_flap is None else np.interp(s / length, x, i_flap)
    seg = length / n

    def integral(y, a, b):
        sel = (s >= a - 1e-12) & (s <= b + 1e-12)
        return np.trapezoid(y[sel], s[sel])

    k1 = np.array([1.0 / integral(f1, i * seg, (i + 1) * seg) for i in range(n)])
    k2 = np.array([1.0 / integral(f2, i * seg, (i + 1) * seg) for i in range(n)])
    kt = np.zeros(n) if gj is None else np.array(
        [1.0 / integral(1.0 / np.interp(s / length, x, gj), i * seg, (i + 1) * seg)
         for i in range(n)])
    # hinge where a tip load bends the segment exactly: (L - s_i)^2 = int (L - s)^2 / EI ds /
    # int 1 / EI ds (flap compliance; the NREL blade's EI falls by 1e5 from root to tip, and a
    # mid-segment hinge would overestimate the tip deflection by 37 %)
    hinge = np.array([length - np.sqrt(integral(f1 * (length - s) ** 2, i * seg, (i + 1) * seg)
                                       * k1[i]) for i in range(n)])
    bounds = np.concatenate([[0.0], hinge, [length]])
    pm, pc, pi, pp, pe, pf = [], [], [], [], [], []
    for a, b in zip(bounds[:-1], bounds[1:]):
        mm = integral(m, a, b)
        c = integral(m * s, a, b) / mm
        pm.append(mm)
        pc.append(c)
        pi.append(integral(m * (s - c) ** 2, a, b))
        pp.append(integral(pol, a, b))
        pe.append(integral(ie, a, b))
        pf.append(integral(if_, a, b))
    return Discretisation(hinge_s=hinge, k1=k1, k2=k2, piece_mass=np.array(pm),
                          piece_com=np.array(pc), piece_iperp=np.array(pi),
                          piece_ipolar=np.array(pp), twist=np.interp(hinge / length, x, twist)
                          if twist is not None else np.zeros(n), kt=kt,
                          piece_iedge=np.array(pe), piece_iflap=np.array(pf))


def rot_x(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def rot_y(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rot_z(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


@dataclass
class TreeSpec:
    """Lists of a kinematic tree under construction (one entry per joint/link)."""

    types: list = field(default_factory=list)
    parents: list = field(default_factory=list)
    rot: list = field(default_factory=list)
    offset: list = field(default_factory=list)
    inertia: list = field(default_factory=list)
    com: list = field(default_factory=list)
    mass: list = field(default_factory=list)
    kp: list = field(default_factory=list)
    kd: list = field(default_factory=list)
    groups: dict = field(default_factory=dict)

    def add(self, jtype, parent, rot=None, offset=(0, 0, 0), mass=0.0, com=(0, 0, 0),
            inertia=None, kp=0.0, kd=0.0, group=None) -> int:
        self.types.append(jtype)
        self.parents.append(parent)
        self.rot.append(np.eye(3) if rot is None else np.asarray(rot, float))
        self.offset.append(np.asarray(offset, float))
        self.mass.append(float(mass))
        self.com.append(np.asarray(com, float))
        self.inertia.append(np.zeros((3, 3)) if inertia is None else np.asarray(inertia, float))
        self.kp.append(float(kp))
        self.kd.append(float(kd))
        i = len(self.types) - 1
        if group is not None:
            self.groups.setdefault(group, []).append(i)
        return i

    def add_mass(self, link, mass, com, inertia_com):
        """Merge a rigid mass (COM and inertia in the link frame) into a link."""
        m0, c0, i0 = self.mass[link], self.com[link], self.inertia[link]
        m = m0 + mass
        c = (m0 * c0 + mass * np.asarray(com, float)) / m

        def shift(mm, d):
            d = np.asarray(d, float)
            return mm * (d @ d * np.eye(3) - np.outer(d, d))
        self.inertia[link] = i0 + shift(m0, c0 - c) + np.asarray(inertia_com) + shift(mass, com - c)
        self.mass[link], self.com[link] = m, c


def _beam_inertia(ip, ipol, i_edge=0.0, i_flap=0.0):
    """Inertia of a slender piece along the local z axis: diag(I_perp + I_edge, I_perp + I_flap,
    I_polar), I_edge / I_flap the section's own inertia about the edge- / flap-bending axis (local
    x / y; zero: a rod)."""
    return np.diag([ip + i_edge, ip + i_flap, max(ipol, 1e-6 * ip + 1e-9)])


def add_beam(spec: TreeSpec, parent, d: Discretisation, jt, zeta, omega, groups):
    """Append the hinges of a beam along the local z axis of ``parent``'s frame (the beam root at
    the parent joint origin; ``parent`` = -1: clamped to the ground at the origin).  Each hinge:
    joint about local y (flap / fore-aft) then about local x (edge / side-side), stiffness k1, k2
    and damping 2 zeta_i k_i / omega_i; with a third group name (``groups[2]``) also a joint about
    local z (torsion, stiffness kt, damping 2 zeta_3 kt / omega_3); the hinge frames are turned
    about -z by the structural twist.  With torsion the pieces also carry the section inertias
    about their bending axes (``piece_iedge``, ``piece_iflap``: the centrifugal twisting moment);
    without it they are rods.  Returns the link indices of the rigid pieces (root piece =
    parent)."""
    torsion = len(groups) > 2
    sect = (lambda k: (d.piece_iedge[k], d.piece_iflap[k])) if torsion and \
        d.piece_iedge is not None else (lambda k: (0.0, 0.0))
    pieces = [parent]
    if parent >= 0:
        spec.add_mass(parent, d.piece_mass[0], (0, 0, d.piece_com[0]),
                      _beam_inertia(d.piece_iperp[0], d.piece_ipolar[0], *sect(0)))
    prev_s, prev_tw = 0.0, 0.0
    for i, s in enumerate(d.hinge_s):
        tw = d.twist[i]
        c1 = 2 * zeta[0] * d.k1[i] / omega[0]
        c2 = 2 * zeta[1] * d.k2[i] / omega[1]
        a = spec.add(jt.RevoluteY, pieces[-1], rot=rot_z(-(tw - prev_tw)),
                     offset=(0, 0, s - prev_s), kp=d.k1[i], kd=c1, group=groups[0])
        b = spec.add(jt.RevoluteX, a, kp=d.k2[i], kd=c2, group=groups[1])
        if torsion:
            b = spec.add(jt.RevoluteZ, b, kp=d.kt[i], kd=2 * zeta[2] * d.kt[i] / omega[2],
                         group=groups[2])
        spec.add_mass(b, d.piece_mass[i + 1], (0, 0, d.piece_com[i + 1] - s),
                      _beam_inertia(d.piece_iperp[i + 1], d.piece_ipolar[i + 1], *sect(i + 1)))
        pieces.append(b)
        prev_s, prev_tw = s, tw
    return pieces


@dataclass
class TreeModel:
    """What ``build_tree`` added: object/node indices, coordinate groups, link indices."""

    spec: TreeSpec
    object: int
    node: int
    n: int
    groups: dict
    tower_top: int
    generator: int
    rotor: int
    pitch: list           # pitch-joint link per blade
    blade_links: list     # per blade: links of the rigid pieces (root piece = pitch link)
    blade_disc: Discretisation
    tower_disc: Discretisation
    apex: np.ndarray      # rotor apex in the global frame at zero deflection, m
    shaft_rot: np.ndarray


def tree_spec(p: TurbineParams, ep: ElasticProps, n_blade=PLANT_SEGMENTS[0],
              n_tower=PLANT_SEGMENTS[1], jt=None, torsion=False):
    """Kinematic-tree lists for the turbine (see module docstring).  ``jt``: exudyn.JointType;
    ``torsion``: blade torsion joints (groups ``blade{b}_3``)."""
    spec = TreeSpec()
    L_b = p.tip_radius - p.hub_radius
    bd = discretise(L_b, ep.blade_x, ep.blade_mass, ep.blade_ei_flap, ep.blade_ei_edge, n_blade,
                    twist=ep.blade_twist, polar=ep.blade_polar, gj=ep.blade_gj,
                    i_edge=ep.blade_i_edge, i_flap=ep.blade_i_flap)
    td = discretise(p.tower_height, ep.tower_x, ep.tower_mass, ep.tower_ei_fa, ep.tower_ei_ss,
                    n_tower)
    w_t = 2 * np.pi * DAMPING_FREQ["tower"]
    tower_links = add_beam(spec, -1, td, jt, (ep.tower_damping,) * 2, (w_t, w_t),
                           ("tower_fa", "tower_ss"))
    prev_s = td.hinge_s[-1]
    top = tower_links[-1]
    h_top = p.tower_height - prev_s          # tower top above the last hinge
    iy = ep.nacelle_yaw_inertia
    spec.add_mass(top, ep.nacelle_mass, np.array(ep.nacelle_cm) + (0, 0, h_top),
                  np.diag([ep.nacelle_roll_inertia, ep.nacelle_tilt_inertia, iy]))
    # shaft: x axis along the tilted shaft (downwind), upwind end up for a positive tilt
    shaft_rot = rot_y(p.shaft_tilt)
    gen = spec.add(jt.RevoluteX, top, rot=shaft_rot, offset=(0, 0, h_top + ep.twr2shft),
                   inertia=np.diag([p.gear_ratio ** 2 * p.gen_inertia, 0, 0]), group="generator")
    rotor = spec.add(jt.RevoluteX, gen, offset=(-p.overhang, 0, 0), kp=p.shaft_stiffness,
                     kd=p.shaft_damping, group="shaft")
    spec.add_mass(rotor, ep.hub_mass, (0, 0, 0),
                  np.diag([ep.hub_inertia, ep.hub_inertia / 2, ep.hub_inertia / 2]))  # assumed
    w_f, w_e = 2 * np.pi * DAMPING_FREQ["flap"], 2 * np.pi * DAMPING_FREQ["edge"]
    w_tor = 2 * np.pi * DAMPING_FREQ["torsion"]
    pitch, blades = [], []
    for b in range(p.n_blades):
        r_b = rot_x(2 * np.pi * b / p.n_blades) @ rot_y(p.precone)
        pl = spec.add(jt.RevoluteZ, rotor, rot=r_b, offset=r_b @ (0, 0, p.hub_radius),
                      group="pitch")
        pitch.append(pl)
        names = (f"blade{b + 1}_1", f"blade{b + 1}_2") + ((f"blade{b + 1}_3",) if torsion else ())
        blades.append(add_beam(spec, pl, bd, jt, (ep.blade_damping,) * 3, (w_f, w_e, w_tor),
                               names))
    apex = np.array([0, 0, p.tower_height + ep.twr2shft]) + shaft_rot @ (-p.overhang, 0, 0)
    return spec, dict(tower_top=top, generator=gen, rotor=rotor, pitch=pitch, blade_links=blades,
                      blade_disc=bd, tower_disc=td, apex=apex, shaft_rot=shaft_rot)


def build_tree(mbs, p: TurbineParams, ep: ElasticProps | None = None,
               n_blade=PLANT_SEGMENTS[0], n_tower=PLANT_SEGMENTS[1], gravity=9.80665,
               torsion=False) -> TreeModel:
    """Add the turbine's kinematic tree (node + ObjectKinematicTree) to ``mbs`` (``torsion``:
    blade torsion joints, see ``tree_spec``)."""
    import exudyn as exu
    from exudyn.itemInterface import NodeGenericODE2, ObjectGenericODE2, ObjectKinematicTree

    ep = ep or elastic_properties()
    spec, info = tree_spec(p, ep, n_blade, n_tower, exu.JointType, torsion=torsion)
    n = len(spec.types)
    node = mbs.AddNode(NodeGenericODE2(referenceCoordinates=[0.0] * n,
                                       initialCoordinates=[0.0] * n,
                                       initialCoordinates_t=[0.0] * n, numberOfODE2Coordinates=n))
    obj = mbs.AddObject(ObjectKinematicTree(
        nodeNumber=node, jointTypes=spec.types, linkParents=spec.parents,
        jointTransformations=exu.Matrix3DList(spec.rot), jointOffsets=exu.Vector3DList(spec.offset),
        linkInertiasCOM=exu.Matrix3DList(spec.inertia), linkCOMs=exu.Vector3DList(spec.com),
        linkMasses=spec.mass, baseOffset=[0.0, 0.0, 0.0], gravity=[0.0, 0.0, -gravity],
        jointPControlVector=spec.kp, jointDControlVector=spec.kd,
        jointPositionOffsetVector=[0.0] * n, jointVelocityOffsetVector=[0.0] * n,
        linkForces=exu.Vector3DList([[0.0, 0.0, 0.0]] * n),
        linkTorques=exu.Vector3DList([[0.0, 0.0, 0.0]] * n),
        jointForceVector=[0.0] * n))
    m_gen = generator_mass_correction(spec, info, p)
    mbs.AddObject(ObjectGenericODE2(nodeNumbers=[node], massMatrix=m_gen,
                                    stiffnessMatrix=np.zeros((n, n)),
                                    dampingMatrix=np.zeros((n, n))))
    return TreeModel(spec=spec, object=obj, node=node, n=n, groups=spec.groups, **info)


def generator_mass_correction(spec: TreeSpec, info: dict, p: TurbineParams) -> np.ndarray:
    """Constant mass matrix (n, n) that turns the generator link's kinetic energy into the geared
    generator's.  The link carries N^2 J_g about the shaft, so the tree gives it
    1/2 N^2 J_g (w_n + qd_g)^2 (w_n: the nacelle's angular velocity about the shaft, qd_g: the
    generator coordinate, LSS-equivalent); the HSS generator spinning at N qd_g relative to the
    nacelle has 1/2 J_g (w_n + N qd_g)^2.  The difference, with w_n = a . qd (a: the shaft-axis
    component of the tower joints' axes at the undeflected state, exact to first order in the
    tower's deflection), is 1/2 qd^T M qd with M = (1 - N^2) J_g a a^T + (N - N^2) J_g (a e_g^T +
    e_g a^T).  Without it a locked generator (Table 9-1: high-speed-shaft brake engaged) adds
    N^2 J_g = 5.0e6 kg m^2 of roll inertia to the nacelle."""
    n = len(spec.types)
    A, _, _, _ = Kinematics(spec)(np.zeros(n), np.zeros(n))
    gen = info["generator"]
    shaft = A[gen][:, 0]
    a = np.zeros(n)
    k = spec.parents[gen]
    while k >= 0:                      # joints between the ground and the nacelle
        a[k] = A[k][:, Kinematics._AXIS[str(spec.types[k]).split(".")[-1]]] @ shaft
        k = spec.parents[k]
    e = np.zeros(n)
    e[gen] = 1.0
    N, jg = p.gear_ratio, p.gen_inertia
    return (1 - N ** 2) * jg * np.outer(a, a) + (N - N ** 2) * jg * (np.outer(a, e) +
                                                                     np.outer(e, a))


class Kinematics:
    """Forward kinematics of a ``TreeSpec`` in numpy (exudyn's convention: the joint offset is
    added in the parent joint frame, then the constant transformation, then the joint rotation):
    A_k = A_p T_k R(q_k), o_k = o_p + A_p d_k, omega_k = omega_p + A_k e_k qd_k,
    v_k = v_p + omega_p x (o_k - o_p).  Cheaper than one exudyn sensor read per point."""

    _AXIS = {"RevoluteX": 0, "RevoluteY": 1, "RevoluteZ": 2}

    def __init__(self, spec: TreeSpec):
        n = len(spec.types)
        par = np.array(spec.parents)
        self.n = n
        self.parents = np.where(par < 0, n, par)          # index n: the base frame
        self.rot = np.array(spec.rot)
        self.offset = np.array(spec.offset)
        self.axis = np.array([self._AXIS[str(t).split(".")[-1]] for t in spec.types])
        depth = np.zeros(n, int)
        for k in range(n):
            depth[k] = 0 if par[k] < 0 else depth[par[k]] + 1
        self.levels = [np.flatnonzero(depth == d) for d in range(depth.max() + 1)]

    def _joint_rotations(self, q):
        c, s = np.cos(q), np.sin(q)
        R = np.zeros((self.n, 3, 3))
        for ax, (a, b) in enumerate(((1, 2), (0, 2), (0, 1))):
            sel = self.axis == ax
            R[sel, ax, ax] = 1.0
            R[sel, a, a] = c[sel]
            R[sel, b, b] = c[sel]
            sign = -1.0 if ax != 1 else 1.0     # rot_y has +s at (0, 2)
            R[sel, a, b] = sign * s[sel]
            R[sel, b, a] = -sign * s[sel]
        return R

    def __call__(self, q, qd):
        """Link frames (n, 3, 3), origins (n, 3), angular velocities (n, 3) and origin
        velocities (n, 3) in the global frame."""
        n = self.n
        A = np.zeros((n + 1, 3, 3))
        A[n] = np.eye(3)
        o, w, v = np.zeros((n + 1, 3)), np.zeros((n + 1, 3)), np.zeros((n + 1, 3))
        TR = self.rot @ self._joint_rotations(np.asarray(q, float))
        qd = np.asarray(qd, float)
        for idx in self.levels:
            p = self.parents[idx]
            A[idx] = A[p] @ TR[idx]
            o[idx] = o[p] + np.einsum("kij,kj->ki", A[p], self.offset[idx])
            w[idx] = w[p] + A[idx, :, self.axis[idx]] * qd[idx, None]
            v[idx] = v[p] + np.cross(w[p], o[idx] - o[p])
        return A[:n], o[:n], w[:n], v[:n]


def _symbolic_tree(spec: TreeSpec):
    """CasADi SX forward kinematics of a ``TreeSpec`` (``Kinematics``' convention): symbols q, qd
    and per link the frame A, origin o, angular velocity w and origin velocity v."""
    import casadi as ca

    n = len(spec.types)
    q, qd = ca.SX.sym("q", n), ca.SX.sym("qd", n)
    axes = [Kinematics._AXIS[str(t).split(".")[-1]] for t in spec.types]
    A, o, w, v = [None] * n, [None] * n, [None] * n, [None] * n
    for k in range(n):
        p = spec.parents[k]
        Ap, op, wp, vp = ((ca.SX.eye(3), ca.SX.zeros(3), ca.SX.zeros(3), ca.SX.zeros(3))
                          if p < 0 else (A[p], o[p], w[p], v[p]))
        c, s = ca.cos(q[k]), ca.sin(q[k])
        R = [ca.vertcat(ca.horzcat(1, 0, 0), ca.horzcat(0, c, -s), ca.horzcat(0, s, c)),
             ca.vertcat(ca.horzcat(c, 0, s), ca.horzcat(0, 1, 0), ca.horzcat(-s, 0, c)),
             ca.vertcat(ca.horzcat(c, -s, 0), ca.horzcat(s, c, 0), ca.horzcat(0, 0, 1))][axes[k]]
        A[k] = ca.mtimes([Ap, ca.DM(spec.rot[k]), R])
        o[k] = op + ca.mtimes(Ap, ca.DM(spec.offset[k]))
        w[k] = wp + A[k][:, axes[k]] * qd[k]
        v[k] = vp + ca.cross(wp, o[k] - op)
    return q, qd, A, o, w, v


def point_kinematics_function(spec: TreeSpec, links, local_z, frame_link):
    """CasADi Function (q, qd) -> (positions (m, 3), velocities (m, 3), frame (3, 3)) of the
    points at (0, 0, local_z[i]) on ``links[i]`` and the rotation matrix of ``frame_link``
    (same convention as ``Kinematics``; SX, one call per step)."""
    import casadi as ca

    q, qd, A, o, w, v = _symbolic_tree(spec)
    pos = [o[l] + A[l][:, 2] * z for l, z in zip(links, local_z)]
    vel = [v[l] + ca.cross(w[l], pe - o[l]) for l, pe in zip(links, pos)]
    return ca.Function("tree_points", [q, qd], [ca.horzcat(*pos).T, ca.horzcat(*vel).T,
                                                 A[frame_link]])


def point_force_function(spec: TreeSpec, links, local_z):
    """CasADi Function (q, F (m, 3)) -> Q (n,): the generalized joint forces J(q)^T F of forces
    F[i] (global) at the points (0, 0, local_z[i]) of ``links[i]`` (virtual work F . dp; reverse
    mode).  Passed as exudyn joint forces they stay attached to the links while a solver step
    moves them, unlike a spatial force fixed at the point where it was computed."""
    import casadi as ca

    q, _, A, o, _, _ = _symbolic_tree(spec)
    pos = ca.vertcat(*[o[l] + A[l][:, 2] * z for l, z in zip(links, local_z)])
    F = ca.SX.sym("F", len(links), 3)
    f_flat = ca.reshape(F.T, 3 * len(links), 1)
    return ca.Function("tree_point_forces", [q, F], [ca.jtimes(pos, q, f_flat, True)])
