"""Distributed elastic properties of the NREL 5-MW blade and tower and its lumped masses, for the
flexible multibody plant (``cosim.models.turbine.exudyn_nrel5mw``).

``elastic_properties()`` reads ``data/nrel5mw_elastic_blade.txt`` and ``data/nrel5mw_elastic_tower.txt``
(written once by ``extract_elastic(deck_dir, out_dir)`` from the OpenFAST deck in the rosco wheel,
``cosim.models.turbine.deck.find_deck()``; NREL, Apache-2.0) and returns an ``ElasticProps``.

Blade columns: span fraction from the root (-), structural twist (rad), mass per length (kg/m,
ElastoDyn BMassDen x AdjBlMs = 1.04536), flapwise and edgewise stiffness (N m^2, ElastoDyn
FlpStff, EdgStff), torsional stiffness GJ (N m^2, BeamDyn K66) and polar mass moment of inertia
per length (kg m, BeamDyn M66 = M44 + M55; the BeamDyn file's M11 is ElastoDyn's BMassDen
without AdjBlMs, so these inertias are not scaled by 1.04536 either), and the section's mass
moments of inertia per length about its edgewise-bending and flapwise-bending axes (kg m, BeamDyn
M44, M55: the chordwise spread of the mass, up to 33 times the flapwise one).  Tower columns:
height fraction (-), mass per length (kg/m),
fore-aft and side-side stiffness (N m^2) from the ElastoDyn tower file.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

DATA_DIR = Path(__file__).resolve().parent / "data"
DEG = np.pi / 180.0
LICENCE = ("# Licence: NREL, Apache-2.0 (data from the NREL 5-MW OpenFAST deck shipped in the rosco "
           "2.10.6 wheel, Examples/Test_Cases/NREL-5MW/)\n")
ADJ_BL_MS = 1.04536     # AdjBlMs, NRELOffshrBsline5MW_Blade.dat


@dataclass(frozen=True)
class ElasticProps:
    """Distributed properties (arrays along the span / height) and lumped masses, SI units."""

    blade_x: np.ndarray          # span fraction (nb,)
    blade_twist: np.ndarray      # rad, structural twist (same sense as the aerodynamic twist)
    blade_mass: np.ndarray       # kg/m
    blade_ei_flap: np.ndarray    # N m^2
    blade_ei_edge: np.ndarray    # N m^2
    blade_gj: np.ndarray         # N m^2
    blade_polar: np.ndarray      # kg m (polar mass moment of inertia per length)
    blade_i_edge: np.ndarray     # kg m, M44: about the axis of edgewise bending (chordwise spread)
    blade_i_flap: np.ndarray     # kg m, M55: about the axis of flapwise bending
    tower_x: np.ndarray          # height fraction (nt,)
    tower_mass: np.ndarray       # kg/m
    tower_ei_fa: np.ndarray      # N m^2
    tower_ei_ss: np.ndarray      # N m^2
    # lumped masses (NRELOffshrBsline5MW_Onshore_ElastoDyn.dat; Jonkman 2009 Table 1-1)
    hub_mass: float = 56_780.0           # HubMass, kg
    hub_inertia: float = 115_926.0       # HubIner, kg m^2 about the shaft
    nacelle_mass: float = 240_000.0      # NacMass, kg
    nacelle_yaw_inertia: float = 2.60789e6   # NacYIner, kg m^2
    #: nacelle roll (about x) and tilt (about y) inertia about its COM, kg m^2: the deck and
    #: Jonkman 2009 Table 4-1 give only the yaw inertia (FAST's nacelle is a point mass with a
    #: yaw inertia), so zero as in the models behind Table 9-1
    nacelle_roll_inertia: float = 0.0
    nacelle_tilt_inertia: float = 0.0
    nacelle_cm: tuple = (1.9, 0.0, 1.75)     # NacCMxn/yn/zn from the tower top, m (x downwind)
    twr2shft: float = 1.96256            # Twr2Shft, m
    blade_damping: float = 0.00477465    # BldFlDmp = BldEdDmp, fraction of critical
    tower_damping: float = 0.01          # TwrFADmp = TwrSSDmp, fraction of critical


def _rows(lines, start, n, cols):
    return np.array([[float(v) for v in ln.split()[:cols]] for ln in lines[start:start + n]])


def extract_elastic(deck_dir: Path, out_dir: Path) -> None:
    """Write the two data files from the ElastoDyn blade/tower and BeamDyn blade files."""
    deck_dir, out_dir = Path(deck_dir), Path(out_dir)
    txt = (deck_dir / "NRELOffshrBsline5MW_Blade.dat").read_text().splitlines()
    k = next(i for i, ln in enumerate(txt) if "DISTRIBUTED BLADE PROPERTIES" in ln)
    ed = _rows(txt, k + 3, 49, 5)
    bd = (deck_dir / "NRELOffshrBsline5MW_BeamDyn_Blade.dat").read_text().splitlines()
    k = next(i for i, ln in enumerate(bd) if "Distributed Properties" in ln) + 1
    gj, polar, i_edge, i_flap = [], [], [], []
    for _ in range(49):
        while not bd[k].strip():
            k += 1
        stiff = _rows(bd, k + 1, 6, 6)
        mass = _rows(bd, k + 8, 6, 6)
        gj.append(stiff[5, 5])
        polar.append(mass[5, 5])
        i_edge.append(mass[3, 3])
        i_flap.append(mass[4, 4])
        k += 14
    with open(out_dir / "nrel5mw_elastic_blade.txt", "w") as f:
        f.write("# NREL 5-MW blade distributed structural properties (49 stations)\n")
        f.write("# Source: NRELOffshrBsline5MW_Blade.dat (ElastoDyn: BlFract, StrcTwst, BMassDen x "
                "AdjBlMs 1.04536, FlpStff, EdgStff)\n#   and NRELOffshrBsline5MW_BeamDyn_Blade.dat "
                "(K66 = GJ, M66 = polar inertia per length,\n#   M44 / M55 = section inertia per "
                "length about the edgewise / flapwise bending axis)\n" + LICENCE)
        f.write("# span_fraction  struct_twist_deg  mass_kg_per_m  ei_flap_Nm2  ei_edge_Nm2  "
                "gj_Nm2  polar_inertia_kgm  i_edge_kgm  i_flap_kgm\n")
        for row, g, p, ie, i_f in zip(ed, gj, polar, i_edge, i_flap):
            f.write(f"{row[0]:.5f} {row[1]:.4f} {row[2] * ADJ_BL_MS:.4f} {row[3]:.6e} "
                    f"{row[4]:.6e} {g:.6e} {p:.4f} {ie:.4f} {i_f:.4f}\n")
    tw = (deck_dir / "NRELOffshrBsline5MW_Onshore_ElastoDyn_Tower.dat").read_text().splitlines()
    k = next(i for i, ln in enumerate(tw) if "DISTRIBUTED TOWER PROPERTIES" in ln)
    n = int(next(ln.split()[0] for ln in tw if "NTwInpSt" in ln))
    rows = _rows(tw, k + 3, n, 4)
    with open(out_dir / "nrel5mw_elastic_tower.txt", "w") as f:
        f.write("# NREL 5-MW tower distributed properties (height fraction of 87.6 m)\n")
        f.write("# Source: NRELOffshrBsline5MW_Onshore_ElastoDyn_Tower.dat (AdjTwMa = AdjFASt = "
                "AdjSSSt = 1)\n" + LICENCE)
        f.write("# height_fraction  mass_kg_per_m  ei_fore_aft_Nm2  ei_side_side_Nm2\n")
        for row in rows:
            f.write(f"{row[0]:.4f} {row[1]:.4f} {row[2]:.6e} {row[3]:.6e}\n")


@lru_cache(maxsize=None)
def elastic_properties() -> ElasticProps:
    """The NREL 5-MW distributed properties from the bundled data files."""
    b = np.loadtxt(DATA_DIR / "nrel5mw_elastic_blade.txt", comments="#", ndmin=2)
    t = np.loadtxt(DATA_DIR / "nrel5mw_elastic_tower.txt", comments="#", ndmin=2)
    return ElasticProps(blade_x=b[:, 0], blade_twist=b[:, 1] * DEG, blade_mass=b[:, 2],
                        blade_ei_flap=b[:, 3], blade_ei_edge=b[:, 4], blade_gj=b[:, 5],
                        blade_polar=b[:, 6], blade_i_edge=b[:, 7], blade_i_flap=b[:, 8], tower_x=t[:, 0], tower_mass=t[:, 1],
                        tower_ei_fa=t[:, 2], tower_ei_ss=t[:, 3])
