"""The PNG of a failing signal: reference with its tolerance band against the new run."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from cosim.regress.compare import SignalComparison, Tolerance, on_grid


def plot_signal(path: Path, case: str, cmp: SignalComparison, t_ref, y_ref, t_new, y_new, tol: Tolerance) -> None:
    """PNG: reference with its tolerance band and the new run (top), new - ref with +-tolerance
    on the reference grid (bottom), the worst sample marked.  Uses matplotlib's object API (no
    pyplot state, no backend choice: a ``Figure`` renders to a file with the Agg canvas)."""
    from matplotlib.figure import Figure

    allowed = tol.allowed(y_ref)
    y_grid, covered = on_grid(t_ref, t_new, y_new)
    fig = Figure(figsize=(8, 5.2))
    ax, ax2 = fig.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": [2, 1]})
    ax.fill_between(t_ref, y_ref - allowed, y_ref + allowed, color="tab:blue", alpha=0.2, lw=0,
                    label=f"tolerance ({tol.describe()})")
    ax.plot(t_ref, y_ref, color="tab:blue", lw=1.2, label="reference")
    ax.plot(t_new, y_new, color="tab:red", lw=1.0, ls="--", label="new")
    ax.set_ylabel(cmp.name, fontsize=8)
    ax.legend(fontsize=7, loc="best")
    ax.grid(True, alpha=0.3)
    d = np.where(covered, y_grid - y_ref, np.nan)
    ax2.fill_between(t_ref, -allowed, allowed, color="tab:blue", alpha=0.2, lw=0)
    ax2.plot(t_ref, d, color="tab:red", lw=1.0)
    ax2.set_ylabel("new - ref", fontsize=8)
    ax2.set_xlabel("time [s]")
    ax2.grid(True, alpha=0.3)
    if not math.isnan(cmp.t_worst):
        for a in (ax, ax2):
            a.axvline(cmp.t_worst, color="k", lw=0.6, alpha=0.6)
    title = f"{case}: {cmp.name} - {cmp.n_out} of {cmp.n} samples out"
    if cmp.message:
        title += f"\n{cmp.message}"
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
