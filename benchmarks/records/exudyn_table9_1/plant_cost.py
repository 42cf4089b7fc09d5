"""Run: python benchmarks/records/exudyn_table9_1/plant_cost.py ROUNDS NT [NT ...]

Plant-only CPU time (process_time) of the exudyn NREL 5-MW: build + initialise (steady, 14 m/s)
and 30 s of FlexibleTurbine.advance at 0.05 s steps, rounds alternating the tower meshes."""
import json, statistics, sys, time
from cosim.models.turbine.exudyn_nrel5mw import FlexibleTurbine, FlexSettings
from cosim.models.turbine.params import nrel5mw

p = nrel5mw()
meshes = [int(a) for a in sys.argv[2:]]
samples = {n: [] for n in meshes}
coords = {}
for rnd in range(int(sys.argv[1])):
    for nt in meshes:
        t0 = time.process_time()
        ft = FlexibleTurbine(p, FlexSettings(n_tower=nt))
        ft.initialise(14.0, p.rated_rotor_speed, 0.15, p.rated_gen_torque, 0.0, steady=True)
        t1 = time.process_time()
        for k in range(600):
            ft.advance(0.05, 14.0, 0.15, p.rated_gen_torque)
        t2 = time.process_time()
        coords[nt] = ft.tree.n
        samples[nt].append([round(t1 - t0, 3), round(t2 - t1, 3)])
for nt, s in samples.items():
    run = [b for a, b in s]
    print(json.dumps({"n_blade": 8, "n_tower": nt, "coordinates": coords[nt],
                      "init_cpu_s": [a for a, b in s], "run_30s_cpu_s": run,
                      "run_30s_cpu_s_median": round(statistics.median(run), 3),
                      "run_30s_cpu_s_min": min(run)}))
