"""Rotational sampling of a full-field wind box: the wind each blade element sees as it turns.

``FieldSampler(field)(t, y, z)`` interpolates the longitudinal wind u of a
``cosim.models.turbine.turbulence_field.TurbulenceField`` bilinearly in y-z and linearly in time
(Taylor's frozen turbulence: the box passes the rotor plane at the mean speed, so a time sample
is a downwind slice).  A periodic field wraps in time; a non-periodic one holds its first and last
slice.  Points outside the grid take the value at the nearest grid edge (clipped).

``element_positions(azimuth, r, cone, hub_height, n_blades)`` gives the rotor-plane positions of
the blade elements: blade k at azimuth psi + 2 pi k / B (psi = 0: blade 1 up, turning from +z
towards +y as psi grows), y = r cos(cone) sin(psi_k), z = z_hub + r cos(cone) cos(psi_k) [m].
These are the same positions as the hub-point shear of ``cosim.models.turbine.plant``.
"""
from __future__ import annotations

import math

import numpy as np

from .turbulence_field import TurbulenceField


class FieldSampler:
    """u(t, y, z) [m/s] of a field.  Scalars or arrays y, z (same shape); t a scalar [s]."""

    def __init__(self, field: TurbulenceField, component: str = "u"):
        self.field = field
        data = getattr(field, component)
        if data is None:
            raise ValueError(f"the wind field has no {component} component")
        self._u = np.asarray(data, dtype=float)
        self._y0, self._dy = float(field.y[0]), float(field.y[1] - field.y[0])
        self._z0, self._dz = float(field.z[0]), float(field.z[1] - field.z[0])
        if np.ptp(np.diff(field.y)) > 1e-6 * abs(self._dy) or \
                np.ptp(np.diff(field.z)) > 1e-6 * abs(self._dz):
            raise ValueError("the wind field's y and z axes must be uniformly spaced")
        self._ny, self._nz = field.y.size, field.z.size
        self._nt, self._dt = field.t.size, field.dt
        self._periodic = field.periodic

    def _time_weights(self, t: float) -> tuple[int, int, float]:
        s = (float(t) - float(self.field.t[0])) / self._dt
        if self._periodic:
            s %= self._nt
            i = int(math.floor(s))
            return i, (i + 1) % self._nt, s - i
        s = min(max(s, 0.0), self._nt - 1.0)
        i = min(int(math.floor(s)), self._nt - 2)
        return i, i + 1, s - i

    def __call__(self, t: float, y, z) -> np.ndarray:
        """u at time t [s] and points (y, z) [m]; an array of the points' shape."""
        y, z = np.asarray(y, dtype=float), np.asarray(z, dtype=float)
        sy = np.clip((y - self._y0) / self._dy, 0.0, self._ny - 1.0)
        sz = np.clip((z - self._z0) / self._dz, 0.0, self._nz - 1.0)
        iy = np.minimum(sy.astype(int), self._ny - 2)
        iz = np.minimum(sz.astype(int), self._nz - 2)
        fy, fz = sy - iy, sz - iz
        i0, i1, ft = self._time_weights(t)
        out = 0.0
        for it, wt in ((i0, 1.0 - ft), (i1, ft)):
            if wt == 0.0:
                continue
            s = self._u[it]
            out = out + wt * ((1 - fz) * ((1 - fy) * s[iz, iy] + fy * s[iz, iy + 1])
                              + fz * ((1 - fy) * s[iz + 1, iy] + fy * s[iz + 1, iy + 1]))
        return np.asarray(out, dtype=float) * np.ones_like(y)

    def hub(self, t: float, hub_height: float) -> float:
        """u at the hub point (0, hub_height) [m/s]."""
        return float(self(t, 0.0, hub_height))

    def rotor_average(self, t: float, hub_height: float, radius: float, n: int = 24) -> float:
        """Area-weighted mean of u over the rotor disk (n rings x 2n azimuths, midpoint rule)."""
        rr = (np.arange(n) + 0.5) * radius / n
        psi = np.arange(2 * n) * np.pi / n
        R, P = np.meshgrid(rr, psi)
        vals = self(t, R * np.sin(P), hub_height + R * np.cos(P))
        return float(np.sum(vals * R) / np.sum(R))


def element_positions(azimuth: float, r: np.ndarray, cone: float, hub_height: float,
                      n_blades: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """(y, z) [m] of every element of every blade, blades stacked (shape (B * len(r),)):
    blade k at azimuth + 2 pi k / B (module docstring).  r: radii along one blade [m]."""
    r = np.asarray(r, dtype=float)
    psi = azimuth + 2 * np.pi * np.repeat(np.arange(n_blades), r.size) / n_blades
    rp = np.tile(r, n_blades) * math.cos(cone)
    return rp * np.sin(psi), hub_height + rp * np.cos(psi)


class RotorWind:
    """The wind a turbine's blade elements see in a field: ``elements(t, azimuth)`` (N,) [m/s]
    at the BEM's radial stations of every blade (``element_positions``), ``hub(t)`` [m/s],
    ``rotor_effective(t)`` [m/s] (the disk average, ``FieldSampler.rotor_average``).

    p: ``cosim.models.turbine.params.TurbineParams`` (blade radii, precone, hub height, B)."""

    def __init__(self, field: TurbulenceField, p):
        self.sampler = FieldSampler(field)
        self.r = np.asarray(p.blade.r, dtype=float)
        self.cone, self.hub_height, self.n_blades = float(p.precone), float(p.hub_height), \
            int(p.n_blades)
        self.radius = float(p.tip_radius)
        self._disk = None           # rotor_average of every time slice, filled at the first use

    @classmethod
    def from_file(cls, path, p) -> "RotorWind":
        return cls(TurbulenceField.load(path), p)

    def positions(self, azimuth: float) -> tuple[np.ndarray, np.ndarray]:
        return element_positions(azimuth, self.r, self.cone, self.hub_height, self.n_blades)

    def elements(self, t: float, azimuth: float) -> np.ndarray:
        return self.sampler(t, *self.positions(azimuth))

    def hub(self, t: float) -> float:
        return self.sampler.hub(t, self.hub_height)

    def rotor_effective(self, t: float) -> float:
        """The rotor-effective wind at t [s]: ``FieldSampler.rotor_average`` over the disk of
        radius tip_radius at hub_height (the wind source's ``rotor_average`` output).  The
        average of every time slice is taken once; between slices it is linear in t, as the
        sampler is, so the result equals ``sampler.rotor_average(t, ...)``."""
        if self._disk is None:
            smp = self.sampler
            self._disk = np.array([smp.rotor_average(tk, self.hub_height, self.radius)
                                   for tk in smp.field.t])
        i0, i1, ft = self.sampler._time_weights(t)
        return float((1.0 - ft) * self._disk[i0] + ft * self._disk[i1])
