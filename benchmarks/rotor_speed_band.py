"""Share of the rotor-speed variance in a frequency band, from a run's results.csv.

    python benchmarks/rotor_speed_band.py RUN_DIR [RUN_DIR ...] [--band 0.35 0.55] [--start 30]

The plant's rotor speed after ``--start`` (s; the benchmarks leave out the first 30 s), mean
removed, and its periodogram (scipy.signal.periodogram, boxcar window, so that the band sums add
up to the variance by Parseval's theorem); prints per run the std relative to rated speed
(OMEGA_R = 1.2671090 rad/s, as the benchmarks' ``rotor_speed_std``), the share of the variance
in [f_lo, f_hi] Hz and the band's RMS (relative to rated speed).
"""
from __future__ import annotations

import argparse
import csv
from pathlib import Path

import numpy as np
from scipy.signal import periodogram


OMEGA_R = 1.2671090   # rad/s, Jonkman et al. 2009, table 1-1


def band_share(path: Path, band=(0.35, 0.55), start: float = 30.0) -> tuple[float, float, float]:
    """(std, variance share in band, band RMS) of plant.rotor_speed / OMEGA_R in path."""
    with open(path, newline="") as fh:
        rows = csv.DictReader(fh)
        t, w = zip(*((float(r["time"]), float(r["plant.rotor_speed"])) for r in rows))
    t, w = np.array(t), np.array(w)
    keep = t >= start - 1e-9
    t, w = t[keep], w[keep] / OMEGA_R
    fs = 1.0 / float(np.median(np.diff(t)))
    f, p = periodogram(w, fs=fs, window="boxcar", detrend="constant", scaling="spectrum")
    var = float(np.sum(p))
    inband = float(np.sum(p[(f >= band[0]) & (f <= band[1])]))
    return float(np.std(w)), inband / var, float(np.sqrt(inband))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--band", type=float, nargs=2, default=[0.35, 0.55])
    ap.add_argument("--start", type=float, default=30.0)
    a = ap.parse_args(argv)
    for r in a.runs:
        s, share, rms = band_share(Path(r) / "results.csv", tuple(a.band), a.start)
        print(f"{r}: std {s:.5f}, {a.band[0]:g}-{a.band[1]:g} Hz share {share:.3f}, "
              f"band RMS {rms:.5f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
