"""Every FMI 3 variable type through ``cosim run`` on a C feedthrough FMU (y_T = u_T): values set
from TOML, connected between FMUs, recorded exactly in results.csv (64-bit integers to the last
digit, Strings as quoted CSV text, Binary as hex); lossy or impossible connections refused; clocked
FMUs refused up front."""
from __future__ import annotations

import csv
import json
import shutil
import zipfile

import numpy as np
import pytest

from cosim.fmi import FMUComponent, FMUInputError
from tests.helpers import run_cli

VALUES = ("{ u_Float32 = 0.1, u_Float64 = -1.5e-300, u_Int8 = -128, u_UInt8 = 255, u_Int16 = -32768, "
          "u_UInt16 = 65535, u_Int32 = -2147483648, u_UInt32 = 4294967295, "
          "u_Int64 = 9223372036854775807, u_Boolean = true, u_String = 'say \"hi\", then go', "
          "u_Binary = \"00ff7f\", u_Enumeration = 3 }")


def run(tmp_path, fmu, body, *extra):
    shutil.copy(fmu, tmp_path / "all_types.fmu")
    top, rest = body.split("\n", 1) if body.startswith("connections") else ("", body)
    (tmp_path / "s.toml").write_text(top + "\n[simulation]\nstop_time = 0.2\nstep = 0.1\n" + rest)
    out = tmp_path / "o"
    r = run_cli("run", str(tmp_path / "s.toml"), "--out", str(out), "--quiet", "--no-plots", *extra)
    return r, out


def test_every_type_set_from_toml_is_recorded_exactly(tmp_path, all_types_fmu):
    # UInt64's largest value does not fit TOML's 64-bit signed integers: it comes from a connection
    # test below; here every other type at an extreme of its range
    r, out = run(tmp_path, all_types_fmu, f"[components.a]\nfmu = \"all_types.fmu\"\nparameters = {VALUES}\n")
    assert r.returncode == 0, r.stderr
    lines = (out / "results.csv").read_text().splitlines()
    header = next(csv.reader([lines[0]]))
    last = dict(zip(header, next(csv.reader([lines[-1]]))))
    expected = {"a.y_Float32": repr(float(np.float32(0.1))), "a.y_Float64": "-1.5e-300",
                "a.y_Int8": "-128", "a.y_UInt8": "255", "a.y_Int16": "-32768", "a.y_UInt16": "65535",
                "a.y_Int32": "-2147483648", "a.y_UInt32": "4294967295",
                "a.y_Int64": "9223372036854775807", "a.y_Boolean": "1",
                "a.y_String": 'say "hi", then go', "a.y_Binary": "00ff7f", "a.y_Enumeration": "3"}
    assert {k: last[k] for k in expected} == expected
    assert '"say ""hi"", then go"' in lines[-1] and '"00ff7f"' in lines[-1]  # quoted CSV text
    assert ",9223372036854775807," in lines[-1]  # not through a float (9.223372036854776e+18)


def test_events_set_inputs_of_every_type(tmp_path, all_types_fmu):
    """An [[events]] table sets String, Int64, Boolean and Float32 inputs at t = 0.1 s: the
    feedthrough FMU's outputs carry them exactly from then on; a String for an Int32 input is
    refused before the run (exit 2, naming the input)."""
    body = ('[components.a]\nfmu = "all_types.fmu"\n[[events]]\ntime = 0.1\n'
            'set = { "a.u_String" = "now", "a.u_Int64" = -9223372036854775807, '
            '"a.u_Boolean" = true, "a.u_Float32" = 2 }\n')
    r, out = run(tmp_path, all_types_fmu, body)
    assert r.returncode == 0, r.stderr
    rows = list(csv.DictReader((out / "results.csv").read_text().splitlines()))
    first, last = rows[0], rows[-1]
    assert first["a.y_String"] == "" and first["a.y_Int64"] == "0"
    assert last["a.y_String"] == "now" and last["a.y_Int64"] == "-9223372036854775807"
    assert last["a.y_Boolean"] == "1" and float(last["a.y_Float32"]) == 2.0
    bad = '[components.a]\nfmu = "all_types.fmu"\n[[events]]\ntime = 0.1\nset = { "a.u_Int32" = "x" }\n'
    (tmp_path / "bad").mkdir()
    r, _ = run(tmp_path / "bad", all_types_fmu, bad)
    assert r.returncode == 2 and "u_Int32" in r.stderr, r.stderr


def two_fmus(connections: list[str]) -> str:
    """A scenario body: sources three (3.0) and half (2.5), FMUs a (VALUES) and b (start values)."""
    return f"""connections = {json.dumps(connections)}
[components.three]
source = "constant"
parameters = {{ value = 3.0 }}
[components.half]
source = "constant"
parameters = {{ value = 2.5 }}
[components.a]
fmu = "all_types.fmu"
parameters = {VALUES}
[components.b]
fmu = "all_types.fmu"
"""


