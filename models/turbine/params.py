"""Parameter sets of the bundled turbines: NREL 5-MW (reference) and WindPACT 1.5 MW (derived).

``turbine_params(name) -> TurbineParams`` with every number in SI units and its source beside it.
Blade aerodynamic elements, airfoil polars and blade structural properties come from the data files
in ``models/turbine/data`` (NREL 5-MW OpenFAST deck, NREL, Apache-2.0).  The WindPACT 1.5 MW rotor
is *derived*: no public WindPACT blade/polar data is available here (neither rosco nor WISDEM data on
disk), so its blade is the 5-MW blade scaled geometrically to tip/hub radius 35 / 1.75 m (span, chord
x 33.25/61.5; twist and airfoils unchanged; mass density x s^2 and flap stiffness x s^4, s the span
ratio, so the flap frequency scales as 1/s).  Its Cp/Ct table is therefore the 5-MW one to within
Reynolds-number effects, which are not modelled.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

DATA_DIR = Path(__file__).resolve().parent / "data"
RPM = 2.0 * np.pi / 60.0
DEG = np.pi / 180.0


@dataclass(frozen=True)
class Blade:
    """Aerodynamic elements of one blade (arrays of shape (ne,)) plus structure and polars."""

    r: np.ndarray            # element centre radius from the rotor apex, m
    dr: np.ndarray           # element width, m
    chord: np.ndarray        # m
    twist: np.ndarray        # rad (aerodynamic twist)
    airfoil: np.ndarray      # int, index into polars
    polars: tuple            # per airfoil: (alpha rad (n,), cl (n,), cd (n,))
    airfoil_names: tuple
    struct_x: np.ndarray     # structural stations, span fraction from root (m,)
    struct_mass: np.ndarray  # kg/m
    struct_ei_flap: np.ndarray  # N m^2
    flap_shape: tuple        # coefficients of x^2..x^6 of the first flap mode (tip-normalised)
    flap_damping: float      # fraction of critical


@dataclass(frozen=True)
class TurbineParams:
    name: str
    n_blades: int
    tip_radius: float        # m
    hub_radius: float        # m
    hub_height: float        # m
    precone: float           # rad (negative: upwind)
    shaft_tilt: float        # rad
    overhang: float          # m, yaw axis to rotor apex (positive upwind here)
    tower_top_diameter: float
    tower_base_diameter: float
    tower_height: float      # m
    gear_ratio: float
    gen_efficiency: float
    rotor_inertia: float     # kg m^2 (blades + hub about the shaft)
    gen_inertia: float       # kg m^2 (HSS)
    shaft_stiffness: float   # N m/rad (LSS)
    shaft_damping: float     # N m s/rad (LSS)
    tower_stiffness: float   # N/m, tower-top fore-aft
    tower_freq: float        # Hz, first fore-aft tower mode (coupled with the blades' flap modes)
    tower_damping: float     # fraction of critical
    pitch_min: float         # rad
    pitch_max: float         # rad
    pitch_rate_max: float    # rad/s
    pitch_wn: float          # rad/s, 2nd-order pitch actuator natural frequency
    pitch_zeta: float
    gen_torque_tau: float    # s, generator-torque lag
    gen_torque_max: float    # N m (HSS)
    gen_torque_rate_max: float  # N m/s
    rated_rotor_speed: float  # rad/s
    rated_gen_torque: float  # N m (HSS)
    rated_wind_speed: float  # m/s
    rated_power: float       # W (electrical)
    air_density: float = 1.225
    blade: Blade = field(default=None, repr=False)

    @property
    def rotor_area(self) -> float:
        return np.pi * self.tip_radius ** 2

    @property
    def drivetrain_inertia(self) -> float:
        """Rigid drive-train inertia on the LSS, J_r + N^2 J_g (kg m^2)."""
        return self.rotor_inertia + self.gear_ratio ** 2 * self.gen_inertia

    @property
    def blade_mass(self) -> float:
        b = self.blade
        L = self.tip_radius - self.hub_radius
        return float(np.trapezoid(b.struct_mass, b.struct_x * L))


def _read_table(path: Path) -> np.ndarray:
    return np.loadtxt(path, comments="#", ndmin=2)


def _nrel5mw_blade() -> Blade:
    el = _read_table(DATA_DIR / "nrel5mw_blade.txt")
    names, polars = [], []
    for line in (DATA_DIR / "airfoils" / "airfoils.txt").read_text().splitlines():
        if line.strip() and not line.startswith("#"):
            idx, fname = line.split()
            tab = _read_table(DATA_DIR / "airfoils" / fname)
            names.append(fname[:-4])
            polars.append((tab[:, 0] * DEG, tab[:, 1], tab[:, 2]))
    st = _read_table(DATA_DIR / "nrel5mw_blade_structure.txt")
    # BldFl1Sh(2..6), BldFlDmp(1) = 0.477465 % (NRELOffshrBsline5MW_Blade.dat)
    shape = (0.0622, 1.7254, -3.2452, 4.7131, -2.2555)
    return Blade(r=el[:, 0], dr=el[:, 1], chord=el[:, 2], twist=el[:, 3] * DEG,
                 airfoil=el[:, 4].astype(int), polars=tuple(polars), airfoil_names=tuple(names),
                 struct_x=st[:, 0], struct_mass=st[:, 1], struct_ei_flap=st[:, 2],
                 flap_shape=shape, flap_damping=0.00477465)


def nrel5mw() -> TurbineParams:
    """NREL 5-MW (Jonkman et al., NREL/TP-500-38060, 2009; ElastoDyn deck in the rosco wheel)."""
    return TurbineParams(
        name="nrel5mw", n_blades=3,
        tip_radius=63.0, hub_radius=1.5, hub_height=90.0,          # report Table 1-1
        precone=-2.5 * DEG, shaft_tilt=5.0 * DEG, overhang=5.0191,  # ElastoDyn PreCone, ShftTilt, OverHang
        tower_top_diameter=3.87, tower_base_diameter=6.0, tower_height=87.6,  # report ch. 6
        gear_ratio=97.0, gen_efficiency=0.944,                      # report Table 5-1
        rotor_inertia=38_677_041.0, gen_inertia=534.116,            # report Table 5-1 / GenIner
        shaft_stiffness=8.67637e8, shaft_damping=6.215e6,           # DTTorSpr, DTTorDmp
        tower_stiffness=1.81e6, tower_freq=0.324, tower_damping=0.01,  # SLOW model (REFERENCES 3); report Table 9-1
        pitch_min=0.0, pitch_max=90.0 * DEG, pitch_rate_max=8.0 * DEG,  # report Table 7-2
        # No actuator in the 5-MW baseline: the WindPACT actuator 73.469/(s^2+13.714 s+73.469) is assumed.
        pitch_wn=np.sqrt(73.469), pitch_zeta=13.714 / (2 * np.sqrt(73.469)),
        gen_torque_tau=0.02,  # s; assumption (acados 5-MW NMPC example: torque lag 50 rad/s)
        gen_torque_max=47_402.91, gen_torque_rate_max=15_000.0,     # report Table 7-2
        rated_rotor_speed=12.1 * RPM, rated_gen_torque=43_093.55, rated_wind_speed=11.4,
        rated_power=5.0e6,
        blade=_nrel5mw_blade(),
    )


def _scaled_blade(b: Blade, r_tip: float, r_hub: float, r_tip0: float, r_hub0: float) -> Blade:
    s = (r_tip - r_hub) / (r_tip0 - r_hub0)
    return replace(b, r=r_hub + (b.r - r_hub0) * s, dr=b.dr * s, chord=b.chord * s,
                   struct_mass=b.struct_mass * s ** 2, struct_ei_flap=b.struct_ei_flap * s ** 4)


def windpact15() -> TurbineParams:
    """WindPACT 1.5 MW (WISDEM/OpenFAST r-test WP_1.5MW figures in REFERENCES sec. 3).

    Derived, not read: the blade (5-MW blade scaled to 35/1.75 m, see module docstring), tower
    stiffness (k = m_eq (2 pi f)^2 with m_eq = 1.25 x tower-top mass 78,056 kg, the 5-MW ratio of
    SLOW modal mass to tower-top mass, and f = 0.405 Hz), max torque (1.1 x rated, the 5-MW margin),
    pitch limits/rate (5-MW values), generator efficiency 0.95 (1.5 MW / (8376.58 N m x 1800 rpm)).
    """
    p5 = nrel5mw()
    m_eq = 1.25 * 78_056.0
    return replace(
        p5, name="windpact15",
        tip_radius=35.0, hub_radius=1.75, hub_height=84.29,
        overhang=3.3, tower_top_diameter=2.3, tower_base_diameter=4.0, tower_height=82.39,  # assumed
        gear_ratio=87.965, gen_efficiency=1.5e6 / (8376.58 * 1800 * RPM),
        rotor_inertia=2_962_444.0, gen_inertia=56.442,
        shaft_stiffness=4.8e8, shaft_damping=1.4e6,
        tower_stiffness=m_eq * (2 * np.pi * 0.405) ** 2, tower_freq=0.405,
        gen_torque_max=1.1 * 8376.58, gen_torque_rate_max=15_000.0 * 8376.58 / 43_093.55,
        rated_rotor_speed=20.463 * RPM, rated_gen_torque=8376.58, rated_wind_speed=11.5,
        rated_power=1.5e6,
        blade=_scaled_blade(p5.blade, 35.0, 1.75, 63.0, 1.5),
    )


TURBINES = {"nrel5mw": nrel5mw, "windpact15": windpact15}


def turbine_params(name: str) -> TurbineParams:
    """Parameter set by name ('nrel5mw', 'windpact15'); ValueError for an unknown name."""
    try:
        return TURBINES[name]()
    except KeyError:
        raise ValueError(f"unknown turbine '{name}'; known: {', '.join(TURBINES)}") from None
