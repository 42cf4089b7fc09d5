"""Wrap any MuJoCo (MJCF) model into an FMI 2.0 Co-Simulation FMU: ``wrap_mujoco(model, out)``
and the ``cosim wrap mujoco MODEL.xml --out Plant.fmu`` command.

The model is checked here (it must load in MuJoCo, have at least one input, and give unique
variable names), then staged with every file it reads -- ``<include>`` files and the mesh,
texture, height-field and skin assets, which must lie in the model's folder or below it -- into
the FMU's ``resources/mujoco_model/`` next to a ``manifest.json``; the staged copy is loaded
again before building, so an FMU that could not find its files is never written.  The slave is
``cosim.fmus.mujoco_slave`` (variables and parameters documented there); the FMU needs the
``mujoco`` wheel in the Python that runs it.  FMUs are cached like the bundled plants
(``cosim.fmi.builder``): the same model files and options reuse the cached build.  An actuator
with ``ctrllimited`` declares its ``ctrlrange`` as its input's ``min``/``max``.
"""
from __future__ import annotations

import json
import shutil
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Iterable

from cosim.core.errors import InputError

SLAVE_SCRIPT = Path(__file__).with_name("mujoco_slave.py")


def _load(path: Path):
    """MjModel of the MJCF file at ``path``; InputError with MuJoCo's first line if it fails."""
    import mujoco

    try:
        return mujoco.MjModel.from_xml_path(str(path))
    except ValueError as exc:
        reason = "; ".join(line.strip() for line in str(exc).splitlines() if line.strip())
        raise InputError(f"{path.name}: not a valid MuJoCo model: {reason}") from None


def _included(path: Path, root: Path) -> list[Path]:
    """Files pulled in by ``<include file=...>``, recursively, found where MuJoCo finds them: the
    path relative to the model's folder ``root`` if that file exists, else relative to the
    folder of the file that includes it (a nested include such as ``parts/a.xml`` including
    ``b.xml`` next to it)."""
    try:
        tree = ET.parse(path)
    except ET.ParseError as exc:
        raise InputError(f"{path.name}: invalid XML: {exc}") from None
    found = []
    for node in tree.iter("include"):
        name = node.get("file", "")
        child = next((c.resolve() for c in (root / name, path.parent / name) if c.is_file()),
                     None)
        if child is None:
            raise InputError(f"{path.name}: the included file {name} is neither in {root} nor "
                             f"next to {path.name}")
        found += [child, *_included(child, root)]
    return found


def _assets(path: Path) -> list[Path]:
    """Mesh, texture, height-field and skin files the model reads (absolute paths)."""
    import mujoco

    spec = mujoco.MjSpec.from_file(str(path))
    root = path.parent
    mesh_dir = root / (spec.compiler.meshdir or spec.meshdir or "")
    tex_dir = root / (spec.compiler.texturedir or spec.texturedir or "")
    files = [mesh_dir / m.file for m in spec.meshes if m.file]
    files += [mesh_dir / h.file for h in spec.hfields if h.file]
    files += [mesh_dir / s.file for s in spec.skins if s.file]
    for t in spec.textures:
        files += [tex_dir / f for f in [t.file, *t.cubefiles] if f]
    return [f.resolve() for f in files]


def stage_model(model_xml: Path, dest: Path, joint_forces: Iterable[str] = ()
                ) -> tuple[dict[str, str], dict[str, str], dict[str, tuple[float, float]]]:
    """Copy the model and the files it reads into ``dest``, write the manifest, check that the
    copy loads and give the variables' units and display units (``mujoco_units``) and the
    inputs' limits (``control_limits``)."""
    from cosim.fmus.mujoco_slave import MANIFEST, layout  # lazy: pulls mujoco, pythonfmu
    from cosim.fmus.mujoco_units import variable_units  # lazy: pulls mujoco, pythonfmu

    model = _load(model_xml)
    root = model_xml.parent.resolve()
    try:
        lay = layout(model, tuple(joint_forces))
    except ValueError as exc:
        raise InputError(f"{model_xml.name}: {exc}") from None
    if model.nu == 0 and not lay["joint_forces"]:
        raise InputError(f"{model_xml.name}: the model has no actuators, so its FMU would have no "
                         "inputs: add <actuator> elements or wrap with joint forces (--joint-forces)")
    dest.mkdir(parents=True)
    shutil.copy2(model_xml, dest / model_xml.name)
    for f in {*_included(model_xml, root), *_assets(model_xml)}:
        if not f.is_relative_to(root):
            raise InputError(f"{model_xml.name}: reads {f}, which is outside the model's folder "
                             f"{root}: move it below that folder")
        (dest / f.relative_to(root)).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(f, dest / f.relative_to(root))
    (dest / MANIFEST).write_text(json.dumps({"model": model_xml.name,
                                             "joint_forces": lay["joint_forces"]}))
    _load(dest / model_xml.name)  # the staged copy must be complete
    return (*variable_units(model, lay), control_limits(model, lay))


