"""Export a configured controller (or signal source) of a scenario as an FMI 2.0 CS FMU.

Promise: ``export_component(scenario, component, out)`` packages the component exactly as the
scenario configures it -- its class, instance name and parameters (the seed included where the
class takes one) baked into a generated pythonfmu slave script (``cosim.export.controller_slave``) --
together with the ``cosim`` packages it imports, and writes ``out`` (a ``.fmu``).  The settings
are checked first by constructing the component here (a mistake is a ``ScenarioError`` naming the
key); the FMU builds its heavy objects when it is instantiated and set up.  The target Python
needs the project's dependencies (numpy, casadi, ...) and pythonfmu, as every pythonfmu FMU does.

CLI: ``cosim export-fmu scenario.toml --component ctrl --out Ctrl.fmu [--set key=value ...]``.
``cosim export-fmu --plant NAME --out Plant.fmu [--kind c|python]`` copies a bundled plant's FMU
(``export_plant``; default the compiled one: C sources and a linux64 binary, no Python inside).
"""
from __future__ import annotations

import hashlib
import json
import re
import shutil
from pathlib import Path

from cosim.core import registry
from cosim.core.scratch import scratch_tree
from cosim.export.controller_fmu3 import pythonfmu3_version, write_fmu3
from cosim.scenario.scenario_file import ScenarioError, load_scenario

_SCRIPT = '''"""{doc}"""
import json

import cosim.export.controller_slave as _base  # a module: the slave class is this file's only class

# pythonfmu 0.7's loader (findClass in its C++ wrapper) runs this file again at every
# instantiation and then releases a reference to this module's namespace that it never took:
# each run adds one here, or the namespace is freed after a few instances and the next crashes
globals().setdefault("_namespace_refs", []).append(globals())


class {ident}(_base.ControllerSlave):
    COMPONENT_CLASS = {cls!r}
    COMPONENT_NAME = {name!r}
    PARAMETERS = json.loads({params!r})
    author = "cosim export-fmu"
    description = {doc!r}
'''


def model_identifier(out: Path) -> str:
    """The FMU's model identifier (and slave class name) from the output file name."""
    ident = re.sub(r"\W", "_", out.stem)
    return ident if ident and not ident[0].isdigit() else f"fmu_{ident}"


def _bundled_packages() -> tuple[str, ...]:
    """``cosim`` and, where they live outside its folder (a source checkout), its sub-packages
    models and controllers."""
    from cosim.fmi.builder import package_dir  # lazy: pulls pythonfmu, fmpy

    root = package_dir("cosim")
    extra = tuple(p for p in ("cosim.models", "cosim.controllers")
                  if not package_dir(p).is_relative_to(root))
    return ("cosim",) + extra


def _component_spec(sc: dict, component: str) -> tuple[type, dict, dict]:
    """(class, parameters, spec) of a controller or source of the loaded scenario."""
    comps = sc["components"]
    if component not in comps:
        raise ScenarioError(f"no component '{component}' in the scenario; "
                            f"components: {', '.join(comps)}")
    spec = comps[component]
    kind = next((k for k in ("controller", "source") if k in spec), None)
    if kind is None:
        raise ScenarioError(f"components.{component} is an FMU already; export-fmu packages "
                            "controllers and sources")
    cls = registry.lookup(kind, spec[kind])
    params = dict(spec["parameters"])
    if "seed" in getattr(cls, "PARAMETERS", {}) and "seed" not in params:
        params["seed"] = sc["seed"]
    for key, value in params.items():
        if isinstance(value, str) and Path(value).is_file():
            raise ScenarioError(f"components.{component}.parameters.{key} names a file; exporting "
                                "components that read files is not supported")
    try:
        json.dumps(params)
    except TypeError as exc:
        raise ScenarioError(f"components.{component}.parameters: {exc}") from None
    try:  # the settings are checked here, where a mistake can name its key
        cls(component, **params).terminate()
    except (ValueError, TypeError, KeyError) as exc:
        raise ScenarioError(f"components.{component}: {str(exc).strip(chr(39))}") from None
    return cls, params, spec


