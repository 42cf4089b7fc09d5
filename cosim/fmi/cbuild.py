"""Build (and cache) a compiled FMI 2.0 or 3.0 FMU of a plant (Co-Simulation, and Model Exchange where
the plant's glue has it): C sources, no Python inside.

``build_c_fmu(plant)`` takes a ``CPlant``: the plant's pythonfmu twin FMU (its model description
is reused: same variable names, value references, units, causality, start values and
InitialUnknowns), its C glue sources (``fmus/c``: the generic FMI shell and the plant's
integration scheme) and a function returning the CasADi Functions of its physics, which CasADi's
code generator writes as self-contained C (``plant_casadi.c``).  The FMU holds

- ``sources/``: every C file, the FMI 2.0 headers (from fmpy), the generated ``plant_table.h``
  (start values, settable flags, GUID, the glue's value references) and ``buildDescription.xml``
  (FMI 3.0 build description, as FMI 2.0.4 uses it), so other platforms can build the binary;
- ``binaries/linux64/<modelIdentifier>.so``, compiled at build time with the system C compiler
  (``$CC``, default ``gcc``; ``-O2``, no fast-math, only the ``fmi2*`` functions exported).

``CPlant.fmi = 3``: the FMI 3.0 FMU of the same plant (``fmus/c/fmi3_shell.c`` around the same
glue; model description from ``cosim.fmi.cbuild3``; FMI 3.0 headers; binary in
``binaries/x86_64-linux``; file ``<name>-c3-<digest>.fmu``).

The FMU is built lazily on first use and cached in ``$COSIM_FMU_CACHE`` under a key hashing the
twin (whose file name carries the digest of the physics), every C source and this module's
``C_BUILD_VERSION``.  ``compiler()`` is None where no C compiler is found (the caller then falls
back to the twin).
"""
from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
import uuid
import xml.etree.ElementTree as ET
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Mapping, Sequence

from cosim.fmi.cbuild3 import fmi3_description
from cosim.fmi.fmu_cache import cache_dir
from cosim.fmi.model_structure import add_initial_unknowns

#: bump when the generated files or the compile command change (part of the cache key)
C_BUILD_VERSION = 6
#: platform folder of the binary (FMI 2.0)
PLATFORM = "linux64"
#: platform folder of the binary (FMI 3.0 sec. 2.5.1.1)
PLATFORM3 = "x86_64-linux"
_HEADERS = {2: ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h"),
            3: ("fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h")}


@dataclass(frozen=True)
class CPlant:
    """What a compiled plant FMU is built from.

    name: file stem of the FMU (``pendulum`` -> ``pendulum-c-<digest>.fmu``);
    twin: the pythonfmu FMU whose model description the compiled FMU carries;
    sources: C files copied into ``sources/`` and compiled (the shell, the glue, their headers);
    functions: returns the CasADi Functions generated into ``plant_casadi.c`` (called on a miss);
    defines: value references by variable name -> extra lines of ``plant_table.h`` (the glue's
        ``#define``s and tables);
    label: the plant's name in error messages;
    work: doubles of plant-private state kept in the FMU state (hidden integrator states);
    me_states: continuous state -> its derivative variable, for a Model Exchange interface too
        (the glue implements plant.h's plant_me_* functions); None: Co-Simulation only;
    variables: appends plant-specific variables to the twin's parsed description before its
        table is made (hidden states for Model Exchange, ``cosim.fmi.cbuild_states``);
    fmi: 2 or 3, the FMI version (``sources`` then hold that version's shell)."""

    name: str
    twin: Path
    sources: Sequence[Path]
    functions: Callable[[], list]
    defines: Callable[[Mapping[str, int]], str]
    label: str
    work: int = 0
    me_states: Mapping[str, str] | None = None
    variables: Callable[[ET.Element], None] | None = None
    fmi: int = 2


def compiler() -> str | None:
    """Path of the C compiler (``$CC`` or ``gcc``), None when there is none or the platform is
    not Linux x86-64 (the only binary folder built here)."""
    if not (sys.platform.startswith("linux") and os.uname().machine in ("x86_64", "AMD64")):
        return None
    return shutil.which(os.environ.get("CC", "gcc"))


def fmi_headers() -> Path:
    """Folder of fmpy's copy of the FMI 2.0 and 3.0 headers."""
    import fmpy

    return Path(fmpy.__file__).parent / "c-code"


