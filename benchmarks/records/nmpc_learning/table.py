"""Markdown tables from benchmarks/nmpc_learning.py logs: python table.py LOG... > tables.md

Reads the per-run lines ("WEIGHTS CASE COLUMN STOP s: cost C [LOST] failures F |theta1| last 1 s
T"), the last line of a case / column / stop / weights wins.  One table per (weights, stop);
ratios of the RLS adaptive NMPC to the best non-learning column and to its learning-off twin.
"""
import math
import re
import sys

LINE = re.compile(r"^(\w+)\s+(\w+)\s+(\w+)\s+([\d.]+) s: cost\s+(\S+)(\s+LOST)?\s+failures (\S+)"
                  r"\s+\|theta1\| last 1 s (\S+)")
COLUMNS = [("lqr", "LQR"), ("lqr_obs", "LQR + obs"), ("nmpc_off", "NMPC off"),
           ("nmpc_obs", "NMPC + obs"), ("adaptive", "adaptive (paper, defaults)"),
           ("adaptive_obs", "adaptive (paper) + obs"), ("adaptive_tuned", "adaptive (paper, scenario-tuned)"),
           ("adaptive_rls", "adaptive (rls)"), ("adaptive_rls_obs", "adaptive (rls) + obs"),
           ("adaptive_nlms", "adaptive (nlms)")]
NON_LEARNING = ("lqr", "lqr_obs", "nmpc_off", "nmpc_obs")


def read(paths):
    runs = {}
    for p in paths:
        try:
            lines = open(p).read().splitlines()
        except FileNotFoundError:
            continue
        for line in lines:
            m = LINE.match(line.strip())
            if m and "interrupted" not in line:   # a run stopped by hand: see manual.log
                w, case, col, stop, cost, lost, fail, tail = m.groups()
                col = {"adaptive_paper": "adaptive"}.get(col, col)   # paper is the default
                runs[(w, float(stop), case, col)] = (float(cost), bool(lost), fail, float(tail))
    return runs


def cell(r):
    if r is None:
        return "n/m"
    cost, lost, fail, tail = r
    s = f"{cost:.4g}"
    if lost:
        s += " LOST"
    elif tail > 0.05:
        s += f" (osc. {tail:.2f})"
    if fail not in ("None", "0"):
        s += f" f{fail}"
    return s


def main(paths):
    runs = read(paths)
    for w, stop in sorted({(k[0], k[1]) for k in runs}):
        cases = sorted({k[2] for k in runs if k[:2] == (w, stop)})
        print(f"\n**weights = {w}, {stop:g} s** (regulation_cost; LOST: |theta1| > 1 rad; "
              f"osc.: |theta1| over the last second > 0.05 rad; fN: N failed solves)\n")
        ratios = [("adaptive_rls", None, "rls / best non-learning"),
                  ("adaptive_rls", "nmpc_off", "rls / NMPC off"),
                  ("adaptive_rls_obs", "nmpc_obs", "rls + obs / NMPC + obs"),
                  ("adaptive", "nmpc_off", "paper / NMPC off")]
        print("| case | " + " | ".join(h for _, h in COLUMNS) + " | "
              + " | ".join(h for *_, h in ratios) + " |")
        print("|---" * (len(COLUMNS) + len(ratios) + 1) + "|")
        for case in cases:
            row = [runs.get((w, stop, case, c)) for c, _ in COLUMNS]
            nl = [runs[(w, stop, case, c)][0] for c in NON_LEARNING if (w, stop, case, c) in runs
                  and not runs[(w, stop, case, c)][1]]
            out = []
            for a, b, _ in ratios:
                ra = runs.get((w, stop, case, a))
                den = (min(nl) if nl else None) if b is None else \
                    (runs[(w, stop, case, b)][0] if (w, stop, case, b) in runs else None)
                out.append(f"{ra[0] / den:.3f}" if ra and den else "n/m")
            print(f"| {case} | " + " | ".join(cell(r) for r in row) + " | " + " | ".join(out) + " |")
    summary(runs)


def summary(runs):
    """Per case and stop time: the best non-learning run over both weight sets against the
    adaptive runs (rls, and the paper's update with defaults) over both weight sets."""
    print("\n**Best of each kind over both weight sets** (a lost run never counts as best)\n")
    print("| case | stop | best non-learning | best adaptive (rls, rls + obs) | ratio | "
          "best adaptive (paper, defaults, with or without obs) | ratio |")
    print("|---|---|---|---|---|---|---|")
    for case, stop in sorted({(k[2], k[1]) for k in runs}):
        def best(cols):
            c = [(r[0], f"{k[3]} / {k[0]}") for k, r in runs.items()
                 if k[2] == case and k[1] == stop and k[3] in cols and not r[1]]
            return min(c) if c else None
        nl = best(NON_LEARNING)
        rls, pap = best(("adaptive_rls", "adaptive_rls_obs")), best(("adaptive", "adaptive_obs"))
        if nl is None:
            continue
        f = lambda b: ("n/m", "n/m") if b is None else (f"{b[0]:.4g} ({b[1]})", f"{b[0] / nl[0]:.3f}")  # noqa: E731
        print(f"| {case} | {stop:g} s | {nl[0]:.4g} ({nl[1]}) | " + " | ".join(f(rls)) + " | "
              + " | ".join(f(pap)) + " |")


if __name__ == "__main__":
    main(sys.argv[1:])
