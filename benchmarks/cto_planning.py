"""Speed of the CTO planning NLP and of the whole planning/tracking/adaptation procedure.

    python benchmarks/cto_planning.py [--scenario scenarios/helicopter_cto.toml] [--repeat 3]

Prints: the planner's NLP size and build time; the cold solve time of the reference-model plan
(median of --repeat); then runs the scenario's whole procedure and prints, per iteration, the
planning solve time, IPOPT iterations, altitude loss, plan change and tracking figures, and the
procedure's wall time.
"""
from __future__ import annotations

import argparse
import statistics
import time
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default=str(ROOT / "scenarios" / "helicopter_cto.toml"))
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args(argv)

    from cosim.controllers.rotorcraft.planner import CTOPlanner, CTOSettings
    from cosim.controllers.rotorcraft.procedure import make_network, run_iterations
    from cosim.controllers.rotorcraft.tracking import measured_hover
    from cosim.fmus.helicopter import build
    from cosim.models.rotorcraft import longitudinal as rc

    sc = tomllib.loads(Path(a.scenario).read_text())
    st = sc["procedure"]["settings"]
    st.setdefault("tracking", {}).setdefault("comm_step", sc["simulation"]["step"])
    mass, h0 = float(st.get("mass", 8800.0)), float(st.get("hover_height", 15.0))
    model = rc.reduced_model(mass=mass, **st.get("model", {}))
    ps = CTOSettings.from_dict({"hover_height": h0, **st.get("planner", {})})
    fmu = build()
    plant = {"mass": mass, "hover_height": h0, "oei_power": model.params.oei_power,
             **st.get("plant", {})}
    x_h, u_h = measured_hover(fmu, plant)

    net = make_network(model, hidden=int(st.get("defect_hidden", 12)))
    t0 = time.perf_counter()
    planner = CTOPlanner(model, ps, net=net)
    build_s = time.perf_counter() - t0
    nvar = planner._lbz.size
    ncon = planner._lbg.size
    print(f"planning NLP: {ps.intervals} intervals, {nvar} variables, {ncon} constraints, "
          f"defect network {net.n_params} parameters; build {build_s:.2f} s")
    times, its = [], []
    for _ in range(a.repeat):
        p = planner.plan(x_h, u_h, p_m=net.params)
        times.append(p.solve_time_s)
        its.append(p.iterations)
    print(f"cold reference-model plan: {statistics.median(times):.3f} s median of {a.repeat} "
          f"(min {min(times):.3f} s), {its[0]} IPOPT iterations, status {p.status}, "
          f"altitude loss {p.altitude_loss:.3f} m")

    t0 = time.perf_counter()
    res = run_iterations(st, fmu, seed=int(sc.get("seed", 0)))
    wall = time.perf_counter() - t0
    m = res["metrics"]
    print("iteration  solve_s  ipopt_it  altitude_loss_m  plan_change_m  tracking_rms_m  "
          "nmpc_mean_ms  tracking_wall_s")
    for i, (plan, run) in enumerate(zip(res["plans"], res["runs"]), 1):
        ch = m["plan_change_m"][i - 1]
        print(f"{i:9d}  {plan.solve_time_s:7.3f}  {plan.iterations:8d}  "
              f"{plan.altitude_loss:15.3f}  {('-' if ch is None else f'{ch:.3f}'):>13}  "
              f"{run.rms_position_error(plan):14.3f}  "
              f"{1e3 * sum(run.nmpc_solve_times) / max(len(run.nmpc_solve_times), 1):12.1f}  "
              f"{run.wall_time_s:15.2f}")
    print(f"converged: {m['converged']} after {m['iterations']} iterations; final tracking RMS "
          f"{m['tracking_rms_error_m']:.3f} m; plant terminal conditions "
          f"{m['plant_terminal_conditions']}")
    print(f"procedure wall time {wall:.1f} s (planner + NMPC build {m['build_time_s']:.1f} s)")


if __name__ == "__main__":
    main()
