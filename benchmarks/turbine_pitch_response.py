"""Pitch-to-load frequency response of a turbine plant against reduced models (open loop).

    python benchmarks/turbine_pitch_response.py [--plant nrel5mw_exudyn] [--wind 22]
        [--freqs 0.2 0.43 0.7] [--amplitude-deg 0.5] [--stop 40] [--fit-from 15]
        [--models nrel5mw_exudyn nrel5mw_exudyn_flap] [--out DIR]

The plant runs in steady uniform wind (no shear, no tower shadow) with the generator torque
held at rated and the pitch command theta_0 + A sin(2 pi f t), theta_0 the pitch at which the
first model balances rated torque at rated speed; each reduced model (``cosim.reduced_models``)
is integrated with the same inputs (RK4, 0.01 s) from its own steady state.  From ``--fit-from``
on, a sinusoid at f plus a linear trend is fitted (least squares) to the pitch, aerodynamic
torque, thrust and tower-top velocity; printed per frequency: gain (per rad of pitch) and phase
(deg, against the plant's measured pitch for the plant, the model's pitch state for a model).
Last line: one JSON object.
"""
from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

import numpy as np

OMEGA_R = 1.2671090          # rad/s, Jonkman et al. 2009, Table 1-1
TORQUE_R = 43093.55          # N m HSS, rated generator torque (Table 7-2)
SIGNALS = ("aero_torque", "thrust", "tower_top_vel")


def fit(t: np.ndarray, y: np.ndarray, f: float) -> complex:
    """Complex amplitude c of y ~ a + b t + Re(c exp(i 2 pi f t)) (least squares)."""
    w = 2 * np.pi * f
    A = np.column_stack([np.ones_like(t), t, np.cos(w * t), -np.sin(w * t)])
    a = np.linalg.lstsq(A, y, rcond=None)[0]
    return complex(a[2], a[3])


def model_run(name: str, wind: float, theta0: float, amp: float, f: float, stop: float):
    """(t, dict signal -> array) of reduced model ``name`` under the sinusoidal pitch command."""
    import casadi as ca
    from scipy.optimize import fsolve

    import cosim.models

    m = cosim.models.reduced_model(name)
    x0 = np.zeros(m.nx)
    x0[[0, 3, 5]] = OMEGA_R, theta0, TORQUE_R
    u0, w = np.array([theta0, TORQUE_R]), np.array([wind])
    free = [i for i in range(m.nx) if i != 0]       # rotor speed held at rated (balance below)
    sol = fsolve(lambda z: np.array(m.f(np.r_[OMEGA_R, z], u0, w)).ravel()[free], x0[free],
                 xtol=1e-12)
    x = np.r_[OMEGA_R, sol]
    xs, u = ca.MX.sym("x", m.nx), ca.MX.sym("u", 2)
    h = 0.01
    k1 = m.f(xs, u, w)
    k2 = m.f(xs + h / 2 * k1, u, w)
    k3 = m.f(xs + h / 2 * k2, u, w)
    k4 = m.f(xs + h * k3, u, w)
    step = ca.Function("rk4", [xs, u], [xs + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)])
    n = int(round(stop / h))
    t = np.arange(n + 1) * h
    out = {k: np.zeros(n + 1) for k in ("pitch", "rotor_speed", *SIGNALS)}
    for k in range(n + 1):
        a = np.array(m.params.aero(x, w)).ravel()
        for key, v in (("pitch", x[3]), ("rotor_speed", x[0]), ("aero_torque", a[0]),
                       ("thrust", a[1]), ("tower_top_vel", x[2])):
            out[key][k] = v
        uk = np.array([theta0 + amp * np.sin(2 * np.pi * f * t[k]), TORQUE_R])
        x = np.array(step(x, uk)).ravel()
    return t, out


def plant_run(plant: str, wind: float, theta0: float, amp: float, f: float, stop: float,
              out: Path):
    """(t, dict) of the plant FMU under the sinusoidal pitch command (cosim.run.scenario_runner)."""
    import pandas as pd

    from cosim.run.scenario_runner import run_scenario

    sc = {
        "name": "pitch_response", "seed": 0,
        "connections": ["wind.value -> plant.wind_speed", "pitch.value -> plant.pitch_command",
                        "torque.value -> plant.gen_torque_command"],
        "simulation": {"stop_time": stop, "step": 0.05, "algorithm": "gauss-seidel"},
        "components": {
            "plant": {"plant": plant, "parameters": {
                "rotor_speed_0": OMEGA_R, "pitch_0": theta0, "gen_torque_0": TORQUE_R,
                "init_steady": 1, "shear_exp": 0.0, "tower_shadow": 0.0}},
            "wind": {"source": "constant", "parameters": {"value": wind}},
            "pitch": {"source": "sine", "parameters": {"amplitude": amp, "frequency_hz": f,
                                                       "offset": theta0}},
            "torque": {"source": "constant", "parameters": {"value": TORQUE_R}}},
        "output": {"plots": False}}
    res = run_scenario(sc, out)
    if not res.ok:
        raise SystemExit(f"plant run failed: {res.error}")
    d = pd.read_csv(out / "results.csv")
    return d["time"].to_numpy(), {k: d[f"plant.{k}"].to_numpy()
                                  for k in ("pitch", "rotor_speed", *SIGNALS)}


def response(t, sig, f, start):
    m = t >= start - 1e-9
    p = fit(t[m], sig["pitch"][m], f)
    res = {}
    for k in SIGNALS:
        c = fit(t[m], sig[k][m], f) / p
        res[k] = {"gain": abs(c), "phase_deg": float(np.degrees(np.angle(c)))}
    return res


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--plant", default="nrel5mw_exudyn")
    ap.add_argument("--wind", type=float, default=22.0)
    ap.add_argument("--freqs", type=float, nargs="*", default=[0.2, 0.43, 0.7])
    ap.add_argument("--amplitude-deg", type=float, default=0.5)
    ap.add_argument("--stop", type=float, default=40.0)
    ap.add_argument("--fit-from", type=float, default=15.0)
    ap.add_argument("--models", nargs="*", default=["nrel5mw_exudyn", "nrel5mw_exudyn_flap"])
    ap.add_argument("--out", default=None)
    args = ap.parse_args(argv)
    from scipy.optimize import brentq

    import cosim.models

    m0 = cosim.models.reduced_model(args.models[0])
    gear = m0.params.gear_ratio

    def balance(th):
        x = np.zeros(m0.nx)
        x[[0, 3, 5]] = OMEGA_R, th, TORQUE_R
        return float(m0.params.aero(x, [args.wind])[0]) - gear * TORQUE_R

    theta0 = brentq(balance, 0.02, 0.6)
    amp = np.radians(args.amplitude_deg)
    root = Path(args.out or tempfile.mkdtemp(prefix="pitch_response_"))
    results = {"theta0_deg": float(np.degrees(theta0))}
    for f in args.freqs:
        row = {}
        t, sig = plant_run(args.plant, args.wind, theta0, amp, f, args.stop, root / f"f{f:g}")
        row[f"plant {args.plant}"] = response(t, sig, f, args.fit_from)
        for name in args.models:
            t, sig = model_run(name, args.wind, theta0, amp, f, args.stop)
            row[name] = response(t, sig, f, args.fit_from)
        results[f"{f:g}"] = row
        for who, r in row.items():
            print(f"{f:g} Hz {who:28s} " + "  ".join(
                f"{k} {v['gain']:.4g} {v['phase_deg']:+.1f} deg" for k, v in r.items()),
                flush=True)
    print(json.dumps(results))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