def export_component(scenario: str | Path, component: str, out: str | Path,
                     overrides: list[str] = (), unique: bool = False, fmi: int = 2) -> Path:
    """Write the FMU of ``component`` of the scenario file to ``out``; return its path.

    The model identifier is the file's stem, with ``unique`` followed by a digest of the
    component's class and settings: pythonfmu imports a slave by its identifier, so two different
    FMUs of one identifier cannot run in one process (libcosim runs them all in one).
    ``fmi=3``: an FMI 3.0 FMU built with pythonfmu3 (``cosim.export.controller_fmu3``)."""
    from cosim.fmi.builder import build_fmu  # lazy: pulls pythonfmu, fmpy
    from cosim.fmi.sampling import declare_sampled  # lazy: pulls fmpy

    scenario = Path(scenario)
    out = Path(out)
    if out.suffix.lower() != ".fmu":
        raise ScenarioError(f"--out must name a .fmu file, got '{out}'")
    if fmi == 3:
        pythonfmu3_version()            # ScenarioError naming the extra before any work
    sc = load_scenario(scenario, list(overrides))
    cls, params, _ = _component_spec(sc, component)
    ident = model_identifier(out)
    if unique:
        digest = hashlib.sha256(f"{'fmi3 ' if fmi == 3 else ''}{cls.__module__}:{cls.__qualname__} "
                                f"{json.dumps(params, sort_keys=True)}".encode()).hexdigest()[:10]
        ident = f"{ident}_{digest}"
    if fmi == 3:
        return write_fmu3(cls, component, params, ident, sc["name"], _bundled_packages(), out)
    doc = (f"{cls.__name__} '{component}' of scenario {sc['name']} as an FMU "
           f"(exported by cosim export-fmu)")
    text = _SCRIPT.format(doc=doc, ident=ident, cls=f"{cls.__module__}:{cls.__qualname__}",
                          name=component, params=json.dumps(params, sort_keys=True))
    with scratch_tree("export") as tmp:
        script = tmp / f"{ident}.py"
        script.write_text(text)
        built = build_fmu(script, packages=_bundled_packages(),
                          options={"canGetAndSetFMUstate": False, "canSerializeFMUstate": False})
    out.parent.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(built, out)
    declare_sampled(out)  # recorded as the Python component is (cosim.fmi.sampling)
    return out


def export_plant(name: str, out: str | Path, kind: str = "c", fmi: int = 2) -> Path:
    """Copy the bundled plant ``name``'s FMU of ``kind`` ("c" or "python") and FMI version
    ``fmi`` (2 or 3: compiled only) to ``out``; UnknownNameError for an unknown plant,
    ScenarioError for "c" or FMI 3 of a plant with no compiled FMU (its builder takes no ``kind``
    or no ``fmi``)."""
    import inspect

    build = registry.lookup("plant", name)
    takes = inspect.signature(build).parameters
    if fmi != 2 and "fmi" not in takes:
        raise ScenarioError(f"plant {name} has no FMI {fmi} FMU; --fmi 2 exports its FMI 2.0 FMU")
    if "kind" in takes:
        path = build(kind=kind, **({"fmi": fmi} if fmi != 2 else {}))
    elif kind == "python":
        path = build()
    else:
        raise ScenarioError(f"plant {name} has no compiled FMU; --kind python exports its "
                            "pythonfmu FMU")
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(path, out)
    return out


# ------------------------------------------------------------------------------------- CLI
def add_scenario_arguments(p) -> None:
    """The scenario file and its ``--set`` overrides (shared with ``export-ssp``)."""
    p.add_argument("file", help="scenario TOML (or SSP)")
    p.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a scenario key")


def add_cli(subparsers) -> None:
    """The ``export-fmu`` sub-command."""
    p = subparsers.add_parser(
        "export-fmu", help="package a scenario's controller or source as an FMI 2.0 or 3.0 CS FMU",
        description="Package a configured controller (LQR, PID, turbine PI, NMPC, neural control, "
                    "...) of a scenario as an FMI 2.0 (pythonfmu) or 3.0 (pythonfmu3) "
                    "Co-Simulation FMU with its settings baked in.")
    p.add_argument("file", nargs="?", help="scenario TOML (or SSP); not with --plant")
    p.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a scenario key")
    p.add_argument("--component", help="name of the component to export")
    p.add_argument("--plant", help="a bundled plant (cosim list) to export instead of a component")
    p.add_argument("--kind", choices=("c", "python"), default="c",
                   help="with --plant: c = compiled FMU (default), python = pythonfmu FMU")
    p.add_argument("--out", required=True, help="FMU file to write (its stem is the model identifier)")
    p.add_argument("--fmi", choices=("2", "3"), default="2",
                   help="FMI version of the FMU: 2 (pythonfmu) or 3 (pythonfmu3 for a component, "
                        "the compiled FMU for a plant)")
    p.set_defaults(func=run_cli)


def run_cli(args) -> int:
    """Export and print the FMU's path (bad input raises ScenarioError: exit code 2)."""
    if args.plant:
        if args.file or args.component:
            raise ScenarioError("export-fmu takes either --plant NAME or a scenario file and "
                                "--component, not both")
        print(f"cosim: wrote {export_plant(args.plant, args.out, args.kind, int(args.fmi))}")
        return 0
    if not (args.file and args.component):
        raise ScenarioError("export-fmu needs a scenario file and --component NAME (or --plant NAME)")
    path = export_component(args.file, args.component, args.out, args.set or [], fmi=int(args.fmi))
    print(f"cosim: wrote {path}")
    return 0
