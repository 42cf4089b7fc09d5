"""Record the NLP arguments of the adaptive turbine NMPC at some samples of the converged-IPOPT
closed loop (the regression case wind_turbulence_nmpc's set-up, as benchmarks/turbine_nmpc_rtf.py),
for tests that compare solvers on real NLPs (tests/controllers/test_nmpc_structured.py).

    python benchmarks/record_turbine_nlp.py [--stop 60] [--samples 0 3 100 250]
                                            [--out tests/controllers/data/turbine_nlp_samples.npz]

Stored per sample k (arrays named <field>_<k>): x0, w, x_ref, u_ref, u_prev, p_m (the NLP's
parameters) and warm_x, warm_u (the shifted previous solution the controller started from;
absent on a cold start).  No solution is stored: the tests compute their references.
Last line: one JSON object (samples written, solves recorded).
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from turbine_nmpc_rtf import REFERENCE, ROOT, turbulence_case  # noqa: E402

import cosim  # noqa: E402
from cosim.controllers.mpc.transcription import TranscriptionProblem  # noqa: E402


def record(stop: float) -> list[dict]:
    """Every NLP the controller solved in the first ``stop`` s: dicts of the fields above."""
    rec: list[dict] = []
    solve = TranscriptionProblem.solve

    def recording(self, x0, w=None, x_ref=None, u_ref=None, u_prev=None, p_m=None, warm=None):
        r = dict(x0=x0, w=w, x_ref=x_ref, u_ref=u_ref, u_prev=u_prev, p_m=p_m)
        if warm is not None:
            r.update(warm_x=warm.x, warm_u=warm.u)
        rec.append({k: np.array(v, float) for k, v in r.items() if v is not None})
        return solve(self, x0, w, x_ref, u_ref, u_prev, p_m, warm)

    TranscriptionProblem.solve = recording
    try:
        s = turbulence_case(stop)
        s["components.ctrl.parameters"] = {**s["components.ctrl.parameters"], **REFERENCE}
        cosim.run(str(ROOT / "scenarios/wind_turbulence.toml"), set=s, force=True)
    finally:
        TranscriptionProblem.solve = solve
    return rec


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stop", type=float, default=60.0)
    ap.add_argument("--samples", type=int, nargs="+", default=[0, 3, 100, 250])
    ap.add_argument("--out", default=str(ROOT / "tests/controllers/data/turbine_nlp_samples.npz"))
    a = ap.parse_args(argv)
    rec = record(a.stop)
    out = {f"{k}_{i}": v for i in a.samples for k, v in rec[i].items()}
    np.savez_compressed(a.out, samples=np.array(a.samples), **out)
    print(json.dumps({"out": a.out, "samples": a.samples, "solves": len(rec)}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