def digest(plant: CPlant) -> str:
    """Hex digest of everything the compiled FMU is built from."""
    h = hashlib.sha256(f"c-build {C_BUILD_VERSION} {plant.name} {plant.work}\0".encode())
    h.update(f"twin {Path(plant.twin).name}\0".encode())
    if plant.fmi != 2:
        h.update(f"fmi {plant.fmi}\0".encode())
    for src in sorted(Path(s) for s in plant.sources):
        h.update(src.name.encode() + b"\0" + src.read_bytes() + b"\0")
    return h.hexdigest()


def build_c_fmu(plant: CPlant, force: bool = False) -> Path:
    """Path of the (cached) compiled FMU of ``plant``; RuntimeError naming the step that failed
    (no compiler, compiler errors)."""
    key = digest(plant)
    target = cache_dir() / f"{plant.name}-c{'3' if plant.fmi == 3 else ''}-{key[:20]}.fmu"
    if target.is_file() and not force:
        return target
    cc = compiler()
    if cc is None:
        raise RuntimeError(f"no C compiler ({os.environ.get('CC', 'gcc')}) for the compiled "
                           f"{plant.name} FMU on {sys.platform}")
    with tempfile.TemporaryDirectory(prefix=f".build-{plant.name}-c-", dir=cache_dir()) as tmp:
        root = Path(tmp) / "fmu"
        identifier = _write_tree(plant, root, key)
        _compile(cc, root, identifier, PLATFORM3 if plant.fmi == 3 else PLATFORM)
        out = Path(tmp) / "out.fmu"
        _zip(root, out)
        os.replace(out, target)
    return target


def _write_tree(plant: CPlant, root: Path, key: str) -> str:
    """Write modelDescription.xml and sources/ under ``root``; return the model identifier."""
    src = root / "sources"
    src.mkdir(parents=True)
    guid = "{" + str(uuid.UUID(key[:32])) + "}"
    with zipfile.ZipFile(plant.twin) as z:
        description = ET.fromstring(z.read("modelDescription.xml"))
    if plant.variables is not None:
        plant.variables(description)
    identifier, refs, table = describe(description, guid)
    if plant.me_states:
        add_model_exchange(description, plant.me_states)
    for path in plant.sources:
        shutil.copy(path, src / Path(path).name)
    for name in _HEADERS[plant.fmi]:
        shutil.copy(fmi_headers() / name, src / name)
    _generate_casadi(plant.functions(), src)
    (src / "plant_table.h").write_text(
        table(plant.work, plant.label) + f"#define PLANT_ME_NX {len(plant.me_states or {})}\n"
        + plant.defines(refs) + "\n#endif\n")
    sources = sorted(p.name for p in src.glob("*.c"))
    (src / "buildDescription.xml").write_text(build_description(identifier, sources))
    if plant.fmi == 3:
        description = fmi3_description(description)
    for interface in ("ModelExchange", "CoSimulation"):       # FMI 2.0 sec. 3.3.1 and 4.3.1
        element = description.find(interface) if plant.fmi == 2 else None
        if element is not None:
            listed = ET.SubElement(element, "SourceFiles")
            for name in sources:
                ET.SubElement(listed, "File", name=name)
    (root / "modelDescription.xml").write_bytes(
        ET.tostring(description, encoding="UTF-8", xml_declaration=True))
    return identifier


def describe(root: ET.Element, guid: str) -> tuple[str, dict[str, int], Callable[[int, str], str]]:
    """Turn the twin's parsed model description into the compiled FMU's (in place: GUID,
    generation tool, no execution tool); return (model identifier, name -> value reference,
    writer of the head of ``plant_table.h``).  ValueError for a non-Real variable or value
    references that are not 0..n-1."""
    cs = root.find("CoSimulation")
    if cs is None:
        raise ValueError("the twin FMU has no CoSimulation element")
    identifier = cs.get("modelIdentifier")
    root.set("guid", guid)
    root.set("generationTool", f"cosim-adaptive C shell {C_BUILD_VERSION} (CasADi-generated C)")
    cs.set("needsExecutionTool", "false")
    start, settable, refs = [], [], {}
    for k, sv in enumerate(root.iter("ScalarVariable")):
        real, text = sv.find("Real"), sv.find("String")
        if int(sv.get("valueReference")) != k or (real is None and (
                text is None or text.get("start", "") != "" or sv.get("causality") != "parameter")):
            raise ValueError(f"variable {sv.get('name')}: only Real variables and String "
                             "parameters starting at '' with value references 0..n-1 are supported")
        refs[sv.get("name")] = k
        start.append(0.0 if real is None else float(real.get("start", "0")))
        settable.append(2 if real is None else
                        0 if sv.get("causality") in ("output", "calculatedParameter", "local") else 1)

    def head(work: int, label: str) -> str:
        values = ", ".join(repr(v) for v in start)
        flags = ", ".join(map(str, settable))
        return (f"/* generated by cosim.fmi.cbuild from the twin's model description */\n"
                f"#ifndef COSIM_PLANT_TABLE_H\n#define COSIM_PLANT_TABLE_H\n"
                f"#define PLANT_N_REAL {len(start)}\n#define PLANT_N_WORK {work}\n"
                f'#define PLANT_GUID "{guid}"\n#define PLANT_LABEL "{label}"\n'
                f"static const double PLANT_START[PLANT_N_REAL] = {{{values}}};\n"
                f"static const int PLANT_SETTABLE[PLANT_N_REAL] = {{{flags}}};\n")
    return identifier, refs, head


