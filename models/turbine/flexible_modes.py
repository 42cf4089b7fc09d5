"""Natural frequencies of the exudyn NREL 5-MW (``flexible_tree``) for a parked rotor with a
locked generator, the conditions of Jonkman et al. 2009 (NREL/TP-500-38060) Table 9-1.

exudyn linearises the kinematic tree (``exudyn.solver.ComputeLinearizedSystem``: mass and tangent
stiffness, gravity included, at the undeflected state); the generator and pitch coordinates are
removed (locked) and the symmetric generalized eigenproblem K v = w^2 M v is solved with scipy.
Each mode is classified by its shape (``mode_shapes``: strain-energy share per body, collective
or asymmetric pitch / yaw from the per-blade phase, order from the curvature's sign changes) and a
Table 9-1 row takes the lowest mode of its shape, whatever its place in the frequency order.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .elastic_data import elastic_properties
from .flexible_tree import PLANT_SEGMENTS, build_tree
from .mode_shapes import assign, describe, mode_shape, shape_key
from .params import nrel5mw

TABLE_9_1 = Path(__file__).resolve().parent / "data" / "nrel5mw_table9_1.txt"
#: the discretisation of ``table_9_1`` and ``benchmarks/exudyn_table9_1.py`` (blade / tower RFEM
#: segments): the plant's own (``flexible_tree.PLANT_SEGMENTS``, ``FlexSettings``' default), so
#: the table is that of the plant users run
TABLE_SEGMENTS = PLANT_SEGMENTS
#: a finer discretisation against which the tests check the plant's (every row within 1.5 %)
CONVERGED_SEGMENTS = (16, 16)


def table_rows() -> list[dict]:
    """Table 9-1 rows in the report's order: key, the report's row name, FAST and ADAMS (Hz)."""
    rows = []
    for line in TABLE_9_1.read_text().splitlines():
        if line.strip() and not line.startswith("#"):
            nums, name = line.split("|")
            key, fast, adams = nums.split()
            rows.append({"key": key, "mode": name.strip(), "fast_hz": float(fast),
                         "adams_hz": float(adams)})
    return rows


def published_frequencies(column: int = 1) -> dict:
    """Table 9-1 (Hz) by mode key; column 1: FAST, 2: ADAMS."""
    col = {1: "fast_hz", 2: "adams_hz"}[column]
    return {r["key"]: r[col] for r in table_rows()}


def parked_modes(p=None, n_blade=PLANT_SEGMENTS[0], n_tower=PLANT_SEGMENTS[1], gravity=9.80665,
                 torsion=False):
    """(frequencies (Hz, ascending), shapes (``mode_shape`` dicts), tree) of the parked,
    generator- and pitch-locked turbine."""
    import exudyn as exu
    import exudyn.solver as es
    import scipy.linalg as sl

    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    tree = build_tree(mbs, p or nrel5mw(), n_blade=n_blade, n_tower=n_tower, gravity=gravity,
                      torsion=torsion)
    mbs.Assemble()
    ss = exu.SimulationSettings()
    ss.solution.file.write = False
    M, K, _ = es.ComputeLinearizedSystem(mbs, ss)
    locked = set(tree.groups["generator"] + tree.groups["pitch"])
    free = [i for i in range(tree.n) if i not in locked]
    M, K = M[np.ix_(free, free)], K[np.ix_(free, free)]
    w2, vecs = sl.eigh(0.5 * (K + K.T), 0.5 * (M + M.T))
    f = np.sqrt(np.abs(w2)) / (2 * np.pi)
    kdiag = np.diag(K)
    return f, [mode_shape(tree, free, vecs[:, k], kdiag) for k in range(f.size)], tree


def parked_frequencies(p=None, n_blade=PLANT_SEGMENTS[0], n_tower=PLANT_SEGMENTS[1],
                       gravity=9.80665, n_modes=14, torsion=False) -> dict:
    """Natural frequencies (Hz) of the parked, generator-locked turbine by Table 9-1 key (the
    lowest mode of that shape; NaN when no mode has it), plus 'all' (the lowest n_modes
    frequencies), 'shares' (their energy shares), 'shapes' (their one-line descriptions) and,
    with ``torsion`` (blade torsion joints), 'torsion_1' / 'torsion_1_share': the lowest mode
    whose strain energy is mostly in the torsion hinges."""
    f, shapes, _ = parked_modes(p, n_blade, n_tower, gravity, torsion)
    keys = list(published_frequencies())
    named = {k: (float(f[i]) if i is not None else float("nan"))
             for k, i in assign(keys, shapes, f).items()}
    if torsion:
        k = next(k for k, sh in enumerate(shapes) if sh["kind"] == "torsion")
        named["torsion_1"] = float(f[k])
        named["torsion_1_share"] = shapes[k]["energy"]["torsion"]
    named["all"] = f[:n_modes]
    named["shares"] = [shapes[k]["energy"] for k in range(n_modes)]
    named["shapes"] = [f"{shape_key(sh)}: {describe(sh)}" for sh in shapes[:n_modes]]
    return named


def table_9_1(n_blade=TABLE_SEGMENTS[0], n_tower=TABLE_SEGMENTS[1], torsion=True) -> list[dict]:
    """Table 9-1 against this model: one dict per row (report order) with mode (the report's
    row name), key, reference_hz (FAST), adams_hz, computed_hz, rel_diff (vs FAST), shape (the
    matched mode's description); with ``torsion`` a last row for the first blade torsion mode
    (reference: the clamped blade, ``torsion_cantilever_frequencies``; not in Table 9-1)."""
    f, shapes, _ = parked_modes(n_blade=n_blade, n_tower=n_tower, torsion=torsion)
    rows = table_rows()
    idx = assign([r["key"] for r in rows], shapes, f)
    out = []
    for r in rows:
        i = idx[r["key"]]
        hz = float(f[i]) if i is not None else float("nan")
        out.append({"mode": r["mode"], "key": r["key"], "reference_hz": r["fast_hz"],
                    "adams_hz": r["adams_hz"], "computed_hz": round(hz, 4),
                    "rel_diff": round(hz / r["fast_hz"] - 1, 4),
                    "shape": describe(shapes[i]) if i is not None else "no mode of this shape"})
    if torsion:
        k = next(k for k, sh in enumerate(shapes) if sh["kind"] == "torsion")
        ref = float(torsion_cantilever_frequencies(400)[0])    # 2000 elements: 0.01 % apart
        out.append({"mode": "1st Blade Torsion (not in Table 9-1)", "key": "torsion_1",
                    "reference_hz": round(ref, 4), "adams_hz": None,
                    "computed_hz": round(float(f[k]), 4),
                    "rel_diff": round(float(f[k]) / ref - 1, 4), "shape": describe(shapes[k]),
                    "reference": "isolated blade clamped at the root, 400 linear elements"})
    return out


def torsion_cantilever_frequencies(n_elements: int = 2000, n_modes: int = 3) -> np.ndarray:
    """Hz: the lowest torsion frequencies of the isolated NREL 5-MW blade clamped at its root, an
    independent reference for the torsion hinges: -(GJ(s) theta')' = w^2 i_p(s) theta on the
    61.5 m span, theta(0) = 0, free tip, linear finite elements (consistent mass) on the deck's
    GJ and polar inertia per length (BeamDyn K66, M66; ``elastic_data``), scipy's eigh."""
    import scipy.linalg as sl

    p, ep = nrel5mw(), elastic_properties()
    length = p.tip_radius - p.hub_radius
    s = np.linspace(0.0, length, n_elements + 1)
    mid = 0.5 * (s[1:] + s[:-1]) / length
    h = np.diff(s)
    gj = np.interp(mid, ep.blade_x, ep.blade_gj)
    ip = np.interp(mid, ep.blade_x, ep.blade_polar)
    n = n_elements + 1
    K, M = np.zeros((n, n)), np.zeros((n, n))
    for e in range(n_elements):
        i = [e, e + 1]
        K[np.ix_(i, i)] += gj[e] / h[e] * np.array([[1, -1], [-1, 1]])
        M[np.ix_(i, i)] += ip[e] * h[e] / 6 * np.array([[2, 1], [1, 2]])
    w2 = sl.eigh(K[1:, 1:], M[1:, 1:], eigvals_only=True, subset_by_index=[0, n_modes - 1])
    return np.sqrt(w2) / (2 * np.pi)
