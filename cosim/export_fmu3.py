"""Export a configured controller (or signal source) of a scenario as an FMI 3.0 CS FMU.

``export_component3(scenario, component, out)`` is ``cosim.export_fmu.export_component`` built
with pythonfmu3 (the optional dependency of the ``fmi3`` extra) instead of pythonfmu: the same
component settings baked into a generated slave script (``cosim.controller_slave3``), the same
``cosim`` packages bundled, the same checks of the settings.  Its model description declares the
outputs sampled (``cosim.fmi.sampling``, as an FMI 3.0 ``<Annotations>`` element) and each
output to depend on every input.  The target Python needs the project's dependencies and
pythonfmu3.  ``cosim export-fmu scenario.toml --component ctrl --fmi 3 --out Ctrl.fmu``.
"""
from __future__ import annotations

import hashlib
import json
import shutil
import xml.etree.ElementTree as ET
from pathlib import Path

from cosim.scenario import ScenarioError, load_scenario
from cosim.scratch import scratch_tree

_SCRIPT = '''"""{doc}"""
import json

import cosim.controller_slave3 as _base  # a module: the slave class is this file's only class

# pythonfmu3's loader, like pythonfmu 0.7's, runs this file again at every instantiation and
# releases a reference to this module's namespace that it never took (see cosim.export_fmu)
globals().setdefault("_namespace_refs", []).append(globals())


# Fmi3Slave named among the bases: pythonfmu3's builder finds the slave class by that name
class {ident}(_base.ControllerSlave3, _base.Fmi3Slave):
    COMPONENT_CLASS = {cls!r}
    COMPONENT_NAME = {name!r}
    PARAMETERS = json.loads({params!r})
    author = "cosim export-fmu"
    description = {doc!r}
'''


def pythonfmu3_version() -> str:
    """pythonfmu3's version; ScenarioError (exit 2) naming the extra when it is not installed."""
    try:
        import pythonfmu3
    except ImportError:
        raise ScenarioError("--fmi 3 exports components with pythonfmu3, which is not installed: "
                            "pip install 'cosim-adaptive[fmi3]'") from None
    return pythonfmu3.__version__


def export_component3(scenario: str | Path, component: str, out: str | Path,
                      overrides: list[str] = (), unique: bool = False) -> Path:
    """Write the FMI 3.0 FMU of ``component`` of the scenario file to ``out``; return its path
    (``unique``: the model identifier followed by a digest of the class and settings, as in
    ``cosim.export_fmu.export_component``)."""
    from cosim.export_fmu import _component_spec, model_identifier

    pythonfmu3_version()
    scenario, out = Path(scenario), Path(out)
    if out.suffix.lower() != ".fmu":
        raise ScenarioError(f"--out must name a .fmu file, got '{out}'")
    sc = load_scenario(scenario, list(overrides))
    cls, params, _ = _component_spec(sc, component)
    ident = model_identifier(out)
    if unique:
        digest = hashlib.sha256(f"fmi3 {cls.__module__}:{cls.__qualname__} "
                                f"{json.dumps(params, sort_keys=True)}".encode()).hexdigest()[:10]
        ident = f"{ident}_{digest}"
    doc = (f"{cls.__name__} '{component}' of scenario {sc['name']} as an FMI 3.0 FMU "
           f"(exported by cosim export-fmu --fmi 3)")
    text = _SCRIPT.format(doc=doc, ident=ident, cls=f"{cls.__module__}:{cls.__qualname__}",
                          name=component, params=json.dumps(params, sort_keys=True))
    out.parent.mkdir(parents=True, exist_ok=True)
    with scratch_tree("export3") as tmp:
        script = tmp / f"{ident}.py"
        script.write_text(text)
        built = _build(script, tmp / "build")
        _declare_sampled(built)
        shutil.copyfile(built, out)
    return out


def _build(script: Path, dest: Path) -> Path:
    """pythonfmu3's FMU of ``script`` with the ``cosim`` packages bundled, in ``dest``."""
    from pythonfmu3.builder import FmuBuilder

    from cosim.export_fmu import _bundled_packages
    from cosim.fmi.builder import _stage_packages
    from cosim.fmi.loading import contained_imports

    src = dest / "src"
    src.mkdir(parents=True)
    _stage_packages(_bundled_packages(), src)
    with contained_imports(script.stem):
        try:
            built = FmuBuilder.build_FMU(script, dest=dest, project_files=sorted(src.iterdir()),
                                         needsExecutionTool=True,
                                         canHandleVariableCommunicationStepSize=True)
        except Exception as exc:  # pythonfmu3 raises many types; report the script
            raise RuntimeError(f"building the FMI 3.0 FMU of {script.name} failed: {exc}") from exc
    return Path(built)


def annotate3(root: ET.Element) -> None:
    """The sampled-outputs annotation (``cosim.fmi.sampling``) in a parsed FMI 3.0 model
    description, and each ``<Output>`` declared to depend on every input (in place)."""
    from cosim.fmi.sampling import TAG
    from cosim.fmi.step_constraint import TOOL

    inputs = [v.get("valueReference") for v in root.find("ModelVariables")
              if v.get("causality") == "input"]
    for output in root.iterfind("ModelStructure/Output"):
        output.set("dependencies", " ".join(inputs))
        output.set("dependenciesKind", " ".join("dependent" for _ in inputs))
    annotations = root.find("Annotations")
    if annotations is None:
        annotations = ET.SubElement(root, "Annotations")
    ET.SubElement(ET.SubElement(annotations, "Annotation", type=TOOL), TAG)


def _declare_sampled(fmu: Path) -> None:
    from cosim.fmi.step_constraint import rewrite_description

    rewrite_description(fmu, annotate3)
