"""Shape of a natural mode of the exudyn NREL 5-MW tree (``flexible_tree``), from its mode vector.

A mode vector v (free coordinates of the parked, generator-locked tree) is described by
- ``energy``: strain-energy share k_ii v_i^2 / sum per body: tower_fa, tower_ss, shaft
  (drivetrain torsion), flap, edge, torsion (all three blades together);
- ``body`` / ``direction``: the body with the largest share (tower fa / ss, drivetrain, blade
  flap / edge / torsion);
- ``symmetry`` (blade modes): the per-blade vectors u_b (that direction's hinge angles of blade
  b, weighted by sqrt(k_ii) so that |u_b|^2 is the blade's strain energy) split into the collective
  part (the blade mean, all blades in phase) and the asymmetric rest; the asymmetric part is cast
  in multi-blade coordinates with blade b at azimuth psi_b = 2 pi b / 3 (blade 1 up):
  cosine component sum_b u_b cos psi_b ("pitch": a tilting moment on the hub for flap) and sine
  component sum_b u_b sin psi_b ("yaw"), the names of Jonkman et al. 2009 Table 9-1;
- ``order``: 1 + the number of sign changes of the curvature (the hinge angles) of the body's
  dominant beam (the blade with the largest |u_b|, or the tower), angles below 5 % of the
  largest ignored: the n-th bending (or torsion) mode of a cantilever has n - 1 of them.
"""
from __future__ import annotations

import numpy as np

B = 3
BODY_KINDS = ("tower_fa", "tower_ss", "shaft", "flap", "edge", "torsion")


def _kind(group: str) -> str | None:
    if group.startswith("blade"):
        return {"1": "flap", "2": "edge", "3": "torsion"}[group.split("_")[-1]]
    return group if group in BODY_KINDS else None


def energy_shares(tree, free, v, kdiag) -> dict:
    """Strain-energy share of each body kind (``BODY_KINDS``) in mode vector v (free coords)."""
    pos = {i: k for k, i in enumerate(free)}
    e = v ** 2 * kdiag
    total = float(e.sum()) or 1.0
    share = dict.fromkeys(BODY_KINDS, 0.0)
    for name, idx in tree.groups.items():
        kind = _kind(name)
        if kind is not None:
            share[kind] += float(sum(e[pos[i]] for i in idx if i in pos)) / total
    return share


def node_count(w, floor: float = 0.05) -> int:
    """Sign changes along w, values below ``floor`` x max |w| ignored."""
    big = w[np.abs(w) >= floor * np.max(np.abs(w))] if np.any(w) else w
    return int(np.count_nonzero(np.diff(np.sign(big)) != 0))


def _blade_vectors(tree, free, v, kdiag, axis: str):
    pos = {i: k for k, i in enumerate(free)}
    idx = [[pos[i] for i in tree.groups[f"blade{b + 1}_{axis}"]] for b in range(B)]
    return np.array([v[j] * np.sqrt(np.abs(kdiag[j])) for j in idx]), \
        np.array([v[j] for j in idx])


def symmetry(u) -> tuple[str, dict]:
    """'collective', 'asymmetric_pitch' or 'asymmetric_yaw' from per-blade vectors u (3, n)."""
    total = float(np.sum(u ** 2)) or 1.0
    coll = B * float(np.sum(u.mean(axis=0) ** 2)) / total
    psi = 2 * np.pi * np.arange(B) / B
    cos_c, sin_c = np.cos(psi) @ u, np.sin(psi) @ u
    pc, ps = float(np.sum(cos_c ** 2)), float(np.sum(sin_c ** 2))
    pitch = pc / (pc + ps) if pc + ps > 0 else 0.0
    info = {"collective_share": coll, "pitch_share": pitch}
    if coll >= 0.5:
        return "collective", info
    return ("asymmetric_pitch" if pitch >= 0.5 else "asymmetric_yaw"), info


def mode_shape(tree, free, v, kdiag) -> dict:
    """Shape of mode vector v (free coordinates ``free``, stiffness diagonal ``kdiag``): energy,
    kind, symmetry, order (see module docstring)."""
    e = energy_shares(tree, free, v, kdiag)
    kind = max(e, key=e.get)
    out = {"energy": e, "kind": kind}
    if kind in ("flap", "edge", "torsion"):
        axis = {"flap": "1", "edge": "2", "torsion": "3"}[kind]
        u, raw = _blade_vectors(tree, free, v, kdiag, axis)
        out["symmetry"], info = symmetry(u)
        out.update(info)
        out["order"] = 1 + node_count(raw[int(np.argmax(np.sum(u ** 2, axis=1)))])
    elif kind in ("tower_fa", "tower_ss"):
        pos = {i: k for k, i in enumerate(free)}
        ang = v[[pos[i] for i in tree.groups[kind]]]
        out["order"] = 1 + node_count(ang)
    else:
        out["order"] = 1
    return out


def shape_key(shape: dict) -> str:
    """Table 9-1 key of a shape: tower_fa_2, drivetrain_1, flap_asym_yaw_1, edge_coll_1, ..."""
    kind, n = shape["kind"], shape["order"]
    if kind == "shaft":
        return f"drivetrain_{n}"
    if kind.startswith("tower"):
        return f"{kind}_{n}"
    sym = {"collective": "coll", "asymmetric_pitch": "asym_pitch",
           "asymmetric_yaw": "asym_yaw"}[shape["symmetry"]]
    return f"{kind}_{sym}_{n}"


def describe(shape: dict) -> str:
    """One line: 'blade flap, asymmetric yaw, order 2 (energy flap 0.97, tower_fa 0.02)'."""
    kind = shape["kind"]
    body = {"shaft": "drivetrain torsion", "tower_fa": "tower fore-aft",
            "tower_ss": "tower side-side"}.get(kind, f"blade {kind}")
    sym = f", {shape['symmetry'].replace('_', ' ')}" if "symmetry" in shape else ""
    big = sorted(((v, k) for k, v in shape["energy"].items() if v >= 0.01), reverse=True)
    return (f"{body}{sym}, order {shape['order']} (energy "
            + ", ".join(f"{k} {v:.2f}" for v, k in big) + ")")


def assign(keys, shapes, freqs) -> dict:
    """Table row key -> index of the lowest-frequency mode whose ``shape_key`` is that key
    (None when no mode has that shape)."""
    found = {}
    for k, sh in enumerate(shapes):
        found.setdefault(shape_key(sh), k)
    return {key: found.get(key) for key in keys}
