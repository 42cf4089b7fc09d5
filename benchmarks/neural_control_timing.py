"""Wall time of one neural-control update (Bottasso et al. 2006, Eqs. 12-16) per control step.

Runs the neural controller with the settings of scenarios/pendulum_window_sweep.toml (adaptive
reduced model: defect-network training + forward sweep + co-state sweep + steepest descent, one
compiled CasADi call) and of scenarios/pendulum_neural.toml (no defect network) in closed loop
with a CVODES-integrated pendulum (joint springs for the sweep case) for ``--steps`` control
steps, for several prediction windows, and prints the median and 95th percentile of the
controller's own ``update_time_ms`` (Python wall time of its whole step: reading inputs, the one
Function call, writing outputs), the CPU time of the step (thread_time: without the time the
process spends preempted on a loaded machine), plus the setup time (building + C compilation
when jit).

    python benchmarks/neural_control_timing.py [--steps 1000] [--windows 0.5 1.0 1.5] [--no-jit]
"""
from __future__ import annotations

import argparse
import os
import sys
import time
import tomllib
from pathlib import Path

import casadi as ca
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from cosim.controllers.neural_control import NeuralController  # noqa: E402
from cosim.models.pendulum import STATE_NAMES, PendulumParams, dynamics  # noqa: E402


def scenario(name: str):
    sc = tomllib.loads((ROOT / "scenarios" / name).read_text())
    return sc["components"]["plant"]["parameters"], dict(sc["components"]["ctrl"]["parameters"])


def run(plant: dict, params: dict, steps: int, h: float = 0.01):
    """Closed loop (controller reads the plant at t, command held over [t, t+h)); returns the
    controller's update times (ms, wall) of every step, the CPU time of this thread in each
    step (ms) and the setup time (s)."""
    pp = {k: v for k, v in plant.items() if not k.endswith("_0")}
    xs = np.array([plant.get(f"{s}_0", 0.0) for s in STATE_NAMES])
    p = PendulumParams(**pp)
    x, u = ca.SX.sym("x", 6), ca.SX.sym("u")
    F = ca.integrator("plant", "cvodes", {"x": x, "p": u, "ode": dynamics(x, u, p)}, 0, h)
    f = ca.Function("f", [x, u], [dynamics(x, u, p)])
    c = NeuralController("ctrl", **params)
    t0 = time.perf_counter()
    c.setup(0.0)
    setup_s = time.perf_counter() - t0
    xdot = np.array(f(xs, 0.0)).ravel()

    def feed():
        c.set_inputs({s: float(v) for s, v in zip(STATE_NAMES, xs)})
        c.set_inputs({f"der_{s}": float(v) for s, v in zip(STATE_NAMES, xdot)
                      if f"der_{s}" in c.inputs})

    feed()
    c.init_outputs(0.0)
    times, cpu = [], []
    for k in range(steps):
        feed()
        c0 = time.thread_time()
        c.step(k * h, h)
        cpu.append((time.thread_time() - c0) * 1e3)
        times.append(c.outputs["update_time_ms"])
        force = c.outputs["force"]
        xs = np.array(F(x0=xs, p=force)["xf"]).ravel()
        xdot = np.array(f(xs, force)).ravel()
    return np.array(times), np.array(cpu), setup_s


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=1000)
    ap.add_argument("--windows", type=float, nargs="+", default=[0.5, 1.0, 1.5])
    ap.add_argument("--no-jit", action="store_true", help="also time the interpreted Functions")
    args = ap.parse_args(argv)
    cases = [("pendulum_window_sweep.toml", "adaptive"), ("pendulum_neural.toml", "plain")]
    jits = [True, False] if args.no_jit else [True]
    print(f"neural-control update time per control step ({args.steps} steps, grid 0.02 s)")
    print(f"{'case':9s} {'jit':>5s} {'window_s':>8s} {'grid_steps':>10s} {'median_ms':>9s} "
          f"{'p95_ms':>7s} {'max_ms':>7s} {'cpu_med':>7s} {'cpu_p95':>7s} {'setup_s':>7s}")
    for name, label in cases:
        plant, params = scenario(name)
        for jit in jits:
            for window in args.windows:
                params.update(prediction_window=window, jit=jit)
                ms, cpu, setup_s = run(plant, params, args.steps)
                n = int(round(window / params.get("grid_step", 0.02)))
                print(f"{label:9s} {str(jit):>5s} {window:8.2f} {n:10d} {np.median(ms):9.3f} "
                      f"{np.percentile(ms, 95):7.3f} {ms.max():7.3f} {np.median(cpu):7.3f} "
                      f"{np.percentile(cpu, 95):7.3f} {setup_s:7.2f}", flush=True)
    print(f"load average {' '.join(open('/proc/loadavg').read().split()[:3])} on "
          f"{os.cpu_count()} cores: wall-time spikes of ~4 ms with little CPU time are the "
          f"process being preempted (compare the cpu_* columns)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
