"""cosim.controllers.pid: a hand-computed sequence, anti-windup behaviour, setpoint handling."""
from __future__ import annotations

import math

import pytest

from cosim.controllers.pid import PIDController


def run(pid, measurements, h=0.1, t0=0.0):
    """init_outputs at t0 with the first measurement, then one step per measurement."""
    pid.set_inputs({"measurement": measurements[0]})
    pid.setup(t0)
    pid.init_outputs(t0)
    out = [pid.outputs["command"]]
    for k, y in enumerate(measurements):
        pid.set_inputs({"measurement": y})
        pid.step(t0 + k * h, h)
        out.append(pid.outputs["command"])
    return out


def test_hand_computed_sequence():
    pid = PIDController("pid", kp=2.0, ki=1.0, kd=0.5, derivative_filter=0.1, setpoint=1.0)
    out = run(pid, [0.0, 0.2, 0.5, 0.9])
    # by hand (h = 0.1, Tf = 0.1):
    # init  e=1:                       u = 2
    # t=0   e=1,   dt=0, D=0,          u = 2 + 0 + 0 = 2,            I -> 0.1
    # t=0.1 e=0.8, D=(0.1*0-0.5*0.2)/0.2 = -0.5,  u = 1.6+0.1-0.5 = 1.2,  I -> 0.18
    # t=0.2 e=0.5, D=(0.1*-0.5-0.5*0.3)/0.2 = -1, u = 1.0+0.18-1 = 0.18, I -> 0.23
    # t=0.3 e=0.1, D=(0.1*-1-0.5*0.4)/0.2 = -1.5, u = 0.2+0.23-1.5 = -1.07, I -> 0.24
    assert out == pytest.approx([2.0, 2.0, 1.2, 0.18, -1.07], abs=1e-12)
    assert pid.integral == pytest.approx(0.24, abs=1e-12)


def test_unfiltered_derivative_and_bias():
    pid = PIDController("pid", kp=0.0, kd=0.2, u_bias=3.0)
    out = run(pid, [1.0, 1.5, 1.5])
    # D = -kd (y_k - y_{k-1}) / h = -0.2 * 0.5 / 0.1 = -1 at the step, then 0
    assert out == pytest.approx([3.0, 3.0, 2.0, 3.0], abs=1e-12)


def test_derivative_on_error_kicks_on_setpoint_change_measurement_does_not():
    kw = dict(kp=0.0, kd=0.1)
    for mode, expected in (("measurement", 0.0), ("error", 0.1 * 2.0 / 0.1)):
        pid = PIDController("pid", derivative_on=mode, **kw)
        run(pid, [0.0, 0.0])
        pid.set_parameter("setpoint", 2.0)  # an event: changes the setpoint input too
        assert pid.inputs["setpoint"] == 2.0
        pid.step(0.2, 0.1)
        assert pid.outputs["command"] == pytest.approx(expected, abs=1e-12)


def test_setpoint_input_overrides_parameter_value():
    pid = PIDController("pid", kp=1.0, setpoint=5.0)
    assert pid.inputs["setpoint"] == 5.0
    pid.set_inputs({"setpoint": 2.0, "measurement": 0.5})
    pid.init_outputs(0.0)
    assert pid.outputs["command"] == pytest.approx(1.5)


def windup(mode, **kw):
    """Saturated for 10 s (setpoint 10, y = 0, u_max = 1), then the error reverses."""
    pid = PIDController("pid", kp=1.0, ki=1.0, setpoint=10.0, u_min=-1.0, u_max=1.0,
                        anti_windup=mode, **kw)
    out = run(pid, [0.0] * 100)
    assert max(out) == 1.0 and all(u == 1.0 for u in out)
    integral_saturated = pid.integral
    pid.set_inputs({"measurement": 10.5})  # error -0.5
    pid.step(10.0, 0.1)
    return integral_saturated, pid.outputs["command"]


def test_anti_windup_modes():
    i_none, u_none = windup("none")
    i_cond, u_cond = windup("conditional")
    i_back, u_back = windup("back-calculation")
    assert i_none == pytest.approx(100 * 0.1 * 10.0)  # 10 s of integrating e = 10
    assert u_none == 1.0  # still saturated: wound up
    assert i_cond == 0.0  # held while saturated
    assert u_cond == pytest.approx(-0.5)  # responds at once
    # back-calculation, Tt = Ti = 1 s: I_{k+1} = 0.9 I_k + 0.1 -> I* = 1 (v = u + ki e Tt = 11)
    assert i_back == pytest.approx(1.0, abs=1e-3)
    assert u_back == pytest.approx(-0.5 + 1.0, abs=1e-3)


def test_conditional_integration_still_unwinds_when_saturated():
    # saturated high with an integral already pushing high: a negative error must integrate
    pid = PIDController("pid", kp=0.0, ki=1.0, u_max=1.0, u_bias=5.0)
    pid.set_inputs({"measurement": 1.0})  # e = -1
    pid.init_outputs(0.0)
    pid.step(0.0, 0.1)
    assert pid.outputs["command"] == 1.0 and pid.integral == pytest.approx(-0.1)


def closed_loop_overshoot(mode):
    """PI on y' = -y + u (exact ZOH discretisation), u in [-1.2, 1.2], setpoint 1."""
    pid = PIDController("pid", kp=2.0, ki=3.0, setpoint=1.0, u_min=-1.2, u_max=1.2,
                        anti_windup=mode)
    h, y, a = 0.01, 0.0, math.exp(-0.01)
    pid.set_inputs({"measurement": y})
    pid.init_outputs(0.0)
    peak = 0.0
    for k in range(2000):
        pid.set_inputs({"measurement": y})
        pid.step(k * h, h)
        y = a * y + (1 - a) * pid.outputs["command"]
        peak = max(peak, y)
    return peak - 1.0, y


def test_anti_windup_reduces_overshoot_in_closed_loop():
    over_none, y_none = closed_loop_overshoot("none")
    over_cond, y_cond = closed_loop_overshoot("conditional")
    over_back, y_back = closed_loop_overshoot("back-calculation")
    assert y_none == pytest.approx(1.0, abs=1e-3) and y_cond == pytest.approx(1.0, abs=1e-3)
    assert y_back == pytest.approx(1.0, abs=1e-3)
    assert over_none > 0.05
    assert over_cond < 0.5 * over_none and over_back < 0.5 * over_none


def test_state_save_restore():
    pid = PIDController("pid", kp=1.0, ki=2.0, kd=0.1, derivative_filter=0.05)
    run(pid, [0.0, 0.3, 0.4])
    state = pid.get_state()
    pid.set_inputs({"measurement": 0.7})
    pid.step(0.3, 0.1)
    first = pid.outputs["command"]
    pid.set_state(state)
    pid.step(0.3, 0.1)
    assert pid.outputs["command"] == first


def test_bad_parameters():
    with pytest.raises(ValueError, match="anti_windup"):
        PIDController("pid", anti_windup="clamp")
    with pytest.raises(ValueError, match="u_min > u_max"):
        PIDController("pid", u_min=1.0, u_max=0.0)
    with pytest.raises(ValueError, match=r"unknown key 'components.pid.parameters.kpp' \(did you mean 'kp'"):
        PIDController("pid", kpp=1.0)
    pid = PIDController("pid")
    with pytest.raises(ValueError, match="derivative_on"):
        pid.set_parameter("derivative_on", "both")