def control_limits(model, lay: dict) -> dict[str, tuple[float, float]]:
    """actuator input -> (min, max): its ``ctrlrange`` where ``ctrllimited`` (MuJoCo clamps the
    control to it), declared as the input's ``min``/``max``."""
    return {name: (float(model.actuator_ctrlrange[i, 0]), float(model.actuator_ctrlrange[i, 1]))
            for i, name in enumerate(lay["actuators"]) if model.actuator_ctrllimited[i]}


def wrap_mujoco(model_xml: str | Path, out: str | Path | None = None, *,
                joint_forces: Iterable[str] | str = (), force: bool = False) -> Path:
    """Build the FMU of a MuJoCo model; return its path (``out``, or the cached file if None).

    model_xml: the MJCF file (its includes and assets are bundled, see the module docstring).
    joint_forces: joints that get a generalised-force input ``<joint>.qfrc``, or ``"all"``.
    force: rebuild even if a cached FMU exists.
    Raises InputError (one line) for a missing, invalid or input-less model or an unknown name.
    """
    from cosim.fmi.builder import build_fmu  # lazy: pulls pythonfmu, fmpy
    from cosim.fmus.mujoco_slave import MODEL_FOLDER  # lazy: pulls mujoco, pythonfmu

    model_xml = Path(model_xml)
    if not model_xml.is_file():
        raise InputError(f"MuJoCo model file not found: {model_xml}")
    if joint_forces == "all":
        joint_forces = [j[0] for j in _joint_layout(model_xml)]
    with tempfile.TemporaryDirectory(prefix="cosim-mujoco-") as tmp:
        units, display, limits = stage_model(model_xml, Path(tmp) / MODEL_FOLDER, joint_forces)
        cached = build_fmu(SLAVE_SCRIPT, packages=("cosim.fmus.runtime",), force=force,
                           resources={MODEL_FOLDER: Path(tmp) / MODEL_FOLDER},
                           units=units, display_units=display, limits=limits,
                           step_constraint=("timestep", "substeps"))
    if out is None:
        return cached
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(cached, out)
    return out


def _joint_layout(model_xml: Path):
    from cosim.fmus.mujoco_slave import layout  # lazy: pulls mujoco, pythonfmu

    return layout(_load(model_xml))["joints"]


# ------------------------------------------------------------------------------- CLI (engine)
def add_cli(engines) -> None:
    """Add the ``mujoco`` engine to the ``cosim wrap`` engine sub-parsers."""
    p = engines.add_parser(
        "mujoco", help="wrap a MuJoCo MJCF model into an FMI 2.0 CS FMU",
        description="Build an FMI 2.0 Co-Simulation FMU around a MuJoCo model (the MJCF file, "
                    "its includes and assets go into the FMU's resources). Variables: inputs "
                    "<actuator>, outputs <joint>.q, <joint>.qd, der_<joint>.qd, <sensor>, time.")
    p.add_argument("model", help="MJCF model file (.xml)")
    p.add_argument("--out", required=True, help="FMU file to write")
    p.add_argument("--joint-forces", nargs="+", default=[], metavar="JOINT",
                   help="joints that get a generalised-force input <joint>.qfrc ('all' for every joint)")
    p.add_argument("--force", action="store_true", help="rebuild even if cached")
    p.set_defaults(engine_func=run_cli)


def run_cli(args) -> int:
    """Wrap the model and print the FMU path: exit 0; bad input: one line on stderr, exit 2."""
    import sys

    forces = "all" if args.joint_forces == ["all"] else args.joint_forces
    try:
        path = wrap_mujoco(args.model, args.out, joint_forces=forces, force=args.force)
    except InputError as exc:
        print(f"cosim wrap mujoco: error: {exc}", file=sys.stderr)
        return InputError.exit_code
    print(path)
    return 0
