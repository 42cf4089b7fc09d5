"""Time-domain pluck test of the exudyn NREL 5-MW (``flexible_tree``): natural frequencies read
from the free response, for a parked rotor with a locked generator (the conditions of Jonkman
et al. 2009, NREL/TP-500-38060, Table 9-1), independently of the eigen-analysis in
``flexible_modes``.

Procedure (``pluck_frequencies``): the kinematic tree is built with gravity on and no
aerodynamics; the generator and the three pitch joints are locked by stiff joint springs
(``LOCK_FREQ`` Hz against the rotor's inertia / the blade's inertia about its root); exudyn's static solver finds the
equilibrium under gravity; one pluck (``PLUCKS``) then offsets a group of hinges from it in the
shape of a tip-load deflection (hinge angle proportional to (L - s_i) / k_i, scaled so that the
tip moves by the given amplitude; the drive train: a shaft twist) and releases it at rest;
exudyn's generalized-alpha solver integrates ``duration`` s and the signal of that pluck (a
linear combination of hinge angles: tower-top or blade-tip displacement, or the shaft twist) is
recorded every step.  The frequency is the peak of its Hann-windowed, zero-padded FFT inside the
pluck's search band, refined by a least-squares fit of one damped sinusoid to the signal
band-passed around that peak (scipy).

Mode separation by symmetry: blade 1 flapped forward and blade 2 back (blade 3 at rest) has no
collective part, so its response is the asymmetric flap pair (0.6664 / 0.6675 Hz in Table 9-1,
0.2 % apart: one peak); all three flapped together give the collective flap mode; the edgewise
pluck (blade 1 forward, blade 2 back) gives the asymmetric edge pair (1.0793 / 1.0898 Hz, 1 %
apart: one peak).  The collective edge motion is the drive-train torsion mode.

Blade torsion (``torsion_pluck_frequency``, the tree with torsion hinges): blade 1 twisted in the
shape of a tip torque (hinge angle proportional to 1 / k_t,i) by 0.02 rad at the tip and released;
the signal is its tip twist (the sum of its torsion-hinge angles), 0.002 s steps for 6 s.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .flexible_modes import published_frequencies
from .flexible_tree import PLANT_SEGMENTS, build_tree
from .params import nrel5mw

#: Hz, lock stiffness of the generator and pitch joints (well above every mode examined)
LOCK_FREQ = 20.0


@dataclass(frozen=True)
class Pluck:
    """One pluck: the coordinate groups offset (group -> sign), the tip amplitude (m; rad for the
    shaft), the signal's groups (group -> weight sign), the search band (Hz) and the Table 9-1
    modes it is compared with (the nearest of them)."""

    offset: dict
    amplitude: float
    signal: dict
    band: tuple
    modes: tuple


PLUCKS = {
    "tower_fa": Pluck({"tower_fa": 1}, 0.3, {"tower_fa": 1}, (0.2, 0.45), ("tower_fa_1",)),
    "tower_ss": Pluck({"tower_ss": 1}, 0.3, {"tower_ss": 1}, (0.2, 0.45), ("tower_ss_1",)),
    "drivetrain": Pluck({"shaft": 1}, 2e-3, {"shaft": 1}, (0.45, 0.85), ("drivetrain_1",)),
    "flap_asym": Pluck({"blade1_1": 1, "blade2_1": -1}, 1.0, {"blade1_1": 1, "blade2_1": -1},
                       (0.55, 0.8), ("flap_asym_yaw_1", "flap_asym_pitch_1")),
    "flap_coll": Pluck({"blade1_1": 1, "blade2_1": 1, "blade3_1": 1}, 1.0,
                       {"blade1_1": 1, "blade2_1": 1, "blade3_1": 1}, (0.55, 0.85),
                       ("flap_coll_1",)),
    "edge_asym": Pluck({"blade1_2": 1, "blade2_2": -1}, 0.3, {"blade1_2": 1, "blade2_2": -1},
                       (0.9, 1.3), ("edge_asym_pitch_1", "edge_asym_yaw_1")),
}
#: blade 1 torsion (needs the torsion hinges; not a Table 9-1 mode): tip twist 0.02 rad
TORSION_PLUCK = Pluck({"blade1_3": 1}, 0.02, {"blade1_3": 1}, (3.0, 9.0), ("torsion_1",))


def _shape(tree, group):
    """(coordinate indices, tip displacement per unit angle weights (L - s_i), tip-load
    deflection shape (L - s_i) / k_i) of a hinge group; the shaft: ([i], [1], [1])."""
    idx = list(tree.groups[group])
    if group == "shaft":
        return idx, np.ones(1), np.ones(1)
    k = np.array(tree.spec.kp)[idx]
    if group.endswith("_3"):                 # torsion: tip twist = sum, tip-torque shape 1 / k
        return idx, np.ones(len(idx)), 1.0 / k
    disc = tree.tower_disc if group.startswith("tower") else tree.blade_disc
    length = disc.hinge_s[-1] + (disc.hinge_s[-1] - disc.hinge_s[-2]) / 2   # about the tip
    lever = length - disc.hinge_s
    return idx, lever, lever / k


def _system(p, n_blade, n_tower, gravity, step, duration, torsion=False):
    """exudyn system with locked generator and pitch, its tree and a coordinate sensor."""
    import exudyn as exu
    from exudyn.itemInterface import SensorNode

    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    tree = build_tree(mbs, p, n_blade=n_blade, n_tower=n_tower, gravity=gravity, torsion=torsion)
    kp, kd = np.array(tree.spec.kp, float), np.array(tree.spec.kd, float)
    w = 2 * np.pi * LOCK_FREQ
    d = tree.blade_disc     # the blade's inertia about its root (flap axis): a stiff pitch lock
    j_blade = float(np.sum(d.piece_mass * d.piece_com ** 2 + d.piece_iperp))
    for i, inertia in [(tree.groups["generator"][0], p.drivetrain_inertia)] + \
            [(i, j_blade) for i in tree.groups["pitch"]]:
        kp[i], kd[i] = inertia * w ** 2, 2 * inertia * w
    mbs.SetObjectParameter(tree.object, "jointPControlVector", kp.tolist())
    mbs.SetObjectParameter(tree.object, "jointDControlVector", kd.tolist())
    sensor = mbs.AddSensor(SensorNode(nodeNumber=tree.node, storeInternal=True,
                                      outputVariableType=exu.OutputVariableType.Coordinates))
    mbs.Assemble()
    ss = exu.SimulationSettings()
    ss.solution.file.write = False
    ss.solution.sensors.writePeriod = step
    ss.timeIntegration.numberOfSteps = int(round(duration / step))
    ss.timeIntegration.endTime = duration
    ss.timeIntegration.verboseMode = 0
    ss.timeIntegration.newton.useModifiedNewton = True
    ss.timeIntegration.generalizedAlpha.spectralRadius = 0.9
    ss.staticSolver.verboseMode = 0
    return mbs, tree, sensor, ss


def pluck_response(name: str, p=None, duration: float = 40.0, step: float = 0.01,
                   n_blade=PLANT_SEGMENTS[0], n_tower=PLANT_SEGMENTS[1], gravity=9.80665):
    """(t (n,), signal (n,)) of pluck ``name`` (``PLUCKS``, or "torsion": ``TORSION_PLUCK`` on
    the tree with torsion hinges): tip displacement in m (shaft, torsion: rad) relative to the
    gravity equilibrium."""
    pl = TORSION_PLUCK if name == "torsion" else PLUCKS[name]
    p = p or nrel5mw()
    mbs, tree, sensor, ss = _system(p, n_blade, n_tower, gravity, step, duration,
                                    torsion=name == "torsion")
    mbs.SolveStatic(ss)
    q0 = np.array(mbs.systemData.GetODE2Coordinates())
    q = q0.copy()
    for group, sign in pl.offset.items():
        idx, lever, shape = _shape(tree, group)
        q[idx] += sign * pl.amplitude * shape / float(np.dot(lever, shape))
    mbs.SetNodeParameter(tree.node, "initialCoordinates", q.tolist())
    mbs.SetNodeParameter(tree.node, "initialCoordinates_t", [0.0] * q.size)
    mbs.Assemble()
    mbs.SolveDynamic(ss)
    data = np.array(mbs.GetSensorStoredData(sensor))
    t, coords = data[:, 0], data[:, 1:] - q0
    y = np.zeros(t.size)
    for group, sign in pl.signal.items():
        idx, lever, _ = _shape(tree, group)
        y += sign * coords[:, idx] @ lever
    return t, y


def peak_frequency(t, y, band) -> float:
    """Hz: FFT peak of y(t) in ``band`` (Hann window, 32x zero padding), refined by a damped-
    sinusoid least-squares fit to y band-passed (4th-order Butterworth, +-20 %) around it."""
    from scipy.optimize import curve_fit
    from scipy.signal import butter, sosfiltfilt

    dt = float(np.mean(np.diff(t)))
    y = y - np.mean(y)
    n = 32 * y.size
    spec = np.abs(np.fft.rfft(y * np.hanning(y.size), n))
    f = np.fft.rfftfreq(n, dt)
    inside = (f >= band[0]) & (f <= band[1])
    f0 = float(f[inside][np.argmax(spec[inside])])
    sos = butter(4, [0.8 * f0, 1.2 * f0], btype="band", fs=1.0 / dt, output="sos")
    yb = sosfiltfilt(sos, y)
    keep = (t > t[0] + 0.1 * (t[-1] - t[0])) & (t < t[-1] - 0.1 * (t[-1] - t[0]))  # filter edges
    tb, yb = t[keep] - t[keep][0], yb[keep]

    def model(tt, a, zeta, fr, phi):
        w = 2 * np.pi * fr
        return a * np.exp(-zeta * w * tt) * np.cos(w * np.sqrt(max(1 - zeta ** 2, 1e-6)) * tt + phi)

    try:
        popt, _ = curve_fit(model, tb, yb, p0=(np.max(np.abs(yb)), 0.01, f0, 0.0), maxfev=5000)
        fr = float(popt[2])
        return fr if band[0] <= fr <= band[1] else f0
    except RuntimeError:
        return f0


def pluck_frequencies(names=None, duration: float = 40.0, step: float = 0.01, p=None) -> dict:
    """name -> {'hz': measured frequency, 'mode': nearest Table 9-1 mode, 'table_9_1': its value,
    'rel_diff': hz / table - 1} for the plucks ``names`` (default all of ``PLUCKS``)."""
    ref = published_frequencies()
    out = {}
    for name in names or PLUCKS:
        t, y = pluck_response(name, p=p, duration=duration, step=step)
        hz = peak_frequency(t, y, PLUCKS[name].band)
        mode = min(PLUCKS[name].modes, key=lambda m: abs(ref[m] - hz))
        out[name] = {"hz": hz, "mode": mode, "table_9_1": ref[mode],
                     "rel_diff": hz / ref[mode] - 1.0}
    return out


def torsion_pluck_frequency(duration: float = 6.0, step: float = 0.002, p=None) -> float:
    """Hz: blade 1's first torsion frequency from the free response after ``TORSION_PLUCK``."""
    t, y = pluck_response("torsion", p=p, duration=duration, step=step)
    return peak_frequency(t, y, TORSION_PLUCK.band)
