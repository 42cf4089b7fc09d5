"""InitialUnknowns of the FMUs this project builds (pythonfmu 0.7 writes none): the same set as
the hand-written FMI 2.0 descriptions of the test FMUs, and fmpy's validation finds no problem
in the bundled, wrapped and exported FMUs."""
from __future__ import annotations

import xml.etree.ElementTree as ET
import zipfile

import pytest
from fmpy.validation import validate_fmu

from cosim.fmi.model_structure import add_initial_unknowns, initial_unknown_indices
from tests.helpers import ROOT, c_fmus

FMI2_SOURCES = [p for p in sorted(c_fmus.SOURCES.glob("*.xml"))
                if 'fmiVersion="2.0"' in p.read_text() and "<InitialUnknowns>" in p.read_text()]


@pytest.mark.parametrize("xml", FMI2_SOURCES, ids=lambda p: p.stem)
def test_the_computed_set_is_the_hand_written_one(xml):
    root = ET.fromstring(xml.read_text().replace("$guid", "{0}").replace("$model_identifier", "m"))
    written = [int(u.get("index")) for u in root.find("ModelStructure/InitialUnknowns")]
    root.find("ModelStructure").remove(root.find("ModelStructure/InitialUnknowns"))
    assert initial_unknown_indices(root) == sorted(written)
    add_initial_unknowns(root)
    assert [int(u.get("index")) for u in root.find("ModelStructure/InitialUnknowns")] == sorted(written)


def test_bundled_and_wrapped_fmus_pass_fmpy_validation():
    from cosim.fmus.mujoco_pendulum import build as mujoco_pendulum
    from cosim.fmus.pendulum import build as pendulum

    for fmu in (pendulum(), mujoco_pendulum()):
        assert validate_fmu(str(fmu)) == [], fmu.name
        with zipfile.ZipFile(fmu) as z:
            root = ET.fromstring(z.read("modelDescription.xml"))
        outputs = [int(u.get("index")) for u in root.find("ModelStructure/Outputs")]
        assert [int(u.get("index")) for u in root.find("ModelStructure/InitialUnknowns")] == outputs


def test_an_exported_controller_passes_fmpy_validation(tmp_path):
    from cosim.commands.cli import main

    out = tmp_path / "Ctrl.fmu"
    assert main(["export-fmu", str(ROOT / "scenarios" / "pendulum_lqr.toml"), "--component", "ctrl",
                 "--out", str(out)]) == 0
    assert validate_fmu(str(out)) == []
