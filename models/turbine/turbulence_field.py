"""Full-field turbulence box over the rotor: generation (pyconturb) and the ``.npz`` field file.

A field is the wind on a regular y-z grid in the rotor plane (x = 0) sampled in time, with
Taylor's frozen turbulence (the box is convected through the rotor plane at the mean speed, so
time stands for the downwind coordinate).  Coordinates (pyconturb's, right-handed): u downwind,
v lateral (y), w vertical (z above ground); y = 0 on the rotor axis.

Generation (``generate_field``): pyconturb ``gen_turb`` with
- the IEC 61400-1 ed. 3 Kaimal spectrum (annex B: L_u, L_v, L_w = 8.1, 2.7, 0.66 Lambda_1,
  Lambda_1 = 0.7 min(z, 60 m)), pyconturb ``kaimal_spectrum``;
- the IEC exponential coherence of u (ed. 3, eq. B.4: Coh(r, f) = exp(-12 sqrt((f r / V_hub)^2
  + (0.12 r / L_c)^2)), L_c = 8.1 Lambda_1 = 340.2 m at hub heights >= 60 m), pyconturb
  ``coh_model = "iec"``; v and w are uncorrelated between points (pyconturb's IEC model);
- the NTM standard deviations sigma_1 = I_ref (0.75 V_hub + 5.6), sigma_2 = 0.8 sigma_1,
  sigma_3 = 0.5 sigma_1 (IEC 61400-1 ed. 3, 6.3.1.3 and table B.1), the same at every point;
- the power-law mean profile V(z) = V_hub (z / z_hub)^alpha (alpha = 0.2, IEC 6.3.1.2).

File format (``save`` / ``load``, numpy ``.npz``, uncompressed):
    t (nt,) s from 0, uniform;  y (ny,) m, increasing;  z (nz,) m above ground, increasing;
    u, and optionally v, w: (nt, nz, ny) float32, m/s (u with its mean profile, v and w
    fluctuations only);  header: a JSON string with format ("cosim-wind-field"), version (1),
    generator, seed, spectrum, coherence, mean_speed, turbulence_class, sigma (3), alpha,
    hub_height, periodic, components.
"""
from __future__ import annotations

import json
import logging
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .wind import i_ref, ntm_sigma

_log = logging.getLogger(__name__)

FORMAT = "cosim-wind-field"
VERSION = 1
SPECTRUM = "IEC 61400-1 ed. 3 Kaimal (annex B), pyconturb kaimal_spectrum"
COHERENCE = "IEC 61400-1 ed. 3 exponential coherence of u, L_c = 8.1 Lambda_1 (pyconturb 'iec')"


@dataclass
class TurbulenceField:
    """Wind on a y-z grid: u (and v, w) of shape (nt, nz, ny) [m/s] at times t (nt,) [s]."""

    t: np.ndarray
    y: np.ndarray
    z: np.ndarray
    u: np.ndarray
    v: np.ndarray | None = None
    w: np.ndarray | None = None
    header: dict = field(default_factory=dict)

    def __post_init__(self):
        self.t, self.y, self.z = (np.asarray(a, dtype=float) for a in (self.t, self.y, self.z))
        shape = (self.t.size, self.z.size, self.y.size)
        for name in ("u", "v", "w"):
            arr = getattr(self, name)
            if arr is None:
                continue
            arr = np.asarray(arr)
            if arr.shape != shape:
                raise ValueError(f"wind field: {name} has shape {arr.shape}, expected (nt, nz, ny)"
                                 f" = {shape}")
            setattr(self, name, arr)
        if self.t.size < 2 or np.any(np.diff(self.t) <= 0) or np.ptp(np.diff(self.t)) > 1e-9:
            raise ValueError("wind field: t must hold >= 2 uniformly increasing times")
        for name in ("y", "z"):
            axis = getattr(self, name)
            if axis.size < 2 or np.any(np.diff(axis) <= 0):
                raise ValueError(f"wind field: {name} must hold >= 2 increasing positions")

    @property
    def dt(self) -> float:
        return float(self.t[1] - self.t[0])

    @property
    def periodic(self) -> bool:
        return bool(self.header.get("periodic", True))

    def save(self, path: str | Path) -> Path:
        """Write the ``.npz`` field file (format above); returns the path."""
        path = Path(path)
        arrays = {"t": self.t, "y": self.y, "z": self.z,
                  "header": np.array(json.dumps(self.header, sort_keys=True))}
        for name in ("u", "v", "w"):
            if getattr(self, name) is not None:
                arrays[name] = np.asarray(getattr(self, name), dtype=np.float32)
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(path, "wb") as f:      # np.savez adds '.npz' to a str path without it
            np.savez(f, **arrays)
        return path

    @classmethod
    def load(cls, path: str | Path) -> "TurbulenceField":
        """Read a field file written by ``save``; a clear ValueError for anything else."""
        path = Path(path)
        if not path.is_file():
            raise ValueError(f"wind field file '{path}' not found")
        try:
            with np.load(path, allow_pickle=False) as data:
                header = json.loads(str(data["header"]))
                arrays = {k: np.array(data[k]) for k in ("t", "y", "z", "u")}
                extra = {k: np.array(data[k]) for k in ("v", "w") if k in data.files}
        except (OSError, KeyError, ValueError) as exc:
            raise ValueError(f"{path}: not a wind field file ({exc})") from None
        if header.get("format") != FORMAT:
            raise ValueError(f"{path}: header format is {header.get('format')!r}, "
                             f"expected {FORMAT!r}")
        return cls(header=header, **arrays, **extra)


