"""Structure-aware fuzzing (hypothesis) of the XML inside archives (issue 28, item 7): the
compiled pendulum FMU's modelDescription.xml and the SystemStructure.ssd of an SSP exported from
``scenarios/pendulum_lqr.toml``, mutated element by element -- elements dropped or duplicated,
attributes set to empty, negative, huge, NaN or non-numeric text, the text cut short -- then
read by ``cosim inspect`` and run by ``cosim run`` (default isolation).  Every mutation ends
with exit 0, 1 or 2, one line for bad input, never a Python traceback (an exception escaping
``cosim.commands.cli.main`` fails the test), and nothing written outside the run's folder."""
from __future__ import annotations

import contextlib
import io
import os
import tempfile
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cosim.commands.cli import main

ROOT = Path(__file__).resolve().parents[2]
VALUES = st.sampled_from(["", "-1", "0", "1e400", "nan", "-inf", "abc", "99999999999",
                          "input", "output", "parameter", "fixed", "exact", "x" * 300,
                          "\u00e9\u00e8", "1.5", "true"])
#: one mutation: (kind, element index, attribute index, value, cut fraction)
MUTATION = st.tuples(st.sampled_from(["drop", "attr", "dup", "cut"]), st.integers(0, 10_000),
                     st.integers(0, 50), VALUES, st.floats(0.0, 1.0))


def mutate(xml: bytes, mutations) -> bytes:
    """``xml`` with ``mutations`` applied in turn (ElementTree; namespaces kept as written)."""
    for kind, k, a, value, frac in mutations:
        if kind == "cut":
            return xml[:int(len(xml) * frac)]
        tree = ET.ElementTree(ET.fromstring(xml))
        nodes = [(p, c) for p in tree.iter() for c in p]
        if not nodes:
            return xml
        parent, node = nodes[k % len(nodes)]
        if kind == "drop":
            parent.remove(node)
        elif kind == "dup":
            parent.append(ET.fromstring(ET.tostring(node)))
        elif node.attrib:
            key = sorted(node.attrib)[a % len(node.attrib)]
            node.set(key, value)
        xml = ET.tostring(tree.getroot(), encoding="utf-8", xml_declaration=True)
    return xml


def rezip(src: Path, dst: Path, member: str, data: bytes) -> None:
    """A copy of archive ``src`` at ``dst`` with ``member`` replaced by ``data``."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            zout.writestr(item, data if item.filename == member else zin.read(item.filename))


def _cli(*argv: str) -> tuple[int, str]:
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            code = main([*argv, "--quiet"]) if argv[0] == "run" else main(list(argv))
        except SystemExit as exc:  # argparse's own one-line errors
            code = exc.code
    return code, err.getvalue()


def _check(code, err: str) -> None:
    assert code in (0, 1, 2), (code, err)
    assert "Traceback" not in err, err
    if code == 2:
        assert err.strip() and len(err.strip().splitlines()) == 1, err


@pytest.fixture(scope="module")
def pendulum_c_fmu() -> Path:
    from cosim.fmus.pendulum import build_compiled

    return build_compiled()


@pytest.fixture(scope="module")
def lqr_ssp(tmp_path_factory) -> Path:
    from cosim.ssp.writer import write_ssp

    out = tmp_path_factory.mktemp("ssp") / "pendulum_lqr.ssp"
    write_ssp(ROOT / "scenarios" / "pendulum_lqr.toml", out)
    return out


SCENARIO = """
name = "fuzz_md"
connections = ["u.value -> plant.force"]
[simulation]
stop_time = 0.03
step = 0.01
[components.plant]
fmu = "{fmu}"
[components.u]
source = "constant"
parameters = {{ value = 1.0 }}
[output]
variables = ["plant.theta1"]
plots = false
"""


@settings(max_examples=40, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(mutations=st.lists(MUTATION, min_size=1, max_size=3), run=st.integers(0, 4))
def test_mutated_model_descriptions_end_in_one_line_or_a_run(pendulum_c_fmu, mutations, run):
    """``cosim inspect`` on every example, ``cosim run`` (a constant force into the plant, three
    steps, the default process isolation) on about one in five."""
    original = zipfile.ZipFile(pendulum_c_fmu).read("modelDescription.xml")
    with tempfile.TemporaryDirectory() as work:
        root = Path(work)
        fmu = root / "p.fmu"
        rezip(pendulum_c_fmu, fmu, "modelDescription.xml", mutate(original, mutations))
        _check(*_cli("inspect", str(fmu)))
        if run == 0:
            (root / "s.toml").write_text(SCENARIO.format(fmu=fmu))
            _check(*_cli("run", str(root / "s.toml"), "--out", str(root / "out")))
        assert set(os.listdir(root)) <= {"p.fmu", "s.toml", "out"}


@settings(max_examples=15, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(mutations=st.lists(MUTATION, min_size=1, max_size=3))
def test_mutated_ssds_end_in_one_line_or_a_run(lqr_ssp, mutations):
    original = zipfile.ZipFile(lqr_ssp).read("SystemStructure.ssd")
    with tempfile.TemporaryDirectory() as work:
        root = Path(work)
        ssp = root / "m.ssp"
        rezip(lqr_ssp, ssp, "SystemStructure.ssd", mutate(original, mutations))
        _check(*_cli("run", str(ssp), "--out", str(root / "out"), "--set",
                     "simulation.stop_time=0.05"))
        assert set(os.listdir(root)) <= {"m.ssp", "out"}


def test_the_mutations_reach_the_reader(pendulum_c_fmu):
    """The harness is not vacuous: a dropped ModelVariables is refused in one line, exit 2, and
    the unmutated description is read (exit 0)."""
    original = zipfile.ZipFile(pendulum_c_fmu).read("modelDescription.xml")
    with tempfile.TemporaryDirectory() as work:
        fmu = Path(work) / "p.fmu"
        rezip(pendulum_c_fmu, fmu, "modelDescription.xml", original)
        assert _cli("inspect", str(fmu))[0] == 0
        bad = original.replace(b"<ModelVariables>", b"<ModelVariablez>").replace(
            b"</ModelVariables>", b"</ModelVariablez>")
        rezip(pendulum_c_fmu, fmu, "modelDescription.xml", bad)
        code, err = _cli("inspect", str(fmu))
        assert code == 2 and len(err.strip().splitlines()) == 1, err
