"""PNG plots of recorded series (matplotlib, Agg backend): one figure per component, one
axis per variable, shared time axis."""
from __future__ import annotations

from pathlib import Path

import numpy as np


def plot_series(series: dict[str, np.ndarray], out_dir: Path, variables: list[str] | None = None,
                title: str = "", max_per_figure: int = 8) -> list[Path]:
    """Write ``<component>.png`` figures of the recorded variables; returns the files."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    t = series["time"]
    names = variables or [k for k in series if k != "time"]
    groups: dict[str, list[str]] = {}
    for n in names:
        groups.setdefault(n.split(".", 1)[0], []).append(n)
    files = []
    for comp, cols in groups.items():
        for part in range(0, len(cols), max_per_figure):
            chunk = cols[part:part + max_per_figure]
            fig, axes = plt.subplots(len(chunk), 1, figsize=(8, 1.6 * len(chunk) + 0.8), sharex=True, squeeze=False)
            for ax, col in zip(axes[:, 0], chunk):
                ax.plot(t, series[col], lw=1.0)
                ax.set_ylabel(col.split(".", 1)[1], fontsize=8)
                ax.grid(True, alpha=0.3)
            axes[-1, 0].set_xlabel("time [s]")
            fig.suptitle(f"{title} - {comp}" if title else comp)
            fig.tight_layout()
            suffix = "" if part == 0 else f"_{part // max_per_figure + 1}"
            f = out_dir / f"{comp}{suffix}.png"
            fig.savefig(f, dpi=90)
            plt.close(fig)
            files.append(f)
    return files
