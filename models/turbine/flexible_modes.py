"""Natural frequencies of the exudyn NREL 5-MW (``flexible_tree``) for a parked rotor with a
locked generator, the conditions of Jonkman et al. 2009 (NREL/TP-500-38060) Table 9-1.

exudyn linearises the kinematic tree (``exudyn.solver.ComputeLinearizedSystem``: mass and tangent
stiffness, gravity included, at the undeflected state); the generator and pitch coordinates are
removed (locked) and the symmetric generalized eigenproblem K v = w^2 M v is solved with scipy.
Modes are named by where their strain energy K_ii v_i^2 sits: tower fore-aft / side-side hinges,
the shaft spring, blade flap or edge hinges (the two lowest blade-flap modes are the asymmetric
ones, the third the collective one, as in Table 9-1).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

TABLE_9_1 = Path(__file__).resolve().parent / "data" / "nrel5mw_table9_1.txt"


def published_frequencies(column: int = 1) -> dict:
    """Table 9-1 (Hz) by mode name; column 1: FAST, 2: ADAMS."""
    out = {}
    for line in TABLE_9_1.read_text().splitlines():
        if line.strip() and not line.startswith("#"):
            parts = line.split()
            out[parts[0]] = float(parts[column])
    return out


def _energy_groups(tree, free, v, kdiag):
    e = v ** 2 * kdiag
    e = e / e.sum()
    share = {}
    for name, idx in tree.groups.items():
        kind = name.split("_")[-1] if name.startswith("blade") else name
        kind = {"1": "flap", "2": "edge"}.get(kind, kind)
        share[kind] = share.get(kind, 0.0) + sum(e[free.index(i)] for i in idx if i in free)
    return share


def parked_frequencies(p=None, n_blade=8, n_tower=4, gravity=9.80665, n_modes=14) -> dict:
    """Named natural frequencies (Hz) of the parked, generator-locked turbine, plus 'all'
    (the lowest n_modes frequencies) and 'shares' (energy shares per mode)."""
    import exudyn as exu
    import exudyn.solver as es
    import scipy.linalg as sl

    from .flexible_tree import build_tree
    from .params import nrel5mw

    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    tree = build_tree(mbs, p or nrel5mw(), n_blade=n_blade, n_tower=n_tower, gravity=gravity)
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
    shares = [_energy_groups(tree, free, vecs[:, k], kdiag) for k in range(n_modes)]
    named, flap, edge = {}, [], []
    for k in range(n_modes):
        kind = max(shares[k], key=shares[k].get)
        if kind in ("tower_fa", "tower_ss") and f"{kind}_1" not in named:
            named[f"{kind}_1"] = f[k]
        elif kind == "shaft" and "drivetrain_1" not in named:
            named["drivetrain_1"] = f[k]
        elif kind == "flap":
            flap.append(f[k])
        elif kind == "edge":
            edge.append(f[k])
    for name, val in zip(("flap_asym_yaw_1", "flap_asym_pitch_1", "flap_coll_1"), flap):
        named[name] = val
    for name, val in zip(("edge_asym_pitch_1", "edge_asym_yaw_1"), edge):
        named[name] = val
    named["all"] = f[:n_modes]
    named["shares"] = shares
    return named