def add_model_exchange(root: ET.Element, states: Mapping[str, str]) -> None:
    """Declare a Model Exchange interface in a parsed model description (in place): the
    ``ModelExchange`` element (the CoSimulation element's identifier and state flags), each
    derivative variable's ``derivative`` attribute, ``<Derivatives>`` and the InitialUnknowns
    that then include the derivatives (``cosim.fmi.model_structure``)."""
    cs = root.find("CoSimulation")
    keys = ("modelIdentifier", "needsExecutionTool", "canBeInstantiatedOnlyOncePerProcess",
            "canNotUseMemoryManagementFunctions", "canGetAndSetFMUstate", "canSerializeFMUstate")
    me = ET.Element("ModelExchange", {k: cs.get(k) for k in keys if cs.get(k) is not None})
    me.tail = cs.tail
    root.insert(list(root).index(cs), me)
    index = {sv.get("name"): k for k, sv in enumerate(root.iter("ScalarVariable"), start=1)}
    variables = list(root.iter("ScalarVariable"))
    structure = root.find("ModelStructure")
    derivatives = ET.Element("Derivatives")
    for state, der in states.items():
        variables[index[der] - 1].find("Real").set("derivative", str(index[state]))
        ET.SubElement(derivatives, "Unknown", index=str(index[der]))
    outputs = structure.find("Outputs")
    structure.insert(0 if outputs is None else list(structure).index(outputs) + 1, derivatives)
    add_initial_unknowns(root)


def c_array(name: str, values: Sequence[int]) -> str:
    """``static const int name[n] = {...};`` (one line of plant_table.h)."""
    return f"static const int {name}[{max(1, len(values))}] = {{{', '.join(map(str, values)) or '0'}}};\n"


def _generate_casadi(functions: list, folder: Path) -> None:
    """CasADi's C of ``functions`` into ``folder/plant_casadi.{c,h}``."""
    import casadi as ca

    cg = ca.CodeGenerator("plant_casadi.c", {"with_header": True})
    for fn in functions:
        cg.add(fn)
    cg.generate(str(folder) + os.sep)


def build_description(identifier: str, sources: Sequence[str]) -> str:
    """``sources/buildDescription.xml``: one build configuration compiling ``sources`` (C99)."""
    files = "".join(f'      <SourceFile name="{s}"/>\n' for s in sources)
    return ('<?xml version="1.0" encoding="UTF-8"?>\n'
            '<fmiBuildDescription fmiVersion="3.0">\n'
            f'  <BuildConfiguration modelIdentifier="{identifier}">\n'
            '    <SourceFileSet language="C99">\n'
            f"{files}"
            "    </SourceFileSet>\n"
            '    <Library name="m"/>\n'
            "  </BuildConfiguration>\n"
            "</fmiBuildDescription>\n")


def _compile(cc: str, root: Path, identifier: str, platform: str) -> None:
    """Compile every ``sources/*.c`` into ``binaries/<platform>/<identifier>.so``."""
    src = root / "sources"
    out = root / "binaries" / platform / f"{identifier}.so"
    out.parent.mkdir(parents=True)
    # only the fmi2*/fmi3* functions exported (FMI2_Export, FMI3_Export): two compiled FMUs in one process share
    # the glue's and CasADi's function names, which must not resolve to each other
    cmd = [cc, "-std=c99", "-O2", "-fPIC", "-shared", "-fvisibility=hidden", "-I", str(src),
           "-o", str(out),
           *sorted(str(p) for p in src.glob("*.c")), "-lm"]
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"compiling {identifier}.so failed ({' '.join(cmd[:2])} ...):\n"
                           f"{done.stderr.strip()[-2000:]}")


def _zip(root: Path, out: Path) -> None:
    """Archive ``root`` as an FMU (modelDescription.xml first)."""
    files = sorted(p for p in root.rglob("*") if p.is_file())
    files.sort(key=lambda p: p.name != "modelDescription.xml")
    with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as z:
        for p in files:
            z.write(p, p.relative_to(root).as_posix())
