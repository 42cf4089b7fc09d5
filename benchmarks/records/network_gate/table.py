"""Ratios to PI from the benchmark logs: python table.py PI_LOG [OFF_LOG] -- CAND_LOG..."""
import json
import re
import sys


def read(paths):
    out = {}
    for p in paths:
        for line in open(p):
            m = re.match(r"^(turb\S+) (\w+) (\{.*\})$", line.strip())
            if m:
                out[(m.group(1), m.group(2))] = json.loads(m.group(3))
    return out
args = sys.argv[1:]; i = args.index("--")
base = read(args[:i]); cand = read(args[i + 1:])
pi = {c: r["rotor_speed_std"] for (c, k), r in base.items() if k == "pi"}
off = {c: r for (c, k), r in base.items() if k == "nmpc_off"}
worst = 0
for (case, kind), r in sorted(cand.items()):
    if kind != "nmpc": continue
    if "error" in r: print(case, "ERROR", r["error"][:200]); worst = float("inf"); continue
    a = r["rotor_speed_std"] / pi[case]; worst = max(worst, a)
    pe = r["prediction_error_last"] / r["prediction_error_untrained_last"]
    pen = r.get("prediction_error_network_last", float("nan")) / r["prediction_error_untrained_last"]
    o = off.get(case)
    os_ = f"off {o['rotor_speed_std']:.5f} ({o['rotor_speed_std']/pi[case]:.4f}) f{o.get('solver_failures')}" if o else ""
    print(f"{case:12s} PI {pi[case]:.5f} adaptive {r['rotor_speed_std']:.5f} ({a:.4f}) pe {pe:.3f} "
          f"pe_net {pen:.3f} f{r.get('solver_failures')} gain {r.get('gate_gain_mean', float('nan')):.2f}/"
          f"{r.get('gate_gain_mean_last', float('nan')):.2f} {os_}")
print("worst", round(worst, 4))
