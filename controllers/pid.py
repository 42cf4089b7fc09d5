"""Discrete SISO PID controller with output limits, anti-windup and a filtered derivative.

At every step (sample) k, with error e_k = setpoint_k - y_k and elapsed time dt since the last
sample (0 at the first step after ``init_outputs``, then the step size h):

    D_k = Tf/(Tf + dt) D_{k-1} - kd/(Tf + dt) (s_k - s_{k-1})   (s = y, or -e if
          derivative_on = "error"; D unchanged when Tf + dt = 0)
    v_k = u_bias + kp e_k + I_k + D_k,   u_k = clip(v_k, u_min, u_max)   (the output ``command``)
    I_{k+1} = I_k + ki h e_k                     (forward Euler over the interval the command holds)
              + min(h/Tt, 1) (u_k - v_k)         (anti_windup = "back-calculation")
              skipped if u_k is saturated and ki e_k pushes further out ("conditional")

The output depends on the measurement of the same instant (direct feedthrough).  The setpoint
is the ``setpoint`` input if connected, else the ``setpoint`` parameter (an event changing the
parameter also changes the input).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from cosim.core.component import PythonComponent
from cosim.core.settings import setting

ANTI_WINDUP = ("conditional", "back-calculation", "none")


@dataclass
class PIDSettings:
    """Settings of ``PIDController`` (the scenario's ``components.<name>.parameters``)."""

    kp: float = setting(1.0, doc="proportional gain (command units per measurement unit)")
    ki: float = setting(0.0, unit="1/s", doc="integral gain (times kp's units)")
    kd: float = setting(0.0, unit="s", doc="derivative gain (times kp's units)")
    setpoint: float = setting(0.0, doc="set point when the setpoint input is not connected")
    u_min: float | None = setting(None, doc="command lower limit (none: unbounded)")
    u_max: float | None = setting(None, doc="command upper limit (none: unbounded)")
    anti_windup: str = setting("conditional", choices=ANTI_WINDUP,
                               doc="integrator anti-windup scheme")
    tracking_time: float | None = setting(None, unit="s", doc="back-calculation time Tt (default from the gains)")
    derivative_filter: float = setting(0.0, unit="s", min=0.0, doc="first-order derivative filter time constant Tf (0: none)")
    derivative_on: str = setting("measurement", choices=("measurement", "error"),
                                 doc="signal the derivative acts on")
    u_bias: float = setting(0.0, doc="feed-forward offset added to the command")


class PIDController(PythonComponent):
    """PID: inputs ``measurement``, ``setpoint``; output ``command``.

    Settings (``PIDSettings``): kp, ki (1/s), kd (s) gains; setpoint; u_min, u_max (command
    limits, none: unbounded); anti_windup
    ("conditional" | "back-calculation" | "none"); tracking_time Tt (s, back-calculation; default
    sqrt(Ti Td) with Ti = kp/ki, Td = kd/kp, or Ti without derivative, or h without kp);
    derivative_filter Tf (s, first-order filter time constant, 0 = unfiltered);
    derivative_on ("measurement" | "error"); u_bias (feed-forward offset added to the command).
    """

    feedthrough = True
    INPUTS = {"measurement": 0.0, "setpoint": 0.0}
    OUTPUTS = {"command": 0.0}
    Settings = PIDSettings

    def __init__(self, name: str, **parameters: Any):
        super().__init__(name, **parameters)
        self._check()
        self.inputs["setpoint"] = float(self.p("setpoint"))
        self.integral = 0.0      # I_k, units of the command
        self.derivative = 0.0    # D_k
        self._s_prev: float | None = None
        self._t_prev: float | None = None

    def _check(self) -> None:
        """Checks across settings (each setting's own type, choices and range: PIDSettings)."""
        where = f"component '{self.name}' (PIDController)"
        if self._u_min > self._u_max:
            raise ValueError(f"{where}: u_min > u_max")
        if self.p("tracking_time") is not None and not float(self.p("tracking_time")) > 0:
            raise ValueError(f"{where}: tracking_time must be > 0")

    @property
    def _u_min(self) -> float:
        return -math.inf if self.p("u_min") is None else float(self.p("u_min"))

    @property
    def _u_max(self) -> float:
        return math.inf if self.p("u_max") is None else float(self.p("u_max"))

    def set_parameter(self, name: str, value: Any) -> None:
        old = self.settings, self.parameters
        super().set_parameter(name, value)
        try:
            self._check()
        except ValueError:
            self.settings, self.parameters = old
            raise
        if name == "setpoint":
            self.inputs["setpoint"] = float(value)

    # --- the law ----------------------------------------------------------------------------
    def _error(self) -> float:
        return float(self.inputs["setpoint"]) - float(self.inputs["measurement"])

    def _signal(self, e: float) -> float:
        return float(self.inputs["measurement"]) if self.p("derivative_on") == "measurement" else -e

    def _raw(self, e: float) -> float:
        return float(self.p("u_bias")) + float(self.p("kp")) * e + self.integral + self.derivative

    def _clip(self, v: float) -> float:
        return min(max(v, self._u_min), self._u_max)

    def _tracking_time(self, h: float) -> float:
        if self.p("tracking_time") is not None:
            return float(self.p("tracking_time"))
        kp, ki, kd = float(self.p("kp")), float(self.p("ki")), float(self.p("kd"))
        if kp > 0 and ki != 0:
            ti = kp / abs(ki)
            return math.sqrt(ti * kd / kp) if kd > 0 else ti
        return h

    def init_outputs(self, t0: float) -> None:
        e = self._error()
        self._s_prev, self._t_prev = self._signal(e), t0
        self.outputs["command"] = self._clip(self._raw(e))

    def step(self, t: float, h: float) -> None:
        e = self._error()
        s = self._signal(e)
        if self._s_prev is None:
            self._s_prev, self._t_prev = s, t
        dt = max(t - self._t_prev, 0.0)
        tf, kd = float(self.p("derivative_filter")), float(self.p("kd"))
        if tf + dt > 0:
            self.derivative = (tf * self.derivative - kd * (s - self._s_prev)) / (tf + dt)
        self._s_prev, self._t_prev = s, t
        v = self._raw(e)
        u = self._clip(v)
        self.outputs["command"] = u
        # integral for the interval [t, t + h] the command is held over
        di = float(self.p("ki")) * h * e
        mode = self.p("anti_windup")
        if mode == "back-calculation":
            self.integral += di + min(h / self._tracking_time(h), 1.0) * (u - v)
        elif mode == "conditional" and ((v > u and di > 0) or (v < u and di < 0)):
            pass  # saturated and integrating would push further out: hold the integral
        else:
            self.integral += di

    # --- state save/restore -----------------------------------------------------------------
    def get_state(self) -> dict[str, Any]:
        return {"integral": self.integral, "derivative": self.derivative,
                "s_prev": self._s_prev, "t_prev": self._t_prev, "command": self.outputs["command"]}

    def set_state(self, state: dict[str, Any]) -> None:
        self.integral, self.derivative = state["integral"], state["derivative"]
        self._s_prev, self._t_prev = state["s_prev"], state["t_prev"]
        self.outputs["command"] = state["command"]

    def metrics(self) -> dict[str, Any]:
        return {"integral": self.integral}
