"""benchmarks/adaptation.py: gymnasium's MuJoCo models through ``cosim wrap mujoco`` and the
controllers' reduced model from the plant FMU (``model = "fmu"``), checked against MuJoCo.

References, independent of the project's code paths:
- the wrapped FMUs step as MuJoCo itself steps the gymnasium file (``mj_step``, RK4), with the
  benchmark's mismatches set both ways (FMU parameters vs MjModel fields by hand);
- the project's LQR gain equals ``control.dlqr`` on MuJoCo's own one-step map within 3 %
  (issue 24).  ``mujoco.mjd_transitionFD`` refuses the RK4 integrator these files use ("RK4
  integrator is not supported"), so the map is differentiated here by central differences of
  ``mj_step`` (the same RK4 step the plant takes) over one control step.
"""
from __future__ import annotations

import numpy as np
import pytest

from tests.helpers import load_benchmark

bench = load_benchmark("adaptation")
ac = bench.ac

KEYS = ("inverted_pendulum", "inverted_double_pendulum", "reacher")


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    return bench.wrap_all(KEYS, tmp_path_factory.mktemp("gym_fmus"))


def mujoco_model(key: str, params: dict):
    """MjModel of the gymnasium file with FMU-named parameters written into it by hand."""
    import mujoco

    m = mujoco.MjModel.from_xml_path(str(ac.asset(key)))
    bodies = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, i) for i in range(m.nbody)]
    acts = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, i) or f"actuator{i}"
            for i in range(m.nu)]
    for name, value in params.items():
        elem, field = name.rsplit(".", 1)
        if field == "mass":
            b = bodies.index(elem)
            m.body_inertia[b] *= value / m.body_mass[b]
            m.body_mass[b] = value
        elif field == "gear":
            m.actuator_gear[acts.index(elem), 0] = value
        elif field.endswith("_0"):
            continue
        else:
            j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, elem)
            if field == "stiffness":
                m.jnt_stiffness[j] = value
            else:
                getattr(m, f"dof_{field}")[m.jnt_dofadr[j]] = value
    return m


def one_step_map(key: str, h: float, eps: float = 1e-6, params: dict | None = None):
    """(Ad, Bd) of the controlled states over one step h of mj_step, by central differences;
    states ordered as the benchmark's (``<joint>.q`` then ``<joint>.qd``); ``params``: FMU-named
    parameters written into the model first (``mujoco_model``)."""
    import mujoco

    m = mujoco_model(key, params or {})
    d = mujoco.MjData(m)
    p = ac.ALL_PLANTS[key]
    jids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, j) for j in p.joints]
    qi = [int(m.jnt_qposadr[j]) for j in jids]
    vi = [int(m.jnt_dofadr[j]) for j in jids]
    n = round(h / m.opt.timestep)

    def step(x, u):
        mujoco.mj_resetData(m, d)
        d.qpos[qi], d.qvel[vi] = x[:len(qi)], x[len(qi):]
        d.ctrl[:] = u
        for _ in range(n):
            mujoco.mj_step(m, d)
        return np.concatenate([d.qpos[qi], d.qvel[vi]])

    nx, nu = 2 * len(jids), m.nu
    x0, u0 = np.zeros(nx), np.zeros(nu)
    Ad = np.column_stack([(step(x0 + eps * e, u0) - step(x0 - eps * e, u0)) / (2 * eps)
                          for e in np.eye(nx)])
    Bd = np.column_stack([(step(x0, u0 + eps * e) - step(x0, u0 - eps * e)) / (2 * eps)
                          for e in np.eye(nu)])
    return Ad, Bd


