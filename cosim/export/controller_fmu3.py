"""The FMI 3.0 build of an exported controller (or signal source): ``export-fmu --fmi 3``.

``write_fmu3(cls, name, params, ident, scenario, packages, out)`` is the pythonfmu3 (optional
dependency, the ``fmi3`` extra) counterpart of pythonfmu's build in
``cosim.export.controller_fmu.export_component``, which checks the scenario's settings and calls it: the
component's class, instance name and parameters baked into a generated slave script
(``cosim.export.controller_slave3``), the ``packages`` bundled.  Its model description declares the
outputs sampled (``cosim.fmi.sampling``, as an FMI 3.0 ``<Annotations>`` element) and each output
to depend on every input.  The target Python needs the project's dependencies and pythonfmu3.
"""
from __future__ import annotations

import json
import shutil
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Iterable

from cosim.core.errors import ScenarioError
from cosim.core.scratch import scratch_tree

_SCRIPT = '''"""{doc}"""
import json

import cosim.export.controller_slave3 as _base  # a module: the slave class is this file's only class

# pythonfmu3's loader, like pythonfmu 0.7's, runs this file again at every instantiation and
# releases a reference to this module's namespace that it never took (see cosim.export.controller_fmu)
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


def write_fmu3(cls: type, name: str, params: dict, ident: str, scenario: str,
               packages: Iterable[str], out: Path) -> Path:
    """Write the FMI 3.0 FMU (model identifier ``ident``) of component ``name`` of class ``cls``
    with ``params`` (checked by the caller) to ``out``; return ``out``."""
    pythonfmu3_version()
    doc = (f"{cls.__name__} '{name}' of scenario {scenario} as an FMI 3.0 FMU "
           f"(exported by cosim export-fmu --fmi 3)")
    text = _SCRIPT.format(doc=doc, ident=ident, cls=f"{cls.__module__}:{cls.__qualname__}",
                          name=name, params=json.dumps(params, sort_keys=True))
    out.parent.mkdir(parents=True, exist_ok=True)
    with scratch_tree("export3") as tmp:
        script = tmp / f"{ident}.py"
        script.write_text(text)
        built = _build(script, tuple(packages), tmp / "build")
        _declare_sampled(built)
        shutil.copyfile(built, out)
    return out


def _build(script: Path, packages: tuple[str, ...], dest: Path) -> Path:
    """pythonfmu3's FMU of ``script`` with ``packages`` bundled, in ``dest``."""
    from pythonfmu3.builder import FmuBuilder

    from cosim.fmi.builder import _stage_packages  # lazy: pulls pythonfmu, fmpy
    from cosim.fmi.loading import contained_imports  # lazy: pulls fmpy, numpy

    src = dest / "src"
    src.mkdir(parents=True)
    _stage_packages(packages, src)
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
    from cosim.fmi.sampling import TAG  # lazy: pulls fmpy, numpy
    from cosim.fmi.step_constraint import TOOL  # lazy: pulls fmpy, numpy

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
    from cosim.fmi.step_constraint import rewrite_description  # lazy: pulls fmpy, numpy

    rewrite_description(fmu, annotate3)
