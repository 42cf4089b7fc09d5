"""Master overhead per communication step on a C FMU that steps in well under a microsecond:
``cosim run`` vs bare fmpy loops vs OSP libcosim, in one run, on the same FMUs.

    python benchmarks/master_overhead.py [--steps 20000] [--repeat 5] [--profile]

The FMU is tests/helpers/fmu_sources/vanderpol_cs.c (FMI 2.0 Co-Simulation Van der Pol, outputs x0, x1,
coupling inputs u0, u1; one RK4 step per doStep), compiled with gcc as tests/helpers/c_fmus.py does.
Two systems:

- ``single``: one FMU, nothing connected; every output recorded;
- ``chain``: 10 FMUs in a ring, ``fmu<i>.x0 -> fmu<i+1>.u0`` and ``fmu<i>.x1 -> fmu<i+1>.u1``
  (20 connections, jacobi); every output recorded.

Per communication step it measures
- ``fmpy``: a bare fmpy loop per FMU (``doStep`` + ``getReal`` of its outputs, fmpy's FMU2Slave);
  for the chain the sum of ten such loops -- the issue's floor;
- ``fmpy_coupled`` (chain only): the same ring hand-written in fmpy (getReal, setReal, doStep of
  every FMU per step), i.e. the FMI calls a master must make;
- ``fmpy_csv``: the bare loops also writing their outputs to a CSV file with the csv module
  (one ``writerow`` per step): the same recording work as cosim's results.csv;
- ``cosim``: ``cosim run`` of the system as a scenario as a user writes it (results.csv of every
  output, metrics.json; the default isolation, an FMU given by path in a child process: the whole
  FMU-only run in one child, ``cosim.master.isolation_group``); ``cosim_none`` the same with
  ``isolation = "none"`` (the FMUs in process, as in the bare loops);
  wall and CPU time per step from two run lengths (``(x(N) - x(N/4)) / (3N/4)``, which cancels
  setup and teardown and keeps everything that grows with the steps); ``cosim_metrics_wall`` is
  metrics.json's wall minus setup time over N (``cosim_none_metrics_wall`` in process; the issue's figure;
  ``cosim_stepping``: metrics.json's stepping time over N, which leaves out the child's start-up
  whose CPU time varies between runs on a loaded machine and does not cancel in the difference; it ends before the recorder's
  last block is written, so for a run shorter than the flush interval it leaves results.csv out);
- ``cosim_nocsv``: the in-process run through ``Execution`` with the recorder in memory and the step
  timing (``cosim run`` without formatting results.csv), timed from the first row to the end;
- ``libcosim_step``: libcosimpy stepping from Python (``execution.step()`` + reading the outputs
  from a last-value observer every step), and ``libcosim``: ``simulate_until`` (libcosim's own
  loop, with its last-value observer), both on the same FMU files.

Repeats alternate between the contenders (fmpy, cosim, libcosim, fmpy, ...) so that a change of
the machine's load hits all of them; the figures are medians (and minima) over the repeats.

The rule for the issue's floors (issue 29: at most 2 with the default isolation and below libcosim,
at most 1.2 in process): ``cosim_over_fmpy``, i.e. ``cosim run`` as a user runs it (results.csv of every output written at every step, metrics.json, the step timing;
component timing off, its default) against the bare fmpy loop that records nothing (doStep +
getReal of the same outputs every step).  ``cosim_over_fmpy_csv`` (the bare loop also writing the
CSV) and, for the ring, ``cosim_over_fmpy_coupled`` (the same FMI calls by hand) are printed
beside it, never instead of it.  ``*_cpu`` ratios are the process's CPU time per step, the
writer thread's and the child's (isolation) included: on a loaded machine they vary less than wall time.  ``--profile`` adds a cProfile of
the chain's ``cosim run`` (top functions by own time).  The last line printed is one JSON object.
"""
from __future__ import annotations

import argparse
import cProfile
import io
import json
import os
import platform
import pstats
import statistics
import sys
import tempfile
import time
from pathlib import Path

H = 1e-3  # s, communication step
OUTPUTS = ("x0", "x1")
INPUTS = ("u0", "u1")
N_CHAIN = 10


