"""Comprehensive ("plant") wind-turbine model: one explicit ODE, built as CasADi Functions.

Degrees of freedom (more than the reduced model, see ``reduced.py``):
rotor azimuth and speed, generator speed and shaft twist (drive-train torsion: rotor and generator
inertias, shaft stiffness and damping, gearbox ratio N), tower fore-aft first mode coupled with the
first flap mode of each blade (``structure.py``), a second-order pitch actuator with angle and rate
limits, a first-order generator-torque lag, and per-element Øye dynamic inflow on the axial and
tangential induced velocities of every blade element of every blade (``bem.py``: BEM with the
airfoil polars, Prandtl tip/hub losses, Buhl's high-induction correction).  The wind field has a
power-law shear and potential-flow tower shadow (AeroDyn's model for an upwind rotor,
u/V = 1 - (D/2)^2 (x^2 - y^2) / (x^2 + y^2)^2), so blade loads vary with azimuth.  Full-field
wind: ``field_functions`` / ``stepper(n, field=True)`` take the free axial wind of every element
w (N,) as an extra input instead of the hub wind with shear (rotational sampling of a field file,
``rotor_sampling.RotorWind``); the tower shadow still applies.

State vector x (nx = 15 + 4 N, N = B x elements): see ``STATE_NAMES`` then the inflow blocks
y_n[N], u_n[N], y_t[N], u_t[N] (Øye intermediate and induced velocities, m/s).
Inputs u = (wind_speed m/s, pitch_command rad, gen_torque_command N m HSS).
Run-time parameters q = (ice, hold_rotor_speed, shear_exp, tower_shadow, air_density).
Outputs: ``OUTPUT_NAMES``.

Signal -> OpenFAST channel (ElastoDyn/AeroDyn/ServoDyn output names):

| output              | unit   | OpenFAST   | note |
|---------------------|--------|------------|------|
| rotor_speed         | rad/s  | RotSpeed   | OpenFAST in rpm |
| gen_speed           | rad/s  | GenSpeed   | HSS; OpenFAST in rpm |
| azimuth             | rad    | Azimuth    | blade 1, 0 = up; OpenFAST in deg |
| pitch               | rad    | BldPitch1  | collective; OpenFAST in deg |
| pitch_rate          | rad/s  | -          | d BldPitch1/dt |
| gen_torque          | N m    | GenTq      | HSS; OpenFAST in kN m |
| elec_power          | W      | GenPwr     | OpenFAST in kW |
| aero_torque         | N m    | RtAeroMxh  | LSS |
| aero_power          | W      | RtAeroPwr  | |
| thrust              | N      | RtAeroFxh  | along the shaft |
| tower_top_disp      | m      | TTDspFA    | fore-aft |
| tower_top_vel       | m/s    | -          | |
| tower_top_acc       | m/s^2  | YawBrTAxp  | |
| root_flap_moment_k  | N m    | RootMyck   | out-of-plane (cone c.s.), aero + flap inertia, k = 1..3 |
| tip_flap_disp_k     | m      | OoPDefl k  | |
| shaft_twist         | rad    | -          | LSS azimuth minus HSS azimuth / N |
| tip_speed_ratio     | -      | RtTSR      | |
| rotor_speed_rate    | rad/s^2| -          | d RotSpeed/dt |
| wind_speed_out      | m/s    | Wind1VelX  | hub-height free wind (echo) |
| der_<reduced state> | ...    | -          | time derivatives of the reduced-model states |
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from cosim.models.integrators import rk4_function

from .bem import OYE_K, element_aero, element_geometry, oye_time_constants, polar_function, solve_induction
from .params import TurbineParams
from .structure import modal_props

B = 3
STATE_NAMES = ("azimuth", "rotor_speed", "gen_speed", "shaft_twist", "tower_top_disp",
               "tower_top_vel", "pitch", "pitch_rate", "gen_torque",
               "flap_1", "flap_2", "flap_3", "flap_rate_1", "flap_rate_2", "flap_rate_3")
INPUT_NAMES = ("wind_speed", "pitch_command", "gen_torque_command")
PARAM_NAMES = ("ice", "hold_rotor_speed", "shear_exp", "tower_shadow", "air_density")
REDUCED_STATES = ("rotor_speed", "tower_top_disp", "tower_top_vel", "pitch", "pitch_rate",
                  "gen_torque")
OUTPUT_NAMES = (
    "rotor_speed", "gen_speed", "azimuth", "pitch", "pitch_rate", "gen_torque", "elec_power",
    "aero_torque", "aero_power", "thrust", "tower_top_disp", "tower_top_vel", "tower_top_acc",
    "root_flap_moment_1", "root_flap_moment_2", "root_flap_moment_3",
    "tip_flap_disp_1", "tip_flap_disp_2", "tip_flap_disp_3", "shaft_twist", "tip_speed_ratio",
    "rotor_speed_rate", "wind_speed_out",
) + tuple(f"der_{s}" for s in REDUCED_STATES)
NS = len(STATE_NAMES)
#: the first nine states by the short names of the equations
_SHORT_STATES = ("psi", "om", "wg", "twist", "xt", "vt", "th", "thd", "tg")


class PlantModel:
    """The plant's equations for one turbine.

    ``rhs``: Function (x, u, q) -> xdot;  ``outputs``: Function (x, u, q) -> y (OUTPUT_NAMES);
    ``stepper(nsub)``: Function (x, u, q, h) -> (x(t+h), y(t+h)) with nsub fixed RK4 sub-steps
    (one call per communication step);  ``initial_state(...)``: numeric state at quasi-static
    equilibrium of the fast states.
    """

    def __init__(self, p: TurbineParams):
        self.p = p
        self.mp = modal_props(p)
        self.ne = p.blade.r.size
        self.N = B * self.ne
        self.nx = NS + 4 * self.N
        self.geo = element_geometry(p, B)
        self._polar = polar_function(p)
        x = ca.MX.sym("x", self.nx)
        u = ca.MX.sym("u", len(INPUT_NAMES))
        q = ca.MX.sym("q", len(PARAM_NAMES))
        xdot, y, aux = self._equations(x, u, q)
        self.rhs = ca.Function("turbine_rhs", [x, u, q], [xdot])
        self.outputs = ca.Function("turbine_outputs", [x, u, q], [y])
        self.aux = ca.Function("turbine_aux", [x, u, q], [aux["u_n_qs"], aux["u_t_qs"],
                                                          aux["thrust"], aux["f_blade"],
                                                          aux["aero_torque"]])
        self._steppers = {}
        self._field_fns = None

    def field_functions(self) -> dict[str, ca.Function]:
        """The equations with the full-field wind: 'rhs' (x, u, q, w) -> xdot, 'outputs'
        (x, u, q, w) -> y, 'aux' as ``aux`` with w; w (N,) the free axial wind at every element
        [m/s] (blades stacked, ``rotor_sampling.element_positions`` order), u[0] the wind the
        Øye time constants and the tip-speed ratio use (the field's hub value).  Built at the
        first call."""
        if self._field_fns is None:
            x = ca.MX.sym("x", self.nx)
            u = ca.MX.sym("u", len(INPUT_NAMES))
            q = ca.MX.sym("q", len(PARAM_NAMES))
            w = ca.MX.sym("w", self.N)
            xdot, y, aux = self._equations(x, u, q, w)
            self._field_fns = {
                "rhs": ca.Function("turbine_rhs_field", [x, u, q, w], [xdot]),
                "outputs": ca.Function("turbine_outputs_field", [x, u, q, w], [y]),
                "aux": ca.Function("turbine_aux_field", [x, u, q, w],
                                   [aux["u_n_qs"], aux["u_t_qs"], aux["thrust"], aux["f_blade"],
                                    aux["aero_torque"]])}
        return self._field_fns

    # ------------------------------------------------------------------------------------------
    def _free_wind(self, psi, wind, shear, shadow, v_field=None):
        """Free wind (m/s, N elements) at every blade element: hub wind with power-law shear (or,
        given, ``v_field``: the full-field wind sampled at each element, which holds its own
        shear) and potential-flow tower shadow (below the hub only, tower diameter linear in
        height)."""
        p, geo = self.p, self.geo
        blade_of = np.repeat(np.arange(B), self.ne)
        psi_e = psi + ca.DM(2 * np.pi * blade_of / B)
        cpsi, spsi = ca.cos(psi_e), ca.sin(psi_e)
        cone = p.precone
        r = ca.DM(geo.r)
        z = p.hub_height + r * np.cos(cone) * cpsi
        v_z = wind * (ca.fmax(z, 1.0) / p.hub_height) ** shear if v_field is None else v_field
        d_tw = p.tower_base_diameter + (p.tower_top_diameter - p.tower_base_diameter) * \
            ca.fmin(ca.fmax(z, 0.0), p.tower_height) / p.tower_height
        x_up = p.overhang + r * np.sin(-cone)
        y_lat = r * spsi
        rr2 = x_up ** 2 + y_lat ** 2
        deficit = (d_tw / 2) ** 2 * (x_up ** 2 - y_lat ** 2) / rr2 ** 2
        return v_z * (1 - shadow * ca.if_else(cpsi < 0, deficit, 0))

    def _equations(self, x, u, q, v_field=None):
        """(xdot, y, aux) of state x, inputs u and parameters q (see the module docstring); with
        ``v_field`` (N,) the free wind of every element instead of the hub wind with shear."""
        N = self.N
        st = dict(zip(_SHORT_STATES, (x[i] for i in range(9))))
        fl, fld = x[9:12], x[12:15]
        y_n, u_n = x[NS:NS + N], x[NS + N:NS + 2 * N]
        y_t, u_t = x[NS + 2 * N:NS + 3 * N], x[NS + 3 * N:NS + 4 * N]
        wind = u[0]
        ice, hold, shear, shadow, rho = (q[i] for i in range(5))
        rotor = self._rotor_loads(st, fld, u_n, u_t, wind, ice, shear, shadow, rho, v_field)
        e, tau1, tau2, k = rotor["e"], rotor["tau1"], rotor["tau2"], OYE_K
        dy_n = ((1 - k) * e["u_n_qs"] - y_n) / tau1
        du_n = (y_n + k * e["u_n_qs"] - u_n) / tau2
        dy_t = ((1 - k) * e["u_t_qs"] - y_t) / tau1
        du_t = (y_t + k * e["u_t_qs"] - u_t) / tau2
        r = self._structure_rates(st, u, fl, fld, hold, rotor)
        xdot = ca.vertcat(st["om"], r["dom"], r["dwg"], r["dtwist"], st["vt"], r["xdd"], st["thd"],
                          r["thdd"], r["dtg"], fld, r["fldd"], dy_n, du_n, dy_t, du_t)
        y = self._output_vector(st, fl, wind, rotor, r)
        aux = {"u_n_qs": e["u_n_qs"], "u_t_qs": e["u_t_qs"], "thrust": rotor["thrust"],
               "f_blade": rotor["f_blade"], "aero_torque": rotor["aero_torque"]}
        return xdot, y, aux

    def _rotor_loads(self, st, fld, u_n, u_t, wind, ice, shear, shadow, rho, v_field):
        """Blade-element loads (st: the first nine states by short name): 'e' (``element_aero``),
        the Øye time constants 'tau1', 'tau2', element normal forces 'fn' [N], 'aero_torque'
        [N m], 'thrust' [N], modal 'f_blade' (B,) and the element mode shape 'phi_e' (N,)."""
        p, mp, geo, ne = self.p, self.mp, self.geo, self.ne
        psi, om, vt, th = st["psi"], st["om"], st["vt"], st["th"]
        cone, tilt = p.precone, p.shaft_tilt
        v_sh = self._free_wind(psi, wind, shear, shadow, v_field)
        phi_e = ca.DM(np.tile(mp.phi_el, B))
        fld_e = ca.vertcat(*[ca.repmat(fld[b], ne, 1) for b in range(B)])
        v0n = v_sh * np.cos(tilt) * np.cos(cone) - vt * np.cos(tilt) - fld_e * phi_e

        e = element_aero(geo, self._polar, v0n, om, th, u_n, u_t, ice, rho)
        tau1, tau2 = oye_time_constants(geo, e["a"], wind)
        dr = ca.DM(geo.dr)
        fn = e["p_n"] * dr                                   # N per element
        aero_torque = ca.sum1(e["p_t"] * ca.DM(geo.rp) * dr)
        thrust = ca.sum1(fn) * np.cos(cone)
        f_blade = ca.vertcat(*[ca.sum1(fn[b * ne:(b + 1) * ne] * ca.DM(mp.phi_el))
                               for b in range(B)])
        return {"e": e, "tau1": tau1, "tau2": tau2, "fn": fn, "aero_torque": aero_torque,
                "thrust": thrust, "f_blade": f_blade, "phi_e": phi_e}

    def _structure_rates(self, st, u, fl, fld, hold, rotor):
        """Tower + flap accelerations 'xdd', 'fldd' (coupled mass matrix, see structure.py),
        drive-train rates 'dom', 'dwg', 'dtwist', pitch actuator 'thdd' and generator lag 'dtg'."""
        p, mp = self.p, self.mp
        _, om, wg, twist, xt, vt, th, thd, tg = st.values()
        th_cmd, tg_cmd = u[1], u[2]
        kf = mp.k_f + mp.k_cf * om ** 2
        f_b = rotor["f_blade"] - kf * fl - mp.c_f * fld
        f_t = rotor["thrust"] * np.cos(p.shaft_tilt) - mp.k_T * xt - mp.c_T * vt
        xdd = (f_t - mp.m_c / mp.m_f * ca.sum1(f_b)) / (mp.M_T - B * mp.m_c ** 2 / mp.m_f)
        fldd = (f_b - mp.m_c * xdd) / mp.m_f
        # drive train
        n_gb = p.gear_ratio
        t_shaft = p.shaft_stiffness * twist + p.shaft_damping * (om - wg / n_gb)
        free = 1 - hold
        dom = free * (rotor["aero_torque"] - t_shaft) / p.rotor_inertia
        dwg = free * (t_shaft / n_gb - tg) / p.gen_inertia
        dtwist = free * (om - wg / n_gb)
        # pitch actuator: 2nd order, command clipped to the angle limits, rate limited
        th_c = ca.fmin(ca.fmax(th_cmd, p.pitch_min), p.pitch_max)
        v_ref = p.pitch_wn / (2 * p.pitch_zeta) * (th_c - th)
        v_ref = ca.fmin(ca.fmax(v_ref, -p.pitch_rate_max), p.pitch_rate_max)
        thdd = 2 * p.pitch_zeta * p.pitch_wn * (v_ref - thd)
        # generator torque lag
        tg_c = ca.fmin(ca.fmax(tg_cmd, 0.0), p.gen_torque_max)
        dtg = (tg_c - tg) / p.gen_torque_tau
        return {"xdd": xdd, "fldd": fldd, "dom": dom, "dwg": dwg, "dtwist": dtwist, "thdd": thdd,
                "dtg": dtg}

    def _output_vector(self, st, fl, wind, rotor, r):
        """The outputs y (``OUTPUT_NAMES``) from the state, the rotor loads and the rates."""
        p, mp, geo, ne = self.p, self.mp, self.geo, self.ne
        psi, om, wg, twist, xt, vt, th, thd, tg = st.values()
        fldd, xdd, dom, aero_torque = r["fldd"], r["xdd"], r["dom"], rotor["aero_torque"]
        lever = ca.DM(geo.r - p.hub_radius)
        m_el = ca.DM(np.tile(mp.mass_el, B))
        acc_e = ca.vertcat(*[ca.repmat(fldd[b], ne, 1) for b in range(B)]) * rotor["phi_e"] + xdd
        m_root = (rotor["fn"] - m_el * acc_e) * lever
        roots = [ca.sum1(m_root[b * ne:(b + 1) * ne]) for b in range(B)]
        az = ca.fmod(psi, 2 * np.pi)
        az = ca.if_else(az < 0, az + 2 * np.pi, az)
        return ca.vertcat(
            om, wg, az, th, thd, tg, p.gen_efficiency * tg * wg,
            aero_torque, aero_torque * om, rotor["thrust"], xt, vt, xdd, *roots, fl[0], fl[1], fl[2],
            twist, om * p.tip_radius / ca.fmax(wind, 0.1), dom, wind,
            dom, vt, xdd, thd, r["thdd"], r["dtg"])

    # ------------------------------------------------------------------------------------------
    def stepper(self, nsub: int, field: bool = False) -> ca.Function:
        """Function (x, u, q, h) -> (x(t+h), y(t+h)): nsub RK4 steps of h/nsub, inputs held
        (``cosim.models.integrators.rk4_function``).  With ``field``: (x, u, q, w, h), the
        element winds w (N,) held over the step as well (``field_functions``)."""
        key = (nsub, bool(field))
        if key not in self._steppers:
            x = ca.MX.sym("x", self.nx)
            u = ca.MX.sym("u", len(INPUT_NAMES))
            q = ca.MX.sym("q", len(PARAM_NAMES))
            h = ca.MX.sym("h")
            if field:
                fns, w = self.field_functions(), ca.MX.sym("w", self.N)
                xk = rk4_function(fns["rhs"], nsub, f"turbine_rk4f_{nsub}")(x, u, q, w, h)
                self._steppers[key] = ca.Function(f"turbine_step{nsub}_field", [x, u, q, w, h],
                                                  [xk, fns["outputs"](xk, u, q, w)])
            else:
                xk = rk4_function(self.rhs, nsub, f"turbine_rk4_{nsub}")(x, u, q, h)
                self._steppers[key] = ca.Function(f"turbine_step{nsub}", [x, u, q, h],
                                                  [xk, self.outputs(xk, u, q)])
        return self._steppers[key]

    def initial_state(self, u, q, rotor_speed, pitch, gen_torque, azimuth=0.0, steady=True,
                      w=None):
        """State vector with the given rotor speed, pitch, torque and azimuth; with ``steady``
        the induced velocities are at their quasi-steady fixed point and the tower, flap and shaft
        twist at static equilibrium under the resulting loads (numpy (nx,)).  w: the element
        winds of a full field (N,) [m/s], None for the hub-point wind."""
        p, mp, N = self.p, self.mp, self.N
        x = np.zeros(self.nx)
        x[0], x[1], x[2] = azimuth, rotor_speed, rotor_speed * p.gear_ratio
        x[6], x[8] = pitch, gen_torque
        wind = float(np.asarray(u).ravel()[0])
        if not steady or wind < 0.5:   # no meaningful inflow equilibrium in (almost) still air
            return x
        u_n = 0.25 * wind * np.ones(N)
        u_t = np.zeros(N)
        aux = self.aux if w is None else (lambda *a: self.field_functions()["aux"](*a, w))
        for _ in range(3):   # alternate inflow fixed point and structural statics
            def qs(un, ut, xx=x):
                z = xx.copy()
                z[NS + N:NS + 2 * N], z[NS + 3 * N:NS + 4 * N] = un, ut
                out = aux(z, u, q)
                return out[0], out[1]
            u_n, u_t, _ = solve_induction(qs, u_n, u_t, relax=0.3, tol=1e-7, max_iter=1000)
            x[NS + N:NS + 2 * N], x[NS + 3 * N:NS + 4 * N] = u_n, u_t
            x[NS:NS + N], x[NS + 2 * N:NS + 3 * N] = (1 - OYE_K) * u_n, (1 - OYE_K) * u_t
            _, _, thrust, f_blade, aero_torque = (np.array(v).ravel() for v in aux(x, u, q))
            kf = mp.k_f + mp.k_cf * rotor_speed ** 2
            # statics of the coupled system: k_T x_T = thrust cos(tilt), k_f q_b = f_b
            x[4] = thrust[0] * np.cos(p.shaft_tilt) / mp.k_T
            x[9:12] = f_blade / kf
            x[3] = aero_torque[0] / p.shaft_stiffness
        return x
