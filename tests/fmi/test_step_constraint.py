"""``cosim.fmi.step_constraint``: which communication steps a fixed internal step admits, and
the annotation's place in an FMI 2.0 model description (checked against the FMI schema)."""
from __future__ import annotations

import xml.etree.ElementTree as ET

import pytest

from cosim.fmi.step_constraint import StepConstraint, annotate, step_problem

VALUES = {"dt": 0.001, "n": 0, "n5": 5}


@pytest.mark.parametrize("constraint, h, ok", [
    (StepConstraint("dt"), 0.02, True),            # 20 x 1 ms
    (StepConstraint("dt"), 0.1, True),             # 0.1 / 0.001 is 100.00000000000001 in floats
    (StepConstraint("dt"), 0.0015, False),
    (StepConstraint("dt"), 0.0005, False),         # below the internal step
    (StepConstraint("dt", "n"), 0.003, True),      # substeps 0: any integer multiple
    (StepConstraint("dt", "n5"), 0.005, True),
    (StepConstraint("dt", "n5"), 0.004, False),    # a multiple, but not 5 x
    (StepConstraint(0.25), 1.0, True),             # FMI 3.0 fixedInternalStepSize
    (StepConstraint(0.25), 0.6, False),
])
def test_which_steps_a_fixed_internal_step_admits(constraint, h, ok):
    assert (step_problem(constraint, VALUES.__getitem__, h) is None) == ok


def test_the_annotation_sits_where_the_fmi2_schema_puts_it():
    """Between DefaultExperiment and ModelVariables; names must be parameters of the right type."""
    root = ET.fromstring(
        '<fmiModelDescription fmiVersion="2.0" modelName="m" guid="g"><CoSimulation modelIdentifier="m"/>'
        '<DefaultExperiment stopTime="1"/><ModelVariables>'
        '<ScalarVariable name="dt" valueReference="0" causality="parameter" variability="fixed">'
        '<Real start="0.001"/></ScalarVariable>'
        '<ScalarVariable name="n" valueReference="1" causality="parameter" variability="fixed">'
        '<Integer start="0"/></ScalarVariable></ModelVariables><ModelStructure/></fmiModelDescription>')
    annotate(root, "dt", "n")
    assert [e.tag for e in root] == ["CoSimulation", "DefaultExperiment", "VendorAnnotations",
                                     "ModelVariables", "ModelStructure"]
    node = root.find("VendorAnnotations/Tool[@name='cosim-adaptive']/StepConstraint")
    assert node.attrib == {"internalStep": "dt", "substeps": "n"}
    with pytest.raises(ValueError, match="'n' is not a Real parameter"):
        annotate(root, "n")
