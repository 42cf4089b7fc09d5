"""IEC 61400-1 wind inputs: extreme coherent gust, normal turbulence model, Kaimal spectrum,
turbulence generation (pyconturb), and readers for TurbSim ``.bts`` and CSV wind files.

Plain numpy functions (no solver, no simulation state).  SI units: m/s, s, m, Hz.

Sources (see /work/shared/REFERENCES.md section 2):
- ECG, NTM and Kaimal: IEC 61400-1 ed. 3 (2005), sections 6.3.1.3 (NTM), 6.3.2.5 (ECG) and
  annex B (Kaimal); the same formulas as ROSCO ``pyIECWind.py`` and welib ``standards/IEC.py``.
- Turbulence synthesis: pyconturb (DTU, MIT licence), ``gen_turb`` with IEC coherence.
- TurbSim ``.bts``: the binary full-field format written by NREL TurbSim (header ``<h4l``,
  ``<6f`` dz dy dt uhub zhub zbottom, ``<6f`` slope/offset per component, description, then
  int16 values per time step in the order component, y, z, followed by the tower points).
"""
from __future__ import annotations

import csv
import math
import struct
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

#: IEC 61400-1 reference turbulence intensity I_ref at 15 m/s by category (ed. 3 table 1;
#: A+ = 0.18 from ed. 4).
I_REF: dict[str, float] = {"A+": 0.18, "A": 0.16, "B": 0.14, "C": 0.12}

#: Extreme coherent gust presets.  "iec": V_cg = 15 m/s, T = 10 s (IEC 61400-1 6.3.2.5).
#: "paper": Bottasso et al. 2006, Fig. 2: 10.6 -> 25 m/s in 10 s (V_cg = 14.4 m/s).
ECG_PRESETS: dict[str, dict[str, float]] = {
    "iec": {"amplitude": 15.0, "rise_time": 10.0},
    "paper": {"v_hub": 10.6, "amplitude": 14.4, "rise_time": 10.0},
}


# ------------------------------------------------------------------------------------------
# Deterministic gust
# ------------------------------------------------------------------------------------------
def ecg_speed(t, v_hub: float, amplitude: float = 15.0, rise_time: float = 10.0,
              start_time: float = 0.0):
    """IEC extreme coherent gust V(t) [m/s] (scalar or array t [s]).

    V = v_hub for t < start; v_hub + 0.5 V_cg (1 - cos(pi tau / T)) for 0 <= tau <= T with
    tau = t - start; v_hub + V_cg afterwards.
    """
    if rise_time <= 0:
        raise ValueError(f"rise_time must be > 0 s, got {rise_time}")
    tau = np.clip(np.asarray(t, dtype=float) - start_time, 0.0, rise_time)
    v = v_hub + 0.5 * amplitude * (1.0 - np.cos(np.pi * tau / rise_time))
    return float(v) if np.ndim(v) == 0 else v


# ------------------------------------------------------------------------------------------
# Normal turbulence model and Kaimal spectrum
# ------------------------------------------------------------------------------------------
def i_ref(turbulence_class: str) -> float:
    """Reference turbulence intensity for category 'A+', 'A', 'B' or 'C' (case-insensitive)."""
    key = str(turbulence_class).strip().upper()
    if key not in I_REF:
        raise ValueError(
            f"unknown turbulence class '{turbulence_class}'; expected one of {', '.join(I_REF)}"
        )
    return I_REF[key]


def ntm_sigma(v_hub: float, turbulence_class: str = "A") -> float:
    """NTM longitudinal standard deviation sigma_1 = I_ref (0.75 V_hub + 5.6) [m/s]."""
    return i_ref(turbulence_class) * (0.75 * v_hub + 5.6)


def kaimal_length_scales(hub_height: float) -> np.ndarray:
    """Kaimal integral scales (L_u, L_v, L_w) [m]: (8.1, 2.7, 0.66) Lambda_1 with
    Lambda_1 = 0.7 min(z, 60 m) (IEC 61400-1 ed. 3 table B.1)."""
    lam1 = 0.7 * min(hub_height, 60.0)
    return np.array([8.1, 2.7, 0.66]) * lam1


