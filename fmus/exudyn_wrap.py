"""Wrap a user's exudyn model module as an FMI 2.0 Co-Simulation FMU (``cosim wrap exudyn``).

Module contract (a plain Python file; numbers in SI units):

    INPUTS = {"force": 0.0}                 # name -> start value (FMU inputs, continuous)
    OUTPUTS = ("position", "velocity")      # FMU outputs
    PARAMETERS = {"stiffness": 1e4}         # name -> default (FMU fixed parameters), optional
    STEP = 1e-3                             # s, exudyn generalized-alpha step inside a doStep
    def build(mbs, parameters):             # add nodes/objects/loads/sensors to the MainSystem
        ...
        return apply_inputs, read_outputs   # apply_inputs(mbs, {name: value}) sets loads etc.,
                                            # read_outputs(mbs) -> {name: value}

``wrap_exudyn(module_path, out_fmu, data=())`` copies the module (and any data files or folders,
importable / readable next to it in the FMU's resources) beside the generic slave
``fmus/exudyn_wrap_slave.py`` and builds the FMU with pythonfmu.  exudyn's own solver steps between
communication points; FMU state get/set stores exudyn's system state (exudyn supports it through
``systemData.GetSystemState``/``SetSystemState``).  The FMU needs exudyn in the importing Python.

``add_wrap_arguments(parser)`` and ``run_wrap(args) -> int`` are the CLI pair for the lead's
``cosim wrap exudyn`` verb.
"""
from __future__ import annotations

import ast
import logging
import re
import shutil
import tempfile
from pathlib import Path

from cosim.core.errors import InputError

log = logging.getLogger(__name__)
TEMPLATE = Path(__file__).with_name("exudyn_wrap_slave.py")
REQUIRED = ("INPUTS", "OUTPUTS", "STEP", "build")


def check_module(path: Path) -> None:
    """InputError unless the file parses and defines INPUTS, OUTPUTS, STEP and build()."""
    try:
        tree = ast.parse(path.read_text(), filename=str(path))
    except SyntaxError as err:
        raise InputError(f"{path}: not valid Python ({err.msg}, line {err.lineno})") from None
    names = set()
    for node in tree.body:
        if isinstance(node, ast.FunctionDef):
            names.add(node.name)
        elif isinstance(node, (ast.Assign, ast.AnnAssign)):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            names.update(t.id for t in targets if isinstance(t, ast.Name))
    missing = [n for n in REQUIRED if n not in names]
    if missing:
        raise InputError(f"{path}: an exudyn model module must define {', '.join(missing)} "
                         f"(see cosim.fmus.exudyn_wrap)")


def wrap_exudyn(module_path, out_fmu, data=(), model_identifier: str | None = None) -> Path:
    """Build ``out_fmu`` (FMI 2.0 CS) from the exudyn model module ``module_path``; ``data``:
    extra files or folders bundled in the FMU's resources.  Returns the FMU path."""
    from pythonfmu.builder import FmuBuilder

    import cosim.fmi.builder  # noqa: F401  # lazy: pulls pythonfmu, fmpy; imports pythonfmu before any FMU loads

    module_path, out_fmu = Path(module_path).resolve(), Path(out_fmu).resolve()
    if not module_path.is_file():
        raise InputError(f"exudyn model module not found: {module_path}")
    check_module(module_path)
    missing = [str(d) for d in data if not Path(d).exists()]
    if missing:
        raise InputError(f"data not found: {', '.join(missing)}")
    ident = model_identifier or out_fmu.stem
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", ident):
        raise InputError(f"FMU name '{ident}' must be a Python identifier (letters, digits, _)")
    mod_name = f"{ident}_model"
    with tempfile.TemporaryDirectory(prefix="cosim-wrap-") as tmp:
        tmp = Path(tmp)
        src = TEMPLATE.read_text()
        src = re.sub(r'^MODULE = "[^"]*"$', f'MODULE = "{mod_name}"', src, count=1, flags=re.M)
        src = src.replace("class ExudynModel(Fmi2Slave):", f"class {ident}(Fmi2Slave):", 1)
        script = tmp / f"{ident}.py"
        script.write_text(src)
        files = [tmp / f"{mod_name}.py"]
        shutil.copyfile(module_path, files[0])
        for d in data:
            d = Path(d)
            target = tmp / d.name
            (shutil.copytree if d.is_dir() else shutil.copyfile)(d, target)
            files.append(target)
        out_fmu.parent.mkdir(parents=True, exist_ok=True)
        import sys
        saved = list(sys.path)
        sys.path.insert(0, str(tmp))           # pythonfmu imports the slave (and the module)
        try:
            FmuBuilder.build_FMU(script, dest=tmp / "out", project_files=files,
                                 canGetAndSetFMUstate=True, canSerializeFMUstate=True,
                                 canHandleVariableCommunicationStepSize=True)
        finally:
            sys.path[:] = saved
            sys.modules.pop(mod_name, None)
            sys.modules.pop(ident, None)
        built = sorted((tmp / "out").glob("*.fmu"))
        if len(built) != 1:
            raise RuntimeError(f"building the FMU of {module_path.name} produced no file")
        from cosim.fmi.model_structure import declare_initial_unknowns  # lazy: pulls fmpy, numpy

        declare_initial_unknowns(built[0])       # pythonfmu 0.7 leaves them out
        shutil.move(str(built[0]), out_fmu)
    log.info("wrote %s", out_fmu)
    return out_fmu


def add_wrap_arguments(parser) -> None:
    """Arguments of ``cosim wrap exudyn``."""
    parser.add_argument("module", help="exudyn model module (INPUTS, OUTPUTS, STEP, build)")
    parser.add_argument("--out", required=True, help="FMU file to write (name: model identifier)")
    parser.add_argument("--data", nargs="*", default=[], help="extra files/folders to bundle")


def run_wrap(args) -> int:
    """Run ``cosim wrap exudyn``: 0 on success (InputError propagates: exit 2 in the CLI)."""
    path = wrap_exudyn(args.module, args.out, data=args.data)
    print(path)
    return 0


def add_cli(engines) -> None:
    """Add the ``exudyn`` engine to the ``cosim wrap`` engine sub-parsers."""
    p = engines.add_parser(
        "exudyn", help="wrap an exudyn model module into an FMI 2.0 CS FMU",
        description="Build an FMI 2.0 Co-Simulation FMU around an exudyn multibody system built "
                    "by a Python module (INPUTS, OUTPUTS, PARAMETERS, STEP, build(mbs, parameters)).")
    add_wrap_arguments(p)
    p.set_defaults(engine_func=run_wrap)