def build_fmus(dest: Path, n: int) -> list[Path]:
    """n copies of the Van der Pol CS FMU (one file each, as separate models would be)."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from tests.helpers import c_fmus

    return [c_fmus.vanderpol_cs(dest, identifier=f"vdp{i}") for i in range(n)]


# ------------------------------------------------------------------------------- bare fmpy
def _slaves(paths: list[Path]):
    """(fmpy FMU2Slave, output value references, input value references) per FMU, initialised."""
    from tests.helpers import c_fmus

    slaves = []
    for i, p in enumerate(paths):
        fmu, vr = c_fmus.fmpy_cs_slave(p, f"fmu{i}")
        slaves.append((fmu, [vr[n] for n in OUTPUTS], [vr[n] for n in INPUTS]))
    return slaves


def _free(slaves) -> None:
    for fmu, _, _ in slaves:
        fmu.terminate()
        fmu.freeInstance()


def bare_fmpy(paths: list[Path], steps: int) -> tuple[float, float]:
    """(wall, cpu) s per step of one bare loop per FMU (doStep + getReal), summed over the FMUs."""
    wall = cpu = 0.0
    for s in _slaves(paths):
        fmu, out_vrs, _ = s
        w0, c0 = time.perf_counter(), time.process_time()
        t = 0.0
        for _ in range(steps):
            fmu.doStep(currentCommunicationPoint=t, communicationStepSize=H)
            fmu.getReal(out_vrs)
            t += H
        wall += time.perf_counter() - w0
        cpu += time.process_time() - c0
        _free([s])
    return wall / steps, cpu / steps


def bare_fmpy_csv(paths: list[Path], steps: int, out: Path) -> tuple[float, float]:
    """(wall, cpu) s per step of one bare loop per FMU that also writes its outputs with the csv
    module (one row per step), summed over the FMUs: the same recording work as cosim's."""
    import csv

    wall = cpu = 0.0
    for k, s in enumerate(_slaves(paths)):
        fmu, out_vrs, _ = s
        with open(out / f"fmpy{k}.csv", "w", newline="") as fh:
            w = csv.writer(fh, quoting=csv.QUOTE_NONNUMERIC)
            w0, c0 = time.perf_counter(), time.process_time()
            t = 0.0
            for _ in range(steps):
                fmu.doStep(currentCommunicationPoint=t, communicationStepSize=H)
                w.writerow([t] + fmu.getReal(out_vrs))
                t += H
            fh.flush()
            wall += time.perf_counter() - w0
            cpu += time.process_time() - c0
        _free([s])
    return wall / steps, cpu / steps


def coupled_fmpy(paths: list[Path], steps: int) -> tuple[float, float]:
    """(wall, cpu) s per step of the ring hand-written in fmpy (jacobi: read all, set all, step)."""
    slaves = _slaves(paths)
    n = len(slaves)
    w0, c0 = time.perf_counter(), time.process_time()
    t = 0.0
    for _ in range(steps):
        outs = [fmu.getReal(ov) for fmu, ov, _ in slaves]
        for i, (fmu, _, iv) in enumerate(slaves):
            fmu.setReal(iv, outs[i - 1])
        for fmu, _, _ in slaves:
            fmu.doStep(currentCommunicationPoint=t, communicationStepSize=H)
        t += H
    wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    _free(slaves)
    return wall / steps, cpu / steps


# ----------------------------------------------------------------------------------- cosim
def scenario(paths: list[Path], steps: int, chain: bool, isolation: str | None = "none") -> dict:
    """The system as a scenario; isolation None: the default (an FMU given by path: "process")."""
    names = [f"fmu{i}" for i in range(len(paths))]
    connections = []
    if chain:
        for i, name in enumerate(names):
            src = names[i - 1]
            connections += [f"{src}.x0 -> {name}.u0", f"{src}.x1 -> {name}.u1"]
    return {
        "name": "master_overhead", "seed": 0, "connections": connections,
        "simulation": {"stop_time": steps * H, "step": H, "algorithm": "jacobi"},
        "components": {n: {"fmu": str(p)} | ({"isolation": isolation} if isolation else {})
                       for n, p in zip(names, paths)},
        "output": {"plots": False},
    }