def kaimal_psd(f, sigma: float, length_scale: float, v_hub: float):
    """One-sided Kaimal spectrum S(f) = 4 sigma^2 (L/V) / (1 + 6 f L/V)^(5/3) [m^2/s], f [Hz]."""
    tau = length_scale / v_hub
    return 4.0 * sigma**2 * tau / (1.0 + 6.0 * np.asarray(f, dtype=float) * tau) ** (5.0 / 3.0)


# ------------------------------------------------------------------------------------------
# Turbulence generation
# ------------------------------------------------------------------------------------------
@dataclass
class WindField:
    """A longitudinal wind field u(t, point) on a set of points in the rotor plane.

    t: (nt,) s, uniform from 0; u: (nt, npts) m/s; y, z: (npts,) m lateral / vertical position
    (z above ground); hub_index: the column at the hub; periodic: True when the series wraps
    (FFT-generated fields and TurbSim ID 7).
    """

    t: np.ndarray
    u: np.ndarray
    y: np.ndarray
    z: np.ndarray
    hub_index: int = 0
    periodic: bool = True

    @property
    def dt(self) -> float:
        return float(self.t[1] - self.t[0]) if len(self.t) > 1 else 0.0

    @property
    def duration(self) -> float:
        """Length covered by the samples; a periodic field repeats with this period."""
        return len(self.t) * self.dt

    def rotor_mask(self, hub_height: float, radius: float) -> np.ndarray:
        """Points inside the rotor disk (centre (0, hub_height), radius [m])."""
        return np.hypot(self.y, self.z - hub_height) <= radius + 1e-9

    def series(self, which: str = "hub", hub_height: float | None = None,
               radius: float | None = None) -> np.ndarray:
        """(nt,) series: 'hub' (the hub point) or 'rotor_average' (mean over points in the
        rotor disk; needs hub_height and radius)."""
        if which == "hub":
            return self.u[:, self.hub_index]
        if which == "rotor_average":
            if hub_height is None or radius is None:
                raise ValueError("rotor_average needs hub_height and radius")
            mask = self.rotor_mask(hub_height, radius)
            if not mask.any():
                raise ValueError("no grid point lies inside the rotor disk")
            return self.u[:, mask].mean(axis=1)
        raise ValueError(f"unknown series '{which}'; expected 'hub' or 'rotor_average'")

    def sample(self, series: np.ndarray, t: float) -> float:
        """Linear interpolation of a (nt,) series at time t [s]; periodic fields wrap, others
        hold the first/last value."""
        n = len(self.t)
        if n == 1:
            return float(series[0])
        dt = self.dt
        if self.periodic:
            s = (t / dt) % n
            i = int(math.floor(s))
            frac = s - i
            return float((1.0 - frac) * series[i] + frac * series[(i + 1) % n])
        return float(np.interp(t, self.t, series))