def field_header(**entries) -> dict:
    """The header of a field file: format, version and the given entries."""
    return {"format": FORMAT, "version": VERSION, **entries}


def rotor_axes(half_width: float, n: int, hub_height: float) -> tuple[np.ndarray, np.ndarray]:
    """y and z axes (n points each, n odd so the hub is a grid point) spanning
    [-half_width, half_width] around the hub [m]."""
    if n < 3 or n % 2 == 0:
        raise ValueError(f"field grid needs an odd number >= 3 of points per axis, got {n}")
    if half_width >= hub_height:
        raise ValueError(f"field half width {half_width} m reaches the ground (hub {hub_height} m)")
    y = np.linspace(-half_width, half_width, n)
    return y, hub_height + y


def generate_field(mean_speed: float, turbulence_class: str = "A", *, seed: int = 0,
                   duration: float = 120.0, dt: float = 0.05, hub_height: float = 90.0,
                   half_width: float = 65.0, n_points: int = 13, alpha: float = 0.2,
                   components: str = "u") -> TurbulenceField:
    """IEC NTM turbulence box (module docstring) on an n_points x n_points grid.

    mean_speed: hub-height mean V_hub [m/s]; turbulence_class: 'A+', 'A', 'B', 'C'; seed: int
    (same seed, same field); duration [s], dt [s]: nt = round(duration / dt) samples (the field
    is periodic with period nt dt); half_width [m]: the grid spans the hub +- half_width (the
    NREL 5-MW rotor radius is 63 m); components: 'u' or 'uvw'.
    """
    from pyconturb import gen_turb  # pyconturb pulls in pandas: import when used
    from pyconturb._utils import gen_spat_grid

    if mean_speed <= 0:
        raise ValueError(f"mean_speed must be > 0 m/s, got {mean_speed}")
    if dt <= 0 or duration <= dt:
        raise ValueError(f"need duration > dt > 0, got duration={duration}, dt={dt}")
    if components not in ("u", "uvw"):
        raise ValueError(f"components must be 'u' or 'uvw', got {components!r}")
    i_ref(turbulence_class)
    sigma1 = ntm_sigma(mean_speed, turbulence_class)
    sigma = np.array([1.0, 0.8, 0.5]) * sigma1
    y, z = rotor_axes(half_width, n_points, hub_height)
    comps = [0] if components == "u" else [0, 1, 2]
    spat_df = gen_spat_grid(y, z, comps=comps)

    def sig_func(spat, **_kw):  # NTM at every point (pyconturb's iec_sig, extended to A+)
        return sigma[spat.loc["k"].values.astype(int)]

    nt = int(round(duration / dt))
    with warnings.catch_warnings():  # pyconturb 2.7.4 uses pandas inplace= (deprecated)
        warnings.simplefilter("ignore", category=Warning)
        turb = gen_turb(spat_df, T=nt * dt, nt=nt, u_ref=float(mean_speed),
                        z_ref=float(hub_height), alpha=float(alpha), sig_func=sig_func,
                        seed=int(seed), nf_chunk=min(64, nt // 2))
    # gen_spat_grid orders points y-major (column p = iy * nz + iz), components fastest
    vals = np.asarray(turb.values, dtype=float).reshape(nt, y.size, z.size, len(comps))
    boxes = np.transpose(vals, (0, 2, 1, 3))  # (nt, nz, ny, comp)
    header = field_header(generator="pyconturb " + _pyconturb_version(), seed=int(seed),
                          spectrum=SPECTRUM, coherence=COHERENCE, mean_speed=float(mean_speed),
                          turbulence_class=str(turbulence_class).upper(),
                          sigma=[float(s) for s in sigma[:len(comps)]], alpha=float(alpha),
                          hub_height=float(hub_height), periodic=True, components=components)
    out = TurbulenceField(t=np.arange(nt) * dt, y=y, z=z, u=boxes[..., 0].astype(np.float32),
                          header=header)
    if components == "uvw":
        out.v, out.w = boxes[..., 1].astype(np.float32), boxes[..., 2].astype(np.float32)
    return out


def _pyconturb_version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("pyconturb")
    except PackageNotFoundError:
        return "unknown"


def field_from_function(fn, t, y, z, header: dict | None = None) -> TurbulenceField:
    """An analytic field: u = fn(t, Y, Z) on the grid (t (nt,), y (ny,), z (nz,)); fn gets
    broadcast arrays of shape (nt, nz, ny).  For tests and deterministic studies."""
    tt, zz, yy = np.meshgrid(np.asarray(t, float), np.asarray(z, float), np.asarray(y, float),
                             indexing="ij")
    u = np.broadcast_to(np.asarray(fn(tt, yy, zz), dtype=float), tt.shape)
    return TurbulenceField(t=t, y=y, z=z, u=np.array(u),
                           header=header or field_header(generator="analytic", periodic=False))
