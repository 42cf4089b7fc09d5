"""FMI 3 arrays on a C Model Exchange FMU (der(x) = A x + u, arrays sized by the structural
parameter n): sizes from a structural parameter set in TOML, array parameters from TOML lists,
one column per element (1-based), connections whole (sizes checked) and per element, all checked
against the closed-form solution of the diagonal system."""
from __future__ import annotations

import csv
import shutil

import numpy as np
import pytest

from cosim.fmi import FMUComponent, FMUInputError
from tests.helpers import c_fmus, run_cli

RATES = np.array([1.0, 2.0, 3.0])  # A = -diag(RATES)


def exact(t, a, x0, u):
    """x(t) of der(x) = -a x + u (elementwise, u constant)."""
    t = np.asarray(t)[:, None]
    return x0 * np.exp(-a * t) + u / a * (1 - np.exp(-a * t))


def run(tmp_path, fmu, text):
    shutil.copy(fmu, tmp_path / "ss.fmu")
    (tmp_path / "s.toml").write_text(text)
    out = tmp_path / "o"
    r = run_cli("run", str(tmp_path / "s.toml"), "--out", str(out), "--quiet", "--no-plots")
    rows = list(csv.DictReader(open(out / "results.csv"))) if r.returncode != 2 else []
    return r, rows


A3 = "[[-1.0, 0.0, 0.0], [0.0, -2.0, 0.0], [0.0, 0.0, -3.0]]"


def test_structural_parameter_sizes_arrays_set_from_toml_lists(tmp_path, state_space_fmu):
    r, rows = run(tmp_path, state_space_fmu, f"""
connections = ["one.value -> a.u[2]"]
[simulation]
stop_time = 1.0
step = 0.1
rtol = 1e-9
[components.one]
source = "constant"
parameters = {{ value = 1.0 }}
[components.a]
fmu = "ss.fmu"
parameters = {{ n = 3, A = {A3}, x0 = [1.0, 2.0, 3.0], u = [0.5, 0.0, -1.0] }}
""")
    assert r.returncode == 0, r.stderr
    assert list(rows[0]) == ["time", "one.value", "a.x[1]", "a.x[2]", "a.x[3]"]
    t = np.array([float(x["time"]) for x in rows])
    x = np.array([[float(x[f"a.x[{i}]"]) for i in (1, 2, 3)] for x in rows])
    # u[1], u[3] hold their TOML start values; u[2] is driven by the source (1.0)
    np.testing.assert_allclose(x, exact(t, RATES, np.array([1, 2, 3.0]), np.array([0.5, 1.0, -1.0])),
                               atol=1e-6)


def test_whole_array_connection_with_zero_order_hold(tmp_path, state_space_fmu):
    """b.u = a.x held over each step; with gauss-seidel a steps first, so b steps from t with
    a's x(t + h): b(t + h) = b e^{-a h} + x_a(t + h) (1 - e^{-a h}) / a, x_a(t) = e^{-a t}."""
    h = 0.1
    r, rows = run(tmp_path, state_space_fmu, f"""
connections = ["a.x -> b.u"]
[simulation]
stop_time = 1.0
step = {h}
rtol = 1e-10
algorithm = "gauss-seidel"
[components.a]
fmu = "ss.fmu"
parameters = {{ n = 3, A = {A3}, x0 = [1.0, 1.0, 1.0] }}
[components.b]
fmu = "ss.fmu"
parameters = {{ n = 3, A = {A3}, x0 = [0.0, 0.0, 0.0] }}
[output]
variables = ["b.x", "b.u"]
""")
    assert r.returncode == 0, r.stderr
    assert list(rows[0]) == ["time"] + [f"b.{v}[{i}]" for v in "xu" for i in (1, 2, 3)]
    t = np.array([float(x["time"]) for x in rows])
    xb = np.array([[float(x[f"b.x[{i}]"]) for i in (1, 2, 3)] for x in rows])
    ref = [np.zeros(3)]
    for tk in t[:-1]:
        ref.append(ref[-1] * np.exp(-RATES * h) + np.exp(-RATES * (tk + h)) * (1 - np.exp(-RATES * h)) / RATES)
    np.testing.assert_allclose(xb, np.array(ref), atol=1e-7)
    np.testing.assert_allclose([float(x["b.u[3]"]) for x in rows[:-1]], np.exp(-3 * (t[:-1] + h)), atol=1e-7)


def test_array_sizes_are_checked(tmp_path, state_space_fmu):
    r, _ = run(tmp_path, state_space_fmu, """
connections = ["a.x -> b.u"]
[simulation]
stop_time = 1.0
step = 0.1
[components.a]
fmu = "ss.fmu"
parameters = { n = 3, A = [-1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0], x0 = [1.0, 1.0, 1.0] }
[components.b]
fmu = "ss.fmu"
""")
    assert r.returncode == 2
    assert r.stderr.strip() == "cosim: error: connection 'a.x -> b.u': a.x has 3 elements, b.u has 2"
    with pytest.raises(FMUInputError, match="'A' has 9 elements, got 4 values"):
        FMUComponent("a", state_space_fmu, parameters={"n": 3, "A": [-1.0, 0.0, 0.0, -1.0]})


def test_inspect_lists_dimensions_and_validation(state_space_fmu, tmp_path, capsys):
    from cosim.commands.cli import main

    assert main(["inspect", str(state_space_fmu)]) == 0
    out = capsys.readouterr().out.splitlines()
    rows = {l.split()[0]: l.split()[1:] for l in out[3:-1]}
    assert rows["n"][:4] == ["structuralParameter", "fixed", "UInt64", "2"]
    assert rows["A"][:5] == ["parameter", "fixed", "Float64", "-1,0,0,-2", "[n,n]"]
    assert rows["x"][:4] == ["output", "continuous", "Float64", "[n]"]
    assert out[-1] == "fmpy validation: no problems"
    # a description that fmpy finds fault with (no InitialUnknowns): its finding is printed
    import zipfile

    xml = (c_fmus.SOURCES / "vanderpol.xml").read_text().replace("$guid", "{0}").replace(
        "$model_identifier", "vdp")
    broken = tmp_path / "broken.fmu"
    with zipfile.ZipFile(broken, "w") as z:
        z.writestr("modelDescription.xml", "\n".join(
            l for l in xml.splitlines() if "InitialUnknown" not in l))
    assert main(["inspect", str(broken)]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[-2:] == ["fmpy validation: 1 problem:",
                        "  ModelStructure/InitialUnknowns does not contain the expected set of "
                        "variables. Expected {der(x0), der(x1)} but was {}."]
