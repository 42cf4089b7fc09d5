"""The over-seeds paired equivalence statistic of benchmarks/turbine_nmpc_rtf.py against a
hand-computed example and scipy.stats.ttest_1samp (independent of the benchmark's formulas)."""
import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

ROOT = Path(__file__).resolve().parents[2]
spec = importlib.util.spec_from_file_location("rtf_bench",
                                              ROOT / "benchmarks" / "turbine_nmpc_rtf.py")
bench = importlib.util.module_from_spec(spec)
spec.loader.exec_module(bench)


def test_hand_computed_example():
    # d = 1..5: mean 3, sd sqrt(2.5), se sqrt(0.5); t_{0.95,4} = 2.131847 (t table)
    e = bench.paired_equivalence([1.0, 2.0, 3.0, 4.0, 5.0], margin=2.0)
    assert e["mean"] == pytest.approx(3.0)
    assert e["sd"] == pytest.approx(np.sqrt(2.5))
    assert e["se"] == pytest.approx(np.sqrt(0.5))
    assert e["t_quantile"] == pytest.approx(2.131847, abs=1e-6)
    assert e["ci_low"] == pytest.approx(3.0 - 2.131847 * np.sqrt(0.5), abs=1e-6)
    assert e["ci_high"] == pytest.approx(3.0 + 2.131847 * np.sqrt(0.5), abs=1e-6)
    # CI (1.49, 4.51) straddles the upper margin 2: neither equivalent nor different
    assert e["verdict"] == "inconclusive"
    assert e["smallest_margin_supported"] == pytest.approx(3.0 + 2.131847 * np.sqrt(0.5), abs=1e-6)


def test_against_scipy_ttest_1samp():
    d = np.array([-12.6, 3.1, 1.1, 2.4, -6.9, 0.5, -1.8, 4.2])
    m = 2.0
    e = bench.paired_equivalence(d, margin=m)
    # TOST = two one-sided one-sample t tests
    p_low = stats.ttest_1samp(d, -m, alternative="greater").pvalue
    p_high = stats.ttest_1samp(d, m, alternative="less").pvalue
    assert e["p_low"] == pytest.approx(p_low, rel=1e-10)
    assert e["p_high"] == pytest.approx(p_high, rel=1e-10)
    assert e["p_tost"] == pytest.approx(max(p_low, p_high), rel=1e-10)
    assert e["p_mean_zero"] == pytest.approx(stats.ttest_1samp(d, 0.0).pvalue, rel=1e-10)
    ci = stats.ttest_1samp(d, 0.0).confidence_interval(0.90)
    assert (e["ci_low"], e["ci_high"]) == pytest.approx((ci.low, ci.high), rel=1e-10)


def test_verdicts():
    assert bench.paired_equivalence([0.1, -0.2, 0.3, 0.0, -0.1])["verdict"] == "equivalent"
    assert bench.paired_equivalence([10.0, 11.0, 12.0, 9.0])["verdict"] == "different"
    assert bench.paired_equivalence([-10.0, -11.0, -12.0, -9.0])["verdict"] == "different"
    # equivalent <=> p_tost < alpha <=> the 90 % CI inside the margin
    rng = np.random.default_rng(3)
    for _ in range(200):
        e = bench.paired_equivalence(rng.normal(rng.uniform(-3, 3), rng.uniform(0.2, 3), 12))
        inside = -2.0 < e["ci_low"] and e["ci_high"] < 2.0
        assert (e["p_tost"] < 0.05) == inside == (e["verdict"] == "equivalent")


def _fake_run(seed, ref, path):
    """A JSON line as the benchmark writes it, for the figures (std, overshoot) given."""
    def fig(v):
        return {"rotor_speed_std": v[0], "rotor_speed_overshoot": v[1], "rtf": 0.1,
                "rtf_cpu": 0.1, "failures": 0, "rescues": 0}
    f = fig(path)
    f["vs_ipopt_converged"] = {"rotor_speed_std_diff_pct": 100 * (path[0] - ref[0]) / ref[0],
                               "rotor_speed_overshoot_diff_pct": 100 * (path[1] - ref[1]) / ref[1]}
    return {"stop_s": 300.0, f"turbulence_seed{seed}": {"ipopt_converged": fig(ref), "fast": f}}


def test_merge_of_two_runs(tmp_path, capsys):
    runs = {1: ((0.05, 0.15), (0.051, 0.147)), 2: ((0.04, 0.20), (0.039, 0.21)),
            3: ((0.045, 0.18), (0.0455, 0.18))}
    files = []
    for seed, (ref, path) in runs.items():
        f = tmp_path / f"s{seed}.json"
        f.write_text("some table\n" + json.dumps(_fake_run(seed, ref, path)) + "\n")
        files.append(str(f))
    assert bench.main(["--merge", *files]) == 0
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    c = out["over_seeds"]["fast"]
    assert c["seeds"] == ["turbulence_seed1", "turbulence_seed2", "turbulence_seed3"]
    d = [100 * (p[0] - r[0]) / r[0] for r, p in runs.values()]
    assert c["rotor_speed_std_diff_pct"] == pytest.approx(d)
    assert c["rotor_speed_std_equivalence"]["mean"] == pytest.approx(np.mean(d))
    assert c["reference_rotor_speed_overshoot"] == [0.15, 0.20, 0.18]