def cosim_run(paths: list[Path], steps: int, chain: bool, out: Path,
              isolation: str | None = None) -> tuple[float, float, float, float]:
    """(wall, cpu, metrics wall) s per step of ``cosim run``: wall and cpu from two run lengths
    (``(x(N) - x(N/4)) / (3N/4)``: everything that grows with the steps, results.csv included,
    and nothing of setup or teardown); metrics wall is metrics.json's wall minus setup time of
    the N-step run over N (it ends before the recorder writes its last block)."""
    from cosim.run.scenario_runner import run_scenario

    cpu, wall = {}, {}
    for n in (steps // 4, steps):
        w0, c0 = time.perf_counter(), _cpu()
        r = run_scenario(scenario(paths, n, chain, isolation), out / f"run{n}", base_dir=out)
        wall[n], cpu[n] = time.perf_counter() - w0, _cpu() - c0
        assert r.ok, r.error
        m = r.metrics
    dn = steps - steps // 4
    return ((wall[steps] - wall[steps // 4]) / dn, (cpu[steps] - cpu[steps // 4]) / dn,
            (m["wall_time_s"] - m["setup_time_s"]) / steps, m["stepping_time_s"] / steps)


def _cpu() -> float:
    """CPU time of this process and of its ended children (the isolated run's child), s."""
    import resource

    ch = resource.getrusage(resource.RUSAGE_CHILDREN)
    return time.process_time() + ch.ru_utime + ch.ru_stime


class _Clock:
    """Observer: wall and CPU time from the first communication point to the end."""

    def start(self, execution) -> None:
        self.first = None

    def record(self, t, row) -> None:
        if self.first is None:
            self.first = (time.perf_counter(), time.process_time())

    def finish(self, execution, summary) -> None:
        self.last = (time.perf_counter(), time.process_time())


def cosim_in_memory(paths: list[Path], steps: int, chain: bool, out: Path) -> tuple[float, float]:
    """(wall, cpu) s per step of the same system through ``Execution`` with the recorder keeping
    the rows in memory only (what metrics need) and the step timing: ``cosim run`` without
    formatting results.csv."""
    from cosim.master.execution import Execution
    from cosim.master.observers import Recorder, Timing
    from cosim.run.scenario_runner import load
    from cosim.scenario.build_system import build_system

    sc = load(scenario(paths, steps, chain), base_dir=out)
    system = build_system(sc)
    clock = _Clock()
    observers = [Recorder(None, system.recorded), Timing(), clock]
    summary = Execution(system.components, system.connections, step=H, stop_time=steps * H,
                        algorithm="jacobi", observers=observers).run()
    assert summary.error is None, summary.error
    (w0, c0), (w1, c1) = clock.first, clock.last
    return (w1 - w0) / steps, (c1 - c0) / steps


def profile_cosim(paths: list[Path], steps: int, out: Path, top: int = 14) -> str:
    from cosim.run.scenario_runner import run_scenario

    prof = cProfile.Profile()
    prof.enable()
    run_scenario(scenario(paths, steps, True), out / "profile", base_dir=out)
    prof.disable()
    s = io.StringIO()
    pstats.Stats(prof, stream=s).sort_stats("tottime").print_stats(top)
    return s.getvalue()


# -------------------------------------------------------------------------------- libcosim
def _libcosim_execution(paths: list[Path], chain: bool):
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.WARNING)
    ex = CosimExecution.from_step_size(round(H * 1e9))
    idx = [ex.add_local_slave(CosimLocalSlave(fmu_path=str(p), instance_name=f"fmu{i}"))
           for i, p in enumerate(paths)]
    refs = {v.name.decode(): v.reference for v in ex.slave_variables(idx[0])}
    if chain:
        for i in range(len(idx)):
            for o, u in zip(OUTPUTS, INPUTS):
                ex.connect_real_variables(idx[i - 1], refs[o], idx[i], refs[u])
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    return ex, idx, obs, [refs[n] for n in OUTPUTS]


def libcosim(paths: list[Path], steps: int, chain: bool) -> dict[str, float] | None:
    """s per step of libcosim stepped from Python (reading outputs) and of simulate_until."""
    try:
        import libcosimpy  # noqa: F401
    except ImportError:
        return None
    ex, idx, obs, out_refs = _libcosim_execution(paths, chain)
    ex.step()  # initialise outside the timed loop
    w0 = time.perf_counter()
    for _ in range(steps):
        ex.step()
        for i in idx:
            obs.last_real_values(i, out_refs)
    stepped = (time.perf_counter() - w0) / steps
    ex, idx, obs, out_refs = _libcosim_execution(paths, chain)
    ex.step()
    w0 = time.perf_counter()
    ex.simulate_until(round((steps + 1) * H * 1e9))
    return {"libcosim_step": stepped, "libcosim": (time.perf_counter() - w0) / steps}


# ------------------------------------------------------------------------------------ main
def measure(paths: list[Path], steps: int, repeat: int, chain: bool, out: Path) -> dict:
    res: dict[str, list[float]] = {}

    def add(key, value):
        res.setdefault(key, []).append(value)

    out.mkdir(parents=True, exist_ok=True)
    for _ in range(repeat):
        w, c = bare_fmpy(paths, steps)
        add("fmpy", w), add("fmpy_cpu", c)
        w, c = bare_fmpy_csv(paths, steps, out)
        add("fmpy_csv", w), add("fmpy_csv_cpu", c)
        if chain:
            w, c = coupled_fmpy(paths, steps)
            add("fmpy_coupled", w), add("fmpy_coupled_cpu", c)
        w, c, mw, st = cosim_run(paths, steps, chain, out)
        add("cosim", w), add("cosim_cpu", c), add("cosim_metrics_wall", mw), add("cosim_stepping", st)
        w, c, mw, st = cosim_run(paths, steps, chain, out, "none")
        add("cosim_none", w), add("cosim_none_cpu", c), add("cosim_none_metrics_wall", mw)
        add("cosim_none_stepping", st)
        w, c = cosim_in_memory(paths, steps, chain, out)
        add("cosim_nocsv", w), add("cosim_nocsv_cpu", c)
        lc = libcosim(paths, steps, chain)
        for k, v in (lc or {}).items():
            add(k, v)
    med = {k: statistics.median(v) for k, v in res.items()}
    fig = {f"{k}_us": round(v * 1e6, 2) for k, v in med.items()}
    fig.update({f"{k}_min_us": round(min(v) * 1e6, 2) for k, v in res.items()})
    fig["cosim_over_fmpy"] = round(med["cosim"] / med["fmpy"], 3)
    fig["cosim_metrics_wall_over_fmpy"] = round(med["cosim_metrics_wall"] / med["fmpy"], 3)
    fig["cosim_none_over_fmpy"] = round(med["cosim_none"] / med["fmpy"], 3)
    fig["cosim_none_metrics_wall_over_fmpy"] = round(med["cosim_none_metrics_wall"] / med["fmpy"], 3)
    fig["cosim_stepping_over_fmpy"] = round(med["cosim_stepping"] / med["fmpy"], 3)
    fig["cosim_none_stepping_over_fmpy"] = round(med["cosim_none_stepping"] / med["fmpy"], 3)
    fig["cosim_over_fmpy_cpu"] = round(med["cosim_cpu"] / med["fmpy_cpu"], 3)
    fig["cosim_over_fmpy_csv"] = round(med["cosim"] / med["fmpy_csv"], 3)
    fig["cosim_nocsv_over_fmpy"] = round(med["cosim_nocsv"] / med["fmpy"], 3)
    fig["cosim_nocsv_over_fmpy_cpu"] = round(med["cosim_nocsv_cpu"] / med["fmpy_cpu"], 3)
    if chain:
        fig["cosim_over_fmpy_coupled"] = round(med["cosim"] / med["fmpy_coupled"], 3)
    if "libcosim" in med:
        fig["cosim_over_libcosim"] = round(med["cosim"] / med["libcosim"], 3)
        fig["cosim_metrics_wall_over_libcosim"] = round(med["cosim_metrics_wall"] / med["libcosim"], 3)
        fig["cosim_stepping_over_libcosim"] = round(med["cosim_stepping"] / med["libcosim"], 3)
    return fig


def load_average() -> float | None:
    try:
        return os.getloadavg()[0]
    except OSError:
        return None


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=20000)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--profile", action="store_true", help="cProfile the chain's cosim run")
    args = ap.parse_args()
    from cosim.run.scenario_runner import machine_description

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        paths = build_fmus(tmp / "fmus", N_CHAIN)
        load0 = load_average()
        single = measure(paths[:1], args.steps, args.repeat, False, tmp / "single")
        chain = measure(paths, args.steps // 2, args.repeat, True, tmp / "chain")
        load1 = load_average()
        prof = profile_cosim(paths, args.steps // 4, tmp) if args.profile else None

    print(f"machine: {machine_description()}, Python {platform.python_version()}, "
          f"load average {load0:.1f} -> {load1:.1f}")
    print(f"vanderpol_cs FMU (FMI 2 CS, C), h = {H} s, median of {args.repeat} alternating repeats")
    for label, fig in (("single FMU", single), (f"chain of {N_CHAIN}, 20 connections", chain)):
        print(f"{label}:")
        for k, v in fig.items():
            if k.endswith("_us") and not k.endswith("_min_us"):
                print(f"  {k[:-3]:<18} {v:9.2f} us/step")
        print("  ratios: " + ", ".join(f"{k} {v}" for k, v in fig.items() if "_over_" in k))
    if prof:
        print(prof)
    print(json.dumps({"machine": machine_description(), "python": platform.python_version(),
                      "load_average": [load0, load1], "steps": args.steps, "repeat": args.repeat,
                      "single": single, "chain": chain}))


if __name__ == "__main__":
    main()
