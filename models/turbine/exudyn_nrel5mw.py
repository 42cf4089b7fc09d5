"""Flexible multibody NREL 5-MW plant: exudyn kinematic tree (``flexible_tree``) + the project's BEM.

``FlexibleTurbine(settings)`` owns one exudyn system.  ``initialise(wind, rotor_speed, pitch,
gen_torque, azimuth, steady)`` sets the state, ``advance(h, wind, pitch_command, torque_command)``
integrates h seconds and ``outputs()`` returns the values of ``OUTPUT_NAMES``.

Coupling (loosely coupled, zero-order hold over one solver step ``solver_step``): before every
solver step (exudyn pre-step user function) the deflected positions and velocities of the 17
aerodynamic nodes of each blade are computed from exudyn's coordinates by one CasADi
forward-kinematics call (``flexible_tree.point_kinematics_function``; reading one exudyn sensor of
the 73-link tree costs about 0.1 ms, 100 of them per step were the bottleneck); the relative wind
(power-law shear and potential-flow tower shadow as in ``plant.py``, minus the structural
velocity) is projected on the coned blade frame of the rotor link; ``bem.element_aero`` (one
CasADi call for all 51 elements, the tangential velocity passed per element as
omega_eff = v_tan / r_p) gives the element loads and quasi-steady induction;
Øye's dynamic-inflow states advance by explicit Euler; the loads are applied as exudyn link
forces and torques (``_apply_loads``: exudyn 1.13.6's sign and reference-point convention); the pitch actuator (2nd order, angle and rate limits, as in
``plant.py``) and the generator-torque lag advance with RK4 / exactly, and drive the pitch joints
(stiff P-D servo towards the actuator angle) and the generator joint (torque -N T_g on the LSS
equivalent).  exudyn's generalized-alpha solver (modified Newton) integrates the structure.

Blade torsion (``FlexSettings.blade_torsion``, default off): torsion hinges in the blades
(``flexible_tree``); each element's pitch in the BEM is the actuator pitch plus its elastic twist
(minus the sum of the torsion-hinge angles inboard of it: the joint turns nose up), so the angle of
attack sees the twist; the element force acts at the aerodynamic centre (``data/
nrel5mw_blade_torsion_aero.txt``: 0.125 chord ahead of the pitch axis outboard) and the airfoil
pitching moment 0.5 rho W^2 c^2 Cm(alpha) (``airfoils/<name>_cm.txt``) acts about the blade axis.
Off, the loads act on the pitch axis without Cm (the rigid pitch joint carries their torsion).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from .bem import OYE_K, element_aero, element_geometry, oye_time_constants, polar_function
from .elastic_data import DATA_DIR
from .exudyn_loads import BladeElementLoads
from .exudyn_outputs import EXTRA_OUTPUTS, turbine_outputs
from .flexible_tree import (
    PLANT_SEGMENTS,
    build_tree,
    point_force_function,
    point_kinematics_function,
    rot_x,
    rot_y,
)
from .params import TurbineParams, nrel5mw

B = 3
__all__ = ["EXTRA_OUTPUTS", "FlexSettings", "FlexibleTurbine", "default_params"]


@dataclass
class FlexSettings:
    n_blade: int = PLANT_SEGMENTS[0]    # RFEM segments per blade (8)
    n_tower: int = PLANT_SEGMENTS[1]    # RFEM segments of the tower (10; Table 9-1: flexible_tree)
    solver_step: float = 0.025   # s, exudyn generalized-alpha step (loads held over it)
    spectral_radius: float = 0.8
    newton_tolerance: float = 1e-6   # relative tolerance of exudyn's Newton iteration
    pitch_servo_freq: float = 25.0   # Hz, stiffness of the pitch servo (joint P-D)
    gravity: float = 9.80665
    blade_torsion: bool = False      # torsion hinges in the blades, twist seen by the BEM
    #: element forces as generalized joint forces J^T F (attached to the links over a solver
    #: step) instead of spatial forces fixed where they were computed; None: with blade_torsion
    joint_loads: bool | None = None


def _sensor(mbs, obj, link, pos, kind):
    import exudyn as exu
    from exudyn.itemInterface import SensorKinematicTree
    return mbs.AddSensor(SensorKinematicTree(
        objectNumber=obj, linkNumber=link, localPosition=list(map(float, pos)), writeToFile=False,
        storeInternal=False, outputVariableType=getattr(exu.OutputVariableType, kind)))


class FlexibleTurbine(BladeElementLoads):
    """The exudyn NREL 5-MW with BEM loads (see module docstring; the loads: ``BladeElementLoads``
    of ``exudyn_loads``)."""

    def __init__(self, p: TurbineParams | None = None, settings: FlexSettings | None = None):
        import exudyn as exu

        self.p = p = p or nrel5mw()
        self.s = s = settings or FlexSettings()
        self.sc = exu.SystemContainer()
        self.mbs = mbs = self.sc.AddSystem()
        self.tree = t = build_tree(mbs, p, n_blade=s.n_blade, n_tower=s.n_tower, gravity=s.gravity,
                                   torsion=s.blade_torsion)
        g = t.groups
        self.i_gen, self.i_shaft = g["generator"][0], g["shaft"][0]
        self.i_pitch = g["pitch"]
        self.i_root = [(g[f"blade{b + 1}_1"][0], g[f"blade{b + 1}_2"][0]) for b in range(B)]
        self.geo = element_geometry(p, B)
        self._aero_fn = self._aero_function(p)
        self._place_sensors()
        if s.blade_torsion:
            self._torsion_setup(p)
        self._kp0 = np.array(t.spec.kp)
        self._kd0 = np.array(t.spec.kd)
        self._pitch_gains()
        mbs.SetPreStepUserFunction(self._pre_step)
        mbs.Assemble()
        self._solver = None
        self.t = 0.0

    # --- construction ---------------------------------------------------------------------
    def _aero_function(self, p):
        n = self.geo.r.size
        v0n, om, un, ut = (ca.MX.sym(k, n) for k in ("v0n", "om", "un", "ut"))
        ice, rho = ca.MX.sym("ice"), ca.MX.sym("rho")
        th = ca.MX.sym("th", n if self.s.blade_torsion else 1)   # pitch per element with torsion
        e = element_aero(self.geo, polar_function(p), v0n, om, th, un, ut, ice, rho)
        return ca.Function("flex_aero", [v0n, om, th, un, ut, ice, rho],
                           [e["p_n"], e["p_t"], e["u_n_qs"], e["u_t_qs"], e["a"], e["alpha"]])

    def _torsion_setup(self, p):
        """Blade torsion: the matrix giving each element's elastic twist (nose up, rad) from the
        coordinates, the aerodynamic-centre offsets and the Cm tables."""
        t, N, ne = self.tree, self.geo.r.size, p.blade.r.size
        self._twist_mat = np.zeros((N, t.n))
        starts = np.searchsorted(t.blade_disc.hinge_s, p.blade.r - p.hub_radius)
        for b in range(B):
            tors = t.groups[f"blade{b + 1}_3"]
            for k, piece in enumerate(starts):
                self._twist_mat[b * ne + k, tors[:piece]] = 1.0
        self._tip_twist_mat = np.zeros((B, t.n))
        for b in range(B):
            self._tip_twist_mat[b, t.groups[f"blade{b + 1}_3"]] = 1.0
        ac = np.loadtxt(DATA_DIR / "nrel5mw_blade_torsion_aero.txt", comments="#", ndmin=2)
        if not np.allclose(ac[:, 0], p.blade.r, atol=1e-3):
            raise ValueError("nrel5mw_blade_torsion_aero.txt does not match the blade elements")
        self._ac = np.tile(ac[:, 1], B)
        self._cm = [np.loadtxt(DATA_DIR / "airfoils" / f"{Path(name).stem}_cm.txt",
                               comments="#", ndmin=2) for name in p.blade.airfoil_names]

    def elastic_twist(self, q=None):
        """Elastic twist per element (N,), rad, positive nose up (towards stall); zeros without
        blade torsion."""
        if not self.s.blade_torsion:
            return np.zeros(self.geo.r.size)
        return self._twist_mat @ (self.coordinates()[0] if q is None else q)

    def tip_twist(self):
        """Elastic twist at the blade tips (3,), rad, positive nose up; zeros without torsion."""
        if not self.s.blade_torsion:
            return np.zeros(B)
        return self._tip_twist_mat @ self.coordinates()[0]

    def _place_sensors(self):
        """Aerodynamic nodes (links, local positions), the CasADi point-kinematics Function and
        a few exudyn sensors for outputs (tower top acceleration)."""
        t, p, mbs = self.tree, self.p, self.mbs
        d = t.blade_disc
        starts = np.concatenate([[0.0], d.hinge_s])      # link origin along the blade
        s_el = p.blade.r - p.hub_radius
        L = p.tip_radius - p.hub_radius
        links, local = [], []
        for b in range(B):
            for s in s_el:
                k = int(np.searchsorted(d.hinge_s, s))   # piece index
                links.append(t.blade_links[b][k])
                local.append(s - starts[k])
        self._elem_link = np.array(links)
        h_top = p.tower_height - t.tower_disc.hinge_s[-1]
        # extra points: blade tips, blade roots (pitch-link origins), tower top
        links += [t.blade_links[b][-1] for b in range(B)] + list(t.pitch) + [t.tower_top]
        local += [L - d.hinge_s[-1]] * B + [0.0] * B + [h_top]
        self._points = point_kinematics_function(t.spec, links, local, t.rotor)
        n_el = self._elem_link.size
        self._joint_loads = self.s.blade_torsion if self.s.joint_loads is None else \
            bool(self.s.joint_loads)
        self._force_fn = point_force_function(t.spec, links[:n_el], local[:n_el]) \
            if self._joint_loads else None
        self._q_aero = np.zeros(t.n)      # generalized aerodynamic joint forces (joint_loads)
        self._q_gen = np.zeros(t.n)       # generator joint force
        self.s_top_acc = _sensor(mbs, t.object, t.tower_top, (0, 0, h_top), "Acceleration")
        self.top0 = np.array([0, 0, p.tower_height])
        self.r_blade = [rot_x(2 * np.pi * b / B) @ rot_y(p.precone) for b in range(B)]

    def kinematics(self):
        """Current (positions (N + 7, 3), velocities (N + 7, 3), rotor frame (3, 3)): the N
        aerodynamic nodes, then blade tips, blade roots and the tower top."""
        q, qd = self.coordinates()
        pos, vel, a = self._points(q, qd)
        return np.array(pos), np.array(vel), np.array(a)

    def _pitch_gains(self):
        """Pitch servo: P-D on the pitch joints with the blade's polar inertia (critically damped)."""
        d = self.tree.blade_disc
        j = float(np.sum(d.piece_ipolar)) + 1.0
        w = 2 * np.pi * self.s.pitch_servo_freq
        for i in self.i_pitch:
            self._kp0[i], self._kd0[i] = j * w ** 2, 2 * j * w
        self._set_gains(self._kp0, self._kd0)

    def _set_gains(self, kp, kd):
        self.mbs.SetObjectParameter(self.tree.object, "jointPControlVector", list(map(float, kp)))
        self.mbs.SetObjectParameter(self.tree.object, "jointDControlVector", list(map(float, kd)))

    # --- exudyn solver --------------------------------------------------------------------
    def _settings(self, t0, t1):
        import exudyn as exu

        ss = exu.SimulationSettings()
        ti = ss.timeIntegration
        ti.startTime, ti.endTime = float(t0), float(t1)
        ti.numberOfSteps = max(1, int(math.ceil((t1 - t0) / self.s.solver_step - 1e-9)))
        ti.verboseMode = 0
        ti.newton.useModifiedNewton = True
        ti.newton.relativeTolerance = self.s.newton_tolerance
        ti.generalizedAlpha.spectralRadius = self.s.spectral_radius
        ti.generalizedAlpha.computeInitialAccelerations = not getattr(self, "_given_acc", False)
        ss.solution.file.write = False
        ss.solution.sensors.writePeriod = 1e9
        ss.show.computationTime = False
        ss.show.statistics = False
        return ss

    def _integrate(self, h):
        """Advance exudyn by h s (the pre-step function updates loads and actuators)."""
        import exudyn as exu

        t1 = self.t + h
        if self._solver is None:
            ss = self._settings(self.t, t1)
            self._ss = ss
            self._solver = exu.MainSolverImplicitSecondOrder()
            self._solver.InitializeSolver(self.mbs, ss)
        else:
            self._solver.it.endTime = t1
        if not self._solver.SolveSteps(self.mbs, self._ss):
            raise RuntimeError(f"exudyn solver did not converge at t = {self.t:.4g} s")
        self.t = t1

    def _pre_step(self, mbs, t):
        """exudyn pre-step user function: loads from the current state, held for the step."""
        dt = self.s.solver_step
        if t < self._t_pre - 1e-9:      # a repeated (rejected) step: keep the states
            self._apply_loads(self._last)
            return True
        self._t_pre = t + dt
        self._t_wind = t if self._mode == "run" else 0.0   # full-field sampling time
        e = self.aero_loads(self._wind, self.q)
        if self._mode == "settle":
            self.u_n += 0.3 * (e["u_n_qs"] - self.u_n)
            self.u_t += 0.3 * (e["u_t_qs"] - self.u_t)
        else:
            tau1, tau2 = (np.array(v).ravel() for v in oye_time_constants(
                self.geo, e["a"], self.effective_wind(self._wind)))
            k = OYE_K
            self.y_n += dt * ((1 - k) * e["u_n_qs"] - self.y_n) / tau1
            self.u_n += dt * (self.y_n + k * e["u_n_qs"] - self.u_n) / tau2
            self.y_t += dt * ((1 - k) * e["u_t_qs"] - self.y_t) / tau1
            self.u_t += dt * (self.y_t + k * e["u_t_qs"] - self.u_t) / tau2
            self._advance_actuators(dt, *self._commands)
            self._drive()
        self._apply_loads(e)
        self._last = e
        return True

    def coordinates(self):
        """(q, q_t) of the tree, numpy (n,) each."""
        sd = self.mbs.systemData
        return np.array(sd.GetODE2Coordinates()), np.array(sd.GetODE2Coordinates_t())

    def set_coordinates(self, q, qd, qdd=None):
        """Set the tree's coordinates and velocities (and accelerations: given, they start the
        next solver run instead of exudyn's computed initial accelerations)."""
        import exudyn as exu

        sd = self.mbs.systemData
        for cfg in (exu.ConfigurationType.Initial, exu.ConfigurationType.Current):
            sd.SetODE2Coordinates(list(map(float, q)), configuration=cfg)
            sd.SetODE2Coordinates_t(list(map(float, qd)), configuration=cfg)
            sd.SetODE2Coordinates_tt(list(map(float, np.zeros(len(q)) if qdd is None else qdd)),
                                     configuration=cfg)
        self._given_acc = qdd is not None
        self._solver = None     # re-initialise from the new state

    # --- actuators ---------------------------------------------------------------------------
    def _pitch_rhs(self, x, cmd):
        p = self.p
        th_c = min(max(cmd, p.pitch_min), p.pitch_max)
        v_ref = min(max(p.pitch_wn / (2 * p.pitch_zeta) * (th_c - x[0]), -p.pitch_rate_max),
                    p.pitch_rate_max)
        return np.array([x[1], 2 * p.pitch_zeta * p.pitch_wn * (v_ref - x[1])])

    def _advance_actuators(self, h, pitch_cmd, torque_cmd):
        x = self.pitch_state
        k1 = self._pitch_rhs(x, pitch_cmd)
        k2 = self._pitch_rhs(x + h / 2 * k1, pitch_cmd)
        k3 = self._pitch_rhs(x + h / 2 * k2, pitch_cmd)
        k4 = self._pitch_rhs(x + h * k3, pitch_cmd)
        self.pitch_acc = k1[1]
        self.pitch_state = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        tg_c = min(max(torque_cmd, 0.0), self.p.gen_torque_max)
        self.torque_rate = (tg_c - self.gen_torque) / self.p.gen_torque_tau
        self.gen_torque = tg_c + (self.gen_torque - tg_c) * math.exp(-h / self.p.gen_torque_tau)

    def _drive(self):
        """Pitch-joint targets and generator torque into the tree (coordinate of pitch = -angle)."""
        n = self.tree.n
        off, voff, force = np.zeros(n), np.zeros(n), np.zeros(n)
        for i in self.i_pitch:
            off[i], voff[i] = -self.pitch_state[0], -self.pitch_state[1]
        force[self.i_gen] = -self.p.gear_ratio * self.gen_torque
        self._q_gen = force.copy()
        force = force + self._q_aero
        if self.hold_speed is not None:
            voff[self.i_gen] = self.hold_speed
        o = self.tree.object
        self.mbs.SetObjectParameter(o, "jointPositionOffsetVector", off.tolist())
        self.mbs.SetObjectParameter(o, "jointVelocityOffsetVector", voff.tolist())
        self.mbs.SetObjectParameter(o, "jointForceVector", force.tolist())

    def hold_rotor(self, speed):
        """Hold the rotor (generator joint) at ``speed`` rad/s with a stiff velocity servo, or
        release it with None."""
        kd = self._kd0.copy()
        kp = self._kp0.copy()
        self.hold_speed = speed
        if speed is not None:
            kd[self.i_gen] = 50.0 * self.p.drivetrain_inertia
        self._set_gains(kp, kd)

    # --- public API ----------------------------------------------------------------------------
    def initialise(self, wind, rotor_speed, pitch, gen_torque, azimuth=0.0, steady=True,
                   q=None, settle_time=8.0):
        """State at the given operating point; with ``steady`` the induction is at its
        quasi-steady fixed point and the structure settles (rotor held at ``rotor_speed``,
        damping x 30) for ``settle_time`` s under gravity, centrifugal and aerodynamic loads."""
        self.q = q = dict(q or default_params(self.p))
        n = self.tree.n
        N = self.geo.r.size
        self.pitch_state = np.array([float(pitch), 0.0])
        self.pitch_acc = 0.0
        self.gen_torque, self.torque_rate = float(gen_torque), 0.0
        qq, qd = np.zeros(n), np.zeros(n)
        qq[self.i_gen] = azimuth
        qd[self.i_gen] = rotor_speed
        qq[self.i_pitch] = -pitch
        self.set_coordinates(qq, qd)
        self.t = self._t_wind = 0.0
        wind = self.effective_wind(wind)      # a full field's own, at t = 0
        self.u_n = 0.25 * max(wind, 0.0) * np.ones(N)
        self.u_t = np.zeros(N)
        self.hold_speed = None
        self._mode, self._wind, self._t_pre = "run", float(wind), 0.0
        self._commands = (float(pitch), float(gen_torque))
        self._drive()
        if steady and wind >= 0.5:
            self._settle(wind, rotor_speed, settle_time)
        self.y_n, self.y_t = (1 - OYE_K) * self.u_n, (1 - OYE_K) * self.u_t
        self.hold_rotor(None)
        self.t = self._t_pre = 0.0
        self._solver = None
        self._last = self.aero_loads(wind, self.q)
        self._rotor_acc = 0.0

    def _settle(self, wind, rotor_speed, settle_time):
        self.hold_rotor(rotor_speed)
        kd = self._kd0 * 30.0
        kd[self.i_gen] = 50.0 * self.p.drivetrain_inertia
        kd[self.i_pitch] = self._kd0[self.i_pitch]
        self._set_gains(self._kp0, kd)
        self._drive()
        self._mode, self._wind = "settle", wind
        self._integrate(settle_time)
        self._mode = "run"
        for _ in range(300):      # induction fixed point at the settled shape
            e = self.aero_loads(wind, self.q)
            res = np.max(np.abs(e["u_n_qs"] - self.u_n))
            self.u_n += 0.3 * (e["u_n_qs"] - self.u_n)
            self.u_t += 0.3 * (e["u_t_qs"] - self.u_t)
            if res < 1e-6:
                break
        # twist the shaft to carry the aerodynamic torque, zero the drive-train vibration
        qq, qd = self.coordinates()
        qd[self.i_gen] = rotor_speed
        qd[self.i_shaft] = 0.0
        torque = float(np.sum(e["p_t"] * self.geo.rp * self.geo.dr))
        qq[self.i_shaft] = torque / self.p.shaft_stiffness
        self.set_coordinates(qq, qd)

    def advance(self, h, wind, pitch_cmd, torque_cmd):
        """Integrate ``h`` s with the inputs held (loads updated every solver step)."""
        om0 = self.rotor_speed()
        self._wind, self._commands = float(wind), (float(pitch_cmd), float(torque_cmd))
        self._integrate(h)
        self._rotor_acc = (self.rotor_speed() - om0) / h

    def rotor_speed(self):
        _, qd = self.coordinates()
        return float(qd[self.i_gen] + qd[self.i_shaft])

    def outputs(self, wind=None) -> dict:
        """Output values (plant.OUTPUT_NAMES + EXTRA_OUTPUTS) at the current state
        (``exudyn_outputs.turbine_outputs``)."""
        return turbine_outputs(self, wind)

    # --- state save/restore --------------------------------------------------------------------
    def get_state(self) -> dict:
        q, qd = self.coordinates()
        qdd = np.array(self.mbs.systemData.GetODE2Coordinates_tt())
        return {"q": q.tolist(), "qd": qd.tolist(), "qdd": qdd.tolist(), "t": self.t,
                "pitch": self.pitch_state.tolist(), "pitch_acc": self.pitch_acc,
                "tg": self.gen_torque, "tg_rate": self.torque_rate,
                "oye": [v.tolist() for v in (self.y_n, self.u_n, self.y_t, self.u_t)],
                "rotor_acc": self._rotor_acc, "wind": getattr(self, "_wind", 0.0),
                "q_params": dict(self.q), "hold": self.hold_speed}

    def set_state(self, st: dict):
        self.set_coordinates(np.array(st["q"]), np.array(st["qd"]), np.array(st["qdd"]))
        self.t = self._t_pre = st["t"]
        self.pitch_state = np.array(st["pitch"])
        self.pitch_acc, self.gen_torque, self.torque_rate = st["pitch_acc"], st["tg"], st["tg_rate"]
        self.y_n, self.u_n, self.y_t, self.u_t = (np.array(v) for v in st["oye"])
        self._rotor_acc, self._wind, self.q = st["rotor_acc"], st["wind"], dict(st["q_params"])
        self.hold_rotor(st["hold"])
        self._drive()


def default_params(p: TurbineParams) -> dict:
    """Run-time parameters (as the ``nrel5mw`` plant's tunables)."""
    return {"ice": 0.0, "shear_exp": 0.2, "tower_shadow": 1.0, "air_density": p.air_density}
