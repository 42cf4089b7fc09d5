"""Planning optimal-control problem of the rotorcraft continued take-off (CTO) after one engine
fails (Bottasso et al. 2006, Sec. on maneuvering rotorcraft; Bottasso, Croce, Leonello et al.,
JAHS 50(2), 2005; Chen & Zhao, NASA TM 110400, 1996).

Manoeuvre: trimmed hover at ``hover_height``; engine 1 fails at t = 0; the controls stay frozen
for ``freeze_time`` (pilot reaction, simulated with the planner's model from the measured hover);
then, over a FIXED final time ``horizon`` (s), the OCP

    min   (h_hover - h_low) + w_rate sum_k dt |du_k/dt / u_scale|^2          (altitude loss)
    s.t.  x_{k+1} - x_k = dt f_p((x_k + x_{k+1})/2, u_k)    implicit mid-point rule,
          f_p = reduced model (+ trained defect network d(x, u; p_m) when given)
          u_lb <= u_k <= u_ub,  du_lb <= (u_k - u_{k-1})/dt <= du_ub  (u_{-1}: frozen controls)
          Omega_lb <= Omega_k <= Omega_ub,  P_req(x_mid, u_k) <= power_max   (power bound)
          h_k >= clearance_height (15 ft, 14 CFR 29 take-off path),  h_k >= h_low
          terminal, on every node of the last ``terminal_hold`` seconds (a sustained
          climb-out, easier to track than a single end point), with tracking margins:
                    vx >= v_toss + speed_margin, vz >= climb_rate_min + climb_margin,
                    |q| <= q_final_max - q_margin,
                    omega_final_min + omega_margin <= Omega / Omega_0 <= omega_final_max;
          and h_N >= final_height_min + height_margin (35 ft + margin)
The terminal conditions carry slacks with an exact L1 penalty (``slack_weight``), so a plan
is always returned; ``plan.extra["terminal_feasible"]`` says whether they are met.
Solved by IPOPT through CasADi nlpsol (SX graph, exact Hessian).  The NLP is built once per
planner; the start state, frozen controls, hover height and network parameters are NLP
parameters, so re-planning with an adapted model needs no rebuild.

API
    planner = CTOPlanner(model, settings=CTOSettings(), net=None)      # net: DefectNetwork
    plan = planner.plan(x_hover, u_hover, p_m=None, warm=None)       # -> Plan
    plan.t (M,), plan.X (M, 8), plan.U (M, 2) (freeze samples + OCP grid), plan.altitude_loss
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from cosim.controllers.mpc.transcription import midpoint_defect
from cosim.core.settings import parse, setting
from cosim.models.integrators import rk4_function
from cosim.models.rotorcraft import longitudinal as rc

FT = 0.3048  # m


@dataclass
class CTOSettings:
    """Manoeuvre and OCP settings (SI).  Defaults: 14 CFR 29 heights (15 ft clearance during,
    35 ft at the end); v_toss = 20 m/s (~39 kt) and the rest are ASSUMED figures."""

    hover_height: float = setting(15.0, unit="m",
                                  doc="c.g. above the take-off surface at the failure")
    freeze_time: float = setting(1.0, unit="s",
                                 doc="controls frozen after the failure")
    horizon: float = setting(10.0, unit="s",
                             doc="fixed final time of the OCP after the freeze")
    intervals: int = setting(40, doc="OCP grid intervals")
    v_toss: float = setting(20.0, unit="m/s",
                            doc="take-off safety speed (ASSUMED)")
    climb_rate_min: float = setting(0.5, unit="m/s",
                                    doc="positive rate of climb at the end")
    clearance_height: float = setting(15 * FT, unit="m",
                                      doc="never below (14 CFR 29.61-style 15 ft)")
    final_height_min: float = setting(35 * FT, unit="m",
                                      doc="at the end (14 CFR 29.61: 35 ft)")
    omega_final_min: float = setting(0.97, doc="Omega_N / Omega_0 lower bound at the end")
    omega_final_max: float = setting(1.03, doc="Omega_N / Omega_0 upper bound at the end")
    q_final_max: float = setting(0.02, unit="rad/s",
                                 doc="|pitch rate| at the end")
    terminal_hold: float = setting(2.0, unit="s",
                                   doc="the speed/climb/pitch-rate/rotor-speed terminal "
                                       "conditions hold over this last part of the plan")
    speed_margin: float = setting(0.5, unit="m/s",
                                  doc="planned above v_toss (tracking margin)")
    climb_margin: float = setting(0.3, unit="m/s",
                                  doc="planned above climb_rate_min")
    omega_margin: float = setting(0.01, doc="planned above omega_final_min")
    q_margin: float = setting(0.015, unit="rad/s",
                              doc="planned inside q_final_max")
    height_margin: float = setting(0.5, unit="m",
                                   doc="planned above final_height_min")
    power_max: float = setting(2.4e6, unit="W",
                               doc="transmission limit on P_req (ASSUMED)")
    pitch_min_deg: float = setting(-20.0, unit="deg",
                                   doc="lower pitch bound on the path (ASSUMED comfort limit)")
    pitch_max_deg: float = setting(15.0, unit="deg",
                                   doc="upper pitch bound on the path (ASSUMED comfort limit)")
    rate_weight: float = setting(2e-2, unit="m s",
                                 doc="weight of the (normalised control rate)^2 regularisation")
    freeze_samples: int = setting(10, doc="samples of the freeze segment in the plan")
    max_iter: int = setting(500, doc="IPOPT iterations")
    tol: float = setting(1e-9, min=0.0,
                         doc="IPOPT tolerance (acceptable: 10x): far below the procedure's "
                             "plan-change test, so the plan does not depend on rounding")
    slack_weight: float = setting(1000.0, doc="penalty (m per unit) on terminal-condition slacks")

    @classmethod
    def from_dict(cls, values: dict, where: str = "procedure.settings.planner") -> "CTOSettings":
        """Checked settings (cosim.core.settings.parse: unknown keys rejected with a hint)."""
        return parse(cls, values, where)


@dataclass
class Plan:
    """A planned trajectory: t (M,), X (M, 8), U (M, 2) (U[k] holds on [t_k, t_k+1)); the OCP
    part starts at index ``ocp_start``."""

    t: np.ndarray
    X: np.ndarray
    U: np.ndarray
    ocp_start: int
    hover_height: float
    success: bool
    status: str
    solve_time_s: float
    iterations: int
    cost: float
    extra: dict = field(default_factory=dict)

    @property
    def altitude_loss(self) -> float:
        """m, hover height minus the lowest planned height."""
        return float(self.hover_height - np.min(self.X[:, 1]))

    def state_at(self, t) -> np.ndarray:
        """Linearly interpolated states at times t (K,) -> (K, 8); held after the end."""
        t = np.atleast_1d(np.asarray(t, float))
        out = np.column_stack([np.interp(t, self.t, self.X[:, j]) for j in range(self.X.shape[1])])
        after = t > self.t[-1]
        if np.any(after):   # continue the end state kinematically (steady climb-out)
            dt = t[after] - self.t[-1]
            out[after] = self.X[-1]
            out[after, 0] += self.X[-1, 2] * dt
            out[after, 1] += self.X[-1, 3] * dt
        return out

    def control_at(self, t) -> np.ndarray:
        """Piecewise-constant controls at times t (K,) -> (K, 2); the last value held."""
        t = np.atleast_1d(np.asarray(t, float))
        k = np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, len(self.t) - 1)
        return self.U[k]


def planner_dynamics(model, net=None) -> tuple[ca.Function, int]:
    """(f_p, n_p): f_p(x, u, p_m) -> xdot of the planner's model (reference model + defect)."""
    x = ca.SX.sym("x", model.nx)
    u = ca.SX.sym("u", model.nu)
    w = ca.SX(0, 1)
    if net is None:
        p = ca.SX.sym("p", 0)
        return ca.Function("f_p", [x, u, p], [model.f(x, u, w)]), 0
    p = ca.SX.sym("p", net.n_params)
    f0 = model.f(x, u, w)
    xd = f0 + net.defect_full(f0, x, u, p)
    return ca.Function("f_p", [x, u, p], [xd]), net.n_params