@pytest.mark.parametrize("key", KEYS)
def test_wrapped_gymnasium_model_steps_as_mujoco(fmus, key):
    """The FMU of the gymnasium file, mismatch 'all' and the medium start set as FMU
    parameters, follows MuJoCo's own mj_step loop on the file with the same values."""
    import fmpy
    import mujoco

    p = ac.PLANTS[key]
    params = {**ac.mismatch(key, "all"), **p.starts["medium"]}
    assert params, "the mismatch must change the plant"
    inputs = bench.actuators(key)
    h, t_end = p.step, 0.4
    u = np.linspace(0.2, -0.3, len(inputs))
    res = fmpy.simulate_fmu(str(fmus[key]), stop_time=t_end, step_size=h, output_interval=h,
                            start_values=params, output=p.states,
                            input=np.array([(0.0, *u), (t_end, *u)],
                                           dtype=[("time", float)] + [(n, float) for n in inputs]))
    m = mujoco_model(key, params)
    d = mujoco.MjData(m)
    for name, value in p.starts["medium"].items():
        d.qpos[m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name[:-4])]] = value
    d.ctrl[:] = u
    for _ in range(round(t_end / m.opt.timestep)):
        mujoco.mj_step(m, d)
    jids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, j) for j in p.joints]
    expected = np.concatenate([d.qpos[m.jnt_qposadr[jids]], d.qvel[m.jnt_dofadr[jids]]])
    got = np.array([res[s][-1] for s in p.states])
    assert np.max(np.abs(expected)) > 1e-3          # it moved
    np.testing.assert_allclose(got, expected, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("key", KEYS)
def test_project_lqr_equals_dlqr_on_mujoco_map(fmus, key, tmp_path):
    """The benchmark's LQR (``model = "fmu"``, discrete design at the control step) has the gain
    of control.dlqr on MuJoCo's one-step map, within 3 % (issue 24, Done when)."""
    import control

    p = ac.PLANTS[key]
    case = ac.Case(p, "nominal", p.default_start)
    row = bench.run_one((case, "lqr", str(fmus[key]), 2 * p.step, str(tmp_path / "run")))
    assert row["status"] == "ok", row
    K = np.asarray(row["K"], float).reshape(len(bench.actuators(key)), len(p.states))
    Ad, Bd = one_step_map(key, p.step)
    K_ref, _, _ = control.dlqr(Ad, Bd, np.diag(p.q), np.diag(p.r))
    assert np.linalg.norm(K - K_ref) <= 0.03 * np.linalg.norm(K_ref), (K, K_ref)
    big = np.abs(K_ref) > 0.05 * np.abs(K_ref).max()
    np.testing.assert_allclose(K[big], K_ref[big], rtol=0.03)


def test_lqr_on_gymnasium_pendulum_behaves(fmus, tmp_path):
    """Smoke-sized benchmark runs, judged on behaviour: the LQR brings the nominal
    InvertedPendulum back from 0.2 rad; the mismatch 'all' costs it more from the same start;
    at the sweep's largest start it loses the pendulum (the start range reaches LQR's limit)."""
    p = ac.PLANTS["inverted_pendulum"]
    fmu = str(fmus[p.key])
    rows = {(m, s): bench.run_one((ac.Case(p, m, s), "lqr", fmu, None, str(tmp_path / f"{m}{s}")))
            for m, s in (("nominal", "medium"), ("all", "medium"), ("all", "xlarge"))}
    nominal, mismatched, large = rows[("nominal", "medium")], rows[("all", "medium")], \
        rows[("all", "xlarge")]
    assert nominal["status"] == "ok" and mismatched["status"] == "ok", rows
    assert abs(nominal["final"]["hinge.q"]) < 0.01                 # rad, from 0.2 rad
    assert abs(nominal["final"]["hinge.qd"]) < 0.05     # rad/s
    assert nominal["final_state_norm"] < 0.2             # the start's norm (the cart returns slowly)
    assert mismatched["cost"] > 1.2 * nominal["cost"]
    assert large["status"] == "lost", large


@pytest.mark.slow
def test_quick_benchmark_prints_every_controller(capsys):
    """``--quick``: every controller on the two quick cases, one JSON object last."""
    import json

    result = bench.main(["--quick", "--jobs", "1"])
    last = capsys.readouterr().out.strip().splitlines()[-1]
    assert json.loads(last)["cases"] == result["cases"]
    ran = {(r["case"], r["controller"]) for r in result["runs"]}
    assert len(ran) == 2 * len(bench.CONTROLLERS)
    assert all(r["status"] in ("ok", "lost", "error") for r in result["runs"]), result["runs"]


def _costs(case: str, kinds, tmp_path, stop=None, **ctrl) -> dict:
    """Regulation cost of each controller kind on one benchmark case (the benchmark's own
    scenario builder; ``ctrl`` overrides the controller's parameters)."""
    import cosim

    c = {x.name: x for x in ac.cases()}[case]
    fmu = bench.wrap_all([c.plant.key], tmp_path / "fmu")[c.plant.key]
    out = {}
    for kind in kinds:
        sc = bench.scenario(c, kind, fmu, stop)
        sc["components"]["ctrl"]["parameters"].update(ctrl if kind == "nmpc_adaptive" else {})
        r = cosim.run(sc, out=tmp_path / kind, plots=False)
        assert r.error is None and bench.lost(c.plant, r.series) is None, kind
        out[kind] = r.metrics["regulation_cost"]
    return out


def test_adaptive_nmpc_beats_every_non_learning_controller_on_a_gymnasium_model(tmp_path):
    """Issue 24's claim on a plant nobody tuned (gymnasium's InvertedDoublePendulum, every
    mismatch, small start; 1 s of the benchmark's 2 s), default learning settings: the adaptive
    NMPC costs <= 0.8 x the best of the LQR, the LQR + observer (both disturbance models), the
    NMPC + input-disturbance observer and its learning-off twin, every controller reading the
    same measurements (the states; the NMPC learns from their one-step prediction errors):
    measured 0.128 against nmpc's 0.254, lqr 0.297, lqr_do 1.118.  With ``adaptive = false``
    it is its twin (0.254, ratio 1.0) and the test fails (checked)."""
    kinds = ("lqr", "lqr_do", "lqr_do_input", "nmpc", "nmpc_do_input", "nmpc_adaptive")
    J = _costs("inverted_double_pendulum/all/small", kinds, tmp_path, stop=1.0)
    best = min(J[k] for k in kinds[:-1])
    assert J["nmpc_adaptive"] <= 0.8 * best, J


def test_neural_control_learns_on_a_gymnasium_model(tmp_path):
    """Issue 24's neural claim on a plant nobody tuned (gymnasium's InvertedDoublePendulum with
    joint springs the model lacks, medium start, the benchmark's 2 s), default learning
    settings: neural control costs <= 0.95 x its learning-off twin, which is the benchmark's
    discrete LQR (benchmarks/records/adaptation: 0.689).  With both learning rates 0 it is its
    twin (ratio 1.0) and the test fails (checked once by hand).  The twin's reference is the
    discrete LQR of the zero-order hold of the continuous model, the LQR's the FMU's own RK4
    step map: the same cost to 1e-6."""
    J = _costs("inverted_double_pendulum/spring/medium", ("lqr", "neural", "neural_off"),
               tmp_path)
    assert J["neural_off"] == pytest.approx(J["lqr"], rel=1e-5)
    assert J["neural"] <= 0.95 * J["neural_off"], J
