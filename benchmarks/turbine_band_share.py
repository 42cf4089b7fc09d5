"""Band shares of a turbine run's rotor-speed variance (the 0.43 Hz closed-loop mode diagnosis).

    python benchmarks/turbine_band_share.py RUN_DIR [or RUN_DIR/results.csv ...] [--start 30]
        [--band 0.35 0.55] [--signal plant.rotor_speed]

For each run (its directory or its results.csv): the std of the signal / ``--reference`` from ``--start`` (s) on (the
benchmarks' ``rotor_speed_std``: reference the rated 1.2671090 rad/s), the share of its variance
in ``--band`` (Hz) from the periodogram of the mean-removed signal (scipy.signal.periodogram,
boxcar window, the sum over the band's bins / the sum over all bins but 0 Hz: by Parseval the
bins add up to the variance) and the band's RMS (relative to ``--reference``), the peak frequency of the
tower-top velocity and the std of the tower-top velocity and pitch rate.  One JSON line per file.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.signal import periodogram


def band_share(t: np.ndarray, y: np.ndarray, band: tuple[float, float]) -> float:
    """Share (0-1) of the variance of y (uniformly sampled at times t, s) in band (Hz)."""
    f, p = periodogram(y - y.mean(), fs=1.0 / np.median(np.diff(t)), detrend=False)
    keep = f > 0
    inside = keep & (f >= band[0]) & (f <= band[1])
    return float(p[inside].sum() / p[keep].sum())


def summary(path: str, start: float, band: tuple[float, float], signal: str,
            reference: float = 1.0) -> dict:
    if Path(path).is_dir():
        path = str(Path(path) / "results.csv")
    d = pd.read_csv(path)
    d = d[d["time"] >= start - 1e-9]
    t = d["time"].to_numpy()
    y = d[signal].to_numpy()
    vt = d["plant.tower_top_vel"].to_numpy()
    f, p = periodogram(vt - vt.mean(), fs=1.0 / np.median(np.diff(t)))
    share = band_share(t, y, band)
    return {"file": path, "std": float(y.std() / reference),
            f"share_{band[0]:g}_{band[1]:g}Hz": share,
            "band_rms": float(np.sqrt(share) * y.std() / reference),
            "tower_vel_std": float(vt.std()), "tower_vel_peak_hz": float(f[1:][np.argmax(p[1:])]),
            "pitch_rate_std": float(d["plant.pitch_rate"].std())}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("files", nargs="+")
    ap.add_argument("--start", type=float, default=30.0)
    ap.add_argument("--band", type=float, nargs=2, default=[0.35, 0.55])
    ap.add_argument("--signal", default="plant.rotor_speed")
    ap.add_argument("--reference", type=float, default=1.2671090,
                    help="divide the signal by this (rated rotor speed, Jonkman 2009 Table 1-1)")
    args = ap.parse_args(argv)
    for path in args.files:
        print(json.dumps(summary(path, args.start, tuple(args.band), args.signal, args.reference)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