def test_connections_between_types(tmp_path, all_types_fmu):
    r, out = run(tmp_path, all_types_fmu, two_fmus([
        "a.y_Int64 -> b.u_Int64", "a.y_String -> b.u_String", "a.y_Int8 -> b.u_Float64",
        "a.y_UInt32 -> b.u_UInt64", "a.y_Boolean -> b.u_Int16", "three.value -> b.u_Int32"]))
    assert r.returncode == 0, r.stderr
    last = list(csv.DictReader(open(out / "results.csv")))[-1]
    assert last["b.y_Int64"] == "9223372036854775807" and last["b.y_String"] == 'say "hi", then go'
    assert last["b.y_Float64"] == "-128.0" and last["b.y_UInt64"] == "4294967295"
    assert last["b.y_Int16"] == "1" and last["b.y_Int32"] == "3"


@pytest.mark.parametrize("conn, code, message", [
    ("a.y_String -> b.u_Float64", 2, "cannot connect a String output to a number input"),
    ("a.y_Binary -> b.u_String", 2, "cannot connect a Binary output to a String input"),
    ("half.value -> b.u_Int32", 1, "'u_Int32' (Int32) cannot take 2.5: 2.5 is not an integer"),
    ("a.y_UInt8 -> b.u_Int8", 1, "'u_Int8' (Int8) cannot take 255: 255 is outside the range"),
])
def test_lossy_or_impossible_connections_are_refused(tmp_path, all_types_fmu, conn, code, message):
    r, _ = run(tmp_path, all_types_fmu, two_fmus([conn]))
    assert r.returncode == code, r.stderr
    assert message in r.stderr and "Traceback" not in r.stderr


def test_wrong_toml_values_are_refused(all_types_fmu):
    with pytest.raises(FMUInputError, match=r"'u_UInt8' \(UInt8\) must be in \[0, 255\], got 256"):
        FMUComponent("a", all_types_fmu, parameters={"u_UInt8": 256})
    with pytest.raises(FMUInputError, match="'u_String' expects a string, got 3"):
        FMUComponent("a", all_types_fmu, parameters={"u_String": 3})
    with pytest.raises(FMUInputError, match="'u_Int32' is a scalar, got the list"):
        FMUComponent("a", all_types_fmu, parameters={"u_Int32": [1, 2]})


CLOCKED = """<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="Clocked" instantiationToken="{x}">
  <ModelExchange modelIdentifier="clocked"/>
  <ModelVariables>
    <Clock name="tick" valueReference="1" causality="input" variability="discrete" intervalVariability="constant" intervalDecimal="0.1"/>
  </ModelVariables>
  <ModelStructure/>
</fmiModelDescription>
"""


def test_clocks_in_model_exchange_are_refused_up_front(tmp_path):
    """Clocked FMUs run in Co-Simulation with event mode or Scheduled Execution
    (tests/fmi/test_fmi3_clocks.py); Model Exchange clocks are refused before anything runs."""
    fmu = tmp_path / "clocked.fmu"
    with zipfile.ZipFile(fmu, "w") as z:
        z.writestr("modelDescription.xml", CLOCKED)
    (tmp_path / "s.toml").write_text('[simulation]\nstop_time = 1.0\nstep = 0.1\n'
                                     '[components.c]\nfmu = "clocked.fmu"\n')
    r = run_cli("run", str(tmp_path / "s.toml"), "--out", str(tmp_path / "o"), "--quiet")
    assert r.returncode == 2
    assert r.stderr.strip() == ("cosim: error: FMU clocked.fmu has clocks but no Co-Simulation "
                                "interface with event mode (hasEventMode): its clocks cannot be "
                                "driven in Co-Simulation")


FMI2_SLAVE = '''
from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Integer, Real, String


class Echo(Fmi2Slave):
    """FMI 2.0 feedthrough of every FMI 2 type: y_T = u_T at the end of each step."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u_r, self.u_i, self.u_b, self.u_s = 0.0, 0, False, ""
        self.y_r, self.y_i, self.y_b, self.y_s = 0.0, 0, False, ""
        for cls, n in ((Real, "r"), (Integer, "i"), (Boolean, "b"), (String, "s")):
            self.register_variable(cls(f"u_{n}", causality=Fmi2Causality.input))
            self.register_variable(cls(f"y_{n}", causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        self.y_r, self.y_i, self.y_b, self.y_s = self.u_r, self.u_i, self.u_b, self.u_s
        return True
'''


def test_fmi2_types_through_a_pythonfmu_fmu(tmp_path):
    from cosim.fmi.builder import build_fmu

    (tmp_path / "echo_slave.py").write_text(FMI2_SLAVE)
    fmu = build_fmu(tmp_path / "echo_slave.py", packages=())
    shutil.copy(fmu, tmp_path / "echo.fmu")
    (tmp_path / "s.toml").write_text(
        '[simulation]\nstop_time = 0.2\nstep = 0.1\n[components.e]\nfmu = "echo.fmu"\n'
        "parameters = { u_r = 0.1, u_i = -2147483648, u_b = true, u_s = 'a, \"b\"' }\n")
    r = run_cli("run", str(tmp_path / "s.toml"), "--out", str(tmp_path / "o"), "--quiet", "--no-plots")
    assert r.returncode == 0, r.stderr
    last = list(csv.DictReader(open(tmp_path / "o" / "results.csv")))[-1]
    assert {k: last[f"e.y_{k}"] for k in "ribs"} == {"r": "0.1", "i": "-2147483648", "b": "1",
                                                      "s": 'a, "b"'}
