"""Property-based input fuzzing (hypothesis): mutated scenario and suite files -- keys renamed,
dropped or added, values of every TOML type (NaN and inf included), broken encodings, random
connection strings -- always end with exit code 0, 1 or 2 and one line for bad input, never a
Python traceback (an exception escaping ``cosim.commands.cli.main`` fails the test)."""
from __future__ import annotations

import contextlib
import io
import tempfile
import tomllib
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cosim.commands.cli import main
from cosim.core.toml_writer import dumps

BASE = """
name = "fuzz"
seed = 1
connections = ["src.value -> ctrl.measurement"]

[simulation]
stop_time = 0.3
step = 0.1
algorithm = "gauss-seidel"

[components.src]
source = "sine"
parameters = { amplitude = 2.0, frequency_hz = 0.5 }

[components.ctrl]
controller = "pid"
step = 0.1
parameters = { kp = 1.0, ki = 0.5 }

[[events]]
time = 0.1
set = { "ctrl.setpoint" = 1.0 }

[output]
variables = ["src.value", "ctrl.command"]
plots = false

[metrics]
peak = { kind = "max", signal = "src.value" }
"""

SUITE = """
description = "fuzzed"
[defaults]
band = 0.1
decimate = 2
[[case]]
name = "one"
scenario = "s.toml"
metrics = ["peak"]
tolerances = { "src.value" = { atol = 0.01 } }
"""

KEYS = st.sampled_from(["name", "seed", "stop_time", "step", "start_time", "algorithm", "rtol", "time",
                        "set", "parameters", "source", "controller", "plant", "fmu", "variables",
                        "kind", "signal", "amplitude", "kp", "scenario", "signals", "decimate",
                        "band", "tolerances", "metrics", "case", "defaults", "x", ""]) | st.text(max_size=8)
SCALARS = (st.integers(-10**6, 10**6) | st.floats(allow_nan=True, allow_infinity=True) | st.booleans()
           | st.text(max_size=12) | st.sampled_from(["src.value", "ctrl.command", "a.b -> c.d", "->", "."]))
VALUES = st.recursive(SCALARS, lambda inner: st.lists(inner, max_size=3)
                      | st.dictionaries(KEYS, inner, max_size=3), max_leaves=6)
CONNECTIONS = st.lists(st.text(alphabet="srcvalueltm.-> _", max_size=30), max_size=3)


def _paths(d, prefix=()):
    """Every (path, container) in a nested dict/list tree."""
    yield prefix
    if isinstance(d, dict):
        for k, v in d.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(d, list):
        for i, v in enumerate(d):
            yield from _paths(v, prefix + (i,))


def _mutate(data: dict, draw) -> dict:
    paths = [p for p in _paths(data) if p]
    for _ in range(draw(st.integers(1, 3))):
        if not paths:
            break
        path = draw(st.sampled_from(paths))
        parent = data
        for p in path[:-1]:
            parent = parent[p]
        op = draw(st.sampled_from(["replace", "delete", "rename", "add"]))
        last = path[-1]
        try:
            if op == "replace":
                parent[last] = draw(VALUES)
            elif op == "delete":
                del parent[last]
            elif op == "rename" and isinstance(parent, dict):
                parent[draw(KEYS)] = parent.pop(last)
            elif op == "add" and isinstance(parent, dict):
                parent[draw(KEYS)] = draw(VALUES)
        except (KeyError, IndexError, TypeError):
            pass
        paths = [p for p in _paths(data) if p]
    return data


@st.composite
def scenario_bytes(draw):
    data = tomllib.loads(BASE)
    kind = draw(st.sampled_from(["mutate", "connections", "bytes"]))
    if kind == "connections":
        data["connections"] = draw(CONNECTIONS)
    elif kind == "mutate":
        data = _mutate(data, draw)
    try:
        text = dumps(data).encode()
    except (TypeError, ValueError):  # a key the writer cannot write: keep the base
        text = BASE.encode()
    if kind == "bytes":
        pos = draw(st.integers(0, len(text)))
        text = text[:pos] + draw(st.binary(min_size=1, max_size=4)) + text[pos:]
    return text


def _cli(*argv: str) -> tuple[int, str]:
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            code = main(list(argv))
        except SystemExit as exc:  # argparse's own one-line errors
            code = exc.code
    return code, err.getvalue()


def _check(code: int, err: str) -> None:
    assert code in (0, 1, 2), (code, err)
    assert "Traceback" not in err
    if code == 2:
        assert err.strip() and len(err.strip().splitlines()) == 1, err


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scenario_bytes())
def test_mutated_scenarios_end_with_exit_0_1_or_2(text):
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "s.toml"
        p.write_bytes(text)
        _check(*_cli("run", str(p), "--out", str(Path(d) / "out"), "--quiet", "--no-plots"))


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.text(alphabet="abcdefghijklmnopqrstuvwxyz_.=[]{}\"0123456789-+ ", max_size=40), max_size=3))
def test_random_set_overrides_end_with_exit_0_1_or_2(overrides):
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "s.toml"
        p.write_text(BASE)
        args = [a for o in overrides for a in ("--set", o)]
        _check(*_cli("run", str(p), "--out", str(Path(d) / "out"), "--quiet", "--no-plots", *args))


@st.composite
def suite_bytes(draw):
    data = _mutate(tomllib.loads(SUITE), draw)
    try:
        text = dumps(data).encode()
    except (TypeError, ValueError):
        text = SUITE.encode()
    if draw(st.booleans()):
        pos = draw(st.integers(0, len(text)))
        text = text[:pos] + draw(st.binary(min_size=1, max_size=3)) + text[pos:]
    return text


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(suite_bytes())
def test_mutated_suites_end_with_exit_0_1_or_2(text):
    with tempfile.TemporaryDirectory() as d:
        root = Path(d)
        (root / "s.toml").write_text(BASE)
        (root / "suite.toml").write_text(SUITE)
        assert _cli("regress", str(root / "suite.toml"), "--out", str(root / "u"), "--update", "--jobs", "1")[0] == 0
        (root / "suite.toml").write_bytes(text)
        _check(*_cli("regress", str(root / "suite.toml"), "--out", str(root / "o"), "--jobs", "1", "--no-plots"))
