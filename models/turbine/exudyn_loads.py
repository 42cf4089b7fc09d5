"""The blade-element loads of the flexible NREL 5-MW (``exudyn_nrel5mw.FlexibleTurbine``): the
free wind at the deflected element positions (power-law shear or a full field, potential-flow
tower shadow), the BEM element loads from the relative wind projected on the coned blade frames,
with blade torsion the aerodynamic-centre offset and the airfoil pitching moment, and how the
loads go into exudyn's kinematic tree (``_apply_loads``).
"""
from __future__ import annotations

import numpy as np

B = 3


class BladeElementLoads:
    """Mixin of ``FlexibleTurbine``: its aerodynamics (the attributes it reads are set by
    ``FlexibleTurbine.__init__`` and ``initialise``)."""

    def effective_wind(self, wind: float) -> float:
        """The rotor-effective wind [m/s] of Øye's time constants, the tip-speed ratio and
        ``wind_speed_out``: with a full field, its disk average at the sampling time
        (``RotorWind.rotor_effective``); else ``wind``, the wind_speed input."""
        field = getattr(self, "wind_field", None)
        return float(wind) if field is None else field.rotor_effective(getattr(self, "_t_wind",
                                                                               0.0))

    def _wind_at(self, pos, wind, q):
        """Free wind (global x) at the element positions (N, 3): shear and tower shadow."""
        p = self.p
        z = pos[:, 2]
        field = getattr(self, "wind_field", None)   # rotor_sampling.RotorWind, set by the FMU
        v = wind * (np.maximum(z, 1.0) / p.hub_height) ** q["shear_exp"] if field is None else \
            field.sampler(getattr(self, "_t_wind", 0.0), pos[:, 1], z)
        d_tw = p.tower_base_diameter + (p.tower_top_diameter - p.tower_base_diameter) * \
            np.clip(z, 0.0, p.tower_height) / p.tower_height
        x_up, y_lat = -pos[:, 0], pos[:, 1]
        rr2 = np.maximum(x_up ** 2 + y_lat ** 2, 1e-6)
        deficit = (d_tw / 2) ** 2 * (x_up ** 2 - y_lat ** 2) / rr2 ** 2
        below = z < p.tower_height
        return v * (1 - q["tower_shadow"] * np.where(below & (x_up > 0), deficit, 0.0))

    def aero_loads(self, wind, q, induction=None):
        """Element loads from the current deflected state.  Returns dict with p_n, p_t (N/m),
        u_n_qs, u_t_qs, a, forces (N, 3) global, positions (N, 3)."""
        N = self.geo.r.size
        pos, vel, a_rot = self.kinematics()
        pos, vel = pos[:N], vel[:N]
        frames = [a_rot @ rb for rb in self.r_blade]
        ne = self.p.blade.r.size
        n_b = np.repeat(np.array([f[:, 0] for f in frames]), ne, axis=0)
        t_b = -np.repeat(np.array([f[:, 1] for f in frames]), ne, axis=0)   # motion direction
        w = -vel
        w[:, 0] += self._wind_at(pos, wind, q)
        v0n = np.einsum("ij,ij->i", w, n_b)
        v_tan = -np.einsum("ij,ij->i", w, t_b)
        om = v_tan / self.geo.rp
        u_n, u_t = induction if induction is not None else (self.u_n, self.u_t)
        th = self.pitch_state[0]
        if self.s.blade_torsion:
            th = th - self.elastic_twist()
        out = self._aero_fn(v0n, om, th, u_n, u_t, q["ice"], q["air_density"])
        pn, pt, unq, utq, a, alpha = (np.array(o).ravel() for o in out)
        forces = (pn * self.geo.dr)[:, None] * n_b + (pt * self.geo.dr)[:, None] * t_b
        e = {"p_n": pn, "p_t": pt, "u_n_qs": unq, "u_t_qs": utq, "a": a, "forces": forces,
             "positions": pos, "v0n": v0n, "alpha": alpha}
        if self.s.blade_torsion:
            geo = self.geo
            w2 = (v0n - u_n) ** 2 + (om * geo.rp + u_t) ** 2
            cm = np.empty(N)
            for i, tab in enumerate(self._cm):
                sel = geo.airfoil == i
                cm[sel] = np.interp(np.degrees(alpha[sel]), tab[:, 0], tab[:, 1])
            m_ac = 0.5 * q["air_density"] * w2 * geo.chord ** 2 * cm * geo.dr   # N m, nose up
            ang = geo.twist + th                    # chord angle from the rotor plane
            le = np.cos(ang)[:, None] * t_b - np.sin(ang)[:, None] * n_b   # towards the LE
            z_b = np.repeat(np.array([f[:, 2] for f in frames]), ne, axis=0)
            e["points"] = pos + self._ac[:, None] * le          # aerodynamic centres
            e["torques"] = m_ac[:, None] * z_b
            e["cm"] = cm
        return e

    def _apply_loads(self, e):
        """Element forces F_e at the points p_e of their links, as exudyn link forces/torques.

        exudyn 1.13.6's ObjectKinematicTree acts as if ``linkForces`` f were -f applied at the
        global origin and ``linkTorques`` t were -t (measured on a two-link chain, see
        tests/models/test_exudyn_structure.py), so a force F at p is passed as f = -F, t = -(p x F).
        Such a load stays at p while the step turns the rotor (0.03 rad, 1.9 m at the tip in
        25 ms): the flapwise force then twists the blade by (1.9 m / 2) x F_n on average, which
        a torsion hinge feels.  With ``joint_loads`` the forces on the pitch axis go in as
        generalized joint forces J(q)^T F (attached to the links) and only the couples (the
        aerodynamic-centre offset d x F and the Cm moment) as link torques."""
        import exudyn as exu

        n = self.tree.n
        f = np.zeros((n, 3))
        m = np.zeros((n, 3))
        o = self.tree.object
        if self._joint_loads:
            q, _ = self.coordinates()
            self._q_aero = np.array(self._force_fn(q, e["forces"])).ravel()
            couple = np.cross(e.get("points", e["positions"]) - e["positions"], e["forces"])
            if "torques" in e:
                couple = couple + e["torques"]
            np.add.at(m, self._elem_link, -couple)
            self.mbs.SetObjectParameter(o, "linkForces", exu.Vector3DList(f.tolist()))
            self.mbs.SetObjectParameter(o, "linkTorques", exu.Vector3DList(m.tolist()))
            self.mbs.SetObjectParameter(o, "jointForceVector",
                                        (self._q_gen + self._q_aero).tolist())
            return
        np.add.at(f, self._elem_link, -e["forces"])
        np.add.at(m, self._elem_link, -np.cross(e.get("points", e["positions"]), e["forces"]))
        if "torques" in e:
            np.add.at(m, self._elem_link, -e["torques"])
        self.mbs.SetObjectParameter(o, "linkForces", exu.Vector3DList(f.tolist()))
        self.mbs.SetObjectParameter(o, "linkTorques", exu.Vector3DList(m.tolist()))