def rotor_grid(hub_height: float, diameter: float, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Square n x n grid (n odd, so the hub is a grid point) spanning the rotor diameter.
    Returns (y, z) flattened [m]."""
    if n < 1 or n % 2 == 0:
        raise ValueError(f"grid must be an odd number >= 1 (hub on a grid point), got {n}")
    if n == 1:
        return np.array([0.0]), np.array([float(hub_height)])
    half = 0.5 * diameter
    yy, zz = np.meshgrid(np.linspace(-half, half, n), hub_height + np.linspace(-half, half, n))
    return yy.ravel(), zz.ravel()


def generate_turbulence(mean_speed: float, turbulence_class: str = "A", *, seed: int = 0,
                        duration: float = 300.0, dt: float = 0.05, hub_height: float = 90.0,
                        grid: int = 1, rotor_diameter: float = 126.0,
                        alpha: float = 0.2) -> WindField:
    """IEC NTM turbulence (u component) by pyconturb with the IEC Kaimal spectrum and coherence.

    mean_speed: hub-height mean [m/s]; turbulence_class: 'A+', 'A', 'B', 'C'; seed: integer
    (same seed, same series); duration [s] and dt [s] give nt = round(duration / dt) samples;
    grid: 1 = hub point only, odd n > 1 = n x n grid over the rotor diameter [m]; alpha: shear
    exponent of the power-law mean profile.  The standard deviation is sigma_1 = ntm_sigma(...)
    at every point (IEC NTM, pyconturb's ``iec_sig`` law, extended to A+).
    """
    import pandas as pd
    from pyconturb import gen_turb  # import here: pyconturb pulls in pandas (slow import)

    if mean_speed <= 0:
        raise ValueError(f"mean_speed must be > 0 m/s, got {mean_speed}")
    if dt <= 0 or duration <= dt:
        raise ValueError(f"need duration > dt > 0, got duration={duration}, dt={dt}")
    sigma1 = ntm_sigma(mean_speed, turbulence_class)
    y, z = rotor_grid(hub_height, rotor_diameter, int(grid))
    npts = len(y)
    spat_df = pd.DataFrame(
        [np.zeros(npts), np.zeros(npts), y, z],
        index=["k", "x", "y", "z"],
        columns=[f"u_p{i}" for i in range(npts)],
    )

    def sig_func(spat, **_kw):  # NTM: sigma_1 on u (this field holds u only)
        return np.full(spat.shape[1], sigma1)

    nt = int(round(duration / dt))
    with warnings.catch_warnings():  # pyconturb 2.7.4 uses pandas inplace= (deprecated)
        warnings.simplefilter("ignore", category=Warning)
        turb = gen_turb(spat_df, T=nt * dt, nt=nt, u_ref=float(mean_speed),
                        z_ref=float(hub_height), alpha=float(alpha), sig_func=sig_func,
                        seed=int(seed))
    u = np.asarray(turb.values, dtype=float)  # (nt, npts)
    t = np.arange(nt) * dt
    hub_index = int(np.argmin(np.hypot(y, z - hub_height)))
    return WindField(t=t, u=u, y=y, z=z, hub_index=hub_index, periodic=True)


# ------------------------------------------------------------------------------------------
# Files
# ------------------------------------------------------------------------------------------
def read_bts(path: str | Path) -> tuple[WindField, dict]:
    """Read a TurbSim binary full-field file.  Returns (WindField of the u component on the
    ny x nz grid, header dict with dz, dy, dt, u_hub, z_hub, z_bottom, ny, nz, n_tower, id,
    description, and 'v', 'w' arrays (nt, npts))."""
    path = Path(path)
    data = path.read_bytes()
    try:
        ident, nz, ny, ntwr, nt = struct.unpack_from("<h4i", data, 0)
        dz, dy, dt, uhub, zhub, zbot = struct.unpack_from("<6f", data, 18)
        scale_off = struct.unpack_from("<6f", data, 42)
        (nchar,) = struct.unpack_from("<i", data, 66)
    except struct.error:
        raise ValueError(f"{path}: too short for a TurbSim .bts header") from None
    if ident not in (7, 8) or min(nz, ny, nt) <= 0 or ntwr < 0:
        raise ValueError(f"{path}: not a TurbSim .bts file (id={ident}, nz={nz}, ny={ny}, nt={nt})")
    desc = data[70:70 + nchar].decode("ascii", errors="replace")
    start = 70 + nchar
    per_step = 3 * (ny * nz + ntwr)
    need = start + 2 * per_step * nt
    if len(data) < need:
        raise ValueError(f"{path}: truncated ({len(data)} bytes, header announces {need})")
    raw = np.frombuffer(data, dtype="<i2", count=per_step * nt, offset=start).reshape(nt, per_step)
    grid = raw[:, : 3 * ny * nz].reshape(nt, nz, ny, 3).astype(float)  # z slowest, comp fastest
    slope = np.array(scale_off[0::2]); offset = np.array(scale_off[1::2])
    vel = (grid - offset) / slope  # (nt, nz, ny, 3)
    yv = np.arange(ny) * dy - 0.5 * (ny - 1) * dy
    zv = zbot + np.arange(nz) * dz
    yy, zz = np.meshgrid(yv, zv)  # (nz, ny), matches vel's (nz, ny) order
    y, z = yy.ravel(), zz.ravel()
    u = vel[..., 0].reshape(nt, -1)
    hub_index = int(np.argmin(np.hypot(y, z - zhub)))
    field = WindField(t=np.arange(nt) * dt, u=u, y=y, z=z, hub_index=hub_index,
                      periodic=(ident == 7))
    header = {"id": ident, "nz": nz, "ny": ny, "n_tower": ntwr, "nt": nt, "dz": dz, "dy": dy,
              "dt": dt, "u_hub": uhub, "z_hub": zhub, "z_bottom": zbot, "description": desc,
              "v": vel[..., 1].reshape(nt, -1), "w": vel[..., 2].reshape(nt, -1)}
    return field, header


def write_bts(path: str | Path, u: np.ndarray, v: np.ndarray, w: np.ndarray, *, dt: float,
              dy: float, dz: float, z_bottom: float, z_hub: float, u_hub: float,
              periodic: bool = True, description: str = "written by cosim.models.turbine.wind") -> None:
    """Write a TurbSim .bts file (no tower points).  u, v, w: (nt, nz, ny) [m/s]."""
    comps = [np.asarray(c, dtype=float) for c in (u, v, w)]
    nt, nz, ny = comps[0].shape
    slopes, offsets, ints = [], [], []
    for c in comps:
        lo, hi = float(c.min()), float(c.max())
        s = 1.0 if hi == lo else 65535.0 / (hi - lo)
        o = -32768.0 - s * lo
        s32, o32 = np.float32(s), np.float32(o)
        ints.append(np.clip(np.round(c * float(s32) + float(o32)), -32768, 32767).astype("<i2"))
        slopes.append(float(s32)); offsets.append(float(o32))
    block = np.stack(ints, axis=-1)  # (nt, nz, ny, 3)
    desc = description.encode("ascii")
    with open(path, "wb") as f:
        f.write(struct.pack("<h4i", 7 if periodic else 8, nz, ny, 0, nt))
        f.write(struct.pack("<6f", dz, dy, dt, u_hub, z_hub, z_bottom))
        f.write(struct.pack("<6f", slopes[0], offsets[0], slopes[1], offsets[1], slopes[2],
                            offsets[2]))
        f.write(struct.pack("<i", len(desc)))
        f.write(desc)
        f.write(block.tobytes())


def read_wind_csv(path: str | Path, column: str = "wind_speed",
                  time_column: str = "time") -> tuple[np.ndarray, np.ndarray]:
    """Read a CSV with a header row; returns (t [s], v [m/s]) as float arrays.

    The time column is ``time_column`` (or 't' / the first column if that name is absent); the
    speed column is ``column`` (or the second column if absent and the file has exactly two).
    Times must increase strictly.
    """
    path = Path(path)
    with open(path, newline="") as f:
        rows = list(csv.reader(row for row in f if row.strip() and not row.startswith("#")))
    if len(rows) < 2:
        raise ValueError(f"{path}: need a header row and at least one data row")
    header = [h.strip() for h in rows[0]]
    ti = header.index(time_column) if time_column in header else (
        header.index("t") if "t" in header else 0)
    if column in header:
        vi = header.index(column)
    elif len(header) == 2:
        vi = 1 - ti
    else:
        raise ValueError(f"{path}: no column '{column}' in header {header}")
    try:
        arr = np.array([[float(r[ti]), float(r[vi])] for r in rows[1:]])
    except (ValueError, IndexError) as exc:
        raise ValueError(f"{path}: non-numeric or missing value ({exc})") from None
    t, v = arr[:, 0], arr[:, 1]
    if len(t) > 1 and np.any(np.diff(t) <= 0):
        raise ValueError(f"{path}: time column '{header[ti]}' must increase strictly")
    return t, v
