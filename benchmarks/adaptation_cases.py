"""Cases of benchmarks/adaptation.py: gymnasium's MuJoCo models, their mismatches and starts.

Models (gymnasium 1.x, ``gymnasium/envs/mujoco/assets``), each wrapped by ``cosim wrap mujoco``:
- ``inverted_pendulum`` (InvertedPendulum): cart-pole, one motor on the cart (ctrl +-3, gear 100);
- ``inverted_double_pendulum`` (InvertedDoublePendulum): double pendulum on a cart (ctrl +-1,
  gear 500);
- ``reacher`` (Reacher): planar two-link arm, two joint motors (ctrl +-1, gear 200), regulated
  from an offset to the straight arm (every configuration at rest is an equilibrium; gravity is
  normal to the plane).  The file's ``target`` body (a marker the task moves; its two slides
  touch nothing) is left out of the wrapped copy (``asset``): ``model = "fmu"`` takes every
  joint of the FMU as a state, and the marker's undamped slides are neither controllable nor
  part of the regulation.
Left out, and why (checked with MuJoCo's linearisation about rest, ``mjd_transitionFD``):
- Swimmer: the planar free root (``slider1``, ``slider2``, ``free_body_rot``) is not
  controllable at first order about rest (controllability rank 5 of 10: propulsion by the fluid
  is a second-order effect), and the task is swimming speed, not regulation;
- Pusher: the object and goal slides (states 14-21) are reached only through contact
  (controllability rank 14 of 22) and the task is pushing; the arm alone is a 7-joint Reacher
  without gravity (zero gravity in the file);
- Hopper, Walker2d, HalfCheetah, Ant, Humanoid, HumanoidStandup: floating bases whose equilibria
  are ground-contact states (non-smooth dynamics; a smooth reduced ODE of the controllers does
  not hold across contact changes);
- Point: a ball resting on the floor (contact friction drives it) with "dummy actuators for
  providing ranges" (the file's own comment).

Weights (Bryson's rule, q_i = 1 / x_max_i^2, r = 1 / u_max^2 with u_max the ctrlrange; chosen
once per model, the same for every controller and for the regulation-cost metric):
- inverted_pendulum: slider 0.5 m, hinge 0.1 rad, rates 1 m/s, 1 rad/s, u 3 (ctrl units);
- inverted_double_pendulum: slider 0.5 m, hinges 0.1 rad, rates 1 m/s, 1 rad/s, u 1;
- reacher: joints 0.5 rad, rates 2 rad/s, u 1.

Mismatches (set on the PLANT FMU's tunable parameters; the controllers' model keeps the file's
values): ``mass`` every body +50 % (the slave scales the inertia with it; Reacher's joint
armature, which dominates its inertia, +50 % too), ``gear`` every actuator gear -30 %,
``spring`` joint springs (values below: about 30 % of the gravity stiffness m g l of each
joint of the single pendulum, 15 % for the double pendulum, a cart spring of about 1 rad/s;
Reacher's about 10 % of its LQR's stiffness), ``friction`` extra viscous damping and Coulomb
friction (``frictionloss``, about 1-2 % of the cart's force, 5 % of Reacher's torque) on every
joint, ``all`` the four at once.  The double pendulum's values are half the single
pendulum's rule: at the full rule the nominal LQR loses it from the smallest start (springs,
or damping and friction together), so no case would compare controllers that hold.  The values
below are absolute (the file's damping plus the extra).

A separate family, ``dm_control`` (``DM_CONTROL``; ``benchmarks/adaptation.py --family
dm_control``), dry-runs issue 24's line on a model nobody here has seen on three MJCF files of
the dm_control suite (``dm_control/suite/{cartpole,acrobot,pendulum}.xml``, with their
``./common/*.xml`` includes), read from the folder named by ``COSIM_DM_CONTROL_SUITE`` (or
``--dm-control DIR``; not bundled: ``pip download dm-control --no-deps`` and unzip the wheel).
Upright balance of each (q = 0 is upright in all three files): the cart-pole (ctrl +-1, gear
10), the acrobot (elbow motor only, ctrl +-1, gear 2) and the single pendulum (ctrl +-1 N m,
semi-implicit Euler at the file's 0.02 s).  Weights by the same Bryson rule (slider 0.5 m,
angles 0.1 rad, rates 1 m/s, 1 rad/s, u the ctrlrange); mismatches ``mass`` (+50 %), ``gear``
(-30 %), ``spring`` (about 30 % of each hinge's gravity stiffness m g l at upright, 7.5 % for
the acrobot's, a cart spring of about 1 rad/s; at 15 % the nominal LQR loses the acrobot with
springs alone from the smallest start), ``damping`` (extra viscous damping, no dry
friction) and ``all``; starts ``small`` (the nominal LQR holds every mismatch) and ``medium``.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

#: physical mismatches added to the plant, per model (SI units of the FMU's parameters)
SPRINGS = {
    "inverted_pendulum": {"slider.stiffness": 15.0, "hinge.stiffness": 4.5},
    "inverted_double_pendulum": {"slider.stiffness": 10.0, "hinge.stiffness": 5.5,
                                 "hinge2.stiffness": 1.85},
    "reacher": {"joint0.stiffness": 40.0, "joint1.stiffness": 40.0},  # ~10 % of the LQR's
    # dm_control: m g l at upright 0.49 (cart-pole's pole), 14.7 and 4.9 (acrobot), 4.9 (pendulum)
    "dmc_cartpole": {"slider.stiffness": 1.1, "hinge_1.stiffness": 0.15},
    "dmc_acrobot": {"shoulder.stiffness": 1.1, "elbow.stiffness": 0.37},
    "dmc_pendulum": {"hinge.stiffness": 1.5},
}
DAMPING = {   # dm_control: extra viscous damping, absolute (the file's plus the extra)
    "dmc_cartpole": {"slider.damping": 1.0, "hinge_1.damping": 0.02},
    "dmc_acrobot": {"shoulder.damping": 0.25, "elbow.damping": 0.25},
    "dmc_pendulum": {"hinge.damping": 0.3},
}
FRICTION = {   # extra damping (added to the file's) and Coulomb friction
    "inverted_pendulum": {"slider.damping": 11.0, "hinge.damping": 2.0,
                          "slider.frictionloss": 6.0, "hinge.frictionloss": 0.1},
    "inverted_double_pendulum": {"slider.damping": 5.05, "hinge.damping": 0.3,
                                 "hinge2.damping": 0.3, "slider.frictionloss": 5.0,
                                 "hinge.frictionloss": 0.05, "hinge2.frictionloss": 0.05},
    "reacher": {"joint0.damping": 11.0, "joint1.damping": 11.0, "joint0.frictionloss": 10.0,
                "joint1.frictionloss": 10.0},
}
MISMATCHES = ("nominal", "mass", "gear", "spring", "friction", "damping", "all")
#: the parts of mismatch ``all``, per family (``damping`` is the dm_control family's)
PARTS = {"gymnasium": ("mass", "gear", "spring", "friction"),
         "dm_control": ("mass", "gear", "spring", "damping")}
#: environment variable naming the folder of the dm_control suite's MJCF files
DM_CONTROL_ENV = "COSIM_DM_CONTROL_SUITE"


@dataclass(frozen=True)
class Plant:
    """One gymnasium model: its controlled joints, sampling and weights, starts and failure test.

    joints: controlled joints (states ``<j>.q`` then ``<j>.qd``, in this order); step: control
    and communication step, s; stop: simulated time, s; q, r: weight diagonals (states, inputs);
    starts: start name -> FMU start values; lost_angles: joints whose |q| beyond ``lost_at`` (rad)
    at any time, or beyond ``lost_final`` at the end, counts as a lost pendulum (none: no test);
    mismatches: those run from the default start; sweep_starts: the starts run with mismatch
    ``all`` (None: every start but the default).
    """

    key: str
    joints: tuple[str, ...]
    step: float
    stop: float
    q: tuple[float, ...]
    r: tuple[float, ...]
    starts: dict = field(default_factory=dict)
    default_start: str = "medium"
    lost_angles: tuple[str, ...] = ()
    lost_at: float = 1.0
    lost_final: float = 0.2
    mismatches: tuple[str, ...] = ("nominal", *PARTS["gymnasium"], "all")
    sweep_starts: tuple[str, ...] | None = None   # None: every start but the default
    source: str = ""          # dm_control family: the suite's file; "" for gymnasium

    @property
    def family(self) -> str:
        return "dm_control" if self.source else "gymnasium"

    @property
    def states(self) -> list[str]:
        return [f"{j}.q" for j in self.joints] + [f"{j}.qd" for j in self.joints]

    def rates(self) -> dict[str, str]:
        """Plant output measuring each state's rate: ``<j>.q`` -> ``<j>.qd``, ``<j>.qd`` ->
        ``der_<j>.qd`` (MuJoCo's qacc)."""
        out = {f"{j}.q": f"{j}.qd" for j in self.joints}
        out.update({f"{j}.qd": f"der_{j}.qd" for j in self.joints})
        return out


PLANTS = {
    "inverted_pendulum": Plant(
        "inverted_pendulum", ("slider", "hinge"), step=0.02, stop=2.0,
        q=(4.0, 100.0, 1.0, 1.0), r=(1 / 9,),
        starts={"small": {"hinge.q_0": 0.05}, "medium": {"hinge.q_0": 0.2},
                "large": {"hinge.q_0": 0.35}, "xlarge": {"hinge.q_0": 0.5}},
        lost_angles=("hinge",), lost_at=1.3),   # the file's hinge limit is 90 deg
    "inverted_double_pendulum": Plant(
        "inverted_double_pendulum", ("slider", "hinge", "hinge2"), step=0.02, stop=2.0,
        q=(4.0, 100.0, 100.0, 1.0, 1.0, 1.0), r=(1.0,),
        starts={"small": {"hinge.q_0": 0.02}, "medium": {"hinge.q_0": 0.1},
                "large": {"hinge.q_0": 0.2}},
        lost_angles=("hinge", "hinge2")),
    "reacher": Plant(
        "reacher", ("joint0", "joint1"), step=0.02, stop=1.5,
        q=(4.0, 4.0, 0.25, 0.25), r=(1.0, 1.0),
        starts={"small": {"joint0.q_0": 0.2, "joint1.q_0": -0.2},
                "medium": {"joint0.q_0": 1.0, "joint1.q_0": -1.0},
                "large": {"joint0.q_0": 2.5, "joint1.q_0": -2.5}},
        mismatches=("nominal", "mass", "gear", "all"), sweep_starts=("large",)),
}
_DMC = {"mismatches": ("nominal", *PARTS["dm_control"], "all"), "default_start": "small"}
#: the dm_control family (module docstring): models nobody here tuned, run by ``--family``
DM_CONTROL = {
    "dmc_cartpole": Plant(
        "dmc_cartpole", ("slider", "hinge_1"), step=0.02, stop=3.0,
        q=(4.0, 100.0, 1.0, 1.0), r=(1.0,), source="cartpole.xml",
        starts={"small": {"hinge_1.q_0": 0.1}, "medium": {"hinge_1.q_0": 0.25}},
        lost_angles=("hinge_1",), **_DMC),
    "dmc_acrobot": Plant(
        "dmc_acrobot", ("shoulder", "elbow"), step=0.02, stop=3.0,
        q=(100.0, 100.0, 1.0, 1.0), r=(1.0,), source="acrobot.xml",
        starts={"small": {"shoulder.q_0": 0.003}, "medium": {"shoulder.q_0": 0.005}},
        lost_angles=("shoulder", "elbow"), **_DMC),
    "dmc_pendulum": Plant(
        "dmc_pendulum", ("hinge",), step=0.02, stop=2.0,
        q=(100.0, 1.0), r=(1.0,), source="pendulum.xml",
        starts={"small": {"hinge.q_0": 0.05}, "medium": {"hinge.q_0": 0.1}},
        lost_angles=("hinge",), **_DMC),
}
FAMILIES = {"gymnasium": PLANTS, "dm_control": DM_CONTROL}
#: every model of every family, by key
ALL_PLANTS = {**PLANTS, **DM_CONTROL}


def dm_control_asset(name: str) -> Path:
    """The dm_control suite's file ``name`` from the folder in ``$COSIM_DM_CONTROL_SUITE``;
    FileNotFoundError (one line, how to get it) when it is not there."""
    folder = os.environ.get(DM_CONTROL_ENV, "")
    path = Path(folder) / name
    if not folder or not path.is_file():
        raise FileNotFoundError(
            f"dm_control suite file {name} not found (set {DM_CONTROL_ENV} or --dm-control to "
            "the folder dm_control/suite of an unzipped dm-control wheel: pip download "
            "dm-control==1.0.50 --no-deps)")
    return path


#: bodies of a gymnasium file left out of the benchmark's copy (see the module docstring)
DROP_BODIES = {"reacher": ("target",)}


def asset(key: str) -> Path:
    """The MJCF file of gymnasium's model ``key`` (``gymnasium/envs/mujoco/assets/<key>.xml``),
    or, for a model with ``DROP_BODIES``, a copy without those bodies (written once into the
    temporary folder; the file reads no other files)."""
    import tempfile
    import xml.etree.ElementTree as ET

    if key in DM_CONTROL:
        return dm_control_asset(DM_CONTROL[key].source)
    import gymnasium

    path = Path(gymnasium.__file__).parent / "envs" / "mujoco" / "assets" / f"{key}.xml"
    if not path.is_file():
        raise FileNotFoundError(f"gymnasium {gymnasium.__version__} has no {path.name}")
    if key not in DROP_BODIES:
        return path
    tree = ET.parse(path)
    for parent in tree.iter():
        for body in [b for b in parent.findall("body") if b.get("name") in DROP_BODIES[key]]:
            parent.remove(body)
    out = Path(tempfile.gettempdir()) / f"cosim-adaptation-gymnasium-{gymnasium.__version__}"
    out.mkdir(exist_ok=True)
    text = ET.tostring(tree.getroot(), encoding="unicode")
    target = out / path.name
    if not target.is_file() or target.read_text() != text:
        part = target.with_name(f"{target.name}.{os.getpid()}")
        part.write_text(text)
        os.replace(part, target)        # atomic: parallel runs never read a partial file
    return target


def file_values(key: str) -> dict[str, float]:
    """The FMU parameters that mismatches scale, at the file's values: ``<body>.mass``,
    ``<actuator>.gear``, ``<joint>.armature`` / ``.damping`` (names as ``cosim wrap mujoco``)."""
    import mujoco

    from cosim.fmus.mujoco_slave import layout

    m = mujoco.MjModel.from_xml_path(str(asset(key)))
    lay = layout(m)
    out = {f"{b}.mass": float(m.body_mass[i]) for i, b in enumerate(lay["bodies"], start=1)}
    out.update({f"{a}.gear": float(m.actuator_gear[i, 0]) for i, a in enumerate(lay["actuators"])})
    for name, _, ds, _ in lay["joints"]:
        out[f"{name}.armature"] = float(m.dof_armature[ds.start])
        out[f"{name}.damping"] = float(m.dof_damping[ds.start])
    return out


def mismatch(key: str, kind: str) -> dict[str, float]:
    """Plant parameters of mismatch ``kind`` (one of MISMATCHES) for model ``key``."""
    if kind not in MISMATCHES:
        raise ValueError(f"unknown mismatch '{kind}' (one of {', '.join(MISMATCHES)})")
    if kind == "all":
        out: dict[str, float] = {}
        for part in PARTS[ALL_PLANTS[key].family]:
            out.update(mismatch(key, part))
        return out
    values = file_values(key)
    if kind == "mass":
        out = {k: 1.5 * v for k, v in values.items() if k.endswith(".mass")}
        out.update({k: 1.5 * v for k, v in values.items() if k.endswith(".armature") and v > 0})
        return out
    if kind == "gear":
        return {k: 0.7 * v for k, v in values.items() if k.endswith(".gear")}
    if kind == "spring":
        return dict(SPRINGS[key])
    if kind == "friction":
        return dict(FRICTION[key])
    if kind == "damping":
        return dict(DAMPING[key])
    return {}


@dataclass(frozen=True)
class Case:
    """One plant, mismatch and start: every controller runs it from the same start and seed."""

    plant: Plant
    mismatch: str
    start: str

    @property
    def name(self) -> str:
        return f"{self.plant.key}/{self.mismatch}/{self.start}"


def cases(quick: bool = False, plants=None, family: str = "gymnasium") -> list[Case]:
    """The benchmark's cases: per model (``plants``, default every model of ``family``) its
    mismatches from the default start, then the other starts (small to large, up to where the
    LQR loses the pendulum) with all mismatches at once (``quick``: inverted_pendulum, nominal
    and all, default start).  Reacher runs fewer (its springs and friction alone change little
    next to its 200 N m motors)."""
    if quick:
        p = PLANTS["inverted_pendulum"]
        return [Case(p, "nominal", p.default_start), Case(p, "all", p.default_start)]
    out = []
    for key in plants or FAMILIES[family]:
        p = ALL_PLANTS[key]
        out += [Case(p, m, p.default_start) for m in p.mismatches]
        sweep = p.sweep_starts or [s for s in p.starts if s != p.default_start]
        out += [Case(p, "all", s) for s in sweep]
    return out