class CTOPlanner:
    """The CTO planning NLP, built once (see module docstring)."""

    def __init__(self, model, settings: CTOSettings | None = None, net=None,
                 params: rc.RotorcraftParams | None = None):
        self.model = model
        self.s = settings or CTOSettings()
        self.net = net
        self.params = params or model.params
        self.f_p, self.n_p = planner_dynamics(model, net)
        self._rk4 = rk4_function(self.f_p, 2, "planner_rk4")  # (x, u, p_m, dt)
        self._build()

    # --- NLP ----------------------------------------------------------------------------------
    def _build(self):
        s, m = self.s, self.model
        N = s.intervals
        dt = s.horizon / N
        self.dt = dt
        nx, nu = m.nx, m.nu
        xs, us = np.asarray(m.x_scale), np.asarray(m.u_scale)
        x0 = ca.SX.sym("x0", nx)
        u0 = ca.SX.sym("u0", nu)
        hh = ca.SX.sym("h_hover")
        pm = ca.SX.sym("p_m", self.n_p)
        P = ca.vertcat(x0, u0, hh, pm)

        Xs = ca.SX.sym("X", nx, N)       # x_1..x_N (scaled)
        Us = ca.SX.sym("U", nu, N)       # u_0..u_{N-1} (scaled)
        h_low = ca.SX.sym("h_low")
        X = [x0] + [Xs[:, k] * xs for k in range(N)]
        U = [Us[:, k] * us for k in range(N)]
        g, lbg, ubg = [], [], []
        J = hh - h_low
        g.append(x0[1] - h_low); lbg.append(0.0); ubg.append(np.inf)   # the freeze's end too
        for rate_cost in self._path_rows(g, lbg, ubg, X, U, u0, pm, h_low, dt):
            J += rate_cost
        # terminal conditions, softened by slacks sl >= 0 with an exact (L1) penalty so that the
        # iteration can go on from an infeasible plan; Plan.extra["terminal_slack"] reports them
        sl = ca.SX.sym("slack", 5)
        J += s.slack_weight * ca.dot(ca.DM([1.0, 1.0, 10.0, 100.0, 1.0]), sl)
        self._terminal_rows(g, lbg, ubg, X, sl, dt)
        z = ca.vertcat(ca.vec(Xs), ca.vec(Us), h_low, sl)
        self._lbz, self._ubz = self._variable_bounds(N)
        self._lbg, self._ubg = np.array(lbg, float), np.array(ubg, float)
        self._nX, self._nU = nx * N, nu * N
        self.N = N
        nlp = {"x": z, "p": P, "f": J, "g": ca.vertcat(*g)}
        ip = {"print_level": 0, "sb": "yes", "tol": float(s.tol), "acceptable_tol": 10 * float(s.tol),
              "max_iter": int(s.max_iter), "mu_strategy": "adaptive"}
        self._solver = ca.nlpsol("cto_plan", "ipopt", nlp,
                                 {"print_time": False, "ipopt": ip, "error_on_fail": False})

    def _path_rows(self, g, lbg, ubg, X, U, u0, pm, h_low, dt):
        """Interval k's rows into g, lbg, ubg (mid-point dynamics, control rates, required power
        <= power_max, height above h_low); yields each interval's control-rate cost in order."""
        s, m, nx = self.s, self.model, self.model.nx
        xs, us = np.asarray(m.x_scale), np.asarray(m.u_scale)
        preq = rc.output_function(self.params)
        i_preq = list(rc.outputs(ca.SX.sym("x", 8), ca.SX.sym("u", 2), self.params)).index("P_req")
        for k in range(s.intervals):
            g.append(midpoint_defect(lambda xm, u_, w_: self.f_p(xm, u_, pm),
                                     X[k], X[k + 1], U[k], None, dt) / xs)
            lbg += [0.0] * nx; ubg += [0.0] * nx
            u_before = u0 if k == 0 else U[k - 1]
            rate = (U[k] - u_before) / dt
            g.append(rate / us); lbg += list(m.du_lb / us); ubg += list(m.du_ub / us)
            yield s.rate_weight * dt * ca.sumsqr(rate / us)
            xm = 0.5 * (X[k] + X[k + 1])
            g.append(preq(xm, U[k])[i_preq] / s.power_max); lbg.append(-np.inf); ubg.append(1.0)
            g.append(X[k + 1][1] - h_low); lbg.append(0.0); ubg.append(np.inf)

    def _terminal_rows(self, g, lbg, ubg, X, sl, dt) -> None:
        """The terminal conditions held over the last ``terminal_hold`` seconds (speed, climb
        rate, pitch rate, rotor speed) and the final height, softened by the slacks ``sl``."""
        s, N, on = self.s, self.s.intervals, self.params.omega_nominal
        n_hold = max(1, int(round(s.terminal_hold / dt)))
        for k in range(N - n_hold + 1, N + 1):
            xk = X[k]
            g.append(ca.vertcat(xk[2] - s.v_toss - s.speed_margin + sl[0],
                                xk[3] - s.climb_rate_min - s.climb_margin + sl[1],
                                xk[5] + sl[2], xk[5] - sl[2], xk[6] / on + sl[3], xk[6] / on))
            q_lim = max(s.q_final_max - s.q_margin, 0.0)
            lbg += [0.0, 0.0, -q_lim, -np.inf, s.omega_final_min + s.omega_margin, -np.inf]
            ubg += [np.inf, np.inf, np.inf, q_lim, np.inf, s.omega_final_max]
        g.append(X[N][1] - s.final_height_min - s.height_margin + sl[4])
        lbg.append(0.0); ubg.append(np.inf)

    def _variable_bounds(self, N: int):
        """(lower, upper) of the decision vector (X, U scaled, h_low, slacks): the model's
        bounds, never below the clearance height, the pitch within its settings."""
        s, m = self.s, self.model
        xs, us = np.asarray(m.x_scale), np.asarray(m.u_scale)
        xlb = np.array(m.x_lb, float).copy()
        xub = np.array(m.x_ub, float).copy()
        xlb[1] = max(xlb[1], s.clearance_height)       # never below the clearance height
        xlb[4] = math.radians(s.pitch_min_deg)
        xub[4] = math.radians(s.pitch_max_deg)
        return (np.concatenate([np.tile(xlb / xs, N), np.tile(m.u_lb / us, N), [-np.inf],
                                np.zeros(5)]),
                np.concatenate([np.tile(xub / xs, N), np.tile(m.u_ub / us, N), [np.inf],
                                np.full(5, np.inf)]))

    # --- freeze phase ---------------------------------------------------------------------------
    def freeze(self, x_hover, u_hover, p_m=None):
        """(t (F+1,), X (F+1, 8)) of the planner's model with the controls frozen at u_hover."""
        s = self.s
        F = s.freeze_samples
        t = np.linspace(0.0, s.freeze_time, F + 1)
        X = np.empty((F + 1, 8))
        X[0] = x_hover
        pm = np.zeros(self.n_p) if p_m is None else np.asarray(p_m, float)
        for k in range(F):
            X[k + 1] = np.array(self._rk4(X[k], u_hover, pm, t[k + 1] - t[k])).ravel()
        return t, X

    # --- solve ----------------------------------------------------------------------------------
    def initial_guess(self, x1):
        """A rough guess: linear acceleration to v_toss at constant height, trim-like controls."""
        s, N = self.s, self.N
        tau = np.linspace(0, 1, N + 1)[1:]
        X = np.tile(np.asarray(x1, float), (N, 1))
        X[:, 2] = x1[2] + (s.v_toss + 1.0 - x1[2]) * tau
        X[:, 0] = x1[0] + np.cumsum(X[:, 2]) * self.dt
        X[:, 3] = 0.0
        X[:, 1] = max(x1[1], s.final_height_min + 0.5)
        X[:, 4] = -0.08 * np.sin(np.pi * tau)
        X[:, 5] = 0.0
        X[:, 6] = self.params.omega_nominal * 0.98
        X[:, 7] = self.params.oei_power
        U = np.tile([0.17, 0.02], (N, 1))
        return X, U

    def plan(self, x_hover, u_hover, p_m=None, warm: Plan | None = None) -> Plan:
        """Plan the CTO from the measured hover (x_hover (8,), controls u_hover (2,)) with the
        planner's model (network parameters p_m when the planner has a network)."""
        s, m, N = self.s, self.model, self.N
        x_hover = np.asarray(x_hover, float)
        u_hover = np.asarray(u_hover, float)
        pm = np.zeros(self.n_p) if p_m is None else np.asarray(p_m, float)
        tf, Xf = self.freeze(x_hover, u_hover, pm)
        x1 = Xf[-1]
        if warm is not None:
            k0 = warm.ocp_start
            Xg, Ug = warm.X[k0 + 1:], warm.U[k0:k0 + N]
            if Xg.shape[0] != N or Ug.shape[0] != N:
                Xg, Ug = self.initial_guess(x1)
        else:
            Xg, Ug = self.initial_guess(x1)
        xs, us = np.asarray(m.x_scale), np.asarray(m.u_scale)
        z0 = np.concatenate([(Xg / xs).T.ravel(order="F"), (Ug / us).T.ravel(order="F"),
                             [min(np.min(Xg[:, 1]), x1[1])], np.zeros(5)])
        z0 = np.clip(z0, self._lbz, self._ubz)
        P = np.concatenate([x1, u_hover, [x_hover[1]], pm])
        t0 = time.perf_counter()
        r = self._solver(x0=z0, p=P, lbx=self._lbz, ubx=self._ubz, lbg=self._lbg, ubg=self._ubg)
        elapsed = time.perf_counter() - t0
        st = self._solver.stats()
        z = np.array(r["x"]).ravel()
        X = (z[:self._nX].reshape(N, 8) * xs)
        U = (z[self._nX:self._nX + self._nU].reshape(N, 2) * us)
        slack = z[-5:]
        t_ocp = s.freeze_time + self.dt * np.arange(N + 1)
        t = np.concatenate([tf[:-1], t_ocp])
        Xall = np.vstack([Xf[:-1], x1[None, :], X])
        Uall = np.vstack([np.tile(u_hover, (len(tf) - 1, 1)), U, U[-1:]])
        return Plan(t=t, X=Xall, U=Uall, ocp_start=len(tf) - 1, hover_height=float(x_hover[1]),
                    success=bool(st.get("success", False)),
                    status=str(st.get("return_status", "")), solve_time_s=elapsed,
                    iterations=int(st.get("iter_count", 0)), cost=float(r["f"]),
                    extra={"terminal_slack": slack.tolist(),
                           "terminal_feasible": bool(np.max(slack) <= 1e-5)})


def check_terminal(X_end: np.ndarray, settings: CTOSettings, omega_nominal: float,
                   tol: float = 1e-3) -> dict[str, bool]:
    """Which terminal conditions a final reduced state (8,) meets (with tolerance ``tol``)."""
    s = settings
    return {
        "speed": X_end[2] >= s.v_toss - tol,
        "climb_rate": X_end[3] >= s.climb_rate_min - tol,
        "pitch_rate": abs(X_end[5]) <= s.q_final_max + tol,
        "rotor_speed": (s.omega_final_min - tol <= X_end[6] / omega_nominal
                        <= s.omega_final_max + tol),
        "height": X_end[1] >= s.final_height_min - tol,
    }
